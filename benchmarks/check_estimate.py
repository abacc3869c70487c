"""How near `mpsph check`'s estimates come to what a run allocates and holds.

- Memory on one rank: check.memory against tracemalloc's peak over set-up, two steps and a
  neighbour rebuild (numpy's allocations; the old neighbour lists are alive during the rebuild).
- Owned and ghost particles of the busiest rank on 2 to 4 ranks: check.per_rank against real
  ranks (mpirun).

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
GHOST_CODE = ("import json; from mpi4py import MPI; from mpsph.case import load; from mpsph.solver import Simulation; "
              "sim = Simulation(load({path!r})); "
              "rows = MPI.COMM_WORLD.gather((sim.p.n_own, sim.p.n_ghost), root=0); "
              "MPI.COMM_WORLD.Get_rank() == 0 and print(json.dumps(rows))")


def memory_rows():
    from mpsph import check, geometry
    from mpsph.case import load
    from mpsph.solver import Simulation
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
        est = sum(check.memory(case, 1, geometry.kind_counts(case))[0].values())
        rows.append((name, sim.p.n_own, est / 2**20, peak / 2**20, est / peak))
        print(rows[-1], flush=True)
    return rows


def ghost_rows():
    from mpsph import check
    from mpsph.case import load
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "NUMBA_NUM_THREADS": "1"}
    rows = []
    for name in GHOST_CASES:
        path = str(ROOT / "cases" / f"{name}.toml")
        for n in RANKS:
            r = subprocess.run(["mpirun", "--oversubscribe", "-n", str(n), sys.executable, "-c",
                                GHOST_CODE.format(path=path)], env=env, capture_output=True, text=True, check=True)
            own, ghosts = max(json.loads(r.stdout.strip().splitlines()[-1]), key=sum)
            e_own, e_ghosts = check.per_rank(load(path), n)
            rows.append((name, n, own, e_own, ghosts, e_ghosts))
            print(rows[-1], flush=True)
    return rows


def main():
    mem, gh = memory_rows(), ghost_rows()
    lines = ["# How near `mpsph check`'s estimates come", "",
             "Regenerate: `.venv/bin/python benchmarks/check_estimate.py`", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}.", "",
             "## Memory on one rank", "",
             "check.memory against tracemalloc's peak (numpy's allocations) over set-up, two steps and a "
             "neighbour rebuild, during which the old lists are still alive.", "",
             "| case | particles | estimate (MB) | measured peak (MB) | estimate / measured |", "|---|---|---|---|---|"]
    lines += [f"| {n} | {p:,} | {e:.1f} | {m:.1f} | {r:.2f} |" for n, p, e, m, r in mem]
    worst = max(abs(r[4] - 1) for r in mem)
    lines += ["", f"Largest deviation: {100 * worst:.0f}% (tests/test_check.py allows 25%).", "",
              "## Owned and ghost particles of the busiest rank", "",
              "check.per_rank (recursive bisection of a uniform box) against real ranks.", "",
              "| case | ranks | owned | estimated | ghosts | estimated | ghost error |", "|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {k} | {o:,} | {eo:,.0f} | {g:,} | {eg:,.0f} | {100 * (eg / g - 1):+.1f}% |"
              for n, k, o, eo, g, eg in gh]
    worst = max(abs(r[5] / r[4] - 1) for r in gh)
    lines += ["", f"Largest ghost error: {100 * worst:.1f}% (tests/test_check.py allows 15%).", ""]
    REPORT.write_text("\n".join(lines))
    print(f"wrote {REPORT}")


if __name__ == "__main__":
    main()
