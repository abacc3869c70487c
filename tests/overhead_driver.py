"""Run by tests/test_overhead.py with NUMBA_ENABLE_CUDASIM=1: what a step and a rebuild on the CUDA
backend ask of the device (mpsph.gpu.stages.COUNTS: kernel launches, device allocations,
host-to-device copies, blocking reads back, waits), per case.  Prints one JSON line: a list, per
case in order, of the counts of a step (the most over the steps that did not rebuild), and those of one
rebuild.

    NUMBA_ENABLE_CUDASIM=1 python tests/overhead_driver.py '[[CASE_FILE, STEPS, [KEY=VALUE, ...]], ...]'
"""
import argparse
import json


def measure(case_file, steps, sets):
    from mpsph.gpu import stages as cuda_stages
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation

    counts = cuda_stages.COUNTS
    sim = Simulation(load(case_file, [*sets, "numerics.backend=cuda"]))
    for _ in range(2):          # the first steps: the rates' first evaluation, the kernels' types
        sim.step()
    per_step = []
    for _ in range(steps):
        before, rebuilds = dict(counts), sim.rebuilds
        sim.step()
        if sim.rebuilds == rebuilds:
            per_step.append({k: counts[k] - before[k] for k in counts})
    if not per_step:
        raise SystemExit(f"{case_file}: every one of the {steps} steps rebuilt; take a larger numerics.skin")
    step = {k: max(s[k] for s in per_step) for k in counts}
    before = dict(counts)
    sim.rebuild()
    rebuild = {k: counts[k] - before[k] for k in counts}
    return {"n": int(sim.p.n), "step": step, "rebuild": rebuild}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", type=json.loads)
    a = ap.parse_args()
    import numba
    assert numba.config.ENABLE_CUDASIM, "run with NUMBA_ENABLE_CUDASIM=1"
    print(json.dumps([measure(*c) for c in a.cases]))


if __name__ == "__main__":
    main()
