"""The dt limits of a step, one definition for the run and for `mpsph check`'s estimate:
dt = min of the acoustic CFL, viscous, thermal-diffusion, body-force and capillary limits
(Morris et al. 1997; Cleary & Monaghan 1999; Brackbill et al. 1992 for capillary waves), each
with its factor under `numerics` (cfl 0.25, viscous_number 0.125, diffusion_number 0.125,
force_number 0.25, capillary_number 0.25 by default)."""
import math

import numpy as np


def limits(case, vmax, amax):
    """Each dt limit by name, for the largest speed `vmax` and acceleration `amax` of any fluid
    particle (the force limit only where amax > 0)."""
    out = {}
    h, nm = case.h, case.model.numerics
    if case.do_flow:
        out["acoustic"] = nm.cfl * h / (case.c + vmax)
        if case.nu_max > 0:
            out["viscous"] = nm.viscous_number * h**2 / case.nu_max
        if amax > 0:
            out["force"] = nm.force_number * math.sqrt(h / amax)
    if case.do_energy and case.alpha > 0:
        out["diffusion"] = nm.diffusion_number * h**2 / case.alpha_max
    if case.biphase and case.sigma_max > 0:
        rho_mean = float(np.mean(case.rho0_ph))
        out["capillary"] = nm.capillary_number * math.sqrt(rho_mean * h**3 / (2.0 * math.pi * case.sigma_max))
    return out
