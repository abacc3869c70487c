"""The job scripts in jobs/: a restart chain carried through several jobs ends bitwise where one
unbroken run does; the local launcher; the SLURM time-limit arithmetic; the campaign's submissions.

The chain is made deterministic by --max-walltime far below a process's start-up time: every job
then stops, with a checkpoint, after exactly one step, so a run of N steps takes N + 1 jobs (the
last finds nothing left to do and completes).  Submission is a shim that logs its arguments and
execs bash on the script, so the whole chain runs synchronously, one job after the other."""
import json
import os
import signal
import stat
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import MPI_ENV

ROOT = Path(__file__).resolve().parents[1]
JOBS = ROOT / "jobs"
MPSPH = ROOT / ".venv" / "bin" / "mpsph"
CASE = "cases/cavity2d.toml"
SMALL = ["--set", "geometry.resolution=20", "--quiet"]


def script(path, text):
    path.write_text("#!/bin/bash\n" + text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return str(path)


def job_env(tmp_path, **extra):
    """The environment of a job: MPI allowed as root, one thread, no SLURM job around it,
    submissions logged to tmp_path/submitted and run at once."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "CHAIN_", "MPSPH"))}
    log = tmp_path / "submitted"
    env.update(MPI_ENV, NUMBA_NUM_THREADS="1", MPSPH=str(MPSPH),
               MPSPH_SUBMIT=script(tmp_path / "submit", f'echo "$*" >> "{log}"\nexec bash "$@"\n'))
    env.update(extra)
    return env


def run(cmd, env, timeout=600):     # a hang guard: a cold numba cache on a busy machine compiles for minutes
    return subprocess.run(cmd, cwd=ROOT, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=timeout)


def submitted(tmp_path):
    log = tmp_path / "submitted"
    return log.read_text().splitlines() if log.exists() else []


def particles(path):
    """Every /particles field of a checkpoint, rows in global-id order."""
    with h5py.File(path, "r") as f:
        g = f["particles"]
        order = np.argsort(g["gid"][()], kind="stable")
        return {name: g[name][()][order] for name in g}


def newest_checkpoint(out):
    return sorted((out / "checkpoints").glob("ckpt_*.h5"))[-1]


@pytest.mark.slow
def test_restart_chain_ends_bitwise_where_one_run_does(tmp_path):
    steps = 3
    sets = SMALL + ["--set", f"run.max_steps={steps}"]
    ref = tmp_path / "ref"
    r = run([str(MPSPH), "run", CASE, "--out", str(ref), *sets], job_env(tmp_path))
    assert r.returncode == 0, r.stderr[-2000:]

    out = tmp_path / "chain"
    args = [CASE, str(out), "--", *sets]
    env = job_env(tmp_path, MPSPH_LAUNCH="mpirun -n 2", MPSPH_WALLTIME="0.001", CHAIN_MAX="10")
    r = run(["bash", "jobs/chain.sh", *args], env)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    subs = submitted(tmp_path)
    assert len(subs) >= 2, r.stdout
    assert all(s == " ".join(["jobs/chain.sh", *args]) for s in subs), subs
    assert "chain done" in r.stdout
    assert not (out / "RESUME").exists()

    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["stopped_by"] is None
    assert s["steps"] == steps and s["ranks"] == 2 and s["restarts"] == len(subs)
    a, b = particles(newest_checkpoint(ref)), particles(newest_checkpoint(out))
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].dtype == b[name].dtype and np.array_equal(a[name], b[name]), \
            f"field {name} differs after the chain"


@pytest.mark.slow
def test_chain_killed_and_submitted_again_ends_bitwise_where_one_run_does(tmp_path):
    """A job killed outright (a node lost, scancel without a grace period) leaves the chain
    stopped at its newest checkpoint; submitting the chain again with the same arguments runs on
    from there, on 2 ranks, to the state of one unbroken run."""
    sets = SMALL + ["--set", "run.max_steps=40", "--set", "checkpoint.every_steps=10"]
    ref = tmp_path / "ref"
    r = run([str(MPSPH), "run", CASE, "--out", str(ref), *sets], job_env(tmp_path))
    assert r.returncode == 0, r.stderr[-2000:]

    out = tmp_path / "chain"
    cmd = ["bash", "jobs/chain.sh", CASE, str(out), "--", *sets]
    env = job_env(tmp_path, MPSPH_LAUNCH="mpirun -n 2", CHAIN_MAX="2")
    job = subprocess.Popen(cmd, cwd=ROOT, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 600
        while not list((out / "checkpoints").glob("ckpt_*.h5")) and job.poll() is None:
            assert time.monotonic() < deadline, "no checkpoint within 10 minutes"
            time.sleep(0.05)
    finally:
        os.killpg(job.pid, signal.SIGKILL)
        job.wait()
    kept = sorted(p.name for p in (out / "checkpoints").glob("ckpt_*.h5"))
    assert kept and kept[-1] != newest_checkpoint(ref).name, "the first job finished before the kill"
    assert not (out / "summary.json").exists()

    r = run(cmd, env)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "--restart latest" in r.stdout and "chain done" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["steps"] == 40 and s["ranks"] == 2 and s["restarts"] == 1
    a, b = particles(newest_checkpoint(ref)), particles(newest_checkpoint(out))
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), f"field {name} differs after the kill and the restart"


@pytest.mark.parametrize("extra,env,code,says", [
    (["--set", "nosuch.key=1"], {}, 2, "mpsph failed (exit 2) in job 1: chain stopped"),
    (["--set", "run.max_steps=5"], {"CHAIN_MAX": "1", "MPSPH_WALLTIME": "0.001"}, 1,
     "not complete after CHAIN_MAX=1 jobs"),
])
@pytest.mark.slow
def test_chain_stops_on_failure_and_at_its_limit(extra, env, code, says, tmp_path):
    out = tmp_path / "chain"
    r = run(["bash", "jobs/chain.sh", CASE, str(out), "--", *SMALL, *extra],
            job_env(tmp_path, MPSPH_LAUNCH="", **env))
    assert r.returncode == code, r.stdout + r.stderr
    assert says in r.stderr
    assert submitted(tmp_path) == []


@pytest.mark.slow
def test_local_runs_two_ranks(tmp_path):
    out = tmp_path / "local"
    env = job_env(tmp_path, OUT=str(out), CORES="4")
    r = run(["bash", "jobs/local.sh", CASE, "2", "--", *SMALL, "--set", "run.max_steps=2"], env)
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["steps"] == 2
    assert s["ranks"] == 2 and s["threads"] == 2    # CORES / RANKS


@pytest.mark.parametrize("name", ["slurm.sh", "chain.sh"])
@pytest.mark.parametrize(
    "env,expect",
    [
        ({"SLURM_JOB_ID": "42"}, " --max-walltime slurm"),
        ({"SLURM_JOB_ID": "42", "MPSPH_WALLTIME": "1:00:00"}, " --max-walltime 1:00:00"),
        ({}, ""),
    ],
)
def test_walltime_and_threads_passed_to_mpsph(name, env, expect, tmp_path):
    """Inside a job mpsph is told to stop before the job's time limit (it asks squeue itself,
    tests/test_faults.py), with cpus-per-task threads."""
    fake = script(tmp_path / "mpsph", 'echo "threads=${NUMBA_NUM_THREADS:-} args: $*"\n')
    env = job_env(tmp_path, SLURM_CPUS_PER_TASK="3", MPSPH=fake, MPSPH_LAUNCH="", **env)
    r = run(["bash", f"jobs/{name}", CASE, str(tmp_path / "out")], env)
    assert r.returncode == 0, r.stderr
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("threads=")]
    assert line == [f"threads=3 args: run {CASE} --out {tmp_path / 'out'}{expect}"], r.stdout


def test_campaign_submits_every_job(tmp_path):
    log = tmp_path / "sbatch.log"
    env = job_env(tmp_path, MPSPH_SUBMIT=script(tmp_path / "sbatch", f'echo "$*" >> "{log}"\necho 7\n'),
                  CAMPAIGN_CPUS="3", CAMPAIGN_LOGS=str(tmp_path / "logs"))
    r = run(["bash", "jobs/campaign.sh", "--slurm", "--", "--ra", "1e3"], env)
    assert r.returncode == 0, r.stderr
    subs = log.read_text().splitlines()
    assert len(subs) == 5
    assert "--wrap=" in subs[0] and subs[0].rstrip().endswith("jobs/verify.py")
    assert subs[1].rstrip().endswith("jobs/validate_cavity2d.py --jobs 3 --ra 1e3")
    assert subs[2].rstrip().endswith("jobs/validate_droplet.py --jobs 3")
    assert subs[3].rstrip().endswith("jobs/validate_benard.py --jobs 3")
    assert subs[4].rstrip().endswith("jobs/validate_cube.py --jobs 1 --threads 3")
    assert all("--cpus-per-task=3" in s and "--export=ALL,NUMBA_NUM_THREADS=3" in s for s in subs)
    assert (tmp_path / "logs").is_dir()
    assert all(f"{d}.md" in r.stdout for d in ("verification", "cavity2d", "droplet", "benard", "cube"))


def test_scripts_parse():
    scripts = sorted(JOBS.glob("*.sh"))
    assert {p.name for p in scripts} >= {"local.sh", "slurm.sh", "chain.sh", "campaign.sh"}
    for p in scripts:
        r = subprocess.run(["bash", "-n", str(p)], capture_output=True, text=True)
        assert r.returncode == 0, f"{p.name}: {r.stderr}"
        assert os.access(p, os.X_OK), f"{p.name} is not executable"


def test_a_campaign_run_that_fails_leaves_no_earlier_summary_in_its_place(tmp_path, monkeypatch):
    """A run forced again that fails (here on a bad key, exit 2) records its failure and takes the
    summary kept from its earlier run away, so that no report reads the earlier run as this one."""
    monkeypatch.syspath_prepend(str(JOBS))
    import campaigns
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "r.json").write_text('{"completed": true}')
    code = campaigns.run_case(tmp_path / "runs", kept, "r", "cavity2d", ["nosuch.key=1"])
    assert code == 2
    assert not (kept / "r.json").exists()
    assert (kept / "r.failed.txt").read_text().startswith("exit 2: mpsph: error")


def test_planform_tells_rolls_along_z_from_rolls_along_x(tmp_path, monkeypatch):
    """The box report's roll axis from a planted mid-height plane: rolls with axes along z (the
    vertical velocity a function of x alone) give strips along z all of its variance, and the same
    rolls turned give it to strips along x."""
    monkeypatch.syspath_prepend(str(JOBS))
    import validate_benard
    monkeypatch.setattr(validate_benard, "KEPT", tmp_path)
    rng = np.random.default_rng(3)
    x, z = rng.uniform(0, 5, 4000), rng.uniform(0, 1, 4000)
    for name, vy, along in (("z", np.sin(np.pi * x), 0), ("x", np.sin(2 * np.pi * z), 1)):
        q = np.column_stack([x, np.full_like(x, 0.5), z, 0 * x, vy, 0 * x, 0 * x])
        np.savez(tmp_path / f"{name}_planes.npz", xz=q)
        shares = validate_benard.planform(name, 20)
        assert shares[along] > 0.99 and shares[1 - along] < 0.05, (name, shares)


def test_a_continued_link_names_its_source_or_refuses_in_one_line(tmp_path, monkeypatch):
    """A chain's link starts from its coarser link's newest checkpoint; without one it stops with a
    line naming the link to run first."""
    monkeypatch.syspath_prepend(str(JOBS))
    import campaigns
    with pytest.raises(SystemExit, match="run `--only coarse` first"):
        campaigns.continued(tmp_path, "fine", "coarse", ["a=1"])
    from mpsph.io.checkpoint import folder
    where = Path(folder(tmp_path / "coarse"))
    where.mkdir(parents=True)
    for step in (100, 2000, 300):
        (where / f"ckpt_{step:010d}.h5").touch()
    assert campaigns.continued(tmp_path, "fine", "coarse", ["a=1"]) == [
        "a=1", f"initial.from_checkpoint={where / 'ckpt_0000002000.h5'}"]
