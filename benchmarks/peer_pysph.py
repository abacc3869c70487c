"""mpsph beside PySPH on the Taylor-Green vortex: the same scene (Re 100, the
periodic unit square, quintic kernel, h = 4/3 dx, c = 10 U, t = 1, a lattice shaken by 0.2 dx),
at nx 50 and 100 (mpsph alone at 30 and 40 too), one thread each, runs interleaved; mpsph with
its case file's own method (kick-drift-kick, the summation density) and the midpoint rule with
eq. (1); wall time of each
code's time loop,
particle-steps per second and the error of the decay rate, fitted alike for both codes (the
slope of log KE over the kinetic-energy samples, halved, against 8 pi^2 / Re).

    .venv/bin/python benchmarks/peer_pysph.py                 # install PySPH once, run, write the report
    .venv/bin/python benchmarks/peer_pysph.py --nx 50         # the smaller lattice only
    .venv/bin/python benchmarks/peer_pysph.py --report-only   # the report from the kept figures

PySPH is never a dependency of mpsph: it is installed into a virtual environment of its own
outside the project (MPSPH_PEER_VENV, default ~/.cache/mpsph-peer/pysph-<version>) and runs its
own example, pysph.examples.taylor_green, with the WCSPH and TVF schemes.  The figures are kept
in docs/performance/data/peer.json; the report is docs/performance/peer.md with peer.png.
"""
import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "performance" / "peer.md"
DATA = ROOT / "docs" / "performance" / "data" / "peer.json"
PLOT = ROOT / "docs" / "performance" / "peer.png"
PYSPH = "1.0b2"
VENV = Path(os.environ.get("MPSPH_PEER_VENV", Path.home() / ".cache" / "mpsph-peer" / f"pysph-{PYSPH}"))
RE = 100.0
END = 1.0
HDX = 4.0 / 3.0
PERTURB = 0.2
ONE_THREAD = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def ensure_pysph():
    py = VENV / "bin" / "python"
    if py.exists() and subprocess.run([str(py), "-c", "import pysph"], capture_output=True).returncode == 0:
        return py
    print(f"installing PySPH {PYSPH} into {VENV} (once; several minutes)", flush=True)
    subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", f"pysph=={PYSPH}", "matplotlib", "h5py"], check=True
    )
    return py


def decay_error(t, ke):
    rate = -np.polyfit(np.asarray(t), np.log(np.asarray(ke)), 1)[0] / 2.0
    return rate / (8.0 * math.pi**2 / RE) - 1.0


def run_mpsph(nx, integrator, out):
    # with the case file's 30 P0: its own method (kick-drift-kick, the summation density) and the
    # midpoint rule with eq. (1), the code's defaults (docs/validation/pareto.md)
    sets = [
        f"geometry.resolution={nx}",
        f"run.end_time={END}",
        "output.interval=0",
        "checkpoint.at_end=false",
        f"numerics.integrator={integrator}",
        "numerics.density=" + ("summation" if integrator == "kdk" else "continuity"),
    ]
    cmd = [
        str(ROOT / ".venv" / "bin" / "mpsph"),
        "run",
        str(ROOT / "cases" / "tgv2d.toml"),
        "--quiet",
        "--out",
        str(out),
    ]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    subprocess.run(
        cmd, env={**os.environ, **ONE_THREAD}, check=True, capture_output=True, stdin=subprocess.DEVNULL
    )
    process = time.perf_counter() - t0
    s = json.loads((Path(out) / "summary.json").read_text())
    h = np.asarray(s["monitor_history"])
    return dict(code="mpsph", method="mpsph "
                                     f"{integrator}", nx=nx, particles=s["fluid_particles"], steps=s["steps"],
                loop_s=s["wall_time_s"], process_s=process, error=decay_error(h[:, 1], h[:, 2]))


def run_pysph(py, nx, scheme, out):
    cmd = [str(py), "-m", "pysph.examples.taylor_green", "--scheme", scheme, "--nx", str(nx), "--re", str(RE),
           "--hdx", repr(HDX), "--tf", str(END), "--perturb", str(PERTURB), "-d", str(out)]
    t0 = time.perf_counter()
    r = subprocess.run(
        cmd, env={**os.environ, **ONE_THREAD}, capture_output=True, text=True, stdin=subprocess.DEVNULL
    )
    process = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"PySPH {scheme} nx {nx} failed:\n{r.stderr[-2000:]}")
    logs = r.stdout + r.stderr + "".join(f.read_text(errors="replace") for f in Path(out).glob("*.log"))
    took = re.search(r"Run took:\s*([0-9.]+)\s*secs", logs)
    res = np.load(Path(out) / "results.npz")
    dt = 0.25 * HDX / nx / (10.0 + 1.0)          # the example's fixed step: 0.25 h / (c0 + U)
    return dict(code="PySPH", method=f"PySPH {PYSPH} {scheme.upper()}", nx=nx, particles=nx * nx,
                steps=int(math.ceil(END / dt - 1e-9)), loop_s=float(took.group(1)) if took else process,
                process_s=process, error=decay_error(res["t"], res["ke"]))


