"""Bad input: one line naming the key and what is allowed, exit 2, nothing written.
An unstable run stops with step, time, particle and the limit broken."""
import faulthandler
import json
import os
import signal
import stat

import numpy as np
import pytest
from conftest import mpsph, run_cli

from mpsph.app import cli
from mpsph.setup.case import CaseError, load
from mpsph.solver.simulation import Simulation
from mpsph.solver.stability import Unstable

BAD = [
    (["--set", "physics.Rb=1e4"], "physics.Rb: unknown key"),
    (["--set", "physics.Ra=hot"], "physics.Ra"),
    (["--set", "physics.Ra=-1e4"], "physics.Ra: Input should be greater than 0"),
    (["--set", "geometry.resolution=3"], "geometry.resolution: Input should be greater than or equal to 8"),
    (["--set", "numerics.kernel=cubic"], "numerics.kernel"),
    (["--set", "physics.flow=convection"], "physics.flow"),
    (["--set", "geometry.size=[1.0]"], "geometry.size: needs 2 entries"),
    (["--set", "boundary.x_hi.type=periodic"], "periodic on one side needs periodic on the other"),
    (["--set", "numerics.cfl=5"], "numerics.cfl: Input should be less than or equal to 4"),
    (["--set", "physics.Pr=0"], "physics.Pr: Input should be greater than 0"),
    (["--set", "run.max_steps=0"], "run.max_steps"),
    (["--set", "geometry.size=[1.01, 1.0]"], "whole number of dx"),
    (["--set", "novalue"], "expected key=value"),
]


@pytest.mark.parametrize("extra,expect", BAD)
def test_bad_input_one_line_exit_2_nothing_written(extra, expect, tmp_path, case_path, capfd):
    """The command's own function (test_missing_case_file runs the command in a process of its own)."""
    out = tmp_path / "out"
    try:
        code = cli.main(["run", case_path("cavity2d"), "--out", str(out), *extra])
    finally:
        faulthandler.unregister(signal.SIGUSR2)      # the run's stack dump, registered on the capture
    err = capfd.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert expect in lines[0], lines[0]
    assert lines[0].startswith("mpsph: error: ")
    assert not out.exists()


