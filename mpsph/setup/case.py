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
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from mpsph.initial import lattice
from mpsph.scenes import FLOWS, SCENES
from mpsph.scenes.base import CP, RHO0
from mpsph.solver import timestep
from mpsph.sph import kernels

FACES = ("x_lo", "x_hi", "y_lo", "y_hi", "z_lo", "z_hi")

# default background pressure of the transport velocity, in units of P0 = rho0 c^2 / 7 (about 2 rho0 c^2):
# Taylor-Green at dx = 1/50: decay rate 3.3% above exact with it, 7.4% with 7 P0, 45% with the
# paper's P0 in the momentum equation (tests/test_tgv.py measures it)
TRANSPORT_BACKGROUND = 15.0


class CaseError(ValueError):
    """Bad case input; the message is one line naming the key and what is allowed."""


class _Strict(BaseModel):
    # every float is finite: nan, inf and 1e400 (TOML's inf) are refused wherever they appear
    model_config = ConfigDict(extra="forbid", strict=False, frozen=True, allow_inf_nan=False)


class CaseSection(_Strict):
    name: str = Field(min_length=1, description="name written into summary.json")
    dim: Literal[2, 3] = Field(description="spatial dimension")


class Drop(_Strict):
    center: list[float] = Field(description="centre of the drop (length dim)")
    radius: float = Field(gt=0, description="radius R of the circle or sphere of equal volume (the length unit of the drop groups)")
    semi_axes: Optional[list[float]] = Field(None, description="semi-axes of an elliptic start (length dim), scaled to the volume of the sphere of radius R")


class Geometry(_Strict):
    size: list[float] = Field(description="domain extent per axis (length dim), each > 0")
    resolution: int = Field(ge=8, le=4000, description="particles per unit length (dx = 1/resolution)")
    drop: Optional[Drop] = Field(None, description="the drop of phase 1 (flow 'drop')")


class Face(_Strict):
    type: Literal["wall", "periodic", "symmetry"] = Field("wall", description="no-slip wall, periodic, or symmetry (a free-slip, adiabatic mirror)")
    temperature: Union[float, Literal["adiabatic"]] = Field(
        "adiabatic", description="Dirichlet wall temperature, or 'adiabatic'")
    velocity: Optional[list[float]] = Field(None, description="wall velocity (length dim); default at rest")

    @field_validator("temperature", mode="before")
    @classmethod
    def _temperature(cls, v):
        ok = v == "adiabatic" or (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v))
        if not ok:
            raise ValueError(f"must be a finite number or 'adiabatic' (got {v!r})")
        return v


class Boundary(_Strict):
    x_lo: Face = Face()
    x_hi: Face = Face()
    y_lo: Face = Face()
    y_hi: Face = Face()
    z_lo: Face = Face()
    z_hi: Face = Face()


class Ratios(_Strict):
    rho: float = Field(1.0, ge=1e-3, le=1e3, description="drop/ambient density")
    mu: float = Field(1.0, ge=1e-3, le=1e3, description="drop/ambient dynamic viscosity")
    kappa: float = Field(1.0, ge=1e-3, le=1e3, description="drop/ambient thermal conductivity")
    cp: float = Field(1.0, ge=1e-3, le=1e3, description="drop/ambient heat capacity")


def _needed_by(group):
    return "needed by " + ", ".join(name for name, scene in SCENES.items() if group in scene.needs)


class Physics(_Strict):
    flow: Literal[FLOWS] = Field(description="which model: " + ", ".join(FLOWS))
    Ra: Optional[float] = Field(None, gt=0, le=1e9, description="Rayleigh number (" + _needed_by("Ra") + ")")
    Pr: Optional[float] = Field(None, gt=0, le=1e4, description="Prandtl number (" + _needed_by("Pr") + ")")
    Re: Optional[float] = Field(None, gt=0, le=1e7, description="Reynolds number (" + _needed_by("Re") + ")")
    Ca: Optional[float] = Field(None, gt=0, le=1e3, description="capillary number mu U / sigma0 (" + _needed_by("Ca") + ")")
    Ma: Optional[float] = Field(None, gt=0, le=1e5, description="Marangoni number U R / alpha (drop; none: isothermal)")
    marangoni: bool = Field(False, description="drop: sigma falls with T at the rate that makes U the thermocapillary velocity |sigma_T| |grad T| R / mu")
    ratios: Ratios = Ratios()
    T_ref: float = Field(0.5, description="Boussinesq reference temperature T0; for drops the T of sigma = sigma0")

    @model_validator(mode="after")
    def _groups(self):
        for key in SCENES[self.flow].needs:
            if getattr(self, key) is None:
                raise ValueError(f"flow '{self.flow}' needs {key}")
        if self.marangoni and self.Ma is None:
            raise ValueError("physics.marangoni needs Ma (the energy equation)")
        return self


