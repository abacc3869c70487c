"""Validation campaign for speed against accuracy: each scene with a reference run over resolution
and method (both kernels and integrators, the density by continuity, summation or following the
shift, h/dx, the background pressure and where it acts), its error against the reference beside
its force evaluations x particles (which the machine's speed does not change), the Pareto front
of each scene drawn and its methods named, the cheapest settings that reach 1% and 0.25%, and the
case files' methods decided by mpsph.validation.selection.replaces.

    .venv/bin/python jobs/validate_pareto.py                 # run what is missing, 2 at a time
    .venv/bin/python jobs/validate_pareto.py --only tgv      # one scene: tgv, laplace, cavity, cavity1e5,
                                                             # oscillation, migration, benard
    .venv/bin/python jobs/validate_pareto.py --report-only   # rebuild the report from the kept summaries

Each run is `mpsph run cases/<case>.toml` with its settings on the command line, one numba
thread each; its output lands in runs/validation/pareto/, what the report needs of its summary is
kept (committed) in docs/validation/data/pareto/, and the report is written to
docs/validation/pareto.md (+ pareto_<scene>.png).  Wall times, measured on a quiet machine:
benchmarks/time_to_solution.py.
"""
import math
import platform
import sys
import textwrap
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from campaigns import PAPER, case_run, keeper, main, run_case, slug  # noqa: E402

from mpsph.io import summary as summary_io  # noqa: E402
from mpsph.run.handlers import drift  # noqa: E402
from mpsph.solver.integrator import INTEGRATORS  # noqa: E402
from mpsph.validation.reference import CLEVER_BUSSE, DE_VAHL_DAVIS, MA_2013_U_STAR  # noqa: E402
from mpsph.validation.selection import FAILED, TIE, band, cheapest, replaces  # noqa: E402

RUNS = ROOT / "runs" / "validation" / "pareto"
KEPT = ROOT / "docs" / "validation" / "data" / "pareto"
DOC = ROOT / "docs" / "validation" / "pareto.md"
PEER = ROOT / "docs" / "performance" / "data" / "peer.json"

# label -> settings, each against the code's defaults (the first: none changed); a scene's `pin`
# holds those defaults where its case file has moved off them since its runs were kept, and `own`
# names the row of its case file's method
METHODS = {
    "midpoint, quintic": [],
    "kdk, quintic": ["numerics.integrator=kdk"],
    "midpoint, Wendland": ["numerics.kernel=wendland"],
    "kdk, Wendland": ["numerics.integrator=kdk", "numerics.kernel=wendland"],
    "midpoint, quintic, summation": ["numerics.density=summation"],
    "kdk, quintic, summation": ["numerics.integrator=kdk", "numerics.density=summation"],
    "midpoint, Wendland, summation": ["numerics.kernel=wendland", "numerics.density=summation"],
    "kdk, Wendland, "
    "summation": ["numerics.integrator=kdk", "numerics.kernel=wendland", "numerics.density=summation"],
    "midpoint, quintic, h 1.2 dx": ["numerics.h_factor=1.2"],
    "midpoint, quintic, h 1.6 dx": ["numerics.h_factor=1.6"],
    "midpoint, quintic, background 5 P0": ["numerics.background=5"],
    "midpoint, quintic, background 30 P0": ["numerics.background=30"],
    "midpoint, quintic, P0 in the momentum eq.": ["numerics.transport=false"],
    "midpoint, quintic, shift density": ["numerics.density=continuity_shift"],
    "kdk, quintic, shift density": ["numerics.integrator=kdk", "numerics.density=continuity_shift"],
    # Taylor-Green's case file's method (the others' background, 15, is pinned there)
    "kdk, quintic, summation, background 30 P0": ["numerics.integrator=kdk", "numerics.density=summation",
                                                  "numerics.background=30"],
}


