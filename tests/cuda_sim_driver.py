"""Run by tests/test_cuda_stages.py with NUMBA_ENABLE_CUDASIM=1: a case for a few steps on the
CPU, where every stage, just before its CPU loop runs, is also launched as its CUDA kernel
(mpsph.cuda_stages, simulated) on device copies of its arguments; after both, every array of
the bundles the kernel had must equal the CPU's to the bit.  Prints one JSON line: per stage,
the launches and the arrays that differed.

    NUMBA_ENABLE_CUDASIM=1 python tests/cuda_sim_driver.py CASE STEPS [--set k=v ...] [--skip-last]

--skip-last launches every kernel over all its items but the last: the control, which must differ.
"""
import argparse
import json

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("steps", type=int)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--skip-last", action="store_true")
    a = ap.parse_args()

    import numba
    assert numba.config.ENABLE_CUDASIM, "run with NUMBA_ENABLE_CUDASIM=1"
    from mpsph import cuda_stages, scheme, stages
    from mpsph.case import load
    from mpsph.solver import Simulation

    report = {}

    def checked(st):
        if not hasattr(scheme, getattr(st.run, "__name__", "") + "_item"):
            return st                  # a host step between stages (the curvature passes' copy)

        def run(items, P, L, M, O):
            dev = [cuda_stages.device_bundle(b) for b in (P, L, M, O)]
            cuda_stages.launch(st.run, np.array(items[:-1] if a.skip_last else items), *dev)
            st.run(items, P, L, M, O)
            entry = report.setdefault(st.name, {"launches": 0, "items": 0, "differ": []})
            entry["launches"] += 1
            entry["items"] += int(items.shape[0])
            for cpu, gpu in zip((P, L, O), (dev[0], dev[1], dev[3])):
                for field, x, y in zip(cpu._fields, cpu, cuda_stages.host_arrays(gpu)):
                    if isinstance(x, np.ndarray) and not np.array_equal(x, y, equal_nan=True) \
                            and field not in entry["differ"]:
                        entry["differ"].append(field)
        return st._replace(run=run)

    sim = Simulation(load(a.case, a.sets))
    sim.stages = [checked(st) for st in sim.stages]
    sim.rate_stages = [st for st in sim.stages if not st.derived]
    stages.CONTINUITY = checked(stages.CONTINUITY)
    for _ in range(a.steps):
        sim.step()
    print(json.dumps(report))


if __name__ == "__main__":
    main()