class Initial(_Strict):
    T: Optional[float] = Field(None, description="initial temperature (default: T_ref)")
    T_linear: bool = Field(False, description="initial temperature linear in y between the y_lo and y_hi wall temperatures")
    perturb: float = Field(0.0, ge=0.0, le=0.5, description="random displacement of the initial lattice, in units of dx (fixed seed, drawn in global-id order)")
    T_perturb: float = Field(0.0, ge=0.0, le=0.5, description="amplitude of a temperature perturbation of the fluid, times sin(pi y/H) (it vanishes at both y faces)")
    T_mode: Union[Literal["random"], list[Annotated[int, Field(ge=0)]]] = Field(
        "random", description='its shape: "random" (uniform in [-1, 1], fixed seed, by global id) or the mode numbers along the horizontal axes (x; x and z in 3D), cos(k x) with k = 2 pi m/L across periodic faces, pi m/L between walls')
    from_checkpoint: Optional[str] = Field(
        None, description="start the fluid from another run's checkpoint (the same flow, dimension and box; any resolution, Ra or Pr): "
                          "its velocity, temperature and pressure fitted onto this lattice (mpsph.initial.continuation)")

    @field_validator("from_checkpoint")
    @classmethod
    def _absolute(cls, v):
        # the resolved case names the file wherever it is run from
        return None if v is None else os.path.abspath(v)


class Numerics(_Strict):
    kernel: Literal[tuple(kernels.KERNELS)] = "quintic"
    h_factor: Optional[float] = Field(None, gt=0.9, le=3.0, description="h/dx (default 4/3 quintic, 1.5 Wendland)")
    viscosity: Literal["hu-adams", "paper"] = Field(
        "hu-adams", description="viscous operator: Hu & Adams (default) or the paper's eq. (3) form")
    transport: bool = Field(True, description="background pressure on the particle transport velocity (Adami et al. 2013); false: in the momentum equation as eq. (3)")
    background: Optional[float] = Field(None, ge=0.0, le=50.0, description="background pressure in units of P0 = rho0 c^2/7 (default 15 with transport, 1 without, as eq. 3)")
    interface_mean: Literal["harmonic", "arithmetic"] = Field(
        "harmonic", description="mean of mu and kappa between particles of different phases: harmonic (eq. 2) or arithmetic")
    density: Literal["continuity", "summation"] = Field("continuity", description="density from eq. (1) or from m sum W")
    integrator: Literal["midpoint", "kdk"] = Field(
        "midpoint", description="time integrator: the midpoint predictor-corrector (two evaluations a step), or "
                                "kick-drift-kick (one, and with density = 'continuity' a pass of eq. (1) alone)")
    cfl: float = Field(0.25, gt=0, le=4.0, description="acoustic CFL number: dt <= cfl h / (c + |v|max) (where each method fails: docs/validation/stability.md)")
    viscous_number: float = Field(0.125, gt=0, le=1.0, description="viscous dt limit: dt <= viscous_number h^2 / nu_max")
    diffusion_number: float = Field(0.125, gt=0, le=1.0, description="thermal dt limit: dt <= diffusion_number h^2 / alpha_max")
    force_number: float = Field(0.25, gt=0, le=1.0, description="body-force dt limit: dt <= force_number sqrt(h / |a|max)")
    capillary_number: float = Field(0.25, gt=0, le=1.0, description="capillary dt limit: dt <= capillary_number sqrt(rho_mean h^3 / (2 pi sigma_max))")
    mach: float = Field(0.1, gt=0, le=0.3, description="target Mach number of the expected velocity scale")
    delta_rho: float = Field(0.05, gt=0, le=0.1, description="allowed density variation from body forces")
    skin: float = Field(0.25, ge=0.0, le=2.0, description="neighbour-list skin in units of dx")
    curvature: Literal["corrected", "paper"] = Field("corrected", description="interface curvature: eq. (9) with a corrected kernel gradient (default), or as printed")
    surface_force: Literal["csf", "stress"] = Field(
        "csf", description="surface tension: CSF, sigma curv grad C plus the Marangoni stress (default), or the "
                           "divergence of the surface stress sigma (I - n n)|grad C| as a pair sum (momentum-conserving)")
    curvature_passes: int = Field(1, ge=1, le=8, description="passes of the curvature average over the interface particles (each reaches a kernel support further along it; fewer spurious currents, a wider filter)")
    sharpness: float = Field(0.0, ge=0.0, le=1.0, description="interface sharpness pressure epsilon of Theta between phases, in units of P0 (0 = off)")
    backend: Literal["cpu", "cuda"] = Field(
        "cpu", description="where the stages and the step's updates run: the CPU loops, or their CUDA kernels on this "
                           "rank's GPU, which holds the state for the whole run (the `cuda` extra; the same results to "
                           "rounding: docs/architecture.md); a restart may change it")
    gpu_fma: bool = Field(False, description="let the GPU fuse multiply-adds (one rounding where the CPU rounds twice): faster, but no longer bitwise the CPU's results or those of a GPU run without it; no effect on the CPU")


