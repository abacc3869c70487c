"""Validation campaign for the drop scenes: thermocapillary migration U*(t) in 2D and 3D against
the unbounded Stokes limits, the Laplace pressure and spurious currents of a drop at rest
against resolution, the sharpness term and the density ratio, and the period of an oscillating
drop against Lamb's (resolution, box, and one setting at a time).

    .venv/bin/python jobs/validate_droplet.py                  # run what is missing, 2 at a time
    .venv/bin/python jobs/validate_droplet.py --only laplace   # a group (migration2d, migration3d, laplace,
                                                               # ratios, oscillation, stokes, stokes3d,
                                                               # stress, candidates) or a run by its name
    .venv/bin/python jobs/validate_droplet.py --report-only    # rebuild the report from the kept summaries

Each run is `mpsph run cases/<case>.toml` with its settings on the command line, one numba
thread each (`--threads`); its output lands in runs/validation/droplet/, its summary.json is kept (committed)
in docs/validation/data/droplet/, and the report is written from all kept summaries to
docs/validation/droplet.md (+ droplet.png, droplet_stokes.png).
"""
import functools
import json
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from campaigns import made_before, main, run_case  # noqa: E402

from mpsph.io import summary as summary_io  # noqa: E402
from mpsph.validation import convergence  # noqa: E402
from mpsph.validation.reference import MA_2013_SOURCE, MA_2013_U_STAR  # noqa: E402

RUNS = ROOT / "runs" / "validation" / "droplet"
KEPT = ROOT / "docs" / "validation" / "data" / "droplet"
DOC = ROOT / "docs" / "validation" / "droplet.md"
SHARPNESS = 0.01     # the Theta runs: epsilon = 0.01 P0

# oscillating drop: variants of one setting, with what each is
SENSITIVITY = {
    "pass1": (["numerics.curvature_passes=1"], "curvature averaged once (the code's default)"),
    "pass2": (["numerics.curvature_passes=2"], "curvature averaged twice"),
    "h115": (["numerics.h_factor=1.15"], "h = 1.15 dx"),
    "la1e4": (["physics.Re=100.0", "physics.Ca=0.1"], "La = 1e4 (10 times the viscosity, same σ)"),
    "la3e5": (["physics.Re=1732.0508", "physics.Ca=0.0057735027"], "La = 3e5 (the viscosity / 1.73, same σ)"),
    "la1e6": (["physics.Re=3162.2777", "physics.Ca=0.0031622777"], "La = 1e6 (the viscosity / √10, same σ)"),
    "eq3": (["numerics.transport=false"], "no transport velocity: P0 in the momentum equation, as eq. (3)"),
}

# the Stokes runs and the candidates were made with the curvature averaged once, before the case
# took three passes
ONE_PASS = "numerics.curvature_passes=1"
STRESS = "numerics.surface_force=stress"


def stokes_settings(k, ratio):
    """The migrating drop at Re = Ma = 0.01 in a box of side k R (R = 0.5), every ratio `ratio`."""
    L = k / 2
    return [
        "geometry.resolution=20",
        "physics.Re=0.01",
        "physics.Ma=0.01",
        f"geometry.size=[{L},{L}]",
        f"geometry.drop.center=[{L / 2},{L / 2}]",
        f"boundary.y_hi.temperature={L}",
        f"physics.T_ref={L / 2}",
        f"run.end_time={0.01 * L * L:.6g}",
        "run.check_every=20",
        ONE_PASS,
        *(f"physics.ratios.{q}={ratio}" for q in ("rho", "mu", "kappa", "cp")),
    ]


def stokes3d_settings(k, resolution):
    """The 3D drop at Re = Ma = 0.01 in a quarter of the cube of side k R (R = 0.5): symmetry faces
    x = 0 and z = 0 through its centre (the case's other sides are symmetry faces too, at k R / 2),
    the walls y = 0 and k R at T = 0 and k R (U_R stays 1); the Stokes limit's ratios, mu_r = kappa_r =
    0.5, with rho_r = cp_r = 1, which it does not contain (as the 2D 18R run: the drop's thermal
    diffusivity does not halve the step); CSF, the case's surface force (the stress form refuses a drop
    on a symmetry face); to 0.004 L^2 (the 2D boxes' U* settles by 0.002 L^2)."""
    L = k / 2
    return [
        f"geometry.resolution={resolution}",
        "physics.Re=0.01",
        "physics.Ma=0.01",
        f"geometry.size=[{L / 2},{L},{L / 2}]",
        f"geometry.drop.center=[0.0,{L / 2},0.0]",
        f"boundary.y_hi.temperature={L}",
        f"physics.T_ref={L / 2}",
        f"run.end_time={0.004 * L * L:.6g}",
        "run.check_every=20",
        ONE_PASS,
        *(f"physics.ratios.{q}={v}" for q, v in (("mu", 0.5), ("kappa", 0.5), ("rho", 1.0), ("cp", 1.0))),
    ]


# the migrating drop at R/dx = 15: what might make it faster than the reference, one setting at a time
CANDIDATES = {
    "paper": (["numerics.viscosity=paper"], "eq. (3)'s viscous form (a central pair force) instead of Hu & "
                                            "Adams'"),
    "c2": (["numerics.delta_rho=0.0125"], "twice the sound speed (δρ/ρ of the light phase / 4)"),
    "arith": (["numerics.interface_mean=arithmetic"], "arithmetic means of μ and κ across the interface"),
    "h115": (["numerics.h_factor=1.15"], "h = 1.15 dx (a narrower interface band)"),
    "h16": (["numerics.h_factor=1.6"], "h = 1.6 dx (a wider interface band)"),
    "eq3": (["numerics.transport=false"], "no transport velocity: P0 in the momentum equation, as eq. (3)"),
    "summation": (["numerics.density=summation"], "density by summation"),
    "ca4": (["physics.Ca=0.2304"], "a quarter of σ0 (Ca = 0.2304; Ca enters the physics only through the "
                                   "drop's shape)"),
    "dt2": (["numerics.cfl=0.125", "numerics.viscous_number=0.0625", "numerics.diffusion_number=0.0625",
             "numerics.capillary_number=0.125"], "half the time step"),
}


# name -> (group, case, settings)
CAMPAIGN = {
    # R/dx = 10, 15, 20 to t U_R/R = 4, and 30 to 2, the end of the plateau window; the case averages
    # the curvature in three passes, and each row is run with one pass as well (the code's default,
    # with which the candidates below were run)
    **{
        f"m2_r{r}{tag}": (
            "migration2d",
            "droplet2d",
            [f"geometry.resolution={r}", f"run.end_time={2.0 if r < 60 else 1.0}", *change],
        )
        for r in (20, 30, 40, 60)
        for tag, change in (("", []), ("_pass1", [ONE_PASS]))
    },
    # R/dx 7.5, the coarsest of the convergence study over 7.5, 15, 30
    "m2_r15": ("migration2d", "droplet2d", ["geometry.resolution=15", "run.end_time=2.0"]),
    **{
        f"k2_r30_{name}": (
            "candidates",
            "droplet2d",
            ["geometry.resolution=30", "run.end_time=1.0", ONE_PASS, *change],
        )
        for name, (change, _) in CANDIDATES.items()
    },
    # eq. (3)'s viscous form at R/dx 20 too: how it converges against the reference
    "k2_r40_paper": (
        "candidates",
        "droplet2d",
        ["geometry.resolution=40", "run.end_time=1.0", ONE_PASS, *CANDIDATES["paper"][0]],
    ),
    # the Stokes limit: Re = Ma = 0.01 in boxes of side k R (walls at T = 0 and k R, so U_R stays 1),
    # to t = 0.01 L^2, two viscous times (L/2)^2 / nu; R/dx = 10
    **{
        f"s2_L{k}{tag}": ("stokes", "droplet2d", stokes_settings(k, rat))
        for k, tag, rat in (
            (8, "", 0.5),
            (8, "_r1", 1.0),
            (6, "", 0.5),
            (6, "_r1", 1.0),
            (4, "", 0.5),
            (4, "_r1", 1.0),
        )
    },
    # the 4R box at R/dx 15 (what the resolution does), run four times as long (what the time does),
    # and the 6R box with a quarter of sigma0 (what the surface tension's size does)
    "s2_L4_r1_dx15": ("stokes", "droplet2d", stokes_settings(4, 1.0) + ["geometry.resolution=30"]),
    "s2_L4_r1_long": ("stokes", "droplet2d", stokes_settings(4, 1.0) + ["run.end_time=0.16"]),
    "s2_L6_r1_ca4": ("stokes", "droplet2d", stokes_settings(6, 1.0) + ["physics.Ca=0.2304"]),
    # the same with the surface force as the divergence of the surface stress, which conserves
    # momentum pair by pair (numerics.surface_force = "stress")
    **{
        f"s2_L{k}{tag}_stress": ("stokes", "droplet2d", stokes_settings(k, rat) + [STRESS])
        for k, tag, rat in (
            (16, "_r1", 1.0),
            (12, "_r1", 1.0),
            (8, "", 0.5),
            (8, "_r1", 1.0),
            (6, "", 0.5),
            (6, "_r1", 1.0),
            (4, "", 0.5),
            (4, "_r1", 1.0),
        )
    },
    # the absolute limit at mu_r = k_r = 0.5 in an 18R box, whose walls take under 2%; rho_r = cp_r = 1
    # (neither enters the Stokes limit; the drop's diffusivity, twice the ambient's at ratios 0.5,
    # would halve the step), to 0.004 L² (U* settles by 0.002 L² in every box)
    "s2_L18_mk_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(18, 1.0)
        + ["physics.ratios.mu=0.5", "physics.ratios.kappa=0.5", STRESS, "run.end_time=0.324"],
    ),
    # the same ratios in the 8R box, beside s2_L8_stress (every ratio 0.5): what rho_r = cp_r = 1 changes
    "s2_L8_mk_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(8, 1.0) + ["physics.ratios.mu=0.5", "physics.ratios.kappa=0.5", STRESS],
    ),
    # and one of the two at a time
    "s2_L8_rho_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(8, 1.0)
        + ["physics.ratios.mu=0.5", "physics.ratios.kappa=0.5", "physics.ratios.rho=0.5", STRESS],
    ),
    "s2_L8_cp_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(8, 1.0)
        + ["physics.ratios.mu=0.5", "physics.ratios.kappa=0.5", "physics.ratios.cp=0.5", STRESS],
    ),
    # and a drop heavier than the ambient: before the Marangoni stress's split by viscosity the
    # density ratio moved the drop (kept as s1_*, revision ed10358)
    "s2_L8_rho2_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(8, 1.0)
        + ["physics.ratios.mu=0.5", "physics.ratios.kappa=0.5", "physics.ratios.rho=2.0", STRESS],
    ),
    "s2_L4_r1_dx15_stress": (
        "stokes",
        "droplet2d",
        stokes_settings(4, 1.0) + ["geometry.resolution=30", STRESS],
    ),
    "s2_L4_r1_long_stress": ("stokes", "droplet2d", stokes_settings(4, 1.0) + ["run.end_time=0.16", STRESS]),
    **{
        f"m2_r{r}_stress": ("stress", "droplet2d", [f"geometry.resolution={r}", "run.end_time=2.0", STRESS])
        for r in (20, 30, 40)
    },
    **{
        f"l2_r{r}_stress": ("stress", "laplace2d", [f"geometry.resolution={r}", "run.end_time=3.0", STRESS])
        for r in (30, 60)
    },
    "d3_r12": ("migration3d", "droplet3d", ["geometry.resolution=12", "run.end_time=1.5"]),
    # the 2D case's three passes of the curvature average, in 3D
    "d3_r12_pass3": (
        "migration3d",
        "droplet3d",
        ["geometry.resolution=12", "run.end_time=1.5", "numerics.curvature_passes=3"],
    ),
    "d3_r16": ("migration3d", "droplet3d", ["geometry.resolution=16", "run.end_time=1.0"]),
    # the 3D Stokes limit: quarter cubes of side 4R, 6R, 8R at R/dx 5, and 4R at R/dx 10 for the
    # resolution's effect
    **{f"s3_L{k}_r10": ("stokes3d", "droplet3d", stokes3d_settings(k, 10)) for k in (4, 6, 8)},
    # the case's drop at R/dx 10 in the quarter of its box that the symmetry faces through its centre cut
    **{
        f"d3_r{r}_quarter": ("migration3d", "droplet3d", [f"geometry.resolution={r}", f"run.end_time={end}",
                                                          "geometry.size=[1.0,2.0,1.0]",
                                                          "geometry.drop.center=[0.0,1.0,0.0]"])
        for r, end in ((12, 1.0), (16, 1.0), (20, 2.0))
    },
    "s3_L4_r20": ("stokes3d", "droplet3d", stokes3d_settings(4, 20)),
    **{
        f"l2_r{r}": ("laplace", "laplace2d", [f"geometry.resolution={r}", "run.end_time=3.0"])
        for r in (15, 20, 30, 40, 60)
    },
    **{
        f"l2_r{r}_theta": (
            "laplace",
            "laplace2d",
            [f"geometry.resolution={r}", "run.end_time=3.0", f"numerics.sharpness={SHARPNESS}"],
        )
        for r in (20, 30, 40, 60)
    },
    **{
        f"l2_r30_rho{k}": (
            "ratios",
            "laplace2d",
            ["geometry.resolution=30", "run.end_time=3.0", f"physics.ratios.rho={k}.0"],
        )
        for k in (2, 10, 100)
    },
    **{
        f"o2_r{r}": ("oscillation", "oscillation2d", [f"geometry.resolution={r}", "run.end_time=9.0"])
        for r in (15, 30, 40, 60)
    },
    # the images of the drop in the periodic box: sides 4R, 6R and 8R against the case's 10R, at R/dx = 20
    **{
        f"o2_r40_box{k}": (
            "oscillation",
            "oscillation2d",
            [
                "geometry.resolution=40",
                "run.end_time=8.0",
                f"geometry.size=[{k / 2},{k / 2}]",
                f"geometry.drop.center=[{k / 4},{k / 4}]",
            ],
        )
        for k in (4, 6, 8)
    },
    # what the period is sensitive to: one setting changed against o2_r40_box6
    **{
        f"o2_r40_box6_{name}": (
            "oscillation",
            "oscillation2d",
            [
                "geometry.resolution=40",
                "run.end_time=10.0",
                "geometry.size=[3.0,3.0]",
                "geometry.drop.center=[1.5,1.5]",
                *change,
            ],
        )
        for name, (change, _) in SENSITIVITY.items()
    },
    # the same drop at rest, for the spurious currents the oscillation runs in, with 3 passes of the
    # curvature average (the case) and with 1
    **{
        f"o2_r40_box6_static{tag}": (
            "oscillation",
            "laplace2d",
            [
                "geometry.resolution=40",
                "run.end_time=10.0",
                "geometry.size=[3.0,3.0]",
                "geometry.drop.center=[1.5,1.5]",
                "physics.Re=1000.0",
                "physics.Ca=0.01",
                "numerics.delta_rho=0.0125",
                f"numerics.curvature_passes={k}",
                "run.check_every=10",
            ],
        )
        for tag, k in (("", 3), ("_pass1", 1))
    },
    # the two ways of keeping the particles ordered against resolution, 6R box (R/dx = 20: the two above)
    **{
        f"o2_r30_box6{tag}": (
            "oscillation",
            "oscillation2d",
            [
                "geometry.resolution=30",
                "run.end_time=10.0",
                "geometry.size=[3.0,3.0]",
                "geometry.drop.center=[1.5,1.5]",
                *change,
            ],
        )
        for tag, change in (("", []), ("_eq3", SENSITIVITY["eq3"][0]))
    },
}


