"""Verification scenes against analytic solutions: the numbers behind the physics tests.

    .venv/bin/python jobs/verify.py        # -> docs/validation/verification.md

Each scene runs its case file at its committed defaults (the tests run the same cases and
assert the limits quoted here).
"""
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mpsph.run.runner import run  # noqa: E402
from mpsph.setup.case import load  # noqa: E402
from mpsph.solver.simulation import Simulation  # noqa: E402
from mpsph.validation.analytic import poiseuille, slab_conduction  # noqa: E402
from mpsph.validation.reference import DE_VAHL_DAVIS  # noqa: E402

DOC = ROOT / "docs" / "validation" / "verification.md"


def case(name, sets=()):
    return load(str(ROOT / "cases" / f"{name}.toml"), list(sets))


def conduction():
    c = case("conduction2d")
    sim = Simulation(c)
    run(c, None, progress=False, sim=sim)
    f = sim.fluid
    err = np.abs(sim.p.T[f] - slab_conduction(sim.p.x[f, 0], sim.t)).max()
    return "transient slab conduction, dx = 1/50, t = 0.05", "max abs(T - Fourier series) / dT", err, 0.01


def channel():
    c = case("channel2d")
    sim = Simulation(c)
    run(c, None, progress=False, sim=sim)
    f = sim.fluid
    err = np.abs(sim.p.v[f, 0] - poiseuille(sim.p.x[f, 1], c.size[1])).max()
    return "body-force channel flow, dx = 1/30, steady", "max abs(u - Poiseuille) / u_max", err, 0.02


def hydrostatic():
    c = case("hydrostatic2d")
    sim = Simulation(c)
    run(c, None, progress=False, sim=sim)
    sim.refresh()
    f = sim.fluid
    y, p = sim.p.x[f, 1], sim.p.p[f]
    g, H = -c.gravity[1], c.size[1]
    dev = np.abs((p - p.mean()) - g * c.rho0 * (y.mean() - y)).max() / (c.rho0 * g * H)
    return "closed hydrostatic box, dx = 1/40, t = 5", "max abs(p - rho g h) / (rho g H)", dev, 0.01


def taylor_green():
    """The scene's own measure (mpsph.scenes.taylor_green): the slope of the mode's log amplitude."""
    s = run(case("tgv2d", ["run.check_every=20"]), None, progress=False)     # as tests/test_tgv.py
    return ("Taylor-Green vortex, Re = 100, dx = 1/50, one "
            "turnover", "decay rate / exp(-8 pi^2 nu t) rate - 1",
            s["decay_rate_error"], 0.02)


def cavity_coarse():
    c = case("cavity2d", ["physics.Ra=1e3", "geometry.resolution=25", "run.end_time=15"])
    s = run(c, None, progress=False)
    return ("heated cavity, Ra = 1e3, dx = 1/25", "Nu-bar / de Vahl Davis - 1",
            s["nu_mean"] / DE_VAHL_DAVIS[1e3]["nu_mean"] - 1.0, 0.03)


def main():
    rows = []
    for fn in (conduction, channel, hydrostatic, taylor_green, cavity_coarse):
        t0 = time.perf_counter()
        scene, what, value, limit = fn()
        rows.append((scene, what, value, limit, time.perf_counter() - t0))
        print(f"{scene}: {what} = {value:+.4%} (limit {limit:.0%})", flush=True)
    lines = ["# Verification against analytic solutions", "",
             "Regenerate: `.venv/bin/python jobs/verify.py`. The tests (`make test`) run the same case files "
             "and assert the limits.", "",
             f"Machine: {platform.node()}, {os.cpu_count()} cores.", "",
             "| scene | measure | value | limit (test) | wall s |", "|---|---|---|---|---|"]
    for scene, what, value, limit, wall in rows:
        lines.append(f"| {scene} | {what} | {value:+.3%} | {limit:.0%} | {wall:.0f} |")
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
