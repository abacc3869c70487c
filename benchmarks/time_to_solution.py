"""Time to solution: for each scene of docs/validation/pareto.md, the wall time on one core to
reach 1% and 0.25% by the page's rule (mpsph.validation.selection.reached_at) with the case file's
method and with the method its decision table would replace it by; and, for the methods that may
replace a case file's method, their wall time against its own at the finest resolution of each
scene, which the replacement must also win.

    .venv/bin/python benchmarks/time_to_solution.py                # run, write the report
    .venv/bin/python benchmarks/time_to_solution.py --repeats 5    # more repeats
    .venv/bin/python benchmarks/time_to_solution.py --report-only  # the report from the kept figures

The resolution a method reaches a level at, and the runs themselves, come from the kept summaries
of jobs/validate_pareto.py: a run here is that page's run of the same name again, one numba
thread, no output.  The runs to a level run whole, interleaved (A B A B ...), the median of
--repeats; the decision's runs, whole runs being long, go --steps steps after a warm-up of the
same length in the same process, and their time is the median seconds a step times the kept
run's steps.  Run on a quiet machine: the figures are wall times.  For the Taylor-Green vortex the
page quotes PySPH's best scheme from docs/performance/peer.md (benchmarks/peer_pysph.py).  The
figures are kept in docs/performance/data/time-to-solution.json; the report is
docs/performance/time-to-solution.md.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "jobs"))
import validate_pareto as pareto  # noqa: E402
from campaigns import slug  # noqa: E402

from mpsph.core.provenance import describe, stamp  # noqa: E402
from mpsph.validation.selection import reached_at  # noqa: E402

DOC = ROOT / "docs" / "performance" / "time-to-solution.md"
DATA = ROOT / "docs" / "performance" / "data" / "time-to-solution.json"
LEVELS = (0.01, 0.0025)


def methods():
    """{scene: (the case file's method, the method that may replace it or None)}."""
    out = {}
    for _case, scenes, mine, _bands, ok, _no in pareto.decisions():
        for scene in scenes:
            out[scene] = (mine, ok[0][0] if ok else None)
    return out


def reached(scene, label):
    """{level: resolution or None} of a method in a scene (None also where it stopped)."""
    pts = pareto.decision_points(scene).get(label, [])
    if not pts or any(p.get("stopped") for p in pts):
        return {lvl: None for lvl in LEVELS}
    errors = {p["resolution"]: (p["error"], p["bar"]) for p in pts}
    return {lvl: reached_at(errors, lvl) for lvl in LEVELS}


def run(name, out, steps=None):
    """The kept pareto run `name` again; its summary."""
    _scene, case, sets, *_ = pareto.CAMPAIGN[name]
    cmd = [str(ROOT / ".venv" / "bin" / "mpsph"), "run", str(ROOT / "cases" / f"{case}.toml"),
           "--threads", "1", "--quiet", "--out", str(out), "--set", "output.interval=0", "--set",
           "checkpoint.at_end=false"]
    for s in [*sets, *([f"run.max_steps={steps}", "run.steady_tol=0"] if steps else [])]:
        cmd += ["--set", s]
    subprocess.run(cmd, env={**os.environ, "NUMBA_NUM_THREADS": "1"}, check=True, capture_output=True,
                   stdin=subprocess.DEVNULL)
    return json.loads((Path(out) / "summary.json").read_text())


def campaign(repeats, steps):
    chosen = methods()
    whole, per_step, levels = {}, {}, {}
    for scene, (mine, new) in chosen.items():
        for label in filter(None, (mine, new)):
            levels.setdefault(scene, {})[label] = {f"{lvl:g}": res
                                                   for lvl, res in reached(scene, label).items()}
            for res in levels[scene][label].values():
                if res is not None:
                    whole[f"{scene}_{res}_{slug(label)}"] = []
            if new:
                finest = max(p["resolution"] for p in pareto.decision_points(scene)[mine])
                per_step[f"{scene}_{finest}_{slug(label)}"] = []
    with tempfile.TemporaryDirectory(prefix="mpsph-tts-") as tmp:
        for name in {**whole, **per_step}:          # compile each method's loops: not timed
            run(name, Path(tmp) / f"warm-{name}", steps=2)
        for k in range(repeats):
            for name in whole:
                whole[name].append(run(name, Path(tmp) / f"{name}-{k}")["wall_time_s"])
                print(f"{name}: {whole[name][-1]:.1f} s", flush=True)
            for name in per_step:
                short = run(name, Path(tmp) / f"{name}-{k}-short", steps=steps)["wall_time_s"]
                double = run(name, Path(tmp) / f"{name}-{k}-double", steps=2 * steps)["wall_time_s"]
                per_step[name].append((double - short) / steps)     # the steps after a warm-up
                print(f"{name}: {1e3 * per_step[name][-1]:.2f} ms a step", flush=True)
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps({"machine": f"{platform.node()}, {platform.machine()}, {os.cpu_count()} cores",
                                **stamp(), "repeats": repeats, "steps": steps,
                                "methods": chosen, "levels": levels, "whole": whole, "per_step": per_step},
                               indent=1) + "\n")


def _kept(name):
    return json.loads((pareto.KEPT / f"{name}.json").read_text())


def _span(values, fmt="{:.1f}"):
    return f"{fmt.format(statistics.median(values))} ({fmt.format(min(values))}-{fmt.format(max(values))})"


def report():
    data = json.loads(DATA.read_text())
    lines = ["# Time to solution", "",
             "Regenerate: `.venv/bin/python benchmarks/time_to_solution.py` (on a quiet machine), or "
             "`--report-only` from `docs/performance/data/time-to-solution.json`.", "",
             f"Machine: {data['machine']}, one numba thread, nothing else running; {describe(data)}. "
             "Levels by the rule of docs/validation/pareto.md "
             "(mpsph.validation.selection.reached_at) over its kept runs; a run here is that page's run of "
             f"the same name again, without output; wall time the median of {data['repeats']} interleaved "
             "repeats (min-max). The case files' methods are those of that revision: a replacement timed "
             "here is one a case file took since (docs/validation/pareto.md).", "",
             "| scene | level | method | resolution | wall s, median (min-max) | steps |",
             "|---|---|---|---|---|---|"]
    for scene, (mine, new) in data["methods"].items():
        for label, role in ((mine, "the case's"), (new, "its replacement")):
            if label is None:
                continue
            for lvl in LEVELS:        # the resolutions the rule gave when the figures were measured
                res = data["levels"][scene][label][f"{lvl:g}"]
                name = f"{scene}_{res}_{slug(label)}"
                if res is None:
                    lines.append(f"| {scene} | {100 * lvl:g}% | {label} ({role}) | not reached by the rule "
                                 "| — | — |")
                else:
                    lines.append(f"| {scene} | {100 * lvl:g}% | {label} ({role}) | {res} | "
                                 f"{_span(data['whole'][name])} | {_kept(name)['steps']} |")
    lines += [""] + _peer_lines() + _decision_lines(data)
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


def _peer_lines():
    """PySPH's best scheme on the Taylor-Green vortex, against the levels (docs/performance/peer.md)."""
    if not pareto.PEER.exists():
        return []
    recs = [r for r in json.loads(pareto.PEER.read_text())["records"] if r["code"] == "PySPH"]
    best = min(recs, key=lambda r: abs(r["error"]))
    out = [f"Taylor-Green with PySPH (docs/performance/peer.md, its decay-rate fit): its most accurate run, "
           f"{best['method']} at nx {best['nx']}, is off by {100 * best['error']:+.2f}% in "
           f"{best['loop_s']:.0f} s"]
    for lvl in LEVELS:
        within = [r for r in recs if abs(r["error"]) <= lvl]
        out[-1] += (f"; to {100 * lvl:g}%: {min(r['loop_s'] for r in within):.0f} s" if within else
                    f"; {100 * lvl:g}% reached by none of its runs")
    out[-1] += "."
    return out + [""]


def _decision_lines(data):
    """The methods that may replace a case file's method, timed against it at each scene's finest
    resolution: median seconds a step times the kept run's steps."""
    if not data["per_step"]:
        return ["No method may replace a case file's method under the rule of docs/validation/pareto.md, so "
                "no decision waits on a wall time.", ""]
    out = ["## The replacements, timed", "",
           f"Each at its scene's finest resolution: the median seconds a step over {data['repeats']} "
           f"interleaved repeats of {data['steps']} steps after as many more in the same process, times the "
           "kept run's steps.", "",
           "| scene | method | resolution | ms a step, median (min-max) | steps | wall s "
           "| against the case's |",
           "|---|---|---|---|---|---|---|"]
    base = {}
    for name, per in data["per_step"].items():      # each scene's case method first, as measured
        scene, _case, _sets, label, res = pareto.CAMPAIGN[name]
        steps = _kept(name)["steps"]
        wall = statistics.median(per) * steps
        base.setdefault(scene, wall)
        ms = _span([1e3 * v for v in per], "{:.2f}")
        out.append(f"| {scene} | {label} | {res} | {ms} | {steps} | {wall:.0f} | {wall / base[scene]:.2f} |")
    return out + [""]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the kept figures")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats of each run (default 3)")
    ap.add_argument("--steps", type=int, default=200, help="timed steps of a decision's run (default 200)")
    a = ap.parse_args(argv)
    if not a.report_only:
        campaign(a.repeats, a.steps)
    report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