def _tgv_error(s):
    """The decay rate of the kinetic energy (the slope of log KE over the checks, halved) against
    8 pi^2 / Re: the peer benchmark's measure (docs/performance/peer.md); the bar the fitted
    slope's standard error."""
    h = np.asarray(s.get("monitor_history") or [], dtype=float)
    if len(h) < 4 or np.any(h[:, 2] <= 0):
        return None
    slope, cov = np.polyfit(h[:, 1], np.log(h[:, 2]), 1, cov=True)
    exact = 8 * math.pi**2 / 100.0
    return -0.5 * slope[0] / exact - 1.0, 0.5 * math.sqrt(cov[0, 0]) / exact


def _steady_bar(s, ref):
    """The spread of the monitored quantity's means over the three last windows of the steady test
    (mpsph.run.handlers.drift, the case file's window), relative to `ref`: how far from steady the
    run still was when it stopped."""
    h = s.get("monitor_history") or []
    d = drift([r[2] for r in h], case_run(s["case"]).steady_window)
    if d is None:
        return 0.0
    means = (d["mean"], d["mean"] - d["diffs"][0], d["mean"] - d["diffs"][0] - d["diffs"][1])
    return (max(means) - min(means)) / ref


def _laplace_error(s):
    """The pressure jump against Laplace's, its mean over the run's second half (the jump rings
    about its value: the end state alone would rank a lucky crossing first), and the standard
    deviation there as the error bar."""
    rows, cols = s["history"], s["history_columns"]
    if not rows or not cols or not s.get("dp_laplace"):
        return None
    t = np.array([r[0] for r in rows])
    dp = np.array([r[cols.index("dp_measured")] for r in rows])[t >= 0.5 * t[-1]]
    return dp.mean() / s["dp_laplace"] - 1.0, dp.std() / s["dp_laplace"]


def _cavity_error(s):
    """Nu-bar against de Vahl Davis's; the bar _steady_bar's."""
    ref = DE_VAHL_DAVIS[1e4]["nu_mean"]
    return (s["nu_mean"] / ref - 1.0, _steady_bar(s, ref)) if s.get("nu_mean") else None


def _cavity_ra1e5_error(s):
    """The larger (in magnitude, with its sign) of Nu-bar's and v_max's errors against de Vahl
    Davis: at Ra 1e5 the boundary layer, which v_max measures, is thin where Nu-bar is an average."""
    ref = DE_VAHL_DAVIS[1e5]
    if not s.get("nu_mean") or not s.get("v_max"):
        return None
    return (max(s["nu_mean"] / ref["nu_mean"] - 1.0, s["v_max"] / ref["v_max"] - 1.0, key=abs),
            _steady_bar(s, ref["nu_mean"]))


MIGRATION_WINDOW = (1.0, 2.0)    # t U_R / R: past the start-up, before the hot wall slows the drop


def _migration_error(s):
    """The drop's mean U* over MIGRATION_WINDOW against the reference curve's over the same window
    (Ma 2013, digitised: 0.1412), the bars the standard deviation of U* there (its particle noise)."""
    rows, cols = s["history"], s["history_columns"]
    if not rows or not cols:
        return None
    t = np.array([r[0] for r in rows]) / s["radius"]
    u = np.array([r[cols.index("u_star")] for r in rows])[
        (t >= MIGRATION_WINDOW[0]) & (t <= MIGRATION_WINDOW[1])
    ]
    ref = np.mean([u_ for t_, u_ in MA_2013_U_STAR if MIGRATION_WINDOW[0] <= t_ <= MIGRATION_WINDOW[1]])
    return (u.mean() / ref - 1.0, u.std() / ref) if t[-1] >= 0.95 * MIGRATION_WINDOW[1] else None


def _benard_error(s):
    """The volume-average Nu of the steady rolls against Clever & Busse's at the run's Ra; the bar
    _steady_bar's (the monitored Nu - 1 spreads as Nu does)."""
    ref = CLEVER_BUSSE[float(s["overrides"]["physics.Ra"])]
    return (s["nu_mean"] / ref - 1.0, _steady_bar(s, ref)) if s.get("nu_mean") else None


def _oscillation_error(s):
    """The first full period of the n = 2 mode against Lamb's inviscid one."""
    return s["periods"][0] / s["period_lamb"] - 1.0 if s.get("periods") else None


