"""The parts of the step a scene runs, read from summary.json's "parts" (mpsph.solver.timers): a part a
scene does not need never runs (no walls stage without walls, no interface stages in one
phase, no number density again where nothing moves), the counts follow the integrator (two evaluations a
step with the midpoint rule, one and a continuity pass with kick-drift-kick, which takes the
volumes and walls it reads and not the interface; the shift density
once for each shift of the positions), the parts do not overlap
(their shares sum to at most the wall time), and 2 ranks run the stages as often as one.  An isothermal
scene has no energy stage to leave out: the energy terms are compiled out of the rates' loop
(tests/test_forms.py)."""
import json

import pytest
from conftest import CASES, mpsph

from mpsph.run.runner import run
from mpsph.setup.case import load

STEPS = 3
INTERFACE = ("colour gradient", "curvature", "curvature average", "curvature pass")


def _parts(name, *sets):
    s = run(
        load(str(CASES / f"{name}.toml"), [*sets, f"run.max_steps={STEPS}", "output.interval=0"]),
        progress=False,
    )
    assert s["steps"] == STEPS
    assert sum(v["share"] for v in s["parts"].values()) <= 1.0 + 1e-9, s["parts"]
    return {k: v["calls"] for k, v in s["parts"].items()}


def test_a_periodic_single_phase_scene_runs_no_walls_and_no_interface():
    calls = _parts("tgv2d", "geometry.resolution=12", "numerics.integrator=midpoint")
    assert not set(calls) & {"walls", *INTERFACE}, calls
    assert calls["rates"] == calls["number density"] == 2 * STEPS       # the midpoint rule
    assert calls["halo"] > 0 and calls["updates"] > 0 and calls["reductions"] > 0


def test_kick_drift_kick_evaluates_once_a_step_with_a_continuity_pass():
    calls = _parts("tgv2d", "geometry.resolution=12", "numerics.integrator=kdk",
                   "numerics.density=continuity")
    assert calls["continuity"] == STEPS and calls["rates"] == STEPS + 1, calls     # + the first evaluation


@pytest.mark.parametrize("integrator,calls", [("midpoint", STEPS), ("kdk", STEPS + 1)])
def test_the_shift_density_runs_once_for_each_shift_of_the_positions(integrator, calls):
    """With the density that follows the transport shift, its stage runs where its result is used:
    in the midpoint rule's second evaluation alone (the predictor does not shift the positions),
    and at each kick-drift-kick evaluation (+ the first)."""
    parts = _parts("tgv2d", "geometry.resolution=12", "numerics.density=continuity_shift",
                   f"numerics.integrator={integrator}")
    assert parts["shift density"] == calls, parts


def test_a_walled_single_phase_scene_runs_the_walls_and_no_interface():
    calls = _parts("cavity2d", "geometry.resolution=10")
    assert calls["walls"] == calls["rates"] == 2 * STEPS and not set(calls) & set(INTERFACE), calls


def test_a_scene_whose_particles_never_move_sums_its_volumes_once():
    """Conduction (no flow): positions and densities never change, so the number density runs at
    the first evaluation alone (stages.Stage.positional); the walls and rates follow T."""
    calls = _parts("conduction2d")
    assert calls["number density"] == 1 and calls["walls"] == calls["rates"] == 2 * STEPS, calls


def test_the_drop_runs_the_interface_and_each_curvature_pass():
    calls = _parts("droplet2d", "geometry.resolution=8", "numerics.integrator=midpoint")
    passes = load(str(CASES / "droplet2d.toml")).model.numerics.curvature_passes
    assert calls["colour gradient"] == calls["curvature"] == calls["rates"] == 2 * STEPS, calls
    assert (
        calls["curvature average"] == passes * calls["rates"]
        and calls.get("curvature pass", 0) == (passes - 1) * calls["rates"]
    )


def test_kick_drift_kick_passes_the_density_with_the_volumes_and_walls_not_the_interface():
    """The continuity pass between the drift's halves reads the volumes and the walls' fields
    (stages.feeding): the drop's interface runs at the evaluations alone (fails when the pass
    runs every derived stage: 2 * STEPS + 1 colour gradients)."""
    calls = _parts("droplet2d", "geometry.resolution=8", "numerics.integrator=kdk")
    assert calls["continuity"] == STEPS and calls["number density"] == calls["walls"] == 2 * STEPS + 1, calls
    assert calls["colour gradient"] == calls["curvature"] == calls["rates"] == STEPS + 1, calls


@pytest.mark.slow
def test_two_ranks_run_the_stages_as_often_as_one(tmp_path):
    one = _parts("droplet2d", "geometry.resolution=8")
    r = mpsph(
        2,
        [
            "run",
            str(CASES / "droplet2d.toml"),
            "--out",
            str(tmp_path / "two"),
            "--quiet",
            "--set",
            "geometry.resolution=8",
            "--set",
            f"run.max_steps={STEPS}",
            "--set",
            "output.interval=0",
        ],
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    two = {
        k: v["calls"] for k, v in json.loads((tmp_path / "two" / "summary.json").read_text())["parts"].items()
    }
    stages = ("number density", "walls", "rates", *INTERFACE)
    assert {k: two.get(k) for k in stages} == {k: one.get(k) for k in stages}, (one, two)
    assert two["halo"] >= one["halo"]
