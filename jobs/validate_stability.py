"""Validation campaign for the stability envelope: coarse runs swept over one pair of axes at a
time (the CFL factor and the Mach number, the background pressure and the Reynolds number, the
density and viscosity ratios of a drop, its Laplace number, the Rayleigh number, the resolution
and h/dx), each with both integrators and both kernels; a map per pair (PNG) of the runs that
stayed stable and accurate, stable but inaccurate (the error above the map's stated limit), failed
(ran to its end off by more than 100%, counted with the failures) and unstable, with the limit
each unstable run broke, built from the runs' summary.json files (a run that goes unstable writes
one too: mpsph.solver.stability).

    .venv/bin/python jobs/validate_stability.py                 # run what is missing, 2 at a time
    .venv/bin/python jobs/validate_stability.py --only cfl      # one map: cfl, background, ratios,
                                                                # laplace, rayleigh or resolution
    .venv/bin/python jobs/validate_stability.py --report-only   # rebuild the report from the kept summaries

Each run is `mpsph run cases/<case>.toml` with its settings on the command line, one numba
thread each; its output lands in runs/validation/stability/, what the maps need of its summary
is kept (committed) in docs/validation/data/stability/, and the report is written to
docs/validation/stability.md (+ stability_<map>.png).
"""
import json
import math
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from campaigns import case_run, closest_pair, keeper, main, run_case, slug, tag  # noqa: E402

from mpsph.validation.selection import FAILED  # noqa: E402

RUNS = ROOT / "runs" / "validation" / "stability"
KEPT = ROOT / "docs" / "validation" / "data" / "stability"
DOC = ROOT / "docs" / "validation" / "stability.md"

METHODS = {    # label -> settings: both integrators with both kernels (h/dx each kernel's default)
    "midpoint, quintic": ["numerics.integrator=midpoint", "numerics.kernel=quintic"],
    "midpoint, Wendland": ["numerics.integrator=midpoint", "numerics.kernel=wendland"],
    "kdk, quintic": ["numerics.integrator=kdk", "numerics.kernel=quintic"],
    "kdk, Wendland": ["numerics.integrator=kdk", "numerics.kernel=wendland"],
}


# tgv2d.toml's own method, run on the Taylor-Green maps beside the four (their background and density
# pinned as the maps' are, but for this row)
TGV_OWN = {"kdk, quintic, summation, 30 P0": ["numerics.integrator=kdk", "numerics.kernel=quintic",
                                              "numerics.density=summation", "numerics.background=30"]}


def methods(m):
    """The methods a map runs: the four, and the map's own (`methods` in its spec)."""
    return {**METHODS, **MAPS[m].get("methods", {})}


def _tgv_signed_error(s):
    """The Taylor-Green amplitude at the end over exp(-8 pi^2 t / Re), less one."""
    re = float(s["overrides"].get("physics.Re", 100.0))
    return s["amplitude"] / math.exp(-8.0 * math.pi**2 * s["t_end"] / re) - 1.0


def _tgv_error(s):
    """The Taylor-Green amplitude at the end against exp(-8 pi^2 t / Re)."""
    return abs(_tgv_signed_error(s)) if s.get("amplitude") is not None else None


def _laplace_error(s):
    """The drop's pressure jump against Laplace's sigma / R."""
    return abs(s["dp_error"]) if s.get("dp_error") is not None else None


def _cfl_lines():
    """What the CFL map's errors do as the CFL factor rises (its stable runs, at each Mach number):
    a time-step error would grow with dt; a damping each step adds falls with the steps taken."""
    spec, falls, rows, signs, example = MAPS["cfl"], 0, 0, set(), None
    for label in methods("cfl"):
        for yv in spec["y"][1]:
            errs = []
            for xv in spec["x"][1]:
                s = _load(run_name("cfl", label, xv, yv))
                if classify(s, spec)[0] == "stable":
                    errs.append((xv, _tgv_signed_error(s)))
            if len(errs) < 2:
                continue
            rows += 1
            signs |= {e > 0 for _, e in errs}
            falls += abs(errs[-1][1]) < abs(errs[0][1])
            if example is None:
                example = f"{label} at Mach {yv:g}: " + ", ".join(f"{100 * e:+.2f}% at {x:g}"
                                                                  for x, e in errs)
    if not rows:
        return []
    sign = {frozenset({False}): "every one of them negative (the mode decays faster than it should)",
            frozenset({True}): "every one of them positive"}.get(frozenset(signs), "of both signs")
    return [f"Along the CFL factor the error of the stable runs is smaller at the largest stable factor "
            f"than at 0.25 in {falls} of the {rows} method and Mach rows, {sign}; {example}. An error of "
            f"the time step would grow with dt: in those rows the error at t = {TGV_END:g} is set by what "
            "the scheme adds each step (a damping that falls with the number of steps), not by the step's "
            "truncation, so this map says which dt stays stable, not how accurate a dt is.", ""]


