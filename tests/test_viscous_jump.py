"""The viscous force where the viscosity jumps (mpsph.sph.interface.viscous_jump_at, docs/model.md §4).

Across the plane x = 1 between phases of viscosities mu_0 (x < 1) and mu_1, the shear flow
v = (b y, 0) has its normal velocity varying along the interface.  It is divergence-free, and its
viscous force div(mu (grad v + grad v^T)) is b (mu_1 - mu_0) delta(x - 1) e_y: per unit length
of interface the total force along y is b (mu_1 - mu_0) (summed over 0.5 < x < 1.5, 0.5 < y < 1.5).  The
Hu & Adams pair form alone, div(mu grad v), gives 0 (v_y = 0 everywhere), so without the jump term this
test fails; it is the term that sets the migrating drop's speed (docs/validation/droplet.md)."""
import numpy as np
import pytest
from conftest import CASES

from mpsph.app.surface_check import build
from mpsph.decomposition import comm as mpi
from mpsph.setup.case import load


def _total_force(sets, b=0.3):
    case = load(CASES / "droplet2d.toml", ["physics.marangoni=false", *sets])
    sim, select = build(case, "flat")
    p, n = sim.p, sim.p.n_own
    p.v[:n, 0] = b * p.x[:n, 1]
    sim.state_changed(moved=False)
    sim.evaluate()
    rows = sim.fluid[select]
    rows = rows[np.abs(p.x[rows, 0] - 1.0) < 0.5]     # away from the x faces, which the shear flow crosses
    total = mpi.exact_sum(sim.comm, (p.m[rows, None] * p.dv[rows]))
    mu0, mu1 = case.mu_ph
    return total, b * (mu1 - mu0)          # the window is one unit of interface long


@pytest.mark.parametrize("resolution", [20, 30, 60])        # R/dx 10, 15, 30
@pytest.mark.parametrize("mu", [0.5, 0.1])
def test_shear_force_of_the_viscosity_jump_per_length(resolution, mu):
    """Measured: the total along y 1.0018 of b (mu_1 - mu_0) at every resolution and ratio (the
    lattice's kernel sum, as the flat Marangoni force's), 0 without the jump term; along x 0 to
    roundoff."""
    (fx, fy), want = _total_force([f"geometry.resolution={resolution}", f"physics.ratios.mu={mu}"])
    assert fy == pytest.approx(want, rel=0.01), (fy, want)
    assert abs(fx) < 1e-6 * abs(want), fx


def test_no_jump_no_force():
    """Equal viscosities: the shear flow has no viscous force at all (the pair form's sum is 0
    exactly, the jump term's too)."""
    (fx, fy), want = _total_force(["physics.ratios.mu=1.0"])
    assert want == 0.0 and abs(fy) < 1e-12 and abs(fx) < 1e-12, (fx, fy)


def test_the_paper_form_carries_the_jump_itself():
    """Eq. (3)'s central pair form (numerics.viscosity = "paper") has the jump's shear force in it
    and gets no jump term added: measured 0.9465 of b (mu_1 - mu_0) at R/dx 10-30 (its lattice
    anisotropy, as its Poiseuille flow's); 1.95 if the term were added to it as well."""
    (_, fy), want = _total_force(["numerics.viscosity=paper"])
    assert fy == pytest.approx(want, rel=0.06), (fy, want)
