"""Validation campaign for the 2D heated cavity: runs, table and plot.

    .venv/bin/python jobs/validate_cavity2d.py                 # default campaign, 2 runs at a time
    .venv/bin/python jobs/validate_cavity2d.py --ra 1e3 1e4 --res 50 100
    .venv/bin/python jobs/validate_cavity2d.py --report-only   # rebuild the report from the kept summaries

Each run is `mpsph run cases/cavity2d.toml` with Ra, resolution and end time set on the
command line, one numba thread each; its output lands in runs/validation/cavity2d/, its
summary.json is kept (committed) in docs/validation/data/cavity2d/, and the report is written
from all kept summaries to docs/validation/cavity2d.md (+ cavity2d.png).
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mpsph.validation.reference import DE_VAHL_DAVIS, PAPER_TABLE1  # noqa: E402

RUNS = ROOT / "runs" / "validation" / "cavity2d"
KEPT = ROOT / "docs" / "validation" / "data" / "cavity2d"
DOC = ROOT / "docs" / "validation" / "cavity2d.md"
# end time in free-fall units: ~0.5, 0.35, 0.25, 0.2 diffusive times L^2/alpha = sqrt(Ra Pr)
END_TIME = {1e3: 15.0, 1e4: 30.0, 1e5: 70.0, 1e6: 170.0}


def run_dir(ra, res):
    return RUNS / f"Ra{ra:.0e}_r{res}".replace("+0", "")


def one(ra, res):
    out = run_dir(ra, res)
    cmd = [str(ROOT / ".venv" / "bin" / "mpsph"), "run", str(ROOT / "cases" / "cavity2d.toml"),
           "--set", f"physics.Ra={ra:g}", "--set", f"geometry.resolution={res}",
           "--set", f"run.end_time={END_TIME[ra]}", "--set", "run.log_every=2000",
           "--threads", "1", "--out", str(out)]
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    t0 = time.time()
    with open(str(out) + ".log", "w") as log:
        r = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    print(f"Ra {ra:g} 1/{res}: exit {r.returncode} after {time.time() - t0:.0f} s", flush=True)
    if r.returncode == 0:
        KEPT.mkdir(parents=True, exist_ok=True)
        (KEPT / f"{out.name}.json").write_text((out / "summary.json").read_text())
    return r.returncode


def load_all():
    rows = []
    for p in sorted(KEPT.glob("*.json")):
        s = json.loads(p.read_text())
        rows.append(s)
    rows.sort(key=lambda s: (s["Ra"], round(1 / s["dx"])))
    return rows


def pct(v, r):
    return f"{100 * (v - r) / r:+.2f}%"


def report(rows, argv):
    lines = ["# 2D heated cavity: validation against de Vahl Davis (1983)", "",
             "Differentially heated square cavity, Pr = 0.71, hot wall x = 0, cold wall x = 1, adiabatic",
             "top and bottom; quintic kernel h = 4dx/3, transport-velocity background pressure, defaults of",
             "`cases/cavity2d.toml`. Each run stops at steady state (the means of Nu-bar over three",
             "consecutive windows of 10 checks each within 0.1% of the next)",
             "or at its end time. Nu-bar is the volume average of the horizontal heat flux; Nu0 and the",
             "cold-wall average come from a least-squares fit of T across the first particle layers;",
             "velocities are in alpha/L units, Shepard-interpolated on the mid-lines.", "",
             "Regenerate: `.venv/bin/python jobs/validate_cavity2d.py --ra RA --res RES` for each row "
             "(default: Ra 1e3, 1e4, 1e5 at 1/50), then `--report-only` to rebuild this page from the kept "
             "summaries in `docs/validation/data/cavity2d/`.", "",
             f"Machine: {platform.node()} ({platform.processor() or platform.machine()}), "
             f"{os.cpu_count()} cores, one numba thread per run, two runs at a time.", "",
             "| Ra | dx | Nu-bar | err | Nu0 (hot) | err | Nu cold | u_max @ y | err | v_max @ x | err "
             "| steady | t_end | steps | wall s | M p-steps/s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        ref = DE_VAHL_DAVIS[s["Ra"]]
        lines.append(
            f"| {s['Ra']:.0e} | 1/{round(1 / s['dx'])} | {s['nu_mean']:.4f} | "
            f"{pct(s['nu_mean'], ref['nu_mean'])} | {s['nu_hot']:.4f} | {pct(s['nu_hot'], ref['nu_hot'])} | "
            f"{s['nu_cold']:.4f} | {s['u_max']:.3f} @ {s['u_max_y']:.3f} | {pct(s['u_max'], ref['u_max'])} | "
            f"{s['v_max']:.3f} @ {s['v_max_x']:.3f} | {pct(s['v_max'], ref['v_max'])} | "
            f"{'yes' if s['steady'] else 'no'} | {s['t_end']:.1f} | {s['steps']} | {s['wall_time_s']:.0f} | "
            f"{s['particle_steps_per_s'] / 1e6:.3f} |")
    lines += ["", "## References", "",
              "| Ra | de Vahl Davis Nu-bar | Nu0 | u_max @ y | v_max @ x | paper SPH 1/50 | 1/100 | 1/200 | "
              "FEM (Wan 2001) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for ra, ref in DE_VAHL_DAVIS.items():
        t = PAPER_TABLE1[ra]
        lines.append(f"| {ra:.0e} | {ref['nu_mean']} | {ref['nu_hot']} | {ref['u_max']} @ {ref['u_max_y']} | "
                     f"{ref['v_max']} @ {ref['v_max_x']} | {t['sph50']} | {t['sph100']} | {t['sph200']} | "
                     f"{t['fem']} |")
    lines += ["", "![Nu-bar history and error against de Vahl Davis](cavity2d.png)", ""]
    notes = ROOT / "docs" / "validation" / "cavity2d-notes.md"
    if notes.exists():
        lines += [notes.read_text()]
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text("\n".join(lines))
    plot(rows)
    print(f"wrote {DOC}")


def plot(rows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for s in rows:
        h = s["monitor_history"]
        if h:
            t = [r[1] for r in h]
            nu = [r[2] / DE_VAHL_DAVIS[s["Ra"]]["nu_mean"] for r in h]
            ax[0].plot(t, nu, label=f"Ra {s['Ra']:.0e}, 1/{round(1 / s['dx'])}")
    ax[0].axhline(1.0, color="k", lw=0.8)
    ax[0].set_ylim(0.8, 1.1)
    ax[0].set_xlabel("t (free-fall times)")
    ax[0].set_ylabel("Nu-bar / de Vahl Davis")
    ax[0].legend(fontsize=8)
    for res in sorted({round(1 / s["dx"]) for s in rows}):
        sel = [s for s in rows if round(1 / s["dx"]) == res]
        for key, mk in (("nu_mean", "o"), ("nu_hot", "s"), ("u_max", "^"), ("v_max", "v")):
            ax[1].plot(
                [s["Ra"] for s in sel],
                [100 * (s[key] - DE_VAHL_DAVIS[s["Ra"]][key]) / DE_VAHL_DAVIS[s["Ra"]][key] for s in sel],
                marker=mk,
                label=f"{key}, 1/{res}",
            )
    ax[1].axhline(0.0, color="k", lw=0.8)
    ax[1].set_xscale("log")
    ax[1].set_xlabel("Ra")
    ax[1].set_ylabel("error against de Vahl Davis (%)")
    ax[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(DOC.with_suffix(".png"), dpi=90)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ra", type=float, nargs="+", default=[1e3, 1e4, 1e5])
    ap.add_argument("--res", type=int, nargs="+", default=[50])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args()
    if not a.report_only:
        RUNS.mkdir(parents=True, exist_ok=True)
        todo = [(ra, res) for res in a.res for ra in a.ra]
        with ThreadPoolExecutor(a.jobs) as pool:
            codes = list(pool.map(lambda p: one(*p), todo))
        if any(codes):
            print("some runs failed; see the .log files beside them", file=sys.stderr)
    report(load_all(), sys.argv[1:])


if __name__ == "__main__":
    main()
