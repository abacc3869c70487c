"""The time integrators side by side: the midpoint predictor-corrector with the
continuity equation (the default) and with the summation density, and kick-drift-kick (one
evaluation a step) with each density, on Taylor-Green, the cavity at Ra 1e4 and 1e5, the
static, the oscillating and the migrating drop: accuracy, cost, and the largest stable step.

    .venv/bin/python benchmarks/integrators.py                 # run everything, write the report
    .venv/bin/python benchmarks/integrators.py --report-only   # the report from the kept summaries

Each run is `mpsph run` in a process of its own on one thread, two at a time (the machine's two
cores), so the wall times of one scene are measured alike and their ratios are what the report
quotes.  The summaries are kept in docs/performance/data/integrators.json, from which the
report docs/performance/integrators.md and its plot are rebuilt.
"""
import argparse
import concurrent.futures
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mpsph.validation.reference import DE_VAHL_DAVIS  # noqa: E402

DOC = ROOT / "docs" / "performance" / "integrators.md"
DATA = ROOT / "docs" / "performance" / "data" / "integrators.json"
PLOT = ROOT / "docs" / "performance" / "integrators.png"

# name -> settings (both named: some case files set their own), evaluations of the stages per step
METHODS = {
    "midpoint, continuity": (["numerics.integrator=midpoint", "numerics.density=continuity"], 2),
    "midpoint, summation": (["numerics.integrator=midpoint", "numerics.density=summation"], 2),
    "kdk, continuity": (["numerics.integrator=kdk", "numerics.density=continuity"], 1),
    "kdk, summation": (["numerics.integrator=kdk", "numerics.density=summation"], 1),
}
# each kdk method and the midpoint method with the same density
KDK = {"kdk, continuity": "midpoint, continuity", "kdk, summation": "midpoint, summation"}
DEFAULT = "midpoint, continuity"
# dt factors scaled together by s in the stability sweep (numerics' defaults times s)
FACTORS = {"cfl": 0.25, "viscous_number": 0.125, "diffusion_number": 0.125, "force_number": 0.25,
           "capillary_number": 0.25}
SCALES = (1.5, 2.0, 3.0, 4.0)
# kdk's accuracy "holds" in a scene when its error is no larger in size than the default's plus
# this many percentage points (the run-to-run scatter of a late Nu-bar or U* is of this order)
HOLDS_PP = 0.25


def tgv_error(s):
    """Decay rate of the velocity amplitude from a fit of log KE (KE ~ amplitude^2), against
    exp(-8 pi^2 nu t)."""
    h = np.asarray(s["monitor_history"])
    rate = -np.polyfit(h[:, 1], np.log(h[:, 2]), 1)[0] / 2.0
    return rate / (8.0 * math.pi**2 / s["Re"]) - 1.0


def cavity_error(s):
    return s["nu_mean"] / DE_VAHL_DAVIS[s["Ra"]]["nu_mean"] - 1.0


def late_u_star(s):
    """The mean U* over the second half of the run (the plateau)."""
    u = np.asarray(s["u_star_history"])
    return float(np.mean(u[u[:, 0] >= 0.5 * u[-1, 0], 1]))


# scene -> (case file, settings, quantity, its error or value from a summary, what it is against)
SCENES = {
    "Taylor-Green, nx 50, t = 1": ("tgv2d", [], "decay rate", tgv_error, "8 pi^2 / Re"),
    "cavity Ra 1e4, dx 1/50": ("cavity2d", [], "Nu-bar", cavity_error, "de Vahl Davis 2.243"),
    "cavity Ra 1e5, dx 1/50": ("cavity2d", ["physics.Ra=1e5", "run.end_time=30"], "Nu-bar", cavity_error,
                               "de Vahl Davis 4.519"),
    "static drop, R/dx 15": ("laplace2d", [], "pressure jump", lambda s: s["dp_error"], "Laplace sigma / R"),
    "oscillating drop, R/dx 10": ("oscillation2d", ["geometry.resolution=20", "geometry.size=[3.0,3.0]",
                                                    "geometry.drop.center=[1.5,1.5]"],
                                  "first period", lambda s: s["periods"][0] / s["period_lamb"] - 1.0,
                                  "Lamb's inviscid period"),
    "migrating drop, R/dx 15": ("droplet2d", [], "U* plateau", lambda s: late_u_star(s) / 0.141 - 1.0,
                                "Ma (2013) plateau 0.141"),
}
# the stability sweep: scene -> its end time (the Taylor-Green vortex runs to the same time as
# its accuracy run, so its error is shown; the others stop short of their measure)
SWEEP = {"Taylor-Green, nx 50, t = 1": "run.end_time=1.0", "cavity Ra 1e4, dx 1/50": "run.end_time=10.0",
         "static drop, R/dx 15": "run.end_time=3.0"}
