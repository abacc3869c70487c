"""The health values of mpsph.solver.health against states built to show each: the closest pair, the
density deviation and the share at the EOS clamp, the phases mixing; and their worst over a
run in summary.json."""
import json

import pytest
from conftest import run_cli

from mpsph.run.runner import run
from mpsph.setup.case import load
from mpsph.solver import health
from mpsph.solver.simulation import Simulation

# the paper's kernel and density, which the cavity's case file leaves for Wendland's and the summation
PAPER = ["numerics.kernel=quintic", "numerics.density=continuity"]


def _fresh(case_path, name, *sets):
    sim = Simulation(load(case_path(name), list(sets)))
    sim.refresh()
    return sim


def test_an_unperturbed_lattice_has_its_closest_pair_one_spacing_apart(case_path):
    # the first wall layer sits dx/2 behind the wall surface, the first fluid layer dx/2 before it; the
    # density from eq. (1), which starts at the EOS's
    h = health.measure(_fresh(case_path, "cavity2d", "geometry.resolution=10", "numerics.density=continuity"))
    assert h["closest_pair"] == pytest.approx(1.0, rel=1e-12)
    assert h["density_deviation"] < 1e-3 and h["eos_clamp_share"] == 0.0 and h["mixed_share"] == 0.0


def test_two_particles_pushed_together_and_a_pulled_apart_fluid(case_path):
    sim = _fresh(case_path, "cavity2d", "geometry.resolution=10")
    i, j = int(sim.fluid[12]), int(sim.fluid[13])      # neighbours along y
    sim.p.x[j] = sim.p.x[i] + [0.0, 0.1 * sim.case.dx]
    sim.p.rho[sim.fluid[:5]] = 0.9 * sim.case.rho0     # five particles below the clamp
    h = health.measure(sim)
    assert h["closest_pair"] == pytest.approx(0.1, rel=1e-9)
    assert h["density_deviation"] == pytest.approx(0.1, rel=1e-9)
    assert h["eos_clamp_share"] == pytest.approx(5 / sim.fluid.size, rel=1e-12)


def test_a_particle_of_the_ambient_inside_the_drop_is_mixed(case_path):
    sim = _fresh(case_path, "laplace2d", "geometry.resolution=20")
    assert health.measure(sim)["mixed_share"] == 0.0     # the interface itself is not mixing
    f = sim.fluid
    centre = ((sim.p.x[f] - sim.case.model.geometry.drop.center) ** 2).sum(axis=1).argmin()
    assert sim.p.phase[f[centre]] == 1
    sim.p.phase[f[centre]] = 0
    assert health.measure(sim)["mixed_share"] == pytest.approx(1 / f.size, rel=1e-12)


@pytest.mark.slow
def test_the_continuity_density_leaves_the_particles_that_the_transport_shift_moves(case_path):
    """The cavity at Ra 1e4, resolution 16, to t = 8 with the continuity density: its largest
    departure from m/V reaches 5.3% with the transport velocity's shift (the particles gather at
    the walls, the density does not follow) and stays at 0.58% with the background pressure in
    the momentum equation instead; at resolution 20 the shifted run's density is 3.4 to 3.9% high by
    t = 40 and 5.7 to 6.2% by t = 100 (by distance from the walls), while the particles' own mean
    is not.  By summation it is rounding.  With eq. (1) taken at the particles' motion, the shift
    included (density "continuity_shift"), the shifted run's density follows them: 0.45%."""
    def drift(*sets):
        s = run(load(case_path("cavity2d"), ["geometry.resolution=16", "run.end_time=8.0", "run.steady_tol=0",
                                             "run.check_every=50", *PAPER, *sets]), progress=False)
        return s["health"]["density_drift"]["value"]
    shifted, unshifted = drift(), drift("numerics.transport=false")
    assert shifted > 0.03 and shifted > 5.0 * unshifted, (shifted, unshifted)
    assert unshifted < 0.01, unshifted
    followed = drift("numerics.density=continuity_shift")
    assert followed < 0.01 and shifted > 5.0 * followed, (shifted, followed)
    assert drift("numerics.density=summation", "run.end_time=1.0") < 1e-12


@pytest.mark.slow
def test_the_summary_keeps_the_worst_over_the_run(tmp_path, case_path):
    out = tmp_path / "h"
    r = run_cli(["run", case_path("tgv2d"), "--out", str(out), "--quiet", "--set", "geometry.resolution=20",
                 "--set", "run.max_steps=40", "--set", "run.check_every=10"], timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    h = s["health"]
    assert set(h) == set(health.WORST)
    # the perturbed lattice (0.2 dx) starts with pairs closer than dx; the worst is at a check
    assert 0.4 < h["closest_pair"]["value"] < 1.0 and h["closest_pair"]["step"] in (10, 20, 30, 40)
    assert h["mixed_share"]["value"] == 0.0