def lamb(s):
    """Lamb's period of the run's drop (ambient density 1 in the units of drop scenes)."""
    from mpsph.measures import drops
    return drops.lamb_period(2, s["sigma0"], s["radius"], s["ratios"]["rho"], 1.0)


def periods(s):
    """The full periods of the n = 2 oscillation in units of Lamb's period, from the drop history
    (the summary's `periods` and `period_lamb`, recomputed so that older summaries serve too)."""
    from mpsph.measures import drops
    return [p / lamb(s) for p in drops.oscillation_periods(column(s, "t"), column(s, "deformation"))]


def half_periods(s):
    """The times between successive zero crossings of the deformation, in units of half Lamb's period."""
    from mpsph.measures import drops
    return (2.0 * np.diff(drops.zero_crossings(column(s, "t"), column(s, "deformation"))) / lamb(s)).tolist()


@functools.cache
def start_amplitude():
    """a - R of the oscillating drop's start, a its long semi-axis (the case file, read once)."""
    from mpsph.setup.case import load
    drop = load(ROOT / "cases" / "oscillation2d.toml").model.geometry.drop
    return max(drop.semi_axes) * drop.radius / math.sqrt(math.prod(drop.semi_axes)) - drop.radius


def mode_speed(s):
    """The mode's peak speed at the interface, omega (a - R)."""
    return 2 * math.pi / lamb(s) * start_amplitude()


def band_period_factor(settings, n=2):
    """The lengthening of the n-mode period that the width of the interface band alone explains.
    The surface force acts on particles up to a kernel radius from the interface, where the
    mode's radial velocity, (r/R)^(n-1) inside and (R/r)^(n+1) outside (potential flow, unit at
    the interface), is smaller: by virtual work the restoring force falls by the |grad C| V
    weighted mean w of that velocity over the band, and the period grows by 1/sqrt(w).  Computed
    on the initial ellipse of cases/oscillation2d.toml with `settings`."""
    from mpsph.setup.case import load
    from mpsph.solver.simulation import Simulation
    case = load(ROOT / "cases" / "oscillation2d.toml", settings)
    sim = Simulation(case)
    sim.refresh()
    p, k = sim.p, sim.p.n_own
    dr = p.x[:k] - np.asarray(case.model.geometry.drop.center)
    r, th = np.hypot(dr[:, 0], dr[:, 1]), np.arctan2(dr[:, 1], dr[:, 0])
    a, b = case.model.geometry.drop.semi_axes
    rb = 1.0 / np.sqrt(np.cos(th) ** 2 / a**2 + np.sin(th) ** 2 / b**2)     # the ellipse at that angle
    w = np.where(r < rb, (r / rb) ** (n - 1), (rb / r) ** (n + 1))
    g = np.hypot(p.gc[:k, 0], p.gc[:k, 1]) * p.V[:k]
    return float(np.sqrt(g.sum() / (g * w).sum())), float((g * np.abs(r - rb)).sum() / g.sum() / case.dx)


def stokes_2d(mu_r, k_r):
    """U / U_R of a circular drop in an unbounded linear temperature field, Stokes flow and pure
    conduction (derived in the report): 1 / (2 (1 + mu_r)(1 + k_r))."""
    return 1.0 / (2.0 * (1.0 + mu_r) * (1.0 + k_r))


def stokes_3d(mu_r, k_r):
    """Young, Goldstein & Block (1959): 2 / ((2 + 3 mu_r)(2 + k_r))."""
    return 2.0 / ((2.0 + 3.0 * mu_r) * (2.0 + k_r))


def one(name, threads=1):
    """The run, with the midpoint rule: the integrator of the kept runs (the 2D drops' case files
    take kick-drift-kick since, which gives the same to a few hundredths of a point,
    docs/validation/pareto.md)."""
    _, case, sets = CAMPAIGN[name]
    return run_case(RUNS, KEPT, name, case, ["numerics.integrator=midpoint", *sets], threads)


# the figures other than run summaries kept beside them
NOT_RUNS = ("stokes_box", "before_split")


def load_all():
    """The kept run summaries (not stokes_box.json, jobs/stokes_box.py's figures, nor before_split.json)."""
    return {p.stem: summary_io.read(p) for p in sorted(KEPT.glob("*.json")) if p.stem not in NOT_RUNS}


def column(s, name):
    return np.array(summary_io.history(s, name))


PLATEAU = (1.0, 2.0)   # t U_R / R: past the start-up, before the hot wall slows the drop


def case_row(name):
    """Whether a migration run has the case's own settings (not a variant: one pass, the stress form)."""
    return "_pass" not in name and "_stress" not in name


def plateau(s):
    """U* at the end of the run and its mean over PLATEAU (the particle noise on U* is about
    +-0.01, so a mean, not a peak)."""
    t, u = column(s, "t") / s["radius"], column(s, "u_star")
    w = (t >= PLATEAU[0]) & (t <= PLATEAU[1])
    return float(u[-1]), (float(u[w].mean()) if t[-1] >= 0.95 * PLATEAU[1] else float("nan"))


