"""Run by tests/test_backends.py with NUMBA_ENABLE_CUDASIM=1: each case on the CPU backend and on
the CUDA backend (simulated) side by side, a step at a time, comparing every particle field, the
owned-only outputs, the neighbour lists and the time after each step.  Prints one JSON line: per case,
the particle count, the largest relative difference of each field over the steps, and the first (step,
field) that differed (null: none).

    NUMBA_ENABLE_CUDASIM=1 python tests/backend_driver.py '[[CASE_FILE, STEPS, [KEY=VALUE, ...]], ...]'
    [--no-sync]

--no-sync: the CUDA backend never brings what the device wrote to the host (the control, which
must differ).
"""
import argparse
import json

import numpy as np


def relative(x, y):
    if x.shape != y.shape:
        return float("inf")
    x, y = x.astype(np.float64), y.astype(np.float64)
    scale = np.maximum(np.abs(x), np.abs(y))
    return float(np.max(np.abs(x - y)[scale > 0] / scale[scale > 0], initial=0.0))


def compare(case_file, steps, sets, no_sync):
    from mpsph.core.particles import FIELDS
    from mpsph.setup.case import load
    from mpsph.solver import backends
    from mpsph.solver.simulation import Simulation

    sims = [Simulation(load(case_file, [*sets, f"numerics.backend={b}"])) for b in backends.BACKENDS]
    if no_sync:
        sims[1].backend.to_host = lambda everything=False: None
    worst, first = {}, None
    for step in range(1, steps + 1):
        for sim in sims:
            if step == 2:
                sim.rebuild()      # new host arrays (a rebuild's): the device takes new copies
            sim.step()
            sim.sync(everything=True)
        cpu, gpu = sims
        pairs = [(f, getattr(cpu.p, f), getattr(gpu.p, f)) for f in FIELDS]
        pairs += [(f, getattr(cpu, f), getattr(gpu, f)) for f in ("curv", "gT", "vjump")]
        pairs += [(f"nl.{f}", getattr(cpu.nl, f), getattr(gpu.nl, f)) for f in ("start", "nbr", "n_near")]
        pairs += [("t", np.array(cpu.t), np.array(gpu.t))]
        for f, x, y in pairs:
            rel = relative(x, y)
            worst[f] = max(worst.get(f, 0.0), rel)
            if rel > 0 and first is None:
                first = [step, f]
    return {"n": int(sims[0].p.n), "backends": [s.backend.name for s in sims], "worst": worst, "first": first}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", type=json.loads)
    ap.add_argument("--no-sync", action="store_true")
    a = ap.parse_args()
    import numba
    assert numba.config.ENABLE_CUDASIM, "run with NUMBA_ENABLE_CUDASIM=1"
    print(json.dumps([[case, sets, compare(case, steps, sets, a.no_sync)] for case, steps, sets in a.cases]))


if __name__ == "__main__":
    main()
