"""Validation campaign for Rayleigh-Benard convection (flow 'benard'): onset from the growth rates
of cases/benard2d_periodic.toml against mpsph.validation.linear_stability and of cases/benard_cube.toml
against the published onset in a cube, the Nusselt number of steady 2D rolls against Clever & Busse
(1974) at three resolutions, and the paper's boxes (benard2d, benard3d) with pictures.

    .venv/bin/python jobs/validate_benard.py                   # run what is missing, 2 at a time
    .venv/bin/python jobs/validate_benard.py --only onset      # a group (onset, cube-onset, clever-busse,
                                                               # boxes) or a run
    .venv/bin/python jobs/validate_benard.py --report-only     # rebuild the report from the kept summaries

Each run is `mpsph run cases/<case>.toml` with its settings on the command line, one numba thread
each (`--threads`); its output lands in runs/validation/benard/, its summary.json is kept
(committed) in docs/validation/data/benard/ with, for the boxes, the final state's T, v and
positions on the pictures' planes (`<run>_planes.npz`), and the report is written from what is
kept to docs/validation/benard.md (+ benard_onset.png, benard_<run>.png).
"""
import functools
import glob
import json
import math
import time
from pathlib import Path

import h5py
import numpy as np
from campaigns import (
    continued,
    failed_runs,
    fmt,
    main,
    pct,
    provenance,
    run_case,
    run_state,
    window_mean,
    with_se,
)

from mpsph.core.particles import FLUID
from mpsph.io import summary as summary_io

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs" / "validation" / "benard"
KEPT = ROOT / "docs" / "validation" / "data" / "benard"
DOC = ROOT / "docs" / "validation" / "benard.md"

ONSET_RA = (1500.0, 1650.0, 1700.0, 1750.0, 1800.0, 2000.0)
ONSET_WINDOW = (20.0, 60.0)     # free-fall times: past the seed's adjustment to the mode, still linear
ONSET_RESOLUTIONS = (20, 30, 45)   # the summation variants' convergence study (ratio 1.5)
CB_RESOLUTIONS = (20, 30, 45)     # a constant refinement ratio, 1.5
CB_RA = (2000.0, 3000.0, 5000.0, 10000.0, 20000.0)
# the cube heated from below: a bracket of its onset (3389) at three resolutions, and the growth rates
# above onset that the onset is extrapolated from, at four
CUBE_ONSET_RA = (3000.0, 3800.0)
CUBE_ONSET_RESOLUTIONS = (10, 15, 20)
CUBE_GROWTH_RA = (3600.0, 3800.0, 4000.0, 4200.0)
CUBE_GROWTH_RESOLUTIONS = (10, 15, 20, 25)
# Ra -> the end of its runs where not t = 60: at 3600 the rate hangs on the fit's start by t = 60
CUBE_GROWTH_END = {3600.0: 120.0}
# the 2D square heated from below (onset 2585.02) at the cube's ratios to its onset
SQUARE_RA = (2900.0, 3050.0, 3200.0)
SQUARE_RESOLUTIONS = (15, 20, 25, 30, 45)
CUBE_SLIP_RA = (2900.0, 3050.0)
CUBE_SLIP_RESOLUTIONS = (15, 20)
CUBE_GROWTH_SPAN = 30.0     # Landau's fit over a run's last 30 free-fall times (t = 30-60): the seed's
CUBE_GROWTH_EARLY = 40.0    # decaying modes have died down; and over the last 40, to see what the start moves
CUBE_START_TOL = 0.10       # the most a usable rate may move between the two fits
# the cube's linear onset and rates by finite differences (mpsph.validation.box_stability) on three grids,
# for a convergence study of each: the LU factor takes seconds at 12 and minutes at 24
CUBE_LINEAR_GRIDS = (12, 16, 24)
CUBE = (1.0, 1.0, 1.0)

# benard2d as the unit square with the cube's kernel; the cube's z faces free-slip
SQUARE = ("geometry.size=[1.0,1.0]", "numerics.kernel=wendland")
SYMMETRY_SIDES = ("geometry.size=[1.0,1.0]", 'boundary.x_lo={type="symmetry"}',
                  'boundary.x_hi={type="symmetry"}')
SYMMETRY_RESOLUTIONS = (10, 20, 30)
SYMMETRY_SHAKES = (1e-6, 2e-6, 3e-6)
SYMMETRY_END = 40.0         # the kept runs with fixed dummies went to t = 40, the rate fitted from t = 20
SLIP_ENDS = ("boundary.z_lo.type=symmetry", "boundary.z_hi.type=symmetry")
PERIODIC_ENDS = ("boundary.z_lo.type=periodic", "boundary.z_hi.type=periodic")


def seeded(ra, r, mode, *extra, end=ONSET_WINDOW[1]):
    """The settings of a run of the seeded roll (`mode`: initial.T_mode) at amplitude 0.03 to `end` (the
    onset window's end), with `extra` settings first."""
    return [*extra, f"physics.Ra={ra}", f"geometry.resolution={r}", f"run.end_time={end}",
            "run.steady_tol=0", "run.check_every=50", f"initial.T_mode={mode}", "initial.T_perturb=0.03"]


BOX_RA = (1e4, 5e4)
BOX_CHAIN = (12, 16, 20)
BOX_END = {12: 100.0, 16: 60.0, 20: 40.0}   # free-fall times of each link


def linear_name(ra, n):
    return f"cubelin_{'onset' if ra is None else f'ra{ra:.0f}'}_n{n}"


# the cube's linear onset (Ra None) and rates on each grid: name -> (Ra, n)
CUBE_LINEAR = {linear_name(ra, n): (ra, n) for ra in (None, *CUBE_GROWTH_RA) for n in CUBE_LINEAR_GRIDS}


def box_name(ra, r):
    return f"box3d_ra{ra:.0e}_r{r}".replace("+0", "")


