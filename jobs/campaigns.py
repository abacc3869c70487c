"""What the validation jobs share: a named run of a case file with its settings, whose
summary.json is kept when it completes, the command line that runs what is missing and rebuilds
the report (jobs/validate_droplet.py, validate_benard.py, validate_cube.py), and how a report
reads a kept summary and writes its figures: its provenance, a window mean and its standard error,
how the run ended, a figure and a percentage (those and jobs/validate_cavity2d.py, jobs/verify.py)."""
import argparse
import functools
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from mpsph.io.checkpoint import listing
from mpsph.setup.case import load

ROOT = Path(__file__).resolve().parents[1]


@functools.lru_cache(maxsize=None)
def case_run(case):
    """The [run] settings of cases/<case>.toml as the code resolves them, its defaults included
    (read once a job)."""
    return load(ROOT / "cases" / f"{case}.toml").model.run


def tag(value):
    """A number as it stands in a run's name: 0.25 -> 0p25, 1e+06 -> 1e06."""
    return f"{value:g}".replace("+", "").replace(".", "p")


def slug(label):
    """A method's label as it stands in a run's name: lower case, words joined by '-', parts by '_'."""
    return "_".join(
        "-".join("".join(ch for ch in w if ch.isalnum() or ch == ".").replace(".", "p") for w in part.split())
        for part in label.lower().split(", ")
    )


def keeper(keys):
    """A `keep` for run_case: the summary's `keys` (those it has)."""
    return lambda s: {k: s[k] for k in keys if k in s}


def run_case(runs, kept, name, case, sets, threads=1, log_every=2000, keep=None):
    """`mpsph run cases/<case>.toml --set ...` into runs/<name> (its log beside it) with `threads`
    numba threads and no field output; runs/<name>/summary.json is copied to kept/<name>.json
    when the run completes, and a run that does not leaves kept/<name>.failed.txt, its exit code
    and error line, for the report, in place of any summary kept from an earlier run of the name.
    A run cut short (killed, or stopped by a signal) that left a checkpoint and no completed
    summary is resumed from its newest checkpoint (`--restart latest`), its log appended to.  With
    `keep` (a function of the summary, returning what to keep of it) the summary of a run that went
    unstable (exit 3, "completed": false) is kept too, as keep() makes it.  Returns the exit code."""
    out = runs / name
    cmd = [
        str(ROOT / ".venv" / "bin" / "mpsph"),
        "run",
        str(ROOT / "cases" / f"{case}.toml"),
        "--threads",
        str(threads),
        "--out",
        str(out),
        "--set",
        f"run.log_every={log_every}",
        "--set",
        "output.interval=0",
    ]
    for s in sets:
        cmd += ["--set", s]
    resume = bool(listing(out)) and not completed(out / "summary.json")
    if resume:
        cmd += ["--restart", "latest"]
    t0 = time.time()
    runs.mkdir(parents=True, exist_ok=True)
    with open(str(out) + ".log", "a" if resume else "w") as log:
        r = subprocess.run(
            cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        )
    print(f"{name}: exit {r.returncode} after {time.time() - t0:.0f} s", flush=True)
    kept.mkdir(parents=True, exist_ok=True)
    failed = kept / f"{name}.failed.txt"
    if r.returncode == 0 and keep is None:
        (kept / f"{name}.json").write_text((out / "summary.json").read_text())
        failed.unlink(missing_ok=True)
    elif keep is not None and r.returncode in (0, 3) and (out / "summary.json").exists():
        kept_summary = keep(json.loads((out / "summary.json").read_text()))
        (kept / f"{name}.json").write_text(json.dumps(kept_summary, indent=1) + "\n")
        failed.unlink(missing_ok=True)
    else:
        lines = Path(str(out) + ".log").read_text(errors="replace").splitlines()
        error = next(
            (ln for ln in reversed(lines) if ln.startswith("mpsph: error")), lines[-1] if lines else ""
        )
        failed.write_text(f"exit {r.returncode}: {error}\n")
        # a summary kept from an earlier run of the name is not this run's: the report would take it
        (kept / f"{name}.json").unlink(missing_ok=True)
    return r.returncode