# -- the fast drop's account, and the Stokes limit measured ----------------------------------
def migration_before_after(runs, ref):
    """The plateaus before the viscous force of the viscosity jump (the kept summaries m0_*, d0_*,
    k0_*, s0_*: runs of revision 483a45c, whose code is no longer here) and after, and each
    candidate setting at R/dx 15 against the case, before (k0_r30_*) and after (k2_r30_*)."""
    before2 = sorted(
        (s for n, s in runs.items() if n.startswith("m0_") and "_pass" not in n), key=lambda s: s["R_over_dx"]
    )
    before3 = sorted((s for n, s in runs.items() if n.startswith("d0_")), key=lambda s: s["R_over_dx"])
    if not before2:
        return []
    out = ["", "### Why the drop ran 20% fast", "",
           "Before the viscous force of the viscosity jump was added (docs/model.md §4), the 2D plateaus "
           "were "
           + ", ".join(f"{plateau(s)[1]:.4f} ({100 * (plateau(s)[1] / ref - 1):+.0f}%, R/dx "
                       f"{s['R_over_dx']:g})" for s in before2)
           + " against the reference" + (", and the 3D ones " + ", ".join(
               f"{plateau(s)[1]:.4f} (R/dx {s['R_over_dx']:g})" for s in before3) if before3 else "")
           + ": resolution did not move them. The runs are kept (`m0_*`, `d0_*`, `k0_*`, `s0_*` in "
           "docs/validation/data/droplet/, made by revision 483a45c, whose code this job no longer "
           "runs).", "",
           "The candidates, each a run at R/dx 15 to t U_R/R = 2 with one setting changed against the "
           "case (`k0_r30_*` before the fix, `k2_r30_*` after), the plateau and its change against the "
           "case's own run at that revision:", "",
           "| candidate | plateau before | against the case, before | plateau after | against the case, "
           "after |",
           "|---|---|---|---|---|"]
    base0, base1 = runs.get("m0_r30"), runs.get("m2_r30_pass1")
    for name, (_, what) in CANDIDATES.items():
        a, b = runs.get(f"k0_r30_{name}"), runs.get(f"k2_r30_{name}")
        if a is None and b is None:
            continue
        cells = []
        for q, base in ((a, base0), (b, base1)):
            if q is None or base is None:
                cells += ["", ""]
            else:
                cells += [f"{plateau(q)[1]:.4f}", f"{100 * (plateau(q)[1] / plateau(base)[1] - 1):+.1f}%"]
        out.append(f"| {what} | " + " | ".join(cells) + " |")
    p3, q3 = runs.get("m0_r30_pass3"), runs.get("m2_r30")
    if p3 is not None and base0 is not None:
        after3 = (f"{plateau(q3)[1]:.4f} | {100 * (plateau(q3)[1] / plateau(base1)[1] - 1):+.1f}%"
                  if q3 is not None and base1 is not None else " | ")
        out.append(f"| three passes of the curvature average | {plateau(p3)[1]:.4f} | "
                   f"{100 * (plateau(p3)[1] / plateau(base0)[1] - 1):+.1f}% | {after3} |")
    out += ["", "None of them accounts for +18%: the sound speed, the band's width, the time step and the "
            "interface mean move the plateau by a few per cent; without the transport velocity the particles "
            "lose their order and U* decays after t U_R/R = 1.5 (its mean over the window is no measure); "
            "the density by summation smears the density across the interface. The size of the surface force "
            "was ruled out before (docs/validation/surface-forces.md), and so was its curvature: scaling the "
            "curvature average's weights to the band's density brings the band's curvature to 1.00 and moves "
            "the plateau by 0.1% (a one-off run, not kept).", "",
            "The cause is the viscous term. The Hu & Adams pair form tends to ∇·(μ∇v), which is the viscous "
            "force of an incompressible fluid only where μ is uniform; across the interface it leaves out "
            "(∇v)ᵀ·∇μ, and the interface carries the shear stress μ ∂v_t/∂n instead of μ(∂v_t/∂n + ∂v_n/∂t). "
            "In Stokes flow that makes the drop (4 + 4μ_r)/(2 + 6μ_r) = 1.20 times too fast at μ_r = 0.5 "
            "(the derivation below; 3D 1.17), which is the benchmark's +18% to +21%, and changes nothing at "
            "μ_r = 1. The Stokes runs below show it directly, and eq. (3)'s viscous form, a central pair "
            "force that carries the transposed gradient, gave the reference's plateau before the fix "
            "(`numerics.viscosity = \"paper\"`, the table's first row). mpsph now adds (∇v)ᵀ·∇μ/ρ at the "
            "interface (mpsph.sph.interface.viscous_jump_at), keeping the Hu & Adams form, whose Poiseuille "
            "flow is 0.25% "
            "off against eq. (3)'s 3.9%; tests/test_viscous_jump.py checks its shear force on a flat "
            "interface (1.0018 of the exact, 0 without the term), and tests/test_drops.py the plateau at "
            "R/dx 10 against the reference (within 10%)."]
    after = {name: runs.get(f"k2_r30_{name}") for name in CANDIDATES}
    if base1 is not None and after.get("paper") is not None:
        b1 = plateau(base1)[1]
        out += [
            "",
            f"After the fix the case's plateau at R/dx 15 is {b1:.4f} ({100 * (b1 / ref - 1):+.1f}% "
            f"from the reference); eq. (3)'s viscous form gives {plateau(after['paper'])[1]:.4f} "
            f"({100 * (plateau(after['paper'])[1] / ref - 1):+.1f}%"
            + (
                f"; at R/dx 20 {plateau(runs['k2_r40_paper'])[1]:.4f}, "
                f"{100 * (plateau(runs['k2_r40_paper'])[1] / ref - 1):+.1f}%"
                if "k2_r40_paper" in runs
                else ""
            )
            + "): the two viscous forms, which differ in their lattice error (their Poiseuille flows are "
            "0.25% and 3.9% off), differ by about as much here"
            + (
                "; a quarter of σ0 moves the case's by "
                f"{100 * (plateau(after['ca4'])[1] / b1 - 1):+.1f}%, so the drift with σ0 that the Stokes "
                "runs below show does not reach the benchmark over its window"
                if after.get("ca4") is not None
                else ""
            )
            + ". With three passes of the curvature average (the oscillating drop's setting, which cuts "
            "the spurious currents, and now the case's) the plateaus are "
            + ", ".join(
                f"{plateau(q)[1]:.4f} ({100 * (plateau(q)[1] / ref - 1):+.1f}%, R/dx {q['R_over_dx']:g})"
                for q in (runs.get(f"m2_r{r}") for r in (30, 40, 60))
                if q is not None
            )
            + " from the reference, where one pass, with which the table above was made, gives "
            + ", ".join(
                f"{100 * (plateau(q)[1] / ref - 1):+.1f}%"
                for q in (runs.get(f"m2_r{r}_pass1") for r in (30, 40, 60))
                if q is not None
            )
            + ".",
        ]
    return out + [""]


STOKES_WINDOW = 0.5    # the mean over the second half of a Stokes run (two viscous times of the box)


# the resolutions of the drops' convergence studies: R/dx 7.5, 15, 30 (ratio 2)
STUDY = (15, 30, 60)


def study_lines(what, got, measure, reference, against, unit, cause="The cause is not found."):
    """A drop's convergence study over STUDY (Celik et al. 2008, `mpsph.validation.convergence`):
    `got` the kept runs by resolution (None where not run), `measure` a run's value, `reference` the
    value it is compared with (named `against`), `unit` how the row shows a value, `cause` what the
    page says where the study converges away from the reference."""
    if any(g is None for g in got):
        missing = ", ".join(f"{r / 2:g}" for r, g in zip(STUDY, got) if g is None)
        return ["", f"Convergence study of {what} over R/dx 7.5, 15, 30: not run at R/dx {missing}."]
    values = [measure(g) for g in got]
    if any(math.isnan(v) for v in values):
        return ["", f"Convergence study of {what} over R/dx 7.5, 15, 30: no value at R/dx "
                + ", ".join(f"{r / 2:g}" for r, v in zip(STUDY, values) if math.isnan(v)) + "."]
    st = convergence.study([1 / r for r in STUDY], values)
    made = ", ".join(sorted({revision(g) for g in got}))
    out = ["", f"Convergence study of {what} over R/dx 7.5, 15, 30 (ratio 2; Celik et al. 2008, "
           "`mpsph.validation.convergence`): the observed order, the Richardson-extrapolated value ± its "
           f"uncertainty (the fine grid's GCI band); it agrees when {against} lies within it.", "",
           "| R/dx 7.5 | 15 | 30 | convergence | p | extrapolated ± U | agrees | made by |",
           "|---|---|---|---|---|---|---|---|",
           "| " + " | ".join(unit(v) for v in values) + " | "
           + " | ".join(convergence.cells(st, reference, digits=4)) + f" | {made} |"]
    if not convergence.asymptotic(st):
        out += ["", f"The observed order, {st['order']:.2f}, is below {convergence.MIN_ORDER:g}: the three "
                "resolutions are not in the asymptotic range, and the study gives no verdict."]
    elif st["kind"] == "monotone" and not convergence.agrees(st, reference):
        err = 100 * (st["extrapolated"] / reference - 1)
        out += ["", f"It converges, at order {st['order']:.1f}, to {err:+.2f}% of {against} "
                f"(± {100 * st['uncertainty'] / abs(reference):.2g}%): away from it. {cause}"]
    return out


def laplace_convergence(lap):
    """The Laplace jump's convergence study (no Θ), the kept runs' own."""
    by_res = {round(s["R_over_dx"] * 2): s for s in lap if s["sharpness"] == 0}
    return study_lines("dp / (σ/R) (no Θ)", [by_res.get(r) for r in STUDY], lambda g: 1 + g["dp_error"], 1.0,
                       "σ/R", lambda v: f"{100 * (v - 1):+.2f}%")


STOKES3D = ((4, 10), (6, 10), (8, 10), (4, 20))   # (box side / R, resolution) of the s3_ runs
MIGRATION3D_TARGET = 0.05
STOKES3D_DRIFT = 0.02     # the most U* may move between the last quarter of a Stokes run and its third


def stokes3d_lines(runs):
    """The 3D Stokes limit from the quarter boxes: U* against the box, its limit in box size by the
    walls' decay as (R/L)^3 (a force-free drop's far field is a dipole), against Young, Goldstein &
    Block; the confinement of the 4R box it gives, and the 3D migration's plateau extrapolated over
    the quarter boxes (quarter_study) against the unbounded limit so confined."""
    ygb = stokes_3d(0.5, 0.5)
    got = {(k, r): runs.get(f"s3_L{k}_r{r}") for k, r in STOKES3D}
    if not any(got.values()):
        return []
    out = ["", "### The 3D Stokes limit, measured", "",
           "cases/droplet3d.toml at Re = Ma = 0.01 in a cube of side L = 4R, 6R, 8R (R/dx 5) and 4R (R/dx "
           "10), of which the runs hold the quarter that symmetry faces through the drop's centre cut "
           "(x = 0, z = 0): walls y = 0 and L at T = 0 and L (U_R = 1), μ_r = κ_r = 0.5 (ρ_r = c_p,r = 1, "
           "which the limit does not contain), CSF (the stress form refuses a drop on a symmetry face), one "
           "curvature pass, to t = 0.004 L². U* is the mean over the run's second half. Reference: Young, "
           f"Goldstein & Block (1959), {ygb:.4f} unbounded.", "",
           "| box side / R | R/dx | particles | steps | U* | drift, last quarter against the third | "
           "U* / YGB | code | wall s |", "|---|---|---|---|---|---|---|---|---|"]
    for (k, r), s in got.items():
        if s is None:
            out.append(f"| {k} | {r / 2:g} | not run yet: `jobs/validate_droplet.py --only s3_L{k}_r{r}` "
                       "|  |  |  |  |  |  |")
            continue
        u, drift = stokes_u(s)
        out.append(f"| {k} | {s['R_over_dx']:g} | {s['particles']} | {s['steps']} | {u:.4f} | "
                   f"{100 * drift:+.1f}% | {u / ygb:.3f} | {revision(s)} | {s['wall_time_s']:.0f} |")
    coarse = [(k, *stokes_u(s)) for (k, r), s in got.items() if r == 10 and s is not None]
    if len(coarse) < 3:
        return out
    x = np.array([k ** -3.0 for k, _, _ in coarse])
    y = np.array([u for _, u, _ in coarse])
    (limit, c), *_ = np.linalg.lstsq(np.column_stack([np.ones(3), -x]), y, rcond=None)
    two = y[2] + (y[2] - y[1]) * x[2] / (x[1] - x[2])     # through 6R and 8R alone
    confined = y[0] / limit
    out += ["", f"In box size at R/dx 5, U* = U∞ − C (R/L)³ through the three boxes gives U∞ = {limit:.4f} "
            f"(C = {c:.3f}; through 6R and 8R alone {two:.4f}), {100 * (limit / ygb - 1):+.1f}% from Young, "
            f"Goldstein & Block; the 4R box keeps {confined:.3f} of U∞."]
    # walls only slow a force-free drop, and a mean over a drifting U* is no steady speed: a box run
    # faster than the unbounded limit, or drifting, leaves the walls' effect unmeasured
    fast = [k for k, u, _ in coarse if u > ygb]
    drifting = [k for k, _, drift in coarse if abs(drift) > STOKES3D_DRIFT]
    measured = not fast and not drifting
    def boxes(ks):
        return " and ".join(f"{k}R" for k in ks) + (" boxes" if len(ks) > 1 else " box")
    if not measured:
        out[-1] += (" That is no measure of the walls: "
                    + "; ".join(([f"the {boxes(fast)} ran faster than the unbounded limit, which walls "
                                  "cannot allow (CSF's excess, as in 2D's larger boxes)"] if fast else [])
                                + ([f"U* moves by more than {100 * STOKES3D_DRIFT:.0f}% between the third "
                                    f"and the last quarter of the run in the {boxes(drifting)}"]
                                   if drifting else []))
                    + ". The confinement of the 4R box is not measured.")
    fine = got.get((4, 20))
    if fine is not None:
        step = stokes_u(fine)[0] / y[0]
        out[-1] += f" In the 4R box R/dx 10 gives {step:.3f} times R/dx 5's U*"
        out[-1] += (f", so U∞ at R/dx 10, taking the confinement as R/dx 5's, is about {limit * step:.4f} "
                    f"({100 * (limit * step / ygb - 1):+.1f}% from Young, Goldstein & Block)." if measured
                    else f": R/dx 5's U* lies {100 * (1 / step - 1):+.0f}% from R/dx 10's there.")
    st = quarter_study(runs)
    if st is None or st["extrapolated"] is None:
        return out
    plat, band = st["extrapolated"], st["uncertainty"]
    if not measured:
        out += ["", f"The 3D migration (Re = Ma = 0.72), its plateau extrapolated over the quarter boxes: "
                f"{plat:.4f} ± {band:.2g}, {plat / ygb:.3f} of the unbounded Young, Goldstein & Block speed; "
                "with the 4R box's confinement unmeasured it has no reference to meet the "
                f"{100 * MIGRATION3D_TARGET:.0f}% target against."]
        return out
    ref = ygb * confined
    err = plat / ref - 1
    met = "met" if abs(err) + band / ref <= MIGRATION3D_TARGET else "not met"
    return out + ["", "The 3D migration (Re = Ma = 0.72), its plateau extrapolated over the quarter boxes, "
                  f"against Young, Goldstein & Block confined as the 4R Stokes boxes measure ({ygb:.4f} × "
                  f"{confined:.3f} = {ref:.4f}; the confinement from mpsph's own runs, no published "
                  f"correction): {plat:.4f} ± {band:.2g}, {100 * err:+.1f}% (target "
                  f"{100 * MIGRATION3D_TARGET:.0f}%, its uncertainty included: {met}). Nothing corrects for "
                  "its Re and Ma, which are not the Stokes limit's."]