class Run(_Strict):
    max_steps: Optional[int] = Field(None, ge=1, description="stop after this many steps")
    end_time: Optional[float] = Field(None, gt=0, description="stop at this simulated time")
    steady_tol: float = Field(0.0, ge=0, lt=1, description="stop when the window means of the monitored quantity over the last three windows drift less than this (relative) from one to the next; 0 = off")
    steady_window: int = Field(5, ge=2, le=1000, description="number of checks in the steady-state window")
    check_every: int = Field(200, ge=1, description="steps between diagnostics checks")
    log_every: int = Field(500, ge=1, description="steps between progress lines in a log")
    profile: bool = Field(False, description="time each part of the step with the device's kernels in it (summary.json's parts): on a GPU the host waits for the device after every part, which costs time; on the CPU it changes nothing")

    @model_validator(mode="after")
    def _some_stop(self):
        if self.max_steps is None and self.end_time is None:
            raise ValueError("set max_steps or end_time so the run ends")
        return self


class Parallel(_Strict):
    rebalance_every: int = Field(500, ge=0, description="steps between load-balance checks (0 = never)")
    imbalance: float = Field(0.1, gt=0, le=10, description="repartition when max/mean work - 1 exceeds this")


OUTPUT_FIELDS = ("x", "v", "p", "rho", "T", "phase", "gid", "kind")
BIPHASE_FIELDS = ("normal", "curvature")


class Output(_Strict):
    interval: Optional[float] = Field(None, ge=0, description="simulated time between field outputs (HDF5 + XDMF); 0 = none; default: end_time / 100, or none without end_time")
    fields: list[str] = Field(["x", "v", "p", "rho", "T", "gid", "kind"], description="fields written: " + ", ".join(OUTPUT_FIELDS + BIPHASE_FIELDS) + " (x is always written)")
    walls: bool = Field(False, description="write the wall particles too")
    collective: bool = Field(True, description="collective MPI-IO writes (false: independent)")

    @model_validator(mode="after")
    def _known(self):
        for f in self.fields:
            if f not in OUTPUT_FIELDS + BIPHASE_FIELDS:
                raise ValueError(f"output.fields: unknown field '{f}'; allowed: {', '.join(OUTPUT_FIELDS + BIPHASE_FIELDS)}")
        return self


class Checkpoint(_Strict):
    wall_interval: float = Field(1800.0, gt=0, description="wall-clock seconds between checkpoints")
    every_steps: Optional[int] = Field(None, ge=1, description="also checkpoint every this many steps")
    keep: int = Field(3, ge=1, le=1000, description="how many of the newest checkpoints are kept")
    at_end: bool = Field(True, description="checkpoint when the run ends, so that it can be extended")


