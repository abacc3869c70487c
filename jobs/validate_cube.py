"""Validation of the differentially heated cube (cases/cavity3d.toml, the paper's Fig. 3) at Ra 1e4:
a convergence study over resolutions 10, 20, 40, each finer run continued from the coarser one's
final state, of the hot wall's mean Nusselt number measured as the scheme passes the heat (its
conduction terms between wall and fluid particles, summed exactly) and by the fit of the wall
gradient, over the whole wall and on the symmetry plane z = 1/2, and of the volume's Nu-bar,
against Tric et al. (mpsph.validation.reference.CUBE).

    .venv/bin/python jobs/validate_cube.py --jobs 1 --threads 2   # run (or resume) what is missing
    .venv/bin/python jobs/validate_cube.py --report-only          # rebuild the report from the kept summaries

Each run is `mpsph run cases/cavity3d.toml` with its resolution set on the command line, a run cut
short (a killed job, a session's end) resumed from its newest checkpoint when run again; its
summary.json is kept (committed) in docs/validation/data/cube/, and the report is written from
what is kept to docs/validation/cube.md (+ cube.png).  The runs of the earlier campaign (from
rest at 15, 20 and 30, two continued from 30, all before the scheme's wall heat was measured)
are kept beside them and tabulated as they are.
"""
from pathlib import Path

from campaigns import (
    METHODS,
    continued,
    failed_runs,
    fmt,
    keeper,
    main,
    pairing_line,
    pct,
    provenance,
    run_case,
    run_state,
    unsteady_line,
    window_mean,
)

from mpsph.io import summary as summary_io
from mpsph.validation import convergence, reference

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs" / "validation" / "cube"
KEPT = ROOT / "docs" / "validation" / "data" / "cube"
DOC = ROOT / "docs" / "validation" / "cube.md"
CHAIN = (10, 20, 40)
# summary key, label, the reference it is compared with (reference.CUBE's key)
MEASURES = (("nu_hot_q", "Nu hot wall (scheme)", "nu_hot"), ("nu_hot", "Nu hot wall (fit)", "nu_hot"),
            ("nu_hot_midplane", "Nu hot wall on z = 1/2 (fit)", "nu_hot_midplane"),
            ("nu_mean", "Nu-bar (volume average)", "nu_hot"))
# the window figures of summary.json name the z = 1/2 column as the history does
WINDOW_KEY = {"nu_hot_midplane": "nu_hot_mid"}


def chain_name(method, r):
    return f"cube_chain_r{r}" if method == "quintic-continuity" else f"cube_{method}_r{r}"


# a chain per method; each link after the first starts from the coarser link's newest checkpoint,
# one every 1000 steps (at resolution 10 the paper's method from rest leaves the domain at t = 39.5,
# before a steady state and in less time than the checkpoints' wall-clock interval)
CAMPAIGN = {chain_name(m, r): ("chain", "cavity3d", [*METHODS[m][1], f"geometry.resolution={r}",
                                                     "checkpoint.every_steps=1000"])
            for m in METHODS for r in CHAIN}
SOURCE = {chain_name(m, b): chain_name(m, a) for m in METHODS for a, b in zip(CHAIN, CHAIN[1:])}
CHAINED = set(CAMPAIGN)
# an unstable link is kept (its state before the failure is the next link's start)
KEEP = keeper(["case", "dim", "mpsph_version", "git_revision", "git_dirty", "particles", "dx", "steps",
               "t_end", "completed", "stopped_by", "unstable", "steady", "steady_window", "threads",
               "wall_time_s", "wall_time_total_s", "restarts", "started_from", "history_columns", "history",
               "monitor_history", "nu_hot", "nu_cold", "nu_mean", "nu_hot_midplane", "nu_hot_q",
               "nu_cold_q", "heat_imbalance", "health"])


def one(name, threads=1):
    _, case, sets = CAMPAIGN[name]
    if name in SOURCE:
        sets = continued(RUNS, name, SOURCE[name], sets)
    return run_case(RUNS, KEPT, name, case, sets, threads, log_every=2000, keep=KEEP)


