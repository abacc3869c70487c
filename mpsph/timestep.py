"""The dt limits of a step, one definition for the run and for `mpsph check`'s estimate:
dt = min of the acoustic CFL, viscous, thermal-diffusion, body-force and capillary limits
(Morris et al. 1997; Cleary & Monaghan 1999; Brackbill et al. 1992 for capillary waves)."""
import math

import numpy as np

VISCOUS_NUMBER = 0.125      # dt <= 0.125 h^2 / nu_max
DIFFUSION_NUMBER = 0.125    # dt <= 0.125 h^2 / alpha_max
FORCE_NUMBER = 0.25         # dt <= 0.25 sqrt(h / |a|_max)
CAPILLARY_NUMBER = 0.25     # dt <= 0.25 sqrt(rho_mean h^3 / (2 pi sigma_max))


def limits(case, vmax, amax):
    """Each dt limit by name, for the largest speed `vmax` and acceleration `amax` of any fluid
    particle (the force limit only where amax > 0)."""
    out = {}
    h = case.h
    if case.do_flow:
        out["acoustic"] = case.model.numerics.cfl * h / (case.c + vmax)
        if case.nu_max > 0:
            out["viscous"] = VISCOUS_NUMBER * h**2 / case.nu_max
        if amax > 0:
            out["force"] = FORCE_NUMBER * math.sqrt(h / amax)
    if case.do_energy and case.alpha > 0:
        out["diffusion"] = DIFFUSION_NUMBER * h**2 / case.alpha_max
    if case.biphase and case.sigma_max > 0:
        rho_mean = float(np.mean(case.rho0_ph))
        out["capillary"] = CAPILLARY_NUMBER * math.sqrt(rho_mean * h**3 / (2.0 * math.pi * case.sigma_max))
    return out
