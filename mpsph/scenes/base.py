"""What a scene is: the hooks the case, the set-up, the monitor, the summary, the command's
result line and `mpsph.app.compare` call, with the defaults of a scene that has none of its own
(a single-phase flow started at rest at its hydrostatic pressure, monitored by its kinetic
energy).  A scene module in
this package defines one `SCENE`, an instance of a Scene subclass; mpsph.scenes finds it."""
from dataclasses import dataclass, field

import numpy as np

from mpsph.initial.lattice import linear_start
from mpsph.measures import flow
from mpsph.sph.eos import CLAMP


class NoReference(ValueError):
    """A summary has nothing to be compared with; the message says why, in one line."""


# the units' reference density and heat capacity (of the ambient fluid in bi-phase scenes)
RHO0 = 1.0
CP = 1.0


def up(dim):
    """The unit vector along +y, against gravity."""
    e = np.zeros(dim)
    e[1] = 1.0
    return e


def hydrostatic_pressure(case, y):
    """The pressure that balances the body forces along y in the fluid at rest, for the initial
    temperature (uniform, or linear in y: linear_start), zero in the mean over the height
    so that the fluid keeps the lattice's mass to first order:
    p = rho0 int_{H/2}^{y} (g_y + b_y (T(y') - T_ref)) dy'.  Body forces along other axes drive
    flow (along periodic axes) and are not balanced."""
    H = case.size[1]
    g, b = case.gravity[1], case.buoyancy[1]
    if linear_start(case):
        lo, hi = float(case.face("y_lo").temperature), float(case.face("y_hi").temperature)
        T_mid, slope = 0.5 * (lo + hi), (hi - lo) / H
    else:
        T_mid, slope = case.T_init, 0.0
    s = y - 0.5 * H
    return case.rho0 * ((g + b * (T_mid - case.T_ref)) * s + b * slope * (0.5 * s * s - H * H / 24.0))


def hydrostatic_heights(case, y, samples=4097):
    """The lattice's heights y moved so that equal-mass particles stand as densely as the EOS
    density of hydrostatic_pressure: the summation density reads the pressure off the spacing,
    so an even lattice would start out of balance (an acoustic transient of about 0.04
    free-fall velocities in a layer heated from below).  Each height keeps its share of the
    fluid's mass below it, so the plates stay where they are; the walls' layers beyond them
    take the spacing of the fluid at their plate, which the fluid next to it sums."""
    if case.periodic[1] or (case.gravity[1] == 0.0 and case.buoyancy[1] == 0.0):
        return y
    H = case.size[1]
    s = np.linspace(0.0, H, samples)
    rho = np.maximum(hydrostatic_pressure(case, s) / case.P0 + 1.0, CLAMP**7) ** (1.0 / 7.0)
    below = np.concatenate(([0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(s))))
    rho *= H / below[-1]
    below *= H / below[-1]
    return np.where(y < 0.0, y / rho[0], np.where(y > H, H + (y - H) / rho[-1], np.interp(y, below, s)))


@dataclass
class Units:
    """The dimensional inputs a scene derives from its groups, in units where the reference
    length, temperature difference, density and heat capacity are one (docs/model.md §1)."""
    nu: float                      # kinematic viscosity of the ambient fluid
    alpha: float                   # thermal diffusivity of the ambient fluid
    v_ref: float                   # expected velocity scale: the sound speed is v_ref / mach
    gravity: np.ndarray            # constant body acceleration
    buoyancy: np.ndarray           # acceleration per unit (T - T_ref)
    body: float = 0.0              # body acceleration the pressure must balance (a bound of c)
    do_flow: bool = True           # the particles move (momentum and continuity)
    do_energy: bool = False        # the energy equation
    more: dict = field(default_factory=dict)   # the scene's own numbers, for its later hooks


class Scene:
    flow = ""          # the value of physics.flow
    needs = ()         # the physics groups it must be given
    sources = ()       # the case keys its dimensional numbers come from (named when one is unusable)
    biphase = False    # two phases: geometry.drop, the interface stages, the bi-phase fields
    conduction_start = False   # the initial temperature is the conduction profile between the y walls

    # -- the case -----------------------------------------------------------------
    def validate(self, m):
        """Consistency of a validated CaseModel the scene needs; raise ValueError (one line)."""

    def units(self, m, size) -> Units:
        raise NotImplementedError

    def sound_bounds(self, m, u, delta_rho):
        """Lower bounds of the sound speed beyond the velocity scale and the body force."""
        return {}

    def phases(self, m, u, c):
        """Case fields of a bi-phase scene (per-phase tables, surface tension); {} for one phase."""
        return {}

    # -- the initial state ------------------------------------------------------------
    def initial(self, case, p, n_f):
        """Set the initial velocity of the first n_f (fluid) particles of p; return their initial
        pressure (the density follows from the EOS): here at rest, the hydrostatic pressure of
        the body forces (zero without), so that no acoustic transient starts the run."""
        return hydrostatic_pressure(case, p.x[:n_f, 1])

    def lattice_heights(self, case, y):
        """The heights of the lattice's points (fluid and walls) with the density by summation:
        the hydrostatic spacing of the pressure initial() gives."""
        return hydrostatic_heights(case, y)

    # -- measures: they read the state held, never advance it -------------------------------
    def measure(self, sim):
        """The scene's diagnostics (a dict), or None.  The solver's derived fields and ghosts are
        those of the state held when a measure runs (the runner sees to it)."""
        return None

    def monitor(self, sim, diag):
        """The monitored quantity (the steady-state test acts on it) and its progress label;
        summed exactly, so the same on any rank count."""
        ke = flow.kinetic_energy(sim)
        return ke, f"KE {ke:.4g}"

    def monitored(self, case):
        """The name of what monitor() returns, for summary.json ("monitored") and plots."""
        return "kinetic energy"

    def history_row(self, sim, diag):
        """A row of the scene's history at each check (its history_columns, in order), or None."""
        return None

    def history_columns(self, case):
        """The names of the columns of history_row: summary.json's "history_columns" beside its
        rows, "history", which plots and scripts read by name (mpsph.io.summary.history)."""
        return ()

    def steady_columns(self, case):
        """The history columns the steady-state test watches beside the monitored quantity: every
        quantity the scene's results are compared by, so that a run is steady only when each of
        them is."""
        return ()

    def summary(self, case, diag, history):
        """The scene's keys of summary.json from its last measures and its history rows."""
        return {}

    def result(self, s):
        """The scene's part of the command's result line, from the summary."""
        return ""

    def failures(self, s):
        """Why a run's physics has gone wrong though it ran to its end (one line each; [] when
        nothing says so), from its summary: summary.json's "failed", the result line and
        `mpsph compare` say it.  Of a bi-phase scene: particles with more than three quarters of
        their fluid neighbours of the other phase (none at a resolved interface, even at R/dx 10:
        mpsph.solver.health), the phases mixing."""
        mixed = (s.get("health") or {}).get("mixed_share")
        if self.biphase and mixed and mixed["value"] > 0.0:
            return [f"the phases mixing: {100 * mixed['value']:.2g}% of the particles have more than three "
                    f"quarters of their neighbours of the other phase (t = {mixed['t']:.4g})"]
        return []

    def compare(self, s):
        """The summary beside its published references (text); NoReference when there are none."""
        raise NoReference(f"{s.get('case', '?')}: flow '{self.flow}' has no published reference in "
                          "mpsph.app.compare")
