"""Case files: TOML in, a frozen `Case` with every derived number out.

Cases are specified by dimensionless groups (README, "Case files"); the code derives
the dimensional inputs in units where the reference length, temperature
difference, density and heat capacity are one.  Validation (pydantic) rejects
unknown keys, wrong types, non-finite numbers, out-of-range and non-physical values
with a single line naming the key; so does `derive` for what needs the geometry or the
derived numbers (a viscosity that underflows, a drop with no particles).  `CaseError`
carries that line.  Everything is checked here, before a run writes anything.
"""
from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from mpsph.initial import lattice
from mpsph.scenes import SCENES
from mpsph.scenes.base import CP, RHO0
from mpsph.setup import toml_writer
from mpsph.setup.overrides import apply_overrides
from mpsph.setup.schema import FACES, TRANSPORT_BACKGROUND, CaseError, CaseModel, Face
from mpsph.solver import timestep
from mpsph.sph import kernels


@dataclass(frozen=True)
class Case:
    """A validated case with all derived, dimensional numbers (docs/model.md §1)."""

    model: CaseModel
    source: str
    dim: int
    size: tuple
    dx: float
    h: float
    kernel_id: int
    support: float
    sigma_w: float          # the normalisations W and grad W are computed with (numerics.normalisation)
    sigma_grad: float
    n_layers: int
    rho0: float
    cp: float
    nu: float
    alpha: float
    c: float
    P0: float
    gravity: tuple          # constant body acceleration
    buoyancy: tuple         # acceleration per unit (T - T_ref): -beta * g0
    T_ref: float
    T_init: float
    periodic: tuple         # per axis
    v_ref: float            # expected velocity scale (for the sound speed and units)
    do_flow: bool
    do_energy: bool
    overrides: dict = field(default_factory=dict)
    # per-phase properties, indexed by the phase label: [ambient] in single-phase scenes,
    # [ambient, drop] in bi-phase ones (flow 'drop')
    rho0_ph: tuple = ()
    mu_ph: tuple = ()
    kappa_ph: tuple = ()
    cp_ph: tuple = ()
    # bi-phase scenes: surface tension sigma = sigma0 + sigma_T (T - T_ref), the inter-phase
    # sharpness pressure of Theta
    biphase: bool = False
    sigma0: float = 0.0
    sigma_T: float = 0.0
    radius: float = 0.0
    sharpness: float = 0.0
    background: float = 0.0   # background pressure in units of P0 (numerics.background or its default)
    c_bounds: dict = field(default_factory=dict)   # the lower bounds whose largest is c

    @functools.cached_property   # the dt limits read it every step
    def nu_max(self):
        """The largest kinematic viscosity of any phase (the viscous dt limit)."""
        return float(np.max(np.asarray(self.mu_ph) / np.asarray(self.rho0_ph)))

    @functools.cached_property
    def alpha_max(self):
        """The largest thermal diffusivity of any phase (the diffusion dt limit)."""
        return float(np.max(np.asarray(self.kappa_ph) / (np.asarray(self.rho0_ph) * np.asarray(self.cp_ph))))

    @property
    def P0_ph(self):
        """EOS P0 of each phase: one sound speed, P0_k = rho0_k c^2 / 7."""
        return tuple(r * self.c * self.c / 7.0 for r in self.rho0_ph)

    @property
    def sigma_max(self):
        """The largest surface tension the run can meet: sigma0 + |sigma_T| |T - T_ref| over the
        fixed wall temperatures and the initial one."""
        temps = [self.T_init] + [float(f.temperature) for f in (self.face(n) for n in FACES[:2 * self.dim])
                                 if f.temperature != "adiabatic"]
        return self.sigma0 + abs(self.sigma_T) * max(abs(t - self.T_ref) for t in temps)

    @property
    def dp_laplace(self):
        """Laplace pressure jump of the drop at rest: sigma0 (d - 1) / R."""
        return self.sigma0 * (self.dim - 1) / self.radius if self.biphase else 0.0


    @property
    def scene(self):
        """The scene module's SCENE of this case's flow (mpsph.scenes)."""
        return SCENES[self.model.physics.flow]

    @property
    def name(self):
        return self.model.case.name

    def face(self, name) -> Face:
        return getattr(self.model.boundary, name)

    def as_dict(self):
        return self.model.model_dump(mode="json")

    def resolved(self):
        """The case with every default made explicit, derived defaults included (h_factor,
        background, initial.T, output.interval, wall velocities); keys whose absence is their
        meaning (no drop, no step limit, a group the flow does not use, initial.T where the
        temperature comes from a checkpoint) are left out.  As a case
        file it validates to the same case and reproduces the run."""
        out = self.as_dict()
        nm = self.model.numerics
        out["numerics"]["h_factor"] = (
            nm.h_factor if nm.h_factor is not None else kernels.H_FACTOR[self.kernel_id]
        )
        out["numerics"]["background"] = self.background
        if self.model.initial.from_checkpoint is None:
            out["initial"]["T"] = self.T_init
        out["output"]["interval"] = self.output_interval
        out["boundary"] = {n: f for n, f in out["boundary"].items() if n in FACES[:2 * self.dim]}
        for face in out["boundary"].values():
            if face["type"] == "wall" and face["velocity"] is None:
                face["velocity"] = [0.0] * self.dim
        return toml_writer.drop_none(out)

    def resolved_toml(self, header=()):
        """resolved() as TOML text, after `header` lines written as comments."""
        comments = "".join("# " + " ".join(line.splitlines()) + "\n" for line in header)
        return comments + toml_writer.document(self.resolved()).rstrip("\n") + "\n"

    @property
    def output_interval(self):
        """Simulated time between field outputs; 0 when none are written."""
        o, r = self.model.output, self.model.run
        if o.interval is not None:
            return o.interval
        return r.end_time / 100.0 if r.end_time is not None else 0.0


