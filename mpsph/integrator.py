"""Time integrators: how a step advances the state (x, v, rho, T of the owned fluid) from the
rates of the stages (docs/model.md §5).  An integrator calls sim.evaluate() for the rates of
the state held and sim.time_step() for dt, and tells the solver through sim.state_changed()
whenever it has written the state, so that the derived fields are computed again."""


class Midpoint:
    """The explicit midpoint predictor-corrector: the rates at t_n, a predictor to t_n + dt/2,
    the rates there, a corrector to t_n + dt.  With the transport velocity (Adami et al. 2013)
    the positions take the background-pressure shift, (dt^2 / 2) p_b dshift."""

    def advance(self, sim, dt_max):
        c, p, f = sim.case, sim.p, sim.fsel
        sim.evaluate()
        dt = min(sim.time_step(), dt_max)
        x0, v0, rho0, T0 = p.x[f].copy(), p.v[f].copy(), p.rho[f].copy(), p.T[f].copy()
        h = 0.5 * dt
        if c.do_flow:
            p.x[f] = x0 + h * v0
            p.v[f] = v0 + h * sim.dv[f]
            p.rho[f] = rho0 + h * sim.drho[f]
        if c.do_energy:
            p.T[f] = T0 + h * sim.dT[f]
        sim.state_changed()
        sim.evaluate()
        if c.do_flow:
            v1 = v0 + dt * sim.dv[f]
            p.x[f] = x0 + (0.5 * dt) * (v0 + v1)
            if sim.transport:
                p.x[f] += (0.5 * dt * dt * sim.pb_shift) * sim.dshift[f]
            p.v[f] = v1
            p.rho[f] = rho0 + dt * sim.drho[f]
        if c.do_energy:
            p.T[f] = T0 + dt * sim.dT[f]
        sim.state_changed()
        return dt

