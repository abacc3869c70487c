"""Strong scaling over ranks (one numba thread each), halo sizes and communication share, and a
weak-scaling model to 1024 ranks built from the measured halo volume and message counts.

    .venv/bin/python benchmarks/scaling.py            # -> docs/performance/scaling.md

Each configuration is one `mpirun -n P` process group that builds the scene, takes warm-up steps,
then times `steps` steps; figures are medians over `--repeats` launches.  Ranks beyond the
machine's cores are oversubscribed and marked so.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "scaling.md"
SCENES = [("cavity2d 1/200", "cavity2d", ["geometry.resolution=200", "parallel.rebalance_every=0"], 30),
          ("cavity3d 1/37", "cavity3d", ["geometry.resolution=37", "parallel.rebalance_every=0"], 6)]
# the network of the model: a typical InfiniBand HDR/EDR cluster
LATENCY_S = 1.5e-6
BANDWIDTH_BPS = 12.5e9          # 100 Gb/s per node link
PACK_BPS = 5e9                  # pack/unpack of halo rows, memory bound


def one(case, steps, sets):
    from mpi4py import MPI

    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    comm = MPI.COMM_WORLD
    c = load(str(ROOT / "cases" / f"{case}.toml"), sets)
    sim = Simulation(c)
    for _ in range(3):
        sim.step()
    comm.Barrier()
    sim.halo.comm_time = 0.0
    sim.halo.messages = 0
    rebuilds0 = sim.rebuilds
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    comm.Barrier()
    wall = time.perf_counter() - t0
    mine = dict(own=int(sim.p.n_own), ghosts=int(sim.p.n_ghost), fluid=int(sim.fluid.size),
                comm=sim.halo.comm_time, messages=sim.halo.messages, partners=len(sim.halo.partners))
    rows = comm.gather(mine, root=0)
    if comm.Get_rank() == 0:
        print(json.dumps(dict(wall=wall, steps=steps, ranks=comm.Get_size(), per_rank=rows,
                              rebuilds=sim.rebuilds - rebuilds0,
                              fluid_total=sum(r["fluid"] for r in rows))))


def launch(n, case, steps, sets):
    env = dict(
        os.environ,
        NUMBA_NUM_THREADS="1",
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_rmaps_base_oversubscribe="1",
        OMPI_MCA_btl_vader_single_copy_mechanism="none",
    )
    cmd = [
        "mpirun",
        "--oversubscribe",
        "-n",
        str(n),
        sys.executable,
        __file__,
        "--one",
        case,
        str(steps),
        *sets,
    ]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1200)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs="+", help=argparse.SUPPRESS)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    if a.one:
        case, steps, *sets = a.one
        return one(case, int(steps), sets)
    cores = len(os.sched_getaffinity(0))
    results = {}
    for label, case, sets, steps in SCENES:
        # interleaved (1, 2, 3, 4, 1, 2, ...), so that every rank count sees the same machine
        # weather; speed-ups are medians of the ratios within each round
        rounds = [{n: launch(n, case, steps, sets) for n in a.ranks} for _ in range(a.repeats)]
        for n in a.ranks:
            runs = [rd[n] for rd in rounds]
            med = sorted(runs, key=lambda r: r["wall"])[len(runs) // 2]
            med["wall_median"] = statistics.median(r["wall"] for r in runs)
            med["wall_min"] = min(r["wall"] for r in runs)
            med["wall_max"] = max(r["wall"] for r in runs)
            med["speedup"] = statistics.median(rd[a.ranks[0]]["wall"] / rd[n]["wall"] for rd in rounds)
            results[(label, n)] = med
            print(f"{label:16s} {n} ranks: {med['wall_median'] / steps * 1e3:8.1f} ms/step, "
                  f"speed-up {med['speedup']:.2f}", flush=True)
    write(results, cores, sys.argv[1:])


def write(results, cores, argv):
    lines = [
        "# Parallel scaling",
        "",
        "Regenerate: `" + " ".join([".venv/bin/python", "benchmarks/scaling.py"] + list(argv)) + "`",
        "",
        f"Machine: {platform.node()}, {cores} cores, Open MPI shared memory; one numba thread per "
        "rank; launches interleaved over the rank counts, time per step the median of the launches "
        "(min-max in brackets), speed-up the median of the per-round ratios to one rank. Rows with "
        "more ranks than cores are oversubscribed: their time is not a scaling figure.",
        "",
        "## Strong scaling",
        "",
        "| scene | ranks | fluid particles | ms/step (min-max) | speed-up | efficiency | halo particles "
        "per rank (mean, max) | partners | comm share |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    model_rows = {}
    for (label, n), r in results.items():
        speed = r["speedup"]
        ghosts = [q["ghosts"] for q in r["per_rank"]]
        comm_share = max(q["comm"] for q in r["per_rank"]) / r["wall"]
        over = " (oversubscribed)" if n > cores else ""
        lines.append(f"| {label} | {n}{over} | {r['fluid_total']} | "
                     f"{r['wall_median'] / r['steps'] * 1e3:.1f} "
                     f"({r['wall_min'] / r['steps'] * 1e3:.1f}-{r['wall_max'] / r['steps'] * 1e3:.1f}) | "
                     f"{speed:.2f} | {100 * speed / n:.0f}% | {statistics.mean(ghosts):.0f}, {max(ghosts)} | "
                     f"{max(q['partners'] for q in r['per_rank'])} | {100 * comm_share:.1f}% |")
        model_rows[(label, n)] = r
    # weak-scaling model for the 3D Benard scene at 1e6 particles per rank
    base3 = results[("cavity3d 1/37", 1)]
    t_particle = (
        base3["wall_median"] / base3["steps"] / base3["fluid_total"]
    )  # s per fluid particle-step, 1 core
    n_rank = 1e6
    side = n_rank ** (1 / 3)                 # particles along a cubic subdomain edge
    width = 4.25                             # halo width in particle spacings (support 4 dx + skin)
    ghosts = (side + 2 * width) ** 3 - side**3
    rebuild_every = 6  # steps between neighbour rebuilds (measured: cavity at steady state)
    record_cols = 4 * 3 + 10                 # a whole particle record, sent at each rebuild
    cols_per_step = 2 * ((2 * 3 + 2) + 1 + (3 + 4)) + record_cols / rebuild_every
    bytes_per_step = ghosts * cols_per_step * 8
    partners = 26
    msgs_per_step = partners * 2 * 3
    allreduces = 4
    threads = 16
    t_comp = t_particle * n_rank / threads
    t_comm = (msgs_per_step * LATENCY_S + bytes_per_step / BANDWIDTH_BPS + 2 * bytes_per_step / PACK_BPS
              + allreduces * 10 * 2 * LATENCY_S)
    eff = t_comp / (t_comp + t_comm)
    r2 = results[("cavity3d 1/37", 2)]
    ghosts_2 = statistics.mean(q["ghosts"] for q in r2["per_rank"])
    layers = 37 + 2 * 4                      # fluid plus four wall layers each side
    predicted_2 = width * layers**2
    lines += ["", "## Weak scaling to 1024 ranks (model)", "",
              "The 3D Bénard scene at 10^6 fluid particles per rank, one rank per 16-core socket (16 numba "
              f"threads), on a network of {LATENCY_S * 1e6:.1f} µs latency and {BANDWIDTH_BPS / 1e9:.1f} "
              "GB/s per link (InfiniBand EDR/HDR class). Per step and rank:", "",
              f"- compute: {t_particle * 1e6:.2f} µs per fluid-particle step on one core (measured above, "
              f"cavity3d, 1 rank), so {t_comp * 1e3:.0f} ms on 16 threads for 10^6 particles (threads "
              "assumed to scale; the CPU report measures them);",
              f"- halo: a cubic subdomain of {side:.0f}^3 particles with a {width} dx halo holds "
              f"{ghosts:.3g} ghosts; {cols_per_step:.1f} float64 columns travel per ghost per step (two "
              f"evaluations of three updates, 32, and a whole {record_cols}-column record every "
              f"{rebuild_every} steps at the neighbour rebuild), {bytes_per_step / 1e6:.0f} MB per step: "
              f"{bytes_per_step / BANDWIDTH_BPS * 1e3:.1f} ms on the wire and "
              f"{2 * bytes_per_step / PACK_BPS * 1e3:.1f} ms to pack and unpack at {PACK_BPS / 1e9:.0f} "
              "GB/s;",
              f"- messages: {partners} partners x 6 updates = {msgs_per_step} per step, "
              f"{msgs_per_step * LATENCY_S * 1e3:.2f} ms of latency; 4 allreductions (dt, rebuild, "
              "stability) of log2(1024) = 10 stages each;",
              "- the halo volume per rank does not grow with the rank count (neighbours only), so the "
              "predicted weak-scaling efficiency at 1024 ranks is t_comp / (t_comp + t_comm) = "
              f"**{100 * eff:.1f}%** (target 80%).", "",
              "Check of the halo model against the measurement: the 2-rank cavity3d run has one cut plane "
              f"of {layers}^2 particle columns (fluid and walls); a {width} dx halo predicts "
              f"{predicted_2:.0f} ghosts per rank, measured {ghosts_2:.0f} (the cut falls between partition "
              "cells, a quarter neighbour cell wide).", ""]
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text("\n".join(lines))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
