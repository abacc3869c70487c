"""`mpsph check`: the particle counts are those of the lattice a run builds, the step count is
the one a run takes where dt is known in advance, the memory estimates are near what the
solver allocates and what the CUDA backend copies to the GPU, and the time estimate scales the
measured runs of mpsph/app/step_costs.json by particles, neighbours and curvature passes."""
import tracemalloc

import numpy as np
import pytest
from conftest import CASES, run_cli

from mpsph.app import check
from mpsph.core.particles import FLUID, WALL
from mpsph.initial import lattice
from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation


@pytest.mark.slow
def test_the_readme_command_prints_every_figure():
    r = run_cli(["check", str(CASES / "cavity3d.toml"), "--ranks", "64", "--set", "geometry.resolution=100"],
                timeout=120)
    assert r.returncode == 0 and not r.stderr, r.stderr
    out = r.stdout
    for part in ("sound speed c = 3.16228", "h = 0.015", "dt limits", "(binds)", "viscous", "diffusion",
                 "particles: 1,191,016: fluid 1,000,000, wall 191,016", "on 64 ranks",
                 "memory about", "steps to run.end_time = 40: "
                                 "about", "field files", "ms a step on the busiest rank",
                 "scaled from cavity3d at resolution"):
        assert part in out, (part, out)


@pytest.mark.parametrize("name", sorted(check.step_costs()["cases"]))
def test_the_time_estimate_of_a_measured_case_is_its_measurement(name):
    """Every case benchmarks/parts.py measured, at the resolution, kernel and density it measured:
    the estimate is the time it took, part by part (one rank)."""
    r = check.step_costs()["cases"][name]
    measured = [f"geometry.resolution={r['resolution']}", f"numerics.kernel={r['kernel']}",
                f"numerics.density={r['density']}"]
    case = load(CASES / f"{name}.toml", measured)
    step, parts, ref, _ = check.time_estimate(case, 1, lattice.kind_counts(case))
    assert ref == f"{name} at resolution {r['resolution']}"
    assert step == pytest.approx(1e-6 * r["us_per_step"], rel=1e-9)
    assert set(parts) == set(r["us_per_particle_step"])


def test_the_time_estimate_scales_by_particles_neighbours_and_passes():
    costs = {
        "machine": "m",
        "cases": {
            "a": {
                "flow": "drop",
                "dim": 2,
                "resolution": 20,
                "fluid": 1000,
                "walls": 0,
                "neighbours": 40.0,
                "curvature_passes": 1,
                "us_per_step": 0.0,
                "us_per_particle_step": {"rates": 2.0, "interface": 1.0, "updates": 0.5},
            }
        },
    }
    case = load(CASES / "laplace2d.toml", ["geometry.resolution=20", "numerics.curvature_passes=4"])
    counts = lattice.kind_counts(case)
    nbr = check.neighbours_per_particle(case, counts) / 40.0
    step, parts, ref, machine = check.time_estimate(case, 1, counts, costs)
    n = counts["fluid"]
    assert ref == "a at resolution 20" and machine == "m"
    assert parts == pytest.approx(
        {"rates": 2e-6 * n * nbr, "interface": 1e-6 * n * nbr * 6 / 3, "updates": 0.5e-6 * n}
    )
    on4 = check.time_estimate(case, 4, counts, costs)[0]
    assert on4 == pytest.approx(step * check.per_rank(case, 4)[0] / sum(counts.values()))
    assert (
        check.time_estimate(load(CASES / "cavity2d.toml"), 1, counts, costs) is None
    )  # no natural convection measured


@pytest.mark.parametrize("name", sorted(p.stem for p in CASES.glob("*.toml")))
@pytest.mark.slow
def test_counts_are_those_of_the_built_lattice(name):
    case = load(CASES / f"{name}.toml")
    p = lattice.build(case)
    counts = lattice.kind_counts(case)
    kinds = {"fluid": FLUID, "wall": WALL}
    assert counts == {k: int(np.count_nonzero(p.kind == v)) for k, v in kinds.items()}
    (ambient, drop), exact = lattice.phase_counts(case)
    assert exact
    fluid = p.kind == FLUID
    assert (ambient, drop) == (
        int(np.count_nonzero(fluid & (p.phase == 0))),
        int(np.count_nonzero(p.phase == 1)),
    )


