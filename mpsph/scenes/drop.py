"""A drop of phase 1 in an ambient fluid (flow 'drop'): at rest (Laplace), released deformed
(the oscillation against Lamb's period) or migrating in a temperature gradient (Marangoni).
Units: the ambient fluid's rho = 1, the drop radius R and the velocity U = 1, from
Re = rho U R / mu, Ca = mu U / sigma0 and Ma = U R / alpha (docs/model.md §9); with
physics.marangoni, U is the thermocapillary velocity |sigma_T| |grad T| R / mu of the gradient
between the y walls.  Measures: mpsph.measures.drops."""
import math

import numpy as np

from mpsph.measures import drops
from mpsph.scenes.base import CP, RHO0, Scene, Units
from mpsph.validation.selection import FAILED


# t, centroid, velocity, U*, deformation, pressure jump, largest |v|: a row per check
def _columns(d):
    return (["t"] + [f"c{a}" for a in "xyz"[:d]] + [f"v{a}" for a in "xyz"[:d]]
            + ["u_star", "deformation", "dp_measured", "v_max"])


class Drop(Scene):
    flow = "drop"
    needs = ("Re", "Ca")
    sources = ("physics.Re", "physics.Ca", "physics.Ma", "geometry.drop.radius", "physics.ratios")
    biphase = True

    def validate(self, m):
        if m.physics.marangoni:
            lo, hi = m.boundary.y_lo.temperature, m.boundary.y_hi.temperature
            if "adiabatic" in (lo, hi) or lo == hi:
                raise ValueError("physics.marangoni: needs different fixed temperatures on y_lo and y_hi "
                                 "(the imposed gradient)")

    def units(self, m, size):
        ph, d = m.physics, m.case.dim
        R = m.geometry.drop.radius
        mu = R / ph.Re
        sigma_T = 0.0
        if ph.marangoni:   # sigma_T < 0, so that U is the thermocapillary velocity of the gradient
            grad = abs(float(m.boundary.y_hi.temperature) - float(m.boundary.y_lo.temperature)) / size[1]
            sigma_T = -mu / (grad * R)
        return Units(
            nu=mu / RHO0,
            alpha=R / ph.Ma if ph.Ma is not None else 0.0,
            v_ref=1.0 if ph.marangoni else 0.0,
            gravity=np.zeros(d),
            buoyancy=np.zeros(d),
            do_energy=ph.Ma is not None,
            more=dict(R=R, mu=mu, sigma0=mu / ph.Ca, sigma_T=sigma_T),
        )

    def sound_bounds(self, m, u, delta_rho):
        # the drop's Laplace pressure may change the density by no more than delta_rho
        dp = u.more["sigma0"] * (m.case.dim - 1) / u.more["R"]
        return {"Laplace pressure": math.sqrt(dp / (min(1.0, m.physics.ratios.rho) * RHO0 * delta_rho))}

    def phases(self, m, u, c):
        r, mu, kappa = m.physics.ratios, u.more["mu"], RHO0 * CP * u.alpha
        return dict(
            biphase=True,
            rho0_ph=(RHO0, r.rho * RHO0),
            mu_ph=(mu, r.mu * mu),
            kappa_ph=(kappa, r.kappa * kappa),
            cp_ph=(CP, r.cp * CP),
            sigma0=u.more["sigma0"],
            sigma_T=u.more["sigma_T"],
            radius=u.more["R"],
            sharpness=m.numerics.sharpness * RHO0 * c * c / 7.0,
        )

    def initial(self, case, p, n_f):
        # at the Laplace pressure inside, so that no pressure wave crosses the box first
        return np.where(p.phase[:n_f] == 1, case.dp_laplace, 0.0)

    def measure(self, sim):
        return drops.measure(sim)

    def monitored(self, case):
        return "kinetic energy" if case.sigma_T == 0.0 else "U*"

    def monitor(self, sim, diag):
        if sim.case.sigma_T == 0.0:
            return super().monitor(sim, diag)
        return diag["u_star"], f"U* {diag['u_star']:.4f}"

    def history_columns(self, case):
        return _columns(case.dim)

    def history_row(self, sim, diag):
        return [sim.t, *diag["centroid"], *diag["velocity"], diag["u_star"], diag["deformation"],
                diag["dp_measured"], diag["v_spurious_max"]]

    def summary(self, case, diag, history):
        d, ph, nm = case.dim, case.model.physics, case.model.numerics
        cols = _columns(d)
        out = {
            "Ca": ph.Ca,
            "Ma": ph.Ma,
            "ratios": ph.ratios.model_dump(),
            "radius": case.radius,
            "R_over_dx": case.radius / case.dx,
            "sigma0": case.sigma0,
            "sigma_T": case.sigma_T,
            "sharpness": nm.sharpness,
            "curvature": nm.curvature,
            "curvature_passes": nm.curvature_passes,
            "dp_measured": diag["dp_measured"],
            "dp_laplace": diag["dp_laplace"],
            "dp_error": diag["dp_measured"] / diag["dp_laplace"] - 1.0 if diag["dp_laplace"] else None,
            "v_spurious_max": diag["v_spurious_max"],
            "centroid": diag["centroid"],
            "velocity": diag["velocity"],
            "u_star": diag["u_star"],
            "deformation": diag["deformation"],
            "u_star_history": [[r[0], r[cols.index("u_star")]] for r in history],
        }
        if case.model.geometry.drop.semi_axes is not None:    # released deformed: its oscillation
            rho_o, rho_d = case.rho0_ph
            out.update(
                {
                    "period_lamb": drops.lamb_period(d, case.sigma0, case.radius, rho_d, rho_o),
                    "periods": drops.oscillation_periods(
                        [r[0] for r in history], [r[cols.index("deformation")] for r in history]
                    ),
                }
            )
        return out

    def failures(self, s):
        """Beside the phases mixing: a drop at rest (no Marangoni stress, not released deformed)
        whose pressure jump is off Laplace's by more than the jump itself, or whose spurious
        currents reach a tenth of the capillary velocity sigma0 / mu (a resolved drop keeps them
        under a hundredth: tests/test_drops.py)."""
        out = super().failures(s)
        at_rest = not s.get("sigma_T") and "period_lamb" not in s
        if at_rest and s.get("dp_error") is not None and abs(s["dp_error"]) > FAILED:
            out.append(f"the pressure jump {1 + s['dp_error']:.3g} times Laplace's")
        if at_rest and s.get("v_spurious_max") is not None and s.get("Ca"):
            share = s["v_spurious_max"] * s["Ca"]      # sigma0 / mu = 1 / Ca in the drop's units
            if share > SPURIOUS_FAILED:
                out.append(f"spurious currents {share:.2g} of the capillary velocity")
        return out

    def result(self, s):
        if not s.get("dp_laplace"):
            return ""
        return (f"; dp {s['dp_measured']:.5g} against Laplace {s['dp_laplace']:.5g} "
                f"({100 * s['dp_error']:+.2f}%), max |v| {s['v_spurious_max']:.3g}, U* {s['u_star']:.4f}, "
                f"deformation {s['deformation']:+.4f}")


# a drop at rest has failed whose spurious currents reach this share of the capillary velocity
SPURIOUS_FAILED = 0.1

SCENE = Drop()
