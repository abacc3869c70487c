"""numba's cache is shared by every checkout of the same sources: a function compiled in one copy
of the package is loaded, not compiled again, by a copy at another path (a fresh clone, a CI job)
whose files are newer; a copy whose compiled code's sources differ compiles its own, and one that
differs elsewhere (the command line) loads what the first compiled."""
import json
import os
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

from mpsph.core.numba_cache import compiled_sources

# compile (or load) one cached function of the package and say how numba got it
PROBE = ("import json, mpsph; from mpsph.sph.eos import root7; root7(2.0); "
         "s = root7.stats; print(json.dumps([sum(s.cache_hits.values()), "
         "sum(s.cache_misses.values()), mpsph.__file__]))")


def checkout(where):
    """A copy of the package laid out as installed (decomposition/ and io/ inside mpsph/)."""
    pkg = where / "mpsph"
    shutil.copytree(ROOT / "mpsph", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("decomposition", "io"):
        shutil.copytree(ROOT / name, pkg / name, ignore=shutil.ignore_patterns("__pycache__"))
    return where


def probe(tree, cache):
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    r = subprocess.run([sys.executable, "-c", PROBE], cwd=tree, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    hits, misses, path = json.loads(r.stdout.strip().splitlines()[-1])
    assert path.startswith(str(tree)), path
    return hits, misses


def second_probe(tmp_path, changed=None):
    """Probe a first checkout on an empty cache, then a second one with a comment appended to its
    file `changed` (a path within mpsph/, or none): how numba got the function the second time."""
    cache = tmp_path / "cache"
    first, second = checkout(tmp_path / "a"), checkout(tmp_path / "b")
    assert probe(first, cache) == (0, 1)
    if changed:
        with open(second / "mpsph" / changed, "a") as f:
            f.write("\n# another state of the sources\n")
    return probe(second, cache)


@pytest.mark.slow
def test_a_second_checkout_loads_what_the_first_compiled(tmp_path):
    assert second_probe(tmp_path) == (1, 0)


@pytest.mark.slow
def test_changed_sources_compile_their_own(tmp_path):
    assert second_probe(tmp_path, "core/particles.py") == (0, 1)


@pytest.mark.slow
def test_a_change_outside_the_compiled_sources_keeps_the_cache(tmp_path):
    assert second_probe(tmp_path, "app/cli.py") == (1, 0)


def test_the_compiled_sources_are_the_numba_modules_and_what_they_import():
    found = set(compiled_sources())
    assert {"mpsph.sph.rates", "mpsph.sph.loops", "mpsph.decomposition.decide", "mpsph.gpu.stages",
            "mpsph.measures.convection"} <= found                                   # numba functions
    assert {"mpsph.core.particles", "mpsph.sph.model", "mpsph.core.static"} <= found  # what they import
    assert not found & {"mpsph.app.cli", "mpsph.run.runner", "mpsph.setup.schema", "mpsph.scenes.cavity"}


@pytest.mark.slow
def test_a_function_being_compiled_elsewhere_is_waited_for(tmp_path):
    """While another process holds a function's compile lock (it is compiling it), a process
    that needs the function waits, then loads what was written instead of compiling it too."""
    import fcntl
    import time

    from mpsph.sph.eos import root7
    lock = root7._cache._cache_file._index_path + ".lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        other = subprocess.Popen([sys.executable, "-c", PROBE], cwd=ROOT, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        time.sleep(8.0)            # the probe alone takes about 2 s
        assert other.poll() is None, "the probe did not wait for the lock: " + other.stderr.read()[-500:]
    finally:
        os.close(fd)
    out, err = other.communicate(timeout=120)
    assert other.returncode == 0, err[-2000:]
    hits, misses, _ = json.loads(out.strip().splitlines()[-1])
    assert hits + misses == 1
