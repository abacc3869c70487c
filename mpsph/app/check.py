"""`mpsph check`: what a case will cost before it runs.

The derived numbers (sound speed, h, every dt limit and the one that binds), the particles per
phase and kind, the steps to the end time, the memory per rank on a given rank count and the
size of the output, from the validated case alone: no lattice is built and no MPI is started,
so a 10^8-particle case is sized in a second.  The memory is an estimate: the arrays the solver
keeps per particle (mpsph.core.particles.FIELDS, the rates among them, the step's copies), the neighbour lists
(lattice neighbours within the neighbour radius; two lists are alive while one is rebuilt),
the ghosts of the busiest rank of a recursive bisection of a uniform box, and the dense
partition maps every rank holds.  The time a step is scaled from runs measured on one core
(benchmarks/parts.py writes mpsph/app/step_costs.json), part by part.
"""
import json
import math
from pathlib import Path

import numpy as np

from mpsph.core.particles import FIELDS, checkpoint_fields, field_bytes
from mpsph.initial import lattice
from mpsph.solver import integrator, timestep

MB = 1024.0**2


def particle_bytes(dim):
    """Bytes of one particle's fields (owned and ghost alike)."""
    return field_bytes(FIELDS, dim)


def owned_bytes(dim):
    """Bytes per owned particle beyond its fields: the averaged curvature and grad T, and the
    step's copies of x, v, rho, T."""
    return 8 * (1 + dim) + 8 * (2 * dim + 2)


def lattice_neighbours(case):
    """(neighbours of a fluid particle, fluid neighbours of a wall particle averaged over its
    layers) on the unperturbed lattice within the neighbour radius, self excluded."""
    d, dx = case.dim, case.dx
    r = (case.support + case.model.numerics.skin * dx) / dx
    k = int(math.ceil(r))
    off = np.stack(np.meshgrid(*[np.arange(-k, k + 1)] * d, indexing="ij"), axis=-1).reshape(-1, d)
    near = off[np.einsum("ij,ij->i", off, off) < r * r]
    fluid = len(near) - 1
    # a wall point `depth` layers behind a flat face sees the lattice points at least depth further in
    wall = np.mean([np.count_nonzero(near[:, 0] >= depth) for depth in range(1, case.n_layers + 1)])
    return fluid, float(wall)


