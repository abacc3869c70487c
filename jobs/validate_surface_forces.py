"""The interface's forces on their own against exact integrals: the colour band, the
Marangoni force and the normal force of a flat interface, a circle and a sphere at the start of
the drop cases (mpsph.app.surface_check), over resolution, density ratio and a shaken lattice.

    .venv/bin/python jobs/validate_surface_forces.py                # about a minute; the report
    .venv/bin/python jobs/validate_surface_forces.py --report-only  # the report from the kept figures

Figures are kept in docs/validation/data/surface-forces.json; the report is
docs/validation/surface-forces.md.
"""
import argparse
import json
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from mpsph.app.surface_check import compare, drop_share  # noqa: E402
from mpsph.setup.case import load  # noqa: E402

DOC = ROOT / "docs" / "validation" / "surface-forces.md"
DATA = ROOT / "docs" / "validation" / "data" / "surface-forces.json"

STRESS = "numerics.surface_force=stress"

# (case, shape, settings)
RUNS = (
    [
        ("droplet2d", "flat", [f"geometry.resolution={n}", f"physics.ratios.rho={r}"])
        for n in (20, 30, 60)
        for r in (1.0, 0.5, 0.1)
    ]
    + [
        ("droplet2d", "circle", [f"geometry.resolution={n}"] + shake)
        for n in (20, 30, 40, 60)
        for shake in ([], ["initial.perturb=0.1"])
    ]
    + [
        ("droplet2d", "circle", [f"geometry.resolution={n}", f"physics.ratios.rho={r}"])
        for n in (30, 60)
        for r in (1.0, 0.1)
    ]
    + [
        ("droplet2d", "flat-walls", [f"geometry.resolution={n}", f"physics.ratios.rho={r}"])
        for n in (20, 30, 60)
        for r in (1.0, 0.5, 0.1)
    ]
    + [
        ("droplet2d", "circle", [f"geometry.resolution={n}", "geometry.drop.center=[0,1]"])
        for n in (20, 30, 60)
    ]
    + [
        (
            "droplet2d",
            "circle",
            ["geometry.resolution=30", "geometry.drop.center=[0,1]", f"physics.ratios.rho={r}"],
        )
        for r in (1.0, 0.1)
    ]
    + [
        ("droplet3d", "flat", ["geometry.resolution=12"]),
        ("droplet3d", "flat-walls", ["geometry.resolution=12"]),
    ]
    + [
        ("droplet3d", "circle", ["geometry.resolution=16", f"geometry.drop.center={c}"])
        for c in ("[0,1,1]", "[0,1,0]")
    ]
    + [
        ("droplet3d", "circle", [f"geometry.resolution={n}"] + shake)
        for n in (12, 16)
        for shake in ([], ["initial.perturb=0.1"])
    ]
    # the surface stress's form (numerics.surface_force = "stress"): the plane, and the circle on
    # the lattice and shaken
    + [("droplet2d", "flat", ["geometry.resolution=30", STRESS])]
    + [
        ("droplet2d", "circle", [f"geometry.resolution={n}", STRESS] + shake)
        for n in (30, 60)
        for shake in ([], ["initial.perturb=0.1"])
    ]
)


def campaign():
    out = []
    for case, shape, sets in RUNS:
        r = compare(load(ROOT / "cases" / f"{case}.toml", sets), shape)
        r.update(
            case=case,
            sets=sets,
            perturb=next((float(s.split("=")[1]) for s in sets if "perturb" in s), 0.0),
            form="stress" if STRESS in sets else "csf",
            share=drop_share(load(ROOT / "cases" / f"{case}.toml", sets))[0] if shape == "circle" else 1.0,
        )
        print(f"{case} {shape:6s} {' '.join(sets):45s} colour {r['colour']:.4f}  Marangoni "
              f"{r['marangoni'][1]:+.4f}  normal {r['normal'][1]:+.4f}  total "
              f"{r['total'][1]:+.4f}", flush=True)
        out.append(r)
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps({"machine": f"{platform.node()}, {platform.machine()}, {os.cpu_count()} cores",
                                "runs": out}, indent=1) + "\n")


