"""Plane Poiseuille flow (flow 'channel'): walls at y = 0 and y = H (= size[1]), driven by a body
force that makes u_max = 1 at the centre; nu = H / Re (tests/test_channel.py)."""
import numpy as np

from mpsph.scenes.base import Scene, Units


class Channel(Scene):
    flow = "channel"
    needs = ("Re",)
    sources = ("physics.Re", "geometry.size")

    def units(self, m, size):
        d, H = m.case.dim, size[1]
        nu = H / m.physics.Re
        gravity = np.zeros(d)
        gravity[0] = 8.0 * nu / H**2
        return Units(nu=nu, alpha=0.0, v_ref=1.0, gravity=gravity, buoyancy=np.zeros(d))


SCENE = Channel()
