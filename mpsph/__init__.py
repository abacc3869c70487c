"""mpsph: MPI-parallel, domain-decomposed SPH for bi-phase thermal flows."""
from mpsph.core import numba_cache as _numba_cache
from mpsph.core.provenance import version as _version

__version__ = _version()   # single source: the package metadata (pyproject.toml)

_numba_cache.configure()
