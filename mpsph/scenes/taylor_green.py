"""The Taylor-Green vortex (flow 'taylor-green'): a periodic unit box, U = 1, nu = 1 / Re; its
decay against the analytic rate is measured by tests/test_tgv.py and jobs/verify.py."""
import math

import numpy as np

from .base import Scene, Units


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


SCENE = TaylorGreen()