class CaseModel(_Strict):
    case: CaseSection
    geometry: Geometry
    boundary: Boundary = Boundary()
    physics: Physics
    initial: Initial = Initial()
    numerics: Numerics = Numerics()
    parallel: Parallel = Parallel()
    run: Run
    output: Output = Output()
    checkpoint: Checkpoint = Checkpoint()

    @model_validator(mode="after")
    def _consistent(self):
        d = self.case.dim
        extra = sorted(set(self.boundary.model_fields_set) - set(FACES[:2 * d]))
        if extra:
            raise ValueError(f"boundary.{extra[0]}: a {d}D case has only the faces {', '.join(FACES[:2 * d])}")
        if len(self.geometry.size) != d:
            raise ValueError(f"lattice.size: needs {d} entries for dim = {d}, got {len(self.geometry.size)}")
        if min(self.geometry.size) <= 0:
            raise ValueError("lattice.size: every entry must be > 0")
        for a, ax in enumerate("xyz"[:d]):
            lo, hi = getattr(self.boundary, f"{ax}_lo"), getattr(self.boundary, f"{ax}_hi")
            if (lo.type == "periodic") != (hi.type == "periodic"):
                raise ValueError(f"boundary.{ax}_lo/{ax}_hi: periodic on one side needs periodic on the other")
            for name, face in ((f"{ax}_lo", lo), (f"{ax}_hi", hi)):
                if face.velocity is not None and len(face.velocity) != d:
                    raise ValueError(f"boundary.{name}.velocity: needs {d} entries")
                if face.type == "symmetry" and (face.velocity is not None or face.temperature != "adiabatic"):
                    raise ValueError(f"boundary.{name}: a symmetry face has no velocity or temperature")
        scene = SCENES[self.physics.flow]
        biphase = ", ".join(f"'{s.flow}'" for s in SCENES.values() if s.biphase)
        for f in self.output.fields:
            if f in BIPHASE_FIELDS and not scene.biphase:
                raise ValueError(f"output.fields: '{f}' exists only in bi-phase scenes (flow {biphase})")
        drop = self.geometry.drop
        if scene.biphase != (drop is not None):
            raise ValueError(f"lattice.drop: needed by flow {biphase}, and by no other flow")
        if drop is not None:
            if len(drop.center) != d or (drop.semi_axes is not None and len(drop.semi_axes) != d):
                raise ValueError(f"lattice.drop: center and semi_axes need {d} entries")
            if drop.semi_axes is not None and min(drop.semi_axes) <= 0:
                raise ValueError("lattice.drop.semi_axes: every entry must be > 0")
        if self.initial.T_linear and not {"y_lo", "y_hi"} <= set(self.fixed_temperatures()):
            raise ValueError("initial.T_linear: needs fixed temperatures on y_lo and y_hi (it runs between them)")
        if isinstance(self.initial.T_mode, list) and len(self.initial.T_mode) != d - 1:
            raise ValueError(f"initial.T_mode: one mode number per horizontal axis ({'x' if d == 2 else 'x and z'}), "
                             f"got {self.initial.T_mode}")
        ini = self.initial
        if ini.from_checkpoint is not None:
            if scene.biphase:
                raise ValueError("initial.from_checkpoint: single-phase flows only (a drop's phases are not fitted)")
            if ini.T is not None or ini.T_linear or ini.T_perturb > 0:
                raise ValueError("initial.from_checkpoint: the temperature comes from the checkpoint; "
                                 "initial.T, T_linear and T_perturb do not apply")
        scene.validate(self)
        return self

    def fixed_temperatures(self):
        """{face: temperature} of the faces of this dimension with a fixed (Dirichlet) temperature."""
        return {n: t for n in FACES[:2 * self.case.dim] if (t := getattr(self.boundary, n).temperature) != "adiabatic"}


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
        meaning (no drop, no step limit, a group the flow does not use) are left out.  As a case
        file it validates to the same case and reproduces the run."""
        out = self.as_dict()
        nm = self.model.numerics
        out["numerics"]["h_factor"] = nm.h_factor if nm.h_factor is not None else kernels.H_FACTOR[self.kernel_id]
        out["numerics"]["background"] = self.background
        out["initial"]["T"] = self.T_init
        out["output"]["interval"] = self.output_interval
        out["boundary"] = {n: f for n, f in out["boundary"].items() if n in FACES[:2 * self.dim]}
        for face in out["boundary"].values():
            if face["type"] == "wall" and face["velocity"] is None:
                face["velocity"] = [0.0] * self.dim
        return _drop_none(out)

    def resolved_toml(self, header=()):
        """resolved() as TOML text, after `header` lines written as comments."""
        comments = "".join("# " + " ".join(line.splitlines()) + "\n" for line in header)
        return comments + _toml(self.resolved()).rstrip("\n") + "\n"

    @property
    def output_interval(self):
        """Simulated time between field outputs; 0 when none are written."""
        o, r = self.model.output, self.model.run
        if o.interval is not None:
            return o.interval
        return r.end_time / 100.0 if r.end_time is not None else 0.0


# sections a restart may change: when and how the run stops, writes and balances
# what a restart may change: sections, and keys by their dotted names
# initial.from_checkpoint: a restart does not read the initial state (and the path is absolute where it was given)
RESTART_MUTABLE = ("run", "output", "checkpoint", "parallel", "numerics.backend", "numerics.gpu_fma",
                   "initial.from_checkpoint")


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)            # repr round-trips every (finite) float exactly
    if isinstance(v, str):
        return json.dumps(v)      # a JSON string is a TOML basic string
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def _toml(tree, prefix=""):
    """A TOML document of nested tables of numbers, strings, booleans and lists of them."""
    lines = [f"[{prefix}]"] if prefix and any(not isinstance(v, dict) for v in tree.values()) else []
    lines += [f"{k} = {_toml_value(v)}" for k, v in tree.items() if not isinstance(v, dict)]
    text = "\n".join(lines) + ("\n\n" if lines else "")
    for k, v in tree.items():
        if isinstance(v, dict):
            text += _toml(v, f"{prefix}.{k}" if prefix else k)
    return text


def _drop_none(tree):
    return {k: _drop_none(v) if isinstance(v, dict) else v for k, v in tree.items() if v is not None}


def restart_mismatch(written: dict, case: "Case"):
    """The first key, outside RESTART_MUTABLE, whose value differs between the case a checkpoint
    was written for (its validated form) and `case`, both resolved, as 'key: old -> new'; None
    when they agree.  Resolved, a default and its explicit value are the same case."""
    def walk(a, b, path):
        if path in RESTART_MUTABLE:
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
        return f"(its case no longer validates: {exc})"
    return walk(then, case.resolved(), "")


def _parse_value(text):
    """A --set value: TOML syntax when it parses (numbers, booleans, lists), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict, sets) -> dict:
    """Apply `key.sub=value` overrides to the raw TOML tree; unknown keys are caught by validation."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for item in sets or ():
        if "=" not in item:
            raise CaseError(f"--set {item!r}: expected key=value, e.g. physics.Ra=1e5")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise CaseError(f"--set {item!r}: empty key part")
        node = out
        for p in parts[:-1]:
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            elif not isinstance(nxt, dict):
                raise CaseError(f"--set {key}: '{p}' is a value, not a table")
            else:
                nxt = node[p] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in nxt.items()}
            node = nxt
        node[parts[-1]] = _parse_value(value.strip())
    return out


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
        raise CaseError(f"{path}: not a text file (byte {exc.start} is not UTF-8); a case file is TOML") from None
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
    n_layers = int(math.ceil(support / dx - 1e-9))
    periodic = tuple(getattr(m.boundary, f"{ax}_lo").type == "periodic" for ax in "xyz"[:d])
    size = tuple(m.geometry.size)
    for a in range(d):
        if periodic[a] and size[a] < 2.0 * (support + nm.skin * dx):
            raise CaseError(f"lattice.size[{a}]: a periodic extent must be at least two kernel supports "
                            f"({2 * (support + nm.skin * dx):.4g}), got {size[a]}")
        n = size[a] / dx
        if abs(n - round(n)) > 1e-6:
            raise CaseError(f"lattice.size[{a}]: must be a whole number of dx = 1/resolution, got {size[a]} "
                            f"with resolution {m.geometry.resolution}")

    scene = SCENES[ph.flow]
    rho0, cp = RHO0, CP
    u = scene.units(m, size)
    # the body force's pressure grows over the box's extent along it: a 5 x 1 Benard box's height, not 5
    along = max((size[a] for a in range(d) if u.gravity[a] != 0.0 or u.buoyancy[a] != 0.0), default=max(size))
    # what bounds the sound speed from below: the expected speed at the Mach number, the density
    # variation the body force may cause, and the scene's own (a drop's Laplace pressure)
    c_bounds = {"velocity scale / mach": u.v_ref / nm.mach, "body force": math.sqrt(u.body * along / nm.delta_rho),
                **scene.sound_bounds(m, u, nm.delta_rho)}
    c = max(c_bounds.values()) if u.do_flow else 0.0
    background = nm.background if nm.background is not None else (TRANSPORT_BACKGROUND if nm.transport else 1.0)
    extra = (scene.phases(m, u, c)
             or dict(rho0_ph=(rho0,), mu_ph=(rho0 * u.nu,), kappa_ph=(rho0 * cp * u.alpha,), cp_ph=(cp,)))
    P0 = rho0 * c * c / 7.0
    T_init = m.initial.T if m.initial.T is not None else ph.T_ref
    case = Case(model=m, source=source, dim=d, size=size, dx=dx, h=h, kernel_id=kid, support=support,
                n_layers=n_layers, rho0=rho0, cp=cp, nu=u.nu, alpha=u.alpha, c=c, P0=P0,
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
            raise CaseError(f"numerics.surface_force = 'stress': the drop comes within {gap:.4g} of the {ax} faces; "
                            f"it needs {2.0 * c.support:.4g} (two kernel supports), or 'csf', which handles walls and "
                            "symmetry faces")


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
            raise CaseError(f"{given or m.physics.flow}: these give a {what} of {v!r}; it must be positive and finite")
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
            raise CaseError(f"lattice.drop: the {side} gets no particles (center {m.geometry.drop.center}, radius "
                            f"{m.geometry.drop.radius}, in a box of {list(c.size)} at dx = {c.dx:.4g})")