# sections a restart may change: when and how the run stops, writes and balances
# what a restart may change: sections, and keys by their dotted names
# initial.from_checkpoint: a restart does not read the initial state (and the path is absolute where
# it was given)
RESTART_MUTABLE = ("run", "output", "checkpoint", "parallel", "numerics.backend", "numerics.gpu_fma",
                   "initial.from_checkpoint")
# keys a checkpoint's case may lack because it was written before they existed, with the value
# that reproduces how its run computed: a restart compares against that, not the default
BEFORE_THE_KEY = {("numerics", "normalisation"): "integral"}


def restart_mismatch(written: dict, case: "Case"):
    """The first key, outside RESTART_MUTABLE, whose value differs between the case a checkpoint
    was written for (its validated form) and `case`, both resolved, as 'key: old -> new'; None
    when they agree.  Resolved, a default and its explicit value are the same case."""
    ini = written.get("initial", {})
    # a continued run's initial temperature came from its start's checkpoint, which a restart
    # does not read: the restart's initial.T (its default, given without the start) is no change,
    # and one that mpsph 0.2.0 kept beside the start is dropped before the case is validated
    continued = ini.get("from_checkpoint") is not None
    mutable = RESTART_MUTABLE + (("initial.T",) if continued else ())
    if continued:
        written = {**written, "initial": {k: v for k, v in ini.items() if k != "T"}}
    for (section, key), then in BEFORE_THE_KEY.items():
        if key not in written.get(section, {}):
            written = {**written, section: {**written.get(section, {}), key: then}}

    def walk(a, b, path):
        if path in mutable:
            return None
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                found = walk(a.get(k), b.get(k), f"{path}.{k}" if path else k)
                if found:
                    return found
            return None
        return None if a == b else f"{path}: {a!r} -> {b!r}"
    try:
        then = from_dict(written).resolved()
    except CaseError as exc:
        return f"its case no longer validates: {exc}"
    return walk(then, case.resolved(), "")