# every map's runs go as long as their case file's own run, so a method that fails in a
# production run fails on its map
TGV_END = case_run("tgv2d").end_time
# the code's default background and density, 15 P0 and eq. (1) (tgv2d.toml's 30 and the summation
# came after these maps)
TGV_RUN = [f"run.end_time={TGV_END:g}", "run.check_every=10", "numerics.background=15",
           "numerics.density=continuity"]
TGV = ["geometry.resolution=30", *TGV_RUN]
# R/dx 10, the case's four capillary times sqrt(rho R^3 / sigma) of the denser phase (6 for the
# ambient: a drop 1000 times denser settles 32 times slower); a bubble (drop / ambient density below
# 1) sets the sound speed by its Laplace pressure (0.1: 4.5 times the drop's), so its runs take that
# many more steps: none lighter
LAPLACE = ["geometry.resolution=20", "run.check_every=25"]
LAPLACE_END = case_run("laplace2d").end_time
CAVITY_END = case_run("cavity2d").end_time


def _settle(ratio):
    return [f"run.end_time={LAPLACE_END * max(1.0, ratio) ** 0.5:.6g}"]

# name -> the scene's case and settings (`more`: those that follow from the two values), the two
# axes (setting, values, label, log scale), the error the map classifies by, its limit and what it is
MAPS = {
    "cfl": dict(
        case="tgv2d",
        sets=TGV,
        x=("numerics.cfl", [0.25, 0.5, 0.75, 1.0, 1.5, 2.0], "CFL factor", False),
        y=("numerics.mach", [0.05, 0.1, 0.2, 0.3], "Mach number (c = U / Ma)", False),
        error=_tgv_error,
        limit=0.05,
        methods=TGV_OWN,
        what=f"Taylor-Green amplitude at t = {TGV_END:g} against exp(-8 π² t/Re), Re 100, dx = 1/30",
    ),
    "background": dict(
        case="tgv2d",
        sets=TGV,
        x=("physics.Re", [1e2, 1e3, 1e4, 1e6], "Reynolds number", True),
        y=("numerics.background", [0.0, 1.0, 5.0, 15.0, 30.0], "background pressure / P0", False),
        error=_tgv_error,
        limit=0.05,
        methods=TGV_OWN,
        what=f"Taylor-Green amplitude at t = {TGV_END:g} against exp(-8 π² t/Re), dx = 1/30",
    ),
    "resolution": dict(
        case="tgv2d",
        sets=TGV_RUN,
        x=("geometry.resolution", [8, 10, 12, 15, 20, 30], "particles per period (1/dx)", False),
        y=("numerics.h_factor", [1.0, 1.2, 1.33, 1.5, 2.0], "h / dx", False),
        error=_tgv_error,
        limit=0.05,
        methods=TGV_OWN,
        what=f"Taylor-Green amplitude at t = {TGV_END:g} against exp(-8 π² t/Re), Re 100",
    ),
    "ratios": dict(
        case="laplace2d",
        sets=LAPLACE,
        x=("physics.ratios.rho", [0.1, 1.0, 10.0, 100.0, 1e3], "drop / ambient density", True),
        y=("physics.ratios.mu", [0.1, 1.0, 10.0], "drop / ambient viscosity", True),
        more=lambda x, y: _settle(x),
        error=_laplace_error,
        limit=0.05,
        what="the static drop's pressure jump against Laplace's σ/R after four capillary times of the denser "
             "phase, La = 10, R/dx 10",
    ),
    "laplace": dict(
        case="laplace2d",
        sets=LAPLACE,
        x=("physics.Re", [10.0, 100.0, 1e3, 1e4, 1e6], "Laplace number La = Re / Ca (Ca = 1)", True),
        y=("physics.ratios.rho", [0.1, 1.0, 1e3], "drop / ambient density", True),
        more=lambda x, y: _settle(y),
        error=_laplace_error,
        limit=0.05,
        what="the static drop's pressure jump against Laplace's σ/R after four capillary times of the denser "
             "phase, R/dx 10",
    ),
    "rayleigh": dict(
        case="cavity2d",
        # the maps' methods with eq. (1), as the rest of the maps (the case file's is by summation)
        sets=["geometry.resolution=20", f"run.end_time={CAVITY_END:g}", "run.steady_tol=0",
              "numerics.density=continuity"],
        x=("physics.Ra", [1e4, 1e5, 1e6, 1e7, 1e8], "Rayleigh number", True),
        y=("numerics.cfl", [0.25, 0.5, 1.0], "CFL factor", False),
        error=None,
        limit=None,
        what=f"the heated cavity to {CAVITY_END:g} free-fall times at dx = 1/20 (stability only)",
        note=lambda: "The second axis is the CFL factor: the Mach number does not bind here, as the "
        "body force sets the sound speed (c = 3.16 against the velocity scale's 0.83 at Mach 0.3). At "
        f"dx = 1/20 the boundary layers are unresolved from Ra 1e6 (Nu-bar {_nu_span(1e6)} there, "
        "against de Vahl Davis's 8.80, over the runs that reached their end): the map says only where "
        "a method breaks.",
    ),
    "benard": dict(
        case="benard2d_periodic",
        sets=["geometry.resolution=20", f"run.end_time={case_run('benard2d_periodic').end_time:g}"],
        x=("physics.Ra", [1e4, 2e4], "Rayleigh number", True),
        y=("numerics.cfl", [0.125, 0.25], "CFL factor", False),
        error=None,
        limit=None,
        what="the Rayleigh-Bénard rolls (the case's density by summation) to their steady state or t = "
             f"{case_run('benard2d_periodic').end_time:g} at resolution 20 (stability only)",
        note=lambda: _benard_note(),
    ),
}


