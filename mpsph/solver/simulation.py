"""The solver: a Simulation holds one rank's particles and advances them a step at a time.

One step (docs/model.md §6): when particles have moved more than half the skin (the
largest move on any rank), migrate them to their owner rank, rebalance if due
and needed, rebuild ghosts and neighbours; then the integrator (mpsph.solver.integrator) advances the
state, evaluating the stages (mpsph.solver.stages, with the halo updates their declarations call for)
as often as it needs; then the stability checks (mpsph.solver.stability).  dt is the minimum of the
acoustic CFL, viscous, thermal-diffusion, body-force and capillary limits (mpsph.solver.timestep),
from exact max reductions over ranks, so every rank takes the same step.
"""
import math

import numpy as np

from mpsph.core import neighbours
from mpsph.core.faces import symmetry_faces
from mpsph.decomposition import comm as mpi
from mpsph.decomposition.balance import WALL_WEIGHT, Balance
from mpsph.decomposition.halo import Halo
from mpsph.decomposition.partition import rcb
from mpsph.initial import continuation, lattice
from mpsph.solver import backends, integrator, stability, stages, timers, timestep
from mpsph.sph import model, updates

# partition cells per neighbour cell along each axis
PARTITION_REFINE = 4


def bind(bundle, source, **given):
    """The namedtuple `bundle` with each field bound by its name: from `given`, else the attribute
    of that name of `source` (a bundle is never filled by position, so a field added to it or
    moved within it cannot take another's array)."""
    return bundle(**{f: given[f] if f in given else getattr(source, f) for f in bundle._fields})