@pytest.mark.slow
def test_missing_case_file(tmp_path):
    r = run_cli(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")], timeout=60)
    assert r.returncode == 2 and "not found" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_stress_form_refuses_a_drop_that_meets_a_face(case_path):
    """The surface stress's form needs an interface clear of walls and symmetry faces."""
    with pytest.raises(CaseError, match="surface_force = 'stress': the drop comes within -0.5 of the x "
                                        "faces"):
        load(case_path("droplet2d"), ["numerics.surface_force=stress", "geometry.drop.center=[0,1]"])
    load(case_path("droplet2d"), ["numerics.surface_force=stress"])       # the case's drop, R from each face


def test_flow_needs_its_groups(case_path):
    with pytest.raises(CaseError, match="flow 'taylor-green' needs Re"):
        load(case_path("cavity2d"), ["physics.flow=taylor-green"])


@pytest.mark.slow
def test_unwritable_output_folder(tmp_path, case_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    if os.access(ro, os.W_OK):  # root ignores permission bits: use a path below a file instead
        target = tmp_path / "afile" / "out"
        (tmp_path / "afile").write_text("")
    else:
        target = ro / "out"
    r = run_cli(["run", case_path("cavity2d"), "--out", str(target), "--set", "run.max_steps=1"], timeout=120)
    assert r.returncode == 2 and "not writable" in r.stderr, r.stderr


def test_unstable_run_names_step_time_particle_and_limit(case_path):
    sim = Simulation(load(case_path("tgv2d")))
    k = int(sim.fluid[7])
    sim.p.v[k] = [50.0, 0.0]              # far above the sound speed c = 10
    with pytest.raises(Unstable) as exc:
        sim.step()
    msg = str(exc.value)
    assert "step 1" in msg and "t = " in msg and f"gid {sim.p.gid[k]}" in msg and "sound speed" in msg
    d = exc.value.diagnosis
    assert (d["step"], d["gid"], d["limit"], d["bound"]) == (1, sim.p.gid[k], "sound_speed", sim.case.c)
    assert 45 < d["speed"] < 55 and d["t"] == sim.t


def test_a_particle_behind_a_wall_is_diagnosed_with_its_axis(case_path):
    sim = Simulation(load(case_path("cavity2d"), ["geometry.resolution=10"]))
    k = int(sim.fluid[0])
    sim.p.x[k, 1] = sim.lo[1] - 0.6 * sim.case.dx       # beyond the first dummy layer
    sim.p.v[k] = 0.0
    with pytest.raises(Unstable) as exc:
        sim.step()
    d = exc.value.diagnosis
    assert (d["limit"], d["axis"], d["gid"], d["bound"]) == ("wall", "y", sim.p.gid[k], 0.5 * sim.case.dx), d
    assert "left the domain through axis y" in str(exc.value)


@pytest.mark.parametrize("ranks", [0, 2])
@pytest.mark.slow
def test_unstable_cli_exit_code(tmp_path, case_path, ranks):
    """Driven past every safeguard (the paper's quintic kernel and eq. (1) density, no background
    pressure, so tensile-unstable; Ra = 1e6 at dx = 1/20; the sound speed lowered to Mach 0.3, CFL
    0.5) the cavity blows up within a few
    hundred steps: the run must stop with the diagnosis, exit 3, and a summary that says so
    (completed false, the diagnosis as the error line gives it), no RESUME marker; on 2 ranks
    every rank stops at the same step, with one diagnosis."""
    out = tmp_path / "u"
    r = mpsph(
        ranks,
        [
            "run",
            case_path("cavity2d"),
            "--out",
            str(out),
            "--set",
            "numerics.kernel=quintic",
            "--set",
            "numerics.density=continuity",
            "--set",
            "numerics.transport=false",
            "--set",
            "numerics.background=0",
            "--set",
            "physics.Ra=1e6",
            "--set",
            "geometry.resolution=20",
            "--set",
            "numerics.mach=0.3",
            "--set",
            "numerics.delta_rho=0.1",
            "--set",
            "numerics.cfl=0.5",
            "--set",
            "run.end_time=30",
        ],
        timeout=300,
    )
    assert r.returncode == 3, (r.stdout, r.stderr)
    errors = [
        ln for ln in r.stderr.splitlines() if ln.startswith("mpsph: error")
    ]  # mpirun adds its own lines
    assert len(errors) == 1, r.stderr
    err = errors[0]
    assert "run unstable: step" in err and "gid" in err and "limit" in err
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["stopped_by"] == "unstable" and "kinetic_energy" not in s
    u = s["unstable"]
    assert err == f"mpsph: error: run unstable: {u['message']}"
    assert (
        f"step {u['step']}, t = {u['t']:.6g}" in err and f"gid {u['gid']}" in err and u["step"] == s["steps"]
    )
    assert u["limit"] in ("finite", "sound_speed", "wall") and len(u["x"]) == 2
    assert not (out / "RESUME").exists()


@pytest.mark.slow
def test_summary_fields(tmp_path, case_path):
    out = tmp_path / "s"
    r = run_cli(["run", case_path("cavity2d"), "--out", str(out), "--quiet", "--set", "run.max_steps=20",
                 "--set", "geometry.resolution=20", "--set", "run.check_every=10"], timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    for key in ("case", "ranks", "particles", "steps", "t_end", "wall_time_s", "particle_steps_per_s",
                "nu_hot", "nu_cold", "nu_mean", "u_max", "v_max", "steady"):
        assert key in s, key
    assert s["steps"] == 20 and s["ranks"] == 1 and s["case"] == "cavity2d"
    assert np.isfinite(s["nu_mean"])
    prof = np.array(s["nu_local_hot"])
    assert prof.shape == (20, 2) and np.allclose(prof[:, 0], (np.arange(20) + 0.5) / 20)
    assert np.mean(prof[:, 1]) == __import__("pytest").approx(s["nu_hot"])


@pytest.mark.slow
def test_compare_prints_reference_table(tmp_path):
    import subprocess
    import sys

    s = {
        "case": "cavity2d",
        "flow": "natural-convection",
        "dim": 2,
        "Ra": 1e4,
        "dx": 0.02,
        "steps": 10,
        "t_end": 1.0,
        "steady": True,
        "nu_mean": 2.25,
        "nu_hot": 2.24,
        "u_max": 16.0,
        "u_max_y": 0.82,
        "v_max": 19.5,
        "v_max_x": 0.12,
    }
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(s))
    out = subprocess.run(
        [sys.executable, "-m", "mpsph.app.compare", str(path)], capture_output=True, text=True
    )
    assert out.returncode == 0
    assert "2.2430" in out.stdout and "0.31%" in out.stdout   # de Vahl Davis Nu-bar and the error
    assert "Nu hot (scheme)" not in out.stdout                 # a summary without the walls' heat
    s.update(nu_hot_q=2.26, nu_cold_q=2.25, heat_imbalance=0.0044)
    path.write_text(json.dumps(s))
    out = subprocess.run(
        [sys.executable, "-m", "mpsph.app.compare", str(path)], capture_output=True, text=True
    )
    assert out.returncode == 0
    assert "Nu hot (scheme)" in out.stdout and "0.98%" in out.stdout          # 2.26 against 2.238
    assert "hot 2.2600, cold 2.2500, the fluid's net gain +0.44%" in out.stdout