def load_all():
    return {p.stem: summary_io.read(p) for p in sorted(KEPT.glob("cube_*.json"))}


def value(s, key):
    return window_mean(s, key, WINDOW_KEY.get(key, key))


def chain_section(method, runs, ref):
    links = [(r, runs.get(chain_name(method, r))) for r in CHAIN]
    out = [f"## {METHODS[method][0]}", "",
           "Resolutions 10, 20, 40 (ratio 2), 10 from rest and each finer one continued from the coarser "
           "one's newest checkpoint (`initial.from_checkpoint`), each to its steady-state stop (every "
           "compared quantity's window means steady: docs/model.md §1) or t = 40. Figures are window means "
           "(the last 10 checks). Nu hot wall (scheme) is the heat the hot wall's particles pass to the "
           "fluid through the scheme's conduction terms, summed exactly, in units of κΔT A/L; the "
           "imbalance is the fluid's net heat gain over it (zero in a steady state).", "",
           "| resolution | started | particles | steps | t | state | "
           + " | ".join(f"{label} | err" for _, label, _ in MEASURES)
           + " | Nu cold wall (scheme) | imbalance | wall s | made by |",
           "|" + "---|" * (6 + 2 * len(MEASURES) + 4)]
    for r, s in links:
        if s is None:
            out.append(f"| {r} | not run |" + " |" * (4 + 2 * len(MEASURES) + 4))
            continue
        cells = []
        for k, _, t in MEASURES:
            v = value(s, k)
            cells += [fmt(v), pct(v, ref[t][0][1])]
        began = f"from `{SOURCE[chain_name(method, r)]}`" if chain_name(method, r) in SOURCE else "at rest"
        imb = s.get("heat_imbalance")
        out.append(f"| {r} | {began} | {s['particles']} | {s['steps']} | {s['t_end']:.1f} | {run_state(s)} | "
                   + " | ".join(cells) + f" | {fmt(value(s, 'nu_cold_q'))} | "
                   + ("—" if imb is None else f"{100 * imb:+.2f}%")
                   + f" | {s.get('wall_time_total_s', s['wall_time_s']):.0f} | {provenance(s)} |")
    out += ["", "Per measure over the three links (Celik et al. 2008, `mpsph.validation.convergence`): the "
            "observed order, the Richardson-extrapolated value and its uncertainty (the fine grid's GCI "
            "band); a row agrees when the reference lies within it.", "",
            "| measure | reference | convergence | p | extrapolated ± U | err of extrapolated | agrees |",
            "|---|---|---|---|---|---|---|"]
    usable = all(s is not None and s.get("completed") for _, s in links)
    for k, label, t in MEASURES:
        src, want = ref[t][0]
        if not usable or any(value(s, k) is None for _, s in links):
            out.append(f"| {label} | {src} {want} | not all three links completed | | | | |")
            continue
        st = convergence.study([1 / r for r, _ in links], [value(s, k) for _, s in links])
        kind, order, shown, verdict = convergence.cells(st, want, digits=5)
        out.append(f"| {label} | {src} {want} | {kind} | {order} | {shown} | "
                   f"{pct(st['extrapolated'], want)} | {verdict} |")
    caveat = unsteady_line([(f"resolution {r}", s) for r, s in links]) if usable else []
    return out + ([""] + caveat if caveat else [])


def earlier_section(runs, ref):
    """The runs of the earlier campaign, as kept: final values, the fit alone."""
    rows = sorted(((n, s) for n, s in runs.items() if n not in CHAINED),
                  key=lambda kv: (-kv[1]["dx"], kv[0]))
    if not rows:
        return []
    fit = MEASURES[1:]
    out = ["## Earlier runs", "",
           "From rest at resolutions 15, 20, 30 and two continued from 30 (at 20 and 40), made before the "
           "scheme's wall heat was measured: final values of the fit and of the volume average, with "
           "Nu-bar's steady stop alone.", "",
           "| run | particles | steps | t | steady | " + " | ".join(f"{label} | err" for _, label, _ in fit)
           + " | made by |",
           "|---|---|---|---|---|" + "---|---|" * len(fit) + "---|"]
    for name, s in rows:
        cells = []
        for k, _, t in fit:
            cells += [f"{s[k]:.4f}", pct(s[k], ref[t][0][1])]
        out.append(f"| `{name}` | {s['particles']} | {s['steps']} | {s['t_end']:.1f} | {s['steady']} | "
                   + " | ".join(cells) + f" | {(s.get('git_revision') or '?')[:10]} |")
    return out


