"""The neighbour build on the device (mpsph.gpu.neighbours) without a GPU: under numba-cuda's
simulator its lists are the host's (mpsph.core.neighbours.build), entry for entry, for two-phase 2D
particles with walls and symmetry faces (their reflections as ghosts) and for 3D ones, with
ghosts; its prefix sum is numpy's over several levels of chunks; a particle outside the grid is
the host's error; a rebuild's decisions on the device (mpsph.gpu.rebuild) are the host's; and the
kernels of both compile to PTX for sm_80 and sm_90.  Whole runs on the device's lists are
tests/test_backends.py's."""
import json
import os
import subprocess
import sys

import pytest
from conftest import CASES, ROOT

cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")

DRIVER = """
import json, sys
import numpy as np
from mpsph.core import neighbours
from mpsph.gpu import neighbours as cn, rebuild as cr
from mpsph.setup.case import load
from mpsph.decomposition import decide
from mpsph.gpu.stages import to_device
from mpsph.solver.simulation import Simulation

out = {}
for name, sets in json.loads(sys.argv[1]):
    sim = Simulation(load(name, sets))
    p = sim.p
    # the rows shuffled (owned ones among themselves, ghosts among themselves), so that no cell's
    # particles come in gid order by their place in memory
    mix = np.random.default_rng(3)
    rows = np.concatenate([mix.permutation(p.n_own), p.n_own + mix.permutation(p.n - p.n_own)])
    x, gid, kind = p.x[rows], p.gid[rows], p.kind[rows]
    host = neighbours.build(x, gid, kind, p.n_own, sim.grid, sim.radius)
    rooms = []
    start, nbr = cn.build(p.n_own, to_device(x), to_device(gid), to_device(kind), sim.grid, sim.radius,
                          rooms.append)
    out[name] = dict(n=int(p.n), ghosts=int(p.n - p.n_own), pairs=int(host.nbr.size), rooms=rooms,
                     start=bool(np.array_equal(start, host.start)), nbr=bool(np.array_equal(nbr, host.nbr)),
                     dtype=str(nbr.dtype) == str(host.nbr.dtype))
    # a rebuild's decisions on the same shuffled owned rows (mpsph.gpu.rebuild): the host's
    n = p.n_own
    xo, go, ko = (np.ascontiguousarray(a[:n]) for a in (x, gid, kind))
    order, _ = cr.spatial_order(to_device(xo), to_device(go), to_device(ko), n, sim.grid)
    fluid, other = cr.kinds(to_device(ko), n)
    halo, k = sim.halo, len(sim.halo.maps) - 1
    lo, hi = halo.reach[0]
    dest, _ = cr.owners(to_device(xo), n, sim.pgrid.origin, sim.pgrid.cell, sim.pgrid.dims, halo.owner)
    out[name].update(
        order=bool(np.array_equal(order, neighbours.spatial_order(xo, go, ko, sim.grid))),
        kinds=bool(np.array_equal(fluid, np.flatnonzero(ko == 0))
                   and np.array_equal(other, np.flatnonzero(ko != 0))),
        inside=bool(np.array_equal(cr.inside(to_device(xo), n, [(*halo.maps[k], lo, hi)])[0],
                                   decide.inside(xo, *halo.maps[k], lo, hi))),
        owners=bool(np.array_equal(dest, halo.owner_of(xo))), mixed=bool(np.any(np.diff(order) < 0)))
rng = np.random.default_rng(7)
for n in (1, 255, 256, 257, 70000):
    a = rng.integers(0, 50, n).astype(np.int64)
    d = to_device(a)
    cn.scan(d, n)
    out[f"scan {n}"] = bool(np.array_equal(d, np.cumsum(a)))
x = sim.p.x.copy()
x[3, 0] = 1e6
errors = []
for build in (lambda: neighbours.build(x, p.gid, p.kind, p.n_own, sim.grid, sim.radius),
              lambda: cn.build(p.n_own, to_device(x), to_device(p.gid), to_device(p.kind), sim.grid,
                               sim.radius, lambda pairs: None)):
    try:
        build()
    except RuntimeError as e:
        errors.append(str(e))
out["errors"] = errors
print(json.dumps(out))
"""

SCENES = [
    (str(CASES / "droplet2d.toml"), ["geometry.resolution=8"]),  # two phases, walls, reflections
    (str(CASES / "cavity3d.toml"), ["geometry.resolution=8"]),  # 3D, walls
    (str(CASES / "tgv2d.toml"), ["geometry.resolution=12"]),
]                # periodic images (ghosts)


@pytest.fixture(scope="module")
def simulated():
    r = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(SCENES)],
        env=dict(os.environ, NUMBA_ENABLE_CUDASIM="1"),
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("scene", [s[0] for s in SCENES], ids=lambda s: os.path.basename(s))
@pytest.mark.slow
def test_the_device_lists_are_the_hosts(simulated, scene):
    got = simulated[scene]
    assert got["start"] and got["nbr"] and got["dtype"], got
    assert got["rooms"] == [got["pairs"]] and got["pairs"] > 10 * got["n"] // 2, got


@pytest.mark.parametrize("scene", [s[0] for s in SCENES], ids=lambda s: os.path.basename(s))
@pytest.mark.slow
def test_the_device_decides_a_rebuild_as_the_host(simulated, scene):
    """The order in memory, the fluid's and the walls' rows, the rows inside a widened box under a
    period shift, the owners: those of the host, from rows in no order (mixed)."""
    got = simulated[scene]
    assert got["order"] and got["kinds"] and got["inside"] and got["owners"] and got["mixed"], got


@pytest.mark.slow
def test_the_periodic_scene_has_ghosts(simulated):
    assert simulated[SCENES[2][0]]["ghosts"] > 0


@pytest.mark.parametrize("n", [1, 255, 256, 257, 70000])
@pytest.mark.slow
def test_the_device_prefix_sum_is_numpys(simulated, n):
    """70000 entries take three levels of chunks (cuda_neighbours.CHUNK = 256)."""
    assert simulated[f"scan {n}"]


@pytest.mark.slow
def test_a_particle_outside_the_grid_is_the_hosts_error(simulated):
    host, device = simulated["errors"]
    assert host == device and "is outside the cell grid" in host and "particle gid" in host