# the case files that took kick-drift-kick (the drops', Taylor-Green's) did on these runs of the
# midpoint rule's defaults
MIDPOINT = "numerics.integrator=midpoint"
SCENES = {
    "tgv": dict(
        case="tgv2d",
        sets=["run.check_every=50"],
        resolutions=[25, 50, 75, 100],
        error=_tgv_error,
        pin=["numerics.background=15", MIDPOINT, "numerics.density=continuity"],
        own="kdk, quintic, summation, background 30 P0",
        what="Taylor–Green vortex, Re 100, t = 1: decay rate of the kinetic energy against 8π²/Re",
    ),
    "laplace": dict(
        case="laplace2d",
        sets=[],
        pin=[MIDPOINT],
        own="kdk, quintic",
        resolutions=[20, 30, 40, 50],
        error=_laplace_error,
        what="static drop, La 10, t = 3 to 6: the mean pressure jump against Laplace's σ/R, the "
        "bars its standard deviation (R/dx = resolution / 2)",
    ),
    # the case's method is Wendland with the summation density (docs/validation/cavity2d.md): the
    # methods' quintic and continuity rows pinned (the paper's, as the validation campaigns name it)
    "cavity": dict(
        case="cavity2d",
        sets=[],
        pin=list(PAPER),
        own="midpoint, Wendland, summation",
        resolutions=[20, 30, 40, 50],
        error=_cavity_error,
        what="heated cavity, Ra 1e4, to its steady state: Nu-bar against de Vahl Davis's 2.243",
    ),
    "cavity1e5": dict(
        case="cavity2d",
        sets=["physics.Ra=1e5", "run.end_time=70.0"],
        pin=list(PAPER),
        own="midpoint, Wendland, summation",
        resolutions=[30, 40, 50],
        error=_cavity_ra1e5_error,
        what="heated cavity, Ra 1e5, to its steady state: the larger of Nu-bar's and v_max's "
        "errors against de Vahl Davis's 4.519 and 68.59",
    ),
    "oscillation": dict(
        case="oscillation2d",
        pin=[MIDPOINT],
        own="kdk, quintic",
        sets=["geometry.size=[3.0,3.0]", "geometry.drop.center=[1.5,1.5]", "run.end_time=10.0"],
        resolutions=[20, 30, 40],
        error=_oscillation_error,
        what="oscillating drop, La 1e5, in a 6R periodic box: its first period against "
        "Lamb's (R/dx = resolution / 2)",
    ),
    "migration": dict(
        case="droplet2d",
        pin=[MIDPOINT],
        own="kdk, quintic",
        sets=[f"run.end_time={MIGRATION_WINDOW[1] * 0.5}"],
        resolutions=[20, 30, 40],
        error=_migration_error,
        what="thermocapillary migration (Re = Ma = 0.72): U* over t U_R/R 1 to 2 against Ma "
        "(2013)'s 0.1412 (digitised, secondary), the bars its standard deviation there "
        "(R/dx = resolution / 2)",
    ),
    # the case's density is by summation (docs/validation/benard.md): the methods' continuity rows pinned
    "benard": dict(
        case="benard2d_periodic",
        sets=["physics.Ra=1e4"],
        resolutions=[20, 30, 40],
        error=_benard_error,
        pin=["numerics.density=continuity"],
        own="midpoint, quintic, summation",
        what="Rayleigh–Bénard rolls, Ra 1e4, periodic box of width 2, to the steady state: the "
        "volume-average Nu against Clever & Busse's 2.661",
    ),
    # the Ra the case serves either side (docs/validation/benard.md): near onset, and twice 1e4
    **{f"benard{ra:g}": dict(
        case="benard2d_periodic",
        sets=[f"physics.Ra={ra:g}"],
        resolutions=[20, 30, 40],
        error=_benard_error,
        pin=["numerics.density=continuity"],
        own="midpoint, quintic, summation",
        what=f"Rayleigh–Bénard rolls, Ra {ra:g}, periodic box of width 2, to the steady state: the "
        f"volume-average Nu against Clever & Busse's {CLEVER_BUSSE[ra]}",
    ) for ra in (2000.0, 20000.0)},
}

