"""The time integrators (numerics.integrator): the one-evaluation kick-drift-kick against the
midpoint predictor-corrector on the Taylor-Green vortex, and the case refusing kick-drift-kick
with the continuity equation.  (Bitwise 2-rank and restart runs of kdk: test_parallel.py and
test_restart.py.)"""
import h5py
import numpy as np
import pytest

from conftest import run_cli
from mpsph.analytic import taylor_green_amplitude, taylor_green_rate
from mpsph.case import CaseError, load
from mpsph.particles import RATES
from mpsph.solver import Simulation


def test_kdk_needs_the_summation_density(case_path):
    with pytest.raises(CaseError, match="numerics.integrator = 'kdk' needs numerics.density = 'summation'"):
        load(case_path("tgv2d"), ["numerics.integrator=kdk"])


def _decay_error(case):
    sim = Simulation(case)
    ts, amps = [0.0], [taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid])]
    while sim.t < case.model.run.end_time - 1e-12:
        sim.step(case.model.run.end_time - sim.t)
        ts.append(sim.t)
        amps.append(taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid]))
    rate = -np.polyfit(ts, np.log(amps), 1)[0]
    return rate / taylor_green_rate(case.nu) - 1.0, sim.step_count


@pytest.mark.slow
def test_kdk_decays_the_taylor_green_vortex_as_the_midpoint_rule_does(case_path):
    """At nx 24 to t = 0.5 (a test's size) both integrators with the summation density decay the
    vortex 7.2% faster than the analytic rate (the spatial error of so coarse a lattice), and
    their rates agree within 0.5% (measured: 0.01%): the integrator's own error is small beside
    the spatial one.  kdk takes one evaluation a step, midpoint two."""
    sets = ["geometry.resolution=24", "run.end_time=0.5"]
    kdk, n_kdk = _decay_error(load(case_path("tgv2d"), sets + ["numerics.integrator=kdk", "numerics.density=summation"]))
    mid, n_mid = _decay_error(load(case_path("tgv2d"), sets + ["numerics.density=summation"]))
    assert abs(kdk) < 0.10 and abs(mid) < 0.10, (kdk, mid)
    assert abs(kdk - mid) < 0.005, (kdk, mid)
    assert abs(n_kdk / n_mid - 1) < 0.02      # the same dt limits: the same steps, half the evaluations


@pytest.mark.parametrize("integrator,kept", [("midpoint", False), ("kdk", True)])
def test_a_checkpoint_keeps_the_rates_only_for_kdk(tmp_path, case_path, integrator, kept):
    """kdk starts a step from the rates of the last evaluation, so its checkpoints keep them
    (read back with plain h5py: present, and nonzero); the midpoint rule does not need them,
    and its checkpoints are 23% smaller in 3D without (mpsph check: 263 MB against 340 MB for
    cavity3d at dx 1/100)."""
    sets = ["geometry.resolution=24", "run.max_steps=5", f"numerics.integrator={integrator}",
            "numerics.density=summation"]
    args = ["run", case_path("tgv2d"), "--out", str(tmp_path), "--quiet"]
    for s in sets:
        args += ["--set", s]
    r = run_cli(args)
    assert r.returncode == 0, r.stderr[-2000:]
    (path,) = (tmp_path / "checkpoints").glob("ckpt_*.h5")
    with h5py.File(path, "r") as f:
        g = f["particles"]
        assert all((name in g) == kept for name in RATES)
        if kept:
            assert np.count_nonzero(g["dv"][:]) > 0.9 * g["dv"].size