# name -> (group, case, settings)
CAMPAIGN = {
    # the box's mode k = pi seeded at 0.01, to t = 60: the kinetic energy's rate against sigma(Ra, pi),
    # with the continuity density: by summation the kinetic energy near onset falls by a third
    # between t = 32 and 41 at Ra 1800 (resolution 20) where the continuity one's grows throughout
    **{
        f"on_ra{ra:.0f}_r{r}": (
            "onset",
            "benard2d_periodic",
            [
                f"physics.Ra={ra}",
                f"geometry.resolution={r}",
                f"run.end_time={ONSET_WINDOW[1]}",
                "run.steady_tol=0",
                "run.check_every=50",
                "numerics.density=continuity",
            ],
        )
        for ra in ONSET_RA
        for r in (20, 30)
    },
    # the same by summation, on both sides of onset
    **{
        f"onsum_ra{ra:.0f}_r{r}": (
            "onset-summation",
            "benard2d_periodic",
            [
                f"physics.Ra={ra}",
                f"geometry.resolution={r}",
                f"run.end_time={ONSET_WINDOW[1]}",
                "run.steady_tol=0",
                "run.check_every=50",
            ],
        )
        for ra in ONSET_RA
        for r in ONSET_RESOLUTIONS
    },
    # by summation from a lattice shaken by 0.1 dx: the regular lattice's rearrangement near t = 32-41
    # (the kinetic energy falls by a third at Ra 1800) is then much weaker
    **{
        f"onshake_ra{ra:.0f}_r{r}": (
            "onset-shaken",
            "benard2d_periodic",
            [
                f"physics.Ra={ra}",
                f"geometry.resolution={r}",
                f"run.end_time={ONSET_WINDOW[1]}",
                "run.steady_tol=0",
                "run.check_every=50",
                "initial.perturb=0.1",
            ],
        )
        for ra in ONSET_RA
        for r in ONSET_RESOLUTIONS
    },
    # both again with Wendland C2, whose particles do not pair where the quintic's stop the rolls
    # (Ra 1e4 and 2e4 at resolution 20)
    **{
        f"{prefix}_ra{ra:.0f}_r{r}": (
            group,
            "benard2d_periodic",
            [f"physics.Ra={ra}", f"geometry.resolution={r}", f"run.end_time={ONSET_WINDOW[1]}",
             "run.steady_tol=0", "run.check_every=50", "numerics.kernel=wendland", *extra],
        )
        for prefix, group, extra in (("onw", "onset-wendland", ()),
                                     ("onwshake", "onset-wendland-shaken", ("initial.perturb=0.1",)))
        for ra in ONSET_RA
        for r in ONSET_RESOLUTIONS
    },
    # steady rolls, to the steady-state stop (the window means of Nu - 1 within 1e-4) or t = 200
    **{
        f"cb_ra{ra:.0f}_r{r}": (
            "clever-busse",
            "benard2d_periodic",
            [f"physics.Ra={ra}", f"geometry.resolution={r}"],
        )
        for ra in CB_RA
        for r in CB_RESOLUTIONS
    },
    # the same with Wendland C2
    **{
        f"cbw_ra{ra:.0f}_r{r}": (
            "clever-busse-wendland",
            "benard2d_periodic",
            [f"physics.Ra={ra}", f"geometry.resolution={r}", "numerics.kernel=wendland"],
        )
        for ra in CB_RA
        for r in CB_RESOLUTIONS
    },
    # the same with the continuity density, which drifts (kept from revision c0eb269, whose case it was)
    **{
        f"cbcont_ra{ra:.0f}_r20": (
            "continuity",
            "benard2d_periodic",
            [f"physics.Ra={ra}", "geometry.resolution=20", "numerics.density=continuity"],
        )
        for ra in CB_RA
    },
    # the cube heated from below, its single roll (axis along z) seeded, to t = 60, by the case file's
    # method: from the random perturbation the conduction state settles by t = 20 on a steady kinetic
    # energy (cubefloor_*, below), which a decaying mode cannot be told from; seeded at 0.01 the roll's
    # kinetic energy is no larger, so it is seeded at 0.03: linear by t = 60 at the bracket's rates, nearing
    # its saturation by then at the growth runs' higher Ra (whence Landau's fit)
    **{
        f"cubeon_ra{ra:.0f}_r{r}": ("cube-onset", "benard_cube",
                                    seeded(ra, r, "[1,0]", end=CUBE_GROWTH_END.get(ra, ONSET_WINDOW[1])))
        for ra, r in sorted({(ra, r) for ra in CUBE_ONSET_RA for r in CUBE_ONSET_RESOLUTIONS}
                            | {(ra, r) for ra in CUBE_GROWTH_RA for r in CUBE_GROWTH_RESOLUTIONS},
                            key=lambda q: (q[1], q[0]))
    },
    # the cube's linear onset and rates, which are no mpsph runs (one() computes them)
    **{name: ("cube-linear", None, []) for name in CUBE_LINEAR},
    # the square heated from below by the cube's method, its single roll seeded as the cube's
    **{
        f"sqon_ra{ra:.0f}_r{r}": ("square-onset", "benard2d", seeded(ra, r, "[1]", *SQUARE))
        for r in SQUARE_RESOLUTIONS
        for ra in SQUARE_RA
    },
    # the cube with free-slip adiabatic end walls (z): the square's roll is then an exact mode of it, whose
    # linear rate the box's solver gives, so its rate is the 3D scheme's error with those faces
    **{
        f"cubeslip_ra{ra:.0f}_r{r}": ("cube-slip", "benard_cube", seeded(ra, r, "[1,0]", *SLIP_ENDS))
        for r in CUBE_SLIP_RESOLUTIONS
        for ra in CUBE_SLIP_RA
    },
    # the same roll in the cube with periodic z faces: no mirror particles
    "cubeper_ra2900_r20": ("cube-periodic", "benard_cube",
                           seeded(2900.0, 20, "[1,0]", *PERIODIC_ENDS)),
    # both at Ra 2900 and resolution 20 without the transport velocity (the background pressure in the
    # momentum equation instead): how much of either rate the particles' transport makes
    "sqoff_ra2900_r20": ("transport-off", "benard2d",
                         seeded(2900.0, 20, "[1]", *SQUARE, "numerics.transport=false")),
    # (kept: cubeslipdummyoff_ra2900_r20, the same cube with the fixed dummies of revision 3238d6f)
    # the 2D layer's roll cos(pi x) in a box of width 1 with symmetry sides, and the periodic box of width
    # 2 that holds it twice: the reflections through the faces make the first half the second
    # (kept beside them: symdummy_*, the same cut box with the fixed dummies that stood behind
    # symmetry faces before, made by revision b795055)
    **{
        f"sym{part}_ra2000_r{r}": ("symmetry", case, [*seeded(2000.0, r, "[1]", "numerics.kernel=wendland",
                                                             *extra), f"run.end_time={SYMMETRY_END}"])
        for part, case, extra in (("whole", "benard2d_periodic", ()), ("cut", "benard2d", SYMMETRY_SIDES))
        for r in SYMMETRY_RESOLUTIONS
    },
    # both at resolution 20 from lattices shaken by a millionth of dx or two or three: how far apart
    # particle arrangements that differ by that little carry the rate
    **{
        f"symnoise{part}_ra2000_r20_p{a:g}": ("symmetry", case, [
            *seeded(2000.0, 20, "[1]", "numerics.kernel=wendland", *extra), f"run.end_time={SYMMETRY_END}",
            f"initial.perturb={a:g}"])
        for part, case, extra in (("whole", "benard2d_periodic", ()), ("cut", "benard2d", SYMMETRY_SIDES))
        for a in SYMMETRY_SHAKES
    },
    # the conduction state's floor: the case file's random perturbation below onset
    **{
        f"cubefloor_ra3000_r{r}": (
            "cube-onset",
            "benard_cube",
            ["physics.Ra=3000", f"geometry.resolution={r}", f"run.end_time={ONSET_WINDOW[1]}",
             "run.steady_tol=0", "run.check_every=50"],
        )
        for r in CUBE_ONSET_RESOLUTIONS[:2]
    },
    # the paper's boxes
    "box2d_ra1e4": ("boxes", "benard2d", ["physics.Ra=1e4"]),
    "box2d_ra1e5": ("boxes", "benard2d", ["physics.Ra=1e5", "geometry.resolution=30", "run.end_time=100.0"]),
    # the 1 x 5 x 1 box up in resolution: each link after the first continues from the coarser link's
    # newest checkpoint, so that the planform the coarsest one chose carries up; Wendland C2, whose
    # particles do not pair in the rolls where the quintic's do (docs/validation/stability.md)
    **{
        box_name(ra, r): ("box-chain", "benard3d",
                          [f"physics.Ra={ra:g}", f"geometry.resolution={r}", f"run.end_time={BOX_END[r]}",
                           "numerics.kernel=wendland", "checkpoint.wall_interval=600"])
        for ra in BOX_RA
        for r in BOX_CHAIN
    },
}
BOX_SOURCE = {box_name(ra, b): box_name(ra, a) for ra in BOX_RA for a, b in zip(BOX_CHAIN, BOX_CHAIN[1:])}


def one(name, threads=1):
    group, case, sets = CAMPAIGN[name]
    if group == "cube-linear":
        return keep_linear(name)
    if name in BOX_SOURCE:      # the temperature comes from the coarser link: no seed on it
        sets = continued(RUNS, name, BOX_SOURCE[name], [*sets, "initial.T_perturb=0"])
    code = run_case(RUNS, KEPT, name, case, sets, threads, log_every=5000)
    if code == 0 and group in ("boxes", "box-chain"):
        keep_planes(name, RUNS / name)
    return code


def keep_linear(name):
    """The cube's linear onset or growth rate (Pr 0.71) on one grid, kept as a summary of its own with
    the version and revision that computed it."""
    from mpsph.core.provenance import stamp
    from mpsph.validation.box_stability import growth_rate_at, onset_at
    ra, n = CUBE_LINEAR[name]
    t0 = time.time()
    value = onset_at(CUBE, n, 3000.0) if ra is None else growth_rate_at(ra, 0.71, CUBE, n)
    wall = time.time() - t0
    KEPT.mkdir(parents=True, exist_ok=True)
    (KEPT / f"{name}.json").write_text(json.dumps(
        {"quantity": "onset" if ra is None else "growth_rate", "Ra": ra, "Pr": 0.71, "n": n, "value": value,
         "wall_time_s": wall, **stamp()}, indent=1) + "\n")
    print(f"{name}: {value:.6g} after {wall:.0f} s", flush=True)
    return 0


def cube_linear(runs, ra=None):
    """The convergence study (mpsph.validation.convergence) of the cube's kept linear onset (ra None)
    or rate at Ra over CUBE_LINEAR_GRIDS, with its values; None where a grid's value is not kept."""
    from mpsph.validation import convergence
    got = [runs.get(linear_name(ra, n)) for n in CUBE_LINEAR_GRIDS]
    if None in got:
        return None
    return convergence.study([1 / n for n in CUBE_LINEAR_GRIDS], [s["value"] for s in got])


def keep_planes(name, out):
    """The final state's fluid particles on the pictures' planes (2D: all of them; 3D: within dx/2
    of z = 1/2 and of y = 1/2), read from the run's last checkpoint with h5py."""
    path = sorted(glob.glob(str(out / "checkpoints" / "*.h5")))[-1]
    with h5py.File(path, "r") as f:
        g = f["particles"]
        fluid = g["kind"][:] == FLUID
        x, v, T = g["x"][:][fluid], g["v"][:][fluid], g["T"][:][fluid]
        dx = 1.0 / json.loads(f.attrs["case_json"])["geometry"]["resolution"]
    planes = {}
    if x.shape[1] == 2:
        planes["xy"] = np.column_stack([x, v, T])
    else:
        for tag, a, at in (("xy", 2, 0.5), ("xz", 1, 0.5)):
            sel = np.abs(x[:, a] - at) < 0.5 * dx + 1e-12
            planes[tag] = np.column_stack([x[sel], v[sel], T[sel]])
    np.savez_compressed(KEPT / f"{name}_planes.npz", **planes)


def load_all():
    return {p.stem: summary_io.read(p) for p in sorted(KEPT.glob("*.json"))}


def history(s, column):
    return np.array(summary_io.history(s, column))


def rate(s):
    """The kinetic energy's rate over the onset window, sigma = d ln(KE)/dt / 2."""
    from mpsph.scenes.benard import growth_rate
    return growth_rate(s["history"], start=ONSET_WINDOW[0])


def ke_dip(s):
    """The smallest kinetic energy in the onset window over its first value there, and when."""
    t, ke = history(s, "t"), history(s, "kinetic_energy")
    sel = t >= ONSET_WINDOW[0]
    k = int(np.argmin(ke[sel]))
    return float(ke[sel][k] / ke[sel][0]), float(t[sel][k])


