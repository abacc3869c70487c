"""The interface's forces at the start of a drop case, against their exact integrals:

    python -m mpsph.app.surface_check cases/droplet2d.toml                  # the case's drop
    python -m mpsph.app.surface_check cases/droplet2d.toml --shape flat     # the plane x = 1 instead
    python -m mpsph.app.surface_check cases/droplet2d.toml --set geometry.drop.center=[0,1]   # a half drop
    mpirun -n 2 python -m mpsph.app.surface_check cases/droplet3d.toml --json out.json --set ...

The temperature is the case's initial linear field T(y) between its walls (initial.T_linear),
so grad T = G e_y.  `circle`: the case's drop, a circle or sphere of radius R, or the part of it
in the box when its centre lies on symmetry faces normal to x (and z); `flat`: the fluid on the
side x > 1 becomes phase 1, so that the interface is the plane x = 1 with T linear along it, and
the totals cover the particles with 0.5 < y (and z) < 1.5, one unit of interface length (area)
away from the walls; `flat-walls`: the same plane, the totals over all of it, to the y walls (and
the z faces) that it meets.  The totals (surface_forces) are those of the rates stage's own surface
force, mpsph.sph.surface.surface_force (numerics.surface_force: CSF or the surface stress's divergence),
split on each particle into its parts along and across the interface normal; the exact integrals of a sharp
interface (the part of the drop in the box:
these times its share, the normal force along y as well):

- colour band, sum |grad C| V: the perimeter 2 pi R (area 4 pi R^2; flat: the length or area);
- Marangoni force, (I - n n) sigma_T grad T over the interface: sigma_T G (2 pi R - pi R) e_y
  = pi R sigma_T G e_y (sphere: (4 - 4/3) pi R^2 sigma_T G e_y; flat: sigma_T G times the length
  or area);
- normal force sigma(T) kappa n: minus the Marangoni force on a closed interface (the total
  force of surface tension on a closed interface vanishes), 0 on the plane (where the total is
  the Marangoni force);
- the drop's share of the Marangoni force (on the particles of phase 1): mu_1 / (mu_0 + mu_1),
  the split of a tangential force across a band whose viscosity steps (docs/model.md §4).
"""
import argparse
import json
import math
import sys

import numpy as np

from mpsph.core.particles import FLUID
from mpsph.decomposition import comm as mpi
from mpsph.setup.case import CaseError, load
from mpsph.sph.surface import surface_force_parts

FLAT_AT = 1.0            # the plane x = FLAT_AT
WINDOW = (0.5, 1.5)      # the stretch of y (and z) the flat totals cover
SHAPES = ("circle", "flat", "flat-walls")


def surface_forces(sim, select=None):
    """The interface's totals over the owned fluid (or its `select`ed rows, a mask over them),
    summed exactly over ranks, from the derived fields of the state held (sim.refresh() first):
    {"colour": sum |grad C| V, the length (2D) or area (3D) of interface the colour band stands
    for; "force": the total surface force the momentum equation receives; "marangoni": its
    part tangential to the interface, (I - n n) sigma_T grad T for CSF; "normal": the rest}."""
    items = sim.fluid if select is None else sim.fluid[select]
    full, tang, colour = surface_force_parts(items, *sim.bundles())
    d = sim.case.dim
    tot = mpi.exact_sum(sim.comm, np.column_stack([full[:, :d], tang[:, :d], colour]))
    return {
        "colour": float(tot[-1]),
        "force": tot[:d],
        "marangoni": tot[d : 2 * d],
        "normal": tot[:d] - tot[d : 2 * d],
    }


def gradient(case):
    """G, the initial temperature gradient along y (initial.T_linear between the y walls)."""
    if not case.model.initial.T_linear:
        raise CaseError("initial.T_linear: must be true here (the check needs a uniform temperature "
                        "gradient)")
    return (float(case.face("y_hi").temperature) - float(case.face("y_lo").temperature)) / case.size[1]


def build(case, shape):
    """A Simulation of `case` with its derived fields current, and the mask over its owned fluid
    rows that the totals cover (None: all)."""
    from mpsph.solver.simulation import Simulation
    sim = Simulation(case)
    select = None
    if shape.startswith("flat"):
        p, n = sim.p, sim.p.n_own
        fluid = p.kind[:n] == FLUID
        phase = np.where(fluid & (p.x[:n, 0] > FLAT_AT), 1, 0).astype(p.phase.dtype)
        rho0 = np.asarray(case.rho0_ph)[phase]
        p.phase[:n] = phase
        p.m[:n] = np.where(fluid, rho0 * case.dx**case.dim, p.m[:n])
        p.rho[:n] = np.where(fluid, rho0, p.rho[:n])
        sim.rebuild()                  # the ghosts take the new phases
        select = np.ones(sim.fluid.size, dtype=bool)
        for a in range(1, case.dim if shape == "flat" else 1):
            y = p.x[sim.fluid, a]
            select &= (y > WINDOW[0]) & (y < WINDOW[1])
    sim.refresh()
    return sim, select


def exact(case, shape):
    """The sharp interface's integrals: {"colour": ..., "marangoni": vector, "normal": vector}."""
    d, G, R = case.dim, gradient(case), case.radius
    ey = np.eye(d)[1]
    if shape.startswith("flat"):
        size = (WINDOW[1] - WINDOW[0]) ** (d - 1) if shape == "flat" else math.prod(case.size[1:])
        return {"colour": size, "marangoni": case.sigma_T * G * size * ey, "normal": np.zeros(d)}
    share, cuts = drop_share(case)
    colour, marangoni = (
        (2 * math.pi * R, math.pi * R) if d == 2 else (4 * math.pi * R**2, 8 / 3 * math.pi * R**2)
    )
    m = case.sigma_T * G * marangoni * share * ey
    normal = -m
    # a cut drop: the pull toward its centre, on the face, sigma (d - 1)/R over the drop's shadow
    # on the face (2 share times its cross-section), sigma that at the centre's temperature
    centre = case.model.geometry.drop.center
    sigma = case.sigma0 + case.sigma_T * (float(case.face("y_lo").temperature) + G * centre[1] - case.T_ref)
    cross = 2 * R if d == 2 else math.pi * R**2
    for a, sign in cuts:
        normal[a] = -sign * sigma * (d - 1) / R * 2 * share * cross
    return {"colour": colour * share, "marangoni": m, "normal": normal}


