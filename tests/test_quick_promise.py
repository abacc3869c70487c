"""The check that keeps `make test-quick` quick (tests/quick_promise.py) fails a run when a test
not marked slow takes longer than its limit, naming it, or when all of them take longer than
their budget; a slow test's time does not count, nor numba's compiling."""
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

SOURCE = '''
import time
import numba
import pytest

def test_quick():
    pass

@pytest.mark.slow
def test_marked():
    time.sleep(0.6)

def test_compiles():
    numba.njit(lambda x: x + 1)(1)

def test_unmarked():
    time.sleep(SLEEP)
'''


def promise(tmp_path, sleep, *options):
    (tmp_path / "test_sample.py").write_text(SOURCE.replace("SLEEP", str(sleep)))
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    slow: slow\n")
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "quick_promise", "--quick-promise",
                           "-p", "no:cacheprovider", *options, str(tmp_path)],
                          cwd=tmp_path, env={"PYTHONPATH": str(TESTS), "PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_an_unmarked_test_over_the_limit_fails_the_run(tmp_path):
    r = promise(tmp_path, 0.6, "--quick-limit", "0.4")
    assert r.returncode == 1, r.stdout
    assert "test_sample.py::test_unmarked: over 0.4 s, mark it slow" in r.stdout
    assert "test_marked" not in r.stdout.split("make test-quick:")[1]


@pytest.mark.slow
def test_the_tests_within_their_limits_and_budget_pass(tmp_path):
    """test_compiles takes numba's first compilation of the process (a second or so), all of it
    compiling."""
    r = promise(tmp_path, 0.0, "--quick-limit", "0.1", "--durations=0", "-vv")
    assert r.returncode == 0, r.stdout
    assert "3 tests not marked slow" in r.stdout
    took = [float(line.split()[0].rstrip("s")) for line in r.stdout.splitlines()
            if line.endswith("test_sample.py::test_compiles") and " call " in line]
    assert took and took[0] > 0.1, r.stdout


@pytest.mark.slow
def test_all_of_them_over_the_budget_fail_the_run(tmp_path):
    r = promise(tmp_path, 0.3, "--quick-limit", "0.4", "--quick-budget", "0.2")
    assert r.returncode == 1 and "over 0.2 s: mark the slowest slow" in r.stdout, r.stdout


SHARED = '''
import time
import pytest

@pytest.fixture(scope="module")
def costly():
    time.sleep(0.6)

@pytest.mark.slow
def test_slow_first(costly):
    pass

def test_quick_after(costly):
    pass

def test_quick_again(costly):
    pass
'''


@pytest.mark.slow
def test_a_fixture_a_slow_test_set_up_is_charged_once_to_the_quick_test_taking_it(tmp_path):
    """As make test-quick runs it: the quick test is the first to take the fixture there."""
    (tmp_path / "test_sample.py").write_text(SHARED)
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    slow: slow\n")
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "quick_promise", "--quick-promise",
                        "-p", "no:cacheprovider", "--quick-limit", "0.4", str(tmp_path)],
                       cwd=tmp_path, env={"PYTHONPATH": str(TESTS), "PATH": "/usr/bin:/bin"},
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stdout
    tail = r.stdout.split("make test-quick:")[1]
    assert "test_sample.py::test_quick_after: over 0.4 s, mark it slow" in tail
    assert "test_quick_again" not in tail and "test_slow_first" not in tail

