"""Faults: a run killed while writing a checkpoint, damaged checkpoints, output folders that
cannot be written, and the clean early stops (signals, STOP file, --max-walltime), each followed
by a restart that finishes the run bitwise as if it had never stopped."""
import json
import os
import shutil
import signal
import time

import conftest
import h5py
import numpy as np
import pytest
from conftest import finish, mpsph

from mpsph.io import checkpoint

SETS = ["--set", "geometry.resolution=20", "--set", "output.interval=0.05", "--quiet"]
# the stopped runs are stopped once their second field file is written (t = 0.1, about step 20 at
# dt 0.005): a run of LONG steps leaves the signal hundreds of steps to land in, and the STOP file
# a few of rank 0's polls (mpsph.run.stopping.STOP_FILE_POLL_S, 1 s; 500 steps took 0.9 s)
LONG = 2000


def args(case_path, out, steps, *extra):
    return ["run", case_path("cavity2d"), "--out", str(out), "--set", f"run.max_steps={steps}", *SETS, *extra]


def particles(path):
    with h5py.File(path, "r") as f:
        g = f["particles"]
        order = np.argsort(g["gid"][:])
        return {k: g[k][:][order] for k in g}


def same_state(a, b):
    return all(np.array_equal(a[k], b[k]) for k in a)


def start(n, argv, env=None):
    return conftest.start(n, ["-m", "mpsph.app.cli", *argv], env)


def wait_for(cond, proc, timeout=300):
    """Wait until cond() holds; a run that never gets there is killed with all its ranks (the
    limit allows for a cold numba cache on a loaded machine: 60 s was once too little)."""
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            os.killpg(proc.pid, signal.SIGKILL)
            raise TimeoutError("condition not met")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, case_path):
    """The unbroken run: 150 steps, checkpoints at 50 and 100 and the end."""
    out = tmp_path_factory.mktemp("ref")
    r = mpsph(0, args(case_path, out, 150, "--set", "checkpoint.every_steps=50"))
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory, case_path):
    """An unbroken run long enough (some seconds) to be stopped from outside."""
    out = tmp_path_factory.mktemp("long")
    r = mpsph(0, args(case_path, out, LONG))
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow
def test_kill_9_while_writing_a_checkpoint(tmp_path, case_path, reference):
    out = tmp_path / "o"
    proc = start(0, args(case_path, out, 150, "--set", "checkpoint.every_steps=50"),
                 env={"MPSPH_CHECKPOINT_PAUSE": "0.2"})     # 0.2 s between datasets
    ck = out / "checkpoints"
    try:
        wait_for(lambda: (ck / "ckpt_0000000100.h5.tmp").exists(), proc)
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert [p.name for p in sorted(ck.iterdir())] == ["ckpt_0000000050.h5", "ckpt_0000000100.h5.tmp"]
    assert checkpoint.listing(str(out)) == [str(ck / "ckpt_0000000050.h5")]
    r = mpsph(0, args(case_path, out, 150, "--restart", "latest", "--set", "checkpoint.every_steps=50"))
    assert r.returncode == 0, r.stderr
    assert "restart from" in r.stderr and "ckpt_0000000050.h5" in r.stderr
    assert not (ck / "ckpt_0000000100.h5.tmp").exists(), "the half-written file is cleaned up"
    assert same_state(
        particles(ck / "ckpt_0000000150.h5"), particles(reference / "checkpoints" / "ckpt_0000000150.h5")
    )


