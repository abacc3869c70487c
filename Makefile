# mpsph -- developer entry points.
#
#   make test              build the venv if needed, lint (ruff), then pytest: the full suite, 2 workers
#                          (PYTEST_ARGS=..., TEST_WORKERS=0|N)
#   make test-quick        the same without the tests marked slow, in one process (under 2 minutes, cache filled)
#   make run               run the heated cavity (cases/cavity2d.toml) and compare with de Vahl Davis  (ARGS=..., LAUNCH="mpirun -n 4")
#   make info              print `mpsph info`
#   make clean             remove .venv/ and runs/
#
# `make venv` (a dependency of run/test/info) bootstraps a fresh Debian machine:
# system MPI + parallel HDF5 via apt (when root), a .venv with mpi4py built against
# the system mpicc, h5py built against parallel HDF5 (both built once per machine into
# WHEELS, ~/.cache/mpsph/wheels, and installed from there), and `pip install -e '.[test,cuda]'`.
# Progress is recorded in stamp files inside .venv/, so a finished venv is a no-op.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.ONESHELL:
.DEFAULT_GOAL := test
.DELETE_ON_ERROR:

PYTHON      ?= python3
VENV        := .venv
PY          := $(VENV)/bin/python
PIP         := $(PY) -m pip --disable-pip-version-check
PYTEST_ARGS ?=
# pytest-xdist workers of `make test` (each one numba thread; tests/conftest.py), tests handed out as
# workers free up (worksteal: the long oscillation test does not hold back a module); 0 = in one process
TEST_WORKERS ?= 2
ARGS        ?=
# Optional launcher for `make run`, e.g. LAUNCH="mpirun -n 4".
LAUNCH      ?=

# Debian packages providing MPI, parallel HDF5, and a C compiler for mpicc.
APT_PKGS := openmpi-bin libopenmpi-dev libhdf5-openmpi-dev pkg-config gcc

# ---------------------------------------------------------------------------
# Environment for every recipe (and for the processes they start).
# ---------------------------------------------------------------------------
# Numba's on-disk cache lives outside the clone so `make clean` / fresh clones reuse it.
export NUMBA_CACHE_DIR ?= $(HOME)/.cache/mpsph/numba
# mpi4py and h5py built against this system's MPI and parallel HDF5, kept across clones
WHEELS ?= $(HOME)/.cache/mpsph/wheels
# Let mpirun run as root (CI containers), and allow more ranks than cores.
# Open MPI 4.x (Debian 12 ships 4.1.4) reads OMPI_MCA_rmaps_*; Open MPI 5 moved the
# mapper into PRRTE (PRTE_MCA_*). Each ignores the other's name, so set both.
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
export PRTE_MCA_rmaps_default_mapping_policy := :oversubscribe
# Shared-memory BTL without CMA/ptrace single-copy (fails in unprivileged containers).
# The component is "vader" in 4.x and "sm" in 5.x (where "vader" is a deprecated alias).
# Before apt has installed Open MPI the version is unknown: assume 4.x (Debian 12).
OMPI_MAJOR := $(shell mpirun --version 2>/dev/null | sed -n 's/.*(Open MPI) \([0-9][0-9]*\)\..*/\1/p')
ifneq ($(filter 5 6 7 8 9,$(OMPI_MAJOR)),)
export OMPI_MCA_btl_sm_single_copy_mechanism := none
else
export OMPI_MCA_btl_vader_single_copy_mechanism := none
endif

STAMP_SYS  := $(VENV)/.stamp-sys
STAMP_BASE := $(VENV)/.stamp-base
STAMP_MPI  := $(VENV)/.stamp-mpi
STAMP_DEPS := $(VENV)/.stamp-deps

.PHONY: venv run test test-quick info clean

venv: $(STAMP_DEPS)

# 1. System packages (apt, only when something is missing).
$(STAMP_SYS):
	@missing=""
	if command -v dpkg-query >/dev/null 2>&1; then
	  for p in $(APT_PKGS); do
	    dpkg-query -W -f='$${Status}' "$$p" 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"
	  done
	else
	  echo "warning: no dpkg here; assuming MPI, parallel HDF5 and pkg-config are installed" >&2
	fi
	if [ -n "$$missing" ]; then
	  if [ "$$(id -u)" -eq 0 ]; then
	    echo ">> apt-get install$$missing"
	    export DEBIAN_FRONTEND=noninteractive
	    apt-get update -q
	    apt-get install -y -q --no-install-recommends $$missing
	  else
	    echo "error: missing system packages:$$missing -- run: sudo apt-get install -y$$missing" >&2
	    exit 1
	  fi
	fi
	for t in mpicc mpirun pkg-config; do
	  command -v $$t >/dev/null || { echo "error: '$$t' not found on PATH" >&2; exit 1; }
	done
	$(PYTHON) -m venv $(VENV)
	touch $@

# 2. venv + build tools. numba is resolved together with numpy here so that the
#    numpy h5py is compiled against is one numba accepts (no later downgrade).
$(STAMP_BASE): $(STAMP_SYS)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q Cython pkgconfig "setuptools>=77" wheel numpy numba
	touch $@