QUARTER_STUDY = (12, 16, 20)    # the 3D migration's quarter boxes: R/dx 6, 8, 10


def quarter_study(runs):
    """The convergence study of the 3D plateau over the quarter boxes' resolutions (ratios 1.33 and
    1.25: Celik et al.'s iteration for the order), or None where one is not kept."""
    got = [runs.get(f"d3_r{r}_quarter") for r in QUARTER_STUDY]
    if any(g is None for g in got):
        return None
    return convergence.study([1 / r for r in QUARTER_STUDY], [plateau(g)[1] for g in got])


def quarter_study_lines(runs):
    """The quarter boxes' study (quarter_study); no reference beside it, the box's confinement being
    what the Stokes boxes below would measure."""
    got = [runs.get(f"d3_r{r}_quarter") for r in QUARTER_STUDY]
    where = ", ".join(f"{r / 2:g}" for r in QUARTER_STUDY)
    st = quarter_study(runs)
    if st is None:
        missing = ", ".join(f"{r / 2:g}" for r, g in zip(QUARTER_STUDY, got) if g is None)
        return ["", f"Convergence study of the 3D plateau over R/dx {where} (quarter boxes): not run at "
                f"R/dx {missing}."]
    values = [plateau(g)[1] for g in got]
    shown = ("—" if st["extrapolated"] is None
             else f"{st['extrapolated']:.4f} ± {st['uncertainty']:.2g}")
    order = "—" if st["order"] is None else f"{st['order']:.2f}"
    return ["", f"Convergence study of the 3D plateau over R/dx {where}, the quarter boxes (Celik et al. "
            "2008, `mpsph.validation.convergence`):", "",
            "| R/dx " + " | ".join(where.split(", ")) + " | convergence | p | extrapolated ± U | made by |",
            "|---|---|---|---|---|---|---|",
            "| " + " | ".join(f"{v:.4f}" for v in values) + f" | {st['kind']} | {order} | {shown} | "
            + ", ".join(sorted({revision(g) for g in got})) + " |"]


def quarter(s):
    """Whether a 3D run holds the quarter of its box that symmetry faces through the drop's centre cut."""
    g = s["case_resolved"]["geometry"]
    return s["dim"] == 3 and g["drop"]["center"][0] == 0.0


def scene_label(s):
    return s["case"] + (", a quarter of the box" if quarter(s) else "")


def stokes_u(s):
    """The Stokes run's mean U* over its second half, and the drift of its last quarter against
    its third (the diffusion of the walls' effect from the drop is slow in 2D)."""
    t, u = column(s, "t"), column(s, "u_star")
    T = t[-1]
    q3, q4 = u[(t >= 0.5 * T) & (t < 0.75 * T)].mean(), u[t >= 0.75 * T].mean()
    return float(u[t >= STOKES_WINDOW * T].mean()), float(q4 / q3 - 1.0)


def box_side(s):
    """A Stokes run's box side in units of R: the drop stays on the box's vertical midline."""
    return 2 * column(s, "cx")[0] / s["radius"]


def ratios_label(s):
    """The run's drop/ambient ratios: one figure where all four agree."""
    r = s["ratios"]
    if len(set(r.values())) == 1:
        return f"{r['mu']:g}"
    if r["rho"] == r["cp"]:
        return f"μ, κ {r['mu']:g}; ρ, c_p {r['rho']:g}"
    return f"μ, κ {r['mu']:g}; ρ {r['rho']:g}; c_p {r['cp']:g}"


def stokes_boxes():
    """jobs/stokes_box.py's figures per (ratios, box side / R)."""
    path = KEPT / "stokes_box.json"
    if not path.exists():
        return {}, []
    kept = json.loads(path.read_text())
    return {(q["ratios"], q["side_over_R"]): q for q in kept["boxes"]}, kept["rows"]


def second_method(s, boxes):
    """The second method's U* (extrapolated) for the run's box and ratios, None where it has none."""
    r = s["ratios"]
    q = boxes.get((r["mu"], round(box_side(s)))) if r["mu"] == r["kappa"] else None
    return None if q is None else q["extrapolated"]


def headline(name, s):
    """(what, value): the figure the report reads off run `name` (a CAMPAIGN row), for the table of
    what the Marangoni split changed."""
    group = CAMPAIGN[name][0]
    if group == "stokes":
        return "U* (mean, second half)", stokes_u(s)[0]
    if name.startswith("l2_"):
        return "dp / (σ/R) − 1", s["dp_error"]
    if group == "oscillation":
        ps = periods(s)
        return ("first period / Lamb's", ps[0] if ps else math.nan) if "static" not in name else \
            ("max |v|, t > 1", float(column(s, "v_max")[column(s, "t") > 1.0].max()))
    return "U* plateau (t U_R/R 1 to 2)", plateau(s)[1]


# the Marangoni stress's split by viscosity (docs/model.md §4) came with revision 37dc8c6; the
# rows' figures as kept at the revision before it, ed10358
BEFORE_SPLIT = KEPT / "before_split.json"
BEFORE_SPLIT_REVISION = "ed10358"


def snapshot_before_split():
    """Writes BEFORE_SPLIT: each CAMPAIGN row's headline as kept at BEFORE_SPLIT_REVISION (read with
    `git show`), its revision and wall time.  Made once:
    .venv/bin/python -c "import sys; sys.path[:0] = ['jobs']; import validate_droplet as v;
    v.snapshot_before_split()"
    """
    import subprocess
    rows = {}
    for name in CAMPAIGN:
        r = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{BEFORE_SPLIT_REVISION}:{KEPT.relative_to(ROOT)}/{name}.json"],
            capture_output=True,
            text=True,
        )
        if r.returncode == 0:
            s = json.loads(r.stdout)
            what, value = headline(name, s)
            rows[name] = {
                "what": what,
                "value": value,
                "revision": revision(s),
                "wall_time_s": s["wall_time_s"],
            }
    BEFORE_SPLIT.write_text(json.dumps({"source": f"the summaries kept in {KEPT.relative_to(ROOT)} at "
                                        f"revision {BEFORE_SPLIT_REVISION}, the last before the split "
                                        "(validate_droplet.snapshot_before_split)",
                                        "rows": rows}, indent=1, ensure_ascii=False) + "\n")


def split_reruns(runs):
    """The report's table of every row before the split and now: rerun on the split's code or not."""
    if not BEFORE_SPLIT.exists():
        return []
    before = json.loads(BEFORE_SPLIT.read_text())["rows"]
    out, left = [], []
    for name, b in before.items():
        s = runs.get(name)
        if s is None or revision(s) == b["revision"]:
            left.append((name, b["wall_time_s"]))
            continue
        what, value = headline(name, s)
        if name.startswith("l2_"):
            cells = f"{100 * b['value']:+.2f}% | {b['revision']} | {100 * value:+.2f}% | {revision(s)} | " \
                    f"{100 * (value - b['value']):+.2f} points"
        else:
            cells = f"{b['value']:.4f} | {b['revision']} | {value:.4f} | {revision(s)} | " \
                    f"{100 * (value / b['value'] - 1):+.2f}%"
        out.append(f"| {name} | {what} | {cells} |")
    lines = ["", "### Every row after the Marangoni split", "",
             "The split (docs/model.md §4) changes the colour gradient's weights in every two-phase run "
             "(the phases' reference densities instead of the particles' current ones) and, where μ_r ≠ "
             "ρ_r, the Marangoni stress's share. Each row of this page before the split (its figure as kept "
             f"at revision {BEFORE_SPLIT_REVISION}, `{BEFORE_SPLIT.relative_to(ROOT)}`) and rerun on the "
             "split's code:", "",
             "| run | figure | before | code | now | code | change |", "|---|---|---|---|---|---|---|", *out]
    if left:
        lines += ["", f"Not rerun yet ({len(left)} rows, about {sum(w for _, w in left) / 3600:.1f} hours of "
                  "one core at their last wall times; the tables above show them as they were): "
                  + ", ".join(f"{n} ({w:.0f} s)" for n, w in left) + "."]
    return lines


def revision(s):
    """The code revision a run's summary was made by ("with changes": from a modified tree)."""
    return (s.get("git_revision") or "?")[:7] + (" with changes" if s.get("git_dirty") else "")


