"""Natural convection (flow 'natural-convection'), and the differentially heated cavity as its
measured case: free-fall units (L = dT = 1, g beta dT = 1), Boussinesq buoyancy along +y.  The
cavity (x walls at two temperatures) is measured by its Nusselt numbers and midline velocity
maxima (mpsph.measures.convection) and compared with de Vahl Davis (2D) and the cube (3D)."""
import math

import numpy as np

from mpsph.measures import convection
from mpsph.scenes.base import NoReference, Scene, Units, up
from mpsph.validation import reference

# the result line and mpsph.app.compare: (summary key, label)
QUANTITIES = (("nu_mean", "Nu-bar"), ("nu_hot", "Nu0 (hot wall)"), ("u_max", "u_max (alpha/L)"),
              ("u_max_y", "  at y"), ("v_max", "v_max (alpha/L)"), ("v_max_x", "  at x"))


def is_cavity(case):
    """A differentially heated cavity: x walls at two different temperatures (its Nusselt
    numbers are scaled by their difference)."""
    lo, hi = case.face("x_lo").temperature, case.face("x_hi").temperature
    return "adiabatic" not in (lo, hi) and lo != hi


class NaturalConvection(Scene):
    flow = "natural-convection"
    needs = ("Ra", "Pr")
    sources = ("physics.Ra", "physics.Pr")

    def validate(self, m):
        fixed = m.fixed_temperatures()
        if len(set(fixed.values())) < 2:
            # free-fall units and Ra take the walls' temperature difference as the unit
            named = (" and ".join(f"boundary.{n}.temperature = {t}" for n, t in fixed.items())
                     or "no wall has a fixed temperature")
            raise ValueError("natural-convection needs walls at two different temperatures (the dT of Ra): "
                             f"{named}")

    def units(self, m, size):
        ph, d = m.physics, m.case.dim
        nu = math.sqrt(ph.Pr / ph.Ra)
        # a = -beta (T - T0) g_vec = +g beta (T - T0) e_y; v_ref: de Vahl Davis v_max / sqrt(Ra Pr),
        # 0.14 (1e3) .. 0.26 (1e6); body: g beta |T - T0|_max
        return Units(nu=nu, alpha=nu / ph.Pr, v_ref=0.25, gravity=np.zeros(d), buoyancy=up(d) * 1.0, body=0.5,
                     do_energy=True)

    def measure(self, sim):
        return convection.cavity(sim) if is_cavity(sim.case) else None

    def monitored(self, case):
        return "Nu-bar (volume)" if is_cavity(case) else super().monitored(case)

    def monitor(self, sim, diag):
        if diag is None:
            return super().monitor(sim, diag)
        return diag["nu_mean"], f"Nu {diag['nu_mean']:.4f}"

    def history_columns(self, case):
        # what the results are compared by, at every check: a steady run's time means beside its
        # final values (3D adds the hot wall's Nu on z = 1/2)
        return (("t", "nu_mean", "nu_hot", "nu_cold") + (("nu_hot_mid",) if case.dim == 3 else ())
                + ("nu_hot_q", "nu_cold_q", "heat_imbalance", "u_max", "v_max"))

    def steady_columns(self, case):
        # all but the imbalance, a difference near zero that a relative drift cannot judge; a box
        # that is no cavity has no rows (its monitor alone decides)
        if not is_cavity(case):
            return ()
        return tuple(k for k in self.history_columns(case)[1:] if k != "heat_imbalance")

    def history_row(self, sim, diag):
        if diag is None:
            return None
        return [sim.t, *(float(diag[k]) for k in self.history_columns(sim.case)[1:])]

    def summary(self, case, diag, history):
        if diag is None:
            return {}
        out = {k: diag[k] for k in ("nu_hot", "nu_cold", "nu_mean", "nu_hot_q", "nu_cold_q", "heat_imbalance",
                                    "u_max", "u_max_y", "v_max", "v_max_x")}
        out.update(
            nu_local_hot=diag["nu_hot_y"].tolist(),
            nu_local_cold=diag["nu_cold_y"].tolist(),  # [y, Nu(y)]
            nu_hot_midplane=diag.get("nu_hot_mid"),
            # the mid-line profiles: u(y) at x = 1/2, v(x) and T(x) at y = 1/2 (alpha/L units)
            profiles={k: np.asarray(v).tolist() for k, v in diag["profiles"].items()},
        )
        return out

    def result(self, s):
        if s.get("nu_mean") is None:
            return ""
        return (f"; Nu_mean {s['nu_mean']:.4f}, Nu_hot {s['nu_hot']:.4f}, Nu_cold {s['nu_cold']:.4f}, u_max "
                f"{s['u_max']:.3f} @ y={s['u_max_y']:.3f}, v_max {s['v_max']:.3f} @ x={s['v_max_x']:.3f}, "
                f"steady {s['steady']}")

    def compare(self, s):
        if s.get("nu_mean") is None:
            raise NoReference(f"{s.get('case', '?')} is not a heated-cavity run (no Nusselt numbers)")
        dim = s.get("dim")
        if dim not in (2, 3):
            raise NoReference(f"{s.get('case', '?')}: the summary does not say its dimension (written by "
                              "mpsph before 0.2.0); rerun it")
        tab, name = (reference.DE_VAHL_DAVIS, "de Vahl Davis "
                                              "(2D)") if dim == 2 else (reference.CUBE, "the cube (3D)")
        ra = s.get("Ra")
        key = reference.nearest_ra(ra, tab) if ra else None
        if key is None:
            listed = ", ".join(f"{k:.0e}" for k in tab)
            raise NoReference(f"{s['case']}: Ra = {ra} has no reference in {name}; tabulated: {listed}")
        return "\n".join(_square(s, key) if dim == 2 else _cube(s, key))