def _format_error(err: ValidationError) -> str:
    e = err.errors()[0]
    # drop pydantic's names for validators and union members from the key path
    loc = ".".join(str(p) for p in e["loc"] if not (str(p).startswith(("function-", "literal["))
                                                     or p in ("float", "int", "str", "bool")))
    msg = e["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    got = e.get("input")
    where = f"{loc}: " if loc else ""
    if e["type"] == "extra_forbidden":
        return f"{where}unknown key (see the case-file reference in README.md)"
    if isinstance(got, (dict, list)) or e["type"].startswith("value_error") or e["type"] == "missing":
        return f"{where}{msg}"
    return f"{where}{msg} (got {got!r})"


def load(path, sets=()) -> Case:
    """Read, override, validate and derive.  Raises CaseError with a one-line message."""
    p = Path(path)
    if not p.is_file():
        raise CaseError(f"case file {str(path)!r} not found")
    try:
        raw = tomllib.loads(p.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise CaseError(f"case file {str(path)!r} cannot be read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise CaseError(f"{path}: not a text file (byte {exc.start} is not UTF-8); a case file is "
                        "TOML") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: not valid TOML: {exc}") from None
    return from_dict(apply_overrides(raw, sets), source=str(p), sets=sets)


def from_dict(raw: dict, source="<dict>", sets=()) -> Case:
    try:
        model = CaseModel.model_validate(raw)
    except ValidationError as exc:
        raise CaseError(_format_error(exc)) from None
    return derive(model, source, {s.split("=", 1)[0]: s.split("=", 1)[1] for s in sets or ()})


def derive(m: CaseModel, source="<dict>", overrides=None) -> Case:
    d = m.case.dim
    ph, nm = m.physics, m.numerics
    dx = 1.0 / m.geometry.resolution
    kid = kernels.KERNELS[nm.kernel]
    h = (nm.h_factor or kernels.H_FACTOR[kid]) * dx
    support = kernels.SUPPORT[kid] * h
    sigma_w = sigma_grad = kernels.sigma(kid, d, h)
    if nm.normalisation == "lattice":
        s0, s2 = kernels.lattice_moments(kid, d, h / dx)
        sigma_w, sigma_grad = sigma_w / s0, sigma_grad / s2
    n_layers = int(math.ceil(support / dx - 1e-9))
    periodic = tuple(getattr(m.boundary, f"{ax}_lo").type == "periodic" for ax in "xyz"[:d])
    size = tuple(m.geometry.size)
    for a in range(d):
        if periodic[a] and size[a] < 2.0 * (support + nm.skin * dx):
            raise CaseError(f"geometry.size[{a}]: a periodic extent must be at least two kernel supports "
                            f"({2 * (support + nm.skin * dx):.4g}), got {size[a]}")
        # a particle's reflections through both faces of a narrower axis would reach each other
        mirrored = any(getattr(m.boundary, f"{'xyz'[a]}_{s}").type == "symmetry" for s in ("lo", "hi"))
        if mirrored and size[a] < support + nm.skin * dx:
            raise CaseError(f"geometry.size[{a}]: an extent with a symmetry face must be at least the "
                            f"neighbour radius ({support + nm.skin * dx:.4g}), got {size[a]}")
        n = size[a] / dx
        if abs(n - round(n)) > 1e-6:
            raise CaseError(f"geometry.size[{a}]: must be a whole number of dx = 1/resolution, got {size[a]} "
                            f"with resolution {m.geometry.resolution}")

    scene = SCENES[ph.flow]
    rho0, cp = RHO0, CP
    u = scene.units(m, size)
    # the body force's pressure grows over the box's extent along it: a 5 x 1 Benard box's height, not 5
    along = max((size[a] for a in range(d) if u.gravity[a] != 0.0 or u.buoyancy[a] != 0.0), default=max(size))
    # what bounds the sound speed from below: the expected speed at the Mach number, the density
    # variation the body force may cause, and the scene's own (a drop's Laplace pressure)
    c_bounds = {"velocity scale / "
                "mach": u.v_ref / nm.mach, "body force": math.sqrt(u.body * along / nm.delta_rho),
                **scene.sound_bounds(m, u, nm.delta_rho)}
    c = max(c_bounds.values()) if u.do_flow else 0.0
    background = (
        nm.background if nm.background is not None else (TRANSPORT_BACKGROUND if nm.transport else 1.0)
    )
    extra = (scene.phases(m, u, c)
             or dict(rho0_ph=(rho0,), mu_ph=(rho0 * u.nu,), kappa_ph=(rho0 * cp * u.alpha,), cp_ph=(cp,)))
    P0 = rho0 * c * c / 7.0
    T_init = m.initial.T if m.initial.T is not None else ph.T_ref
    case = Case(model=m, source=source, dim=d, size=size, dx=dx, h=h, kernel_id=kid, support=support,
                sigma_w=sigma_w, sigma_grad=sigma_grad, n_layers=n_layers, rho0=rho0, cp=cp, nu=u.nu,
                alpha=u.alpha, c=c, P0=P0,
                gravity=tuple(u.gravity), buoyancy=tuple(u.buoyancy), T_ref=ph.T_ref, T_init=T_init,
                periodic=periodic, v_ref=u.v_ref, do_flow=u.do_flow, do_energy=u.do_energy,
                overrides=dict(overrides or {}), background=background, c_bounds=c_bounds, **extra)
    _check_derived(case)
    return case


def _value_of(m: CaseModel, key):
    node = m.model_dump(mode="json")
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def _check_clear_of_faces(c: Case):
    """The surface stress's form needs an interface that meets no wall or symmetry face (their
    particles carry no stress): the drop's bounding box two kernel supports inside each of them."""
    centre, reach = c.model.geometry.drop.center, lattice.drop_axes(c)
    for a, ax in enumerate("xyz"[:c.dim]):
        if c.periodic[a]:
            continue
        gap = min(centre[a] - reach[a], c.size[a] - centre[a] - reach[a])
        if gap < 2.0 * c.support:
            raise CaseError(f"numerics.surface_force = 'stress': the drop comes within {gap:.4g} of the {ax} "
                            f"faces; it needs {2.0 * c.support:.4g} (two kernel supports), or 'csf', which "
                            "handles walls and symmetry faces")


def _check_derived(c: Case):
    """Refuse, with the keys they come from, derived numbers the model needs positive and finite
    (a viscosity that underflows, a sound speed that overflows), a dt that is not, an end time
    that would take more steps than a float counts, and a drop with no particles."""
    m = c.model
    keys = c.scene.sources
    need = [("density", min(c.rho0_ph)), ("heat capacity", min(c.cp_ph))]
    if c.do_flow:
        need += [("sound speed", c.c), ("viscosity", min(c.mu_ph)), ("EOS pressure P0", c.P0)]
    if c.do_energy:
        need += [("thermal diffusivity", c.alpha), ("conductivity", min(c.kappa_ph))]
    if c.biphase:
        need += [("surface tension sigma0", c.sigma0)]
    for what, v in need:
        if not (math.isfinite(v) and v > 0):
            given = ", ".join(f"{k} = {_value_of(m, k)!r}" for k in keys if _value_of(m, k) is not None)
            raise CaseError(f"{given or m.physics.flow}: these give a {what} of {v!r}; it must be positive "
                            "and finite")
    dt = min(timestep.limits(c, c.v_ref, 0.0).values())
    if not (math.isfinite(dt) and dt > 0):
        raise CaseError(f"numerics: the time step would be {dt!r}; it must be positive and finite")
    end = m.run.end_time
    if end is not None and not math.isfinite(end / dt):
        raise CaseError(f"run.end_time = {end!r} at dt = {dt:.3g} is not a finite number of steps")
    if c.biphase:
        if m.numerics.surface_force == "stress":
            _check_clear_of_faces(c)
        ambient, drop = lattice.phase_counts(c)[0]
        if min(ambient, drop) == 0:
            side = "drop" if drop == 0 else "ambient fluid"
            raise CaseError(f"geometry.drop: the {side} gets no particles (center {m.geometry.drop.center}, "
                            f"radius {m.geometry.drop.radius}, in a box of {list(c.size)} at dx = "
                            f"{c.dx:.4g})")