def _own_lines():
    """The Taylor-Green maps' fifth row, tgv2d.toml's own method, read off its runs."""
    label = next(iter(TGV_OWN))

    def kind(m, xv, yv):
        return classify(_load(run_name(m, label, xv, yv)), MAPS[m])[0]

    cfl, mach = MAPS["cfl"]["x"][1], MAPS["cfl"]["y"][1]
    good = [x for i, x in enumerate(cfl)
            if all(kind("cfl", c, y) == "stable" for c in cfl[:i + 1] for y in mach)]
    res, bgs = MAPS["background"]["x"][1], MAPS["background"]["y"][1]
    pairs = []
    for bg in bgs:
        first = next((re for re in res if kind("background", re, bg) == "unstable"), None)
        if first is not None:
            u = _load(run_name("background", label, first, bg))["unstable"]
            pairs.append(f"{bg:g} P0 from Re {first:g} ({u['limit']}, t = {u['t']:.2g})")
    n = MAPS["resolution"]["x"][1]
    fine = [r for i, r in enumerate(n) if all(kind("resolution", q, 1.33) == "stable" for q in n[i:])]
    if not fine and not good:
        return []
    return [f"- **tgv2d.toml's own method** ({label}, the Taylor-Green maps' fifth row). Within 5% at every "
            f"Mach number here up to CFL {good[-1] if good else '(none)'}; unstable on the background map at "
            + ("; ".join(pairs) or "no setting") + "; within 5% at h = 4/3 dx from "
            + (f"{fine[0]} particles a period" if fine else "no resolution of the map") + "."]


def _benard_note():
    """What halving the time step does to the Bénard map's failures, and the closest pairs by kernel."""
    spec = MAPS["benard"]
    (small, large), removed, added, pairs = spec["y"][1], 0, 0, {}
    for label in METHODS:
        for ra in spec["x"][1]:
            broke = {c: classify(_load(run_name("benard", label, ra, c)), spec)[0] == "unstable"
                     for c in (small, large)}
            removed += broke[large] and not broke[small]
            added += broke[small] and not broke[large]
            for c in (small, large):
                cp = closest_pair(_load(run_name("benard", label, ra, c)) or {})
                if cp is not None:
                    pairs.setdefault(label.split(", ")[1], []).append(cp)
    span = "; ".join(f"{k} {min(v):.3f}–{max(v):.3f} dx" for k, v in sorted(pairs.items()))
    return (f"The second axis halves the time step: of the failures at CFL {large:g}, it removes {removed}, "
            f"and it adds {added} at CFL {small:g}. The closest pair over each run, by kernel: {span}.")