def _row(label, v, r, others=""):
    return f"{label:22s} {v:10.4f} {r:12.4f} {100 * (v - r) / r:7.2f}%{others}"


def _head(s, key):
    return (f"{s['case']} ({s['dim']}D) at Ra = {key:.0e}, dx = 1/{round(1 / s['dx'])}, {s['steps']} steps, "
            f"t = {s['t_end']:.4g}, steady = {s['steady']}")


def _square(s, key):
    ref = reference.DE_VAHL_DAVIS[key]
    lines = [_head(s, key), f"{'quantity':22s} {'mpsph':>10s} {'de Vahl Davis':>12s} {'error':>8s}"]
    lines += [_row(label, s[k], ref[k]) for k, label in QUANTITIES if s.get(k) is not None]
    if s.get("nu_hot_q") is not None:       # the walls' heat as the scheme passes it
        lines.append(_row("Nu hot (scheme)", s["nu_hot_q"], ref["nu_hot"]))
        lines.append(f"heat through the walls: hot {s['nu_hot_q']:.4f}, cold {s['nu_cold_q']:.4f}, "
                     f"the fluid's net gain {100 * s['heat_imbalance']:+.2f}% of the hot wall's")
    t1 = reference.PAPER_TABLE1[key]
    lines.append(f"paper (Table 1) Nu-bar: SPH 1/50 {t1['sph50']}, 1/100 {t1['sph100']}, "
                 f"1/200 {t1['sph200']}; FEM {t1['fem']}")
    return lines


def _cube(s, key):
    ref = reference.CUBE[key]
    lines = [_head(s, key), f"{'quantity':22s} {'mpsph':>10s} {'reference':>12s} {'error':>8s}"]
    for k, label, table in (("nu_hot", "Nu hot wall", "nu_hot"), ("nu_mean", "Nu-bar (volume)", "nu_hot"),
                            ("nu_hot_midplane", "Nu hot wall, z = 1/2", "nu_hot_midplane")):
        if s.get(k) is not None:
            (_, r), rest = ref[table][0], ref[table][1:]
            lines.append(_row(label, s[k], r, "   (" + "; ".join(f"{n} {v:.4f}" for n, v in rest) + ")"))
    lines.append("reference: " + ref["nu_hot"][0][0] + "; all " + reference.CUBE_SOURCE)
    return lines


SCENE = NaturalConvection()
