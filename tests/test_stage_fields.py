"""What each stage reads at its neighbours and what it writes, found by running it, against what
it declares (mpsph.solver.stages.Stage.reads and .writes), from which the halo plan is derived:
a field read at neighbours but not declared would be stale on the ghosts, one declared but not
read costs an exchange.

Read at neighbours: the stage's results change when that field's ghost rows alone are changed
(periodic cases, whose ghosts on one rank are the images of particles near the periodic faces;
with walls across them); for the walls stage, whose neighbours are the fluid, the field of every
particle but the walls (a wall takes the phase of most of the fluid around it, which the ghosts
alone never are).  Written: a field the stage sets on the particles it updates whatever
those particles held before.  The control plants an undeclared read and a missing write."""
import numpy as np
import pytest
from conftest import CASES

from mpsph.core.particles import FIELDS
from mpsph.setup.case import load
from mpsph.solver import stages
from mpsph.solver.simulation import Simulation

# periodic cases that run every stage: single phase with walls across the periodic faces; two
# phases, energy, walls and two curvature passes, the drop across the periodic faces and on the
# bottom wall; and the surface stress, which reads the colour gradient at neighbours (it needs no
# walls near the drop), with the density that follows the transport shift, whose stage reads the
# neighbours' shift (a rate)
PERIODIC_X = ["boundary.x_lo.type=periodic", "boundary.x_hi.type=periodic"]
RUNS = {
    "benard2d_periodic": ["geometry.resolution=12"],
    "droplet2d": ["geometry.resolution=12", "numerics.curvature_passes=2", "geometry.drop.center=[0.0,0.5]",
                  *PERIODIC_X],
    "laplace2d": ["geometry.resolution=12", "numerics.surface_force=stress",
                  "geometry.drop.center=[0.0,0.0]", "numerics.density=continuity_shift"],
}
SIM_OUTPUTS = ("gT", "curv", "vjump")              # the owned-only outputs beside the particles'


def _state(sim, items):
    """What a stage may write: every field on the particles it updates, the owned-only outputs."""
    out = {f: getattr(sim.p, f)[items].copy() for f in FIELDS}
    out.update({f"sim.{f}": getattr(sim, f).copy() for f in SIM_OUTPUTS})
    return out


def _changed(a, b):
    return {k for k in a if not np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f")}


def _nudged(a):
    """Other values for a field's rows: floats moved off their value, integers flipped."""
    if a.dtype.kind == "f":
        return a * 1.001 + 1e-3
    return 1 - a if a.dtype.kind in "iu" and a.max(initial=0) <= 1 else a + 1


def _found(sim, st):
    """(fields read at neighbours, fields written) of stage `st`, by running it."""
    p, n = sim.p, sim.p.n_own
    items = {"fluid": sim.fluid, "walls": sim.walls}[st.items]
    P, L, _, O = sim.bundles()
    model = sim.stage_models[st.form] if st.form in sim.stage_models else sim.continuity_model

    def run():
        st.run(items, P, L, model, O)

    saved = {f: getattr(p, f).copy() for f in FIELDS}
    saved_sim = {f: getattr(sim, f).copy() for f in SIM_OUTPUTS}

    def restore():
        for f, a in saved.items():
            getattr(p, f)[...] = a
        for f, a in saved_sim.items():
            getattr(sim, f)[...] = a

    run()
    reference = _state(sim, items)
    reads, writes = set(), set()
    others = np.setdiff1d(np.arange(p.n), items) if st.items == "walls" else np.arange(n, p.n)
    for f in FIELDS:
        restore()
        a = getattr(p, f)
        a[others] = _nudged(a[others])
        run()
        if _changed(reference, _state(sim, items)):
            reads.add(f)
        restore()
        a = getattr(p, f)
        a[items] = _nudged(a[items])
        run()
        if np.array_equal(getattr(p, f)[items], reference[f], equal_nan=True):
            writes.add(f)
    restore()
    return reads, writes


@pytest.fixture(scope="module")
def found():
    """{run: {stage: (the stage, (fields read at neighbours, fields written))}}."""
    out = {}
    for name, sets in RUNS.items():
        sim = Simulation(load(CASES / f"{name}.toml", sets))
        sim.step()
        sim.evaluate()
        sim._update_ghosts(FIELDS)        # every ghost current, so that only the nudge differs
        assert sim.p.n > sim.p.n_own, "a periodic case has ghosts on one rank"
        items = {"fluid": sim.fluid, "walls": sim.walls}
        out[name] = {st.name: (st, _found(sim, st)) for st in stages.for_case(sim.case) + [stages.CONTINUITY]
                     if items[st.items].size}
    return out


def _compare(found, k, declared):
    """Per run, the stages that use a field they do not declare; over all runs, per stage, the
    declared fields that no run uses (a read whose term vanishes in one case, as the walls' use
    of the fluid's density without gravity, shows in another)."""
    undeclared = {(run, name): sorted(f[k] - set(declared(st))) for run, stages_ in found.items()
                  for name, (st, f) in stages_.items() if f[k] - set(declared(st))}
    used, said = {}, {}
    for stages_ in found.values():
        for name, (st, f) in stages_.items():
            used.setdefault(name, set()).update(f[k])
            said.setdefault(name, set()).update(declared(st))
    unused = {name: sorted(said[name] - used[name]) for name in said if said[name] - used[name]}
    return undeclared, unused


def test_every_stage_declares_what_it_reads_at_neighbours(found):
    undeclared, unused = _compare(found, 0, lambda st: st.reads)
    assert not undeclared, f"read at neighbours, not declared: {undeclared}"
    assert not unused, f"declared, read at neighbours in no run: {unused}"


def test_every_stage_declares_what_it_writes(found):
    undeclared, unused = _compare(found, 1, lambda st: st.writes)
    assert not undeclared, f"written, not declared: {undeclared}"
    assert not unused, f"declared, written in no run: {unused}"


def test_a_planted_missing_read_or_write_fails(found):
    """The control: the rates declared without the pressure, the number density without the
    volume it writes."""
    undeclared, _ = _compare(found, 0, lambda st: tuple(f for f in st.reads
                                                        if not (st.name == "rates" and f == "p")))
    assert {name for (_, name) in undeclared} == {"rates"} and all(v == ["p"] for v in undeclared.values())
    undeclared, _ = _compare(found, 1, lambda st: tuple(f for f in st.writes
                                                        if not (st.name == "number density" and f == "V")))
    assert {name for (_, name) in undeclared} == {"number density"}
