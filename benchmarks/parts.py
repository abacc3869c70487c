"""Each scene's parts of the step and their share of it (summary.json's "parts", mpsph.timers):
every case file in cases/, at a resolution that keeps it to seconds a step on one core, run for
STEPS steps after a warm-up in the same process (the kernels compiled or loaded from numba's
cache), one numba thread, no output.

    .venv/bin/python benchmarks/parts.py        # writes docs/performance/parts.md
"""
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "performance" / "parts.md"
STEPS = 20
# the 3D cases and the production layer coarser than their files
RESOLUTION = {"cavity3d": 12, "benard3d": 10, "droplet3d": 12, "laplace3d": 12, "benard3d_layer": 8}
# the columns: the parts of mpsph.timers, the interface's four stages together
COLUMNS = [("neighbours", ("neighbours",)), ("halo", ("halo",)), ("number density", ("number density",)),
           ("walls", ("walls",)), ("interface", ("colour gradient", "curvature", "curvature pass", "curvature average")),
           ("rates", ("rates", "continuity")), ("updates", ("updates",)), ("reductions", ("reductions",))]


def measure(name):
    import numba
    from mpsph.case import load
    from mpsph.runner import run
    numba.set_num_threads(1)
    sets = ["output.interval=0"]
    if name in RESOLUTION:
        sets.append(f"geometry.resolution={RESOLUTION[name]}")
    path = ROOT / "cases" / f"{name}.toml"
    run(load(path, sets + ["run.max_steps=2"]), progress=False)            # warm-up
    s = run(load(path, sets + [f"run.max_steps={STEPS}"]), progress=False)
    return s


def main():
    names = sys.argv[1:] or sorted(p.stem for p in (ROOT / "cases").glob("*.toml"))
    rows = []
    for name in names:
        s = measure(name)
        shares = {col: sum(s["parts"].get(k, {}).get("share") or 0.0 for k in keys) for col, keys in COLUMNS}
        ran = {col: any(k in s["parts"] for k in keys) for col, keys in COLUMNS}
        rows.append((name, s["particles"], s["fluid_particles"], 1e3 * s["wall_time_s"] / s["steps"], shares, ran))
        print(name, f"{rows[-1][3]:.1f} ms/step", {k: round(v, 3) for k, v in shares.items()}, flush=True)
    import numba
    import numpy
    lines = ["# The parts of a step, by scene", "",
             "Regenerate: `.venv/bin/python benchmarks/parts.py` (a case name or several: those rows only, "
             "and the page is rewritten with them alone).", "",
             f"Machine: {platform.node()}, {platform.machine()}, {os.cpu_count()} cores (shared: the validation runs "
             f"went on beside it at nice 19); Python {platform.python_version()}, numpy {numpy.__version__}, "
             f"numba {numba.__version__}; one numba thread, one rank.", "",
             f"Each case file at its own resolution (the 3D ones coarser: "
             + ", ".join(f"{k} {v}" for k, v in RESOLUTION.items())
             + f"), {STEPS} steps after a warm-up of 2 in the same process, no output. A share is the part's wall "
             "time over the run's (summary.json's \"parts\", mpsph/timers.py); \"—\": the part never ran (a scene "
             "without walls runs no walls stage, one phase no interface stages). The interface column is the colour "
             "gradient, the curvature and its averaging passes; neighbours is \"—\" where no rebuild fell in the timed steps "
             "(the scene starts at rest and its particles move less than half the skin; tgv2d moves at full speed from "
             "the start); rates includes the kick-drift-kick integrator's "
             "continuity pass; reductions are the dt limits, the skin test and the stability check; what is left "
             "(other) is the loop's Python between the parts and the monitor's measures.", "",
             "| case | particles | fluid | ms per step | " + " | ".join(c for c, _ in COLUMNS) + " | other |",
             "|---|---|---|---|" + "---|" * (len(COLUMNS) + 1)]
    for name, n, nf, ms, shares, ran in rows:
        cells = [f"{100 * shares[c]:.1f}%" if ran[c] else "—" for c, _ in COLUMNS]
        lines.append(f"| {name} | {n:,} | {nf:,} | {ms:.1f} | " + " | ".join(cells)
                     + f" | {100 * max(0.0, 1 - sum(shares.values())):.1f}% |")
    REPORT.write_text("\n".join(lines) + "\n")
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
