"""The interface's forces on their own against exact integrals (mpsph.app.surface_check,
at the start of the drop cases: the lattice, the initial linear temperature T = y):

- a flat interface (the plane x = 1 between the phases) with T linear along it: the colour
  band integrates to one per unit length and the total Marangoni force is sigma_T dT/ds per
  unit length, both to 1%, at density ratios 1, 0.5 and 0.1;
- a circle and a sphere in the uniform gradient: the Marangoni force against its integral
  (pi R sigma_T G, 8/3 pi R^2 sigma_T G); the normal force of a uniform surface tension
  vanishes;
- where the interface meets a face: the plane through the y walls (and the z symmetry faces in
  3D), and a drop cut in half (a quarter) by symmetry faces through its centre; the wall
  particles take the phase of the fluid before them (mpsph.sph.walls.walls_at), so the colour
  band and the Marangoni force are as in the interior (before that, the plane's band and force
  fell 1-4% short near the walls with a spurious normal force of 0.84 of the Marangoni force),
  and a symmetry face reflects the particles in front of it, so the cut drop's forces are the
  whole drop's;
- the totals are the same on 2 ranks as on 1 (exact sums).
- the split of the Marangoni force between the phases, by their viscosities, in both forms;
- the surface stress's form (numerics.surface_force = "stress"): no net force on a shaken
  lattice, where CSF's is a few per cent of the Marangoni force, and the flat interface's
  Marangoni force as CSF's.
The totals are those of the rates stage's own surface force (mpsph.sph.surface.surface_force).
Scaling CSF's Marangoni part by 1.1 fails the flat and the curved tests (tried: the flat totals come
out 1.102, the circles 1.119-1.123, the sphere 1.127), and the plane through the walls in 2D and 3D
(tried: all 7 fail); the cut-drop tests compare against the whole drop or the normal force and pass
either way."""
import json

import numpy as np
import pytest
from conftest import CASES, mpirun

from mpsph.app.surface_check import build, compare, surface_forces
from mpsph.setup.case import load


def _check(case, shape, sets):
    return compare(load(CASES / f"{case}.toml", sets), shape)


@pytest.mark.parametrize("resolution", [20, 30, 60])        # R/dx 10, 15, 30
@pytest.mark.parametrize("rho", [1.0, 0.5, 0.1])
def test_flat_interface_colour_and_marangoni_force_per_length(resolution, rho):
    """Measured: colour 1.0009, Marangoni 1.0018 at every ratio and resolution (the lattice's
    kernel sums); the normal force 0 to roundoff."""
    r = _check("droplet2d", "flat", [f"geometry.resolution={resolution}", f"physics.ratios.rho={rho}"])
    assert abs(r["colour"] - 1.0) < 0.01, r["colour"]
    fx, fy = r["marangoni"]
    assert abs(fy - 1.0) < 0.01 and abs(fx) < 1e-6, (fx, fy)
    assert np.all(np.abs(r["normal"]) < 1e-9), r["normal"]


@pytest.mark.parametrize("form", ["csf", "stress"])
@pytest.mark.parametrize("rho,mu", [(1.0, 0.5), (0.5, 0.5), (0.1, 1.0), (1.0, 2.0)])
def test_flat_interface_splits_the_marangoni_force_by_viscosity(form, rho, mu):
    """R/dx 10: the drop's particles take mu_1 / (mu_0 + mu_1) of the Marangoni force whatever
    the density ratio, the total staying 1.0018.  CSF's force is the particle's own: measured
    exact to 4 digits.  The stress form's is the divergence of the stress of the neighbours, on
    both sides: measured 1/2 + 0.538 (mu_1 / (mu_0 + mu_1) - 1/2), at every density ratio.
    Before the split the share was the colour gradient's density weight's, 1/2 at rho_r = 1
    whatever mu_r, and the Stokes drop at mu_r = 0.5 migrated 5.7% slow at rho_r = 1, 1.1% at
    rho_r = 0.5 (docs/validation/droplet.md)."""
    r = _check(
        "droplet2d",
        "flat",
        [
            "geometry.resolution=20",
            f"physics.ratios.rho={rho}",
            f"physics.ratios.mu={mu}",
            f"numerics.surface_force={form}",
        ],
    )
    exact = mu / (1.0 + mu)
    want = exact if form == "csf" else 0.5 + 0.538 * (exact - 0.5)
    assert abs(r["marangoni_share"] - want) < 1e-3, (r["marangoni_share"], exact)
    assert abs(r["marangoni"][1] - 1.0) < 0.01, r["marangoni"]


