"""The CUDA backend (numerics.backend = "cuda", mpsph.solver.backends) without a GPU: under numba-cuda's
simulator its kernels' threads run the stages' items on device copies of the arrays, so a run on
it must be bitwise the CPU backend's run, in every scene, at every step (1e-12
relative); a 2-rank run bitwise the 1-rank one; a restart may move a run from one backend to the
other.  The control, a backend that never brings what the device wrote back to the host, differs.
Without a device the backend is refused with a one-line error, and a run too large for its GPU names its
size."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import CASES, ROOT, final_state, first_difference, mpirun, mpsph

pytest.importorskip("numba.cuda", reason="numba-cuda is not installed: pip install -e '.[cuda]'")

SIM = dict(NUMBA_ENABLE_CUDASIM="1")

# every scene, tiny: a few hundred particles (the 3D ones a few thousand), a few steps; midpoint and
# kdk; the forms are those other tests compile, so that this one finds them in numba's cache
SCENES = [
    # drop: two phases, walls, energy; the density that follows the transport shift (its stage)
    ("droplet2d", 3, ["geometry.resolution=8", "numerics.density=continuity_shift"]),
    ("benard2d_periodic", 3, ["geometry.resolution=8", "numerics.integrator=kdk"]),  # continuity pass
    ("cavity3d", 1, ["geometry.resolution=8"]),
    # the 3D interface (colour gradient, curvature, Marangoni stress) in a smaller cube
    (
        "droplet3d",
        1,
        [
            "geometry.resolution=8",
            "geometry.size=[1.5,1.5,1.5]",
            "geometry.drop.center=[0.75,0.75,0.75]",
            "geometry.drop.radius=0.4",
        ],
    ),
    ("channel2d", 3, ["geometry.resolution=30"]),
    ("conduction2d", 3, []),
    ("hydrostatic2d", 3, ["geometry.resolution=10"]),
    ("tgv2d", 3, ["geometry.resolution=12", "numerics.density=summation"]),
    # the neighbours' surface stress (the colour gradient's ghosts) and the curvature passes' copy
    (
        "laplace2d",
        2,
        ["geometry.resolution=8", "numerics.surface_force=stress", "numerics.curvature_passes=2"],
    ),
]


def simulated(args, timeout=600):
    """`python ARGS` under numba-cuda's simulator, from the checkout's root."""
    return subprocess.run([sys.executable, *args], env=dict(os.environ, **SIM), cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def last_json(r):
    """The JSON object a driver prints last, once it exited cleanly."""
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _driver(cases, *extra):
    spec = json.dumps([[str(CASES / f"{c}.toml"), steps, sets] for c, steps, sets in cases])
    return last_json(simulated([str(ROOT / "tests" / "backend_driver.py"), spec, *extra], timeout=900))


# the scenes in three drivers of about equal cost, for the test workers to share out: a driver's
# start under the simulator costs about 4 s, a tiny scene 3 to 10
GROUPS = [(0, 7, 5), (3, 8, 6), (1, 4, 2)]
assert sorted(i for g in GROUPS for i in g) == list(range(len(SCENES)))


@pytest.mark.parametrize("group", GROUPS, ids=["+".join(SCENES[i][0] for i in g) for g in GROUPS])
@pytest.mark.slow
def test_the_cuda_backend_is_the_cpu_backend_in_every_scene(group):
    for case, sets, entry in _driver([SCENES[i] for i in group]):
        assert entry["backends"] == ["cpu", "cuda"], (case, sets, entry)
        assert max(entry["worst"].values()) <= 1e-12 and entry["first"] is None, (case, sets, entry)


@pytest.mark.slow
def test_a_backend_that_never_brings_the_device_fields_back_differs():
    (_, _, entry), = _driver(SCENES[:1], "--no-sync")
    assert entry["first"] is not None and max(entry["worst"].values()) > 1e-3


def _run(n, out, steps, *extra, env=SIM):
    args = [
        "run",
        str(CASES / "droplet2d.toml"),
        "--out",
        str(out),
        "--quiet",
        "--set",
        "geometry.resolution=8",
        "--set",
        f"run.max_steps={steps}",
        "--set",
        "output.interval=0",
        *extra,
    ]
    r = mpsph(n, args, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return final_state(out)


@pytest.fixture(scope="module")
def one_simulated_gpu(tmp_path_factory):
    """The final state of four steps of the drop on one simulated GPU."""
    return _run(0, tmp_path_factory.mktemp("one_gpu"), 4, "--backend", "cuda")


@pytest.mark.parametrize("buffers", ["host", "device"])
@pytest.mark.slow
def test_two_simulated_gpu_ranks_are_bitwise_one(tmp_path, buffers, one_simulated_gpu):
    """The halo's blocks staged through the host, or in device buffers that MPI sends itself
    (MPSPH_GPU_MPI=device: a CUDA-aware MPI; under the simulator a device array is a host one)."""
    one = one_simulated_gpu
    two = _run(2, tmp_path / "two", 4, "--backend", "cuda", env=dict(SIM, MPSPH_GPU_MPI=buffers))
    assert one[1:] == two[1:] and first_difference(one[0], two[0]) is None, first_difference(one[0], two[0])


# a script's prelude: `counting(True)` counts the bytes the CUDA backend moves between host and device
COUNTED = """
import json, sys
import numpy as np
from mpsph.gpu import stages as cuda_stages
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation

