"""How near `mpsph check`'s estimates come to what a run allocates and holds.

- Memory on one rank: check.memory against tracemalloc's peak over set-up, two steps and a
  neighbour rebuild (numpy's allocations; the old neighbour lists are alive during the rebuild).
- Owned and ghost particles of the busiest rank on 2 to 4 ranks: check.per_rank against real
  ranks (mpirun).
- Time a step: check.time_estimate (scaled from benchmarks/parts.py's runs, mpsph/app/step_costs.json)
  against runs at other resolutions than those it was measured at, on this machine.

    .venv/bin/python benchmarks/check_estimate.py      # writes docs/performance/check-estimate.md
"""
import json
import os
import platform
import subprocess
import sys
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "performance" / "check-estimate.md"
MEMORY_CASES = ["cavity2d", "tgv2d", "cavity3d", "droplet3d", "laplace3d"]
GHOST_CASES = ["cavity2d", "tgv2d", "laplace3d"]
RANKS = [2, 3, 4]
TIME_CASES = [
    ("cavity2d", 30),
    ("cavity2d", 80),
    ("tgv2d", 30),
    ("droplet2d", 24),
    ("laplace2d", 40),
    ("cavity3d", 16),
]
GHOST_CODE = ("import json; from mpi4py import MPI; from mpsph.setup.case import load; from "
              "mpsph.solver.simulation import Simulation; sim = Simulation(load({path!r})); rows = "
              "MPI.COMM_WORLD.gather((sim.p.n_own, sim.p.n_ghost), root=0); MPI.COMM_WORLD.Get_rank() == 0 "
              "and print(json.dumps(rows))")


def memory_rows():
    from mpsph.app import check
    from mpsph.initial import lattice
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    rows = []
    for name in MEMORY_CASES:
        case = load(ROOT / "cases" / f"{name}.toml")
        Simulation(case).step()            # compile outside the trace
        tracemalloc.start()
        sim = Simulation(case)
        sim.step()
        sim.step()
        sim.rebuild()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        est = sum(check.memory(case, 1, lattice.kind_counts(case))[0].values())
        rows.append((name, sim.p.n_own, est / 2**20, peak / 2**20, est / peak))
        print(rows[-1], flush=True)
    return rows


def ghost_rows():
    from mpsph.app import check
    from mpsph.setup.case import load
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "NUMBA_NUM_THREADS": "1"}
    rows = []
    for name in GHOST_CASES:
        path = str(ROOT / "cases" / f"{name}.toml")
        for n in RANKS:
            r = subprocess.run(
                [
                    "mpirun",
                    "--oversubscribe",
                    "-n",
                    str(n),
                    sys.executable,
                    "-c",
                    GHOST_CODE.format(path=path),
                ],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            own, ghosts = max(json.loads(r.stdout.strip().splitlines()[-1]), key=sum)
            e_own, e_ghosts = check.per_rank(load(path), n)
            rows.append((name, n, own, e_own, ghosts, e_ghosts))
            print(rows[-1], flush=True)
    return rows


def time_rows():
    from mpsph.app import check
    from mpsph.initial import lattice
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from parts import measure
    rows = []
    for name, res in TIME_CASES:
        case, s = measure(name, res)
        est = check.time_estimate(case, 1, lattice.kind_counts(case))[0]
        rows.append((name, res, s["fluid_particles"], 1e3 * est, 1e3 * s["wall_time_s"] / s["steps"]))
        print(rows[-1], flush=True)
    return rows


def main():
    mem, gh, tm = memory_rows(), ghost_rows(), time_rows()
    lines = ["# How near `mpsph check`'s estimates come", "",
             "Regenerate: `.venv/bin/python benchmarks/check_estimate.py`", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python "
             f"{platform.python_version()}.", "",
             "## Memory on one rank", "",
             "check.memory against tracemalloc's peak (numpy's allocations) over set-up, two steps and a "
             "neighbour rebuild, during which the old lists are still alive.", "",
             "| case | particles | estimate (MB) | measured peak (MB) | estimate / measured "
             "|", "|---|---|---|---|---|"]
    lines += [f"| {n} | {p:,} | {e:.1f} | {m:.1f} | {r:.2f} |" for n, p, e, m, r in mem]
    worst = max(abs(r[4] - 1) for r in mem)
    lines += ["", f"Largest deviation: {100 * worst:.0f}% (tests/test_check.py allows 25%).", "",
              "## Owned and ghost particles of the busiest rank", "",
              "check.per_rank (recursive bisection of a uniform box) against real ranks.", "",
              "| case | ranks | owned | estimated | ghosts | estimated | ghost error "
              "|", "|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {k} | {o:,} | {eo:,.0f} | {g:,} | {eg:,.0f} | {100 * (eg / g - 1):+.1f}% |"
              for n, k, o, eo, g, eg in gh]
    worst = max(abs(r[5] / r[4] - 1) for r in gh)
    lines += ["", f"Largest ghost error: {100 * worst:.1f}% (tests/test_check.py allows 15%).", "",
              "## Time a step", "",
              "check.time_estimate, scaled from the runs of benchmarks/parts.py (mpsph/app/step_costs.json) "
              "by fluid particles, neighbours and curvature passes, against 20 steps after a warm-up at "
              "another resolution than the one measured, one thread, in one process; both on this machine, "
              "which other work may share.", "",
              "| case | resolution | fluid | estimate (ms a step) | measured (ms a step) | estimate / "
              "measured |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {n} | {r} | {f:,} | {e:.2f} | {m:.2f} | {e / m:.2f} |" for n, r, f, e, m in tm]
    worst = max(abs(r[3] / r[4] - 1) for r in tm)
    lines += ["", f"Largest deviation: {100 * worst:.0f}%.", ""]
    REPORT.write_text("\n".join(lines))
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