ONSET_DENSITIES = (("on_", "continuity"), ("onsum_", "summation"), ("onshake_", "summation, shaken lattice"),
                   ("onw_", "Wendland, summation"), ("onwshake_", "Wendland, summation, shaken lattice"))
# the variants the onset is measured with by kernel, one of each kernel's the report stands on
ONSET_VARIANTS = {"quintic": ("summation", "summation, shaken lattice"),
                  "Wendland C2": ("Wendland, summation", "Wendland, summation, shaken lattice")}


def fit_residual(s):
    """The root-mean-square residual of ln KE about the straight line `rate` fits over the onset
    window: how well one exponential describes the run (the criterion that picks the lattice
    variant, which does not look at the linear rates)."""
    t, ke = history(s, "t"), history(s, "kinetic_energy")
    sel = (t >= ONSET_WINDOW[0]) & (ke > 0)
    coef = np.polyfit(t[sel], np.log(ke[sel]), 1)
    return float(np.sqrt(np.mean((np.log(ke[sel]) - np.polyval(coef, t[sel])) ** 2)))


def onset_ra(pts):
    """The onset of (Ra, sigma) points: sigma interpolated linearly to zero between the last run
    that decays and the next, as (Ra, the two bracketing Ra), or None where the runs do not
    bracket it."""
    ra, sig = np.asarray(sorted(pts)).T
    below = np.flatnonzero(sig < 0)
    if len(below) == 0 or below[-1] + 1 >= len(ra):
        return None
    k = int(below[-1]) + 1
    return float(ra[k - 1] - sig[k - 1] * (ra[k] - ra[k - 1]) / (sig[k] - sig[k - 1])), (ra[k - 1], ra[k])


