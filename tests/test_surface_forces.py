"""The interface's forces on their own against exact integrals (issue 14), at the start of the
drop cases (the lattice, the initial linear temperature T = y, so grad T = e_y):

- a flat interface (the plane x = 1 between the phases) with T linear along it: the colour
  band integrates to one per unit length, sum |grad C| V = L, and the total Marangoni force is
  sigma_T dT/ds per unit length, both to 1%, at density ratios 1, 0.5 and 0.1;
- a circle of radius R in the uniform gradient G e_y: the Marangoni force (I - n n) sigma_T
  grad T integrates to sigma_T G (2 pi R - pi R) e_y = sigma_T G pi R e_y (a sphere: sigma_T G
  (4 pi R^2 - 4/3 pi R^2) = 8/3 pi R^2 sigma_T G); the normal force of a uniform surface
  tension integrates to zero;
- the totals are the same on 2 ranks as on 1 (exact sums).
The totals are those of mpsph.drops.surface_forces, which evaluates the rates stage's own CSF
term (scheme.csf).  Scaling its Marangoni part by 1.1 fails the flat and the circle tests
(tried: the flat totals come out 1.102, the circles 1.119-1.123, the sphere 1.127)."""
import json
import math

import numpy as np
import pytest

from conftest import CASES, mpirun
from surface_force_driver import WINDOW, totals

DRIVER = CASES.parent / "tests" / "surface_force_driver.py"
LENGTH = WINDOW[1] - WINDOW[0]


@pytest.mark.parametrize("resolution", [20, 30, 60])        # R/dx 10, 15, 30
@pytest.mark.parametrize("rho", [1.0, 0.5, 0.1])
def test_flat_interface_colour_and_marangoni_force_per_length(resolution, rho):
    """Measured: colour 1.0009 L, Marangoni 1.0018 sigma_T G L at every ratio and resolution (the
    lattice's kernel sums); the normal force 0 to roundoff."""
    case, s = totals(CASES / "droplet2d.toml", "flat", [f"geometry.resolution={resolution}",
                                                         f"physics.ratios.rho={rho}"])
    assert abs(s["colour"] / LENGTH - 1.0) < 0.01, s["colour"]
    fx, fy = np.asarray(s["marangoni"]) / (case.sigma_T * LENGTH)
    assert abs(fy - 1.0) < 0.01 and abs(fx) < 1e-6, (fx, fy)
    assert np.all(np.abs(s["normal"]) < 1e-9 * abs(case.sigma_T)), s["normal"]


@pytest.mark.parametrize("resolution", [20, 30, 40])        # R/dx 10, 15, 20
def test_circle_marangoni_force_against_its_integral(resolution):
    """Measured: the Marangoni total 1.018, 1.021, 1.017 times sigma_T G pi R, and the colour
    band 1.017-1.020 times the perimeter (the band's own excess, which the force keeps)."""
    case, s = totals(CASES / "droplet2d.toml", "circle", [f"geometry.resolution={resolution}"])
    exact = case.sigma_T * math.pi * case.radius
    fx, fy = np.asarray(s["marangoni"]) / exact
    assert abs(fy - 1.0) < 0.03 and abs(fx) < 1e-6, (fx, fy)
    assert abs(s["colour"] / (2 * math.pi * case.radius) - 1.0) < 0.03, s["colour"]


def test_circle_normal_force_of_a_uniform_tension_vanishes():
    """Without the Marangoni stress sigma is uniform and sum sigma kappa grad C V must vanish: to
    1e-6 of sigma0 times the perimeter (measured: roundoff)."""
    case, s = totals(CASES / "droplet2d.toml", "circle", ["physics.marangoni=false"])
    scale = case.sigma0 * 2 * math.pi * case.radius
    assert np.all(np.abs(s["force"]) < 1e-6 * scale), s["force"]


@pytest.mark.slow
def test_sphere_marangoni_force_against_its_integral():
    """R/dx 6 (droplet3d at resolution 12), measured 1.024 times 8/3 pi R^2 sigma_T G."""
    case, s = totals(CASES / "droplet3d.toml", "circle", ["geometry.resolution=12"])
    exact = case.sigma_T * 8.0 / 3.0 * math.pi * case.radius**2
    f = np.asarray(s["marangoni"]) / exact
    assert abs(f[1] - 1.0) < 0.04 and abs(f[0]) < 1e-6 and abs(f[2]) < 1e-6, f


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["flat", "circle"])
def test_totals_on_two_ranks_are_the_one_rank_totals(tmp_path, shape):
    out = {}
    for n in (1, 2):
        r = mpirun(n, [str(DRIVER), str(CASES / "droplet2d.toml"), shape, str(tmp_path / f"{n}.json"),
                       "--set", "geometry.resolution=20"])
        assert r.returncode == 0, r.stderr[-2000:]
        out[n] = json.loads((tmp_path / f"{n}.json").read_text())
    assert out[1] == out[2]
