#!/bin/bash
# The validation campaign: jobs/verify.py (verification scenes against analytic solutions),
# jobs/validate_cavity2d.py (heated cavity against de Vahl Davis), jobs/validate_droplet.py
# (drops: migration against the Stokes limits, Laplace pressure), jobs/validate_benard.py
# (Rayleigh-Benard: onset, Clever & Busse, the paper's boxes) and jobs/validate_cube.py (the heated
# cube), which regenerate the reports in docs/validation/.  Locally they run one after the other; with --slurm each is one sbatch job.
#
#   jobs/campaign.sh [--slurm] [-- VALIDATE_ARGS...]
#   jobs/campaign.sh                                   # locally, the default campaign
#   jobs/campaign.sh --slurm -- --ra 1e3 1e4 --res 50 100
#
# VALIDATE_ARGS go to validate_cavity2d.py (--ra, --res, --jobs, --report-only).  Environment:
#   PYTHON          interpreter (default .venv/bin/python of this repository)
# with --slurm:
#   MPSPH_SUBMIT    submit command (default sbatch; may carry options: "sbatch --partition=short")
#   CAMPAIGN_CPUS   cpus-per-task of each job (default 4): verify.py's numba threads, and the runs
#                   the validate_*.py jobs keep going at a time (--jobs), one thread each
#   CAMPAIGN_TIME   time limit of each job (default 12:00:00)
#   CAMPAIGN_LOGS   folder of the jobs' logs (default runs/campaign; relative to the repository)
set -euo pipefail

die() { echo "campaign.sh: error: $*" >&2; exit 2; }
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"

slurm=0
while (($#)); do
  case $1 in
    --slurm) slurm=1; shift ;;
    --) shift; break ;;
    *) die "unknown argument '$1'; usage: jobs/campaign.sh [--slurm] [-- VALIDATE_ARGS...]" ;;
  esac
done
PYTHON=${PYTHON:-$ROOT/.venv/bin/python}
[[ -x $PYTHON ]] || die "python '$PYTHON' not found: run 'make venv' or set PYTHON"
reports="docs/validation/verification.md, cavity2d.md, droplet.md, benard.md, cube.md (+ their .png; kept summaries in docs/validation/data/)"

if ((slurm)); then
  submit=${MPSPH_SUBMIT:-sbatch}
  cpus=${CAMPAIGN_CPUS:-4}
  [[ $cpus =~ ^[1-9][0-9]*$ ]] || die "CAMPAIGN_CPUS must be a positive integer, got '$cpus'"
  logs=${CAMPAIGN_LOGS:-runs/campaign}
  mkdir -p "$logs"
  opts=(--parsable --chdir="$ROOT" --nodes=1 --ntasks=1 --cpus-per-task="$cpus"
        --time="${CAMPAIGN_TIME:-12:00:00}" --output="$logs/%x-%j.out"
        --export=ALL,NUMBA_NUM_THREADS="$cpus")
  verify=$($submit "${opts[@]}" --job-name=mpsph-verify --wrap="$(printf '%q ' "$PYTHON" jobs/verify.py)")
  validate=$($submit "${opts[@]}" --job-name=mpsph-validate-cavity2d \
    --wrap="$(printf '%q ' "$PYTHON" jobs/validate_cavity2d.py --jobs "$cpus" "$@")")
  drops=$($submit "${opts[@]}" --job-name=mpsph-validate-droplet \
    --wrap="$(printf '%q ' "$PYTHON" jobs/validate_droplet.py --jobs "$cpus")")
  benard=$($submit "${opts[@]}" --job-name=mpsph-validate-benard \
    --wrap="$(printf '%q ' "$PYTHON" jobs/validate_benard.py --jobs "$cpus")")
  cube=$($submit "${opts[@]}" --job-name=mpsph-validate-cube \
    --wrap="$(printf '%q ' "$PYTHON" jobs/validate_cube.py --jobs 1 --threads "$cpus")")
  echo "submitted jobs $verify (verify.py), $validate (validate_cavity2d.py), $drops (validate_droplet.py)," \
       "$benard (validate_benard.py) and $cube (validate_cube.py); logs in $logs/"
  echo "when they finish, the reports are in $reports"
  exit 0
fi

status=0
"$PYTHON" jobs/verify.py || { echo "campaign.sh: jobs/verify.py failed" >&2; status=1; }
"$PYTHON" jobs/validate_cavity2d.py "$@" || { echo "campaign.sh: jobs/validate_cavity2d.py failed" >&2; status=1; }
"$PYTHON" jobs/validate_droplet.py || { echo "campaign.sh: jobs/validate_droplet.py failed" >&2; status=1; }
"$PYTHON" jobs/validate_benard.py || { echo "campaign.sh: jobs/validate_benard.py failed" >&2; status=1; }
"$PYTHON" jobs/validate_cube.py --jobs 1 --threads 2 || { echo "campaign.sh: jobs/validate_cube.py failed" >&2; status=1; }
echo "reports: $reports"
exit "$status"
