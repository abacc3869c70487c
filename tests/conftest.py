import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


@pytest.fixture
def case_path():
    return lambda name: str(CASES / f"{name}.toml")


def run_cli(args, cwd=None, timeout=600):
    """Run `python -m mpsph.cli ARGS` in a subprocess; returns CompletedProcess."""
    import subprocess
    env = dict(os.environ)
    env.setdefault("NUMBA_NUM_THREADS", "2")
    return subprocess.run([sys.executable, "-m", "mpsph.cli", *args], cwd=cwd or ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)