moved = {"down": 0, "up": 0}
download, to_device, upload = cuda_stages.download, cuda_stages.to_device, cuda_stages.upload
def counted_download(dev, a):
    moved["down"] += a.nbytes
    download(dev, a)
def counted_to_device(a):
    moved["up"] += np.asarray(a).nbytes
    return to_device(a)
def counted_upload(a, dev):
    moved["up"] += a.nbytes
    upload(a, dev)
def counting(on):
    cuda_stages.download, cuda_stages.to_device, cuda_stages.upload = (
        (counted_download, counted_to_device, counted_upload) if on else (download, to_device, upload))
"""

UPDATES = (
    COUNTED
    + """
from mpi4py import MPI
from mpsph.decomposition.halo import Halo

update = Halo.update
def counted_update(self, *args):
    counting(True)
    moved["updates"] = moved.get("updates", 0) + 1
    try:
        update(self, *args)
    finally:
        counting(False)
Halo.update = counted_update
sim = Simulation(load(sys.argv[1], ["geometry.resolution=8", "numerics.backend=cuda"]), comm=MPI.COMM_WORLD)
sim.step()
moved.update(down=0, up=0, updates=0)
rebuilds = sim.rebuilds
sim.step()
assert sim.halo.partners
steps = dict(moved, rebuilt=sim.rebuilds - rebuilds)
moved.update(down=0, up=0)
counting(True)
sim.rebuild()                   # its migrating particles and new ghosts: blocks for the other rank
counting(False)
received = sum(k for r, k in sim.halo.recv_count.items() if r != sim.rank)
ghosts = received * sim.p.columns(sim.p.ghost_fields)[1] * 8
ranks = MPI.COMM_WORLD.allgather(dict(steps, rebuild_down=moved["down"], rebuild_up=moved["up"],
                                      ghosts=ghosts))
if MPI.COMM_WORLD.Get_rank() == 0:       # one line: two ranks' prints may land on one line of the pipe
    print(json.dumps(ranks))
"""
)


@pytest.mark.parametrize("buffers", ["host", "device"])
@pytest.mark.slow
def test_with_a_cuda_aware_mpi_the_field_updates_cross_nothing(buffers):
    """On 2 ranks the ghosts' field updates (Halo.update) move no byte between host and device
    when MPI takes device buffers, and a rebuild only the counts that size its arrays (under
    1 KB); staged through the host, they move the blocks for the other rank, a rebuild at least
    its new ghosts' (the control)."""
    r = mpirun(
        2, ["-c", UPDATES, str(CASES / "droplet2d.toml")], env=dict(SIM, MPSPH_GPU_MPI=buffers), timeout=600
    )
    assert r.returncode == 0, r.stderr[-3000:]
    ranks = json.loads(r.stdout.strip().splitlines()[-1])
    assert all(m["updates"] > 0 and m["rebuilt"] == 0 for m in ranks), ranks
    if buffers == "device":
        assert all(m["down"] == m["up"] == 0 and m["rebuild_down"] < 1024 and m["rebuild_up"] < 1024
                   for m in ranks), ranks
    else:
        assert all(m["down"] > 0 and m["up"] > 0 and m["rebuild_down"] >= m["ghosts"] > 1024
                   and m["rebuild_up"] >= m["ghosts"] for m in ranks), ranks