def stokes_runs(runs):
    def code(name, s):
        if name.startswith("s0_"):
            return "483a45c" + (", `numerics.viscosity = "
                                "\"paper\"`" if name.endswith("_paper") else " (before the fix)")
        return revision(s) + (" (before the split)" if name.startswith("s1_") else "")

    def variant(name, s):
        L = box_side(s) * s["radius"]
        what = "σ0 / 4 (Ca 0.2304)" if name.endswith("_ca4") else f"to {s['t_end'] / L**2:.2g} L²"
        return what + (", **surface stress**" if name.endswith("_stress") else "")
    boxes, grid_rows = stokes_boxes()
    rows = sorted(
        ((n, s) for n, s in runs.items() if n[:3] in ("s2_", "s1_", "s0_")),
        key=lambda q: (q[0][:3] != "s2_", q[0].startswith("s0_"), -q[1]["ratios"]["mu"], box_side(q[1])),
    )
    if not rows:
        return []

    def walls(r, side):     # the share of the unbounded speed the box's walls take, by the second method
        return 1.0 - boxes[(r, side)]["extrapolated"] / stokes_2d(r, r)
    largest = max(side for _, side in boxes) if boxes else None
    out = ["", "### The Stokes limit, measured", "",
           "cases/droplet2d.toml at Re = Ma = 0.01 (Ca = 0.0576, R/dx 10), the drop at the centre of a "
           "square box of side L with the case's walls (y: no-slip at T = 0 and T = L, so that U_R = 1; x: "
           "symmetry), run to t = 0.01 L², two viscous times of the half box, (L/2)²/ν. U* is the mean over "
           "the run's second half; the particle noise on it is about ±0.01.", "",
           "The *second method* is jobs/stokes_box.py: the same box and ratios by finite differences, the "
           "temperature with the drop's conductivity, then the variable-viscosity Stokes equation for the "
           "stream function, driven by the surface force on the circle; each box on grids of 10, 20 and 40 "
           "cells per R and extrapolated to zero cell size (first order: the properties jump across one "
           "cell). Its table:", "",
           "| ratios | box side / R | U*, 10 cells per R | 20 | 40 | extrapolated | U* / unbounded | walls' "
           "share |",
           "|---|---|---|---|---|---|---|---|"]
    for (r, side), q in sorted(boxes.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        us = {
            g["cells_per_R"]: g["u_star"] for g in grid_rows if g["ratios"] == r and g["side_over_R"] == side
        }
        out.append(f"| {r:g} | {side} | " + " | "
                                            "".join(f"{us[k]:.5f}" if k in us else "" for k in (10, 20, 40))
                   + f" | {q['extrapolated']:.5f} | {q['extrapolated'] / stokes_2d(r, r):.4f} | "
                   f"{100 * walls(r, side):.1f}% |")
    if boxes:
        out += ["", f"In its largest box, {largest}R, the second method comes within "
                f"{100 * abs(walls(1.0, largest)):.1f}% (ratios 1) and {100 * abs(walls(0.5, largest)):.1f}% "
                "(ratios 0.5) of the unbounded limits derived above, which checks it; the walls' share "
                "falls about as (R/L)², the potential dipole's decay. At ratios 1 the grids agree to a few "
                "parts in 1e3; at ratios 0.5 the error about halves with the cell, and the extrapolation is "
                "good to about 0.3%. The plot below (droplet_stokes.png) sets mpsph's runs beside it."]
    out += ["", "![U* of the Stokes-limit drop against the box](droplet_stokes.png)", "",
            "mpsph's runs:", "",
            "| box side / R | ratios | R/dx | run | particles | steps | U* | drift, last quarter against the "
            "third | U* / unbounded limit | second method | mpsph / second method | code | wall s |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for n, s in rows:
        u, drift = stokes_u(s)
        r = s["ratios"]["mu"]
        lim = stokes_2d(r, s["ratios"]["kappa"])
        ref = second_method(s, boxes)
        out.append(f"| {box_side(s):.0f} | {ratios_label(s)} | {s['R_over_dx']:g} | {variant(n, s)} | "
                   f"{s['particles']} | {s['steps']} | {u:.4f} | {100 * drift:+.1f}% | {u / lim:.3f} | "
                   f"{'' if ref is None else format(ref, '.4f')} | "
                   f"{'' if ref is None else format(u / ref, '.3f')} | {code(n, s)} | {s['wall_time_s']:.0f} "
                   "|")

    def pct(name):
        s = runs.get(name)
        ref = None if s is None else second_method(s, boxes)
        return "not run" if ref is None else f"{100 * (stokes_u(s)[0] / ref - 1.0):+.1f}%"
    out += ["", "What the runs show:", "",
            "- CSF (the default), ratios 1, in the benchmark's 4R box: mpsph gives the second method's "
            f"speed, {pct('s2_L4_r1')} at R/dx 10 and {pct('s2_L4_r1_dx15')} at R/dx 15. In the larger boxes "
            f"it runs faster than the second method, {pct('s2_L6_r1')} (6R) and {pct('s2_L8_r1')} (8R), and "
            "in 8R faster than the unbounded limit, which walls cannot allow (confinement slows a "
            "force-free drop). The excess grows with time and with σ0: the 4R box run four times as long "
            f"ends {pct('s2_L4_r1_long')} off, the 6R box with a quarter of σ0 {pct('s2_L6_r1_ca4')} where "
            f"the case's σ0 gives {pct('s2_L6_r1')}, and U* drifts up through the runs (the drift column)."]
    out += net_force_account()
    out += ["- The surface stress's form (`numerics.surface_force = \"stress\"`), ratios 1, against the "
            f"second method: {pct('s2_L4_r1_stress')} (4R, R/dx 10), {pct('s2_L4_r1_dx15_stress')} (4R, R/dx "
            f"15), {pct('s2_L6_r1_stress')} (6R), {pct('s2_L8_r1_stress')} (8R), {pct('s2_L12_r1_stress')} "
            f"(12R), {pct('s2_L16_r1_stress')} (16R), and {pct('s2_L4_r1_long_stress')} in the 4R box run "
            f"four times as long; ratios 0.5: {pct('s2_L4_stress')} (4R), {pct('s2_L6_stress')} (6R), "
            f"{pct('s2_L8_stress')} (8R) (CSF: {pct('s2_L4')}, {pct('s2_L6')}, {pct('s2_L8')}: in the 8R box "
            "CSF's drift again, as at ratios 1). From 6R up the stress form's U* holds steady over the "
            "run's second half (the drift column; the 4R runs to 0.01 L² end at t = 0.04, in the ringing of "
            "the start), and the box's effect is the second method's: mpsph's own error at R/dx 10 is the "
            "1–3% left."]
    big = runs.get("s2_L16_r1_stress")
    if big is not None and (1.0, 16) in boxes:
        u = stokes_u(big)[0]
        out.append("- **The absolute Stokes limit, ratios 1**: in the 16R box, whose walls take "
                   f"{100 * walls(1.0, 16):.1f}% of the speed by the second method, the stress form's U* is "
                   f"{u:.4f}, {100 * (u / 0.125 - 1):+.1f}% from the unbounded 0.1250 (target 3%: "
                   f"{'met' if abs(u / 0.125 - 1) < 0.03 else 'not met'}), {pct('s2_L16_r1_stress')} from "
                   f"the second method for that box ({big['wall_time_s'] / 3600:.1f} hours with "
                   f"{big['threads']} threads).")
    mk = runs.get("s2_L18_mk_stress")
    if (0.5, 18) in boxes:
        lim = stokes_2d(0.5, 0.5)
        head = ("- **The absolute Stokes limit, μ_r = κ_r = 0.5**: the walls' share is larger at these "
                f"ratios, {100 * walls(0.5, 16):.1f}% at 16R, so the run is `s2_L18_mk_stress`, the 18R box, "
                f"whose walls take {100 * walls(0.5, 18):.1f}% by the second method, with ρ_r = c_p,r = 1 "
                "(neither enters the Stokes limit; at 0.5 the drop's thermal diffusivity, twice the "
                "ambient's, halves the step) and to 0.004 L² (U* settles by 0.002 L² in every box)")
        if mk is not None:
            u = stokes_u(mk)[0]
            out.append(head + f": the stress form's U* is {u:.4f}, {100 * (u / lim - 1):+.1f}% from the "
                       f"unbounded {lim:.4f} (target 3%: {'met' if abs(u / lim - 1) < 0.03 else 'not met'}), "
                       f"{pct('s2_L18_mk_stress')} from the second method for that box "
                       f"({mk['wall_time_s'] / 3600:.1f} hours with {mk['threads']} thread(s)).")
            out += split_account(runs, pct)
        elif "s2_L12_r1_stress" in runs:
            cost = runs["s2_L12_r1_stress"]["wall_time_s"] * (18 / 12) ** 4 * 0.4 / 3600
            out.append(head + f": **not run yet** (about {cost:.1f} hours of one core here, from the 12R "
                       "run: particles and steps each as L², to 0.4 of its time). What the runs show so far "
                       f"is the chain: mpsph is {pct('s2_L8_stress')} from the second method in the 8R box, "
                       f"closer the larger the box, and the second method is {100 * walls(0.5, 32):.1f}% "
                       "from 0.2222 in its 32R box.")
    if mk is not None and not any(n.startswith("s3_") for n in runs):
        # 3D: an 8R cube at R/dx 10, the steps as (L/dx)^2 from the 18R run, the particles a cube of
        # 80 plus 4 wall layers on the two plates, at production.md's 3D rate of one thread
        steps = mk["steps"] * (80 / 180) ** 2
        particles = 80 ** 3 + 2 * 4 * 80 ** 2
        hours = steps * particles / 0.067e6 / 3600
        out.append("- **3D, against Young, Goldstein & Block's 0.2286 (ratios 0.5)**: not run. The dipole "
                   "decays as 1/r³ there, so a box smaller than 2D's 18R should do; an 8R cube at R/dx 10 "
                   f"holds about {particles / 1e6:.2f} M particles and takes about {steps:,.0f} steps to "
                   f"0.004 L² (the steps as (L/dx)² from the 18R run): about {hours:.0f} hours of one core "
                   "at the 3D rate of docs/performance/production.md (0.067 M particle-steps/s), for one "
                   "box, whose walls' share no second method measures in 3D. It waits for the GPU path.")
    new, old_, paper = runs.get("s2_L4"), runs.get("s0_L4"), runs.get("s0_L4_paper")
    if new and old_:
        out += [f"- Ratios 0.5, 4R box, CSF: {stokes_u(new)[0]:.4f} with the jump term against "
                f"{stokes_u(old_)[0]:.4f} before it, a ratio of {stokes_u(new)[0] / stokes_u(old_)[0]:.3f} "
                f"(the missing stress predicts {(2 + 6 * 0.5) / (4 + 4 * 0.5):.3f} unbounded)"
                + (f", and eq. (3)'s form gave {stokes_u(paper)[0]:.4f}" if paper else "") + "."]
    return out


# the 8R runs at mu_r = kappa_r = 0.5 that vary what the Stokes limit does not contain
SPLIT_RUNS = (("L8_mk_stress", "ρ_r = c_p,r = 1"), ("L8_rho_stress", "ρ_r = 0.5, c_p,r = 1"),
              ("L8_cp_stress", "ρ_r = 1, c_p,r = 0.5"), ("L8_rho2_stress", "ρ_r = 2, c_p,r = 1"))


def split_account(runs, pct):
    """The density ratio's effect on the Stokes drop before the Marangoni stress's split by
    viscosity (s1_*) and after (s2_*), beside every ratio 0.5 (s2_L8_stress)."""
    if "s2_L8_stress" not in runs:
        return []

    def listing(prefix):
        return "; ".join(f"{tag}: {stokes_u(runs[prefix + n])[0]:.4f} ({pct(prefix + n)})"
                         for n, tag in SPLIT_RUNS if prefix + n in runs)
    b = stokes_u(runs["s2_L8_stress"])[0]
    out = [f"  In the 8R box at μ_r = κ_r = 0.5, against every ratio 0.5 ({b:.4f}, {pct('s2_L8_stress')} "
           "from the second method), the ratios the Stokes limit does not contain (the flow is steady and "
           "inertia-free, the temperature steady), one at a time:"]
    if any("s1_" + n in runs for n, _ in SPLIT_RUNS):
        out.append(f"  - before the split (`s1_*`): {listing('s1_')}. The density ratio moved the drop and "
                   "the heat capacity did not: the Marangoni stress took eq. 8's density weights, 1/2 on "
                   "each side at ρ_r = 1, where a tangential force across a step in μ must split by "
                   "viscosity to carry the sharp interface's shear (docs/model.md §4)"
                   + (f"; the 18R run then gave {stokes_u(runs['s1_L18_mk_stress'])[0]:.4f} "
                      f"({100 * (stokes_u(runs['s1_L18_mk_stress'])[0] / stokes_2d(0.5, 0.5) - 1):+.1f}% "
                      f"from the unbounded limit, {pct('s1_L18_mk_stress')} from the second method)"
                      if "s1_L18_mk_stress" in runs else "") + ";")
    out.append(f"  - with the split by viscosity: {listing('s2_')}.")
    return out


def plot_stokes(runs):
    """U* / unbounded limit against the box: the second method's lines, mpsph's runs as points."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    boxes, _ = stokes_boxes()
    fig, ax = plt.subplots(figsize=(6.5, 4.4))
    for r, colour in ((1.0, "C0"), (0.5, "C3")):
        sides = sorted(side for q, side in boxes if q == r)
        ax.plot(sides, [boxes[(r, k)]["extrapolated"] / stokes_2d(r, r) for k in sides], "-", color=colour,
                lw=1.0, label=f"second method, ratios {r:g}")
        series = {}
        for n, s in runs.items():
            if (n.startswith("s2_") and s["ratios"]["mu"] == r and s["R_over_dx"] == 10
                    and "_long" not in n and "_ca4" not in n):
                series.setdefault((n.endswith("_stress"), ratios_label(s)), []).append(
                    (box_side(s), stokes_u(s)[0] / stokes_2d(r, r)))
        for (stress, label), pts in sorted(series.items()):
            marker = ("o" if label == f"{r:g}" else "s") if stress else "x"
            x, y = np.asarray(sorted(pts)).T
            ax.plot(x, y, marker, color=colour, ls="none", ms=6, mfc="none" if stress else colour,
                    label=f"mpsph, {'surface stress' if stress else 'CSF'}, ratios {label}")
    ax.axhspan(0.97, 1.03, color="0.9", label="unbounded limit ± 3%")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xscale("log")
    ax.minorticks_off()
    sides = [4, 6, 8, 12, 16, 24, 32]
    ax.set_xticks(sides, labels=[str(k) for k in sides])
    ax.set_xlabel("box side / R")
    ax.set_ylabel("U* / unbounded Stokes limit")
    ax.set_title("Stokes-limit drop (2D, Re = Ma = 0.01) against the box, R/dx = 10")
    ax.legend(fontsize=7.5, loc="lower right")
    fig.tight_layout()
    fig.savefig(DOC.with_name("droplet_stokes.png"), dpi=120)


def net_force_account():
    """The bullet and table on what makes CSF's drop speed up, from jobs/stokes_net_force.py's
    histories."""
    path = KEPT / "net_force.json"
    if not path.exists():
        return []
    h = json.loads(path.read_text())
    csf, stress = h["csf"]["rows"], h["stress"]["rows"]
    low = min(range(len(csf)), key=lambda k: csf[k][3])
    s = [r[3] for r in stress[1:]]
    us = [r[2] for r in stress if r[0] >= 0.25 * stress[-1][0]]
    out = ["- What makes CSF's drop speed up, measured (jobs/stokes_net_force.py: the 4R box, ratios 1, to "
           f"t = {csf[-1][0]:.2f}; the total surface force on the drop's own particles along y in units of "
           "the exact Marangoni force, positive toward the cold wall, the table below): with CSF it starts "
           f"at {csf[0][3]:+.3f} on the lattice and falls as the drop moves, to {csf[low][3]:+.3f} at t = "
           f"{csf[low][0]:.3f}, a net push toward the hot wall, the way the drop moves, and U* rises with "
           "it; when the particles around the interface rearrange both fall back together. σ0κ∇C sums to "
           "zero over a closed interface only on the lattice; σ0 is 17 times the Marangoni stress's scale "
           "here (1/Ca); and a 2D drop answers a net force with a speed that grows with the box as ln(L/R) "
           "(the Stokes paradox), so the larger and the longer runs show more of it. With the surface "
           f"stress's form the force stays between {min(s):+.4f} and {max(s):+.4f} after the start, and U* "
           f"between {min(us):.4f} and {max(us):.4f} after t = {0.25 * stress[-1][0]:.2f}.", "",
           "  | t | drop moved / dx, CSF | U*, CSF | net force, CSF | U*, stress | net force, stress |",
           "  |---|---|---|---|---|---|"]
    dx = h["csf"]["dx"]
    for k in range(0, len(csf), 4):
        a, b = csf[k], stress[k]
        out.append(f"  | {a[0]:.3f} | {(a[1] - csf[0][1]) / dx:.2f} | {a[2]:.4f} | {a[3]:+.4f} | {b[2]:.4f} "
                   f"| {b[3]:+.4f} |")
    return out + [""]


# -- the 2D Stokes limit, checked numerically ----------------------------------------------
def check_stokes_2d(mu_r=0.5, k_r=0.5):
    """Residuals of the derived 2D solution: the biharmonic equation inside and outside, the
    interface conditions (kinematic, tangential velocity, tangential stress with the Marangoni
    stress) and the temperature conditions, by finite differences of the closed forms."""
    R, G, mu_o, sig_T = 1.0, 1.0, 1.0, -1.0
    mu_i = mu_r * mu_o
    A = 2 * G / (1 + k_r)                                  # interior temperature gradient
    U = -sig_T * A * R / (4 * (mu_o + mu_i))               # the derived migration velocity
    a, b, dd = -U / R**2, 2 * U, U * R**2
    psi_i = lambda r, t: (a * r**3 + b * r) * np.sin(t)    # noqa: E731
    psi_o = lambda r, t: dd / r * np.sin(t)                # noqa: E731
    T_i = lambda r, t: A * r * np.cos(t)                   # noqa: E731
    T_o = lambda r, t: (G * r + (A - G) * R**2 / r) * np.cos(t)   # noqa: E731
    e = 1e-4

    def vel(psi, r, t):
        ur = (psi(r, t + e) - psi(r, t - e)) / (2 * e) / r
        ut = -(psi(r + e, t) - psi(r - e, t)) / (2 * e)
        return ur, ut

    def tau(psi, r, t, mu):   # mu (r d(u_t / r)/dr + (1/r) du_r/dtheta)
        f = lambda rr, tt: vel(psi, rr, tt)[1] / rr        # noqa: E731
        dr = (f(r + e, t) - f(r - e, t)) / (2 * e)
        dth = (vel(psi, r, t + e)[0] - vel(psi, r, t - e)[0]) / (2 * e)
        return mu * (r * dr + dth / r)

    def biharmonic(psi, x, y):
        h = 2e-2
        f = lambda X, Y: psi(np.hypot(X, Y), np.arctan2(Y, X))  # noqa: E731
        lap = lambda X, Y: (f(X + h, Y) + f(X - h, Y) + f(X, Y + h) + f(X, Y - h) - 4 * f(X, Y)) / h**2  # noqa: E731
        return abs((lap(x + h, y) + lap(x - h, y) + lap(x, y + h) + lap(x, y - h) - 4 * lap(x, y)) / h**2)

    th = np.linspace(0.1, 3.0, 7)
    res = {
        "kinematic": max(
            abs(vel(psi_o, R, t)[0] - U * np.cos(t)) + abs(vel(psi_i, R, t)[0] - U * np.cos(t)) for t in th
        ),
        "tangential velocity": max(abs(vel(psi_o, R, t)[1] - vel(psi_i, R, t)[1]) for t in th),
        "tangential stress": max(
            abs(
                tau(psi_o, R, t, mu_o)
                - tau(psi_i, R, t, mu_i)
                + sig_T * (T_o(R, t + e) - T_o(R, t - e)) / (2 * e) / R
            )
            for t in th
        ),
        "temperature": max(abs(T_o(R, t) - T_i(R, t)) for t in th),
        "heat flux": max(
            abs((T_o(R + e, t) - T_o(R - e, t)) / (2 * e) - k_r * (T_i(R + e, t) - T_i(R - e, t)) / (2 * e))
            for t in th
        ),
        "biharmonic": max(biharmonic(psi_i, 0.3, 0.2), biharmonic(psi_o, 1.7, 1.1)),
    }
    return U / (abs(sig_T) * G * R / mu_o), res


# -- the report ---------------------------------------------------------------------------------
# the revision whose symmetry faces reflect the particles in front of them (before it: fixed dummies)
REFLECTIONS = "00c1f56"


def symmetry_line(runs):
    """How many kept runs of the cases with symmetry sides were made with the fixed dummies."""
    sided = [s for s in runs.values() if s.get("case") in ("droplet2d", "droplet3d")]
    when = [made_before(s.get("git_revision"), REFLECTIONS) for s in sided]
    old, unknown = when.count(True), when.count(None)
    if not old and not unknown:
        return []
    return [f"Of the {len(sided)} kept runs of droplet2d and droplet3d (symmetry sides), {old} were made "
            f"before revision {REFLECTIONS}, with fixed dummy particles behind the symmetry faces, and "
            f"{unknown} record no revision (made before summaries kept one), where the faces now reflect the "
            "particles in front of them (docs/model.md §3): their figures are those of the dummies until "
            "they are run again.", ""]


def report(runs, argv):
    lines = ["# Drops: thermocapillary migration, the Laplace pressure and the oscillating drop", "",
             f"Regenerate: `.venv/bin/python jobs/validate_droplet.py{' ' + ' '.join(argv) if argv else ''}` "
             "(runs what is missing; `--report-only` rebuilds this page from the summaries kept in "
             "`docs/validation/data/droplet/`).", "",
             f"Machine: {platform.node()}, {os.cpu_count()} cores; one numba thread per run, the midpoint "
             "rule (the 2D drops' case files take kick-drift-kick since these runs, which gives the same "
             "errors to a few hundredths of a point: docs/validation/pareto.md).", "",
             "The code columns give the revision each run was made by; \"with changes\": the tree had "
             "modified tracked files when it started (until 2026-12-17 an edit to the docs or the jobs "
             "counted too; since then only the package's code, `mpsph/`).", ""]
    lines += symmetry_line(runs)
    mig2 = sorted(
        (s for n, s in runs.items() if n.startswith("m2_") and case_row(n)), key=lambda s: s["R_over_dx"]
    )
    mig3 = sorted(
        (s for n, s in runs.items() if n.startswith("d3_") and case_row(n)), key=lambda s: s["R_over_dx"]
    )
    s2, s3 = stokes_2d(0.5, 0.5), stokes_3d(0.5, 0.5)
    lines += ["## Thermocapillary migration", "",
              "The benchmark of docs/model.md §9 (cases/droplet2d.toml, droplet3d.toml): Re = Ma = 0.72, Ca "
              "= 0.0576, R = 0.5, every drop/ambient ratio 0.5, a 4R box (3D: cube) with the drop at its "
              "centre, walls at the bottom (T = 0) and top (T = 2) with T linear between them at the start, "
              "symmetry sides. Units: U_R = |σ_T||∇T|R/μ = 1, times in R/U_R. U* = |v_drop|/U_R, v_drop the "
              "mass-weighted mean velocity of the drop's particles.", "",
              "![U*(t)](droplet.png)", "",
              "| scene | R/dx | particles | steps | t U_R/R at the end | U* at the end | U* plateau (mean, t "
              "U_R/R 1 to 2) | plateau / unbounded Stokes limit | plateau / Ma (2013), 2D | code | wall s |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    ref = ma_2013_plateau()
    for s, lim in [(s, s2) for s in mig2] + [(s, s3) for s in mig3]:
        end, mean = plateau(s)
        vs = f"{mean / ref:.3f}" if s in mig2 else ""
        lines.append(f"| {scene_label(s)} | {s['R_over_dx']:g} | {s['particles']} | {s['steps']} | "
                     f"{s['t_end'] / s['radius']:.2f} | {end:.4f} | {mean:.4f} | {mean / lim:.3f} | {vs} | "
                     f"{revision(s)} | {s['wall_time_s']:.0f} |")
    if len(mig2) >= 2:
        a, b = plateau(mig2[-2])[1], plateau(mig2[-1])[1]
        verdict = "met" if abs(a - b) / b < 0.03 else "not met"
        lines += ["", "Convergence, 2D: the plateaus of the two finest runs (R/dx = "
                  f"{mig2[-2]['R_over_dx']:g}, {mig2[-1]['R_over_dx']:g}) differ by "
                  f"{100 * abs(a - b) / b:.1f}% (target 3%: {verdict})."]
    got = [runs.get(f"m2_r{r}") for r in STUDY]
    lines += study_lines("the 2D plateau U*", got, lambda g: plateau(g)[1], ref,
                         f"Ma (2013)'s {ref:.4f}", lambda v: f"{v:.4f}")
    one = [(s, runs.get(f"m2_r{round(2 * s['R_over_dx'])}_pass1")) for s in mig2]
    one = [(s["R_over_dx"], plateau(q)[1], plateau(q)[1] / ref - 1) for s, q in one if q is not None]
    if one:
        lines += [
            "",
            "The case averages the curvature in three passes (`numerics.curvature_passes = 3`, the "
            "oscillating drop's setting). With one pass, the code's default, with which the candidates below "
            "were run, the plateaus are "
            + ", ".join(f"{p:.4f} at R/dx = {r:.0f} ({100 * d:+.1f}% from the reference)" for r, p, d in one)
            + ".",
        ]
    if len(mig3) >= 2:
        a, b = plateau(mig3[-2])[1], plateau(mig3[-1])[1]
        top = mig3[-1]
        cost = top["wall_time_s"] * (10 / top["R_over_dx"]) ** 5 * (2.0 * top["radius"] / top["t_end"])
        if not all(runs.get(f"d3_r{r}_quarter") for r in QUARTER_STUDY):
            lines += ["", f"Convergence, 3D: R/dx = {mig3[-2]['R_over_dx']:g} and {top['R_over_dx']:g} "
                      f"differ by {100 * abs(a - b) / b:.1f}%."]
        if top["R_over_dx"] < 10:
            lines[-1] += (f" R/dx = 10 in the 4R cube would take about {cost / 3600:.1f} hours of one core "
                          "here to t U_R/R = 2 (particles as (R/dx)³, steps as (R/dx)², from the finest "
                          "run's wall time): not run.")
        p3 = runs.get("d3_r12_pass3")
        if p3 is not None:
            one3 = next(s for s in mig3 if s["R_over_dx"] == p3["R_over_dx"])
            lines += ["With the 2D case's three passes of the curvature average the 3D plateau at R/dx "
                      f"{p3['R_over_dx']:g} is {plateau(p3)[1]:.4f}, "
                      f"{100 * (plateau(p3)[1] / plateau(one3)[1] - 1):+.1f}% against one pass (the 3D case "
                      "keeps one)."]
    lines += quarter_study_lines(runs)
    lines += stokes3d_lines(runs)
    near = [s for s in mig2 if abs(plateau(s)[1] / ref - 1) < 0.03]

    def resolutions(sel):
        return ", ".join(f"R/dx {s['R_over_dx']:g}" for s in sel) or "no resolution"
    lines += ["", f"The walls at 2R: the unbounded Stokes limits are {s2:.4f} (2D, below) and {s3:.4f} (3D, "
              "Young, Goldstein & Block 1959); the ratio column is how much of that speed the drop keeps "
              "between the walls of the benchmark box, with its finite Re and Ma; after the plateau the hot "
              "wall, 1.5R above the drop's top at the start, slows it as it comes nearer.", "",
              "The reference simulation (the plot, and the column against it): U*(t) for exactly this scene "
              f"from {MA_2013_SOURCE}. Its plateau, over the same window t U_R/R 1 to 2, is {ref:.4f}. "
              "mpsph's 2D plateaus are "
              + ", ".join(f"{100 * (plateau(s)[1] / ref - 1):+.1f}% (R/dx "
                          f"{s['R_over_dx']:g})" for s in mig2)
              + " from it: within 3% at " + resolutions(near)
              + (" and not at "
                 f"{resolutions([s for s in mig2 if s not in near])}" if len(near) < len(mig2) else "")
              + ". The target's verdict is the convergence study's (above), not one resolution's."]
    stress = [runs[f"m2_r{r}_stress"] for r in (20, 30, 40) if f"m2_r{r}_stress" in runs]
    csf = [next(c for c in mig2 if c["R_over_dx"] == s["R_over_dx"]) for s in stress]
    closer = [s for s, c in zip(stress, csf) if abs(plateau(s)[1] / ref - 1) < abs(plateau(c)[1] / ref - 1)]
    if stress:
        lines += ["", "With the surface stress's form (`numerics.surface_force = \"stress\"`, the Stokes "
                  "runs below) the plateaus are " + ", ".join(
                      f"{plateau(s)[1]:.4f} at R/dx {s['R_over_dx']:g} "
                      f"({100 * (plateau(s)[1] / ref - 1):+.1f}%)"
                      for s in stress) + " from the reference, where CSF's, at the same resolutions, are "
                  + ", ".join(f"{100 * (plateau(c)[1] / ref - 1):+.1f}%" for c in csf)
                  + ": the stress form is the closer at "
                  f"{resolutions(closer) if closer else 'none of them'}. The benchmark keeps CSF; its drift "
                  "with σ0 does not reach the benchmark over the window (a quarter of σ0, the candidates "
                  "below). Why the stress form runs faster than CSF here (Re = Ma = 0.72) from R/dx 15 and "
                  "not in the Stokes runs at the same ratios (4R box: slower, 6R: the same) is not found "
                  "here."]
    lines += migration_before_after(runs, ref)
    lines += split_reruns(runs) + [""]
    lim, res = check_stokes_2d()
    lines += ["### The 2D Stokes limit", "",
              "A circular drop of radius R, viscosity μ_i = μ_r μ_o and conductivity k_r k_o in an unbounded "
              "fluid with the far-field gradient G ê_x; Stokes flow, pure conduction, σ = σ0 + σ_T (T − "
              "T0).", "",
              "- Temperature: T_i = A r cos θ, T_o = (G r + B/r) cos θ; continuity of T and of k ∂T/∂r at r "
              "= R give A = 2G/(1 + k_r), B = (A − G)R².",
              "- Flow, in the frame at rest far away, stream function ψ = f(r) sin θ (u_r = ψ_θ/r, u_θ = "
              "−ψ_r): outside f_o = d/r, the potential dipole (a migrating drop is force-free, so the "
              "Stokeslet r ln r, whose absence makes 2D Stokes flow past a towed body impossible, is not "
              "needed); inside f_i = a r³ + b r.",
              "- The interface moves with the drop, u_r = U cos θ on both sides: d = UR², aR² + b = U; the "
              "tangential velocity is continuous: 3aR² + b = −U; so a = −U/R², b = 2U.",
              "- Tangential stress: τ_rθ = μ(r ∂(u_θ/r)/∂r + r⁻¹∂u_r/∂θ) is −4μ_o U sin θ/R outside and "
              "+4μ_i U sin θ/R inside; the balance τ_o − τ_i + R⁻¹∂σ/∂θ = 0 with ∂σ/∂θ = −σ_T A R sin θ "
              "gives U = −σ_T A R / (4(μ_o + μ_i)).",
              f"- Hence U/U_R = 1 / (2(1 + μ_r)(1 + k_r)), U_R = |σ_T| G R/μ_o: {stokes_2d(0.5, 0.5):.4f} "
              f"for ratios 0.5 and {stokes_2d(1, 1):.4f} for ratios 1 (3D: {stokes_3d(0.5, 0.5):.4f} and "
              f"{stokes_3d(1, 1):.4f}). Like its 3D counterpart it vanishes for a rigid drop (μ_r → ∞) and a "
              "perfect conductor (k_r → ∞).",
              "- With the shear stress μ ∂u_θ/∂r alone (what a viscous operator that tends to ∇·(μ∇v) "
              "imposes at the interface) the same flow gives −2μ_o U sin θ/R outside and +6μ_i U sin θ/R "
              "inside, so U = −σ_T A R/(2μ_o + 6μ_i): (4 + 4μ_r)/(2 + 6μ_r) times the speed above, "
              f"{(4 + 4 * 0.5) / (2 + 6 * 0.5):.3f} at μ_r = 0.5 and 1 at μ_r = 1. In 3D, from Young, "
              "Goldstein & Block's flow in the same way (τ_o = −3μ_o U sin θ/R, τ_i = 4.5μ_i U sin θ/R "
              "against −1.5 and 6 with ∂u_θ/∂r alone): (3 + 4.5μ_r)/(1.5 + 6μ_r), "
              f"{(3 + 4.5 * 0.5) / (1.5 + 6 * 0.5):.3f} at μ_r = 0.5.", "",
              "Check (`check_stokes_2d` in the job): the closed forms evaluated by finite differences give "
              f"U/U_R = {lim:.6f} for ratios 0.5 and the residuals below (all at rounding and truncation "
              "level):", "",
              "| condition | largest residual |", "|---|---|"]
    lines += [f"| {k} | {v:.1e} |" for k, v in res.items()]
    lines += stokes_runs(runs)
    lap = sorted(
        (s for n, s in runs.items() if n.startswith("l2_") and "rho" not in n and "_stress" not in n),
        key=lambda s: (s["sharpness"], s["R_over_dx"]),
    )
    lap_stress = sorted((s for n, s in runs.items() if n.startswith("l2_") and n.endswith("_stress")),
                        key=lambda s: s["R_over_dx"])
    rat = sorted(
        (s for n, s in runs.items() if n.startswith("l2_r30_rho") or n == "l2_r30"),
        key=lambda s: s["ratios"]["rho"],
    )
    lines += ["", "## Laplace pressure and spurious currents", "",
              "cases/laplace2d.toml: a drop of R = 0.5 at rest in a periodic box of 4R, Re = 10, Ca = 1 (σ0 "
              "= 0.05), started at the Laplace pressure. dp = the mean pressure of the drop's particles more "
              "than 3h inside the interface minus that of the ambient particles more than 3h outside, at the "
              "end (t = 3, about two capillary times); max |v| is the largest speed of any particle then, in "
              "units of U = 1 (the capillary velocity σ0/μ is 1 as well).", "",
              "| R/dx | Θ (ε/P0) | dp / (σ/R) − 1 | max \\|v\\| |", "|---|---|---|---|"]
    for s in lap:
        lines.append(f"| {s['R_over_dx']:g} | {s['sharpness']:g} | {100 * s['dp_error']:+.2f}% | "
                     f"{s['v_spurious_max']:.2e} |")
    if lap_stress:
        lines += ["", "With the surface stress's form (`numerics.surface_force = \"stress\"`, no Θ): "
                  + ", ".join(f"dp / (σ/R) − 1 = {100 * s['dp_error']:+.2f}% and max |v| "
                              f"{s['v_spurious_max']:.2e} at R/dx = "
                              f"{s['R_over_dx']:g}" for s in lap_stress) + "."]
    lines += laplace_convergence(lap)
    lines += ["", "Density ratio (drop/ambient; R/dx = 15, no Θ):", "",
              "| ρ_d/ρ_o | dp / (σ/R) − 1 | max \\|v\\| | steps |", "|---|---|---|---|"]
    for s in rat:
        lines.append(f"| {s['ratios']['rho']:g} | {100 * s['dp_error']:+.2f}% | {s['v_spurious_max']:.2e} | "
                     f"{s['steps']} |")
    osc = sorted(
        (s for n, s in runs.items() if n.startswith("o2_r") and "_box" not in n), key=lambda s: s["R_over_dx"]
    )
    lines += ["", "## Oscillating drop", "",
              "cases/oscillation2d.toml: released at rest from an ellipse of semi-axes 1.1R and R/1.1 in a "
              "periodic box of 10R, La = Re/Ca = 1e5, equal densities and viscosities, the curvature "
              "averaged over the interface in three passes (`numerics.curvature_passes = 3`). Lamb's "
              "inviscid period of the n = 2 mode is 2π/ω with ω² = 6σ/((ρ_d + ρ_o)R³). Measured: the time "
              "between every other zero crossing of the deformation (a_x − a_y)/(a_x + a_y), a full period "
              "each. *Band alone* is the lengthening that the width of the interface band explains by itself "
              "(`band_period_factor`: the surface force acts on particles up to a kernel radius from the "
              "interface, where the mode's radial velocity is smaller than at the interface, and by virtual "
              "work the restoring force falls by its weighted mean over the band; computed on the initial "
              "ellipse).", "",
              r"| R/dx | particles | periods / Lamb's | mean | band alone | mean \|r − R\| of the band / dx "
              "| wall s |",
              "|---|---|---|---|---|---|---|"]
    means, rest = [], []
    for s in osc:
        ps = periods(s)
        band, width = band_period_factor([f"geometry.resolution={round(2 * s['R_over_dx'])}"])
        means.append((s["R_over_dx"], np.mean(ps) if ps else math.nan))
        rest.append(means[-1][1] / band - 1)
        lines.append(f"| {s['R_over_dx']:g} | {s['particles']} | "
                     f"{', '.join(f'{p:.3f}' for p in ps) or '(no full period)'} | {means[-1][1]:.3f} | "
                     f"{band:.3f} | {width:.2f} | {s['wall_time_s']:.0f} |")
    boxes = [(k, runs.get(f"o2_r40_box{k}")) for k in (4, 6, 8)] + [
        (10, next((s for s in osc if s["R_over_dx"] == 20), None))
    ]
    boxes = [(k, periods(s)[0]) for k, s in boxes if s is not None and periods(s)]
    if boxes:
        lines += ["", "The images of the drop in the periodic box (R/dx = 20, the first full period):", "",
                  "| box side / R | period / Lamb's |", "|---|---|"]
        lines += [f"| {k} | {p:.4f} |" for k, p in boxes]
        big = [p for k, p in boxes if k >= 6]
        if len(boxes) == 4:
            lines += ["", f"The 4R box lengthens the period by {100 * (boxes[0][1] / boxes[-1][1] - 1):.1f}% "
                      "against the 10R box; from 6R up the periods agree within "
                      f"{100 * (max(big) / min(big) - 1):.1f}%."]
    base = runs.get("o2_r40_box6")
    sens = {name: runs.get(f"o2_r40_box6_{name}") for name in SENSITIVITY}
    if base is not None and periods(base):
        p0, u0 = periods(base)[0], mode_speed(base)

        def row(label, s):
            ps = periods(s)
            vmax = column(s, "v_max").max() / u0
            against = "" if s is base else f"{100 * (ps[0] / p0 - 1):+.1f}%" if ps else ""
            return (f"| {label} | {', '.join(f'{q:.3f}' for q in half_periods(s))} | "
                    f"{f'{ps[0]:.4f}' if ps else '(no full period)'} | {against} | {vmax:.1f} |")
        lines += ["", "What else the period depends on (R/dx = 20, 6R box, the first full period; one "
                  "setting changed at a time). *Half periods* are the times between successive zero "
                  "crossings of the deformation against half Lamb's period; the last column is the largest "
                  "particle speed over the run against the mode's peak speed at the interface, ω(a − R) = "
                  f"{u0:.4f}:", "",
                  "| variant | half periods / Lamb's | period / Lamb's | against the case's settings | "
                  "largest \\|v\\| / mode's |",
                  "|---|---|---|---|---|",
                  row("the case's settings (3 passes, h = 4/3 dx, quintic, δρ = 0.0125, La = 1e5, transport "
                      "velocity 15 P0)", base)]
        lines += [
            row(label, sens[name]) for name, (_, label) in SENSITIVITY.items() if sens[name] is not None
        ]
    if means and not math.isnan(means[-1][1]):
        r, m = means[-1]
        lines += ["", "Target: within 5% of Lamb's, by the convergence study below, not by one run. The "
                  f"finest run, R/dx = {r:g}, is {100 * (m - 1):+.1f}% (R/dx = "
                  f"{', '.join(f'{q:g}: {100 * (p - 1):+.1f}%' for q, p in means)}). The width of the "
                  "interface band explains nearly all of it: measured / band alone is "
                  f"{', '.join(f'{100 * q:+.1f}%' for q in rest)} at R/dx = "
                  f"{', '.join(f'{q:g}' for q, _ in means)}. So the error is the CSF force's, first order "
                  "in dx/R (the force acts on particles a mean 0.75 dx from the interface, where the mode "
                  "moves more slowly than at it), and it falls with resolution."]
    got = [runs.get(f"o2_r{r}") for r in STUDY]
    lines += study_lines("the mean period / Lamb's", got,
                         lambda g: float(np.mean(periods(g))) if periods(g) else math.nan, 1.0,
                         "Lamb's period", lambda v: f"{v:.4f}")
    st3, st1 = runs.get("o2_r40_box6_static"), runs.get("o2_r40_box6_static_pass1")
    one = sens.get("pass1")
    if (
        base is not None
        and periods(base)
        and st3 is not None
        and st1 is not None
        and one is not None
        and periods(one)
    ):
        u0 = mode_speed(base)

        def late(s, name="v_max"):          # past the start from the Laplace pressure step
            return column(s, name)[column(s, "t") > 1.0]

        def jump(s):                        # the pressure jump's mean and spread against Laplace's
            e = 100 * (late(s, "dp_measured") / s["dp_laplace"] - 1)
            return f"{e.mean():+.1f}% (standard deviation {e.std():.1f}%)"
        lines += ["", "Why three passes. The CSF force's spurious currents grow as σ/μ and the mode's speed "
                  "as √(σ/R), so at La = 1e5 they are as fast as the mode: the same drop at rest (R/dx = "
                  f"20, 6R box) moves its particles at up to {late(st1).max() / u0:.1f} times the mode's "
                  f"peak speed after t = 1 with the curvature averaged once, {late(st3).max() / u0:.1f} "
                  f"times with three passes, and its pressure jump over that time is {jump(st1)} and "
                  f"{jump(st3)} off Laplace's. That noise lengthens the period: one pass gives "
                  f"{periods(one)[0]:.4f}, three {periods(base)[0]:.4f}. Each pass averages over the "
                  "interface particles within a kernel support, so more passes filter the curvature along "
                  "the interface further; the migrating drop (cases/droplet2d.toml) averages in three "
                  "passes too, the 3D drop and the drop at rest keep the default, one pass."]
    las = {name: sens.get(name) for name in ("la1e4", "la3e5", "la1e6")}
    if base is not None and periods(base) and all(s is not None and periods(s) for s in las.values()):
        p0 = periods(base)[0]
        d = {name: 100 * (periods(s)[0] / p0 - 1) for name, s in las.items()}
        noise = {name: column(s, "v_max").max() / mode_speed(s) for name, s in [("1e5", base), *las.items()]}
        lines += ["", "Viscosity. Against La = 1e5, ten times the viscosity lengthens the period by "
                  f"{d['la1e4']:+.1f}%; less viscosity changes it by {d['la3e5']:+.1f}% (La = 3e5) and "
                  f"{d['la1e6']:+.1f}% (1e6), while the largest particle speed goes from "
                  f"{noise['la1e4']:.1f} (La = 1e4) and {noise['1e5']:.1f} (1e5) to {noise['la3e5']:.1f} "
                  f"(3e5) and {noise['la1e6']:.1f} (1e6) times the mode's. So at La = 1e5 the viscous "
                  "lengthening that Lamb's inviscid period leaves out is under 1%. The previous version of "
                  "this report, with one pass of the curvature average, read 3% of the period as viscous (a "
                  "Stokes-layer estimate, (n/2)√(ν/2ω)/R, our own and not a published formula); that "
                  "reading is withdrawn: most of them were the spurious currents' (one pass against three: "
                  f"{100 * (periods(sens['pass1'])[0] / p0 - 1):+.1f}%, above)."]
    pairs = [(q, runs.get(f"o2_r{2 * q}_box6"), runs.get(f"o2_r{2 * q}_box6_eq3")) for q in (15, 20)]
    pairs = [(q, periods(a)[0], periods(b)[0]) for q, a, b in pairs if a is not None and b is not None
             and periods(a) and periods(b)]
    if pairs:
        lines += ["", "Keeping the particles ordered. A background pressure in the momentum equation, as "
                  "eq. (3) has it, instead of the transport velocity changes the period by "
                  f"{', '.join(f'{100 * (b / a - 1):+.1f}%' for _, a, b in pairs)} at R/dx = "
                  f"{', '.join(str(q) for q, _, _ in pairs)} (6R box); the case keeps the code's default, "
                  "the transport velocity (Taylor–Green's decay rate 3.3% off with it, 45% with eq. 3's "
                  "P0)."]
    lines += [""]
    lines += ["## What the model does here (departures from the paper, each measured)", "",
              "- Curvature: eq. (9) as printed normalises by Σ|r·∇W|V, which assumes a full, isotropic "
              "neighbourhood; among the interface particles it has none, and the force on a circle comes out "
              "10% too large at R/dx = 15, 20 and 30 alike. mpsph corrects the kernel gradient on the "
              "neighbours present (tr(A M⁻¹)), which gives the force on a circle within 0.2% "
              "(`numerics.curvature = \"paper\"` restores eq. 9).",
              "- Each side of the interface sees the curvature of its own layer, 1/(R ∓ dx/2), and a "
              "particle is in balance when the pressure jump equals σ times its own curvature: the jump "
              "settled at the outer side's σ/(R + dx/2), 3.3% low at R/dx = 15. The curvature is therefore "
              "averaged over the interface particles (the other phase's with its sign reversed).",
              "- The surface force per unit mass uses V_i/m_i, as the pressure term does, not 1/ρ_i: with "
              "1/ρ_i the drop's own compression (ρ/ρ0 = 1.04 under the Laplace pressure at c = 1.4) weakened "
              "the force by 4% against the pressure gradient.",
              "- The viscous force of the viscosity jump, (∇v)ᵀ·∇μ/ρ, which the Hu & Adams pair form leaves "
              "out (above, \"Why the drop ran 20% fast\").",
              "- An option, not in the paper: the surface force as the divergence of the surface stress σ(I "
              "− nn)|∇C| (`numerics.surface_force = \"stress\"`), which exerts no net force (the Stokes runs "
              "above).", ""]
    return "\n".join(lines)


def ma_2013_plateau():
    """The reference curve's mean U* over PLATEAU."""
    t, u = np.asarray(MA_2013_U_STAR).T
    return float(u[(t >= PLATEAU[0]) & (t <= PLATEAU[1])].mean())


def plot(runs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for n, s in sorted(runs.items()):
        if not (n.startswith("m2_") or n.startswith("d3_")) or not case_row(n):
            continue
        t = column(s, "t") / s["radius"]
        ax.plot(t, column(s, "u_star"), ("-" if n.startswith("m2_") else "--"),
                label=f"{'2D' if n.startswith('m2_') else '3D'}, R/dx = {s['R_over_dx']:g}")
    if "m0_r30" in runs:
        s = runs["m0_r30"]
        ax.plot(column(s, "t") / s["radius"], column(s, "u_star"), color="0.6", lw=0.8,
                label="2D, R/dx = 15, before the viscous jump term (483a45c)")
    t, u = np.asarray(MA_2013_U_STAR).T
    ax.plot(t, u, "ko", ms=3.5, label="Ma (2013), 2D, digitised (secondary)")
    ax.axhline(stokes_2d(0.5, 0.5), color="k", lw=0.8, ls=":", label="2D Stokes, unbounded")
    ax.axhline(stokes_3d(0.5, 0.5), color="gray", lw=0.8, ls="-.", label="3D Stokes (YGB), unbounded")
    ax.set_xlabel("t U_R / R")
    ax.set_ylabel("U* = |v_drop| / U_R")
    ax.set_ylim(0, 0.3)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    ax.set_title("Thermocapillary migration, Re = Ma = 0.72, Ca = 0.0576, ratios 0.5")
    fig.tight_layout()
    fig.savefig(DOC.with_suffix(".png"), dpi=120)


def write_report(argv):
    runs = load_all()
    DOC.write_text(report(runs, argv))
    plot(runs)
    plot_stokes(runs)
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main(__doc__, CAMPAIGN, KEPT, one, write_report)