# 3. mpi4py against the system mpicc; h5py against parallel HDF5 (never a wheel).
$(STAMP_MPI): $(STAMP_BASE)
	multiarch=$$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -print-multiarch 2>/dev/null || true)
	# Parallel HDF5 dirs: from pkg-config (the -I/-L entries that mention hdf5),
	# falling back to Debian's layout.
	inc=$$(pkg-config --cflags-only-I hdf5-openmpi 2>/dev/null | tr ' ' '\n' | sed -n 's/^-I//p' | grep -m1 hdf5 || true)
	lib=$$(pkg-config --libs-only-L hdf5-openmpi 2>/dev/null | tr ' ' '\n' | sed -n 's/^-L//p' | grep -m1 hdf5 || true)
	[ -n "$$inc" ] || inc=/usr/include/hdf5/openmpi
	[ -n "$$lib" ] || lib=/usr/lib/$$multiarch/hdf5/openmpi
	[ -f "$$inc/H5pubconf.h" ] || { echo "error: parallel HDF5 headers not found in $$inc" >&2; exit 1; }
	grep -q '^#define H5_HAVE_PARALLEL 1' "$$inc/H5pubconf.h" || { echo "error: HDF5 in $$inc is not a parallel build" >&2; exit 1; }
	# The two wheels are built once per system (Python, MPI, HDF5 and the numpy they compile
	# against) into WHEELS, so that a fresh clone on the same machine installs them in seconds.
	key=$$( { $(PY) -c 'import sys, numpy; print(sys.version, numpy.__version__)'; mpicc -show; mpirun --version; \
	          grep -E '^#define H5_VERSION ' "$$inc/H5pubconf.h"; echo "$$inc $$lib"; } | sha256sum | cut -c1-16)
	wheels="$(WHEELS)/$$key"
	mkdir -p "$$wheels"
	# (each is built in a folder of its own and moved in whole, so an interrupted build leaves none)
	if ! ls "$$wheels"/mpi4py-*.whl >/dev/null 2>&1; then
	  echo ">> building mpi4py with $$(command -v mpicc) into $$wheels"
	  tmp=$$(mktemp -d "$$wheels/.build.XXXXXX")
	  CC=mpicc $(PIP) wheel --no-deps --no-binary=mpi4py --no-build-isolation --no-cache-dir -w "$$tmp" "mpi4py>=4.0"
	  mv "$$tmp"/mpi4py-*.whl "$$wheels"/ && rm -rf "$$tmp"
	fi
	$(PIP) install -q --no-deps --no-index --find-links "$$wheels" mpi4py
	if ! ls "$$wheels"/h5py-*.whl >/dev/null 2>&1; then
	  echo ">> building h5py against parallel HDF5 (include=$$inc lib=$$lib) into $$wheels"
	  tmp=$$(mktemp -d "$$wheels/.build.XXXXXX")
	  CC=mpicc HDF5_MPI=ON HDF5_INCLUDEDIR="$$inc" HDF5_LIBDIR="$$lib" \
	    $(PIP) wheel --no-deps --no-binary=h5py --no-build-isolation --no-cache-dir -w "$$tmp" "h5py>=3.10"
	  mv "$$tmp"/h5py-*.whl "$$wheels"/ && rm -rf "$$tmp"
	fi
	$(PIP) install -q --no-deps --no-index --find-links "$$wheels" h5py
	$(PY) -c "import h5py, sys; c = h5py.get_config(); sys.exit(0 if c.mpi else 'error: h5py was built WITHOUT MPI support')"
	$(PY) -c "import mpi4py.MPI as M, h5py; print('>> mpi4py', M.Get_library_version().splitlines()[0], '| h5py', h5py.version.version, 'HDF5', h5py.version.hdf5_version, 'mpi =', h5py.get_config().mpi)"
	touch $@

# 4. The project itself (editable) + test deps and the cuda extra (numba-cuda: the tests compile
#    the pair bodies to PTX, no GPU needed); redone when pyproject.toml changes.
#    vtk is a test-only dependency (independent XDMF reader), kept out of pyproject.
$(STAMP_DEPS): pyproject.toml $(STAMP_MPI)
	$(PIP) install -q -e '.[test,cuda]' vtk
	$(PY) -c "import h5py, sys; sys.exit(0 if h5py.get_config().mpi else 'error: h5py lost MPI support (replaced by a wheel?)')"
	touch $@

run: venv
	$(LAUNCH) $(VENV)/bin/mpsph run cases/cavity2d.toml --out runs/cavity2d $(ARGS)
	$(PY) -m mpsph.compare runs/cavity2d/summary.json

test: venv
	$(PY) -m ruff check --no-cache .
	$(PY) -m pytest $(if $(filter-out 0,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist worksteal) --durations=15 --quick-promise $(PYTEST_ARGS)

test-quick: venv
	$(PY) -m ruff check --no-cache .
	$(PY) -m pytest -m "not slow" --quick-promise $(PYTEST_ARGS)

info: venv
	$(VENV)/bin/mpsph info

clean:
	rm -rf $(VENV) runs/
