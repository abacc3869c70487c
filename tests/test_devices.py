"""`mpsph info`'s GPU lines (mpsph.gpu.devices): the devices numba-cuda sees (none here without a
driver; the one simulated device under NUMBA_ENABLE_CUDASIM=1, with its compute capability),
which GPU each rank of a node takes, and whether Open MPI is CUDA-aware, read back against
ompi_info itself."""
import os
import re
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT

from mpsph.gpu import devices


def _info(**env):
    r = subprocess.run([sys.executable, "-m", "mpsph.app.cli", "info"], cwd=ROOT, env=dict(os.environ, **env),
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_each_rank_takes_its_local_rank_mod_the_devices():
    assert [devices.device_of(r, 3) for r in range(7)] == [0, 1, 2, 0, 1, 2, 0]
    assert [devices.device_of(r, 1) for r in range(3)] == [0, 0, 0]


@pytest.mark.slow
def test_info_lists_the_simulated_device_and_the_ranks_it_serves():
    out = _info(NUMBA_ENABLE_CUDASIM="1")
    assert (
        "CUDA devices: 1\n  GPU 0: simulated (NUMBA_ENABLE_CUDASIM), compute capability 5.2, memory unbounded"
        in out
    )
    assert "rank 0 -> GPU 0" in out


@pytest.mark.slow
def test_info_says_why_there_is_no_device_or_lists_them():
    out = _info()
    assert re.search(r"^CUDA devices: none \(.+\)$", out, re.M) or re.search(
        r"^  GPU 0: .+, compute capability \d+\.\d+, [\d.]+ GiB$", out, re.M
    ), out


@pytest.mark.skipif(shutil.which("ompi_info") is None, reason="no ompi_info")
@pytest.mark.slow
def test_info_reads_cuda_awareness_as_ompi_info_says():
    """A library built without CUDA takes no device buffers (one built with it may have it
    switched off at run time, which MPIX_Query_cuda_support tells)."""
    dump = subprocess.run(["ompi_info", "--parsable", "--all"], capture_output=True, text=True).stdout
    built = re.search(r"built_with_cuda_support:value:(\w+)", dump).group(1)
    out = _info(NUMBA_ENABLE_CUDASIM="1")
    if built != "true":
        assert "CUDA-aware MPI: no" in out
        assert (
            "the halo's blocks for other ranks: staged through the host (the MPI library is not CUDA-aware"
            in out
        )
    else:
        assert re.search(r"^CUDA-aware MPI: (yes|no)$", out, re.M), out


@pytest.mark.slow
def test_info_says_where_the_halo_blocks_wait_for_mpi_when_told():
    out = _info(NUMBA_ENABLE_CUDASIM="1", MPSPH_GPU_MPI="device")
    assert (
        "the halo's blocks for other ranks: sent and received in device buffers (MPSPH_GPU_MPI=device)" in out
    )
    assert "the halo's blocks for other ranks: staged through the host (MPSPH_GPU_MPI=host)" in _info(
        NUMBA_ENABLE_CUDASIM="1", MPSPH_GPU_MPI="host")
