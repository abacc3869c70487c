"""The package as pip installs it from the tree (not editable: as the device check installs it on a
bare GPU image, jobs/device_check.sh): every module of mpsph, its scenes and its two subpackages
imports from the installed copy alone, and pyproject.toml lists every package folder of the tree."""
import os
import shutil
import subprocess
import sys
import tomllib

import pytest
from conftest import ROOT


def test_pyproject_lists_every_package_folder():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(project["tool"]["setuptools"]["packages"])
    where = project["tool"]["setuptools"]["package-dir"]
    folders = {name: ROOT / path for name, path in where.items()}
    found = {".".join([name, *p.parent.relative_to(folder).parts]) for name, folder in folders.items()
             for p in folder.rglob("__init__.py") if "__pycache__" not in p.parts}
    assert found - listed == set(), f"package folders pyproject.toml leaves out: {sorted(found - listed)}"


@pytest.mark.slow
def test_an_installed_copy_imports_every_module(tmp_path):
    src, site = tmp_path / "src", tmp_path / "site"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src)
    for name in ("mpsph", "decomposition", "io"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-index",
            "--no-deps",
            "--no-build-isolation",
            "--no-compile",
            "--target",
            str(site),
            str(src),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    modules = sorted(
        ".".join(["mpsph", *p.relative_to(site / "mpsph").with_suffix("").parts]).removesuffix(".__init__")
        for p in (site / "mpsph").rglob("*.py")
    )
    assert {"mpsph.scenes.cavity", "mpsph.decomposition.halo", "mpsph.io.checkpoint"} <= set(modules)
    code = ("import importlib, sys; [importlib.import_module(m) for m in sys.argv[1:]]; "
            "import mpsph; print(mpsph.__file__)")
    r = subprocess.run([sys.executable, "-c", code, *modules], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(site)), timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().startswith(str(site))


@pytest.mark.slow
def test_a_run_that_builds_no_k_d_tree_does_not_import_scipy_spatial(tmp_path):
    """scipy.spatial is a third of a second of a process's start: a run whose measures need no k-d
    tree (the Taylor-Green vortex) leaves it unimported (numba imports scipy, not its spatial
    part); the cavity's wall fit imports it."""
    sets = ["geometry.resolution=12", "run.max_steps=2", "run.check_every=1"]
    probe = ("import os, sys; os.makedirs(sys.argv[2]); from mpsph.run.runner import run; "
             f"from mpsph.setup.case import load; run(load(sys.argv[1], {sets!r}), out_dir=sys.argv[2], "
             "progress=False); print('scipy.spatial' in sys.modules)")
    found = {}
    for case in ("tgv2d", "cavity2d"):
        args = [sys.executable, "-c", probe, str(ROOT / "cases" / f"{case}.toml"), str(tmp_path / case)]
        r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        found[case] = r.stdout.strip().splitlines()[-1]
    assert found == {"tgv2d": "False", "cavity2d": "True"}
