"""Time integrators (numerics.integrator): how a step advances the state (x, v, rho, T of the
owned fluid) from the rates of the stages (docs/model.md §5).  An integrator calls
sim.evaluate() for the rates of the state held (they land in the particle fields drho, dv, dT,
dshift), sim.time_step() for dt and sim.apply() for its arithmetic on the state (the updates of
mpsph.sph.updates, which run where the stages do), and tells the solver through sim.state_changed()
whenever it has changed the state, so that the derived fields are computed again."""
from mpsph.sph.updates import CORRECT, DENSITY, DRIFT, KICK, PREDICT, SAVE


class Midpoint:
    """The explicit midpoint predictor-corrector: the rates at t_n, a predictor to t_n + dt/2,
    the rates there, a corrector to t_n + dt.  With the transport velocity (Adami et al. 2013)
    the positions take the background-pressure shift, (dt^2 / 2) p_b dshift."""

    carries_rates = False     # a step needs no rates from the one before (checkpoints keep none)
    evaluations = 2           # evaluations of the rates a step: the cost docs/validation/pareto.md counts

    def advance(self, sim, dt_max):
        sim.evaluate(shift=False)          # the predictor does not shift the positions
        dt = min(sim.time_step(), dt_max)
        sim.apply(SAVE)
        sim.apply(PREDICT, 0.5 * dt)
        sim.state_changed(moved=sim.case.do_flow)     # without flow only T advances
        sim.evaluate()
        sim.apply(CORRECT, dt, 0.5 * dt * dt * sim.pb_shift)
        sim.state_changed(moved=sim.case.do_flow)
        return dt



class KickDriftKick:
    """One evaluation a step (Adami, Hu & Adams 2013): half a kick of v and T with the rates of
    the last evaluation, a drift of the positions with the half-step velocity (and the
    transport shift), the rates at the new positions, the second half kick.  With a
    continuity density the drift goes in two halves, and the density takes its whole step
    between them, with the rate of the half-step velocity at the half-step positions
    (Simulation.density_rate: the volumes there, then one pass of eq. 1 alone): density and
    velocity then advance each other as Stormer-Verlet does, which keeps sound waves undamped
    and unamplified (with the rate of the evaluation before, they would advance as forward
    Euler does, which amplifies them), and the density follows the particles' own to second
    order (with the rate at the old positions it drifts from m/V at first order: 15% in the
    Ra 1e4 cavity at resolution 20 by t = 100, docs/validation/density-drift.md).  The rates
    of a step's evaluation start the next one; they travel with the particles and are
    checkpointed, so a restart continues bitwise."""

    carries_rates = True
    # and, with a continuity density, the number density and walls at the half-step positions
    # and one pass of eq. (1)
    evaluations = 1

    def advance(self, sim, dt_max):
        if not sim.have_rates:          # the first step, or a checkpoint that kept no rates
            sim.evaluate()
        dt = min(sim.time_step(), dt_max)
        h = 0.5 * dt
        sim.apply(KICK, h)
        sim.state_changed(moved=False)
        if sim.case.do_flow:
            shift = h * dt * sim.pb_shift
            if sim.model.summation:
                sim.apply(DRIFT, dt, shift)
            else:
                sim.apply(DRIFT, h, 0.5 * shift)
                sim.state_changed()
                sim.density_rate()
                sim.apply(DENSITY, dt, shift)
                sim.apply(DRIFT, h, 0.5 * shift)
            sim.state_changed()
        sim.evaluate()
        sim.apply(KICK, h)
        sim.state_changed(moved=False)
        return dt


INTEGRATORS = {"midpoint": Midpoint, "kdk": KickDriftKick}
