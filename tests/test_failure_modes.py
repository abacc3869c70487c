"""The failure modes the stability map finds (docs/validation/stability.md), each at coarse
resolution: the run stops with the right diagnosis, exit 3, and a summary.json that says so; on 2
ranks at the same step, on the same particle."""
import json

import pytest

from conftest import mpsph


def _unstable(tmp_path, ranks, case, sets, timeout=300):
    out = tmp_path / f"r{ranks}"
    args = ["run", case, "--out", str(out), "--quiet", "--set", "output.interval=0"]
    for s in sets:
        args += ["--set", s]
    r = mpsph(ranks, args, timeout=timeout)
    assert r.returncode == 3, (r.stdout, r.stderr)
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["stopped_by"] == "unstable" and s["steps"] == s["unstable"]["step"]
    return s


@pytest.mark.parametrize("ranks", [0, 2])
def test_too_long_a_time_step_collapses_particles_onto_each_other(tmp_path, case_path, ranks):
    """Taylor-Green at CFL 2 (the map: every method past CFL 1.5) loses 90% of its kinetic
    energy with every field finite and every particle slower than sound: its particles pair up.
    The run stops at the first check where a pair is closer than 0.02 dx."""
    s = _unstable(tmp_path, ranks, case_path("tgv2d"), ["geometry.resolution=20", "numerics.cfl=2", "run.end_time=0.5",
                                                        "run.check_every=5"])
    u = s["unstable"]
    assert u["limit"] == "pair_distance" and u["distance"] < u["bound"] == 0.02 and u["step"] % 5 == 0
    assert "dx from its nearest neighbour" in u["message"] and f"gid {u['gid']}" in u["message"]
    assert s["health"]["closest_pair"]["value"] == u["distance"] and s["health"]["closest_pair"]["step"] == u["step"]
    if ranks:    # the same stop as one rank's
        one = _unstable(tmp_path, 0, case_path("tgv2d"), ["geometry.resolution=20", "numerics.cfl=2",
                                                          "run.end_time=0.5", "run.check_every=5"])
        assert {k: one["unstable"][k] for k in ("step", "gid", "distance")} == {k: u[k] for k in ("step", "gid", "distance")}
