"""N-rank runs against 1-rank runs (docs/model.md §7): bitwise identical fields by global id, summaries
within 1e-12, collective failure, and the load balance.  Each mpirun has a timeout, so a hang
fails the test instead of stalling CI."""
import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import mpirun, mpsph

from mpsph.decomposition.partition import imbalance, rcb

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "mpi_driver.py"
FIELDS = ("x", "v", "T", "rho")


def driver_args(case, out, sets=(), extra=(), steps=200, every=50):
    """One run of tests/mpi_driver.py: its arguments."""
    args = [str(ROOT / "cases" / f"{case}.toml"), str(steps), str(out), "--every", str(every)]
    for s in sets:
        args += ["--set", s]
    return args + list(extra)


def drive_plan(n, runs, plan):
    """Every run of `runs` (driver arguments) on n ranks, one after the other in one mpirun."""
    plan.write_text(json.dumps(runs))
    r = mpirun(n, [str(DRIVER), "--plan", str(plan)], timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]


def first_difference(a, b, steps, every):
    """(step, field, gid) of the first difference between two driver outputs, or None."""
    tags = [(s, f"s{s}_") for s in range(every, steps, every)] + [(steps, "")]
    for step, tag in tags:
        assert np.array_equal(a[f"{tag}gid"], b[f"{tag}gid"]), f"particle sets differ at step {step}"
        for name in FIELDS:
            fa, fb = a[f"{tag}{name}"], b[f"{tag}{name}"]
            bad = np.flatnonzero(np.any((fa != fb).reshape(len(fa), -1), axis=1))
            if bad.size:
                return step, name, int(a[f"{tag}gid"][bad[0]])
    return None


KDK = ["numerics.integrator=kdk"]
SUMMATION = ["numerics.density=summation"]
# the density that follows the transport shift: its stage reads the neighbours' dshift (their ghosts)
FOLLOWS = ["numerics.density=continuity_shift"]
# case, settings, the rank counts beside one, steps.  Three ranks (an uneven cut, a rank between
# two others) where the stages or the geometry differ most; the steps hold the set-up's build and
# two or more rebuilds (migrations) on one rank: 200 steps of the slower 2D scenes, 120 of the
# oscillating drop (4 builds), 80 of the Taylor-Green vortex (17), 100 of the 3D cavity (5); the
# Benard layers stay at rest that long (no rebuild), so 50 steps test what they test, the halo of
# the start.
SCENES = [
    ("cavity2d", ["geometry.resolution=20"], (2,), 200),
    ("cavity3d", ["geometry.resolution=10"], (2, 3), 100),
    ("tgv2d", ["geometry.resolution=24"], (2, 3), 80),
    ("laplace2d", ["geometry.resolution=20"] + FOLLOWS, (2,), 200),
    ("droplet2d", ["geometry.resolution=16"], (2, 3), 200),
    # the random temperature perturbation, a function of the global id
    ("benard2d_periodic", ["geometry.resolution=16", "initial.T_mode=random"], (2, 3), 50),
    ("benard3d", ["geometry.resolution=8", "geometry.size=[1.0,1.0,1.0]"], (2,), 50),
    # three passes of the curvature average, each reading the ghosts' last one
    (
        "oscillation2d",
        ["geometry.resolution=20", "geometry.size=[2.0,2.0]", "geometry.drop.center=[1.0,1.0]"],
        (2, 3),
        120,
    ),
    # the one-evaluation integrator: rates carried from step to step, through migrations; with
    # the continuity equation its density pass uses the ghosts' volumes of the last evaluation
    ("cavity2d", ["geometry.resolution=20"] + KDK, (2,), 200),
    ("cavity2d", ["geometry.resolution=20"] + KDK + FOLLOWS, (2,), 200),
    ("droplet2d", ["geometry.resolution=16"] + KDK + SUMMATION, (2,), 200),
]
IDS = [
    c + ("-kdk" if KDK[0] in sets else "") + ("-summation" if SUMMATION[0] in sets else "")
    + ("-shift-density" if FOLLOWS[0] in sets else "") for c, sets, _, _ in SCENES
]


# the load balance: all the work starts on rank 0, a rebalance every 20 steps
LOPSIDED = ["geometry.resolution=20", "parallel.rebalance_every=20"]


