"""Bitwise check of a refactoring: every case in cases/ run for a few steps on 1 and 2 ranks, by
the code of a baseline git revision and by the working tree, on this machine, in one launch;
every field of the last field file (sorted by global id) and every number of summary.json
(timings, paths and provenance aside) must be identical to the bit.

    .venv/bin/python jobs/bitwise.py --against 9d6c711            # all cases, 1 and 2 ranks
    .venv/bin/python jobs/bitwise.py --against 9d6c711 --only cavity2d tgv2d --steps 5
    .venv/bin/python jobs/bitwise.py --against 9d6c711 --only tgv2d --set numerics.integrator=kdk

The baseline's code is taken with `git archive` into a temporary folder laid out as the package
is installed (io/ and decomposition/ under mpsph/), and put first on PYTHONPATH, so both trees
run in the same environment through the same command line (`mpsph run`), which the redesign
keeps.  Both are compared on one machine: floating-point results may differ between CPUs, so
no hash is kept from another machine.  Exit 0 when every run is identical, 1 otherwise.
"""
import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# summary keys that are not results: timings, where files went, what made them, the machine
NOT_RESULTS = {
    "wall_time_s",
    "wall_time_total_s",
    "particle_steps_per_s",
    "output_time_s",
    "checkpoint_time_s",
    "io_share",
    "threads",
    "source",
    "checkpoint",
    "resumed_from",
    "mpsph_version",
    "git_revision",
    "git_dirty",
    "case_resolved",
    "parts",
}  # parts: timings; case_resolved: new keys with their defaults may join it


def baseline_tree(rev, dest):
    """The code of `rev`, laid out as installed: dest/mpsph with io/ and decomposition/ inside."""
    archive = dest / "src.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev,
                    "mpsph", "io", "decomposition"], check=True)
    src = dest / "src"
    with tarfile.open(archive) as t:
        t.extractall(src, filter="data")
    pkg = dest / "tree" / "mpsph"
    shutil.copytree(src / "mpsph", pkg)
    shutil.copytree(src / "io", pkg / "io")
    shutil.copytree(src / "decomposition", pkg / "decomposition")
    return dest / "tree"


def fingerprint(out):
    """Per field of the last field file, sorted by gid, a sha256; and the summary's results."""
    import h5py
    last = sorted((out / "fields").glob("fields_*.h5"))[-1]
    with h5py.File(last, "r") as f:
        order = np.argsort(f["gid"][...], kind="stable")
        fields = {name: hashlib.sha256(np.ascontiguousarray(f[name][...][order]).tobytes()).hexdigest()
                  for name in sorted(f.keys())}
    summary = json.loads((out / "summary.json").read_text())
    return {"fields": fields, "summary": {k: v for k, v in summary.items() if k not in NOT_RESULTS}}


def run_case(case, ranks, steps, out, pythonpath, sets=()):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMPI_ALLOW_RUN_AS_ROOT": "1",
           "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1", "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    fields = "x v p rho T gid kind" + (" phase normal curvature" if "drop" in case.read_text() else "")
    tree = Path(pythonpath) if pythonpath else ROOT
    # the command's module: mpsph.app.cli in the layered package, mpsph.cli before it
    cli = "mpsph.app.cli" if (tree / "mpsph" / "app" / "cli.py").exists() else "mpsph.cli"
    cmd = [sys.executable, "-m", cli, "run", str(case), "--out", str(out), "--quiet",
           "--set", f"run.max_steps={steps}", "--set", "run.end_time=1e6", "--set", "run.steady_tol=0",
           "--set", f"run.check_every={max(1, steps // 2)}", "--set", "output.interval=1e-12",
           "--set", "output.fields=[" + ", ".join(f'"{f}"' for f in fields.split()) + "]",
           "--set", "checkpoint.at_end=false", *(w for kv in sets for w in ("--set", kv))]
    if ranks > 1:
        cmd = ["mpirun", "--oversubscribe", "-n", str(ranks), *cmd]
    # not from ROOT: `python -m` puts the working folder first on sys.path, ahead of PYTHONPATH
    r = subprocess.run(cmd, env=env, cwd=out.parent, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if r.returncode != 0:
        raise RuntimeError(f"{case.stem} on {ranks} rank(s) failed:\n{r.stderr[-2000:]}")
    return fingerprint(out)


def differences(a, b):
    bad = [
        f"field {k}"
        for k in sorted(set(a["fields"]) | set(b["fields"]))
        if a["fields"].get(k) != b["fields"].get(k)
    ]
    sa, sb = a["summary"], b["summary"]
    bad += [f"summary {k}: {sa.get(k)!r} -> "
            f"{sb.get(k)!r}"[:160] for k in sorted(set(sa) & set(sb)) if sa[k] != sb[k]]
    return bad


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, metavar="REV", help="baseline git revision")
    ap.add_argument(
        "--only", nargs="*", default=None, metavar="CASE", help="case names (default: all of cases/)"
    )
    ap.add_argument("--steps", type=int, default=10, help="steps per run (default 10)")
    ap.add_argument("--ranks", type=int, nargs="*", default=[1, 2], help="rank counts (default 1 2)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a case option for both trees' runs (repeatable), as mpsph run --set takes it")
    a = ap.parse_args(argv)
    cases = [p for p in sorted((ROOT / "cases").glob("*.toml")) if a.only is None or p.stem in a.only]
    failed = 0
    with tempfile.TemporaryDirectory(prefix="mpsph-bitwise-") as tmp:
        tmp = Path(tmp)
        base = baseline_tree(a.against, tmp)
        for case in cases:
            for ranks in a.ranks:
                old = run_case(case, ranks, a.steps, tmp / f"{case.stem}-{ranks}-old", base, a.set)
                new = run_case(case, ranks, a.steps, tmp / f"{case.stem}-{ranks}-new", None, a.set)
                bad = differences(old, new)
                failed += bool(bad)
                verdict = "identical" if not bad else "DIFFERS: " + "; ".join(bad[:4])
                print(f"{case.stem:14s} {ranks} rank(s): {verdict}", flush=True)
    print(f"{len(cases) * len(a.ranks) - failed} of {len(cases) * len(a.ranks)} runs bitwise identical to "
          f"{a.against}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
