"""mpsph: MPI-parallel, domain-decomposed SPH for bi-phase thermal flows."""
import hashlib
import importlib.util
import os
import sys
from pathlib import Path

from mpsph.core.provenance import version as _version

__version__ = _version()   # single source: the package metadata (pyproject.toml)


def _source_key():
    """A digest of every source file of the package (its subpackages wherever they are installed
    from): numba's cache notices a change only in the file of the function it compiled, not in
    the functions it inlined from other files (the stages inline the kernels), so the cache is
    kept per state of the sources."""
    h = hashlib.sha1()
    roots = [Path(__file__).parent]
    for sub in ("mpsph.decomposition", "mpsph.io"):
        spec = importlib.util.find_spec(sub)
        roots += [Path(p) for p in (spec.submodule_search_locations or [])] if spec else []
    for root in dict.fromkeys(roots):
        for f in sorted(root.rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


# numba writes its cache next to the sources by default; keep it out of the clone (so CI and
# editable installs do not recompile or dirty the tree), in a folder per state of the sources
_base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "mpsph", "numba")
if os.path.basename(_base).startswith("src-"):      # inherited from a process that imported mpsph
    _base = os.path.dirname(_base)
_cache = os.path.join(_base, "src-" + _source_key())
os.environ["NUMBA_CACHE_DIR"] = _cache
if "numba.core.config" in sys.modules:     # numba read its configuration before mpsph was imported
    sys.modules["numba.core.config"].CACHE_DIR = _cache
