#!/usr/bin/env bash
# The device check (jobs/device_check.py): one GPU's figures, written to OUT as they arrive.
#
#   jobs/device_check.sh OUT [--tiny] [--budget SECONDS]
#
# On a machine that has mpsph installed (make's .venv) it runs with that Python; on a bare GPU image
# (numba, numba-cuda, numpy, scipy, mpi4py, h5py, matplotlib, tqdm and nothing of mpsph) it installs
# the working tree and the wheels in .whl/ (pydantic and what it needs, setuptools to build the tree:
# jobs/README.md says how to fetch them) into a folder of its own first, with no network.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: jobs/device_check.sh OUT [--tiny] [--budget SECONDS]" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
out=$1; shift
mkdir -p "$out"
py=${PYTHON:-}
if [ -z "$py" ]; then
  if [ -x "$root/.venv/bin/python" ]; then py=$root/.venv/bin/python; else py=python3; fi
fi
if ! "$py" -c "import mpsph.decomposition, mpsph.io, pydantic" 2>/dev/null; then
  site=${TMPDIR:-/tmp}/mpsph-site
  rm -rf "$site"
  if ls "$root"/.whl/*.whl >/dev/null 2>&1; then
    "$py" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target "$site" "$root"/.whl/*.whl
  fi
  export PYTHONPATH="$site${PYTHONPATH:+:$PYTHONPATH}"
  # the package built from a copy of the working tree (mpsph, mpsph.decomposition, mpsph.io),
  # offline, so that the build leaves nothing in the tree
  src=$(mktemp -d "${TMPDIR:-/tmp}/mpsph-src.XXXXXX")
  cp -r "$root"/{pyproject.toml,README.md,LICENSE,mpsph,decomposition,io} "$src"/
  "$py" -m pip install -q --no-index --no-deps --no-build-isolation --no-compile --no-cache-dir --target "$site" "$src"
  rm -rf "$src"
fi
# the folders this script makes for itself are removed when it ends
made=()
trap 'rm -rf "${made[@]}"' EXIT
# a kernel cache of this check's own, unless one is given: the first scene's first step is then the
# cold compile
if [ -z "${NUMBA_CACHE_DIR:-}" ]; then
  NUMBA_CACHE_DIR=$(mktemp -d "${TMPDIR:-/tmp}/mpsph-numba.XXXXXX"); made+=("$NUMBA_CACHE_DIR")
fi
# the states the steps compare
if [ -z "${MPSPH_CHECK_TMP:-}" ]; then
  MPSPH_CHECK_TMP=$(mktemp -d "${TMPDIR:-/tmp}/mpsph-check.XXXXXX"); made+=("$MPSPH_CHECK_TMP")
fi
export NUMBA_CACHE_DIR MPSPH_CHECK_TMP
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 PYTHONUNBUFFERED=1
cd "$root"
"$py" jobs/device_check.py "$out" "$@" 2>&1 | tee "$out/device_check.log"
