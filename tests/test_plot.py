"""`mpsph plot OUT` and `mpsph.io.load(OUT)`: the frames read back sorted by global id, against
the field files read with h5py directly; the PNGs decode, and show something (not one colour);
a folder with nothing to plot is a one-line error, exit 2, nothing written."""
import json

import h5py
import numpy as np
import pytest
from conftest import CASES, mpsph, run_cli
from matplotlib import image

from mpsph.app.plot import planes, plot
from mpsph.io import load


@pytest.fixture(scope="module")
def drop_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot") / "drop"
    r = mpsph(
        2,
        [
            "run",
            str(CASES / "droplet2d.toml"),
            "--out",
            str(out),
            "--quiet",
            "--set",
            "geometry.resolution=8",
            "--set",
            "run.max_steps=3",
            "--set",
            "output.interval=1e-9",
            "--set",
            "run.check_every=1",
            "--set",
            'output.fields=["x", "v", "T", "phase", "gid", "kind"]',
        ],
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return out


@pytest.mark.slow
def test_load_returns_every_frame_sorted_by_global_id(drop_out):
    frames = load(drop_out)
    files = sorted((drop_out / "fields").glob("fields_*.h5"))
    assert len(frames) == len(files) == 4 and [f["step"] for f in frames] == [0, 1, 2, 3]
    for frame, path in zip(frames, files):
        with h5py.File(path, "r") as f:           # written by 2 ranks: each rank's rows in a block
            gid, x, phase = f["gid"][...], f["x"][...], f["phase"][...]
            assert frame["time"] == f.attrs["time"]
        assert np.all(np.diff(frame["gid"]) > 0) and not np.all(np.diff(gid) > 0)
        order = np.argsort(gid)
        assert np.array_equal(frame["x"], x[order]) and np.array_equal(frame["phase"], phase[order])
    assert load(drop_out, -1)["step"] == 3


def _shows_something(path):
    img = image.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, img.shape
    assert img[..., :3].std() > 0.05, path          # not a blank canvas


@pytest.mark.slow
def test_plot_writes_the_histories_and_the_last_frame(drop_out):
    r = run_cli(["plot", str(drop_out)])
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [
        str(drop_out / "plots" / "history.png"),
        str(drop_out / "plots" / "fields.png"),
    ]
    for name in ("history.png", "fields.png"):
        _shows_something(drop_out / "plots" / name)
    s = json.loads((drop_out / "summary.json").read_text())
    assert s["monitored"] == "U*" and len(s["monitor_history"]) == 3      # a check after each step


@pytest.mark.slow
def test_plot_draws_the_mid_planes_of_a_3d_box(tmp_path):
    out = tmp_path / "cube"
    r = run_cli(
        [
            "run",
            str(CASES / "cavity3d.toml"),
            "--out",
            str(out),
            "--quiet",
            "--set",
            "geometry.resolution=8",
            "--set",
            "run.max_steps=20",
            "--set",
            "output.interval=1e-9",
            "--set",
            "run.check_every=5",
        ]
    )
    assert r.returncode == 0, r.stderr[-3000:]
    written = plot(str(out))
    assert [p.rsplit("/", 1)[1] for p in written] == ["history.png", "fields.png"]
    img = image.imread(written[1])
    assert img.shape[0] > 0.8 * img.shape[1], img.shape      # two rows of panels: z = 1/2 and y = 1/2
    _shows_something(written[1])
    # each mid-plane picture holds about one layer of the 8 x 8 x 8 fluid lattice (once it moved: 20 steps)
    frame = load(out, -1)
    for label, rows, _ in planes(frame, 3, 1 / 8):
        assert 32 <= rows.sum() <= 128, (label, rows.sum())


@pytest.mark.parametrize("what", ["missing", "empty", "bad frame"])
@pytest.mark.slow
def test_nothing_to_plot_is_one_line_and_exit_2(tmp_path, drop_out, what):
    target = {"missing": tmp_path / "nope", "empty": tmp_path, "bad frame": drop_out}[what]
    r = run_cli(["plot", str(target)] + (["--frame", "9"] if what == "bad frame" else []))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("mpsph: error: "), r.stderr
    assert {
        "missing": "no such output folder",
        "empty": "no field files",
        "bad frame": "frame 9 asked for, 4 written",
    }[what] in lines[0]
    if what != "bad frame":
        assert not (target / "plots").exists()