def onset_section(runs):
    from mpsph.validation import convergence
    from mpsph.validation import linear_stability as ls
    ra_box, k_box = ls.onset_rayleigh(2.0)
    rows = [(label, s) for prefix, label in ONSET_DENSITIES for n, s in runs.items() if n.startswith(prefix)]
    out = ["## Onset", "",
           "cases/benard2d_periodic.toml (width 2, periodic; it admits k = π, whose onset is Ra "
           f"{ra_box:.2f}, within {100 * (ra_box / 1707.762 - 1):.4f}% of the infinite layer's 1707.76), the "
           f"mode k = π seeded at 0.01 and run to t = {ONSET_WINDOW[1]:g}, with the density from the "
           "continuity equation and by summation (the case's), the summation on the case's even lattice and "
           "on one shaken by 0.1 dx (`initial.perturb = 0.1`); σ is the rate of the kinetic energy's "
           f"amplitude, d ln(KE)/dt / 2, fitted over t = {ONSET_WINDOW[0]:g}–{ONSET_WINDOW[1]:g}, beside the "
           "linear solver's σ(Ra, π, 0.71) (mpsph.validation.linear_stability, free-fall units); the fit "
           "residual is the RMS of ln KE about that fit. The continuity rows are kept from revisions before "
           "mpsph refused the continuity density with the transport velocity in a Bénard run (its particles "
           "cross a plate late in the run, docs/validation/pareto.md): they cannot be run again as they "
           "were.", ""]
    if not rows:
        return out + ["Not run yet: `jobs/validate_benard.py --only onset-summation onset-shaken "
                      "onset-wendland onset-wendland-shaken`.", ""]
    out += ["| Ra | density | resolution | σ, mpsph | σ, linear | difference | fit residual | KE's "
            "smallest / first in the window, at t | mean density at the end | wall s | made by |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    by_res, resid = {}, {}
    for label, s in sorted(rows, key=lambda q: (q[0], round(1 / q[1]["dx"]), q[1]["Ra"])):
        r, lin = rate(s), ls.growth_rate(s["Ra"], math.pi, s["Pr"])
        dip, t_dip = ke_dip(s)
        res = round(1 / s["dx"])
        by_res.setdefault((label, res), []).append((s["Ra"], r))
        fit = fit_residual(s)
        resid.setdefault((label, res), []).append(fit)
        rho = f"{history(s, 'rho_mean')[-1]:.5f}" if "rho_mean" in s["history_columns"] else ""
        out.append(f"| {s['Ra']:.0f} | {label} | {res} | {r:+.5f} | {lin:+.5f} | {r - lin:+.5f} | "
                   f"{fit:.2e} | {dip:.3g} at {t_dip:.1f} | {rho} | {s['wall_time_s']:.0f} | "
                   f"{provenance(s)} |")
    out += ["", "Onset by variant and resolution (σ interpolated to zero between the last run that decays "
            "and the next), with each variant's largest fit residual over its runs:", "",
            "| density | resolution | onset Ra | bracket | against the linear | largest fit residual |",
            "|---|---|---|---|---|---|"]
    onsets = {}
    for (label, res), pts in sorted(by_res.items()):
        got = onset_ra(pts)
        worst = max(resid[label, res])
        if got is None:
            out.append(f"| {label} | {res} | the runs do not bracket onset | | | {worst:.2e} |")
            continue
        onsets[label, res] = got[0]
        out.append(f"| {label} | {res} | {got[0]:.1f} | {got[1][0]:.0f}–{got[1][1]:.0f} | "
                   f"{pct(got[0], ra_box)} | {worst:.2e} |")
    out += ["", "The variant the onset verdict stands on is chosen before the comparison, by a criterion "
            "that does not look at the linear rates: the smaller largest fit residual at the finest "
            f"resolution ({ONSET_RESOLUTIONS[-1]}), the variant whose runs one exponential describes best, "
            "for each kernel:", ""]
    top = ONSET_RESOLUTIONS[-1]
    for kernel, variants in ONSET_VARIANTS.items():
        finest = {v: max(resid[v, top]) for v in variants if (v, top) in resid}
        if len(finest) == len(variants):
            chosen = min(finest, key=finest.get)
            out.append(f"- {kernel}: {chosen} (largest fit residual at resolution {top}: "
                       + ", ".join(f"{v} {r:.2e}" for v, r in finest.items()) + ").")
        else:
            out.append(f"- {kernel}: not chosen yet: the resolution-{top} runs of its variants are not all "
                       "kept.")
    out += ["", "| density | convergence | p | onset Ra, extrapolated ± U | against the linear | agrees |",
            "|---|---|---|---|---|---|"]
    for v in (v for variants in ONSET_VARIANTS.values() for v in variants):
        vals = [onsets.get((v, r)) for r in ONSET_RESOLUTIONS]
        if any(x is None for x in vals):
            have = ", ".join(str(r) for r, x in zip(ONSET_RESOLUTIONS, vals) if x is not None) or "none"
            out.append(f"| {v} | not bracketed at all three resolutions (at: {have}) | | | | |")
            continue
        st = convergence.study([1 / r for r in ONSET_RESOLUTIONS], vals)
        kind, order, shown, verdict = convergence.cells(st, ra_box, digits=5)
        out.append(f"| {v} | {kind} | {order} | {shown} | {pct(st['extrapolated'], ra_box)} | {verdict} |")
    plot_onset(by_res, ls)
    return out + ["", "![growth rates against Ra](benard_onset.png)", ""] + onset_density_section(runs)


def _ke_at(s, t0):
    t, ke = history(s, "t"), history(s, "kinetic_energy")
    return float(ke[int(np.argmin(np.abs(t - t0)))])


def cube_onset_section(runs):
    """The cube heated from below: sigma at the bracket's Rayleigh numbers per resolution, the onset
    interpolated between them, and its convergence study against the published value."""
    from mpsph.scenes.benard import growth_rate
    from mpsph.validation import convergence
    from mpsph.validation.reference import CUBE_BELOW_ONSET, CUBE_BELOW_ONSET_SOURCE
    out = ["## Onset in a cube heated from below", "",
           "cases/benard_cube.toml (unit cube, conducting bottom and top, adiabatic no-slip sides, Pr 0.71; "
           "Wendland C2 with the density by summation), its single roll seeded at 0.03 (`initial.T_mode = "
           "[1, 0]`: cos(πx) sin(πy)) and run to t = "
           f"{ONSET_WINDOW[1]:g} at Ra " + ", ".join(f"{ra:.0f}" for ra in CUBE_ONSET_RA)
           + " and resolutions " + ", ".join(str(r) for r in CUBE_ONSET_RESOLUTIONS)
           + f"; σ fitted over t = {ONSET_WINDOW[0]:g}–{ONSET_WINDOW[1]:g} as above, the onset interpolated "
           f"to σ = 0 between the bracket's runs. Reference: Ra_c = {CUBE_BELOW_ONSET:.0f}, a single roll "
           f"({CUBE_BELOW_ONSET_SOURCE}). Regenerate: `.venv/bin/python jobs/validate_benard.py --only "
           "cube-onset`.", ""]
    floors = sorted((round(1 / s["dx"]), s) for n, s in runs.items() if n.startswith("cubefloor_"))
    if floors:
        out += ["From the case file's random perturbation alone, at Ra 3000, the conduction state settles on "
                "a steady kinetic energy, which a decaying mode cannot be told from: "
                + "; ".join(f"at resolution {r}, {history(s, 'kinetic_energy')[-1]:.2g} at t = 60 "
                            f"({_ke_at(s, ONSET_WINDOW[0]):.2g} at t = {ONSET_WINDOW[0]:g})"
                            for r, s in floors)
                + ". Seeded at 0.01 the roll's kinetic energy is of the same order, so the bracket's runs "
                "seed it at 0.03.", ""]
    rows = sorted(((round(1 / s["dx"]), s["Ra"], s) for n, s in runs.items() if n.startswith("cubeon_")
                   and s["Ra"] in CUBE_ONSET_RA and round(1 / s["dx"]) in CUBE_ONSET_RESOLUTIONS),
                  key=lambda q: q[:2])
    if not rows:
        return out + ["Not run yet.", ""]
    half = 0.5 * (ONSET_WINDOW[0] + ONSET_WINDOW[1])
    out += [f"| resolution | Ra | σ | fit residual | σ over t = {half:g}–{ONSET_WINDOW[1]:g} | KE at t = "
            f"{ONSET_WINDOW[1]:g} | rolls | wall s | made by |", "|---|---|---|---|---|---|---|---|---|"]
    by_res = {}
    for res, ra, s in rows:
        r = rate(s)
        by_res.setdefault(res, []).append((ra, r))
        late = growth_rate(s["history"], start=half)
        out.append(f"| {res} | {ra:.0f} | {r:+.5f} | {fit_residual(s):.2e} | {late:+.5f} | "
                   f"{history(s, 'kinetic_energy')[-1]:.2g} | {s.get('rolls', '')} | "
                   f"{s['wall_time_s']:.0f} | {provenance(s)} |")
    out += ["", "| resolution | onset Ra | against the reference |", "|---|---|---|"]
    onsets = []
    for res in CUBE_ONSET_RESOLUTIONS:
        pts = by_res.get(res, [])
        got = onset_ra(pts) if len(pts) == len(CUBE_ONSET_RA) else None
        onsets.append(None if got is None else got[0])
        out.append(f"| {res} | " + ("the runs do not bracket onset |  |" if got is None
                                     else f"{got[0]:.1f} | {pct(got[0], CUBE_BELOW_ONSET)} |"))
    if any(x is None for x in onsets):
        return out + ["", "No convergence study: not bracketed at all three resolutions.", ""]
    out += ["", "Below onset a decay that slows through the window (σ over its second half nearer zero than "
            "over the whole) is a decaying mode running into the floor above, which biases the bracket's "
            "lower σ, and so the onset, low."]
    st = convergence.study([1 / r for r in CUBE_ONSET_RESOLUTIONS], onsets)
    kind, order, shown, verdict = convergence.cells(st, CUBE_BELOW_ONSET, digits=5)
    against = pct(st["extrapolated"], CUBE_BELOW_ONSET) if st["extrapolated"] is not None else ""
    return out + ["", "| convergence | p | onset Ra, extrapolated ± U | against the reference | agrees |",
                  "|---|---|---|---|---|", f"| {kind} | {order} | {shown} | {against} | {verdict} |", ""]


def quadratic_onset(pts):
    """The Rayleigh number where the parabola through three (Ra, sigma) points crosses sigma = 0
    nearest them (below the lowest where sigma > 0 at all three), or None where it has no real root."""
    ra, sig = np.asarray(sorted(pts)).T
    roots = np.roots(np.polyfit(ra, sig, 2))
    real = roots[np.abs(roots.imag) < 1e-9].real
    if len(real) == 0:
        return None
    return float(real[np.argmin(np.abs(real - ra[0]))])


def onset_fit_error(pts, errs):
    """The standard error of `quadratic_onset` from the three rates' standard errors, by finite
    differences (the rates' errors taken as independent)."""
    base = quadratic_onset(pts)
    total = 0.0
    for k, e in enumerate(errs):
        moved = [(ra, sg + (e if j == k else 0.0)) for j, (ra, sg) in enumerate(pts)]
        total += (quadratic_onset(moved) - base) ** 2
    return math.sqrt(total)


@functools.lru_cache(maxsize=None)
def square_rate(ra):
    """The unit square's linear growth rate at Ra, Pr 0.71 (an eigensolve of seconds), once per Ra."""
    from mpsph.validation.box_stability import box_growth_rate
    return box_growth_rate(ra, 0.71)


def landau_fits(s):
    """Landau's fit of a run's kinetic energy over its last CUBE_GROWTH_SPAN free-fall times, and over
    its last CUBE_GROWTH_EARLY (landau_growth_rate's tuples, or None)."""
    from mpsph.scenes.benard import landau_growth_rate
    end = s["t_end"]
    return tuple(landau_growth_rate(s["history"], start=end - span) for span in (CUBE_GROWTH_SPAN,
                                                                                CUBE_GROWTH_EARLY))


GROWTH_INTRO = (
    "σ is fitted over a run's last {span:g} free-fall times (t = {start:g}–{end:g}) to Landau's "
    "amplitude equation, dKE/dt = 2σ KE − 2g KE²/KE(t0) (`mpsph.scenes.benard.landau_growth_rate`), whose "
    "cubic term takes up the slowing as the roll nears its saturated energy. The decaying modes the seed "
    "also excites add to the energy early on, so σ grows with the fit's start; σ over the last {early:g} "
    "is shown beside it, and a rate that moves by more than {tol:g}% between the two starts is not used "
    "(the roll's energy has not yet risen clear of those modes within the run). Per resolution the onset "
    "is where the parabola through the three lowest usable rates crosses σ = 0, its ± the rates' standard "
    "errors carried through; the same parabola through the rates over the last {early:g} shows what the "
    "fit's start moves it by. The parabola's own error is measured where the rates are known: the zero of "
    "the parabola through the box's linear rates at the same Ra, against the box's linear onset.")


def own_error(ras, lin, linear):
    """The parabola's own error through the linear rates `lin` at `ras`, against the linear onset (a
    blank cell where the box has no linear rates)."""
    if not linear:
        return ""
    got = quadratic_onset([(ra, lin[ra]) for ra in ras])
    return "" if got is None else f"{100 * (got / linear[1] - 1.0):+.2f}%"


def growth_intro():
    return GROWTH_INTRO.format(span=CUBE_GROWTH_SPAN, start=ONSET_WINDOW[1] - CUBE_GROWTH_SPAN,
                               end=ONSET_WINDOW[1], early=CUBE_GROWTH_EARLY, tol=100 * CUBE_START_TOL)


def growth_onset_lines(runs, prefix, ras, resolutions, reference, linear=None):
    """The onset extrapolated from the growth rates above it, of the runs named `prefix`...: Landau's
    sigma of each run (beside the linear rate where `linear`, (the rate as a function of Ra, the linear
    onset), is given, and the parabola's own error through those rates), the parabola through the three
    lowest rates per resolution that do not hang on the fit's start, and the convergence study of its
    zero over the three finest, against `reference`."""
    from mpsph.validation import convergence
    rows = sorted(((round(1 / s["dx"]), s["Ra"], s) for n, s in runs.items()
                   if n.startswith(prefix) and s["Ra"] in ras), key=lambda q: q[:2])
    if not rows:
        return ["Not run yet.", ""]
    lin = {ra: linear[0](ra) for ra in ras} if linear else {}
    extra = " σ, linear | difference |" if linear else ""
    out = [f"| resolution | Ra | σ, last {CUBE_GROWTH_SPAN:g} | ± | g | fit residual | "
           f"σ, last {CUBE_GROWTH_EARLY:g} | used |{extra} KE at the end | wall s | made by |",
           "|" + "---|" * (11 + 2 * bool(linear))]
    by_res = {}
    for res, ra, s in rows:
        fit, early = landau_fits(s)
        tail = f"{history(s, 'kinetic_energy')[-1]:.2g} | {s['wall_time_s']:.0f} | {provenance(s)} |"
        if linear:
            tail = f"{lin[ra]:+.5f} | {'' if fit is None else f'{fit[0] - lin[ra]:+.5f}'} | " + tail
        if fit is None or early is None:
            out.append(f"| {res} | {ra:.0f} | no fit |  |  |  |  | no | " + tail)
            continue
        moved = abs(fit[0] - early[0]) / abs(fit[0])
        used = moved <= CUBE_START_TOL
        if used:
            by_res.setdefault(res, []).append((ra, fit[0], fit[1], early[0], fit[2]))
        out.append(f"| {res} | {ra:.0f} | {fit[0]:+.5f} | {fit[1]:.1e} | {fit[2]:+.4f} | {fit[3]:.1e} | "
                   f"{early[0]:+.5f} | {'yes' if used else f'no ({100 * moved:.0f}%)'} | " + tail)
    two = sorted(by_res)[-2:]
    if linear and two:
        # the least saturated rate that the two finest resolutions both use
        low = min(set.intersection(*({p[0] for p in by_res[r]} for r in two)), default=None)
        got = [(r, p[1] - lin[low]) for r in two for p in by_res[r] if p[0] == low]
        if got:
            said = ", ".join(f"{d:+.5f} ({100 * d / lin[low]:+.1f}%) at resolution {r}" for r, d in got)
            out += ["", f"Against the linear rates at Ra {low:.0f}, the least saturated: {said}."]
        finest = two[-1]
        steps = ", ".join(f"{100 * (p[1] / lin[p[0]] - 1):+.1f}% at Ra {p[0]:.0f} (g {p[4]:.4f})"
                          for p in by_res[finest])
        out += ["", f"At resolution {finest} the used rates against the linear ones, with Landau's "
                f"coefficient g (the roll's saturation): {steps}."]
    out += ["", "| resolution | rates at Ra | onset Ra | ± (the rates' errors) | from the rates over the "
            f"last {CUBE_GROWTH_EARLY:g} | against the reference | the parabola's own error |",
            "|---|---|---|---|---|---|---|"]
    onsets = {}
    for res in resolutions:
        pts = by_res.get(res, [])[:3]
        got = quadratic_onset([p[:2] for p in pts]) if len(pts) == 3 else None
        if got is None:
            why = "the parabola has no zero" if len(pts) == 3 else "fewer than three usable rates"
            out.append(f"| {res} | {', '.join(f'{p[0]:.0f}' for p in pts)} | {why} |  |  |  |  |")
            continue
        onsets[res] = got
        err = onset_fit_error([p[:2] for p in pts], [p[2] for p in pts])
        early = quadratic_onset([(p[0], p[3]) for p in pts])
        out.append(f"| {res} | {', '.join(f'{p[0]:.0f}' for p in pts)} | {got:.1f} | {err:.1f} | "
                   f"{'' if early is None else f'{early:.1f}'} | {pct(got, reference)} | "
                   f"{own_error([p[0] for p in pts], lin, linear)} |")
    finest = sorted(onsets)[-3:]
    if len(finest) < 3:
        return out + ["", "No convergence study: the onset at fewer than three resolutions.", ""]
    st = convergence.study([1 / r for r in finest], [onsets[r] for r in finest])
    kind, order, shown, verdict = convergence.cells(st, reference, digits=5)
    against = pct(st["extrapolated"], reference) if st["extrapolated"] is not None else ""
    got = [onsets[r] for r in finest]
    mean, half = sum(got) / 3, (max(got) - min(got)) / 2
    return out + ["", "| resolutions | convergence | p | onset Ra, extrapolated ± U | against the reference "
                  "| agrees |", "|---|---|---|---|---|---|",
                  f"| {', '.join(str(r) for r in finest)} | {kind} | {order} | {shown} | {against} | "
                  f"{verdict} |", "",
                  f"The three finest onsets lie within ±{half:.0f} ({100 * half / mean:.1f}%) of their mean, "
                  f"{mean:.0f} ({pct(mean, reference)} against the reference).", ""]


def cube_linear_lines(runs):
    """The cube's linear onset and rates (kept by the cube-linear group), each a convergence study over
    CUBE_LINEAR_GRIDS: the section's table, and (rate as a function of Ra, onset) for
    growth_onset_lines, the extrapolated values (the finest grid's where a study gives none); None in
    place of the pair where a grid's value is not kept."""
    from mpsph.validation import convergence
    from mpsph.validation.reference import CUBE_BELOW_ONSET
    studies = {ra: cube_linear(runs, ra) for ra in (None, *CUBE_GROWTH_RA)}
    head = ["The cube's own linear onset and growth rates (Pr 0.71, free-fall units) by the square's finite "
            "differences in 3D (`mpsph.validation.box_stability`, `--only cube-linear`), on grids "
            + ", ".join(map(str, CUBE_LINEAR_GRIDS)) + ", each a convergence study:", ""]
    if None in studies.values():
        return head + ["Not computed yet.", ""], None
    grids = " | ".join(f"n = {n}" for n in CUBE_LINEAR_GRIDS)
    out = head + [f"| quantity | {grids} | convergence | p | extrapolated ± U | made by |",
                  "|---|" + "---|" * (len(CUBE_LINEAR_GRIDS) + 4)]
    best = {}
    for ra, st in studies.items():
        kept = [runs[linear_name(ra, n)] for n in CUBE_LINEAR_GRIDS]
        best[ra] = st["extrapolated"] if st["extrapolated"] is not None else kept[-1]["value"]
        digits = 1 if ra is None else 5
        kind, order, shown, _ = convergence.cells(st, best[ra], digits=4 if ra is None else 3)
        out.append(f"| {'onset Ra' if ra is None else f'σ at Ra {ra:.0f}'} | "
                   + " | ".join(f"{s['value']:.{digits}f}" for s in kept)
                   + f" | {kind} | {order} | {shown} | {provenance(kept[-1])} |")
    onset = studies[None]
    band = f"{onset['extrapolated']:.0f} ± {onset['uncertainty']:.0f}" if onset["extrapolated"] else "—"
    out += ["", f"The linear onset, {band}, against the reference {CUBE_BELOW_ONSET:.0f}: "
            f"{pct(best[None], CUBE_BELOW_ONSET)}"
            + (" (the reference within the band)." if convergence.agrees(onset, CUBE_BELOW_ONSET)
               else " (the reference outside the band)."), ""]
    return out, (lambda ra: best[ra], best[None])


def cube_growth_section(runs):
    """The cube's onset extrapolated from the growth rates above it (growth_onset_lines), beside its
    linear rates."""
    from mpsph.validation.reference import CUBE_BELOW_ONSET
    longer = ", ".join(f"t = {end:g} at Ra {ra:.0f}" for ra, end in CUBE_GROWTH_END.items())
    table, linear = cube_linear_lines(runs)
    return ["### Onset from the growth rates above it", "",
            "The same seeded runs at Ra " + ", ".join(f"{ra:.0f}" for ra in CUBE_GROWTH_RA)
            + " and resolutions " + ", ".join(str(r) for r in CUBE_GROWTH_RESOLUTIONS)
            + f" (to {longer}): every rate is positive. " + growth_intro(), "", *table,
            *growth_onset_lines(runs, "cubeon_", CUBE_GROWTH_RA, CUBE_GROWTH_RESOLUTIONS, CUBE_BELOW_ONSET,
                                linear=linear)]


def symmetry_section(runs):
    """The layer's roll in a box cut by symmetry sides against the periodic box that holds it twice."""
    out = ["## Symmetry faces", "",
           "The 2D layer's roll cos(πx) (Ra 2000, Wendland C2, seeded at 0.03) in a box of width 1 with "
           "symmetry sides (`symcut_*`), and in the periodic box of width 2 that holds it twice "
           "(`symwhole_*`): the cut box is the whole one's half if its faces act as the mirror planes they "
           f"stand for. σ is the kinetic energy's rate fitted from t = {ONSET_WINDOW[0]:g} to "
           f"{SYMMETRY_END:g}. Beside them, `symdummy_*`: the cut box with the fixed dummy particles that "
           "stood behind a symmetry face before (revision b795055), each taking the kernel-weighted mean of "
           "the fluid around it (the normal velocity reversed), where the faces now reflect the particles "
           "in front of them.", "",
           "| resolution | σ, whole box | σ, cut box (reflections) | difference | σ, cut box (fixed "
           "dummies) | difference | made by |", "|---|---|---|---|---|---|---|"]
    have = False
    for r in SYMMETRY_RESOLUTIONS:
        whole, cut, dummy = (runs.get(f"sym{k}_ra2000_r{r}") for k in ("whole", "cut", "dummy"))
        if whole is None:
            continue
        have = True
        w = rate(whole)
        cells = []
        for s in (cut, dummy):
            cells += (["", ""] if s is None else
                      [f"{rate(s):+.5f}", f"{rate(s) - w:+.1e} ({100 * (rate(s) / w - 1):+.1f}%)"])
        made = ", ".join(provenance(s) for s in (whole, cut, dummy) if s is not None)
        out.append(f"| {r} | {w:+.5f} | " + " | ".join(cells) + f" | {made} |")
    if not have:
        return out[:-2] + ["Not run yet: `jobs/validate_benard.py --only symmetry`.", ""]
    out += ["", "tests/test_symmetry.py holds the cut boxes to their whole ones particle by particle "
            "(2D, and a 3D box cut across x and z) over their first few free-fall times; after that their "
            "rounding differences grow, as those of any two SPH runs whose sums differ in order, and the "
            "particles part."]
    shaken = {part: [rate(runs[n]) for a in SYMMETRY_SHAKES
                     if (n := f"symnoise{part}_ra2000_r20_p{a:g}") in runs] for part in ("whole", "cut")}
    if all(len(v) == len(SYMMETRY_SHAKES) for v in shaken.values()):
        said = "; ".join(f"the {part} box {', '.join(f'{v:+.5f}' for v in vals)} (spread "
                         f"{100 * (max(vals) - min(vals)) / np.mean(vals):.1f}% of their mean)"
                         for part, vals in shaken.items())
        gap = np.mean(shaken["cut"]) / np.mean(shaken["whole"]) - 1
        out += ["", "How much of a rate the particles' arrangement makes: at resolution 20, from the lattice "
                "shaken by " + ", ".join(f"{a:g}" for a in SYMMETRY_SHAKES) + " dx (`initial.perturb`, "
                f"`symnoise*`), σ of {said}. The cut box's mean lies {100 * gap:+.1f}% from the whole box's: "
                "a difference of the two discretisations, not of the arrangement, which shrinks with "
                "resolution in the table above. Particles cross the whole box's planes x = 0 and 1 but not "
                "a symmetry face, which each particle near it faces its own image across; what of that makes "
                "the difference is not measured here."]
    return out + [""]


def cube_slip_section(runs):
    """The cube with free-slip end walls against the square's linear rates: its roll is the square's."""
    rows = sorted(((n.startswith("cubeslipdummy_"), round(1 / s["dx"]), s["Ra"], s) for n, s in runs.items()
                   if n.startswith(("cubeslip_", "cubeslipdummy_"))), key=lambda q: q[:3])
    out = ["### The cube with free-slip or periodic end walls", "",
           "cases/benard_cube.toml with its faces z = 0, 1 free-slip and adiabatic (`boundary.z_lo.type = "
           "\"symmetry\"`, and z_hi), or periodic, the roll seeded as the cube's: the "
           "square's roll is then an exact mode of the box, so its rate is the square's linear rate, and the "
           "rate mpsph gives it is the 3D scheme's error with those faces, apart from what the cube's "
           "no-slip end walls add. σ as above (Landau, over the last "
           f"{CUBE_GROWTH_SPAN:g}). The faces reflect "
           "the particles in front of them (`cubeslip_*`); the runs `cubeslipdummy_*` were made with the "
           "fixed dummies that stood behind symmetry faces before (the section below).", ""]
    if not rows:
        return out + ["Not run yet.", ""]
    out += [f"| faces | resolution | Ra | σ | σ, last {CUBE_GROWTH_EARLY:g} | σ, linear (the square) | "
            "difference | the square's difference at this resolution | wall s | made by |", "|---" * 10 + "|"]
    for dummy, res, ra, s in rows:
        fit, early = landau_fits(s)
        lin = square_rate(ra)
        sq = runs.get(f"sqon_ra{ra:.0f}_r{res}")
        sqfit = landau_fits(sq)[0] if sq else None
        cells = ("no fit |  |  |" if fit is None else
                 f"{fit[0]:+.5f} | {'' if early is None else f'{early[0]:+.5f}'} | {lin:+.5f} | "
                 f"{fit[0] - lin:+.5f} ({100 * (fit[0] / lin - 1):+.1f}%) |")
        out.append(f"| {'fixed dummies' if dummy else 'reflections'} | {res} | {ra:.0f} | {cells} "
                   f"{'' if sqfit is None else f'{sqfit[0] - lin:+.5f}'} | {s['wall_time_s']:.0f} | "
                   f"{provenance(s)} |")
    per = runs.get("cubeper_ra2900_r20")
    if per is not None:
        fit, lin = landau_fits(per)[0], square_rate(2900.0)
        got = ("no fit" if fit is None else f"{fit[0]:+.5f}, {fit[0] - lin:+.5f} "
               f"({100 * (fit[0] / lin - 1):+.1f}%) against the linear rate")
        out += ["", "With periodic z faces instead (`boundary.z_lo.type = \"periodic\"`, and z_hi), at Ra "
                f"2900 and resolution 20: {got} (`cubeper_ra2900_r20`)."]
    off = [(n, runs[n]) for n in ("sqoff_ra2900_r20", "cubeslipdummyoff_ra2900_r20") if n in runs]
    if off:
        said = []
        for n, s in off:
            what = "the square" if n.startswith("sq") else "the cube with free-slip end walls (fixed dummies)"
            t0, t1 = ONSET_WINDOW
            said.append(f"{what} {rate(s):+.5f} by the exponential over t = {t0:g}–{t1:g}, its kinetic "
                        f"energy {_ke_at(s, t0):.2g} at t = {t0:g} and {_ke_at(s, t1):.2g} at {t1:g} (`{n}`)")
        out += ["", "Without the transport velocity (`numerics.transport = false`: the background pressure "
                "in the momentum equation), at Ra 2900 and resolution 20, against the linear rate "
                f"{square_rate(2900.0):+.5f}: " + "; ".join(said) + "."]
    return out + [""]


def square_onset_section(runs):
    """The 2D square box heated from below, the cube's side walls without its third dimension: its onset
    by the cube's method (growth_onset_lines) against the published one."""
    from mpsph.validation.box_stability import box_onset
    from mpsph.validation.reference import SQUARE_BELOW_ONSET, SQUARE_BELOW_ONSET_SOURCE
    onset = box_onset()
    return ["## Onset in a square heated from below", "",
            "cases/benard2d.toml in a unit square (`geometry.size = [1, 1]`: conducting bottom and top, "
            "adiabatic no-slip sides, Pr 0.71) by the cube's method (Wendland C2, the density by summation), "
            "its single roll seeded at 0.03 (`initial.T_mode = [1]`), at Ra "
            + ", ".join(f"{ra:.0f}" for ra in SQUARE_RA) + " (the cube's ratios to its onset) and "
            "resolutions " + ", ".join(str(r) for r in SQUARE_RESOLUTIONS)
            + f", to t = {ONSET_WINDOW[1]:g}: the cube's side walls without its third dimension, which "
            "tells whether the side walls move the cube's onset. "
            f"Reference: Ra_c = {SQUARE_BELOW_ONSET:g} ({SQUARE_BELOW_ONSET_SOURCE}). " + growth_intro(), "",
            "The linear rates are the box's own (`mpsph.validation.box_stability`: finite differences, "
            f"whose onset in the square is {onset:.2f}).", "",
            *growth_onset_lines(runs, "sqon_", SQUARE_RA, SQUARE_RESOLUTIONS, SQUARE_BELOW_ONSET,
                                linear=(square_rate, onset))]


def onset_density_section(runs):
    """What the density's drift does to the onset runs: the continuity runs' mean density against
    the summation runs' (onsum_*), at resolution 20."""
    pairs = [(runs.get(f"on_ra{ra}_r20"), runs.get(f"onsum_ra{ra}_r20")) for ra in (1500, 1800)]
    pairs = [
        (c, m)
        for c, m in pairs
        if c is not None and m is not None and "rho_mean" in c["history_columns"]
    ]
    if not pairs:
        return []
    out = ["The continuity density's drift against the summation density's, at resolution 20:", "",
           "| Ra | density | mean density at t = 20 → 60 | KE at t = 20 → its smallest (at t) → at 60 | σ "
           "over t = 20–60 | σ, linear |",
           "|---|---|---|---|---|---|"]
    from mpsph.validation import linear_stability as ls
    for c, m in pairs:
        for s, label in ((c, "continuity"), (m, "summation")):
            t, ke, rho = history(s, "t"), history(s, "kinetic_energy"), history(s, "rho_mean")
            a, k = (
                int(np.argmin(np.abs(t - ONSET_WINDOW[0]))),
                int(np.argmin(ke[t >= ONSET_WINDOW[0]])) + int(np.argmax(t >= ONSET_WINDOW[0])),
            )
            out.append(f"| {s['Ra']:.0f} | {label} | {rho[a]:.5f} → {rho[-1]:.5f} | {ke[a]:.3g} → "
                       f"{ke[k]:.3g} (t = {t[k]:.1f}) → {ke[-1]:.3g} | {rate(s):+.4f} | "
                       f"{ls.growth_rate(s['Ra'], math.pi, s['Pr']):+.4f} |")
    return out + [""]


def plot_onset(by_res, ls):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), sharey=True)
    ra = np.linspace(min(ONSET_RA), max(ONSET_RA), 60)
    for ax, kernel in zip(axes, ("quintic", "Wendland C2")):
        ax.plot(ra, [ls.growth_rate(q, math.pi, 0.71) for q in ra], "k-", lw=1,
                label="linear, k = π, rigid plates")
        for (label, res), pts in sorted(by_res.items()):
            if label.startswith("Wendland") != (kernel == "Wendland C2"):
                continue
            x, y = np.asarray(sorted(pts)).T
            mark = {"continuity": "o", "summation": "s", "Wendland, summation": "s"}.get(label, "^")
            ax.plot(x, y, mark + ("--" if res == 20 else "-"), mfc="none", lw=0.6,
                    label=f"mpsph ({label}), resolution {res}")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel("Ra")
        ax.set_title(f"{kernel}: periodic box of width 2, Pr 0.71", fontsize=9)
        ax.legend(fontsize=6, loc="lower right")
    axes[0].set_ylabel("growth rate σ (free-fall units)")
    fig.tight_layout()
    fig.savefig(DOC.with_name("benard_onset.png"), dpi=120)
    plt.close(fig)


