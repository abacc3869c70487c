import os
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

# pytest-xdist's workers (`make test` runs two): one numba thread each, so that they share the
# cores instead of oversubscribing them; numba reads this when it is first imported
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

# `--quick-promise` (make test, make test-quick): the time of the tests not marked slow, kept
from quick_promise import pytest_addoption, pytest_configure  # noqa: E402, F401

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def pytest_collection_modifyitems(items):
    # the long tests first (a stable sort keeps each module's order); pytest-xdist's work stealing
    # then evens out the short ones, instead of one worker running a long one alone at the end
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(scope="session")
def case_path():
    return lambda name: str(CASES / f"{name}.toml")


def run_cli(args, cwd=None, timeout=600):
    """Run `python -m mpsph.app.cli ARGS` in a subprocess; returns CompletedProcess."""
    import subprocess
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", "2")
    return subprocess.run([sys.executable, "-m", "mpsph.app.cli", *args], cwd=cwd or ROOT, env=env,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)


# A rank waiting on a message yields its core: the suite runs its ranks beside the other worker's
# tests on two cores, where Open MPI's busy polling (its default unless it sees more ranks than
# slots) took the core from the rank being waited for and doubled test_parallel's time.
MPI_ENV = dict(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_btl_vader_single_copy_mechanism="none",
               OMPI_MCA_mpi_yield_when_idle="1", NUMBA_NUM_THREADS="1")


def mpi_command(n, args):
    """The command line running `python ARGS` on n ranks (n = 0: one process without mpirun)."""
    py = [sys.executable, *args]
    return py if n == 0 else ["mpirun", "--oversubscribe", "-n", str(n), *py]


def start(n, args, env=None):
    """`python ARGS` on n ranks started in a session of its own (so that all of it can be killed);
    `env` is added to the environment, a value None taking its key out."""
    import subprocess
    full = {k: v for k, v in {**os.environ, **MPI_ENV, **(env or {})}.items() if v is not None}
    # stdin from /dev/null: mpirun forwards its stdin to rank 0 and would otherwise read the test's
    return subprocess.Popen(mpi_command(n, args), env=full, cwd=ROOT, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def finish(proc, timeout):
    """Wait for a started run; returns CompletedProcess.  One that outlives `timeout` is asked
    for every rank's Python stack (SIGUSR2, which mpirun forwards), killed with all its ranks,
    and the test fails showing where each rank was waiting."""
    import signal
    import subprocess
    import time
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGUSR2)
        time.sleep(3)
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"{' '.join(proc.args)}\ntimed out after {timeout} s; stdout:\n{out[-3000:]}\n"
                    f"stderr, with each rank's stack:\n{err[-20000:]}", pytrace=False)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def mpirun(n, args, timeout=300, env=None):
    """Run `python ARGS` on n ranks (0: without mpirun); returns CompletedProcess."""
    return finish(start(n, args, env), timeout)


def mpsph(n, args, timeout=300, env=None):
    """`mpsph ARGS` on n ranks (0: one process without mpirun)."""
    return mpirun(n, ["-m", "mpsph.app.cli", *args], timeout=timeout, env=env)


def final_state(out):
    """Every particle field of the newest checkpoint in out, rows in global-id order (plain h5py)."""
    paths = sorted((out / "checkpoints").glob("ckpt_*.h5"))
    with h5py.File(paths[-1], "r") as f:
        g = f["particles"]
        order = np.argsort(g["gid"][:])
        return {k: g[k][:][order] for k in g}, float(f.attrs["time"]), int(f.attrs["step"])


def first_difference(a, b):
    """(field, global id) of the first difference between two final_state dicts; None if none."""
    for name in a:
        bad = np.flatnonzero(np.any((a[name] != b[name]).reshape(len(a[name]), -1), axis=1))
        if bad.size:
            return name, int(a["gid"][bad[0]])
    return None
