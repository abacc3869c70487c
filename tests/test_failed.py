"""A run that ran to its end with its physics gone wrong says so (mpsph.scenes.base.Scene.failures):
summary.json's "failed", the result line, and `mpsph compare`.  The figures are those of kept runs
of docs/validation/stability.md that completed: a static drop at density ratio 1000 whose jump came
out 21.9 times Laplace's, and one whose phases mixed."""
import json

from mpsph.app import compare
from mpsph.scenes import SCENES

DROP = SCENES["drop"]


def at_rest(**figures):
    s = {"flow": DROP.flow, "case": "laplace2d", "Ca": 1.0, "sigma_T": 0.0, "dp_error": -0.004,
         "v_spurious_max": 2e-4, "health": {"mixed_share": {"value": 0.0, "step": 10, "t": 1.0}}}
    s.update(figures)
    return s


def test_a_resolved_static_drop_has_not_failed():
    assert DROP.failures(at_rest()) == []


def test_a_jump_many_times_laplaces_has_failed():
    (why,) = DROP.failures(at_rest(dp_error=20.9))
    assert why == "the pressure jump 21.9 times Laplace's"


def test_mixing_phases_and_spurious_currents_have_failed():
    s = at_rest(dp_error=4.58, v_spurious_max=0.146, health={"mixed_share": {"value": 0.003125, "step": 400,
                                                                              "t": 12.5}})
    assert DROP.failures(s) == [
        "the phases mixing: 0.31% of the particles have more than three quarters of their neighbours of the "
        "other phase (t = 12.5)",
        "the pressure jump 5.58 times Laplace's",
        "spurious currents 0.15 of the capillary velocity",
    ]


def test_a_moving_drop_is_not_held_to_laplaces_jump():
    assert DROP.failures(at_rest(dp_error=3.0, sigma_T=-0.5)) == []             # migrating
    assert DROP.failures(at_rest(dp_error=3.0, period_lamb=5.7)) == []          # oscillating


def test_compare_flags_a_failed_run(tmp_path, capsys):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(at_rest(dp_error=20.9)))
    code = compare.main([str(path)])
    out = capsys.readouterr()
    assert out.out.splitlines()[0] == "FAILED: the pressure jump 21.9 times Laplace's"
    assert code == 2 and "no published reference" in out.err        # and a drop has no table
