"""The heat the walls pass to the fluid as the scheme passes it (mpsph.measures.convection.wall_heat):
the faces' sum is the fluid's heat gain, sum_i m_i cp_i dT_i/dt over kappa, to rounding at any
instant; in steady conduction between two walls both walls pass k dT / L and the fluid gains
nothing."""
import numpy as np
import pytest

from mpsph.measures import convection
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation

# the slab of cases/conduction2d.toml at dx = 1/20, wide enough along its periodic y for the kernel
SLAB = ["geometry.resolution=20", "geometry.size=[1.0,0.5]"]


def _gain(sim):
    """The fluid's heat gain per unit time and conductivity, from the rates the solver computed."""
    p, f, M = sim.p, sim.fluid, sim.model
    return float(np.sum(p.m[f] * M.cp_ph[0] * p.dT[f]) / M.kappa_ph[0])


@pytest.fixture(scope="module")
def slab(case_path):
    return Simulation(load(case_path("conduction2d"), SLAB))


@pytest.mark.slow
def test_the_faces_pass_what_the_fluid_gains_and_steady_conduction_passes_k_dt_over_l(slab):
    sim = slab
    c = sim.case
    for steps in (0, 50, 3950):          # the first step's jump, the transient, the steady state
        for _ in range(steps):
            sim.step()
        sim.evaluate()
        q = convection.wall_heat(sim, 0) * c.size[1]        # kappa dT A / L: dT 1, A 0.5, L 1
        assert q[2:].tolist() == [0.0, 0.0]                 # periodic y: no face
        assert q.sum() == pytest.approx(_gain(sim), rel=1e-12, abs=1e-12 * abs(q[0])), (sim.t, q)
    b = convection.heat_balance(sim, 0)
    assert sim.t > 2.0                                       # e^(-pi^2 t) below 1e-8
    assert abs(b["heat_imbalance"]) < 1e-7, b
    assert b["nu_hot_q"] == pytest.approx(b["nu_cold_q"], rel=1e-7)
    # k dT / L, to the scheme's discretisation at dx = 1/20 (measured +0.061%)
    assert b["nu_hot_q"] == pytest.approx(1.0, rel=2e-3), b
