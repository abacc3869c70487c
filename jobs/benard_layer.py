"""The large 3D run: cases/benard3d_layer.toml at resolution 25 (1.32 M particles,
1.0 M of them fluid) on 2 ranks for a bounded number of steps, with field output and a
checkpoint in the middle; then the second half again, restarted from that checkpoint, whose
final state must equal the straight run's to the bit.

    .venv/bin/python jobs/benard_layer.py                 # about 15 minutes on 2 cores
    .venv/bin/python jobs/benard_layer.py --steps 4 --resolution 8   # a quick try of the job itself

Measured: wall seconds per step and per particle-step (the summary's timings, set-up aside),
each rank's peak resident memory (/usr/bin/time) per particle beside `mpsph check`'s estimate,
the share of the wall time spent writing fields and checkpoints, and the restart's bitwise
agreement, field by field of the final checkpoints (sorted by global id, read with h5py).
Kept in docs/validation/data/benard/layer.json; jobs/validate_benard.py's report reads it.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "runs" / "validation" / "benard"
KEPT = ROOT / "docs" / "validation" / "data" / "benard" / "layer.json"
CASE = ROOT / "cases" / "benard3d_layer.toml"
MPSPH = ROOT / ".venv" / "bin" / "mpsph"
RANKS = 2


def launch(out, sets, log, restart=None):
    """`mpsph run` on RANKS ranks, one thread each, each rank's peak memory recorded."""
    cmd = ["mpirun", "--oversubscribe", "-n", str(RANKS), "/usr/bin/time", "-f", "maxrss_kb %M",
           str(MPSPH), "run", str(CASE), "--threads", "1", "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    if restart:
        cmd += ["--restart", str(restart)]
    env = dict(
        os.environ, NUMBA_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1"
    )
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=env, stdin=subprocess.DEVNULL)
    text = Path(log).read_text(errors="replace")
    if r.returncode != 0:
        sys.exit(f"benard_layer: {' '.join(cmd)} failed (exit {r.returncode}); see {log}")
    rss = [int(m) * 1024 for m in re.findall(r"maxrss_kb (\d+)", text)]
    return json.loads((out / "summary.json").read_text()), rss


def final_state(out):
    """The last checkpoint's particle fields, each sorted by global id."""
    path = sorted((out / "checkpoints").glob("ckpt_*.h5"))[-1]
    with h5py.File(path, "r") as f:
        g = f["particles"]
        order = np.argsort(g["gid"][...], kind="stable")
        return path.name, {k: g[k][...][order] for k in g.keys()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=40, help="steps of the straight run (even; default 40)")
    ap.add_argument(
        "--resolution", type=int, default=25, help="particles per unit height (default 25: 1.32 M)"
    )
    a = ap.parse_args()
    if a.steps < 2 or a.steps % 2:
        sys.exit(f"benard_layer: --steps must be even and at least 2, not {a.steps}")
    half = a.steps // 2
    check = subprocess.run([str(MPSPH), "check", str(CASE), "--set", f"geometry.resolution={a.resolution}",
                            "--ranks", str(RANKS)], capture_output=True, text=True, check=True).stdout
    size, unit = re.search(r"memory about ([\d.,]+) (MB|GB|TB) per rank", check).groups()
    estimate = float(size.replace(",", "")) * 1024.0 ** {"MB": 2, "GB": 3, "TB": 4}[unit]
    dt = float(re.search(r"at dt = ([\d.e-]+)", check).group(1))
    sets = [
        f"geometry.resolution={a.resolution}",
        f"run.max_steps={a.steps}",
        f"checkpoint.every_steps={half}",
        f"output.interval={round(a.steps * dt / 4, 6)}",
        f"run.check_every={half}",
        "run.log_every=5",
    ]
    RUNS.mkdir(parents=True, exist_ok=True)
    straight, restarted = RUNS / "layer", RUNS / "layer_restarted"
    for d in (straight, restarted):
        shutil.rmtree(d, ignore_errors=True)
    s, rss = launch(straight, sets, str(straight) + ".log")
    middle = straight / "checkpoints" / f"ckpt_{half:010d}.h5"
    r, rss_r = launch(restarted, sets, str(restarted) + ".log", restart=middle)
    (name_a, a_fields), (name_b, b_fields) = final_state(straight), final_state(restarted)
    differ = sorted(
        k for k in a_fields if k not in b_fields or a_fields[k].tobytes() != b_fields[k].tobytes()
    )
    steps = s["steps"]
    out = {
        "case": "benard3d_layer",
        "resolution": a.resolution,
        "ranks": RANKS,
        "threads_per_rank": 1,
        "particles": s["particles"],
        "fluid_particles": s["fluid_particles"],
        "steps": steps,
        "t_end": s["t_end"],
        "dt_last": s["dt_last"],
        "wall_time_s": s["wall_time_s"],
        "s_per_step": s["wall_time_s"] / steps,
        "us_per_particle_step": 1e6 * s["wall_time_s"] / (steps * s["particles"]),
        "output_files": s["output_files"],
        "output_time_s": s["output_time_s"],
        "checkpoints_written": s["checkpoints_written"],
        "checkpoint_time_s": s["checkpoint_time_s"],
        "io_share": s["io_share"],
        "maxrss_per_rank_bytes": rss,
        "memory_per_particle_bytes": sum(rss) / s["particles"],
        "check_estimate_per_rank_bytes": estimate,
        "restarted_from": middle.name,
        "restarted_steps": r["steps"],
        "restarted_wall_time_s": r["wall_time_s"],
        "final_checkpoints": [name_a, name_b],
        "fields_compared": sorted(a_fields),
        "fields_differing": differ,
        "bitwise": not differ,
        "steps_to_t200": int(re.search(r"about ([\d,]+) at dt", check).group(1).replace(",", "")),
        "git_revision": s.get("git_revision"),
        "git_dirty": s.get("git_dirty"),
        "command": "jobs/benard_layer.py"
        + ("" if a.steps == 40 else f" --steps {a.steps}")
        + ("" if a.resolution == 25 else f" --resolution {a.resolution}"),
    }
    KEPT.parent.mkdir(parents=True, exist_ok=True)
    KEPT.write_text(json.dumps(out, indent=1) + "\n")
    print(
        json.dumps(
            {
                k: out[k]
                for k in (
                    "particles",
                    "steps",
                    "s_per_step",
                    "us_per_particle_step",
                    "io_share",
                    "memory_per_particle_bytes",
                    "bitwise",
                )
            }
        )
    )
    return 0 if not differ else 1


if __name__ == "__main__":
    sys.exit(main())