@pytest.mark.slow
def test_steps_are_those_of_a_run_with_a_fixed_dt():
    """Conduction: particles at rest, dt is the diffusion limit from the first step on."""
    case = load(CASES / "conduction2d.toml")
    expect = next(line for line in check.report(case) if line.startswith("steps"))
    s = run(case, progress=False)
    assert f"about {s['steps']:,} at dt" in expect, (expect, s["steps"])


@pytest.mark.parametrize("name,sets", [("tgv2d", []), ("cavity3d", ["geometry.resolution=14"])])
def test_memory_estimate_within_25_percent_of_the_allocated_peak(name, sets):
    """Set-up, two steps and a neighbour rebuild (while the old lists are alive), as traced by
    tracemalloc (numpy's allocations), against check.memory on one rank."""
    case = load(CASES / f"{name}.toml", sets)
    Simulation(case).step()                 # compile the kernels outside the trace
    tracemalloc.start()
    try:
        sim = Simulation(case)
        sim.step()
        sim.step()
        sim.rebuild()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    parts, own, ghosts = check.memory(case, 1, lattice.kind_counts(case))
    assert own == pytest.approx(sim.p.n_own)
    assert ghosts == pytest.approx(sim.p.n_ghost, rel=0.15)
    assert sum(parts.values()) == pytest.approx(peak, rel=0.25)


@pytest.mark.parametrize("name,sets", [("cavity3d", ["geometry.resolution=24"]), ("droplet2d", [])])
def test_gpu_memory_estimate_within_8_percent_of_the_backends_arrays(name, sets):
    """check.device_memory against the arrays the CUDA backend copies to the GPU (every array of
    the stages' and the updates' bundles, once, and their item rows, mpsph.solver.backends), on one rank;
    the estimate counts every owned particle as deep inside the box, so it is high by the boundary's
    share."""
    case = load(CASES / f"{name}.toml", sets)
    sim = Simulation(case)
    P, L, _, O = sim.bundles()
    arrays = {id(a): a for b in (P, L, O, sim.update_arrays()) for a in b if hasattr(a, "nbytes")}
    held = sum(a.nbytes for a in arrays.values()) + sim.fluid.nbytes + sim.walls.nbytes + sim.owned.nbytes
    assert check.device_memory(case, 1, lattice.kind_counts(case)) == pytest.approx(held, rel=0.08)


def test_ghosts_of_a_split_box_are_a_neighbour_radius_deep():
    """Two ranks cut a closed 2D box in half along x: the busiest rank's ghosts are a slab one
    neighbour radius wide across the whole height, walls included."""
    case = load(CASES / "cavity2d.toml")
    own, ghosts = check.per_rank(case, 2)
    height = (case.size[1] + 2 * case.n_layers * case.dx) / case.dx
    radius = (case.support + case.model.numerics.skin * case.dx) / case.dx
    assert own == pytest.approx(sum(lattice.kind_counts(case).values()) / 2)
    assert ghosts == pytest.approx(height * radius)


@pytest.mark.parametrize("name,ranks", [("cavity2d", 3), ("tgv2d", 2)])
@pytest.mark.slow
def test_owned_and_ghosts_on_real_ranks_are_near_the_estimate(name, ranks):
    """Real ranks: the busiest rank's owned and ghost particles against the bisected-box
    estimate (measured here: within 9.3% on 2-4 ranks of cavity2d, tgv2d and laplace3d)."""
    import json

    from conftest import mpirun
    path = str(CASES / f"{name}.toml")
    code = ("import json; from mpi4py import MPI; from mpsph.setup.case import load; from "
            f"mpsph.solver.simulation import Simulation; sim = Simulation(load({path!r})); rows = "
            "MPI.COMM_WORLD.gather((sim.p.n_own, sim.p.n_ghost), root=0); MPI.COMM_WORLD.Get_rank() == 0 "
            "and print(json.dumps(rows))")
    r = mpirun(ranks, ["-c", code], timeout=120)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout.strip().splitlines()[-1])
    own, ghosts = max(rows, key=sum)
    est_own, est_ghosts = check.per_rank(load(path), ranks)
    assert own == pytest.approx(est_own, rel=0.1) and ghosts == pytest.approx(est_ghosts, rel=0.15), (
        rows,
        est_own,
        est_ghosts,
    )