SWEEP_ERROR = {"Taylor-Green, nx 50, t = 1"}


def _run(job):
    scene, method, scale, out = job
    case, sets, *_ = SCENES[scene]
    sets = list(sets) + METHODS[method][0]
    if scale != 1.0:
        sets += [f"numerics.{k}={v * scale!r}" for k, v in FACTORS.items()] + [SWEEP[scene]]
    cmd = [str(ROOT / ".venv" / "bin" / "mpsph"), "run", str(ROOT / "cases" / f"{case}.toml"), "--quiet",
           "--out", str(out), "--set", "output.interval=0", "--set", "checkpoint.at_end=false"]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, env={**os.environ, "NUMBA_NUM_THREADS": "1"}, capture_output=True, text=True,
                       stdin=subprocess.DEVNULL)
    rec = {"scene": scene, "method": method, "scale": scale, "sets": sets, "exit": r.returncode}
    summary = Path(out) / "summary.json"
    if r.returncode == 0 and summary.exists():
        s = json.loads(summary.read_text())
        rec.update(steps=s["steps"], t_end=s["t_end"], wall_time_s=s["wall_time_s"], dt_last=s["dt_last"],
                   summary={k: s[k] for k in s if k in KEEP})
    else:
        rec["error"] = (r.stderr.strip().splitlines() or ["(no message)"])[-1][:300]
    print(f"{scene:28s} {method:22s} s={scale:<4} exit {r.returncode}"
          + (f"  {rec.get('wall_time_s', 0):7.1f} "
             "s" if r.returncode == 0 else f"  {rec['error'][:90]}"), flush=True)
    return rec


# the summary keys the error functions read
KEEP = {
    "monitor_history",
    "Re",
    "Ra",
    "nu_mean",
    "v_max",
    "dp_error",
    "v_spurious_max",
    "periods",
    "period_lamb",
    "u_star_history",
    "steady",
    "fluid_particles",
}


def campaign():
    jobs = []
    with tempfile.TemporaryDirectory(prefix="mpsph-integrators-") as tmp:
        for scene in SCENES:
            for method in METHODS:
                jobs.append((scene, method, 1.0, Path(tmp) / f"{len(jobs)}"))
        for scene in SWEEP:
            for method in METHODS:
                for scale in SCALES:
                    jobs.append((scene, method, scale, Path(tmp) / f"{len(jobs)}"))
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            records = list(pool.map(_run, jobs))
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps({"machine": f"{platform.node()}, {platform.machine()}, {os.cpu_count()} cores",
                                "records": records}, indent=1) + "\n")


