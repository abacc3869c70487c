"""Taylor-Green vortex: velocity decay rate against exp(-8 pi^2 nu t)."""
import math

import numpy as np

from mpsph.case import load
from mpsph.solver import Simulation


def amplitude(sim):
    """Least-squares amplitude of the velocity field onto the initial Taylor-Green mode."""
    f = sim.fluid
    x, v = sim.p.x[f], sim.p.v[f]
    k = 2 * math.pi
    mode = np.stack([-np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]), np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])], axis=1)
    return float(np.sum(v * mode) / np.sum(mode * mode))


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
    exact = 8 * math.pi**2 * case.nu
    assert abs(rate / exact - 1) < 0.05, f"decay rate {rate:.4f}, exact {exact:.4f}"