@pytest.mark.slow
def test_a_rebalance_on_two_simulated_gpu_ranks_is_the_cpus(tmp_path):
    """From a lopsided start (rank 0 holds nearly everything) a rebalance before the first step
    migrates most particles: their rows move on the device (DeviceRows), in blocks between the
    ranks; then two steps.  The CUDA backend's particles are bitwise the CPU backend's."""
    runs = [[str(CASES / "droplet2d.toml"), "2", str(tmp_path / f"{backend}.npz"), "--bad-start",
             "--rebalance-now", "--set", "geometry.resolution=8", "--set", f"numerics.backend={backend}"]
            for backend in ("cpu", "cuda")]
    (tmp_path / "plan.json").write_text(json.dumps(runs))
    r = mpirun(2, [str(ROOT / "tests" / "mpi_driver.py"), "--plan", str(tmp_path / "plan.json")], env=SIM,
               timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    out = {backend: np.load(tmp_path / f"{backend}.npz") for backend in ("cpu", "cuda")}
    assert int(out["cuda"]["rebalances"]) == 1 and float(out["cuda"]["imbalance_start"]) > 0.5
    for name in ("gid", "x", "v", "T", "rho"):
        assert np.array_equal(out["cpu"][name], out["cuda"][name]), name


@pytest.mark.slow
def test_a_restart_moves_a_run_between_backends_bitwise(tmp_path):
    straight = _run(0, tmp_path / "cpu", 4)
    _run(0, tmp_path / "to_cuda", 2)
    on_cuda = _run(0, tmp_path / "to_cuda", 4, "--restart", "latest", "--backend", "cuda")
    _run(0, tmp_path / "to_cpu", 2, "--backend", "cuda")
    on_cpu = _run(0, tmp_path / "to_cpu", 4, "--restart", "latest", "--backend", "cpu")
    for moved in (on_cuda, on_cpu):
        assert moved[1:] == straight[1:] and first_difference(moved[0], straight[0]) is None


@pytest.mark.slow
def test_without_a_device_the_cuda_backend_is_refused(tmp_path):
    from mpsph.gpu import devices
    if devices.cuda_devices()[0]:
        pytest.skip("a CUDA device is visible")
    r = mpsph(0, ["run", str(CASES / "droplet2d.toml"), "--out", str(tmp_path / "o"), "--backend", "cuda"],
              env={"NUMBA_ENABLE_CUDASIM": None})
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "numerics.backend = 'cuda'" in lines[0], r.stderr
    assert "use backend 'cpu'" in lines[0] and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_an_unknown_gpu_mpi_mode_is_refused(tmp_path):
    r = mpsph(0, ["run", str(CASES / "droplet2d.toml"), "--out", str(tmp_path / "o"), "--backend", "cuda"],
              env=dict(SIM, MPSPH_GPU_MPI="gpu"))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and lines == ["mpsph: error: numerics.backend = 'cuda': MPSPH_GPU_MPI = 'gpu': "
                                           "allowed are auto, device, host"], r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_run_too_large_for_its_gpu_says_how_large():
    code = ("from mpsph.setup.case import load\nfrom mpsph.solver.simulation import Simulation\nsim = "
            f"Simulation(load({str(CASES / 'droplet2d.toml')!r}, ['geometry.resolution=8', "
            "'numerics.backend=cuda']))\nsim.backend.memory = 2**16\ntry:\n    sim.rebuild()\nexcept "
            "Exception as e:\n    print(type(e).__name__, e)\nelse:\n    print('fits')\n")
    r = simulated(["-c", code])
    out = r.stdout.strip()
    assert out.startswith("BackendError numerics.backend = 'cuda': the 576 particles of rank "
                          "0"), out + r.stderr[-2000:]
    assert "GiB on GPU 0" in out and "which has 6.1e-05 GiB" in out


SHARED_GPU = """
import json, sys
from mpi4py import MPI
from mpsph.gpu import backend
from mpsph.setup.case import load
from mpsph.solver.simulation import Simulation

seen = []
check = backend.CUDA._check_memory
def recording(self, need):
    seen.append(need)
    check(self, need)
backend.CUDA._check_memory = recording
comm = MPI.COMM_WORLD
sim = Simulation(load(sys.argv[1], ["geometry.resolution=8", "numerics.backend=cuda"]), comm=comm)
sim.backend.memory = 1.2 * comm.allreduce(max(seen), op=MPI.MAX)   # each rank's share would fit alone
try:
    sim.rebuild()
    said = "fits"
except backend.BackendError as exc:
    said = str(exc)
said = comm.gather(said, root=0)
if comm.Get_rank() == 0:        # one line: two ranks' prints may land on one line of the pipe
    print(json.dumps(said))
"""


@pytest.mark.slow
def test_ranks_that_share_a_gpu_must_fit_it_together():
    """Two ranks of one node take the one (simulated) GPU: each one's particles would fit it,
    both together do not, and every rank stops with the error that names both."""
    r = mpirun(2, ["-c", SHARED_GPU, str(CASES / "droplet2d.toml")], env=SIM, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    said = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(said) == 2, said
    for line in said:
        assert line.startswith("numerics.backend = 'cuda': the "), line
        assert "particles of ranks 0, 1 (ghosts included), which share GPU 0 (simulated" in line, line


CROSSINGS = COUNTED + """
from mpsph.core.particles import FIELDS

counting(True)
out = {}
for name, sets in json.loads(sys.argv[1]):
    sim = Simulation(load(name, [*sets, "numerics.backend=cuda"]))
    sim.step()
    moved.update(down=0, up=0)
    sim.rebuild()
    p = sim.p
    out[name] = dict(moved, x=p.x.nbytes, n=int(p.n), fields=sum(getattr(p, f).nbytes for f in FIELDS))
print(json.dumps(out))
"""


@pytest.mark.slow
def test_a_rebuild_moves_no_field_across():
    """On one rank a rebuild decides on the device (the wrap, the owners, the periodic images, the
    order in memory, the fluid's rows) and moves every field's rows there: what crosses is the
    counts that size arrays and the grids' constants, under 1 KB, where the positions alone are
    6.4 KB (a periodic scene: images; the drop: walls, two phases)."""
    scenes = [(str(CASES / "tgv2d.toml"), ["geometry.resolution=12"]),
              (str(CASES / "droplet2d.toml"), ["geometry.resolution=8"])]
    r = simulated(["-c", CROSSINGS, json.dumps(scenes)])
    for name, m in last_json(r).items():
        assert m["down"] < 1024 and m["up"] < 1024 and m["x"] >= 6400, (name, m)


SYNCED = COUNTED + """
from mpsph.core.particles import FIELDS

sim = Simulation(load(sys.argv[1], ["geometry.resolution=8", "numerics.backend=cuda"]))
sim.step()
sim.sync()          # a rebuild's lists and the first step's fields
counting(True)
sim.step()
sim.sync()
plain = moved["down"]
moved["down"] = 0
sim.sync(everything=True)
nl = sim.nl
print(json.dumps(dict(plain=plain, more=moved["down"], near=nl.near.nbytes + nl.n_near.nbytes,
                      fields=sum(getattr(sim.p, f).nbytes for f in FIELDS))))
"""


@pytest.mark.slow
def test_a_sync_leaves_the_lists_only_the_stages_read_on_the_device():
    """A check's sync brings the fields back, not the number density's within-support lists
    (as long as the pair list, and read by the stages alone); a sync of everything brings them."""
    r = simulated(["-c", SYNCED, str(CASES / "droplet2d.toml")])
    m = last_json(r)
    assert 0 < m["plain"] <= m["fields"] + 4096, m          # the fields and the owned-only outputs
    assert m["more"] == m["near"] > 0, m


@pytest.mark.slow
def test_the_gpu_benchmark_counts_the_cpus_pairs_on_the_simulated_gpu():
    """benchmarks/gpu.py, the script a GPU machine runs once: one configuration on each backend
    (under the simulator) counts the same pair interactions, read from the device's lists."""
    out = {}
    for backend in ("cpu", "cuda"):
        r = simulated([str(ROOT / "benchmarks" / "gpu.py"), "--one", "tgv2d", "20", backend, "1"])
        out[backend] = last_json(r)
    assert out["cuda"]["pairs"] == out["cpu"]["pairs"] > 0 and out["cuda"]["particles"] == 400, out
