"""The stages of one evaluation, each declaring the particle fields it reads at its neighbours
and the fields it writes; the halo updates between them follow from the declarations
(`halo_plan`), so a new stage never needs a hand-written one.

A stage runs its CPU loop (mpsph.sph.loops) over the owned fluid or the owned wall particles.  A
field read at a neighbour must be current on the ghosts; one that a stage writes is stale on
them until the next update.  Before each stage the plan updates every stale field that the
stage reads at its neighbours, and with it every stale field a later stage reads before any
stage writes it again, so that one exchange serves them all.  The evaluation starts with the
fields the integrator changed (STATE) stale.
"""
from typing import Callable, NamedTuple

from mpsph.sph import continuity, curvature, interface, number_density, rates, walls

# what the integrator advances: stale on the ghosts when an evaluation starts
STATE = ("x", "v", "rho", "T")


class Stage(NamedTuple):
    name: str
    run: Callable          # run(items, P, L, M, O): a stage's Loop (mpsph.sph.loops)
    items: str             # "fluid" or "walls": the owned particles it updates
    reads: tuple           # fields read at neighbours (their ghosts must be current)
    writes: tuple          # particle fields written on the owned particles
    form: tuple            # the statics its loop reads (mpsph.sph.model.STATICS): it compiles for these
    derived: bool = True   # a stage of the derived fields (V, p, the walls, the interface), before the rates
    # its results follow from the positions and densities alone (with the neighbour lists): it is
    # skipped while they are those it ran on (Simulation.volumes_current), as in a scene whose
    # particles never move
    positional: bool = False


def for_case(case):
    """The stages of an evaluation of `case`, in order."""
    nm = case.model.numerics
    geometric = ("dim", "kernel")
    colour = ("phase",) if case.biphase else ()    # the walls' phase (mpsph.sph.walls.walls_at)
    out = [Stage("number density", number_density.number_density, "fluid", ("x",),
                 ("V", "p", "rho") if nm.density == "summation" else ("V", "p"), geometric, positional=True),
           Stage("walls", walls.walls, "walls", ("x", "kind", "T", "p", "rho", "v") + colour,
                 ("p", "v", "T", "rho", "V") + colour, geometric + ("flow", "energy", "biphase"))]
    if case.biphase:
        out += [Stage("colour gradient", interface.interface, "fluid", ("x", "phase", "V", "T", "v"), ("gc",),
                      geometric + ("energy", "flow", "visc_form")),
                Stage("curvature", curvature.curvature, "fluid", ("x", "kind", "phase", "V", "gc"), ("curv",),
                      geometric + ("curv_form",))]
        for k in range(nm.curvature_passes):   # each pass averages the last one's curvature
            if k:
                out.append(Stage("curvature pass", curvature.keep_average, "fluid", (), ("curv",), ()))
            out.append(Stage("curvature average", curvature.smooth_curvature, "fluid",
                             ("x", "kind", "phase", "V", "gc", "curv"), (), geometric))
    stress = (
        ("gc",) if case.biphase and nm.surface_force == "stress" else ()
    )  # the neighbours' surface stress
    out.append(
        Stage(
            "rates",
            rates.rates,
            "fluid",
            ("x", "v", "vw", "kind", "phase", "rho", "p", "T", "V") + stress,
            ("drho", "dv", "dT", "dshift"),
            geometric + ("visc_form", "surf_form", "flow", "energy", "biphase"),
            derived=False,
        )
    )
    if nm.density == "continuity_shift" and nm.transport:
        out.append(SHIFT_DENSITY)
    return out


# the continuity equation alone: the kick-drift-kick integrator's density rate at the half-step
# velocity, taken at the positions and volumes of the last evaluation (Simulation.density_rate)
CONTINUITY = Stage(
    "continuity",
    continuity.continuity,
    "fluid",
    ("x", "v", "vw", "kind", "V"),
    ("drho",),
    ("dim", "kernel"),
    derived=False,
)


# the density's change under the transport shift, at the neighbours' shifts of this evaluation
# (numerics.density = "continuity_shift"; mpsph.sph.continuity)
SHIFT_DENSITY = Stage(
    "shift density",
    continuity.shift_density,
    "fluid",
    ("x", "V", "dshift"),
    ("drho_shift",),
    ("dim", "kernel"),
    derived=False,
)


def feeding(stages, target):
    """The derived stages of `stages` whose writes `target` reads, directly or through another of
    them, in order, then `target`: the kick-drift-kick density pass needs the volumes and the
    walls, not the interface."""
    need, out = set(target.reads), []
    for st in reversed([st for st in stages if st.derived]):
        if need & set(st.writes):
            out.append(st)
            need |= set(st.reads)
    return out[::-1] + [target]


def halo_plan(stages, stale=STATE):
    """For each stage, the fields whose ghosts are updated just before it (a tuple, maybe empty)."""
    stale = list(stale)
    plan = []
    for k, st in enumerate(stages):
        update = [f for f in stale if f in st.reads or _read_later(stages, k, f)]
        plan.append(tuple(update))
        remaining = [f for f in stale if f not in update]
        stale = remaining + [f for f in st.writes if f not in remaining]
    return plan


def _read_later(stages, k, field):
    """Whether a stage after k reads `field` at its neighbours before any stage from k on writes it."""
    if field in stages[k].writes:
        return False
    for st in stages[k + 1:]:
        if field in st.reads:
            return True
        if field in st.writes:
            return False
    return False