def report():
    every = json.loads(DATA.read_text())["runs"]
    runs = [r for r in every if r["form"] == "csf"]          # the bullets below but the last are CSF's
    stress = [r for r in every if r["form"] == "stress"]
    lines = ["# The interface's forces on their own", "",
             "Regenerate: `.venv/bin/python jobs/validate_surface_forces.py` (about a minute), or "
             "`--report-only` from `docs/validation/data/surface-forces.json`.", "",
             "At the start of cases/droplet2d.toml and droplet3d.toml (the particle lattice, T linear "
             "between the walls, so grad T = G e_y; `initial.perturb` shakes the lattice by that fraction of "
             "dx), the totals of the rates stage's own surface force (`python -m mpsph.app.surface_check`, "
             "mpsph.app.surface_check.surface_forces) against the integrals over a sharp interface: the "
             "colour band sum |grad C| V against the length (area); the Marangoni force (I - n n) sigma_T "
             "grad T, and the normal force sigma(T) kappa grad C, in units of the exact Marangoni force. "
             "Flat: the plane x = 1 between the phases, totals over 0.5 < y (z) < 1.5, where the exact "
             "normal force is 0. Circle (sphere): the drop of the case, R = 0.5, where the exact Marangoni "
             "force is pi R sigma_T G e_y (8/3 pi R^2 sigma_T G e_y) and the exact normal force its "
             "opposite, so that the total of surface tension on a closed interface vanishes. The x (and z) "
             "components vanish to roundoff on the lattice and are left out.", "",
             "The curvature column is the band's mean of kappa R / (d - 1), weighted by |grad C| V, kappa "
             "for the outward normal (mpsph.app.surface_check.band_curvature): 1 for the sharp circle or "
             "sphere.", "",
             "Where the interface meets a face. *flat-walls*: the same plane, totals over all of it, to the "
             "y walls (no-slip, fixed T) and in 3D the z symmetry faces that it meets. *Cut drops*: the drop "
             "centred on the symmetry face x = 0 (a half; 3D also on z = 0, a quarter), whose exact "
             "integrals are that share of the whole drop's (the normal force along y too; along x it pulls "
             "the drop onto the face). The wall particles take the phase of most of the fluid within their "
             "kernel (docs/model.md §4); a symmetry face reflects the particles in front of it (§3).", "",
             "The form column is numerics.surface_force: CSF (the default) or the divergence of the surface "
             "stress (docs/model.md §4), whose Marangoni column is the part of its force tangential to the "
             "interface on each particle.", "",
             "| case | form | shape | share of the drop | R/dx | density ratio | shaken | colour / exact | "
             "Marangoni (exact 1) | normal | total (exact: flat 1, closed 0) | curvature (exact 1) "
             "|", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in every:
        lines.append(f"| {r['case']} | {r['form']} | {r['shape']} | {r.get('share', 1.0):g} | "
                     f"{r['R_over_dx']:g} | {r['ratios']['rho']:g} | {r['perturb']:g} | {r['colour']:.4f} | "
                     f"{r['marangoni'][1]:.4f} | {r['normal'][1]:+.4f} | {r['total'][1]:+.4f} | "
                     f"{'' if r['curvature'] is None else format(r['curvature'], '.4f')} |")
    def totals(pred):
        return ", ".join(f"{100 * r['total'][1]:+.1f}% (R/dx {r['R_over_dx']:g})" for r in runs if pred(r))

    def lattice(case, rho):
        return lambda r: (r["shape"] == "circle" and r["case"] == case and not r["perturb"]
                          and r["ratios"]["rho"] == rho and r.get("share", 1.0) == 1.0)

    def cut(case, share, rho=0.5):
        return [
            r
            for r in runs
            if r["case"] == case
            and r["shape"] == "circle"
            and r.get("share", 1.0) == share
            and r["ratios"]["rho"] == rho
        ]
    walls = [r for r in runs if r["shape"] == "flat-walls"]
    whole = {r["R_over_dx"]: r for r in cut("droplet2d", 1.0) if not r["perturb"]}
    # the half drop's Marangoni force against the whole drop's at the same resolution
    half_gap = max(abs(r["marangoni"][1] / whole[r["R_over_dx"]]["marangoni"][1] - 1)
                   for r in cut("droplet2d", 0.5) if r["R_over_dx"] in whole)
    m = [r["marangoni"][1] for r in runs if r["shape"] == "circle" and r.get("share", 1.0) == 1.0]
    lines += [
        "",
        "## What it shows",
        "",
        "- The Marangoni force has its exact size on the flat interface to "
        f"{100 * max(abs(r['marangoni'][1] - 1) for r in runs if r['shape'] == 'flat'):.2f}% at every "
        f"resolution and density ratio; on the circle and the sphere it is {100 * (min(m) - 1):.1f}% "
        f"to {100 * (max(m) - 1):.1f}% high, the same excess as the colour band's own integral over "
        "the perimeter (largest at the density ratio 0.1). Not the 20% by which the migrating drop "
        "ran fast before the viscous force of the viscosity jump was added "
        "(docs/validation/droplet.md).",
        "- On the closed interface the normal force with sigma(T) does not cancel the Marangoni "
        "force: the total along y, in units of the Marangoni force (positive: the direction of "
        f"migration), is {totals(lattice('droplet2d', 0.5))} for the circle at the density ratio 0.5 "
        f"on the lattice, {totals(lattice('droplet2d', 1.0))} at the ratio 1, "
        f"{totals(lattice('droplet2d', 0.1))} at 0.1, and {totals(lattice('droplet3d', 0.5))} for the "
        "sphere. The sharp interface has no such net force. A shaken lattice (0.1 dx) adds noise of "
        "the same order.",
        "- It follows the curvature, which falls short as the density ratio falls and does not "
        "recover with resolution: at the density ratio 1 the band's curvature is exact to "
        f"{100 * max(abs(r['curvature'] - 1) for r in runs if lattice('droplet2d', 1.0)(r)):.1f}% and "
        "the net force vanishes to "
        f"{100 * max(abs(r['total'][1]) for r in runs if lattice('droplet2d', 1.0)(r)):.1f}% (μ_r is "
        "the case's 0.5, so the Marangoni stress takes a third on the drop's side and the band's "
        "weights are not even: with μ_r = 1 as well, +0.3% at R/dx 15, tests/test_surface_forces.py); "
        "at 0.5 and 0.1 the curvature is "
        + ", ".join(
            f"{r['curvature']:.3f} (ratio {r['ratios']['rho']:g}, R/dx {r['R_over_dx']:g})"
            for r in runs
            if r["case"] == "droplet2d"
            and r["shape"] == "circle"
            and not r["perturb"]
            and r["ratios"]["rho"] < 1
            and r["R_over_dx"] in (15, 30)
            and r.get("share", 1.0) == 1.0
        )
        + ". It is not what made the migrating drop fast: with the averaging weights of the curvature "
        "scaled to the band's density the curvature comes to 1.00 at the ratios 0.5 and 0.1 and the "
        "drop's plateau moves by 0.1% (R/dx 15; a one-off run on revision 483a45c, not kept). The "
        "cause was the viscous force at the viscosity jump (docs/model.md §4, "
        "docs/validation/droplet.md).",
        "- Where the plane meets the walls (and in 3D the symmetry faces) the colour band and the "
        "Marangoni force are as in the interior: colour "
        + ", ".join(sorted({f"{r['colour']:.4f}" for r in walls}))
        + ", Marangoni "
        + ", ".join(sorted({f"{r['marangoni'][1]:.4f}" for r in walls}))
        + ", no normal force "
        f"(largest {max(abs(v) for r in walls for v in r['normal']):.1e}). Before the wall particles (and "
        "the fixed dummies that stood behind symmetry faces) took the fluid's phase they carried none "
        "(revision 483a45c, `python -m "
        "mpsph.app.surface_check cases/droplet2d.toml --shape flat-walls --set "
        "geometry.resolution=N`): colour 0.987, 0.991, 0.996 and Marangoni 0.982, 0.989, 0.995 at "
        "R/dx 10, 15, 30, and a normal force along x of -0.84 of the Marangoni force at every "
        "resolution (3D, R/dx 6: 0.954, 0.946 and -1.63).",
        "- The half drop on the symmetry face has the whole drop's colour band and Marangoni force to "
        + f"{half_gap:.1e}"
        + "; its normal force along y is "
        + ", ".join(
            f"{r['normal'][1]:+.3f} (R/dx {r['R_over_dx']:g}; whole drop "
            f"{whole[r['R_over_dx']]['normal'][1]:+.3f})"
            for r in cut("droplet2d", 0.5)
            if r["R_over_dx"] in whole
        )
        + ": the face reflects the drop's particles, so the cut drop is the whole one's part to "
        "rounding. With fixed dummies behind the face, which took the fluid's kernel-weighted mean, it "
        "added an error of its own: -1.047 and -0.974 at R/dx 15 and 30 (tests/test_surface_forces.py "
        "up to revision c8197cf), and -1.172, -1.155, -1.095 at R/dx 10, 15, 30 before they took the "
        "fluid's phase (revision 483a45c). The 3D half and quarter drops at R/dx 8: normal "
        + ", ".join(
            f"{r['normal'][1]:+.3f} (share {r['share']:g})"
            for r in runs
            if r["case"] == "droplet3d" and r.get("share", 1.0) < 1.0
        )
        + " against the whole sphere's "
        + ", ".join(
            f"{r['normal'][1]:+.3f}" for r in runs if lattice("droplet3d", 0.5)(r) and r["R_over_dx"] == 8
        )
        + ", the same colour band and Marangoni force.",
    ]
    closed = [r for r in stress if r["shape"] == "circle"]
    if closed:
        lines += ["- The surface stress's form exerts no net force on the closed interface, on the lattice "
                  f"and shaken alike: largest total {max(abs(v) for r in closed for v in r['total']):.1e} of "
                  "the Marangoni force, where CSF's is "
                  + totals(lambda r: r["shape"] == "circle" and r["case"] == "droplet2d" and r["perturb"] > 0
                           and r.get("share", 1.0) == 1.0)
                  + " shaken. On the plane its Marangoni force is "
                  + ", ".join(f"{r['marangoni'][1]:.4f}" for r in stress if r["shape"] == "flat")
                  + ", as CSF's; on the circle the part tangential to the interface is "
                  + ", ".join(f"{r['marangoni'][1]:.4f} (R/dx "
                              f"{r['R_over_dx']:g}{', shaken' if r['perturb'] else ''})"
                              for r in closed)
                  + " of the Marangoni force: its normal and tangential parts do not separate particle by "
                  "particle as CSF's do, and the drop's speed, not this split, is its measure "
                  "(docs/validation/droplet.md)."]
    lines += [""]
    DOC.write_text("\n".join(lines))
    print(f"wrote {DOC.relative_to(ROOT)}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the kept figures")
    a = ap.parse_args(argv)
    if not a.report_only:
        campaign()
    report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