# the quantities of the rolls' convergence studies: (summary key, label)
CB_COMPARED = (("nu_mean", "Nu (volume)"), ("nu_hot_q", "Nu hot plate (scheme)"),
               ("nu_cold_q", "Nu cold plate (scheme)"), ("nu_hot", "Nu hot plate (fit)"))


CB_METHODS = (("cb_", "The quintic kernel (the case file's)", "clever-busse"),
              ("cbw_", "Wendland C2", "clever-busse-wendland"))


def clever_busse_section(runs):
    from mpsph.validation import reference

    out = ["## Nu of steady rolls against Clever & Busse (1974)", "",
           "cases/benard2d_periodic.toml at resolutions " + ", ".join(map(str, CB_RESOLUTIONS))
           + f" (refinement ratio {CB_RESOLUTIONS[1] / CB_RESOLUTIONS[0]:g}), each to its steady-state stop "
           "(every watched quantity's window means steady: docs/model.md §1) or t = 200, with its quintic "
           "kernel and with Wendland C2. Figures are window "
           "means over the last 10 checks ± the standard error of that mean. Nu (volume) is the volume "
           "average of the vertical heat flux (vT − α∂T/∂y); a plate's Nu (scheme) is the heat its wall "
           "particles pass to the fluid through the scheme's conduction terms, summed exactly, in units of "
           "κΔT A/H; (fit) is the least-squares wall gradient of the fluid's temperature. The imbalance is "
           "the fluid's net heat gain over the hot plate's heat at the last check (zero in a steady state). "
           f"Reference: {reference.CLEVER_BUSSE_SOURCE}; this box holds k = π, "
           f"{100 * (math.pi / reference.CLEVER_BUSSE_K - 1):.1f}% above their "
           f"{reference.CLEVER_BUSSE_K}.", ""]
    for prefix, title, group in CB_METHODS:
        out += clever_busse_lines(runs, prefix, title, group)
    return out + continuity_section(runs)