CAMPAIGN = {}
for _s, _spec in SCENES.items():
    for _label, _msets in METHODS.items():
        for _res in _spec["resolutions"]:
            _name = f"{_s}_{_res}_{slug(_label)}"
            CAMPAIGN[_name] = (_s, _spec["case"], [*_spec["sets"], *_spec.get("pin", []), *_msets,
                                                   f"geometry.resolution={_res}"], _label, _res)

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
        "wall_time_s",
        "fluid_particles",
        "particles",
        "monitor_history",
        "dp_error",
        "dp_laplace",
        "history",
        "history_columns",
        "radius",
        "nu_mean",
        "v_max",
        "periods",
        "period_lamb",
        "health",
    )
)


def one(name, threads):
    """The run, after two steps of it in a process of their own: a method's first run compiles its
    loops (numba caches them), which its wall time should not count."""
    _, case, sets, *_ = CAMPAIGN[name]
    run_case(RUNS / "warm-up", RUNS / "warm-up", name, case, [*sets, "run.max_steps=2"], threads, keep=keep)
    return run_case(RUNS, KEPT, name, case, sets, threads, log_every=100000, keep=keep)


def kept(scene):
    """(name, label, resolution, summary) of every kept run of `scene`."""
    for name, (s_, _, _, label, res) in CAMPAIGN.items():
        p = KEPT / f"{name}.json"
        if s_ == scene and p.exists():
            yield name, label, res, summary_io.read(p)


def evaluations(label):
    """The method's evaluations of the rates a step (its integrator's)."""
    kdk = "numerics.integrator=kdk" in METHODS[label]
    return INTEGRATORS["kdk" if kdk else "midpoint"].evaluations


def points(runs):
    """(label, resolution, wall s, force evaluations x particles, signed error, name, error bar) of
    every run of a scene's `runs` (kept()) that completed."""
    out = []
    for name, label, res, s in runs:
        err = SCENES[CAMPAIGN[name][0]]["error"](s) if s.get("completed") else None
        if err is not None:
            err, bar = err if isinstance(err, tuple) else (err, 0.0)
            cost = s["steps"] * evaluations(label) * s["fluid_particles"]
            out.append((label, res, s["wall_time_s"], cost, err, name, bar))
    return out


def stopped(runs):
    """(label, resolution, diagnosis, health) of every run of a scene's `runs` that went unstable."""
    return [(label, res, s["unstable"], s.get("health") or {})
            for _, label, res, s in runs if s.get("unstable")]


def health_at_stop(h):
    """What a stopped run's health (mpsph.solver.health) had come to: its largest density
    deviation and its closest pair, each with when."""
    out = []
    if "density_deviation" in h:
        d = h["density_deviation"]
        out.append(f"|ρ/ρ0 − 1| up to {d['value']:.3f} (t {d['t']:.3g})")
    if "closest_pair" in h:
        c = h["closest_pair"]
        out.append(f"closest pair {c['value']:.3f} dx (t {c['t']:.3g})")
    return ", ".join(out)


def upper(p):
    """A point's |error| at the upper end of its bar (a fluctuating error counts there)."""
    return abs(p[4]) + p[6]


def front(pts, cost):
    """The points no other point beats in both cost (index `cost`) and |error| with its bar,
    cheapest first."""
    best, out = math.inf, []
    for p in sorted(pts, key=lambda p: (p[cost], upper(p))):
        if upper(p) < best:
            out.append(p)
            best = upper(p)
    return out


