"""The time integrators (numerics.integrator): the one-evaluation kick-drift-kick against the
midpoint predictor-corrector on the Taylor-Green vortex with each density, and kdk's pass of the
continuity equation alone against the rates stage's.  (Bitwise 2-rank and restart runs of kdk:
test_parallel.py and test_restart.py.)"""
import h5py
import numpy as np
import pytest
from conftest import run_cli

from mpsph.core.particles import RATES
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation
from mpsph.validation.analytic import taylor_green_amplitude, taylor_green_rate


@pytest.mark.slow
def test_the_density_pass_is_the_continuity_term_of_the_rates(case_path):
    """kdk with the continuity equation takes d(rho)/dt from a pass of eq. (1) alone
    (Simulation.density_rate): at a state whose rates were just evaluated it must be the rates
    stage's, to the bit with the volumes of that evaluation, and to roundoff after a rebuild (new
    ghosts and lists, the derived fields computed again)."""
    sim = Simulation(load(case_path("cavity2d"), ["geometry.resolution=20", "numerics.integrator=kdk"]))
    for _ in range(30):
        sim.step()
    for rebuild in (False, True):
        sim.state_changed()
        sim.evaluate()
        f, p = sim.fsel, sim.p
        want = dict(zip(p.gid[f], p.drho[f]))
        assert np.count_nonzero(p.drho[f]) > 0.9 * len(want)
        p.drho[f] = np.nan
        if rebuild:                 # which also reorders the particles in memory
            sim.rebuild()
        sim.density_rate()
        f = sim.fsel
        got, want = p.drho[f], np.array([want[g] for g in p.gid[f]])
        if rebuild:     # the new lists order by the cells the neighbours are in now: other roundoff
            assert np.allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
        else:
            assert np.array_equal(got, want)


def _decay_error(case):
    sim = Simulation(case)
    ts, amps = [0.0], [taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid])]
    while sim.t < case.model.run.end_time - 1e-12:
        sim.step(case.model.run.end_time - sim.t)
        ts.append(sim.t)
        amps.append(taylor_green_amplitude(sim.p.x[sim.fluid], sim.p.v[sim.fluid]))
    rate = -np.polyfit(ts, np.log(amps), 1)[0]
    return rate / taylor_green_rate(case.nu) - 1.0, sim.step_count


@pytest.mark.slow
@pytest.mark.parametrize("density,spatial,agree", [("summation", 0.10, 0.005), ("continuity", 0.20, 0.01)])
def test_kdk_decays_the_taylor_green_vortex_as_the_midpoint_rule_does(case_path, density, spatial, agree):
    """At nx 24 to t = 0.5 (a test's size) both integrators with the same density decay the
    vortex faster than the analytic rate, by the spatial error of so coarse a lattice (measured:
    7.2% with the summation density, 16.7-17.4% with the continuity equation), and their rates
    agree within `agree` (measured: 0.01% and 0.7%): the integrator's own error is small beside
    the spatial one.  kdk takes one evaluation a step, midpoint two."""
    sets = ["geometry.resolution=24", "run.end_time=0.5", f"numerics.density={density}"]
    kdk, n_kdk = _decay_error(load(case_path("tgv2d"), sets + ["numerics.integrator=kdk"]))
    mid, n_mid = _decay_error(load(case_path("tgv2d"), sets))
    assert abs(kdk) < spatial and abs(mid) < spatial, (kdk, mid)
    assert abs(kdk - mid) < agree, (kdk, mid)
    assert abs(n_kdk / n_mid - 1) < 0.02      # the same dt limits: the same steps, half the evaluations


@pytest.mark.parametrize("integrator,kept", [("midpoint", False), ("kdk", True)])
@pytest.mark.slow
def test_a_checkpoint_keeps_the_rates_only_for_kdk(tmp_path, case_path, integrator, kept):
    """kdk starts a step from the rates of the last evaluation, so its checkpoints keep them
    (read back with plain h5py: present, and nonzero); the midpoint rule does not need them,
    and its checkpoints are 23% smaller in 3D without (mpsph check: 263 MB against 340 MB for
    cavity3d at dx 1/100)."""
    sets = ["geometry.resolution=24", "run.max_steps=5", f"numerics.integrator={integrator}",
            "numerics.density=summation"]
    args = ["run", case_path("tgv2d"), "--out", str(tmp_path), "--quiet"]
    for s in sets:
        args += ["--set", s]
    r = run_cli(args)
    assert r.returncode == 0, r.stderr[-2000:]
    (path,) = (tmp_path / "checkpoints").glob("ckpt_*.h5")
    with h5py.File(path, "r") as f:
        g = f["particles"]
        assert all((name in g) == kept for name in RATES)
        if kept:
            assert np.count_nonzero(g["dv"][:]) > 0.9 * g["dv"].size