class Simulation:
    @staticmethod
    def grid_of(case):
        """The global cell grid of a case: cells of one neighbour radius over the box, padded by the
        wall layers and a radius."""
        d = case.dim
        radius = case.support + case.model.numerics.skin * case.dx
        pad = (case.n_layers + 2) * case.dx + radius
        lo, hi = np.zeros(d), np.asarray(case.size, dtype=np.float64)
        return neighbours.Grid(lo - pad, hi - lo + 2 * pad, radius)

    @classmethod
    def partition_grid_of(cls, case):
        """The grid the domain is cut on: the neighbour grid refined PARTITION_REFINE times, so
        that rank boxes balance to about a particle spacing."""
        g = cls.grid_of(case)
        d = case.dim
        return neighbours.Grid(g.origin[:d], g.dims[:d] * g.cell, g.cell / PARTITION_REFINE)

    def __init__(self, case, comm=None, boxes=None, start=None, reorder=True):
        """A fresh run of `case`: each rank builds its own part of the lattice.  `boxes`: an initial
        partition (cells, as decomposition.partition.rcb returns); default: recursive bisection
        of the initial work (cells of partition_grid_of).  `start`: the lattice's fluid state (a
        continuation.Source; default: the case's initial.from_checkpoint read here, if it names
        one).  `reorder`: sort the particles in memory by cell at every rebuild."""
        self._domain(case, comm)
        self._solver(reorder)
        if boxes is None:
            boxes = rcb(lattice.work_histogram(case, self.pgrid, WALL_WEIGHT, self.halo.wrap), self.nranks)
        self.halo.set_partition(boxes)
        if start is None and case.model.initial.from_checkpoint is not None:
            start = continuation.read(case, self.comm)
        self.p = lattice.build(case, keep=self._mine, start=start)
        self._alloc_owned()
        self.rebuild(reference=True)

    @classmethod
    def resume(cls, case, share, state, comm=None):
        """Continue from a checkpoint: `share` is this rank's share of its particles, `state` its
        scalars (io.checkpoint).  Ownership, ghosts and neighbour lists are rebuilt from the
        positions of the last rebuild (share.xr), as the interrupted run had them, so that the
        continuation is bitwise that run's on any rank count; then the current positions return.
        The partition is the checkpoint's on as many ranks, else one balanced for them."""
        sim = cls.__new__(cls)
        sim._domain(case, comm)
        sim._solver(reorder=True)
        share.x, share.xr = share.xr, share.x
        sim.p = share
        if state["ranks"] == sim.nranks:
            boxes = state["boxes"]
        else:
            sim.halo.wrap(share.x[: share.n_own])
            boxes = sim.balance.boxes(share)
        sim.halo.set_partition(boxes)
        sim._alloc_owned()
        # the particles go to their owners, with their positions at the last rebuild (now in x)
        sim.rebuild(everyone=True, reference=False)
        sim.sync()                     # the host's arrays are the truth for the swap (a backend on a GPU)
        p = sim.p
        p.x, p.xr = p.xr, p.x          # ghosts carried both, so they swap back alike
        sim.t, sim.step_count, sim.dt = state["t"], state["step"], state["dt"]
        sim.balance.rebalances = state["rebalances"]
        sim.balance.next_check = state["next_balance"]
        sim.balance.last_imbalance = state["imbalance"]
        sim.have_rates = bool(state.get("rates", False))
        return sim

    def _domain(self, case, comm):
        """The box, the grids and the decomposition's halo and balance of `case` on `comm`."""
        self.case = case
        self.comm = comm if comm is not None else mpi.world()
        self.rank = self.comm.Get_rank()
        self.nranks = self.comm.Get_size()
        d = case.dim
        self.dim = d
        self.skin = case.model.numerics.skin * case.dx
        self.radius = case.support + self.skin
        self.r2max = case.support**2
        self.lo = np.zeros(d)
        self.hi = np.asarray(case.size, dtype=np.float64)
        # the box the stability check holds the fluid in, open along the periodic axes
        self.box_lo = np.where(case.periodic[:d], -np.inf, self.lo)
        self.box_hi = np.where(case.periodic[:d], np.inf, self.hi)
        self.grid = self.grid_of(case)
        self.pgrid = self.partition_grid_of(case)
        self.halo = Halo(self.comm, self.pgrid, self.lo, case.size, case.periodic, self.radius,
                         symmetry_faces(case))
        par = case.model.parallel
        self.balance = Balance(self.comm, self.pgrid, par.rebalance_every, par.imbalance)

    def _solver(self, reorder):
        """The model, the stages and their halo plan, the integrator, the backend, the clock."""
        case, nm = self.case, self.case.model.numerics
        # background pressure: the paper's P0 in the momentum equation (eq. 3, model.model_of), or
        # a stronger one on the transport velocity only (Adami et al. 2013), which keeps the
        # particles ordered
        self.transport = nm.transport
        self.pb_shift = case.P0 * case.background if self.transport else 0.0
        # the model's constants bound by name, the stages, and the halo updates between them from
        # what each stage declares it reads and writes
        self.model = model.model_of(case)
        self.stages = stages.for_case(case)
        self.stage_models = {st.form: model.restricted(self.model, st.form)
                             for st in [*self.stages, stages.CONTINUITY]}
        self.halo_plan = stages.halo_plan(self.stages)
        self.rate_stages = [st for st in self.stages if not st.derived]  # when the derived fields are current
        self.rate_plan = stages.halo_plan(self.rate_stages, stale=())
        self.density_stages = stages.feeding(self.stages, stages.CONTINUITY)   # kdk's density pass
        self.density_plan = stages.halo_plan(self.density_stages)
        self.integrator = integrator.INTEGRATORS[nm.integrator]()
        self.backend = backends.make(nm.backend, self.comm, fma=nm.gpu_fma)   # where the stages run
        self.timers = timers.Timers.of(case, self.backend)    # each part's wall time on this rank
        self.have_rates = False        # the particles carry the rates of an evaluation of this run
        self.derived_current = False   # the derived fields and every ghost are those of the state held
        self.volumes_current = False   # V, p and their ghosts are those of the positions and densities held
        self.reorder = reorder
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.rebuilds = 0
        self.nl = None
        self.fluid = None

    def state(self):
        """The scalars a checkpoint keeps beside the particles (see resume)."""
        return {"t": self.t, "step": self.step_count, "dt": self.dt, "ranks": self.nranks,
                "boxes": self.halo.boxes, "rebalances": self.balance.rebalances,
                "next_balance": self.balance.next_check, "imbalance": self.balance.last_imbalance}

    # -- set-up -----------------------------------------------------------------
    def _alloc_owned(self):
        """The owned-only outputs that no particle carries from one evaluation to the next."""
        n_own, d, zeros = self.p.n_own, self.dim, self.backend.zeros
        self.curv = zeros(n_own)
        self.gT = zeros((n_own, d))
        self.vjump = zeros((n_own, d))

    def _alloc_updates(self):
        """The arrays of the step's updates (mpsph.sph.updates.Arrays) beside the particles': the
        integrator's copy of the fluid's state, the reductions' values, the check's box."""
        nf, d, zeros = self.fluid.size, self.dim, self.backend.zeros
        self.saved = dict(x0=zeros((nf, d)), v0=zeros((nf, d)), rho0=zeros(nf), T0=zeros(nf))
        self.owned = self.backend.arange(self.p.n_own)
        self.out = zeros(self.p.n_own)

    def _mine(self, x):
        y = x.copy()
        self.halo.wrap(y)
        return self.halo.owner_of(y) == self.rank

    def rebalance(self):
        """Repartition by recursive bisection of the current global work when the imbalance
        measured now exceeds the tolerance; returns whether it did."""
        self.backend.fetch(self.p, ("x", "kind"))       # the host's positions and kinds current
        if self.balance.measure(self.p) <= self.balance.tolerance:
            return False
        self.halo.wrap(self.p.x[: self.p.n_own])
        self.halo.set_partition(self.balance.boxes(self.p))
        self.rebuild(everyone=True)
        self.balance.rebalances += 1
        self.backend.fetch(self.p, ("kind",))
        self.balance.measure(self.p)
        return True

    def rebuild(self, everyone=False, reference=True):
        """Migrate, reorder owned particles in memory, rebuild ghosts and neighbour lists, and
        (`reference`) take the positions as the reference of the skin test.  The rates of the
        previous evaluation are invalid afterwards: evaluate() follows."""
        p = self.p
        t0 = self.timers.start()
        self.backend.rebuilding(p)
        rows = self.backend.halo_rows(p)
        self.halo.migrate(p, rows, everyone=everyone)
        if reference:
            rows.reference()
        if self.reorder:
            rows.reorder(rows.spatial_order(self.grid))
        self.halo.plan_ghosts(p, rows)
        if self.curv.shape[0] != p.n_own:
            self._alloc_owned()
        self.nl = self.backend.neighbours(p, self.grid, self.radius)
        self.fluid, self.fsel, self.walls = rows.kinds()
        self._alloc_updates()
        self.backend.rebuilt(*self.bundles(), self.update_arrays())
        self.rebuilds += 1
        # the skin test's displacement since the last rebuild and the speed and acceleration of the
        # state held, when the last step's check took them (reset when the state changes)
        self.disp2 = self.speeds = None
        self.derived_current = self.volumes_current = False   # new neighbour lists: the sums are taken again
        self.timers.stop("neighbours", t0)

    DISP2 = (updates.DISP2, 0.0, 0.0, "owned")
    SPEEDS = ((updates.SPEED2, 0.0, 0.0, "fluid"), (updates.ACCEL2, 0.0, 0.0, "fluid"))

    def _needs_rebuild(self):
        """Whether a particle has moved half the skin since the last rebuild (the displacement the
        last step's check took with it, when the state has not changed since)."""
        if not self.case.do_flow:
            return False
        disp2 = self.disp2 if self.disp2 is not None else self.largest(self.DISP2)[0]
        return mpi.allmax(self.comm, disp2) > (0.5 * self.skin) ** 2

    # -- one evaluation of the rates ----------------------------------------------
    def bundles(self):
        """The stages' arguments bound by name: the particle arrays, the neighbour lists with the
        kernel, the model's constants and the owned-only outputs (mpsph.sph.model)."""
        p, nl = self.p, self.nl
        P = bind(model.Parts, p)
        L = bind(model.Pairs, nl, h=self.case.h, s=self.case.sigma_w, sg=self.case.sigma_grad,
                 r2max=self.r2max)
        O = bind(model.Owned, p, gT=self.gT, curv=self.curv, vjump=self.vjump)
        return P, L, self.model, O

    def update_arrays(self):
        """The arrays of the step's updates (mpsph.sph.updates.Arrays)."""
        return bind(updates.Arrays, self.p, **self.saved, out=self.out, lo=self.box_lo, hi=self.box_hi)

    def _factors(self, a, b):
        c = self.case
        return updates.Factors(a=float(a), b=float(b), flow=bool(c.do_flow), energy=bool(c.do_energy),
                               transport=bool(self.transport))

    def apply(self, op, a=0.0, b=0.0):
        """Update `op` of mpsph.sph.updates at the owned fluid, with factors a, b (updates.Factors)."""
        t0 = self.timers.start()
        self.backend.update(op, "fluid", self.fluid, self.update_arrays(), self._factors(a, b))
        self.timers.stop("updates", t0)

    def largest(self, *reductions):
        """For each (op, a, b, rows) of `reductions`, the largest value of reduction `op` of
        mpsph.sph.updates with factors a, b over this rank's owned fluid (or, rows="owned", every owned
        particle), 0 when there are none: on a GPU, read back together."""
        U = self.update_arrays()
        todo = [(op, rows, self.fluid if rows == "fluid" else self.owned, U, self._factors(a, b))
                for op, a, b, rows in reductions]
        t0 = self.timers.start()
        out = self.backend.largest(todo)
        self.timers.stop("reductions", t0)
        return out

    def state_changed(self, moved=True):
        """The integrator wrote the state (`moved`: the positions or densities among it, not only
        v and T): the derived fields and the ghosts are out of date."""
        self.disp2 = self.speeds = None
        self.derived_current = False
        self.volumes_current = self.volumes_current and not moved

    def sync(self, everything=False):
        """The host's particle arrays and outputs those of the state held (the CUDA backend keeps
        them on the device): before anything on the host reads them; `everything`, also what only
        the stages read (mpsph.gpu.copies.DEVICE_ONLY), for a comparison."""
        self.backend.to_host(everything)

    def _run(self, derived_only, shift=True):
        """The stages in order, each after the halo updates its declarations call for.  The
        derived stages run only when the state or the neighbour lists changed since they last
        ran (so a refresh for a measure or an output costs the next evaluation nothing); with
        `derived_only`, they alone, and the ghosts of every field they leave stale that the rates
        would read; without `shift`, not the stage of the density's change under the transport
        shift.  Each stage takes the model restricted to the statics it reads, so that its
        loop compiles once for every case that agrees on those (mpsph.sph.model.restricted)."""
        if self.derived_current:
            todo = () if derived_only else zip(self.rate_stages, self.rate_plan)
        else:
            todo = zip(self.stages, self.halo_plan)
        self._run_stages(todo, derived_only, shift)
        self.derived_current = self.volumes_current = True
        self.have_rates = self.have_rates or not derived_only

    def _run_stages(self, todo, derived_only=False, shift=True):
        """(stage, halo update before it) pairs in order (see _run)."""
        P, L, _, O = self.bundles()
        items = {"fluid": self.fluid, "walls": self.walls}
        for st, update in todo:
            if update:
                self._update_ghosts(update)
            if derived_only and not st.derived:
                break
            if st is stages.SHIFT_DENSITY and not shift:
                continue
            if st.positional and self.volumes_current:
                continue                  # what it would compute is what it left (stages.Stage.positional)
            if items[st.items].size:      # none: the walls stage of a scene without walls
                self._stage(st, items[st.items], P, L, self.stage_models[st.form], O)

    def refresh(self):
        """The derived fields (volumes, pressure, wall fields, the interface) and every ghost
        current for the state held, on the host too (sync), for a measure or an output; the
        stages run only when they are not current."""
        self._run(derived_only=True)
        self.sync()

    def evaluate(self, shift=True):
        """The rates of the state held (every stage; the derived ones unless current); with
        shift=False, for an update that does not shift the positions by them (the midpoint
        rule's predictor), all but the density's change under the transport shift."""
        self._run(derived_only=False, shift=shift)

    def density_rate(self):
        """d(rho)/dt of the owned fluid (into drho) from the continuity equation alone, at the
        positions and velocity held, with the derived fields of that state it reads: the volumes
        are those of the last evaluation when the particles have not moved since, the walls'
        (whose volumes follow the fluid's v and T through their pressure) are computed again,
        the interface (which it does not read) is left to the next evaluation.  So a refresh
        before it, for an output or a measure, changes no bit."""
        todo = (((stages.CONTINUITY, ()),) if self.derived_current
                else zip(self.density_stages, self.density_plan))
        self._run_stages(todo)
        self.volumes_current = True

    def _stage(self, st, items, P, L, M, O):
        t0 = self.timers.start()
        self.backend.run(st, items, P, L, M, O)
        self.timers.stop(st.name, t0)

    def _update_ghosts(self, fields):
        """The ghosts' `fields` from their owners, copied where the backend holds them."""
        t0 = self.timers.start()
        self.halo.update(self.p, fields, self.backend.halo_rows(self.p))
        self.timers.stop("halo", t0)

    # -- time step ---------------------------------------------------------------
    def time_step(self):
        """dt for the state held: the smallest of timestep.limits, from the largest speed and
        acceleration on any rank (exact max reductions)."""
        vmax = amax = 0.0
        if self.case.do_flow:
            v2, a2 = self.speeds if self.speeds is not None else self.largest(*self.SPEEDS)
            if self.nranks > 1:
                v2, a2 = (float(q) for q in mpi.allmax(self.comm, np.array([v2, a2])))
            vmax, amax = math.sqrt(v2), math.sqrt(a2)
        self.dt_limits = timestep.limits(self.case, vmax, amax)
        return min(self.dt_limits.values())

    def step(self, dt_max=math.inf):
        """One step of at most dt_max: rebuild when the particles have moved half the skin, then
        the integrator; stop with a diagnosis if the state broke a stability limit."""
        if self._needs_rebuild():
            if not (self.balance.due(self.step_count) and self.nranks > 1 and self.rebalance()):
                self.rebuild()
        dt = self.integrator.advance(self, dt_max)
        self.t += dt
        self.dt = dt
        self.step_count += 1
        # the check's flag, and the next step's skin test at the state it will find, read together;
        # with an integrator that starts a step from the rates of the last (kdk), also the next
        # step's speed and acceleration for its dt: then a step reads back once
        ahead = self.case.do_flow and self.integrator.carries_rates
        found = self.largest(stability.flag(self), *([self.DISP2] if self.case.do_flow else []),
                             *(self.SPEEDS if ahead else ()))
        self.disp2 = found[1] if self.case.do_flow else None
        self.speeds = tuple(found[2:]) if ahead else None
        stability.check(self, found[0])
        return dt