@pytest.mark.long
@pytest.mark.slow
def test_two_and_three_ranks_bitwise_equal_to_one(tmp_path):
    """Every scene's fields on 2 and 3 ranks are bitwise its fields on one, at every quarter of its
    steps, and a run started lopsided (all the work on rank 0) rebalances to within 10% of even
    with its fields still bitwise one rank's.  Each rank count's runs go in one mpirun."""
    runs = {1: [], 2: [], 3: []}
    for k, (case, sets, ranks, steps) in enumerate(SCENES):
        for n in (1, *ranks):
            runs[n].append(driver_args(case, tmp_path / f"{k}_r{n}.npz", sets, steps=steps, every=steps // 4))
    runs[1].append(driver_args("cavity2d", tmp_path / "lopsided_r1.npz", LOPSIDED))
    for n in (2, 3):
        runs[n].append(driver_args("cavity2d", tmp_path / f"lopsided_r{n}.npz", LOPSIDED, ["--bad-start"]))
    for n, plan in runs.items():
        drive_plan(n, plan, tmp_path / f"plan{n}.json")

    failures = []
    for k, ((case, sets, ranks, steps), name) in enumerate(zip(SCENES, IDS)):
        one = np.load(tmp_path / f"{k}_r1.npz")
        if int(one["rebuilds"]) < (3 if steps > 50 else 1):   # the set-up's build, then the migrations
            failures.append(f"{name}: {int(one['rebuilds'])} builds in {steps} steps")
        for n in ranks:
            other = np.load(tmp_path / f"{k}_r{n}.npz")
            diff = first_difference(one, other, steps, steps // 4)
            if diff is not None:
                failures.append(f"{name}, {n} ranks: first difference at step {diff[0]}, field {diff[1]}, "
                                f"gid {diff[2]}")
            elif float(one["t"]) != float(other["t"]):
                failures.append(f"{name}, {n} ranks: t {float(other['t'])!r} against {float(one['t'])!r}")
    one = np.load(tmp_path / "lopsided_r1.npz")
    for n in (2, 3):
        bad = np.load(tmp_path / f"lopsided_r{n}.npz")
        if not (float(bad["imbalance_start"]) >= n - 1 - 1e-9):      # rank 0 held everything
            failures.append(f"lopsided, {n} ranks: started at imbalance {float(bad['imbalance_start']):.3f}")
        if int(bad["rebalances"]) < 1 or float(bad["imbalance_end"]) >= 0.10:
            failures.append(f"lopsided, {n} ranks: {int(bad['rebalances'])} rebalances, ended at imbalance "
                            f"{float(bad['imbalance_end']):.3f}")
        diff = first_difference(one, bad, 200, 50)
        if diff is not None:
            failures.append(f"lopsided, {n} ranks: first difference at step {diff[0]}, field {diff[1]}, "
                            f"gid {diff[2]}")
    assert not failures, "\n".join(failures)


@pytest.mark.slow
def test_summaries_are_the_same_to_the_bit(tmp_path):
    """Every figure of a 2-rank summary is the 1-rank one: fields are, and sums over ranks are
    exact (the steady-state stop acts on them)."""
    out = {}
    for n in (1, 2):
        d = tmp_path / f"s{n}"
        r = mpirun(
            n,
            [
                "-m",
                "mpsph.app.cli",
                "run",
                str(ROOT / "cases" / "cavity2d.toml"),
                "--quiet",
                "--out",
                str(d),
                "--set",
                "geometry.resolution=20",
                "--set",
                "run.max_steps=100",
                "--set",
                "run.check_every=25",
            ],
        )
        assert r.returncode == 0, r.stderr[-2000:]
        out[n] = json.loads((d / "summary.json").read_text())
    assert out[2]["ranks"] == 2 and out[1]["ranks"] == 1
    for key in ("particles", "fluid_particles", "steps", "t_end", "nu_hot", "nu_cold", "nu_mean", "u_max",
                "u_max_y", "v_max", "v_max_x", "kinetic_energy", "max_speed"):
        assert out[1][key] == out[2][key], key
    assert out[1]["monitor_history"] == out[2]["monitor_history"]


@pytest.mark.slow
def test_failure_on_one_rank_ends_all_ranks(tmp_path):
    """Rank 1 raises at step 5 while rank 0 carries on into the next collective: the job must end
    within 10 s of the failure, print the message once with the rank, and exit non-zero."""
    r = mpirun(2, [str(DRIVER), str(ROOT / "cases" / "tgv2d.toml"), "1000", str(tmp_path / "f.npz"),
                   "--set", "geometry.resolution=24", "--fail-rank", "1", "--fail-step", "5"], timeout=120)
    ended = time.time()
    assert r.returncode != 0
    msgs = [ln for ln in r.stderr.splitlines() if "injected failure" in ln]
    assert len(msgs) == 1, r.stderr
    assert "rank 1 of 2" in msgs[0]
    failed_at = float(msgs[0].rsplit("unix time ", 1)[1].split()[0])
    assert ended - failed_at < 10.0, f"{ended - failed_at:.1f} s from the failure to the end of the job"
    assert not (tmp_path / "f.npz").exists()


@pytest.mark.slow
def test_ranks_do_not_oversubscribe_threads(tmp_path):
    """Without NUMBA_NUM_THREADS, two ranks on this node take cores // 2 threads each."""
    d = tmp_path / "t"
    r = mpsph(
        2,
        [
            "run",
            str(ROOT / "cases" / "tgv2d.toml"),
            "--quiet",
            "--out",
            str(d),
            "--set",
            "run.max_steps=2",
            "--set",
            "geometry.resolution=24",
        ],
        env={"NUMBA_NUM_THREADS": None, "OMPI_MCA_hwloc_base_binding_policy": "none"},
    )  # --bind-to none
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads((d / "summary.json").read_text())
    assert s["threads"] == max(1, len(os.sched_getaffinity(0)) // 2)


def test_rcb_balances_crowded_weights():
    # partition cells are about a particle spacing: a crowded drop covers hundreds of them
    w = np.zeros((200, 100, 1))
    w[:40, 25:75, 0] = 1.0            # a blob crowding one side
    w[40:, :, 0] = 0.01
    for n in (2, 3, 4, 5, 7):
        boxes = rcb(w, n)
        work = [w[b[0, 0]:b[1, 0], b[0, 1]:b[1, 1], b[0, 2]:b[1, 2]].sum() for b in boxes]
        assert sum(work) == pytest.approx(w.sum())
        assert imbalance(work) < 0.10, (n, work)
        # the boxes tile the grid exactly once
        cover = np.zeros(w.shape, dtype=int)
        for b in boxes:
            cover[b[0, 0]:b[1, 0], b[0, 1]:b[1, 1], b[0, 2]:b[1, 2]] += 1
        assert np.all(cover == 1)
