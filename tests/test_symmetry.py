"""Symmetry faces reflect the particles in front of them (mpsph.decomposition.halo): a box cut by
symmetry faces through which its flow is symmetric is exactly that part of the whole box, whose
flow it follows to rounding; a checkpoint of the dummy particles that stood behind symmetry faces
before is refused at a restart, with a line that says what to do."""
import h5py
import numpy as np
import pytest
from conftest import mpsph

from mpsph.io import checksum
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation


def _fluid_by_start(sim, offset=0.0):
    """The owned fluid's rows keyed by their starting positions less `offset` (rounded)."""
    f = np.flatnonzero(sim.p.kind[: sim.p.n_own] == 0)
    return {tuple(np.round(sim.p.x[i] - offset, 9)): int(sim.p.gid[i]) for i in f}


def _largest_gap(cut, whole, steps, offset=0.0):
    """Run both `steps` steps; the largest difference in x, v and T between each particle of the
    cut box and the particle of the whole box that started where it did (at its place + `offset`)."""
    start = _fluid_by_start(whole, offset)
    pairs = [(start[x], g) for x, g in _fluid_by_start(cut).items()]
    for _ in range(steps):
        whole.step()
        cut.step()
    assert whole.t == pytest.approx(cut.t, rel=1e-12)
    row_w = {int(g): i for i, g in enumerate(whole.p.gid[: whole.p.n_own])}
    row_c = {int(g): i for i, g in enumerate(cut.p.gid[: cut.p.n_own])}
    a = np.array([row_w[w] for w, _ in pairs])
    b = np.array([row_c[c] for _, c in pairs])
    shift = {"x": offset, "v": 0.0, "T": 0.0}
    return {k: float(np.abs(getattr(whole.p, k)[a] - shift[k] - getattr(cut.p, k)[b]).max()) for k in shift}


SEEDED = ["physics.Ra=2000", "initial.T_perturb=0.03", "numerics.kernel=wendland"]


@pytest.mark.slow
def test_the_2d_layer_between_symmetry_sides_is_half_the_periodic_box(case_path):
    """The roll cos(pi x) in a box of width 1 with symmetry sides against the periodic box of width
    2 that holds it twice (resolution 10, 200 steps, rolls growing): measured within 4e-15."""
    sets = SEEDED + ["geometry.resolution=10", "initial.T_mode=[1]"]
    whole = Simulation(load(case_path("benard2d_periodic"), sets))
    cut = Simulation(load(case_path("benard2d"), sets + [
        "geometry.size=[1.0,1.0]", 'boundary.x_lo={type="symmetry"}', 'boundary.x_hi={type="symmetry"}']))
    gap = _largest_gap(cut, whole, 200)
    assert all(v < 1e-12 for v in gap.values()), gap
    assert np.abs(whole.p.v[: whole.p.n_own]).max() > 1e-4      # the flow moves


@pytest.mark.slow
def test_the_3d_box_with_two_symmetry_axes_is_a_quarter_of_the_periodic_one(case_path):
    """cos(pi x) cos(pi z) in the unit cube with symmetry faces across x and z (edges where two
    reflections meet) against the box 2 x 1 x 2 periodic along x and z (resolution 8, 40 steps)."""
    sets = SEEDED + ["geometry.resolution=8", "initial.T_mode=[1,1]"]
    periodic = [f'boundary.{a}_{s}={{type="periodic"}}' for a in "xz" for s in ("lo", "hi")]
    symmetric = [f'boundary.{a}_{s}={{type="symmetry"}}' for a in "xz" for s in ("lo", "hi")]
    whole = Simulation(load(case_path("benard_cube"), sets + periodic + ["geometry.size=[2.0,1.0,2.0]"]))
    cut = Simulation(load(case_path("benard_cube"), sets + symmetric))
    gap = _largest_gap(cut, whole, 40)
    assert all(v < 1e-12 for v in gap.values()), gap


@pytest.mark.slow
def test_the_3d_drop_cut_through_its_centre_is_a_quarter_of_the_whole(case_path):
    """The migrating drop (droplet3d at resolution 8, 20 steps) in the quarter of its box that
    symmetry faces through its centre cut (the validation's quarter boxes) against the particles of
    the whole box in that quarter: its colour, curvature and Marangoni forces follow to rounding
    (measured 6e-15)."""
    sets = ["geometry.resolution=8"]
    whole = Simulation(load(case_path("droplet3d"), sets))
    cut = Simulation(load(case_path("droplet3d"), sets + ["geometry.size=[1.0,2.0,1.0]",
                                                         "geometry.drop.center=[0.0,1.0,0.0]"]))
    gap = _largest_gap(cut, whole, 20, offset=np.array([1.0, 0.0, 1.0]))
    assert all(v < 1e-10 for v in gap.values()), gap
    assert np.abs(whole.p.v[: whole.p.n_own]).max() > 1e-3      # the drop moves


@pytest.mark.slow
def test_a_checkpoint_with_dummies_behind_a_symmetry_face_is_refused(tmp_path, case_path):
    out = tmp_path / "o"
    args = ["run", case_path("droplet2d"), "--out", str(out), "--set", "geometry.resolution=8",
            "--set", "output.interval=0"]
    r = mpsph(0, args + ["--set", "run.max_steps=4"])
    assert r.returncode == 0, r.stderr
    path = sorted((out / "checkpoints").glob("ckpt_*.h5"))[-1]
    with h5py.File(path, "r+") as f:          # one wall particle made a dummy of the old kind
        d = f["particles"]["kind"]
        kind = d[:]
        kind[np.flatnonzero(kind == 1)[0]] = 2
        d[:] = kind
        d.attrs["checksum"] = np.uint64(checksum.partial(kind, 0) & checksum.MASK)
    r = mpsph(0, args + ["--set", "run.max_steps=8", "--restart", "latest"])
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "holds 1 dummy particles behind its symmetry faces" in line and "initial.from_checkpoint" in line