def plot(scene, pts, path, stops):
    """The scene's chart, |error| against force evaluations x particles; the methods in `stops` (a
    run of theirs stopped) hollow."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10, 5.2), constrained_layout=True)
    marks = dict(zip(METHODS, "o s ^ v D P X < > h p * d H 8 o".split(), strict=True))
    for label in METHODS:
        mine = [p for p in pts if p[0] == label]
        if not mine:
            continue
        colour = f"C{list(METHODS).index(label) % 10}"
        hollow = label in stops
        ax.scatter([p[3] for p in mine], [abs(p[4]) for p in mine], marker=marks[label], s=36, alpha=0.8,
                   facecolors="none" if hollow else colour, edgecolors=colour,
                   label=label + (" (hollow: a run of it stopped)" if hollow else ""))
        if any(p[6] for p in mine):
            ax.errorbar([p[3] for p in mine], [abs(p[4]) for p in mine], yerr=[p[6] for p in mine],
                        fmt="none", ecolor=colour, elinewidth=0.7, alpha=0.6)
    f = front(pts, 3)
    ax.plot([p[3] for p in f], [upper(p) for p in f], "k-", lw=1, zorder=0)
    for p in f:
        ax.annotate(f"{p[0]}, res {p[1]}", (p[3], abs(p[4])), fontsize=6, xytext=(4, 3),
                    textcoords="offset points")
    for lvl in (0.01, 0.0025):
        ax.axhline(lvl, color="0.6", lw=0.7, ls="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("force evaluations x fluid particles")
    ax.set_ylabel("|error|")
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7, loc="outside right upper")
    fig.suptitle(textwrap.fill(SCENES[scene]["what"] + "; the line: the Pareto front (of the errors' upper "
                                                       "ends)", 90),
                 fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)


# what the decision table decided, read off the kept runs and the timings (rewrite it when they change)
DEFAULTS = [
    "- `cases/tgv2d.toml` takes kick-drift-kick and the summation density with its 30 P0: decay-rate "
    "errors -1.69%, -0.65%, -0.24%, -0.13% at resolutions 25 to 100 against +2.67%, +0.87%, +0.50%, "
    "+0.34% with the midpoint rule and eq. (1) (the 30 P0 alone, which had replaced the code's defaults, "
    "+8.58% to +1.33%), for half the force evaluations and, on a quiet machine, 58% and 55% of the wall "
    "time at nx 50 and 100 (docs/performance/peer.md, interleaved with PySPH). This page's Taylor–Green "
    "rows and docs/validation/stability.md's maps pin the midpoint rule, eq. (1) and 15 P0, with which "
    "they were run; docs/validation/verification.md's row was run again with the new method.",
    "- `cases/laplace2d.toml`, `cases/oscillation2d.toml` and `cases/droplet2d.toml` take kick-drift-"
    "kick: at every resolution the same errors as the midpoint rule to a few hundredths of a point (the "
    "static drop -0.44%, -0.94%, -0.91%, -1.19% with both; the oscillation +15.37%, +8.14%, +3.99% "
    "against +15.38%, +8.09%, +3.99%; the migration +7.77%, -2.47%, -2.51% against +7.78%, -2.47%, "
    "-2.51%) for half the force evaluations, and 84%, 85% and 77% of the wall time at the finest "
    "resolution (docs/performance/time-to-solution.md). Its continuity pass takes the volumes and the "
    "walls alone, not the interface (mpsph.solver.stages.feeding). This page's drop rows and "
    "docs/validation/droplet.md pin the midpoint rule, with which they were run.",
    "- `cases/cavity2d.toml` takes Wendland C2 with the summation density by the criterion of its Table 1 "
    "campaign (docs/validation/cavity2d.md), not by this page's rule: a method whose particles do not "
    "pair and whose density is m/V, chosen before its runs. The paper's method, quintic with eq. (1), "
    "which the case file had, is the more accurate here at resolutions 20 to 50 (+3.18%, +1.12%, +0.53%, "
    "-0.03% at Ra 1e4) by a crossing of zero; from dx 1/100 its Table 1 runs pair up and stop. This "
    "page's rule, applied to the case's new method, is the table above.",
    "- `cases/benard2d_periodic.toml` keeps the midpoint rule and the summation density. Its scenes are "
    "the Ra it serves (docs/validation/benard.md), 2000, 1e4 and 20000, at resolutions 20, 30 and 40. "
    "Kick-drift-kick with the same kernel and density is as accurate at 1e4 (+3.57%, +0.84%, +0.20% "
    "against +4.18%, +1.00%, +0.34%) and 20000 (+0.65%, -0.05% against +1.38%, +0.06% at 30 and 40) for "
    "about half the force evaluations, but misses at Ra 2000 and resolution 30 (+2.15% ± 0.07 against "
    "+2.06% ± 0.03, beyond the 5%; +4.77% and +1.16% against +4.77% and +1.14% at 20 and 40). With "
    "Wendland, or with the density that follows the shift, the rolls at Ra 2000 die away at resolution 30"
    " (-17.8%, -18.2%), though both pass at 1e4. At Ra 20000 and resolution 20 the case's method and "
    "kick-drift-kick both stop on `pair_distance` at t = 10.7 (closest pairs 0.0006 and 0.0005 dx at "
    "the hot plate); from 30 on they hold. That is the quintic kernel's pairing, not the time step: on "
    "stability.md's Bénard map a halved CFL factor removes none of these failures, and Wendland's runs "
    "hold with no pair closer than 0.5 dx. Over t = 200 the "
    "shift density drifts 10.8%, 6.9% and 4.7% from m/V at resolutions 16, 20 and 30 at Ra 1e4 "
    "(docs/validation/density-drift.md).",
    "- The other case files (the 3D ones, `benard2d`, `channel2d`, `conduction2d`, `hydrostatic2d`) keep "
    "theirs: no scene of this page runs them.",
    "- The pinned Bénard rows' combination, eq. (1) at the fluid velocity with the transport velocity, is"
    " refused for `flow = 'benard'` (mpsph/scenes/benard.py): the transport velocity's shift moves the "
    "particles where that density does not follow, and between the plates they gather at the walls until "
    "one crosses (t = 88 to 185). The shift-density rows take eq. (1) at the particles' own motion, the "
    "shift included (`numerics.density = 'continuity_shift'`), which the scene accepts, and reach t = "
    "200; docs/validation/density-drift.md measures the departure of ρ from m/V in the cavity, the cube "
    "and the rolls.",
]


def decision_points(scene):
    """{method: [points as mpsph.validation.selection.replaces takes them]} of a scene's kept runs,
    those that went unstable marked stopped."""
    out = {}
    runs = list(kept(scene))
    for label, res, _wall, cost, err, _name, bar in points(runs):
        out.setdefault(label, []).append({"resolution": res, "error": err, "bar": bar, "cost": cost})
    for label, res, *_ in stopped(runs):
        out.setdefault(label, []).append({"resolution": res, "stopped": True})
    return out


def decisions():
    """Per case file that a scene runs: (case, its scenes, its method, {scene: its band}, the methods
    that may replace it with their cost against its own at the finest resolution, summed over the
    scenes, and the reasons the others may not)."""
    cases = {}
    for scene, spec in SCENES.items():
        cases.setdefault(spec["case"], []).append(scene)
    out = []
    for case, scenes in cases.items():
        mine = own(scenes[0])
        by = {sc: decision_points(sc) for sc in scenes}
        default = {sc: by[sc].get(mine, []) for sc in scenes}
        bands = {sc: band({p["resolution"]: (p["error"], p["bar"]) for p in default[sc]
                           if not p.get("stopped")}) for sc in scenes}
        ok, no = [], []
        for label in METHODS:
            if label == mine:
                continue
            yes, why = replaces({sc: by[sc].get(label, []) for sc in scenes}, default)
            if yes:
                finest = [max(p["resolution"] for p in default[sc]) for sc in scenes]
                cost = sum(next(p["cost"] for p in by[sc][label] if p["resolution"] == r)
                           for sc, r in zip(scenes, finest))
                base = sum(next(p["cost"] for p in default[sc] if p["resolution"] == r)
                           for sc, r in zip(scenes, finest))
                ok.append((label, cost / base))
            else:
                no.append((label, why[0]))
        out.append((case, scenes, mine, bands, sorted(ok, key=lambda x: x[1]), no))
    return out


def decision_lines():
    """The table of the defaults decided by the rule (mpsph.validation.selection.replaces)."""
    lines = ["| case file | scenes | its method, band | may replace it (cost against its own) | the "
             "others: the first reason each may not |", "|---|---|---|---|---|"]
    for case, scenes, mine, bands, ok, no in decisions():
        b = "; ".join(f"{sc} {'—' if v is None else f'{100 * v:.2f}%'}" for sc, v in bands.items())
        lines.append(f"| `cases/{case}.toml` | {', '.join(scenes)} | {mine}: {b} | "
                     + ("; ".join(f"{label} ({r:.2f})" for label, r in ok) or "none") + " | "
                     + "; ".join(f"{label}: {why}" for label, why in no) + " |")
    return lines + [""]


def own(scene):
    """The row of the scene's case file's own method."""
    return SCENES[scene].get("own", next(iter(METHODS)))


def case_lines(label, res, scene):
    """The case-file lines of a method at a resolution, against the scene's case file."""
    keys = {m.split("=")[0] for m in METHODS[label]}
    sets = [m for m in SCENES[scene].get("pin", []) if m.split("=")[0] not in keys and label != own(scene)]
    sets += (METHODS[label] if label != own(scene) else []) + [f"geometry.resolution={res}"]
    return "; ".join(f"`{s.split('=')[0]} = {_toml(s.split('=')[1])}`" for s in sets)


