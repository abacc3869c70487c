"""Taylor-Green vortex: velocity decay rate against exp(-8 pi^2 nu t), from summary.json's keys."""
import pytest

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.validation.analytic import taylor_green_amplitude


@pytest.mark.slow
def test_decay_rate_within_2_percent(case_path):
    """The case's 30 P0 of background pressure (docs/validation/pareto.md): +1.1%, where the code's
    default 15 P0 gives +3.3% (jobs/verify.py, before the case file changed)."""
    case = load(case_path("tgv2d"), ["run.check_every=20"])
    assert case.dx == 1 / 50 and not case.do_energy
    sim = Simulation(case)
    s = run(case, None, progress=False, sim=sim)
    # the summary's amplitude is the least-squares one of the mode at the final state
    assert s["amplitude"] == pytest.approx(
        taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid]), rel=1e-12
    )
    assert s["history_columns"] == ["t", "amplitude"] and len(s["history"]) == s["steps"] // 20
    assert abs(s["decay_rate_error"]) < 0.02, (
        f"decay rate {s['decay_rate']:.4f}, exact {s['decay_rate_exact']:.4f}"
    )
