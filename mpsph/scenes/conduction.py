"""Heat conduction in particles held in place (flow 'conduction'): unit diffusivity, no flow
(tests/test_conduction.py against the Fourier series of the slab)."""
import numpy as np

from mpsph.scenes.base import Scene, Units


class Conduction(Scene):
    flow = "conduction"

    def units(self, m, size):
        d = m.case.dim
        return Units(nu=0.0, alpha=1.0, v_ref=0.0, gravity=np.zeros(d), buoyancy=np.zeros(d), do_flow=False,
                     do_energy=True)


SCENE = Conduction()
