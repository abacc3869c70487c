"""Taylor-Green vortex: velocity decay rate against exp(-8 pi^2 nu t)."""
import numpy as np
import pytest

from mpsph.analytic import taylor_green_amplitude, taylor_green_rate
from mpsph.case import load
from mpsph.solver import Simulation


def amplitude(sim):
    return taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid])


@pytest.mark.slow
def test_decay_rate_within_5_percent(case_path):
    case = load(case_path("tgv2d"))
    assert case.dx == 1 / 50 and not case.do_energy
    sim = Simulation(case)
    ts, amps = [0.0], [amplitude(sim)]
    while sim.t < case.model.run.end_time - 1e-12:
        sim.step(case.model.run.end_time - sim.t)
        if sim.step_count % 20 == 0:
            ts.append(sim.t)
            amps.append(amplitude(sim))
    ts.append(sim.t)
    amps.append(amplitude(sim))
    rate = -np.polyfit(ts, np.log(amps), 1)[0]
    exact = taylor_green_rate(case.nu)
    assert abs(rate / exact - 1) < 0.05, f"decay rate {rate:.4f}, exact {exact:.4f}"