@pytest.mark.parametrize("resolution", [20, 30])            # R/dx 10, 15
@pytest.mark.parametrize("rho", [1.0, 0.5, 0.1])
def test_flat_interface_through_the_walls(resolution, rho):
    """The plane x = 1 over the whole height, to the y walls: measured colour 1.0009, Marangoni
    1.0016 and no normal force, as away from the walls (without the walls' phase: 0.987-0.991,
    0.982-0.989 and a normal force along x of -0.84)."""
    r = _check("droplet2d", "flat-walls", [f"geometry.resolution={resolution}", f"physics.ratios.rho={rho}"])
    assert abs(r["colour"] - 1.0) < 0.005, r["colour"]
    assert abs(r["marangoni"][1] - 1.0) < 0.005, r["marangoni"]
    assert np.all(np.abs(r["normal"]) < 1e-3), r["normal"]


@pytest.mark.parametrize("resolution,rho", [(30, 1.0), (30, 0.5), (30, 0.1), (60, 0.5)])   # R/dx 15, 30
def test_half_drop_on_a_symmetry_face_has_the_whole_drops_forces(resolution, rho):
    """A drop centred on the symmetry face x = 0: the face reflects the particles in front of it
    (their images are the ghosts behind it), so its colour band, Marangoni force and normal force
    along y are the whole drop's to rounding (measured within 1e-13)."""
    sets = [f"geometry.resolution={resolution}", f"physics.ratios.rho={rho}"]
    half = _check("droplet2d", "circle", ["geometry.drop.center=[0,1]", *sets])
    whole = _check("droplet2d", "circle", sets)
    for got, want in ((half["colour"], whole["colour"]), (half["marangoni"][1], whole["marangoni"][1]),
                      (half["normal"][1], whole["normal"][1])):
        assert got == pytest.approx(want, rel=1e-11), (half, whole)


@pytest.mark.parametrize("resolution", [20, 30, 40])        # R/dx 10, 15, 20
def test_circle_marangoni_force_against_its_integral(resolution):
    """Measured: the Marangoni total 1.018, 1.021, 1.017 of pi R sigma_T G, the colour band
    1.017-1.020 of the perimeter (the band's own excess, which the force keeps)."""
    r = _check("droplet2d", "circle", [f"geometry.resolution={resolution}"])
    fx, fy = r["marangoni"]
    assert abs(fy - 1.0) < 0.03 and abs(fx) < 1e-6, (fx, fy)
    assert abs(r["colour"] - 1.0) < 0.03, r["colour"]


@pytest.mark.parametrize("rho,within", [(1.0, 0.03), (0.1, 0.04)])
def test_circle_marangoni_force_at_other_density_ratios(rho, within):
    """R/dx 15; measured 1.013 at the density ratio 1 and 1.034 at 0.1 (the colour band as much
    too long: its excess on a curved interface grows as the ratio falls)."""
    r = _check("droplet2d", "circle", [f"physics.ratios.rho={rho}"])
    assert abs(r["marangoni"][1] - 1.0) < within, r["marangoni"]


@pytest.mark.parametrize("resolution", [30, 60])
def test_circle_band_curvature_and_net_force_at_equal_densities(resolution):
    """At the density and viscosity ratios 1 the band's mean curvature is 1/R to 1% (measured
    0.9976, 0.9975 at R/dx 15, 30 with the case's three passes of the curvature average) and the
    Marangoni and normal forces cancel to 1% of either (measured +0.3%, +0.6%; one pass -0.3%,
    +0.2%).  Where the phases' weights differ (the density ratios 0.5 and 0.1, or mu_r = 0.5
    at rho_r = 1, whose Marangoni stress takes a third on the drop's side: +1.1% at R/dx 15)
    they do not (docs/validation/surface-forces.md)."""
    r = _check("droplet2d", "circle", [f"geometry.resolution={resolution}", "physics.ratios.rho=1.0",
                                       "physics.ratios.mu=1.0"])
    assert abs(r["curvature"] - 1.0) < 0.01, r["curvature"]
    assert abs(r["total"][1]) < 0.01, r["total"]


