"""Generated bad input: every case file in cases/, every key the validator knows (and every key
the file sets) set to nan, inf, 1e400, a string, a wrong-shaped list and an empty list; an
unknown key in every section; damaged files.  Each must be refused by `mpsph check` with exit
2, at most 3 lines on stderr, no traceback, nothing on stdout.  The corpus runs in-process
(thousands of cases in seconds); a sample goes through `mpsph run` as a subprocess to show
that a refused run writes nothing.
"""
import random
import tomllib
import typing

import pytest
from conftest import CASES, run_cli

from mpsph.app import cli
from mpsph.setup import schema as C

CASE_FILES = sorted(CASES.glob("*.toml"))

# (key, mutation) pairs that are legitimate values, and why
ACCEPTED = {
    ("case.name", "string"): "any string is a name",
    ("output.fields", "empty"): "x is always written: an empty list writes the positions alone",
}


def _schema_keys(model, prefix=""):
    """(dotted key, is a list) for every leaf of a section model."""
    for name, fld in model.model_fields.items():
        ann = fld.annotation
        inner = [a for a in typing.get_args(ann) if isinstance(a, type) and issubclass(a, C._Strict)]
        sub = inner[0] if inner else ann
        if isinstance(sub, type) and issubclass(sub, C._Strict):
            yield from _schema_keys(sub, f"{prefix}{name}.")
        else:
            is_list = "list" in str(ann).lower()
            yield f"{prefix}{name}", is_list


def _file_keys(tree, prefix=""):
    for k, v in tree.items():
        if isinstance(v, dict):
            yield from _file_keys(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}"


SCHEMA = dict(_schema_keys(C.CaseModel))


def _mutations(key, dim):
    """The values a key is set to, in --set (TOML) syntax."""
    if SCHEMA[key]:
        wrong = '[["x"]]' if key == "output.fields" else "[" + ", ".join(["1.0"] * (dim + 1)) + "]"
    else:
        wrong = "[1.0, 2.0]"
    return {
        "nan": "nan",
        "inf": "inf",
        "1e400": "1e400",
        "string": '"hot"',
        "wrong list": wrong,
        "empty": "[]",
    }


def _corpus():
    for path in CASE_FILES:
        raw = tomllib.loads(path.read_text())
        dim = raw["case"]["dim"]
        keys = sorted(set(SCHEMA) | set(_file_keys(raw)))
        for key in keys:
            for what, value in _mutations(key, dim).items():
                yield path, key, what, value


def _check(capsys, args):
    """`mpsph check ARGS` in this process: (exit code, stdout, stderr)."""
    capsys.readouterr()
    try:
        rc = cli.main(["check", *args])
    except SystemExit as exc:     # argparse
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _refused(rc, out, err, what):
    assert rc == 2, f"{what}: exit {rc}, expected 2; stdout: {out[:300]!r} stderr: {err[:300]!r}"
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3 and "Traceback" not in err, f"{what}: {err!r}"
    assert lines[0].startswith("mpsph: error: ") and not out, f"{what}: {err!r} {out!r}"


@pytest.mark.slow
def test_every_leaf_key_refuses_non_finite_strings_and_wrong_lists(capsys):
    corpus = list(_corpus())
    assert len(corpus) > 3000          # 11 case files x about 60 keys x 6 values
    accepted = 0
    for path, key, what, value in corpus:
        rc, out, err = _check(capsys, [str(path), "--set", f"{key}={value}"])
        label = f"{path.name}: {key} = {value} ({what})"
        if (key, what) in ACCEPTED:
            assert rc == 0, f"{label} is legitimate ({ACCEPTED[key, what]}) but was refused: {err}"
            accepted += 1
        else:
            _refused(rc, out, err, label)
    assert accepted == len(CASE_FILES) * len(ACCEPTED)


SECTIONS = ["case", "geometry", "geometry.drop", "boundary", "boundary.x_lo", "physics", "physics.ratios",
            "initial", "numerics", "parallel", "run", "output", "checkpoint", "no_such_section"]


@pytest.mark.parametrize("path", CASE_FILES, ids=lambda p: p.stem)
def test_an_unknown_key_in_every_section_is_refused(capsys, path):
    for section in SECTIONS:
        rc, out, err = _check(capsys, [str(path), "--set", f"{section}.colour=1"])
        _refused(rc, out, err, f"{path.name}: {section}.colour")
        if section != "geometry.drop" or "drop" in path.read_text():
            assert "unknown key" in err, err


def _damaged(path, tmp_path):
    text = path.read_bytes()
    junk = bytes(random.Random(7).randrange(256) for _ in range(400))
    return {"empty": b"", "binary junk": junk, "truncated": text[: len(text) // 2],
            "cut mid-line": text[: text.index(b"=") + 1],
            "unknown section": text + b"\n[turbulence]\nmodel = \"k-epsilon\"\n",
            "not UTF-8": text.replace(b"name = \"", b"name = \"\xff", 1)}


@pytest.mark.parametrize("path", CASE_FILES, ids=lambda p: p.stem)
def test_damaged_files_are_refused(capsys, path, tmp_path):
    for what, data in _damaged(path, tmp_path).items():
        bad = tmp_path / f"{what.replace(' ', '_')}.toml"
        bad.write_bytes(data)
        rc, out, err = _check(capsys, [str(bad)])
        _refused(rc, out, err, f"{path.name}, {what}")


SAMPLE = [  # through `mpsph run`: exit 2, one line, no output folder
    (["--set", "boundary.x_lo.temperature=nan"], "boundary.x_lo.temperature: must be a finite number"),
    (["--set", "boundary.x_hi.temperature=1e400"], "boundary.x_hi.temperature: must be a finite number"),
    (["--set", "boundary.x_hi.temperature=1.0"], "natural-convection needs walls at two different "
                                                 "temperatures"),
    (["--set", "run.end_time=inf"], "run.end_time: Input should be a finite number"),
    (["--set", "initial.T_linear=true"], "initial.T_linear: needs fixed temperatures on y_lo and y_hi"),
    (["--set", "physics.Pr=1e-320"], "it must be positive and finite"),
    (["--set", "boundary.z_lo.type=wall"], "boundary.z_lo: a 2D case has only the faces"),
    (["--set", "numerics.kernel=[]"], "numerics.kernel"),
    (["--set", "geometry.size=[1.0,0.04]", "--set", 'boundary.y_hi={type="symmetry"}'],
     "geometry.size[1]: an extent with a symmetry face must be at least the neighbour radius"),
]


@pytest.mark.parametrize("extra,expect", SAMPLE, ids=[s[1][:40] for s in SAMPLE])
@pytest.mark.slow
def test_a_refused_run_writes_nothing(extra, expect, tmp_path, case_path):
    out = tmp_path / "deeper" / "out"
    r = run_cli(["run", case_path("cavity2d"), "--out", str(out), *extra], timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mpsph: error: ") and expect in lines[0], r.stderr
    assert not (tmp_path / "deeper").exists()


@pytest.mark.slow
def test_a_damaged_file_through_run_writes_nothing(tmp_path):
    bad = tmp_path / "junk.toml"
    bad.write_bytes(bytes(range(256)))
    r = run_cli(["run", str(bad), "--out", str(tmp_path / "out")], timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "not a text file" in r.stderr and not (tmp_path / "out").exists()