def report(runs, argv):
    ref = reference.CUBE[1e4]
    out = ["# The differentially heated cube", "",
           f"Regenerated by `{' '.join(['.venv/bin/python jobs/validate_cube.py', *argv])}` from the "
           "summaries kept in docs/validation/data/cube/. cases/cavity3d.toml: Ra 1e4, Pr 0.71, hot wall x "
           "= 0, cold wall x = 1, the other four adiabatic no-slip. The references "
           f"({reference.CUBE_SOURCE}): the whole hot wall "
           + ", ".join(f"{s} {v}" for s, v in ref["nu_hot"]) + "; on z = 1/2 "
           + ", ".join(f"{s} {v}" for s, v in ref["nu_hot_midplane"]) + ".", ""]
    failed = failed_runs(KEPT, "cube_")
    if failed:
        out += ["Runs that did not complete: "
                + "; ".join(f"`{n}` ({why})" for n, why in failed.items()) + ".", ""]
    out += ["One convergence study per method: the paper's, and Wendland C2 with the density by summation, "
            "chosen without the references as the method whose particles do not pair and whose density is "
            "the particles' own m/V (docs/validation/stability.md, docs/validation/density-drift.md), "
            "normalised on the starting lattice as the case file is (docs/model.md §3: with the integral's "
            "normalisation Wendland at 1.5 dx conducts S2/S0² = 0.9944 of k in 3D) and, kept beside it, "
            "with the integral's. Chains: "
            + "; ".join(f"{m}, `{chain_name(m, CHAIN[0])}` to `{chain_name(m, CHAIN[-1])}`" for m in METHODS)
            + ".", ""]
    for method in METHODS:
        links = [runs[chain_name(method, r)] for r in CHAIN if chain_name(method, r) in runs]
        out += chain_section(method, runs, ref) + [""] + pairing_line(links) + [""]
    out += earlier_section(runs, ref)
    plot(runs, ref)
    return "\n".join(out + ["", "![Nu against resolution](cube.png)", ""])


def plot(runs, ref):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    earlier = sorted(((round(1 / s["dx"]), s) for n, s in runs.items() if n not in CHAINED),
                     key=lambda rs: rs[0])
    for (k, label, t), mark in zip(MEASURES, "osd^"):
        line = None
        for method, style in zip(METHODS, ("-", ":", "--")):
            links = [(r, runs[chain_name(method, r)]) for r in CHAIN if chain_name(method, r) in runs]
            drawn, = ax.plot([r for r, _ in links], [value(s, k) for _, s in links], mark + style,
                             color=None if line is None else line.get_color(), label=f"{label}, {method}")
            line = line or drawn
        if k != "nu_hot_q" and earlier:
            ax.plot([r for r, _ in earlier], [s[k] for _, s in earlier], mark, mfc="none",
                    color=line.get_color())
    for t, style in (("nu_hot", "--"), ("nu_hot_midplane", ":")):
        ax.axhline(ref[t][0][1], color="k", ls=style, lw=0.8, label=f"{ref[t][0][0]}: {ref[t][0][1]}")
    ax.plot([], [], "ko", mfc="none", label="earlier runs (open)")
    ax.set_xlabel("resolution (particles per side)")
    ax.set_ylabel("Nu")
    ax.set_title("Heated cube, Ra 1e4")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(DOC.with_name("cube.png"), dpi=120)
    plt.close(fig)


def write_report(argv):
    DOC.write_text(report(load_all(), argv))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main(__doc__, CAMPAIGN, KEPT, one, write_report)