def continued(runs, name, source, sets):
    """`sets` with initial.from_checkpoint at the newest checkpoint of runs/<source>, the coarser link
    `name` continues; a one-line exit where that link has left none."""
    found = listing(runs / source)
    if not found:
        raise SystemExit(f"{name}: starts from {source}'s newest checkpoint, and {runs / source} has none: "
                         f"run `--only {source}` first")
    return [*sets, f"initial.from_checkpoint={found[0]}"]


@functools.cache
def made_before(revision, commit):
    """Whether the kept run made by `revision` predates `commit` (git's ancestry; None where the
    clone does not know the revision)."""
    if not revision:
        return None
    r = subprocess.run(["git", "-C", str(ROOT), "merge-base", "--is-ancestor", revision, commit],
                       capture_output=True)
    return {0: not revision.startswith(commit), 1: False}.get(r.returncode)


def summary_at(path):
    """The summary.json at `path`, or {} where there is none (or it is not yet whole)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}


def completed(path):
    return summary_at(path).get("completed") is True


def unstable(path):
    """Whether the run of this summary stopped unstable (deterministic: run again from its
    checkpoint it fails again, so a chain goes on from the newest checkpoint before it)."""
    return summary_at(path).get("stopped_by") == "unstable"


def provenance(s):
    """The version and git revision a kept summary was made by ("dirty": from a modified tree;
    "integral": a run's, made before numerics.normalisation, with the kernel's integral
    normalisation)."""
    rev = s.get("git_revision")
    if not rev:
        return "none"
    numerics = (s.get("case_resolved") or {}).get("numerics")
    before = numerics is not None and "normalisation" not in numerics
    return (f"{s.get('mpsph_version', '?')} {rev[:10]}{' dirty' if s.get('git_dirty') else ''}"
            f"{', integral' if before else ''}")


def window_mean(s, key, column=None):
    """A quantity's mean over the run's last steady-state window (summary.json's steady_window,
    under `column` where it is named otherwise there), its final value where the summary has no
    window for it; None where it has neither."""
    w = (s.get("steady_window") or {}).get(column or key)
    return w["mean"] if w else s.get(key)


def window_stderr(s, key):
    """The standard error of a quantity's mean over the last window (summary.json's
    steady_window), or None where the summary has no window for it."""
    return ((s.get("steady_window") or {}).get(key) or {}).get("stderr")


def with_se(s, key, digits=4):
    """A quantity's window mean ± the standard error of that mean, as a report's figure."""
    v, se = window_mean(s, key), window_stderr(s, key)
    return fmt(v, digits) + ("" if se is None else f" ± {se:.{digits}f}")


# the methods a validation campaign runs a case by, each with its own runs and kept summaries, in the
# order a report gives them: its title and its settings, named outright so that a case file's
# default does not change what a kept run was.  Wendland C2 at its own h = 1.5 dx with the density
# by summation was chosen without the references, as the method whose particles do not pair
# (docs/validation/stability.md, "Particles that pair up") and whose density is the particles' own
# m/V (docs/validation/density-drift.md); W and grad W normalised on the starting lattice, because
# with the integral's normalisation that method conducts 1.27% below k dT / L between two walls at
# every resolution (cavity2d.md, "The scheme's conduction on a lattice"), 0.01% with it.  The same
# with the integral's normalisation is kept beside it, and the paper's method
METHODS = {
    "wendland-summation": ("Wendland C2 (h = 1.5 dx), density by summation, normalised on the lattice",
                           ("numerics.kernel=wendland", "numerics.density=summation",
                            "numerics.normalisation=lattice")),
    "wendland-summation-integral": ("Wendland C2 (h = 1.5 dx), density by summation, the integral's "
                                    "normalisation",
                                    ("numerics.kernel=wendland", "numerics.density=summation",
                                     "numerics.normalisation=integral")),
    "quintic-continuity": ("The paper's method: quintic (h = 4dx/3), eq. (1) at the fluid velocity",
                           ("numerics.kernel=quintic", "numerics.density=continuity",
                            "numerics.normalisation=integral")),
}
# the paper's kernel, density and normalisation, which a job whose runs used them names where a case
# file sets others
PAPER = list(METHODS["quintic-continuity"][1])


def closest_pair(s):
    """The closest pair of particles over a kept run (its health, in dx), or None."""
    cp = (s.get("health") or {}).get("closest_pair")
    return None if cp is None else cp["value"]


def fmt(v, digits=4):
    """A figure of a report's table; a dash where there is none."""
    return "—" if v is None else f"{v:.{digits}f}"