def report():
    data = json.loads(DATA.read_text())
    recs = data["records"]
    base = {(r["scene"], r["method"]): r for r in recs if r["scale"] == 1.0}
    lines = ["# Time integrators: accuracy, cost and the largest stable step", "",
             "Regenerate: `.venv/bin/python benchmarks/integrators.py` (runs, about 35 minutes on 2 cores), "
             "or `--report-only` from the kept summaries (`docs/performance/data/integrators.json`).", "",
             f"Machine: {data['machine']}; every run one thread, two runs at a time. Methods: the midpoint "
             "predictor-corrector (two evaluations of every stage a step) with the continuity equation, the "
             "default, and with the summation density; kick-drift-kick (`numerics.integrator = \"kdk\"`, "
             "one evaluation a step) with each density (with the continuity equation it adds a pass of eq. "
             "(1) alone at the half-step velocity and positions, between the drift's halves).", "",
             "## Accuracy and cost at the default time step", "",
             "| scene | quantity (against) | method | error | steps | wall s | wall / default's |",
             "|---|---|---|---|---|---|---|"]
    for scene, (_, _, quantity, err, against) in SCENES.items():
        ref = base.get((scene, "midpoint, continuity"))
        for method in METHODS:
            r = base.get((scene, method))
            if r is None or r["exit"] != 0:
                lines.append(f"| {scene} | {quantity} ({against}) | {method} | failed: "
                             f"{r and r.get('error')} | | | |")
                continue
            e = err(r["summary"])
            ratio = r["wall_time_s"] / ref["wall_time_s"] if ref and ref["exit"] == 0 else float("nan")
            lines.append(f"| {scene} | {quantity} ({against}) | {method} | {100 * e:+.2f}% | {r['steps']} | "
                         f"{r['wall_time_s']:.1f} | {ratio:.2f} |")
    lines += ["", "## Does kick-drift-kick hold its accuracy?", "",
              f"It holds in a scene when the size of its error is at most the other method's plus {HOLDS_PP} "
              "percentage points. Against the midpoint rule with the same density the comparison is of the "
              "integrators alone; against the default it includes the change of density, if any.", "",
              "| scene | " + " | ".join(f"{k} against {m}" for k, m in KDK.items() if m != DEFAULT)
              + " | " + " | ".join(f"{k} against the default" for k in KDK) + " | "
              + " | ".join(f"wall time, {k} / default" for k in KDK) + " |",
              "|---|" + "---|" * (3 * len(KDK) - 1)]
    verdicts = {k: [] for k in KDK}
    for scene, (_, _, _, err, _) in SCENES.items():
        runs = {x: base.get((scene, x)) for x in METHODS}
        if not all(r and r["exit"] == 0 for r in runs.values()):
            continue
        e = {x: abs(100 * err(r["summary"])) for x, r in runs.items()}

        def verdict(a, b):
            return (
                f"{e[a]:.2f}% against {e[b]:.2f}%: {'holds' if e[a] <= e[b] + HOLDS_PP else 'does not hold'}"
            )

        for k in KDK:
            verdicts[k].append(e[k] <= e[DEFAULT] + HOLDS_PP)
        lines.append(
            f"| {scene} | "
            + " | ".join(verdict(k, m) for k, m in KDK.items() if m != DEFAULT)
            + " | "
            + " | ".join(verdict(k, DEFAULT) for k in KDK)
            + " | "
            + " | ".join(f"{runs[k]['wall_time_s'] / runs[DEFAULT]['wall_time_s']:.2f}" for k in KDK)
            + " |"
        )
    lines.append("")
    for k, v in verdicts.items():
        lines.append(f"- {k} holds against the default in every scene." if all(v) else
                     f"- {k} does not hold against the default in {v.count(False)} of {len(v)} scenes.")
    lines += ["", "A method becomes the default only where it holds in every scene."]
    lines += ["", "## The largest stable step", "",
              "Every dt factor (" + ", ".join(f"`{k}` {v}" for k, v in FACTORS.items()) + ") times s; a run "
              "is stable when it reaches its end time (the shorter end times of the sweep: "
              + "; ".join(f"{k}: {v.split('=')[1]}" for k, v in SWEEP.items()) + ") without a stability "
              "stop. s = 4 is the largest the case keys allow (`numerics.cfl` at most 1.0).", "",
              "| scene | method | " + " | ".join(f"s = {s}" for s in (1.0,) + SCALES) + " |",
              "|---|---|" + "---|" * (1 + len(SCALES))]
    for scene in SWEEP:
        for method in METHODS:
            cells = []
            for scale in (1.0,) + SCALES:
                r = next(
                    (
                        q
                        for q in recs
                        if q["scene"] == scene and q["method"] == method and q["scale"] == scale
                    ),
                    None,
                )
                if r is None:
                    cells.append("—")
                elif r["exit"] == 0 and scene in SWEEP_ERROR:
                    cells.append(f"stable ({100 * SCENES[scene][3](r['summary']):+.1f}%)")
                elif r["exit"] == 0:
                    cells.append("stable")
                else:
                    cells.append("unstable" if r["exit"] == 3 else f"exit {r['exit']}")
            lines.append(f"| {scene} | {method} | " + " | ".join(cells) + " |")
    unstable = [r for r in recs if r["exit"] == 3]
    if unstable:
        lines += ["", "First diagnosis of each unstable run:", ""]
        lines += [f"- {r['scene']}, {r['method']}, s = {r['scale']}: {r['error']}" for r in unstable]
    _plot(base)
    lines += ["", "![error against wall time](integrators.png)", ""]
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)} and {PLOT.relative_to(ROOT)}")


def _plot(base):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 3, figsize=(12, 7))
    for ax, (scene, (_, _, quantity, err, _)) in zip(axes.ravel(), SCENES.items()):
        for method, marker in zip(METHODS, "osD^"):
            r = base.get((scene, method))
            if r is not None and r["exit"] == 0:
                ax.plot(r["wall_time_s"], abs(100 * err(r["summary"])), marker, ms=8, label=method)
        ax.set_title(scene, fontsize=10)
        ax.set_xlabel("wall time, s (one thread)")
        ax.set_ylabel(f"|error| of the {quantity}, %")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=90)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the kept summaries")
    a = ap.parse_args(argv)
    if not a.report_only:
        campaign()
    report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
