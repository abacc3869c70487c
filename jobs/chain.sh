#!/bin/bash
#SBATCH --job-name=mpsph-chain
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --signal=USR1@300
#SBATCH --output=%x-%j.out
#
# A restart chain: one run carried through as many batch jobs as its wall time needs.
#
#   sbatch jobs/chain.sh CASE [OUT] [-- MPSPH_ARGS...]
#   CASE=cases/cavity3d.toml OUT=runs/c3d CHAIN_MAX=50 sbatch jobs/chain.sh
#   bash jobs/chain.sh CASE [OUT] [-- MPSPH_ARGS...]     # first job here (in an salloc, say); the rest submitted
# Each job runs `mpsph run CASE --out OUT [--restart latest] [--max-walltime T] MPSPH_ARGS`, with
# --restart latest once OUT/checkpoints holds a checkpoint and T as in jobs/slurm.sh (SIGUSR1 300 s
# before the limit, --max-walltime as a second safeguard).  Then: mpsph failed -> the chain stops
# with its exit status; OUT/RESUME left (stopped early) -> the job submits this script again with
# the same arguments and environment, up to CHAIN_MAX jobs; no OUT/RESUME -> the run is complete.
# Options given on the first sbatch command line are not repeated by the resubmissions: put them in
# the #SBATCH lines or in SBATCH_* variables (SBATCH_TIMELIMIT, SBATCH_PARTITION, ...), which are.
# Environment (all carried to the next job):
#   CASE, OUT              case file and output folder, when not given as arguments
#                          (OUT default runs/<case file name without .toml>)
#   CHAIN_MAX              most jobs in the chain (default 20)
#   CHAIN_JOB              this job's number in the chain (set by the chain; default 1)
#   MPSPH_SUBMIT           submit command (default sbatch)
#   MPSPH_LAUNCH           launcher (default srun; set but empty: none)
#   MPSPH                  mpsph executable (default: mpsph on PATH)
#   MPSPH_WALLTIME         --max-walltime to pass (default inside a job: slurm, the job's time left)
#   NUMBA_CACHE_DIR        numba's cache on a shared file system (default $HOME/.cache/mpsph/numba)
set -euo pipefail

# module load python/3.11 openmpi hdf5/parallel
# source "$HOME/mpsph/.venv/bin/activate"

die() { echo "chain.sh: error: $*" >&2; exit 2; }

ARGS=("$@")
pos=()
while (($#)) && [[ $1 != -- ]]; do pos+=("$1"); shift; done
if (($#)); then shift; fi
((${#pos[@]} <= 2)) || die "usage: jobs/chain.sh CASE [OUT] [-- MPSPH_ARGS...] (mpsph options go after --)"
CASE=${pos[0]:-${CASE:-}}
OUT=${pos[1]:-${OUT:-}}
MPSPH=${MPSPH:-mpsph}
CHAIN_MAX=${CHAIN_MAX:-20}
CHAIN_JOB=${CHAIN_JOB:-1}
[[ -n $CASE ]] || die "no case: give CASE as the first argument or in the environment"
[[ -f $CASE ]] || die "case file '$CASE' not found (from $PWD)"
[[ $CHAIN_MAX =~ ^[1-9][0-9]*$ ]] || die "CHAIN_MAX must be a positive integer, got '$CHAIN_MAX'"
[[ $CHAIN_JOB =~ ^[1-9][0-9]*$ ]] || die "CHAIN_JOB must be a positive integer, got '$CHAIN_JOB'"
command -v "$MPSPH" >/dev/null || die "mpsph executable '$MPSPH' not found: activate the venv or set MPSPH"
if [[ -z $OUT ]]; then
  name=$(basename "$CASE")
  OUT=runs/${name%.toml}
  mkdir -p runs
fi

export NUMBA_CACHE_DIR=${NUMBA_CACHE_DIR:-$HOME/.cache/mpsph/numba}
if [[ -n ${SLURM_CPUS_PER_TASK:-} ]]; then
  export NUMBA_NUM_THREADS=$SLURM_CPUS_PER_TASK
  export SRUN_CPUS_PER_TASK=$SLURM_CPUS_PER_TASK    # srun no longer inherits it (Slurm >= 22.05)
fi
wt=${MPSPH_WALLTIME:-}
if [[ -z $wt && -n ${SLURM_JOB_ID:-} ]]; then wt=slurm; fi   # mpsph asks squeue for the time left
cmd=("$MPSPH" run "$CASE" --out "$OUT")
if compgen -G "$OUT/checkpoints/ckpt_*.h5" >/dev/null; then cmd+=(--restart latest); fi
if [[ -n $wt ]]; then cmd+=(--max-walltime "$wt"); fi
cmd+=("$@")
launch=${MPSPH_LAUNCH-srun}
echo "chain.sh: job $CHAIN_JOB of at most $CHAIN_MAX: $launch ${cmd[*]}"
rc=0
$launch "${cmd[@]}" || rc=$?
if ((rc != 0)); then
  echo "chain.sh: mpsph failed (exit $rc) in job $CHAIN_JOB: chain stopped; fix the cause, then submit again" >&2
  exit "$rc"
fi
if [[ ! -e $OUT/RESUME ]]; then
  echo "chain.sh: run complete after $CHAIN_JOB job(s): chain done; summary in $OUT/summary.json"
  exit 0
fi
if ((CHAIN_JOB >= CHAIN_MAX)); then
  echo "chain.sh: run not complete after CHAIN_MAX=$CHAIN_MAX jobs: chain stopped; $OUT/RESUME holds the command that continues it" >&2
  exit 1
fi
export CHAIN_JOB=$((CHAIN_JOB + 1))
submit=${MPSPH_SUBMIT:-sbatch}
echo "chain.sh: run stopped early; submitting job $CHAIN_JOB: $submit $0 ${ARGS[*]}"
exec $submit "$0" "${ARGS[@]}"
