#!/bin/bash
# Run a case on this machine: RANKS MPI ranks, the cores shared out among them as numba threads.
#
#   jobs/local.sh CASE [RANKS] [-- MPSPH_ARGS...]
#   jobs/local.sh cases/cavity2d.toml 2 -- --set geometry.resolution=100 --restart latest
#
# RANKS (default 1) ranks of CORES/RANKS numba threads each (at least 1); --oversubscribe only
# when RANKS exceeds CORES.  Ranks are not bound to cores (Open MPI binds each of 1 or 2 ranks to a
# single core, which its threads would then share).  Environment:
#   OUT     output folder        (default runs/<case file name without .toml>)
#   CORES   cores to share out   (default: nproc)
#   MPIRUN  Open MPI launcher    (default mpirun)
#   MPSPH   mpsph executable     (default .venv/bin/mpsph of this repository)
set -euo pipefail

die() { echo "local.sh: error: $*" >&2; exit 2; }
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

(($#)) || die "usage: jobs/local.sh CASE [RANKS] [-- MPSPH_ARGS...]"
CASE=$1
shift
RANKS=1
if (($#)) && [[ $1 != -- ]]; then RANKS=$1; shift; fi
if (($#)); then
  [[ $1 == -- ]] || die "unexpected argument '$1' (mpsph options go after --)"
  shift
fi

CORES=${CORES:-$(nproc)}
MPIRUN=${MPIRUN:-mpirun}
MPSPH=${MPSPH:-$ROOT/.venv/bin/mpsph}
[[ -f $CASE ]] || die "case file '$CASE' not found"
[[ $RANKS =~ ^[1-9][0-9]*$ ]] || die "RANKS must be a positive integer, got '$RANKS'"
[[ $CORES =~ ^[1-9][0-9]*$ ]] || die "CORES must be a positive integer, got '$CORES'"
[[ -x $MPSPH ]] || die "mpsph executable '$MPSPH' not found: run 'make venv' or set MPSPH"
command -v "$MPIRUN" >/dev/null || die "MPI launcher '$MPIRUN' not found on PATH: set MPIRUN"
if [[ -z ${OUT:-} ]]; then
  name=$(basename "$CASE")
  OUT=runs/${name%.toml}
  mkdir -p runs
fi

threads=$((CORES / RANKS))
export NUMBA_NUM_THREADS=$((threads > 0 ? threads : 1))
launch=("$MPIRUN" -n "$RANKS" --bind-to none)
if ((RANKS > CORES)); then launch+=(--oversubscribe); fi
cmd=("${launch[@]}" "$MPSPH" run "$CASE" --out "$OUT" "$@")
echo "+ NUMBA_NUM_THREADS=$NUMBA_NUM_THREADS ${cmd[*]}" >&2
exec "${cmd[@]}"
