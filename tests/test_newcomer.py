"""The README's first command on a fresh copy: the Makefile's `run` target, exactly as it
stands, in a copy of the repository with no runs/ folder, must work (the runs/ folder it
writes into is made by the run).  The copy uses this test session's virtual environment, which
make sees as up to date, so nothing is installed."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

VENV = Path(sys.executable).resolve().parents[1] if (Path(sys.prefix) / ".stamp-deps").exists() else None


def _fresh_copy(dest):
    """The files git tracks (or, outside a checkout, the tree without build products)."""
    listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True)
    if listed.returncode == 0 and listed.stdout:
        for rel in listed.stdout.decode().split("\0"):
            if rel and (ROOT / rel).is_file():
                (dest / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(ROOT / rel, dest / rel)
    else:
        shutil.copytree(ROOT, dest, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns(".venv", "runs", ".git", "__pycache__"))


@pytest.mark.skipif(VENV is None or shutil.which("make") is None,
                    reason="needs make and the virtual environment `make venv` builds")
@pytest.mark.slow
def test_make_run_works_in_a_fresh_copy(tmp_path):
    copy = tmp_path / "clone"
    copy.mkdir()
    _fresh_copy(copy)
    assert not (copy / "runs").exists()
    # older than the venv's stamps, so that make does not reinstall the project from the copy
    os.utime(copy / "pyproject.toml", (0, 0))
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    r = subprocess.run(
        [
            "make",
            "run",
            f"VENV={Path(sys.prefix)}",
            "ARGS=--quiet --set geometry.resolution=20 --set run.max_steps=40",
        ],
        cwd=copy,
        env=env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert (copy / "runs" / "cavity2d" / "summary.json").is_file()
    assert (copy / "runs" / "cavity2d" / "case.resolved.toml").is_file()
    assert "de Vahl Davis" in r.stdout, r.stdout
    assert "pip" not in r.stdout + r.stderr, "make reinstalled the environment"