def _toml(v):
    return v if v.replace(".", "").replace("e", "").isdigit() or v in ("true", "false") else f'"{v}"'


def write_report(argv):
    lines = ["# Speed against accuracy", "",
             "Regenerate: `.venv/bin/python jobs/validate_pareto.py --report-only` (runs what is missing; "
             "`--report-only` rebuilds this page from the summaries kept in "
             "`docs/validation/data/pareto/`).", "",
             f"Machine: {platform.node()}, one numba thread per run, two runs at a time beside other work, "
             "so their wall times are not shown (quiet, interleaved ones: docs/performance/"
             "time-to-solution.md); the cost is force evaluations x particles (steps x the integrator's "
             "evaluations of the rates a step, two for the midpoint rule, one for kick-drift-kick, x fluid "
             "particles), which the machine does not change; kick-drift-kick with a continuity density "
             "adds a pass of the number density and eq. (1) alone a step, which it does not count. "
             "Each scene is its case file with one method's settings and a resolution. The methods are set "
             "against the code's defaults (midpoint, quintic, continuity, h = 4/3 dx, background 15 P0 on "
             "the transport velocity: the first row of each table). Errors are signed, each with its bar: "
             "the standard deviation over the averaging window (the drops), the spread of the steady "
             "test's three last window means (the cavity, the rolls: how far from steady the run still "
             "was), the fitted decay rate's standard error (Taylor–Green); the oscillation's one period "
             "has none. The rule "
             "(mpsph.validation.selection, fixed before it was applied to these runs): a method reaches a "
             "level at a resolution when its error, bar included, is within the level there and at every "
             "finer resolution it was run at, and either through at least two finer resolutions the error "
             "keeps one sign and shrinks, or its three finest resolutions converge monotonically (Celik et "
             "al. 2008) to an error whose band, |extrapolated| + uncertainty, is within the level, the "
             "errors from that "
             "resolution on having the extrapolated error's sign. So an error that crosses zero reaches "
             "nothing at its crossing, and a finest resolution never passes for want of finer ones. A method "
             f"that stopped at a resolution (hollow on the charts), or has a run off by more than "
             f"{100 * FAILED:g}%, takes no part. The fronts are drawn over every point that completed, by "
             "|error| at the upper end of its bar.", "",
             "## The defaults decided by the rule", "",
             "The rule (mpsph.validation.selection.replaces): a method replaces a case file's "
             "method only where, in every scene that runs the case file, it completed each "
             "resolution the case's method ran without failing, and at each of them its "
             f"|error| + bar is no larger than the case's method's (to within {100 * TIE:g}% of it: a "
             "fluctuating or larger error counts against it, and a method that crosses zero at"
             " a resolution is held to its error there) and its force evaluations x particles "
             "are no more, and it is better at each of them in one of the two: fewer force "
             f"evaluations, or an |error| + bar smaller by more than {100 * TIE:g}%. The case's "
             "method's band, |extrapolated error| + uncertainty where its three finest "
             "resolutions converge monotonically, else the larger |error| + bar of its two "
             "finest (mpsph.validation.selection.band), is listed beside it, not decided by: "
             "over three resolutions of low observed order it swings with differences far "
             "inside the bars (kick-drift-kick and the midpoint rule on the oscillating drop, "
             "the same periods to 0.05 points: bands of 45% and 39%). Of the methods that may,"
             " the cheapest summed over the scenes at their finest resolutions is taken, and "
             "its wall time is then measured on a quiet machine (docs/performance/time-to-"
             "solution.md): it replaces the case's method only if it is no slower there.", "",
             *decision_lines(), *DEFAULTS, ""]
    for scene, spec in SCENES.items():
        runs = list(kept(scene))
        pts = points(runs)
        png = f"pareto_{scene}.png"
        lines += [f"## {scene}: {spec['what']}", ""]
        if not pts:
            lines += [f"Not run yet: `.venv/bin/python jobs/validate_pareto.py --only {scene}`.", ""]
            continue
        gone = stopped(runs)
        stops = {label for label, *_ in gone}       # a method that stopped at one resolution: no setting
        plot(scene, pts, DOC.parent / png, stops)
        lines += [f"![{scene}]({png})", "",
                  "| method | resolution | M force evaluations x particles | error | on the front |",
                  "|---|---|---|---|---|"]
        on = {p[5] for p in front(pts, 3)}
        for p in sorted(pts, key=lambda p: (list(METHODS).index(p[0]), p[1])):
            bar = f" ± {100 * p[6]:.2f}%" if p[6] else ""
            lines.append(f"| {p[0]} | {p[1]} | {p[3] / 1e6:.2f} | {100 * p[4]:+.2f}%{bar} | "
                         f"{'yes' if p[5] in on else ''} |")
        lines.append("")
        if gone:
            lines += ["Stopped before the end (no point on the chart), with what its health had come to: "
                      + "; ".join(f"{label}, resolution {res}: limit `{u['limit']}` at step {u['step']}, t = "
                                  f"{u['t']:.3g} ({health_at_stop(h)})"
                                  for label, res, u, h in gone) + ".", ""]
        walls = [h["density_deviation"]["value"] for _, _, u, h in gone
                 if u["limit"] == "wall" and "density_deviation" in h]
        if walls:
            done = [s["health"]["density_deviation"]["value"] for *_, s in runs
                    if s.get("completed") and "density_deviation" in (s.get("health") or {})]
            ended = (f"{min(done):.3f} to {max(done):.3f} (median {np.median(done):.3f}) over the "
                     f"{len(done)} runs that reached their end" if done else "no run that reached its end")
            lines += [f"The {len(walls)} runs stopped at a wall (a particle through it) had let the density "
                      f"drift: their largest |ρ/ρ0 − 1| {min(walls):.3f} to {max(walls):.3f}, against "
                      f"{ended}.", ""]
        mine = [p for p in front(pts, 3) if p[0] == own(scene)]
        lines.append(f"- The case file's own method ({own(scene)}) on the front: "
                     + (", ".join(f"resolution {p[1]}" for p in mine) if mine else "nowhere") + ".")
        if stops:
            lines.append("- Left out of the lines below, as they stopped at a resolution of this scene: "
                         + "; ".join(m.rstrip(".") for m in METHODS if m in stops) + ".")
        failed = sorted({p[0] for p in pts if abs(p[4]) > FAILED} - stops, key=list(METHODS).index)
        if failed:
            lines.append(f"- Failed (a run off by more than {100 * FAILED:g}%), left out too: "
                         + "; ".join(failed) + ".")
        chosen = [{"method": p[0], "resolution": p[1], "cost": p[3], "error": p[4], "bar": p[6], "point": p}
                  for p in pts]
        for lvl in (0.01, 0.0025):
            c = cheapest(chosen, lvl, left_out=stops)
            if c:
                p = c["point"]
                lines.append(f"- Cheapest to {100 * lvl:g}%: {p[0]} at resolution {p[1]} "
                             f"({100 * p[4]:+.2f}%, {p[3] / 1e6:.2f} M force evaluations x particles): "
                             + case_lines(p[0], p[1], scene))
            else:
                lines.append(f"- {100 * lvl:g}% reached by no method under the rule above "
                             f"({len({p[1] for p in pts})} resolutions run).")
        lines.append("")
    DOC.write_text("\n".join(lines) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main(__doc__, {n: (v[0],) for n, v in CAMPAIGN.items()}, KEPT, one, write_report)