def clever_busse_lines(runs, prefix, title, group):
    """One kernel's Clever-Busse runs (their names start with `prefix`) and convergence studies."""
    from mpsph.validation import convergence, reference

    rows = {(s["Ra"], round(1 / s["dx"])): (n, s) for n, s in runs.items() if n.startswith(prefix)
            and round(1 / s["dx"]) in CB_RESOLUTIONS}
    out = [f"### {title}", ""]
    failed = failed_runs(KEPT, prefix)
    if not rows and not failed:
        return out + [f"Not run yet: `jobs/validate_benard.py --only {group}`.", ""]
    out += ["| Ra | resolution | Nu (volume) | err | Nu hot plate (scheme) | err | Nu cold plate (scheme) | "
            "Nu hot plate (fit) | err | imbalance | rolls | mean density | state | t | wall s | made by |",
            "|" + "---|" * 16]
    for (ra, res), (name, s) in sorted(rows.items()):
        ref = reference.CLEVER_BUSSE.get(ra)
        v = {k: window_mean(s, k) for k, _ in CB_COMPARED}
        imb = s.get("heat_imbalance")
        out.append(f"| {ra:.0f} | {res} | {with_se(s, 'nu_mean')} | {pct(v['nu_mean'], ref)} | "
                   f"{with_se(s, 'nu_hot_q')} | {pct(v['nu_hot_q'], ref)} | {with_se(s, 'nu_cold_q')} | "
                   f"{with_se(s, 'nu_hot')} | {pct(v['nu_hot'], ref)} | "
                   f"{'—' if imb is None else f'{100 * imb:+.3f}%'} | {s['rolls']} | "
                   f"{fmt(s.get('rho_mean'))} | {run_state(s)} | {s['t_end']:.0f} | {s['wall_time_s']:.0f} | "
                   f"{provenance(s)} |")
    if failed:
        out += ["", "Runs that did not complete: "
                + "; ".join(f"`{n}` ({e})" for n, e in failed.items()) + "."]
    out += ["", f"Convergence studies ({title}):", "",
            "Per Ra and quantity, over the three resolutions: the observed order p, the "
            "Richardson-extrapolated value and its uncertainty (the fine grid's GCI band, Celik et al. 2008: "
            "`mpsph.validation.convergence`). A row agrees when the reference lies within the extrapolated "
            "value ± its uncertainty; oscillatory or divergent convergence gives no extrapolation and never "
            "agrees.", "",
            "| Ra | quantity | Clever–Busse | convergence | p | extrapolated ± U | err of extrapolated "
            "| agrees |",
            "|---|---|---|---|---|---|---|---|"]
    away = []
    for ra, ref in reference.CLEVER_BUSSE.items():
        got = [rows.get((ra, res)) for res in CB_RESOLUTIONS]
        for key, label in CB_COMPARED:
            vals = [None if g is None or not g[1].get("completed") else window_mean(g[1], key) for g in got]
            if any(v is None for v in vals):
                have = ", ".join(str(r) for r, v in zip(CB_RESOLUTIONS, vals) if v is not None) or "none"
                out.append(f"| {ra:.0f} | {label} | {ref} | not all three completed (completed: {have}) "
                           "| | | | |")
                continue
            st = convergence.study([1 / r for r in CB_RESOLUTIONS], vals)
            kind, order, shown, verdict = convergence.cells(st, ref)
            out.append(f"| {ra:.0f} | {label} | {ref} | {kind} | {order} | {shown} | "
                       f"{pct(st['extrapolated'], ref)} | {verdict} |")
            if kind == "monotone" and verdict == "no":
                away.append(f"Ra {ra:.0f} {label} {pct(st['extrapolated'], ref)}")
    if away:
        out += ["", "Converging away from the reference (monotone, the reference outside the band): "
                + "; ".join(away) + f". The box holds k = π where Clever & Busse's rolls have "
                f"k = {reference.CLEVER_BUSSE_K}; what that difference makes of Nu is not measured here."]
    return out + [""]




