"""The determinism contract (docs/model.md §7): results do not depend on where particles are stored
or on when the derived fields are refreshed for an output or a measure, and neighbour lists are
complete and in canonical order (global cell, then global id)."""
import numpy as np
import pytest

from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation


def by_gid(sim, name):
    p = sim.p
    a = getattr(p, name)[: p.n_own]
    return a[np.argsort(p.gid[: p.n_own])]


@pytest.mark.parametrize("case,sets", [
    ("cavity2d", ["geometry.resolution=20"]),
    ("tgv2d", ["geometry.resolution=24"]),
    ("cavity3d", ["geometry.resolution=10"]),
])
@pytest.mark.slow
def test_storage_order_does_not_change_any_bit(case, sets, case_path):
    c = load(case_path(case), sets)
    a = Simulation(c)                     # stored in spatial order, re-sorted at every rebuild
    b = Simulation(c, reorder=False)      # stored in a random order that it keeps
    perm = np.random.default_rng(7).permutation(b.p.n_own)
    b.p.keep_owned(perm)
    b._alloc_owned()
    b.rebuild()
    for _ in range(60):
        a.step()
        b.step()
    assert a.t == b.t
    for name in ("x", "v", "rho", "T", "p", "V"):
        fa, fb = by_gid(a, name), by_gid(b, name)
        bad = np.flatnonzero(np.any((fa != fb).reshape(len(fa), -1), axis=1))
        assert bad.size == 0, f"{case}: field {name} differs first at gid {by_gid(a, 'gid')[bad[0]]}"


def test_neighbour_list_complete_and_canonical(case_path):
    c = load(case_path("tgv2d"), ["geometry.resolution=30"])
    sim = Simulation(c)
    for _ in range(80):
        sim.step()
    sim.rebuild()
    p, nl = sim.p, sim.nl
    x = p.x
    cell = np.floor((x - sim.grid.origin[:2]) / sim.grid.cell).astype(np.int64)
    lin = cell[:, 0] + sim.grid.dims[0] * cell[:, 1]
    for i in range(0, p.n_own, 7):
        r = np.linalg.norm(x - x[i], axis=1)
        expect = set(np.flatnonzero((r < sim.radius) & (np.arange(p.n) != i)))
        got = nl.nbr[nl.start[i]:nl.start[i + 1]]
        assert set(got) == expect
        key = lin[got] * (p.gid.max() + 1) + p.gid[got]
        assert np.all(np.diff(key) > 0), "neighbours not in (cell, gid) order"


def test_near_lists_are_the_pairs_within_the_support_in_list_order(case_path):
    """The number density lists, for each fluid particle, the neighbours within the kernel's
    support (L.near), which every later pass of the evaluation takes without testing: they must
    be exactly the listed pairs closer than the support, in the list's order, at the positions of
    the evaluation (here after particles have moved since the lists were built)."""
    sim = Simulation(load(case_path("cavity2d"), ["geometry.resolution=30", "numerics.integrator=kdk"]))
    for _ in range(40):
        sim.step()
    sim.state_changed()
    sim.evaluate()
    p, nl = sim.p, sim.nl
    skin = 0
    for i in sim.fluid:
        listed = nl.nbr[nl.start[i]:nl.start[i + 1]]
        r2 = np.sum((p.x[listed] - p.x[i]) ** 2, axis=1)
        want = listed[r2 < sim.r2max]
        skin += listed.size - want.size
        assert np.array_equal(nl.near[nl.start[i]:nl.start[i] + nl.n_near[i]], want), i
    assert skin > 0            # the lists hold skin pairs, so the test has something to drop


def test_exact_sum_is_exact_and_the_same_however_the_rows_are_split():
    """decomposition.comm.exact_sum: the correctly rounded exact sum (against fractions), over
    values of 60 decades, subnormals and zeros included, and the same bits whether the rows sit
    on one rank or are cut anywhere among several (as allgather would hand them over)."""
    from fractions import Fraction

    from mpsph.decomposition.comm import _UNIT, _exact_columns

    class OneRank:
        def Get_size(self):
            return 1

    from mpsph.decomposition.comm import exact_sum
    rng = np.random.default_rng(5)
    a = rng.standard_normal((20000, 2)) * 10.0 ** rng.integers(-30, 30, (20000, 2))
    a[:5, 0] = [5e-324, -5e-324, 1e-310, 0.0, -0.0]
    exact = [sum(Fraction(float(v)) for v in a[:, k]) for k in range(2)]
    got = exact_sum(OneRank(), a)
    assert [float(x) for x in exact] == got.tolist()
    whole = _exact_columns(a)
    assert [Fraction(t, 2**_UNIT) for t in whole] == exact
    for cut in (1, 777, 19999):
        parts = [_exact_columns(a[:cut]), _exact_columns(a[cut:])]
        assert [p + q for p, q in zip(*parts)] == whole
    assert exact_sum(OneRank(), a[:, 0]) == got[0]


@pytest.mark.parametrize("sets", [["numerics.integrator=kdk"], []])
def test_a_refresh_between_steps_changes_no_bit(case_path, sets):
    """An output or a measure refreshes the derived fields between steps (after kick-drift-kick's
    last kick has changed v and T, which the walls' fields follow); the run refreshed every third
    step is bitwise the run never refreshed."""
    c = load(case_path("cavity2d"), ["geometry.resolution=16", *sets])
    a, b = Simulation(c), Simulation(c)
    for k in range(60):
        a.step()
        b.step()
        if k % 3 == 0:
            b.refresh()
    for name in ("x", "v", "rho", "T"):
        assert np.array_equal(by_gid(a, name), by_gid(b, name)), name