def test_circle_normal_force_of_a_uniform_tension_vanishes():
    """Without the Marangoni stress sigma is uniform and sum sigma kappa grad C V must vanish:
    to 1e-6 of sigma0 times the perimeter (measured: roundoff)."""
    case = load(CASES / "droplet2d.toml", ["physics.marangoni=false"])
    sim, _ = build(case, "circle")
    total = surface_forces(sim)["force"]
    assert np.all(np.abs(total) < 1e-6 * case.sigma0 * 2 * np.pi * case.radius), total


STRESS = "numerics.surface_force=stress"


@pytest.mark.parametrize("resolution", [20, 30])            # R/dx 10, 15
def test_stress_form_flat_interface_marangoni_force_per_length(resolution):
    """Away from the walls the stress's divergence gives CSF's Marangoni force (measured 1.0018)."""
    r = _check("droplet2d", "flat", [f"geometry.resolution={resolution}", STRESS])
    fx, fy = r["marangoni"]
    assert abs(fy - 1.0) < 0.01 and abs(fx) < 1e-6, (fx, fy)
    assert np.all(np.abs(np.subtract(r["total"], r["marangoni"])) < 1e-9), r


@pytest.mark.parametrize("form,conserves", [("stress", True), ("csf", False)])
def test_stress_form_exerts_no_net_force_on_a_shaken_lattice(form, conserves):
    """The drop on a lattice shaken by 0.1 dx (R/dx 15): the stress form's pair sum cancels to
    roundoff (1e-9 of the Marangoni force), CSF's total is a few per cent of it (the control)."""
    r = _check("droplet2d", "circle", ["initial.perturb=0.1", f"numerics.surface_force={form}"])
    net = float(np.max(np.abs(r["total"])))
    assert (net < 1e-9) == conserves and (conserves or net > 0.01), r["total"]


@pytest.mark.slow
def test_sphere_marangoni_force_against_its_integral():
    """R/dx 6 (droplet3d at resolution 12), measured 1.024 of 8/3 pi R^2 sigma_T G."""
    f = _check("droplet3d", "circle", ["geometry.resolution=12"])["marangoni"]
    assert abs(f[1] - 1.0) < 0.04 and abs(f[0]) < 1e-6 and abs(f[2]) < 1e-6, f


@pytest.mark.slow
def test_plane_through_walls_and_symmetry_faces_in_3d():
    """The plane x = 1 of droplet3d (R/dx 6) meets the y walls and the z symmetry faces: measured
    colour 1.0004, Marangoni 0.9994 of their integrals over the whole plane, no normal force
    (without the faces' phase: 0.954, 0.946 and -1.63 along x)."""
    r = _check("droplet3d", "flat-walls", ["geometry.resolution=12"])
    assert abs(r["colour"] - 1.0) < 0.005 and abs(r["marangoni"][1] - 1.0) < 0.005, r
    assert np.all(np.abs(r["normal"]) < 1e-3), r["normal"]


# shape, settings: the totals on two ranks, each rank count's checks in one mpirun
ON_TWO_RANKS = [("flat", []), ("circle", []), ("flat-walls", []), ("circle", ["geometry.drop.center=[0,1]"]),
                ("circle", ["initial.perturb=0.1", STRESS])]
CHECKS = ("import json, sys; from mpsph.app.surface_check import main; "
          "sys.exit(max(map(main, json.loads(sys.argv[1]))))")


@pytest.mark.slow
def test_totals_on_two_ranks_are_the_one_rank_totals(tmp_path):
    out = {}
    for n in (1, 2):
        checks = [[str(CASES / "droplet2d.toml"), "--shape", shape, "--json", str(tmp_path / f"{k}_{n}.json"),
                   "--set", "geometry.resolution=20", *(a for s in sets for a in ("--set", s))]
                  for k, (shape, sets) in enumerate(ON_TWO_RANKS)]
        r = mpirun(n, ["-c", CHECKS, json.dumps(checks)])
        assert r.returncode == 0, r.stderr[-2000:]
        out[n] = [json.loads((tmp_path / f"{k}_{n}.json").read_text()) for k in range(len(ON_TWO_RANKS))]
    for scene, one, two in zip(ON_TWO_RANKS, out[1], out[2]):
        assert one == two, scene