def _nu_span(ra):
    """The range of Nu-bar over the Rayleigh map's runs at `ra` that reached their end."""
    nu = [s["nu_mean"] for label in METHODS for yv in MAPS["rayleigh"]["y"][1]
          if (s := _load(run_name("rayleigh", label, ra, yv))) and s.get("completed") and s.get("nu_mean")]
    return f"{min(nu):.1f}-{max(nu):.1f}" if nu else "not measured"


def run_name(m, label, xv, yv):
    """The name of a map's run: its kept summary's file and its output folder."""
    return f"{m}_{slug(label)}_{tag(xv)}_{tag(yv)}"


CAMPAIGN = {}
for _m, _spec in MAPS.items():
    for _label, _msets in methods(_m).items():
        for _xv in _spec["x"][1]:
            for _yv in _spec["y"][1]:
                _name = run_name(_m, _label, _xv, _yv)
                CAMPAIGN[_name] = (
                    _m,
                    _spec["case"],
                    [
                        *_spec["sets"],
                        *_spec.get("more", lambda x, y: [])(_xv, _yv),
                        *_msets,
                        f"{_spec['x'][0]}={_xv}",
                        f"{_spec['y'][0]}={_yv}",
                    ],
                    _label,
                    _xv,
                    _yv,
                )

# what the maps read of a summary (the rest, histories, is left in runs/)
keep = keeper(
    (
        "case",
        "git_revision",
        "git_dirty",
        "overrides",
        "completed",
        "stopped_by",
        "unstable",
        "steps",
        "t_end",
        "dt_last",
        "wall_time_s",
        "fluid_particles",
        "sound_speed",
        "health",
        "amplitude",
        "amplitude_exact",
        "decay_rate_error",
        "dp_error",
        "v_spurious_max",
        "nu_mean",
    )
)


def one(name, threads):
    _, case, sets, *_ = CAMPAIGN[name]
    return run_case(RUNS, KEPT, name, case, sets, threads, log_every=100000, keep=keep)


def classify(s, spec, name=None):
    """'unstable', 'failed' (ran to its end with an error over FAILED, 100%: counted with the
    unstable runs), 'inaccurate' (the error above the map's limit), 'stable', 'refused' (the case
    validator refused the settings: exit 2) or None (not run); and the error."""
    if s is None:
        failed = KEPT / f"{name}.failed.txt"
        return (
            "refused" if name and failed.exists() and failed.read_text().startswith("exit 2") else None
        ), None
    if not s.get("completed"):
        return "unstable", None
    err = spec["error"](s) if spec["error"] else None
    if err is not None and err > FAILED:
        return "failed", err
    return ("inaccurate" if err is not None and err > spec["limit"] else "stable"), err


LIMIT_MARK = {
    "finite": "N",
    "sound_speed": "c",
    "wall": "W",
    "pair_distance": "P",
}  # a letter per stability limit on the maps


def _load(name):
    p = KEPT / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else None


