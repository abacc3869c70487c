import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


@pytest.fixture(scope="session")
def case_path():
    return lambda name: str(CASES / f"{name}.toml")


def run_cli(args, cwd=None, timeout=600):
    """Run `python -m mpsph.cli ARGS` in a subprocess; returns CompletedProcess."""
    import subprocess
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", "2")
    return subprocess.run([sys.executable, "-m", "mpsph.cli", *args], cwd=cwd or ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


MPI_ENV = dict(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none",
               NUMBA_NUM_THREADS="1")


def mpi_command(n, args):
    """The command line running `python ARGS` on n ranks (n = 0: one process without mpirun)."""
    py = [sys.executable, *args]
    return py if n == 0 else ["mpirun", "--oversubscribe", "-n", str(n), *py]


def mpirun(n, args, timeout=300, env=None):
    """Run `python ARGS` on n ranks (0: without mpirun); returns CompletedProcess."""
    import subprocess
    full = dict(os.environ, **MPI_ENV, **(env or {}))
    return subprocess.run(mpi_command(n, args), env=full, capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def mpsph(n, args, timeout=300, env=None):
    """`mpsph ARGS` on n ranks (0: one process without mpirun)."""
    return mpirun(n, ["-m", "mpsph.cli", *args], timeout=timeout, env=env)