def pct(v, ref):
    """v's difference from ref in percent, signed; a dash where either is missing."""
    return f"{100 * (v - ref) / ref:+.2f}%" if v is not None and ref else "—"


def drifting(s):
    """The watched quantities whose newest window mean drifts beyond the bound the steady-state
    test held it to, or None where the summary does not record the drift."""
    w = s.get("steady_window") or {}
    if not any("drift" in f for f in w.values()):
        return None
    return [k for k, f in w.items() if k != "monitored" and "drift" in f and abs(f["drift"]) > f["bound"]]


def run_state(s):
    """How a kept run ended, for a report: unstable (when, on which limit), steady, or not steady
    (with the quantities still drifting); and its closest pair of particles over the run, where
    the summary keeps its health (particles that pair up come far closer than the lattice's dx)."""
    if s.get("stopped_by") == "unstable":
        state = f"unstable at t = {s['unstable']['t']:.1f} ({s['unstable']['limit']})"
    elif s["steady"]:
        state = "steady"
    else:
        d = drifting(s)
        state = "not steady" + (f": {', '.join(d)} drift" if d else "")
    cp = closest_pair(s)
    return state + ("" if cp is None else f"; closest pair {cp:.3f} dx")


def unsteady_line(links):
    """A report's sentence naming the links (label, summary) a convergence study takes that ran to
    their end without a steady state; [] where every one is steady."""
    open_ = [label for label, s in links if s is not None and s.get("completed") and not s.get("steady")]
    if not open_:
        return []
    return ["Not steady at their end, and in the studies above all the same: " + ", ".join(open_)
            + ". A verdict that rests on them is provisional: the quantity may still have been drifting."]


def pairing_line(summaries):
    """A report's sentence on the closest pairs of particles over its kept runs (their health),
    the completed runs' beside the unstable ones', with where the pairing is measured; [] where
    no summary keeps its health."""
    done, broke = [], []
    for s in summaries:
        cp = closest_pair(s)
        if cp is not None:
            (broke if s.get("stopped_by") == "unstable" else done).append(cp)
    if not done and not broke:
        return []
    span = ", ".join(f"the {what} runs' {min(v):.3f}–{max(v):.3f} dx" for what, v in
                     (("completed", done), ("unstable", broke)) if v)
    return [f"The closest pair of particles over each run (its state column): {span}. A lattice's is 1 dx; "
            "a pair a small fraction of dx apart has paired up, as the quintic kernel at its default "
            "h = 4dx/3 pairs them and Wendland C2 at its own does not (docs/validation/stability.md, "
            "\"Particles that pair up\")."]


def failed_runs(kept, prefix):
    """The runs starting with `prefix` that run_case kept as failed: name -> their error line."""
    return {
        p.name.removesuffix(".failed.txt"): p.read_text().strip()
        for p in sorted(kept.glob(f"{prefix}*.failed.txt"))
    }


def main(doc, campaign, kept, one, write_report):
    """The campaign's command line: run the runs of `campaign` (name -> (group, ...)) that --only
    names and that have no kept summary (all of them with --force), `one(name, threads)` each,
    --jobs at a time; then `write_report(argv)`."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=sorted({v[0] for v in campaign.values()} | set(campaign)),
                    metavar="GROUP|RUN", help="run only these groups or runs")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--threads", type=int, default=1, help="threads per run (a long run alone: --jobs 1 --threads 2)"
    )
    ap.add_argument("--force", action="store_true", help="rerun runs whose summaries are kept")
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args()
    if not a.report_only:
        todo = [n for n, v in campaign.items() if (a.only is None or v[0] in a.only or n in a.only)
                and (a.force or not (kept / f"{n}.json").exists())]
        with ThreadPoolExecutor(a.jobs) as pool:
            codes = list(pool.map(functools.partial(one, threads=a.threads), todo))
        if any(codes):
            print("some runs failed; see their logs beside their output folders", file=sys.stderr)
    write_report(sys.argv[1:])