def _boxes(extent, count):
    """Boxes of a recursive bisection of a uniform box among `count` ranks (as decomposition.partition
    cuts it: the longest side, in the ratio of the rank counts): (lo, hi) per box."""
    out = []

    def split(lo, hi, n):
        if n == 1:
            out.append((lo, hi))
            return
        a = int(np.argmax(hi - lo))
        cut = lo[a] + (hi[a] - lo[a]) * (n // 2) / n
        h1, l2 = hi.copy(), lo.copy()
        h1[a] = l2[a] = cut
        split(lo, h1, n // 2)
        split(l2, hi, n - n // 2)

    split(np.zeros(len(extent)), np.asarray(extent, dtype=np.float64), count)
    return out


def per_rank(case, ranks):
    """(owned particles, ghosts) of the busiest rank of `ranks`, with particles spread uniformly
    over the box and its wall layers."""
    d, dx = case.dim, case.dx
    layers = lattice.layers(case)
    extent = [case.size[a] + layers[a].sum() * dx for a in range(d)]
    radius = case.support + case.model.numerics.skin * dx
    worst = (0.0, 0.0)
    for lo, hi in _boxes(extent, ranks):
        side = hi - lo
        grown = side.copy()
        for a in range(d):
            for k, at_edge in enumerate((lo[a] <= 0.0, hi[a] >= extent[a] - 1e-12 * extent[a])):
                if layers[a, k] == 0 or not at_edge:   # neighbours, or images (periodic, reflected) there
                    grown[a] += radius
        own, ghosts = np.prod(side) / dx**d, (np.prod(grown) - np.prod(side)) / dx**d
        if own + ghosts > sum(worst):
            worst = (own, ghosts)
    return worst


def neighbours_per_particle(case, counts):
    """Neighbours of an owned particle, fluid and walls averaged by their counts."""
    wall_share = counts["wall"] / sum(counts.values())
    nf, nw = lattice_neighbours(case)
    return (1 - wall_share) * nf + wall_share * nw


def device_memory(case, ranks, counts):
    """Estimated bytes on the GPU of the busiest rank with backend 'cuda' (mpsph.solver.backends): the
    particle arrays the stages take, owned and ghost (model.Parts and the rates), the owned-only
    outputs (grad T, the averaged curvature, the viscous jump), one neighbour list with its
    within-support part (int32 each), offsets and counts, the item rows (fluid or walls, and all
    owned), the integrator's copy of the state and the reductions' values (mpsph.sph.updates)."""
    return device_bytes(case, counts, *per_rank(case, ranks))


def device_bytes(case, counts, own, ghosts):
    """device_memory for `own` owned and `ghosts` ghost particles."""
    from mpsph.core.particles import RATES
    from mpsph.sph import model
    d = case.dim
    per_own = (8 * (1 + 2 * d) + (4 + 4) * neighbours_per_particle(case, counts) + 8 + 8 + 8 + 8
               + 8 * (2 * d + 2) + 8)
    fields = model.Parts._fields + RATES + ("xr",)
    return (own + ghosts) * field_bytes(fields, d) + own * per_own


def memory(case, ranks, counts):
    """Estimated peak bytes on the busiest rank, by part."""
    from mpsph.solver.simulation import Simulation
    d = case.dim
    own, ghosts = per_rank(case, ranks)
    per_own_nbrs = neighbours_per_particle(case, counts)
    cells = int(np.prod(Simulation.partition_grid_of(case).dims))
    return {
        "particles": (own + ghosts) * particle_bytes(d) + own * owned_bytes(d),
        # the list and its within-support part (int32 each) with their offsets and counts, twice
        # while a rebuild replaces them
        "neighbour lists": own * 2 * ((4 + 4) * per_own_nbrs + 8 + 8),
        "partition maps": cells * (4 + 8),     # owner map (int32) and the work per cell (float64)
    }, own, ghosts


# the parts whose work is a sum over a particle's neighbours
PAIR_PARTS = ("number density", "walls", "interface", "rates")


def step_costs():
    """What benchmarks/parts.py measured (mpsph/app/step_costs.json), or None."""
    path = Path(__file__).with_name("step_costs.json")
    return json.loads(path.read_text()) if path.exists() else None


def time_estimate(case, ranks, counts, costs=None):
    """(seconds a step on the busiest rank, {part: seconds}, the measured case it scales, the
    machine) from step_costs(): the case of the same name, else the first of the same flow and
    dimension, by the busiest rank's fluid (walls: wall) particles, a particle's neighbours (the
    pair parts) and the curvature passes (the interface); None when none was measured."""
    costs = costs or step_costs()
    if not costs:
        return None
    same = [
        (n, r)
        for n, r in costs["cases"].items()
        if r["flow"] == case.model.physics.flow and r["dim"] == case.dim
    ]
    ref = next((nr for nr in same if nr[0] == case.name), same[0] if same else None)
    if ref is None:
        return None
    name, r = ref
    own, _ = per_rank(case, ranks)
    share = own / sum(counts.values())
    basis = {"walls": share * counts["wall"]}
    nbr = neighbours_per_particle(case, counts) / r["neighbours"]
    passes = (2 + case.model.numerics.curvature_passes) / (2 + r["curvature_passes"])
    parts = {}
    for part, us in r["us_per_particle_step"].items():
        scale = (nbr if part in PAIR_PARTS else 1.0) * (passes if part == "interface" else 1.0)
        parts[part] = 1e-6 * us * basis.get(part, share * counts["fluid"]) * scale
    return sum(parts.values()), parts, f"{name} at resolution {r['resolution']}", costs["machine"]


def _duration(seconds):
    for unit, size in (("days", 86400.0), ("hours", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:,.1f} {unit}"
    return f"{seconds:.3g} s"


def field_file_bytes(case, counts):
    """One field file: the rows it writes times the bytes of each row (vectors as 3 components)."""
    from mpsph.io.fields import FIELD_SPEC
    o = case.model.output
    rows = sum(counts.values()) if o.walls else counts["fluid"]
    names = ["x"] + [f for f in o.fields if f != "x"]
    return rows * sum(np.dtype(FIELD_SPEC[n][1]).itemsize * FIELD_SPEC[n][2] for n in names)


def _n(x):
    return f"{int(round(x)):,}"


def _mb(b):
    for unit, size in (("TB", MB * 1024**2), ("GB", MB * 1024)):
        if b >= size:
            return f"{b / size:,.2f} {unit}"
    return f"{b / MB:,.1f} MB"


def report(case, ranks=1):
    """The lines `mpsph check` prints."""
    counts = lattice.kind_counts(case)
    steps = _steps(case)
    return (_derived_lines(case) + _step_lines(case, steps) + _size_lines(case, ranks, counts)
            + _time_lines(case, ranks, counts, steps) + _output_lines(case, counts))


def _derived_lines(case):
    """The box, the kernel, the properties and the sound speed."""
    m, nm, d, dx = case.model, case.model.numerics, case.dim, case.dx
    lines = [f"{case.name}: {d}D {m.physics.flow}, box {' x '.join(f'{s:g}' for s in case.size)}, "
             f"dx = {dx:.6g} (resolution {m.geometry.resolution})"]
    lines.append(f"kernel {nm.kernel}: h = {case.h:.6g} ({case.h / dx:.4g} dx), support {case.support:.6g}, "
                 f"{case.n_layers} wall layers, neighbour radius {case.support + nm.skin * dx:.6g}")
    props = f"nu = {case.nu:.6g}, alpha = {case.alpha:.6g}"
    if case.biphase:
        props += (f"; drop/ambient rho {case.rho0_ph[1]:.4g}/{case.rho0_ph[0]:.4g}, mu {case.mu_ph[1]:.4g}/"
                  f"{case.mu_ph[0]:.4g}; sigma0 = {case.sigma0:.6g}, sigma_T = {case.sigma_T:.6g}, "
                  f"Laplace jump {case.dp_laplace:.6g}")
    lines.append(props)
    if case.do_flow:
        binds = max(case.c_bounds, key=case.c_bounds.get)
        bounds = ", ".join(f"{k} {v:.4g}" for k, v in case.c_bounds.items())
        where = "transport velocity" if nm.transport else "momentum equation"
        lines.append(f"sound speed c = {case.c:.6g} (set by the {binds}; bounds: {bounds}); P0 = "
                     f"{case.P0:.6g}, background pressure {case.background:g} P0 on the {where}")
    return lines


def _steps(case):
    """(dt at the expected velocity, its limits, the steps to the end)."""
    rc = case.model.run
    lim = timestep.limits(case, case.v_ref, 0.0)
    dt = min(lim.values())
    ends = [s for s in (rc.end_time / dt if rc.end_time is not None else None, rc.max_steps) if s is not None]
    return dt, lim, min(ends)


def _step_lines(case, steps):
    rc = case.model.run
    dt, lim, n = steps
    binding = min(lim, key=lim.get)
    lines = ["dt limits at |v| = " + f"{case.v_ref:g} (the expected velocity scale): "
             + ", ".join(f"{k} {v:.4g}" + (" (binds)" if k == binding else "") for k, v in lim.items())
             + ("; the force limit depends on the flow and may bind later" if case.do_flow else "")]
    end = (f"run.end_time = {rc.end_time:g}" if rc.end_time is not None else "") + \
          (" / " if rc.end_time is not None and rc.max_steps is not None else "") + \
          (f"run.max_steps = {rc.max_steps}" if rc.max_steps is not None else "")
    lines.append(f"steps to {end}: about {_n(math.ceil(n))} at dt = {dt:.4g}"
                 + (" (the steady-state stop may end it sooner)" if rc.steady_tol > 0 else ""))
    return lines


def _size_lines(case, ranks, counts):
    """The particles, and the memory a rank holds on the host and on a GPU."""
    total = sum(counts.values())
    (ambient, drop), exact = lattice.phase_counts(case)
    phases = (f" (ambient {_n(ambient)}, drop "
              f"{_n(drop)}{'' if exact else ', estimated'})" if case.biphase else "")
    lines = [f"particles: {_n(total)}: fluid {_n(counts['fluid'])}{phases}, wall {_n(counts['wall'])}"]
    parts, own, ghosts = memory(case, ranks, counts)
    lines.append(f"on {ranks} rank{'s' if ranks > 1 else ''}: about {_n(own)} owned and {_n(ghosts)} ghost "
                 f"particles on the busiest rank; memory about {_mb(sum(parts.values()))} per rank ("
                 + ", ".join(f"{k} {_mb(v)}" for k, v in parts.items()) + ")")
    each = device_bytes(case, counts, 1, 0)
    lines.append(f"on a GPU per rank (backend 'cuda'): about {_mb(device_memory(case, ranks, counts))}; "
                 f"{each:.0f} bytes per particle (ghosts aside), so a GPU of 40 GB holds about "
                 + " and one of 80 GB about ".join(f"{g * 1024**3 / each / 1e6:.3g} "
                                                   "million" for g in (40, 80))
                 + " of this case's particles")
    return lines


def _time_lines(case, ranks, counts, steps):
    est = time_estimate(case, ranks, counts)
    if est is None:
        return [f"time: no run of flow '{case.model.physics.flow}' in {case.dim}D measured by "
                "benchmarks/parts.py to scale from"]
    step, parts, ref, machine = est
    top = sorted(parts.items(), key=lambda kv: -kv[1])
    return [f"time: about {1e3 * step:.3g} ms a step on the busiest rank, "
            f"{_duration(step * steps[2])} to the end (one core a rank, scaled from {ref} as "
            f"benchmarks/parts.py measured it on {machine}, its neighbour rebuilds as often; output "
            "and checkpoints not counted): "
            + ", ".join(f"{k} {100 * v / step:.0f}%" for k, v in top if v >= 0.005 * step)]


def _output_lines(case, counts):
    m, rc = case.model, case.model.run
    interval = case.output_interval
    frames = (int(math.floor(rc.end_time / interval + 1e-9)) + 1) if interval > 0 and rc.end_time else 0
    ff = field_file_bytes(case, counts)
    ck = sum(counts.values()) * field_bytes(checkpoint_fields(integrator.INTEGRATORS[m.numerics.integrator]),
                                            case.dim)
    out = (f"{_n(frames)} field files of {_mb(ff)} ({_mb(frames * ff)})" if frames
           else "no field files" if interval == 0 else f"a field file of {_mb(ff)} every {interval:g}")
    return [f"output: {out}; checkpoints of {_mb(ck)}, {m.checkpoint.keep} kept"]