def damaged_copy(reference, tmp_path, how):
    """An output folder with the checkpoints at 50 and 100 of the reference, the newest damaged."""
    out = tmp_path / "o"
    (out / "checkpoints").mkdir(parents=True)
    for step in (50, 100):
        shutil.copy(reference / "checkpoints" / f"ckpt_{step:010d}.h5", out / "checkpoints")
    bad = out / "checkpoints" / "ckpt_0000000100.h5"
    if how == "truncated":
        size = bad.stat().st_size
        with open(bad, "r+b") as fh:
            fh.truncate(size // 2)
    else:  # one bit of the temperature data
        with h5py.File(bad, "r") as f:
            d = f["particles/T"]
            at = d.id.get_offset() + d.id.get_storage_size() // 2
        with open(bad, "r+b") as fh:
            fh.seek(at)
            b = fh.read(1)
            fh.seek(at)
            fh.write(bytes([b[0] ^ 0x10]))
    return out, bad


@pytest.mark.slow
@pytest.mark.parametrize("how,expect", [("truncated", "not a readable HDF5 file"),
                                        ("bitflip", "dataset /particles/T: checksum mismatch")])
def test_damaged_checkpoint(tmp_path, case_path, reference, how, expect):
    out, bad = damaged_copy(reference, tmp_path, how)
    # named explicitly: a clear error naming file and dataset, exit 2
    r = mpsph(0, args(case_path, out, 150, "--restart", str(bad)))
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("mpsph: error: checkpoint ") and str(bad) in line and expect in line, line
    # latest: the damaged one is passed over with a warning, the one before is used, on 2 ranks too
    r = mpsph(2, args(case_path, out, 150, "--restart", "latest"))
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stderr and expect in r.stderr and "trying the one before" in r.stderr
    assert "restart from" in r.stderr and "ckpt_0000000050.h5: step 50" in r.stderr
    final = "checkpoints/ckpt_0000000150.h5"
    assert same_state(particles(out / final), particles(reference / final))


@pytest.mark.slow
def test_read_only_output_folder(tmp_path, case_path):
    if os.geteuid() == 0:      # root writes through permission bits; sysfs refuses everyone
        target = "/sys/mpsph-test-out"
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        target = str(ro / "out")
    r = mpsph(2, args(case_path, target, 10))
    assert r.returncode != 0 and "not writable" in r.stderr, r.stderr
    assert r.stderr.count("mpsph: error:") == 1 and "step" not in r.stderr


@pytest.mark.slow
def test_missing_parents_of_the_output_folder_are_created(tmp_path, case_path):
    target = tmp_path / "no" / "such" / "out"
    r = mpsph(2, args(case_path, target, 10))
    assert r.returncode == 0, r.stderr
    assert (target / "summary.json").is_file() and (target / "case.resolved.toml").is_file()


@pytest.mark.slow
def test_an_output_folder_that_cannot_be_made_leaves_nothing(tmp_path, case_path):
    (tmp_path / "afile").write_text("")          # a parent that is a file, not a folder
    r = mpsph(0, args(case_path, tmp_path / "afile" / "deeper" / "out", 10))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "cannot be created" in lines[0], r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["afile"] and (tmp_path / "afile").read_text() == ""


@pytest.mark.slow
@pytest.mark.parametrize("how,ranks", [("SIGTERM", 0), ("SIGUSR1", 2), ("STOP file", 0), ("max-walltime", 2)])
def test_clean_early_stop_prints_the_resume_line(tmp_path, case_path, long_reference, how, ranks):
    out = tmp_path / "o"
    extra = ["--max-walltime", "6"] if how == "max-walltime" else []
    argv = args(case_path, out, LONG if how != "max-walltime" else 100000, *extra)
    proc = start(ranks, argv)
    if how != "max-walltime":
        wait_for(lambda: (out / "fields" / "fields_000002.h5").exists(), proc)
        if how == "STOP file":
            (out / "STOP").write_text("")
        else:   # to mpirun, which forwards it, or to the single process
            os.kill(proc.pid, getattr(signal, how))
    r = finish(proc, 120)
    stdout, stderr = r.stdout, r.stderr
    assert r.returncode == 0, stderr
    assert f"stopped by {how} at step" in stdout
    resume = [ln for ln in stdout.splitlines() if ln.startswith("resume with: ")][0][len("resume with: "):]
    assert resume.endswith(f"--out {out} --restart latest")
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["stopped_by"] == how
    assert (out / "RESUME").read_text().strip() == resume
    if how == "max-walltime":
        # within the limit, or, when the first step alone outlasts it (a cold cache compiling), after it
        assert s["wall_time_s"] < 6.0 or s["steps"] == 1, s
        return
    # the same command line, with --restart latest, finishes the run as if never stopped
    r = mpsph(ranks, resume.split()[1:])
    assert r.returncode == 0, r.stderr
    assert not (out / "RESUME").exists() and not (out / "STOP").exists()
    final = f"checkpoints/ckpt_{LONG:010d}.h5"
    assert same_state(particles(out / final), particles(long_reference / final))


@pytest.mark.slow
def test_sigusr2_prints_every_ranks_stack_and_the_run_goes_on(tmp_path, case_path, long_reference):
    """What a user (or tests/conftest.finish) does to a job that seems stuck: SIGUSR2 to mpirun."""
    out = tmp_path / "o"
    proc = start(2, args(case_path, out, LONG))
    wait_for(lambda: (out / "fields" / "fields_000002.h5").exists(), proc)
    os.kill(proc.pid, signal.SIGUSR2)
    r = finish(proc, 120)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("Current thread") == 2, r.stderr
    assert 'mpsph/run/runner.py", line' in r.stderr
    final = f"checkpoints/ckpt_{LONG:010d}.h5"
    assert same_state(particles(out / final), particles(long_reference / final))


@pytest.mark.parametrize("left,expect", [("1-00:02:10", 86530.0), ("7:05", 425.0), ("UNLIMITED", None)])
def test_slurm_time_left(tmp_path, monkeypatch, left, expect):
    from mpsph.run.stopping import slurm_time_left
    (tmp_path / "squeue").write_text(f'#!/bin/sh\necho "{left}"\n')
    (tmp_path / "squeue").chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    monkeypatch.setenv("SLURM_JOB_ID", "42")
    assert slurm_time_left() == expect
    monkeypatch.delenv("SLURM_JOB_ID")
    with pytest.raises(ValueError, match="not inside a SLURM job"):
        slurm_time_left()


@pytest.mark.slow
def test_max_walltime_slurm_stops_before_the_jobs_limit(tmp_path, case_path):
    """squeue says 65 s are left: 60 s go to the teardown, so the run stops within 5 s, or after
    its first step when that alone takes longer (it compiles the kernels when numba's cache does
    not hold them yet)."""
    (tmp_path / "squeue").write_text('#!/bin/sh\necho "1:05"\n')
    (tmp_path / "squeue").chmod(0o755)
    out = tmp_path / "o"
    env = {"PATH": f"{tmp_path}:{os.environ['PATH']}", "SLURM_JOB_ID": "42"}
    r = mpsph(0, args(case_path, out, 100000, "--max-walltime", "slurm"), env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["stopped_by"] == "max-walltime" and (s["wall_time_s"] < 5.0 or s["steps"] == 1), s
    r = mpsph(0, args(case_path, tmp_path / "p", 10, "--max-walltime", "slurm"), env={"SLURM_JOB_ID": ""})
    assert r.returncode == 2 and "--max-walltime: not inside a SLURM job" in r.stderr
