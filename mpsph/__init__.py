"""mpsph: MPI-parallel, domain-decomposed SPH for bi-phase thermal flows."""
import os

from .provenance import version as _version

__version__ = _version()   # single source: the package metadata (pyproject.toml)

# numba writes its cache next to the sources by default; keep it out of the
# clone so CI and editable installs do not recompile or dirty the tree.
os.environ.setdefault(
    "NUMBA_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "mpsph", "numba")
)
