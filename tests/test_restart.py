"""Checkpoint and restart: a run stopped and continued is bitwise the run never stopped (same
rank count, and any other: docs/model.md §7), its output series continues, and a restart refuses a
checkpoint of another case."""
import json
import shutil

import pytest
from conftest import final_state, first_difference, mpsph

SCENES = {  # case, extra settings, steps straight, ranks before and after the restart
    "cavity2d": ("cavity2d", ["geometry.resolution=20"], 200),
    "tgv2d": ("tgv2d", ["geometry.resolution=24"], 200),
    "cavity3d": ("cavity3d", ["geometry.resolution=10"], 60),
    # the one-evaluation integrator starts each step from the rates the checkpoint keeps (with the
    # density that follows the transport shift, its change under the shift among them), and its
    # density pass from volumes computed again
    "tgv2d-kdk": ("tgv2d", ["geometry.resolution=24", "numerics.integrator=kdk",
                            "numerics.density=continuity_shift"], 200),
}


def run(n, case_path, scene, out, steps, restart=False, extra=()):
    case, sets, _ = SCENES[scene]
    args = ["run", case_path(case), "--out", str(out), "--quiet", "--set", f"run.max_steps={steps}",
            "--set", "output.interval=0.05", "--set", "run.steady_tol=0"]
    for s in sets:
        args += ["--set", s]
    if restart:
        args += ["--restart", "latest"]
    r = mpsph(n, args + list(extra))
    assert r.returncode == 0, r.stderr[-3000:]
    return r


@pytest.fixture(scope="module")
def stopped(tmp_path_factory, case_path):
    """(the unbroken run's folder, the folder of the run stopped halfway) of a scene on a rank
    count, each run once for every rank count the test continues it on."""
    made = {}

    def get(scene, before):
        if (scene, before) not in made:
            steps = SCENES[scene][2]
            top = tmp_path_factory.mktemp(f"{scene}-{before}")
            run(before, case_path, scene, top / "straight", steps)
            run(before, case_path, scene, top / "broken", steps // 2)
            made[scene, before] = top / "straight", top / "broken"
        return made[scene, before]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("scene,before,after", [("cavity2d", 2, 2), ("cavity2d", 2, 0), ("tgv2d", 0, 2),
                                                ("cavity3d", 2, 2), ("tgv2d-kdk", 2, 0)])
def test_stopped_and_continued_run_is_bitwise_the_unbroken_run(tmp_path, case_path, stopped, scene, before,
                                                               after):
    steps = SCENES[scene][2]
    straight, half = stopped(scene, before)
    broken = tmp_path / "broken"
    shutil.copytree(half, broken)
    r = run(after, case_path, scene, broken, steps, restart=True)
    assert f"step {steps // 2}" in r.stderr
    a, ta, sa = final_state(straight)
    b, tb, sb = final_state(broken)
    assert sa == sb == steps and ta == tb
    assert first_difference(a, b) is None, f"field, gid of the first difference: {first_difference(a, b)}"
    s = json.loads((broken / "summary.json").read_text())
    assert s["restarts"] == 1 and s["completed"] and s["steps"] == steps
    # the output series continues where the checkpoint left it: the same frames as the unbroken run
    frames = [(d / "fields.xdmf").read_text() for d in (straight, broken)]
    assert frames[0] == frames[1]


@pytest.mark.slow
def test_restart_of_a_finished_run_extends_it(tmp_path, case_path):
    out = tmp_path / "o"
    run(0, case_path, "cavity2d", out, 40)
    run(0, case_path, "cavity2d", out, 40, restart=True)      # nothing left to do
    assert json.loads((out / "summary.json").read_text())["steps"] == 40
    run(0, case_path, "cavity2d", out, 60, restart=True)
    assert final_state(out)[2] == 60


@pytest.mark.slow
def test_restart_refuses_another_case(tmp_path, case_path):
    out = tmp_path / "o"
    run(0, case_path, "cavity2d", out, 20)
    r = mpsph(0, ["run", case_path("cavity2d"), "--out", str(out), "--restart", "latest",
                  "--set", "geometry.resolution=20", "--set", "physics.Ra=1e5", "--set", "run.max_steps=40"])
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert (
        "written for another case (physics.Ra: 10000.0 -> 100000.0)" in line and "ckpt_0000000020.h5" in line
    )


@pytest.mark.slow
def test_restart_latest_without_checkpoints(tmp_path, case_path):
    r = mpsph(0, ["run", case_path("cavity2d"), "--out", str(tmp_path / "o"), "--restart", "latest"])
    assert r.returncode == 2 and "no checkpoint in" in r.stderr