def continuity_section(runs):
    """The resolution-20 runs with the continuity density (the case's before the summation one)."""
    rows = [(n, s) for n, s in runs.items() if n.startswith("cbcont_")]
    failed = failed_runs(KEPT, "cbcont_")
    if not rows and not failed:
        return []
    out = ["### Why the density is by summation", "",
           "With the density from the continuity equation, the case's until this report's revision "
           "(`cbcont_*`, resolution 20, made by revision c0eb269), the long runs drift: the volume Nu falls "
           "after its peak and the plates' faster, the mean density rises (11% at Ra 3000 by t = 200, read "
           "from the final checkpoint) and fluid particles cross the plates, which stops the runs at the "
           "higher Ra.", "",
           "| run | Ra | t | volume Nu's peak after t = 20 → at the end | Nu, hot plate | Nu, cold plate |",
           "|---|---|---|---|---|---|"]
    for n, s in sorted(rows, key=lambda q: q[1]["Ra"]):
        out.append(f"| {n} | {s['Ra']:.0f} | {s['t_end']:.0f} | {drift(s)} | {s['nu_hot']:.4f} | "
                   f"{s['nu_cold']:.4f} |")
    if failed:
        out += ["", "Stopped: " + "; ".join(f"`{n}` ({e})" for n, e in failed.items()) + "."]
    return out + [""]


def drift(s):
    t, nu = history(s, "t"), history(s, "nu_mean")
    late = nu[t >= 20.0]
    return f"{late.max():.4f} → {nu[-1]:.4f}" if late.size else ""