def campaign(sizes, own_sizes):
    py = ensure_pysph()
    records = []
    with tempfile.TemporaryDirectory(prefix="mpsph-peer-") as tmp:
        # a first PySPH run per scheme compiles its generated code: not timed
        for scheme in ("wcsph", "tvf"):
            run_pysph(py, 16, scheme, Path(tmp) / f"warm-{scheme}")
        # PySPH beside mpsph at each of `sizes`; mpsph alone at `own_sizes`, for the cheapest run
        # of it as accurate as PySPH's best
        plan = [(nx, run) for nx in sizes for run in (("mpsph", "midpoint"), ("pysph", "wcsph"),
                                                      ("mpsph", "kdk"), ("pysph", "tvf"))]
        plan += [(nx, run) for nx in own_sizes for run in (("mpsph", "midpoint"), ("mpsph", "kdk"))]
        for k, (nx, (kind, what)) in enumerate(plan):
            out = Path(tmp) / f"{nx}-{k}"
            rec = run_mpsph(nx, what, out) if kind == "mpsph" else run_pysph(py, nx, what, out)
            rec["rate"] = rec["particles"] * rec["steps"] / rec["loop_s"]
            records.append(rec)
            print(f"nx {nx:4d} {rec['method']:22s} {rec['loop_s']:8.1f} s  {rec['rate'] / 1e6:.3f} M "
                  f"particle-steps/s  decay-rate error {100 * rec['error']:+.2f}%", flush=True)
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps({"machine": f"{platform.node()}, {platform.machine()}, {os.cpu_count()} cores",
                                "records": records}, indent=1) + "\n")


def report():
    data = json.loads(DATA.read_text())
    recs = data["records"]
    lines = ["# mpsph beside PySPH: the Taylor-Green vortex", "",
             "Regenerate: `.venv/bin/python benchmarks/peer_pysph.py` (installs PySPH into its own virtual "
             "environment the first time), or `--report-only` from `docs/performance/data/peer.json`.", "",
             f"Machine: {data['machine']}. One thread each, runs interleaved in one process tree. The scene "
             "is PySPH's own example (`pysph.examples.taylor_green`) and mpsph's `cases/tgv2d.toml` (its "
             "own method, 'mpsph kdk': kick-drift-kick with the summation density, and 'mpsph midpoint': "
             f"the midpoint rule with eq. (1)) with the same Re {RE:g}, quintic kernel, h/dx = 4/3, c = 10 "
             f"U, end time {END:g} and a lattice "
             f"shaken by {PERTURB} dx. Wall time is each code's time loop (PySPH's 'Run took', mpsph's "
             "summary), after a first PySPH run that compiles its generated code. The decay rate is fitted "
             "alike for both: the slope of log KE over the kinetic-energy samples, halved, against 8 pi^2 / "
             "Re.", "",
             "| nx | code and scheme | particles | steps | wall s | M particle-steps/s | decay-rate error |",
             "|---|---|---|---|---|---|---|"]
    for r in recs:
        lines.append(f"| {r['nx']} | {r['method']} | {r['particles']} | {r['steps']} | {r['loop_s']:.1f} | "
                     f"{r['rate'] / 1e6:.3f} | {100 * r['error']:+.1f}% |")
    lines += [""]
    for nx in sorted({r["nx"] for r in recs}):
        at = {r["method"]: r for r in recs if r["nx"] == nx}
        wc = at.get(f"PySPH {PYSPH} WCSPH")
        best = min(
            (r for r in at.values() if r["code"] == "PySPH"), key=lambda r: abs(r["error"]), default=None
        )
        for m in ("mpsph midpoint", "mpsph kdk"):
            r = at.get(m)
            if r and wc and best:
                lines.append(f"- nx {nx}, {m}: {r['rate'] / wc['rate']:.2f}x PySPH WCSPH's particle-steps/s; "
                             f"{best['loop_s'] / r['loop_s']:.1f}x less wall time than PySPH's most accurate "
                             f"scheme here ({best['method']}, {100 * best['error']:+.1f}%), at "
                             f"{100 * r['error']:+.1f}%.")
    pysph = [r for r in recs if r["code"] == "PySPH"]
    if pysph:
        best = min(pysph, key=lambda r: abs(r["error"]))
        match = [r for r in recs if r["code"] == "mpsph" and abs(r["error"]) <= abs(best["error"])]
        if match:
            m = min(match, key=lambda r: r["loop_s"])
            lines.append(f"- At equal or better accuracy: PySPH's most accurate run ({best['method']}, nx "
                         f"{best['nx']}, {100 * best['error']:+.1f}%) took {best['loop_s']:.0f} s; the "
                         f"cheapest mpsph run as accurate ({m['method']}, nx {m['nx']}, "
                         f"{100 * m['error']:+.1f}%) took {m['loop_s']:.1f} s: "
                         f"{best['loop_s'] / m['loop_s']:.0f}x less wall time.")
    lines.append("- The targets: at least 4x PySPH WCSPH's particle-steps/s per core at equal "
                 "settings (the lines above), and at least 50x less wall time than PySPH's best scheme at "
                 "equal or better accuracy (the line above).")
    _plot(recs)
    lines += ["", "![decay-rate error against wall time](peer.png)", ""]
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


def _plot(recs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for method in sorted({r["method"] for r in recs}):
        rs = sorted((r for r in recs if r["method"] == method), key=lambda r: r["nx"])
        ax.loglog([r["loop_s"] for r in rs], [abs(100 * r["error"]) for r in rs], "o-", label=method)
        for r in rs:
            ax.annotate(f"nx {r['nx']}", (r["loop_s"], abs(100 * r["error"])), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    ax.set_xlabel("wall time of the time loop, s (one thread)")
    ax.set_ylabel("|decay-rate error|, %")
    ax.set_title(f"Taylor-Green vortex, Re {RE:g}, t = {END:g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=90)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the kept figures")
    ap.add_argument("--nx", type=int, nargs="*", default=[50, 100],
                    help="lattice sizes of both codes (default 50 100)")
    ap.add_argument("--mpsph-nx", type=int, nargs="*", default=[30, 40],
                    help="lattice sizes of mpsph alone (default 30 40)")
    a = ap.parse_args(argv)
    if not a.report_only:
        campaign(a.nx, a.mpsph_nx)
    report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
