"""The failure modes the stability map finds (docs/validation/stability.md), each at coarse
resolution in a second or two: the run stops with the right diagnosis, exit 3, and a
summary.json that says so; on 2 ranks at the step and particle of 1."""
import json

import pytest
from conftest import mpsph

# the stability map's method: the code's defaults, 15 P0 of background pressure and eq. (1) included
TGV = ["geometry.resolution=20", "run.end_time=1", "run.check_every=5", "numerics.background=15",
       "numerics.integrator=midpoint", "numerics.density=continuity"]
MODES = {     # limit -> case, settings
    # past CFL 1.5 at low Mach every method of the map loses most of its kinetic energy with every
    # field finite and every particle slower than sound: its particles collapse onto each other
    "pair_distance": ("tgv2d", TGV + ["numerics.cfl=2", "numerics.mach=0.05"]),
    # at CFL 1 and Mach 0.05 a particle outruns the sound (the map: from CFL 0.75 with Wendland)
    "sound_speed": ("tgv2d", TGV + ["numerics.cfl=1", "numerics.mach=0.05"]),
    # the heated cavity at CFL 1: with Wendland a particle crosses a wall within 20 steps at every Ra
    # of the Rayleigh map (kick-drift-kick: step 12), whose runs take eq. (1)
    "wall": ("cavity2d", ["geometry.resolution=20", "numerics.cfl=1", "numerics.kernel=wendland",
                          "numerics.density=continuity", "numerics.integrator=kdk", "run.end_time=1"]),
}


def _unstable(out, ranks, case, sets):
    args = ["run", case, "--out", str(out), "--quiet", "--set", "output.interval=0"]
    for s in sets:
        args += ["--set", s]
    r = mpsph(ranks, args, timeout=300)
    assert r.returncode == 3, (r.stdout, r.stderr)
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["stopped_by"] == "unstable" and s["steps"] == s["unstable"]["step"]
    assert f"gid {s['unstable']['gid']}" in s["unstable"]["message"] and s["unstable"]["message"] in r.stderr
    return s


@pytest.mark.parametrize("limit", sorted(MODES))
@pytest.mark.slow
def test_the_run_stops_on_the_limit_the_map_found_on_1_and_2_ranks(tmp_path, case_path, limit):
    case, sets = MODES[limit]
    one = _unstable(tmp_path / "r1", 0, case_path(case), sets)
    u = one["unstable"]
    assert u["limit"] == limit, u
    if limit == "pair_distance":
        assert (
            u["distance"] < u["bound"] == 0.005
            and u["step"] % 5 == 0
            and "dx from its nearest neighbour" in u["message"]
        )
        assert one["health"]["closest_pair"] == {"value": u["distance"], "step": u["step"], "t": u["t"]}
    elif limit == "wall":
        assert u["step"] < 20 and u["axis"] in "xy" and u["bound"] == pytest.approx(0.5 / 20), u
    else:
        assert u["speed"] > u["bound"] == one["sound_speed"]
    two = _unstable(tmp_path / "r2", 2, case_path(case), sets)["unstable"]
    assert {k: v for k, v in two.items()} == u


def test_a_division_by_zero_in_a_stage_is_a_diagnosis_not_a_crash(case_path):
    """Two particles on one spot divide by their distance (the kernel gradient's 1/r): the stages'
    loops give inf or nan there (numpy's error model, mpsph.core.static.njit) and the run stops on the
    fields that are not finite; numba's default raised inside the parallel loop, a SystemError."""
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    from mpsph.solver.stability import Unstable
    sim = Simulation(load(case_path("tgv2d"), ["geometry.resolution=12"]))
    i, j = int(sim.fluid[3]), int(sim.fluid[4])
    sim.p.x[j] = sim.p.x[i]
    with pytest.raises(Unstable) as exc:
        sim.step()
    assert exc.value.diagnosis["limit"] == "finite", exc.value.diagnosis