def plot_map(m, spec, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    xk, xs, xl, xlog = spec["x"]
    yk, ys, yl, ylog = spec["y"]
    labels = methods(m)
    fig, axes = plt.subplots(
        1, len(labels), figsize=(4.2 * len(labels), 3.6), sharey=True, constrained_layout=True
    )
    colours = {
        "stable": "tab:green",
        "inaccurate": "tab:orange",
        "failed": "tab:purple",
        "unstable": "tab:red",
        "refused": "0.55",
        None: "0.9",
    }
    for ax, label in zip(axes, labels):
        for i, xv in enumerate(xs):
            for j, yv in enumerate(ys):
                name = run_name(m, label, xv, yv)
                s = _load(name)
                kind, _ = classify(s, spec, name)
                ax.scatter([i], [j], s=260, c=colours[kind], marker="s", edgecolors="k", linewidths=0.5)
                if kind == "unstable":
                    ax.text(i, j, LIMIT_MARK.get(s["unstable"].get("limit"), "?"), ha="center", va="center",
                            color="w", fontsize=9, fontweight="bold")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlim(-0.6, len(xs) - 0.4)
        ax.set_ylim(-0.6, len(ys) - 0.4)
        ax.set_xlabel(xl)
        ax.set_title(label)
    axes[0].set_ylabel(yl)
    handles = [
        plt.Line2D([], [], marker="s", ls="", color=colours[k], markeredgecolor="k", markersize=10, label=t)
        for k, t in (
            ("stable", "stable"),
            ("inaccurate", f"stable, error > {100 * spec['limit']:g}%" if spec["limit"] else ""),
            ("failed", f"ran to its end, error > {100 * FAILED:g}%: failed"),
            ("unstable", "unstable (letter: the limit)"),
            ("refused", "refused by the case validator"),
            (None, "not run"),
        )
        if t
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
    fig.suptitle(f"{m}: {spec['what']}", fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


# what the maps show, read off the kept runs (the maps and tables below; rewrite it when they change)
CONCLUSIONS = [
    "- **CFL** (Taylor–Green to t = 1). Up to CFL 0.75 every method but the midpoint rule with Wendland "
    "stays stable at every Mach number here, and kick-drift-kick with the quintic kernel up to CFL 1. The"
    " midpoint rule with the quintic kernel breaks at CFL 1 and Mach 0.05 (a particle outruns the sound "
    "at t = 0.51, past the end of the map's earlier runs to t = 0.5), with Wendland at 0.75 and Mach 0.05"
    " and at 1 for the rest. Past CFL 1 the runs collapse (P) or lose most of the mode. The default, "
    "0.25, leaves a margin of 3 to 4; at Mach 0.05 and 0.25 every method is off by more than 5% (6.4 to "
    "10.5%).",
    "- **Background pressure** (t = 1, dx = 1/30). The quintic kernel pairs up (P) from Re 1e3 at every "
    "background below 30 P0: 17 of its 32 runs there, at t = 0.34 to 0.84, so at 15 P0 (the maps' and "
    "pareto.md's pinned background) both quintic rows break from Re 1e3 after t = 0.5, where the earlier "
    "runs stopped. At 30 P0 (tgv2d.toml's) the quintic runs hold within 5% to Re 1e3 (1.5%, 4.3%), are "
    "off by 6.4 to 6.9% from Re 1e4, and kick-drift-kick breaks at Re 1e6 (t = 0.43). Wendland's runs "
    "break only without a background from Re 1e4, and at 30 P0 hold within 5% up to Re 1e6 (4.4 to 4.9%);"
    " at 15 P0 they are off by 6.9 to 7.6% from Re 1e3.",
    "- **Resolution** (t = 1, Re 100). No method goes unstable at any resolution the validator admits "
    "(down to 8 particles a period, two kernel supports). Within 5% takes 30 particles a period at h = "
    "4/3 dx with the quintic kernel (4.7, 4.8%) and at 1.5 dx with Wendland (4.1, 4.4%), and 15 with h = "
    "2 dx (quintic) or 10 (Wendland). h = dx is never within 5%.",
    "- **Density ratio** (La 10, R/dx 10, four capillary times of the denser phase). A drop 1000 times "
    "denser than its ambient goes unstable in all 12 runs (N: a field not finite; P: particles "
    "collapsing), at t = 14 to 93, and 100 times denser in 8 of the 12, the other four off by 17 to 27%; "
    "at the maps' earlier two capillary times 11 and 6 of them had gone. Ten times denser goes unstable "
    "with the quintic kernel at viscosity ratio 0.1 (t = 12.8, 15.6) and is off by 6 to 9% in every other"
    " run but one. Equal densities hold within 1% in all 12. A bubble (0.1) holds in all 12, off by 5 to "
    "7%. The water-in-air ratio is out of reach at this resolution, whatever the method.",
    "- **Laplace number** (R/dx 10). With equal densities every method holds within 1% from La 10 to 1e6."
    " A bubble (0.1) is off by more than 5% at La 10 and 1e4 with every method. The drop 1000 times "
    "denser breaks in all 8 runs at La 10 and 100 (t = 18 to 79); at La 1e3 every method runs to its end "
    "and fails, its jump 50 to 108 times Laplace's, at La 1e4 one fails (6.2 times) and three are off by "
    "11 to 75%, and at La 1e6 only the quintic kernel comes near (5%, 6%).",
    "- **Rayleigh number** (dx = 1/20, 40 free-fall times). At the default CFL factor, 0.25, no method "
    "breaks up to Ra 1e8. At 0.5 only the midpoint rule with Wendland does, from Ra 1e6 (a particle "
    "crosses a wall, t = 17.9 to 27.1; the map's earlier 20 free-fall times saw it from 1e7 only). At 1 "
    "every method but kick-drift-kick with the quintic kernel breaks at every Ra from 1e4, the midpoint "
    "rule with the quintic kernel at t = 6.3 to 13.5, both Wendland rows within t = 0.6; kick-drift-kick "
    "with the quintic kernel holds at CFL 1 up to Ra 1e8 over the whole 40.",
]


def write_report(argv):
    lines = [
        "# The stability envelope: where the methods fail",
        "",
        "Regenerate: `.venv/bin/python jobs/validate_stability.py --report-only` (runs what is missing; "
        "`--report-only` rebuilds this page from the summaries kept in "
        "`docs/validation/data/stability/`).",
        "",
        f"Machine: {platform.node()}, one numba thread per run. Every run that goes unstable stops with "
        'a diagnosis and writes summary.json with `"completed": false` and `"unstable"` (the step, '
        "time, particle and the limit it broke): the maps below are built from those files. Letters on "
        "the maps: "
        + ", ".join(f"{v} = {k}" for k, v in LIMIT_MARK.items())
        + " (README.md, exit code 3, says what each limit is). A run that reaches its end off by more "
        f"than {100 * FAILED:g}% has failed as surely, and is counted so (purple on the maps).",
        "",
    ]
    lines += (_health_lines() + [""] + _pairing_lines() + ["## What the maps show", ""] + CONCLUSIONS
              + _own_lines() + [""])
    for m, spec in MAPS.items():
        png = f"stability_{m}.png"
        plot_map(m, spec, DOC.parent / png)
        lines += [f"## {m}", "", f"{spec['what']}; " + ("stable but inaccurate: error above "
                                                        f"{100 * spec['limit']:g}%."
                                                       if spec["limit"] else "accuracy not classified.")
                  + (f" {spec['note']()}" if spec.get("note") else ""), "", f"![{m}]({png})", ""]
        lines += _length_line(m, spec) + _table(m, spec) + _failed_lines(m, spec)
        lines += _cfl_lines() if m == "cfl" else []
    lines += _production_lines() + _campaign_lines()
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


def _pairing_lines():
    """The closest pair of particles (summary.json's health) by kernel and h/dx over the
    resolution map's runs (the Taylor-Green vortex) and by kernel and Ra over the Rayleigh map's
    (the heated cavity at CFL 0.25 and 0.5): where particles pair up."""
    by_h, by_ra = {}, {}
    for name, (m, _case, _sets, label, xv, yv) in CAMPAIGN.items():
        cp = closest_pair(_load(name) or {})
        if cp is None:
            continue
        kernel = label.split(", ")[1]
        if m == "resolution":
            by_h.setdefault((kernel, yv), []).append(cp)
        elif m == "rayleigh" and yv <= 0.5:
            by_ra.setdefault((kernel, xv), []).append(cp)
    if not by_h and not by_ra:
        return []
    out = ["## Particles that pair up", "",
           "The closest pair of particles over each run (in dx, summary.json's health), by kernel: over the "
           "resolution map's Taylor–Green runs by h/dx (every resolution and integrator), and over the "
           "Rayleigh map's cavity runs by Ra (both integrators, CFL 0.25 and 0.5). A lattice's closest pair "
           "is 1; a pair much closer than its neighbours has paired up.", "",
           "| kernel | h / dx | runs | closest pair, smallest | median |", "|---|---|---|---|---|"]
    for (kernel, h), v in sorted(by_h.items()):
        out.append(f"| {kernel} | {h:g} | {len(v)} | {min(v):.3f} | {np.median(v):.3f} |")
    out += ["", "| kernel | Ra | runs | closest pair, smallest | median |", "|---|---|---|---|---|"]
    for (kernel, ra), v in sorted(by_ra.items()):
        out.append(f"| {kernel} | {ra:.0e} | {len(v)} | {min(v):.3f} | {np.median(v):.3f} |")
    kernels = sorted({k for k, _ in by_ra})
    medians = {k: np.median([c for (kk, _), v in by_ra.items() if kk == k for c in v]) for k in kernels}
    if medians:
        out += ["", "Over the cavity runs the median closest pair is "
                + ", ".join(f"{v:.3f} dx with the {k} kernel" for k, v in sorted(medians.items()))
                + ". At each kernel's default h a lattice's nearest neighbours stand at q = r/h = dx/h, "
                "beside the q where the kernel's gradient is largest; a pair closer than that repels less "
                "the closer it gets (the pairing instability): "
                + "; ".join(f"{k} {q:.2f} against {top:.2f}" for k, (q, top) in _gradient_peaks().items())
                + "."]
    return out + [""]


def _gradient_peaks():
    """{kernel: (dx/h at its default h, the q = r/h where |dW/dr| is largest)}, from mpsph.sph.kernels."""
    from mpsph.sph import kernels as kn
    out = {}
    for name, kid in kn.KERNELS.items():
        k = kn.Kernel(name, 2, 1.0)
        q = np.linspace(1e-4, kn.SUPPORT[kid], 20001)
        grad = np.abs(k.f(q) * q)
        out[name] = (1.0 / kn.H_FACTOR[kid], float(q[np.argmax(grad)]))
    return out


def _health_lines():
    """What the runs' health values say about the limit on the closest pair (mpsph.solver.health)."""
    kinds = {"stable": [], "inaccurate": [], "unstable": []}
    limits = {}
    for name, (m, *_rest) in CAMPAIGN.items():
        s = _load(name)
        kind, _ = classify(s, MAPS[m], name)
        if kind in kinds and "closest_pair" in s.get("health", {}):
            kinds[kind].append(s["health"]["closest_pair"]["value"])
        if kind == "unstable":
            limits[s["unstable"]["limit"]] = limits.get(s["unstable"]["limit"], 0) + 1
    if not kinds["stable"]:
        return []
    out = ["The limits the unstable runs broke: "
           + ", ".join(f"{k} {v}" for k, v in sorted(limits.items(), key=lambda kv: -kv[1]))
           + ". The closest pair of particles (summary.json's health, in dx) over the runs that stayed "
           f"within their map's error limit: at least {min(kinds['stable']):.3f} (median "
           f"{np.median(kinds['stable']):.3f}, {len(kinds['stable'])} runs)"]
    if kinds["inaccurate"]:
        out[-1] += (f"; over the stable but inaccurate runs: at least {min(kinds['inaccurate']):.3f} (median "
                    f"{np.median(kinds['inaccurate']):.3f}, {len(kinds['inaccurate'])} runs)")
    out[-1] += (
        ". A run stops when it falls below 0.005 dx (the limit `pair_distance`, checked at each check)."
    )
    return out


def _production_lines():
    """The runs of docs/validation/pareto.md (each scene's case file at its own length, several
    resolutions) that went unstable: which method, when in the run and on which limit, so that a
    failure later than the maps' runs go is on this page too."""
    import validate_pareto as pareto

    rows = []
    for scene, spec in pareto.SCENES.items():
        for _name, label, res, s in pareto.kept(scene):
            if s.get("unstable"):
                u = s["unstable"]
                end = float(s["overrides"].get("run.end_time", case_run(spec["case"]).end_time))
                rows.append(f"| {scene} | {label} | {res} | {u['limit']} | {u['step']} | {u['t']:.3g} of "
                            f"{end:g} |")
    if not rows:
        return []
    return ["## Failures in production-length runs", "",
            "The runs of docs/validation/pareto.md go as long as their case files' own runs (to the steady "
            "state, past the drop's oscillation periods or the migration's plateau), with more methods than "
            f"these maps: the {len(rows)} that went unstable, with when.", "",
            "| scene | method | resolution | limit | step | t |", "|---|---|---|---|---|---|", *rows, "",
            "The Bénard rows that stopped at a wall with the continuity density are of eq. (1) at the "
            "fluid velocity with the transport velocity, which the scene now refuses "
            "(docs/validation/density-drift.md says why).", ""]


def _campaign_lines():
    """The validation campaigns' runs (the cavity's Table 1 per method, the cube) that went
    unstable, with their closest pair of particles, kept beside the pareto runs' failures: they
    run longer and finer than either."""
    data = ROOT / "docs" / "validation" / "data"
    rows = []
    for p in sorted((data / "cavity2d").glob("*/*.json")) + sorted((data / "cube").glob("*.json")):
        s = json.loads(p.read_text())
        u = s.get("unstable")
        if not u:
            continue
        end = (s.get("overrides") or {}).get("run.end_time")
        cp = closest_pair(s)
        rows.append(f"| `{p.relative_to(data)}` | {s['case']} | {round(1 / s['dx'])} | {u['limit']} | "
                    f"{u['step']} | {u['t']:.3g}{f' of {float(end):g}' if end else ''} | "
                    f"{'—' if cp is None else f'{cp:.3f} dx'} |")
    if not rows:
        return []
    return ["## Failures in the validation campaigns", "",
            "The kept runs of docs/validation/cavity2d.md (per method) and cube.md that went unstable, "
            "continuations of coarser runs and finer than the maps: the limit, when, and the closest pair "
            "of particles over the run.", "",
            "| kept summary | case | resolution | limit | step | t | closest pair |",
            "|---|---|---|---|---|---|---|", *rows, ""]


def _failed_lines(m, spec):
    """The map's runs that reached their end off by more than FAILED, each with its error."""
    xl, yl = spec["x"][2], spec["y"][2]
    out = []
    for name, (m_, _case, _sets, label, xv, yv) in CAMPAIGN.items():
        kind, err = classify(_load(name), spec, name) if m_ == m else (None, None)
        if kind == "failed":
            out.append(f"{label}, {xl} {xv:g}, {yl} {yv:g}: off by {100 * err:.0f}%")
    return ([f"Failed (ran to the end, off by more than {100 * FAILED:g}%): " + "; ".join(out) + ".", ""]
            if out else [])


def _length_line(m, spec):
    """How long the map's runs ran against the case file's own run."""
    ends = sorted({_end_time(dict(x.split("=", 1) for x in sets))
                   for m_, _c, sets, *_ in CAMPAIGN.values() if m_ == m})
    own = case_run(spec["case"]).end_time
    span = f"t = {ends[0]:.3g}" if len(ends) == 1 else f"t = {ends[0]:.3g} to {ends[-1]:.3g}"
    return [f"The map's runs end at {span}; `cases/{spec['case']}.toml` runs to t = {own:g}"
            + (f": the map's {'shortest runs cover' if len(ends) > 1 else 'runs cover'} "
               f"{100 * ends[0] / own:.0f}% of it, and a method that fails later is not on the map."
               if ends[0] < own else "."), ""]


def _end_time(overrides):
    """The end time a map's run was set to run to."""
    return float(overrides["run.end_time"])


def _table(m, spec):
    """Per method: how many runs of each kind, and the first unstable setting along x for each y."""
    xk, xs, xl, _ = spec["x"]
    yk, ys, yl, _ = spec["y"]
    out = [f"| method | stable | inaccurate | failed (error > {100 * FAILED:g}%) | unstable | refused "
           f"| not run | unstable from ({xl}) at each {yl} |",
           "|---|---|---|---|---|---|---|---|"]
    for label in methods(m):
        counts = {"stable": 0, "inaccurate": 0, "failed": 0, "unstable": 0, "refused": 0, None: 0}
        first = []
        for yv in ys:
            hit = None
            for xv in xs:
                name = run_name(m, label, xv, yv)
                s = _load(name)
                kind, _ = classify(s, spec, name)
                counts[kind] += 1
                if kind == "unstable" and hit is None:
                    u = s["unstable"]
                    hit = (f"{xv:g} ({u['limit']}, step {u['step']}, t = {u['t']:.3g} of "
                           f"{_end_time(s['overrides']):g})")
            first.append(f"{yv:g}: {hit or '—'}")
        out.append(f"| {label} | {counts['stable']} | {counts['inaccurate']} | {counts['failed']} | "
                   f"{counts['unstable']} | "
                   f"{counts['refused']} | {counts[None]} | "
                   + "; ".join(first) + " |")
    return out + [""]


if __name__ == "__main__":
    main(__doc__, {n: (v[0],) for n, v in CAMPAIGN.items()}, KEPT, one, write_report)
