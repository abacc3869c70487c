"""A fluid column at rest under gravity (flow 'hydrostatic'): g = 1, height H, velocity scale
sqrt(g H), damping set by Re; started from the hydrostatic pressure, as every scene with body
forces (mpsph.scenes.base; tests/test_hydrostatic.py)."""
import math

import numpy as np

from mpsph.scenes.base import Scene, Units, up


class Hydrostatic(Scene):
    flow = "hydrostatic"
    needs = ("Re",)
    sources = ("physics.Re", "geometry.size")

    def units(self, m, size):
        d, H = m.case.dim, size[1]
        return Units(nu=math.sqrt(H) * H / m.physics.Re, alpha=0.0, v_ref=math.sqrt(H), gravity=-up(d) * 1.0,
                     buoyancy=np.zeros(d), body=1.0)


SCENE = Hydrostatic()
