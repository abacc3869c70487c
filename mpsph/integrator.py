"""Time integrators (numerics.integrator): how a step advances the state (x, v, rho, T of the
owned fluid) from the rates of the stages (docs/model.md §5).  An integrator calls
sim.evaluate() for the rates of the state held (they land in the particle fields drho, dv, dT,
dshift) and sim.time_step() for dt, and tells the solver through sim.state_changed() whenever
it has written the state, so that the derived fields are computed again."""


class Midpoint:
    """The explicit midpoint predictor-corrector: the rates at t_n, a predictor to t_n + dt/2,
    the rates there, a corrector to t_n + dt.  With the transport velocity (Adami et al. 2013)
    the positions take the background-pressure shift, (dt^2 / 2) p_b dshift."""

    carries_rates = False     # a step needs no rates from the one before (checkpoints keep none)

    def advance(self, sim, dt_max):
        c, p, f = sim.case, sim.p, sim.fsel
        sim.evaluate()
        dt = min(sim.time_step(), dt_max)
        x0, v0, rho0, T0 = p.x[f].copy(), p.v[f].copy(), p.rho[f].copy(), p.T[f].copy()
        h = 0.5 * dt
        if c.do_flow:
            p.x[f] = x0 + h * v0
            p.v[f] = v0 + h * p.dv[f]
            p.rho[f] = rho0 + h * p.drho[f]
        if c.do_energy:
            p.T[f] = T0 + h * p.dT[f]
        sim.state_changed()
        sim.evaluate()
        if c.do_flow:
            v1 = v0 + dt * p.dv[f]
            p.x[f] = x0 + (0.5 * dt) * (v0 + v1)
            if sim.transport:
                p.x[f] += (0.5 * dt * dt * sim.pb_shift) * p.dshift[f]
            p.v[f] = v1
            p.rho[f] = rho0 + dt * p.drho[f]
        if c.do_energy:
            p.T[f] = T0 + dt * p.dT[f]
        sim.state_changed()
        return dt



class KickDriftKick:
    """One evaluation a step (Adami, Hu & Adams 2013): half a kick of v and T with the rates of
    the last evaluation, a drift of the positions with the half-step velocity (and the
    transport shift), the rates at the new positions, the second half kick.  With the
    continuity equation the density takes its whole step between the kicks, with the rate of
    the half-step velocity at the old positions (Solver.density_rate, one pass of eq. 1 alone):
    density and velocity then advance each other as Stormer-Verlet does, which keeps sound
    waves undamped and unamplified.  (With the rate of the evaluation before, they would
    advance as forward Euler does, which amplifies them.)  The rates of a step's evaluation
    start the next one; they travel with the particles and are checkpointed, so a restart
    continues bitwise."""

    carries_rates = True

    def advance(self, sim, dt_max):
        c, p, f = sim.case, sim.p, sim.fsel
        if not sim.have_rates:          # the first step, or a checkpoint that kept no rates
            sim.evaluate()
        dt = min(sim.time_step(), dt_max)
        h = 0.5 * dt
        if c.do_flow:
            p.v[f] += h * p.dv[f]
        if c.do_energy:
            p.T[f] += h * p.dT[f]
        sim.state_changed(moved=False)
        if c.do_flow:
            if not sim.model.summation:
                sim.density_rate()
                p.rho[f] += dt * p.drho[f]
            p.x[f] += dt * p.v[f]
            if sim.transport:
                p.x[f] += (h * dt * sim.pb_shift) * p.dshift[f]
            sim.state_changed()
        sim.evaluate()
        if c.do_flow:
            p.v[f] += h * p.dv[f]
        if c.do_energy:
            p.T[f] += h * p.dT[f]
        sim.state_changed(moved=False)
        return dt


INTEGRATORS = {"midpoint": Midpoint, "kdk": KickDriftKick}
