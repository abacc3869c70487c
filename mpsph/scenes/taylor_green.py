"""The Taylor-Green vortex (flow 'taylor-green'): a periodic unit box, U = 1, nu = 1 / Re; the
amplitude of the mode at each check and its decay rate against exp(-8 pi^2 nu t) go into
summary.json (tests/test_tgv.py, jobs/verify.py and the stability map read them)."""
import math

import numpy as np

from mpsph.decomposition import comm as mpi
from mpsph.scenes.base import Scene, Units
from mpsph.validation import analytic


class TaylorGreen(Scene):
    flow = "taylor-green"
    needs = ("Re",)
    sources = ("physics.Re",)

    def units(self, m, size):
        d = m.case.dim
        return Units(nu=1.0 / m.physics.Re, alpha=0.0, v_ref=1.0, gravity=np.zeros(d), buoyancy=np.zeros(d))

    def initial(self, case, p, n_f):
        # u = -U cos(2 pi x) sin(2 pi y), v = U sin(2 pi x) cos(2 pi y) on a unit period
        xf = p.x[:n_f]
        k = 2.0 * math.pi
        p.v[:n_f, 0] = -np.cos(k * xf[:, 0]) * np.sin(k * xf[:, 1])
        p.v[:n_f, 1] = np.sin(k * xf[:, 0]) * np.cos(k * xf[:, 1])
        return -0.25 * case.rho0 * (np.cos(2 * k * xf[:, 0]) + np.cos(2 * k * xf[:, 1]))

    def measure(self, sim):
        # the least-squares amplitude onto the mode, its two sums exact so that any rank count agrees
        x, v = sim.p.x[sim.fluid], sim.p.v[sim.fluid]
        mode = analytic.taylor_green_mode(x)
        num = mpi.exact_sum(sim.comm, np.einsum("ij,ij->i", v, mode))
        den = mpi.exact_sum(sim.comm, np.einsum("ij,ij->i", mode, mode))
        return {"amplitude": num / den if den > 0 else 0.0, "t": sim.t}

    def history_columns(self, case):
        return ("t", "amplitude")

    def history_row(self, sim, diag):
        return [sim.t, diag["amplitude"]]

    def summary(self, case, diag, history):
        rate = analytic.taylor_green_rate(case.nu)
        out = {
            "amplitude": diag["amplitude"],
            "amplitude_exact": math.exp(-rate * diag["t"]),
            "decay_rate": None,
            "decay_rate_exact": rate,
            "decay_rate_error": None,
        }
        good = [r for r in history if r[1] > 0]
        if len(good) >= 3:      # the slope of log(amplitude) over the checks
            fit = -np.polyfit([r[0] for r in good], np.log([r[1] for r in good]), 1)[0]
            out.update(decay_rate=float(fit), decay_rate_error=float(fit / rate - 1.0))    # Re > 0: rate > 0
        return out

    def result(self, s):
        if s.get("decay_rate") is None:
            return ""
        err = f" ({100 * s['decay_rate_error']:+.2f}%)" if s.get("decay_rate_error") is not None else ""
        return (f"; amplitude {s['amplitude']:.5g} against {s['amplitude_exact']:.5g}, "
                f"decay rate {s['decay_rate']:.5g}{err}")


SCENE = TaylorGreen()
