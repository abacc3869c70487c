"""Run under mpirun by tests/test_parallel.py: a case for N steps, then every owned particle's
fields gathered to rank 0 in global-id order and saved (npz), with the summary.

    mpirun -n R python tests/mpi_driver.py CASE STEPS OUT.npz [--set k=v ...] [--bad-start [--rebalance-now]]
        [--fail-rank R --fail-step S]
    mpirun -n R python tests/mpi_driver.py --plan PLAN.json

A plan is a JSON list of such argument lists, run one after the other in the same processes: a
process's start (imports, MPI, numba's cache) costs more than most of the runs a test compares.
"""
import argparse
import faulthandler
import json
import signal
import sys
import time

import numpy as np


def parser():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("steps", type=int)
    ap.add_argument("out")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--bad-start", action="store_true", help="start from a lopsided partition")
    ap.add_argument("--rebalance-now", action="store_true", help="rebalance before the first step")
    ap.add_argument("--every", type=int, default=0, help="also save the fields every this many steps")
    ap.add_argument("--fail-rank", type=int, default=-1)
    ap.add_argument("--fail-step", type=int, default=-1)
    return ap


def main():
    argv = sys.argv[1:]
    if argv[:1] == ["--plan"] and len(argv) == 2:
        with open(argv[1]) as f:
            runs = [parser().parse_args(r) for r in json.load(f)]
    else:
        runs = [parser().parse_args(argv)]
    faulthandler.register(signal.SIGUSR2, all_threads=True)   # as mpsph: conftest.finish asks for stacks

    from mpi4py import MPI

    from mpsph.decomposition.comm import run_collectively
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation

    def body(a):
        comm = MPI.COMM_WORLD
        case = load(a.case, a.sets)
        boxes = None
        if a.bad_start and comm.Get_size() > 1:
            grid = Simulation.partition_grid_of(case)
            boxes = np.zeros((comm.Get_size(), 2, 3), dtype=np.int64)
            boxes[:, 1] = grid.dims
            # rank 0 gets all but the last cell columns, the others share those
            cut = grid.dims[0] - comm.Get_size() + 1
            boxes[0, 1, 0] = cut
            for r in range(1, comm.Get_size()):
                boxes[r, 0, 0] = cut + r - 1
                boxes[r, 1, 0] = cut + r
        sim = Simulation(case, boxes=boxes)
        first_imbalance = sim.balance.measure(sim.p)
        if a.rebalance_now:
            sim.rebalance()
        snaps = {}

        def snapshot(tag):
            sim.sync()          # the host's fields current (a backend on a GPU)
            p, n = sim.p, sim.p.n_own
            parts = comm.gather((p.gid[:n], p.x[:n], p.v[:n], p.T[:n], p.rho[:n]), root=0)
            if comm.Get_rank() == 0:
                gid = np.concatenate([q[0] for q in parts])
                o = np.argsort(gid)
                snaps[f"{tag}gid"] = gid[o]
                for k, name in enumerate(("x", "v", "T", "rho"), start=1):
                    snaps[f"{tag}{name}"] = np.concatenate([q[k] for q in parts])[o]

        for k in range(a.steps):
            if comm.Get_rank() == a.fail_rank and k == a.fail_step:
                raise RuntimeError(f"injected failure at step {k} at unix time {time.time():.3f}")
            sim.step()
            if a.every and sim.step_count % a.every == 0 and sim.step_count < a.steps:
                snapshot(f"s{sim.step_count}_")
        snapshot("")
        imb = sim.balance.measure(sim.p)
        if comm.Get_rank() == 0:
            np.savez(a.out, t=sim.t, steps=sim.step_count, imbalance_start=first_imbalance,
                     imbalance_end=imb, rebalances=sim.balance.rebalances, rebuilds=sim.rebuilds, **snaps)
        return 0

    for a in runs:
        code = run_collectively(body, a)
        if code:
            sys.exit(code)
    sys.exit(0)


if __name__ == "__main__":
    main()