def drop_share(case):
    """The share of the drop inside the box, 1/2 for each face normal to x (or z) that its centre
    lies on, which must be a symmetry face (its reflection makes the rest), and those faces as (axis,
    +1 on the low side, -1 on the high)."""
    share, cuts = 1.0, []
    centre = case.model.geometry.drop.center
    for a in range(case.dim):
        for name, at in (("_lo", 0.0), ("_hi", case.size[a])):
            if abs(centre[a] - at) < 1e-12:
                face = "xyz"[a] + name
                if a == 1 or case.face(face).type != "symmetry":
                    raise CaseError(f"geometry.drop.center: lies on boundary.{face}; a drop cut by the box "
                                    "must be cut by symmetry faces normal to x or z")
                share *= 0.5
                cuts.append((a, 1.0 if name == "_lo" else -1.0))
    return share, cuts


def band_curvature(sim):
    """The curvature of the case's drop as the normal force sees it: the band's mean of
    kappa_i R, weighted by |grad C_i| V_i, with kappa_i taken for the outward normal (so that the
    sharp circle or sphere gives 1 in 2D and 2 in 3D, kappa = (d - 1) / R)."""
    c, p, f = sim.case, sim.p, sim.fluid
    gc = p.gc[f]
    g = np.sqrt(np.einsum("ij,ij->i", gc, gc))
    out = np.einsum("ij,ij->i", gc, p.x[f] - np.asarray(c.model.geometry.drop.center))
    # the stages' curvature is that of -grad C / |grad C|: minus that of the outward normal where
    # grad C points out (the drop's side) and of the inward one elsewhere
    k = -np.sign(out) * sim.curv[f] * c.radius
    w = g * p.V[f]
    tot = mpi.exact_sum(sim.comm, np.column_stack([w * k, w]))
    return float(tot[0] / tot[1])


def compare(case, shape):
    """The totals in units of the exact Marangoni force (colour: of the exact band integral), and
    for a drop its band curvature against the exact one."""
    sim, select = build(case, shape)
    got, want = surface_forces(sim, select), exact(case, shape)
    drop = sim.p.phase[sim.fluid] == 1
    inside = surface_forces(sim, drop if select is None else drop & select)
    mu = case.mu_ph
    curvature = band_curvature(sim) / (case.dim - 1) if shape == "circle" else None
    scale = want["marangoni"][1] or 1.0  # the exact Marangoni force along y, signed (sigma_T < 0 usually)
    return {
        "shape": shape,
        "R_over_dx": case.radius / case.dx,
        "ratios": case.model.physics.ratios.model_dump(),
        "colour": got["colour"] / want["colour"],
        "marangoni": (got["marangoni"] / scale).tolist(),
        "normal": (got["normal"] / scale).tolist(),
        "total": (got["force"] / scale).tolist(),
        "exact_marangoni": (want["marangoni"] / scale).tolist(),
        "exact_normal": (want["normal"] / scale).tolist(),
        "exact_total": ((want["marangoni"] + want["normal"]) / scale).tolist(),
        "curvature": curvature,
        "marangoni_share": inside["marangoni"][1] / got["marangoni"][1],
        "exact_marangoni_share": mu[1] / (mu[0] + mu[1]),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m "
                                      "mpsph.app.surface_check", description=__doc__.splitlines()[0])
    ap.add_argument("case", help="a drop case file with initial.T_linear, e.g. cases/droplet2d.toml")
    ap.add_argument("--shape", choices=SHAPES, default="circle",
                    help="the case's drop, or the plane x = 1 (away from the walls, or all of it)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a case key")
    ap.add_argument("--json", help="write the comparison to this file (rank 0)")
    a = ap.parse_args(argv)
    try:
        case = load(a.case, a.set)
        if not case.biphase:
            raise CaseError("physics.flow: the check needs a drop case (a bi-phase flow)")
        r = compare(case, a.shape)
    except CaseError as e:
        print(f"mpsph.app.surface_check: error: {a.case}: {e}", file=sys.stderr)
        return 2
    if mpi.world().Get_rank() == 0:
        vec = lambda v: "(" + ", ".join(f"{c:+.4f}" for c in v) + ")"   # noqa: E731
        print(f"{a.shape}, R/dx {r['R_over_dx']:g}, in units of the exact Marangoni force along y:\n  colour "
              f"band  {r['colour']:.4f} of its exact integral\n  Marangoni    {vec(r['marangoni'])}  exact "
              f"{vec(r['exact_marangoni'])}\n  normal       {vec(r['normal'])}  exact "
              f"{vec(r['exact_normal'])}\n  total        {vec(r['total'])}  exact {vec(r['exact_total'])}\n  "
              f"drop's share {r['marangoni_share']:.4f} of the Marangoni force  exact "
              f"{r['exact_marangoni_share']:.4f}"
              + (f"\n  curvature    {r['curvature']:.4f} of (d - 1)/R, the band's "
                 "mean" if r["curvature"] else ""))
        if a.json:
            with open(a.json, "w") as f:
                json.dump(r, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
