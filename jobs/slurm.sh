#!/bin/bash
#SBATCH --job-name=mpsph
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=04:00:00
#SBATCH --signal=USR1@300
#SBATCH --output=%x-%j.out
#
# One mpsph run as a SLURM batch job (the #SBATCH lines are defaults; sbatch options override them).
#
#   sbatch jobs/slurm.sh CASE [OUT] [-- MPSPH_ARGS...]
#   CASE=cases/cavity3d.toml OUT=runs/c3d sbatch --nodes=4 --time=12:00:00 jobs/slurm.sh
#   sbatch jobs/slurm.sh cases/cavity3d.toml runs/c3d -- --restart latest      # continue it
#
# nodes x ntasks-per-node ranks, each with cpus-per-task numba threads.  Before the time limit:
# --signal=USR1@300 has SLURM send SIGUSR1 to the job step (srun's processes, not this shell)
# about 300 s before the limit, on which mpsph checkpoints and exits 0; as a second safeguard mpsph
# gets --max-walltime slurm (it asks squeue for the job's time left).
# jobs/chain.sh resubmits until the run is done.  Environment:
#   CASE, OUT              case file and output folder, when not given as arguments
#                          (OUT default runs/<case file name without .toml>)
#   MPSPH                  mpsph executable (default: mpsph on PATH, e.g. from an activated venv)
#   MPSPH_LAUNCH           launcher (default srun; set but empty: none)
#   MPSPH_WALLTIME         --max-walltime to pass (default inside a job: slurm, the job's time left)
#   NUMBA_CACHE_DIR        numba's cache, on a file system all nodes share so that one compile
#                          serves every rank and job (default $HOME/.cache/mpsph/numba)
set -euo pipefail

# module load python/3.11 openmpi hdf5/parallel
# source "$HOME/mpsph/.venv/bin/activate"

die() { echo "slurm.sh: error: $*" >&2; exit 2; }

pos=()
while (($#)) && [[ $1 != -- ]]; do pos+=("$1"); shift; done
if (($#)); then shift; fi
((${#pos[@]} <= 2)) || die "usage: jobs/slurm.sh CASE [OUT] [-- MPSPH_ARGS...] (mpsph options go after --)"
CASE=${pos[0]:-${CASE:-}}
OUT=${pos[1]:-${OUT:-}}
MPSPH=${MPSPH:-mpsph}
[[ -n $CASE ]] || die "no case: give CASE as the first argument or in the environment"
[[ -f $CASE ]] || die "case file '$CASE' not found (from $PWD)"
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
if [[ -n $wt ]]; then cmd+=(--max-walltime "$wt"); fi
cmd+=("$@")
launch=${MPSPH_LAUNCH-srun}
echo "+ NUMBA_NUM_THREADS=${NUMBA_NUM_THREADS:-} $launch ${cmd[*]}"
$launch "${cmd[@]}"
if [[ -e $OUT/RESUME ]]; then
  echo "slurm.sh: stopped before the end; continue with the same job and '-- --restart latest', or use jobs/chain.sh"
fi
