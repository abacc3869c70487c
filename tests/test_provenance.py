"""Every output says what made it: the version (one source, the package metadata), the git
revision with a dirty flag, the dimension and the resolved case, in summary.json, in every field
file and in every checkpoint (read back with plain h5py); OUT/case.resolved.toml reproduces the
run; a checkpoint of another version warns; compare refuses what it has no table for."""
import importlib.metadata
import json
import subprocess
import sys
import tomllib

import h5py
import numpy as np
import pytest
from conftest import ROOT, run_cli

from mpsph.setup.case import from_dict, load

SETS = ["--set", "geometry.resolution=20", "--set", "run.max_steps=20", "--set", "run.check_every=10",
        "--set", "output.interval=0.02"]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("prov") / "out"
    r = run_cli(
        ["run", str(ROOT / "cases" / "cavity2d.toml"), "--out", str(out), "--quiet", *SETS], timeout=300
    )
    assert r.returncode == 0, r.stderr
    return out


def _git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def _resolved_of(toml_text):
    return from_dict(tomllib.loads(toml_text)).resolved()


@pytest.mark.slow
def test_summary_fields_and_checkpoints_record_what_made_them(first_run):
    s = json.loads((first_run / "summary.json").read_text())
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert s["mpsph_version"] == version == importlib.metadata.version("mpsph")
    head = _git("rev-parse", "HEAD")
    if head.returncode == 0:      # a git checkout that git will read
        assert s["git_revision"] == head.stdout.strip()
        assert s["git_dirty"] == bool(
            _git("status", "--porcelain", "--untracked-files=no", "--", "mpsph").stdout.strip()
        )
    assert s["dim"] == 2
    expect = load(ROOT / "cases" / "cavity2d.toml", [a for a in SETS if a != "--set"]).resolved()
    assert s["case_resolved"] == expect
    assert _resolved_of((first_run / "case.resolved.toml").read_text()) == expect
    files = sorted((first_run / "fields").glob("*.h5")) + sorted((first_run / "checkpoints").glob("*.h5"))
    assert len(files) >= 3
    for path in files:
        with h5py.File(path, "r") as f:
            a = f.attrs
            assert a["mpsph_version"] == version and int(a["dim"]) == 2, path
            assert a["git_revision"] == (s["git_revision"] or "") and int(a["git_dirty"]) == int(
                s["git_dirty"]
            )
            assert _resolved_of(a["case_resolved"]) == expect, path


def test_only_an_edit_to_the_package_makes_a_run_modified(tmp_path, monkeypatch):
    """A checkout whose docs are edited still runs its revision's code; one whose package is edited does
    not."""
    from mpsph.core import provenance
    repo = tmp_path / "checkout"
    (repo / "mpsph").mkdir(parents=True)
    (repo / "docs").mkdir()
    (repo / "mpsph" / "solver.py").write_text("x = 1\n")
    (repo / "docs" / "notes.md").write_text("notes\n")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    for args in (["init", "-q"], ["add", "."], ["commit", "-q", "-m", "one"]):
        subprocess.run(git + args, check=True, capture_output=True)
    monkeypatch.setattr(provenance, "SOURCE_ROOT", repo.resolve())
    state = provenance.git_state.__wrapped__
    assert state()[1] is False
    (repo / "docs" / "notes.md").write_text("edited\n")
    assert state()[1] is False
    (repo / "mpsph" / "solver.py").write_text("x = 2\n")
    rev, dirty = state()
    assert dirty is True and len(rev) == 40


@pytest.mark.slow
def test_the_resolved_case_file_reproduces_the_run(first_run, tmp_path):
    again = tmp_path / "again"
    r = run_cli(["run", str(first_run / "case.resolved.toml"), "--out", str(again), "--quiet"], timeout=300)
    assert r.returncode == 0, r.stderr
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first_run, again))
    assert (a["steps"], a["t_end"], a["nu_mean"]) == (b["steps"], b["t_end"], b["nu_mean"])
    ca, cb = (sorted((d / "checkpoints").glob("*.h5"))[-1] for d in (first_run, again))
    with h5py.File(ca, "r") as fa, h5py.File(cb, "r") as fb:
        for name in fa["particles"]:
            assert np.array_equal(fa["particles"][name][...], fb["particles"][name][...]), name


@pytest.mark.slow
def test_restart_from_the_resolved_file_warns_of_another_version(first_run, tmp_path):
    out = tmp_path / "r"
    r = run_cli(["run", str(first_run / "case.resolved.toml"), "--out", str(out), "--quiet",
                 "--set", "run.max_steps=10"], timeout=300)
    assert r.returncode == 0, r.stderr
    ckpt = sorted((out / "checkpoints").glob("*.h5"))[-1]
    with h5py.File(ckpt, "r+") as f:
        f.attrs["mpsph_version"] = "0.0.1"
    r = run_cli(["run", str(first_run / "case.resolved.toml"), "--out", str(out), "--quiet",
                 "--set", "run.max_steps=12", "--restart", "latest"], timeout=300)
    assert r.returncode == 0, r.stderr
    assert "written by mpsph 0.0.1" in r.stderr
    assert json.loads((out / "summary.json").read_text())["steps"] == 12


def _compare(tmp_path, summary):
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(summary))
    return subprocess.run(
        [sys.executable, "-m", "mpsph.app.compare", str(path)], capture_output=True, text=True
    )


CAVITY = {
    "case": "c",
    "flow": "natural-convection",
    "Ra": 1e4,
    "dx": 0.05,
    "steps": 10,
    "t_end": 1.0,
    "steady": True,
    "nu_mean": 2.08,
    "nu_hot": 2.10,
    "u_max": 1.0,
    "u_max_y": 0.8,
    "v_max": 1.0,
    "v_max_x": 0.1,
}


def test_compare_scores_the_cube_against_its_3d_references(tmp_path):
    r = _compare(tmp_path, {**CAVITY, "dim": 3, "nu_hot_midplane": 2.30})
    assert r.returncode == 0, r.stderr
    assert "2.0542" in r.stdout and "2.23%" in r.stdout and "Tric" in r.stdout and "secondary" in r.stdout
    assert "2.2500" in r.stdout and "2.22%" in r.stdout           # the symmetry plane
    assert "de Vahl Davis" not in r.stdout


@pytest.mark.parametrize("summary,why", [
    ({**CAVITY, "dim": 3, "Ra": 1e5}, "no reference in the cube (3D)"),
    ({**CAVITY, "dim": 2, "Ra": 2e4}, "no reference in de Vahl Davis (2D)"),
    (CAVITY, "does not say its dimension"),
    ({**CAVITY, "dim": 2, "nu_mean": None}, "not a heated-cavity run"),
    ({"case": "tgv2d", "flow": "taylor-green", "dim": 2}, "flow 'taylor-green' has no published reference"),
    ({"case": "old", "dim": 2, "nu_mean": 2.0}, "names no flow mpsph knows"),
])
def test_compare_refuses_a_summary_without_a_reference_table(tmp_path, summary, why):
    r = _compare(tmp_path, summary)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and why in lines[0] and not r.stdout, r.stderr