def boxes_section(runs):
    out = ["## The paper's 2D box", "",
           "benard2d (the paper's 1 × 5 box, Fig. 1b), adiabatic no-slip sides, a random seed of 0.01; the "
           "final state's temperature with velocity arrows. Its 5 × 1 × 1 parallelepiped (Fig. 4a): the "
           "next section.", ""]
    rows = [(n, s) for n, s in runs.items() if n.startswith("box2d")]
    if not rows:
        return out + ["Not run yet: `jobs/validate_benard.py --only boxes`.", ""]
    out += ["| run | Ra | resolution | particles | t | steady | rolls | Nu (volume) | Nu (hot plate) | Nu "
            "(cold plate) | wall s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, s in rows:
        out.append(f"| {n} | {s['Ra']:.0e} | {round(1 / s['dx'])} | {s['particles']} | {s['t_end']:.1f} | "
                   f"{s['steady']} | {s['rolls']} | {s['nu_mean']:.4f} | {s['nu_hot']:.4f} | "
                   f"{s['nu_cold']:.4f} | {s['wall_time_s']:.0f} |")
    out += ["", "None is steady by the end, so the table's end values move with the flow; over the second "
            "half of each run (mean ± standard deviation of the monitor's samples):", ""]
    for n, s in rows:
        out.append(f"- {n}: " + late_nusselt(s))
    gaps = {n: late_gap(s) for n, s in rows}
    below = [g for g in gaps.values() if g < 0]
    said = [f"{-100 * max(below):.0f}–{-100 * min(below):.0f}% below the plates' mean in {len(below)} of the "
            f"{len(rows)} boxes"] if below else []
    said += [f"{100 * g:.0f}% above it in {n}" for n, g in gaps.items() if g >= 0]
    out += [
        "",
        "In a statistically steady state the volume's Nu and the plates' would be one number. Here the "
        "volume's is " + ", and ".join(said) + ".",
    ]
    failed = failed_runs(KEPT, "box2d")
    if failed:
        out += ["", "Runs that did not complete: " + "; "
                                                     "".join(f"`{n}` ({e})" for n, e in failed.items()) + "."]
    out.append("")
    for n, _ in rows:
        if plot_box(n):
            out += [f"![{n}](benard_{n}.png)", ""]
    return out


BOX_COMPARED = (("nu_mean", "volume"), ("nu_hot_q", "hot plate"), ("nu_cold_q", "cold plate"))
BOX_GAP_TARGET = 0.02    # the volume's Nu against the plates' mean over the window


def box_cost(s):
    """A link's wall time over all the jobs it took (restarts included), in seconds of one core."""
    return s.get("wall_time_total_s", s["wall_time_s"])


def box_gap(s):
    """The volume's Nu over the plates' mean (the scheme's wall heat), less 1, over the last window."""
    return window_mean(s, "nu_mean") / ((window_mean(s, "nu_hot_q") + window_mean(s, "nu_cold_q")) / 2) - 1


def planform(name, r):
    """The rolls' axis at mid-height, from the kept y = 1/2 plane: the shares of the vertical
    velocity's variance that its means over strips of width dx along z and along x explain (rolls
    whose axes lie along z vary with x alone, so the first share is near 1 and the second near 0)."""
    q = np.load(KEPT / f"{name}_planes.npz")["xz"]
    vy = q[:, 4] - q[:, 4].mean()

    def share(c):
        strip = np.floor(c * r).astype(int)
        strip -= strip.min()
        means = np.bincount(strip, vy) / np.maximum(np.bincount(strip), 1)
        return 1.0 - np.var(vy - means[strip]) / np.var(vy)

    return share(q[:, 0]), share(q[:, 2])


def box_chain_section(runs):
    out = ["## The 1 × 5 × 1 box up in resolution", "",
           "cases/benard3d.toml (the paper's Fig. 4a: 5 along x, height 1 along y, 1 along z; no-slip "
           "adiabatic sides) with Wendland C2, resolutions " + ", ".join(map(str, BOX_CHAIN)) + ": "
           f"{BOX_CHAIN[0]} from the case's random seed to its steady stop or t = {BOX_END[BOX_CHAIN[0]]:g}, "
           "each finer link continued from the coarser one's newest checkpoint (`initial.from_checkpoint`), "
           "so that the planform the coarsest link chose carries up, to its steady stop or the time "
           "given (" + ", ".join(f"{BOX_END[r]:g} at {r}" for r in BOX_CHAIN[1:]) + "). Figures are "
           "window means ± spread over the last 10 checks; the plates' Nu is the heat their particles "
           "pass to the fluid through the scheme's conduction terms. In a statistically steady state the "
           f"volume's Nu and the plates' are one number: the target is the volume within "
           f"{100 * BOX_GAP_TARGET:.0f}% of the plates' mean at the finest link run.", ""]
    for ra in BOX_RA:
        links = [(r, runs.get(box_name(ra, r))) for r in BOX_CHAIN]
        failed = failed_runs(KEPT, box_name(ra, ""))
        out += [f"Ra {ra:.0e}:".replace("e+0", "e"), "",
                "| resolution | particles | steps | t | state | rolls | Nu volume | Nu hot plate | Nu cold "
                "plate | volume − plates | imbalance | wall s, all its jobs |", "|---" * 12 + "|"]
        for r, s in links:
            if s is None:
                said = failed.get(box_name(ra, r))
                said = (f"failed ({said})" if said
                        else f"not run yet: `jobs/validate_benard.py --only {box_name(ra, r)}`")
                out.append(f"| {r} | {said} |  |  |  |  |  |  |  |  |  |  |")
                continue
            w = s["steady_window"]
            nus = " | ".join(f"{w[k]['mean']:.4f} ± {w[k]['spread']:.4f}" for k, _ in BOX_COMPARED)
            out.append(f"| {r} | {s['particles']:,} | {s['steps']:,} | {s['t_end']:.1f} | {run_state(s)} | "
                       f"{s['rolls']} | {nus} | {100 * box_gap(s):+.2f}% | "
                       f"{fmt(window_mean(s, 'heat_imbalance'))} | {box_cost(s):.0f} |")
        done = [(r, s) for r, s in links if s is not None]
        if done:
            r, s = done[-1]
            gap = box_gap(s)
            # the target holds over a statistically steady window: a link the checks find drifting
            # decides nothing, whatever its gap
            met = ("not met" if abs(gap) > BOX_GAP_TARGET else "met" if s.get("steady")
                   else "not decided: the link is not steady by the checks")
            along_x, along_z = planform(box_name(ra, r), r)
            out += ["", f"At resolution {r} the volume's Nu is {100 * gap:+.2f}% from the plates' mean "
                    f"(target ±{100 * BOX_GAP_TARGET:.0f}%: {met}); {s['rolls']} rolls on the mid-height "
                    "line; "
                    f"strips along z explain {100 * along_x:.0f}% of the mid-height vertical velocity's "
                    f"variance and strips along x {100 * along_z:.0f}% (rolls with axes along z: the "
                    "first near 100%). Its cost: "
                    f"{sum(box_cost(q) for _, q in done):,.0f} s of one core for the links run; a next "
                    f"link at resolution {r + 5}, {BOX_END[r]:g} free-fall times, about "
                    f"{box_cost(s) / s['t_end'] * BOX_END[r] * ((r + 5) / r) ** 4 / 3600:.1f} core-hours "
                    "(this link's cost per free-fall time scaled as resolution⁴: particles as its cube, "
                    "steps as the resolution)."]
            if plot_box(box_name(ra, r)):
                out += ["", f"![{box_name(ra, r)}](benard_{box_name(ra, r)}.png)"]
        out.append("")
    return out


def late(s):
    """The monitor's samples over the second half of a run: {column: its values}."""
    cols, h = s["history_columns"], np.array(s["history"])
    return dict(zip(cols, h[h[:, 0] >= h[-1, 0] / 2].T))


def late_nusselt(s):
    """The volume's and the plates' Nu over the second half of a run."""
    q = late(s)
    parts = [f"{label} {q[k].mean():.3f} ± {q[k].std():.3f}"
             for k, label in (("nu_mean", "volume"), ("nu_hot", "hot plate"), ("nu_cold", "cold plate"))]
    return ", ".join(parts) + f" (t {q['t'][0]:.0f}–{q['t'][-1]:.0f}, {len(q['t'])} samples)"


def late_gap(s):
    """The volume's Nu over the plates' mean, less 1, over the second half of a run."""
    q = late(s)
    return q["nu_mean"].mean() / ((q["nu_hot"].mean() + q["nu_cold"].mean()) / 2) - 1


def plot_box(name):
    path = KEPT / f"{name}_planes.npz"
    if not path.exists():
        return False
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    planes = np.load(path)
    spans = [np.ptp(planes[t][:, 2 if t == "xz" and planes[t].shape[1] == 7 else 1]) / np.ptp(planes[t][:, 0])
             for t in planes.files]
    fig, axes = plt.subplots(
        len(planes.files), 1, figsize=(9.0, sum(7.0 * r + 1.0 for r in spans)), squeeze=False
    )
    for ax, tag in zip(axes[:, 0], planes.files):
        q = planes[tag]
        d = (q.shape[1] - 1) // 2
        a, b = (0, 1) if tag == "xy" else (0, 2)
        x, v, T = q[:, :d], q[:, d:2 * d], q[:, -1]
        im = ax.tricontourf(x[:, a], x[:, b], T, levels=21, cmap="coolwarm")
        step = max(1, len(x) // 600)
        ax.quiver(x[::step, a], x[::step, b], v[::step, a], v[::step, b], color="k", width=0.0015)
        ax.set_aspect("equal")
        ax.set_title(f"{name}: T on the {tag} "
                     "plane" + ("" if d == 2 else (" (z = 1/2)" if tag == "xy" else " (y = 1/2)")),
                     fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(DOC.with_name(f"benard_{name}.png"), dpi=110)
    plt.close(fig)
    return True


def layer_section():
    """The large 3D run of jobs/benard_layer.py, from its kept figures."""
    path = KEPT / "layer.json"
    out = ["## A large 3D run", ""]
    if not path.exists():
        return out + ["Not run yet: `jobs/benard_layer.py`.", ""]
    q = json.loads(path.read_text())
    gb = 1024.0 ** 3
    cost_h = q["steps_to_t200"] * q["s_per_step"] / 3600
    out += [
        f"cases/benard3d_layer.toml (8 × 1 × 8, periodic sides, Ra 1e5) at resolution {q['resolution']}: "
        f"{q['particles']:,} particles ({q['fluid_particles']:,} fluid) on {q['ranks']} ranks of one "
        f"thread, {q['steps']} steps with {q['output_files']} field files and a checkpoint every "
        f"{q['steps'] // 2} steps; then steps {q['steps'] // 2}–{q['steps']} again, restarted from "
        f"{q['restarted_from']} (`{q['command']}`, revision "
        f"{(q['git_revision'] or '?')[:7]}{' with changes' if q['git_dirty'] else ''}).",
        "",
        "| measure | value |",
        "|---|---|",
        f"| wall time per step | {q['s_per_step']:.2f} s |",
        f"| wall time per particle-step (core time: {q['ranks']} times this) | "
        f"{q['us_per_particle_step']:.2f} µs |",
        "| peak resident memory per rank | "
        + ", ".join(f"{r / gb:.2f} GB" for r in q["maxrss_per_rank_bytes"])
        + f" (`mpsph check`: {q['check_estimate_per_rank_bytes'] / gb:.2f} GB) |",
        f"| memory per particle | {q['memory_per_particle_bytes']:.0f} bytes |",
        f"| I/O share of the wall time (fields {q['output_time_s']:.1f} s, checkpoints "
        f"{q['checkpoint_time_s']:.1f} s) | {100 * q['io_share']:.1f}% |",
        "| restart: final checkpoints bitwise equal | "
        f"{'yes' if q['bitwise'] else 'no: ' + ', '.join(q['fields_differing'])} "
        f"({len(q['fields_compared'])} fields) |",
        "",
        f"A steady Ra 1e5 run to t = 200 takes about {q['steps_to_t200']:,} steps (`mpsph check`, at the "
        f"acoustic dt): {cost_h:.0f} hours on these 2 cores at the rate above. The GPU path "
        "is to be measured against the same case.",
        "",
    ]
    return out


def report(runs, argv):
    lines = ["# Rayleigh–Bénard convection", "",
             f"Regenerated by `{' '.join(['.venv/bin/python jobs/validate_benard.py', *argv])}` from the "
             "summaries kept in docs/validation/data/benard/. Free-fall units: H = ΔT = 1, velocities in "
             "√(gβΔT H), times in H/√(gβΔT H); Pr = 0.71.", ""]
    lines += onset_section(runs) + cube_onset_section(runs) + cube_growth_section(runs)
    lines += square_onset_section(runs) + cube_slip_section(runs) + symmetry_section(runs)
    lines += clever_busse_section(runs) + boxes_section(runs) + box_chain_section(runs)
    lines += layer_section()
    return "\n".join(lines) + "\n"


def write_report(argv):
    DOC.write_text(report(load_all(), argv))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main(__doc__, CAMPAIGN, KEPT, one, write_report)
