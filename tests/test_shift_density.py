"""The density that follows the transport shift (numerics.density = "continuity_shift"): its stage
gives the change of the particles' own density, m sum W, as the shift moves them."""
import numpy as np
import pytest

from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation


@pytest.mark.parametrize("case,sets", [("cavity2d", ["geometry.resolution=20"]),
                                       ("laplace2d", ["geometry.resolution=20"])])
def test_the_shift_density_is_the_change_of_the_number_density_along_the_shift(case_path, case, sets):
    """Moved by b dshift (b small: at most 1e-4 dx), each fluid particle's sum W changes by
    b drho_shift / rho to first order in b, up to the spread of the volumes V_j beside m_i / rho_i
    (measured: 0.12% rms of the change in the cavity, 0.30% about the drop; a density that does
    not follow the shift misses all of it)."""
    sim = Simulation(load(case_path(case), [*sets, "numerics.density=continuity_shift"]))
    for _ in range(20):
        sim.step()
    sim.state_changed()
    sim.evaluate()
    f, p = sim.fluid, sim.p
    n0 = 1.0 / p.V[f]
    dshift = p.dshift[f].copy()
    b = 1e-4 * sim.case.dx / np.abs(dshift).max()
    predicted = b * p.drho_shift[f] / p.rho[f]
    assert np.abs(predicted).max() > 1e-7, "the shift moves the particles"
    p.x[f] += b * dshift
    sim.state_changed()
    sim.refresh()
    actual = p.V[f] ** -1 / n0 - 1.0
    err = np.sqrt(np.mean((predicted - actual) ** 2) / np.mean(actual ** 2))
    assert err < 0.01, err
