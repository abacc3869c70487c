"""Field output: a series written by 2 ranks, read back with VTK's XDMF reader (independent of
mpsph and h5py), has the same points and fields as the series of a 1-rank run; the checksums
behind the checkpoints are independent of how the rows are split."""
import numpy as np
import pytest
from conftest import mpsph

from mpsph.io import checksum
from mpsph.setup.case import CaseError, load

CASE = ["--set", "geometry.resolution=20", "--set", "run.max_steps=120", "--set", "output.interval=0.1",
        "--quiet"]


def read_series(xdmf):
    """{time: (gid, points, {field: array})} of every frame, rows in global-id order, through VTK."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXdmfReader()
    r.SetFileName(str(xdmf))
    r.UpdateInformation()
    times = r.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    series = {}
    for t in times:
        r.UpdateTimeStep(t)
        grid = r.GetOutputDataObject(0)
        pd = grid.GetPointData()
        fields = {
            pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)).copy() for i in range(pd.GetNumberOfArrays())
        }
        order = np.argsort(fields["gid"])
        pts = vtk_to_numpy(grid.GetPoints().GetData())[order]
        series[t] = (fields["gid"][order], pts, {k: v[order] for k, v in fields.items()},
                     grid.GetNumberOfCells())
    return series


@pytest.mark.slow
@pytest.mark.parametrize("walls", [False, True])
def test_two_rank_series_read_by_vtk_equals_one_rank_series(tmp_path, case_path, walls):
    runs = {}
    for n in (0, 2):
        out = tmp_path / f"r{n}"
        r = mpsph(
            n,
            [
                "run",
                case_path("cavity2d"),
                "--out",
                str(out),
                *CASE,
                "--set",
                f"output.walls={str(walls).lower()}",
            ],
        )
        assert r.returncode == 0, r.stderr[-2000:]
        runs[n] = read_series(out / "fields.xdmf")
    one, two = runs[0], runs[2]
    assert len(one) >= 4 and list(one) == list(two), "the two runs list different output times"
    fluid = 20 * 20
    for t in one:
        gid1, x1, f1, cells = one[t]
        gid2, x2, f2, _ = two[t]
        assert np.array_equal(gid1, np.arange(len(gid1))) if not walls else len(np.unique(gid1)) == len(gid1)
        assert (len(gid1) > fluid) if walls else (len(gid1) == fluid)
        assert cells == len(gid1), "one Polyvertex cell per particle"
        assert np.array_equal(gid1, gid2)
        assert np.array_equal(x1, x2), f"positions differ at t = {t}"
        assert np.all(x1[:, 2] == 0.0), "2D scenes are written at z = 0"
        assert set(f1) == {"v", "p", "rho", "T", "gid", "kind"} == set(f2)
        for name in f1:
            assert np.array_equal(f1[name], f2[name]), f"{name} differs at t = {t}"
        assert set(np.unique(f1["kind"])) == ({0, 1} if walls else {0})


@pytest.mark.slow
def test_the_paraview_script_opens_the_series_coloured_by_T(tmp_path, case_path):
    """jobs/paraview_fields.py --check opens fields.xdmf with the reader ParaView's XDMF Reader
    wraps: every frame, its particles and T's range as mpsph.io.load reads them from the HDF5
    files; and a folder without a series gets one line saying so."""
    import subprocess
    import sys
    from pathlib import Path

    from mpsph.io import load as load_frames
    out = tmp_path / "pv"
    r = mpsph(0, ["run", case_path("cavity2d"), "--out", str(out), *CASE])
    assert r.returncode == 0, r.stderr[-2000:]
    script = str(Path(__file__).resolve().parents[1] / "jobs" / "paraview_fields.py")
    r = subprocess.run(
        [sys.executable, script, str(out), "--check"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    frames = load_frames(out)
    lines = r.stdout.splitlines()
    assert len(frames) >= 4 and len(lines) == len(frames)
    for line, fr in zip(lines, frames):
        T = fr["T"]
        assert line == f"t = {fr['time']:.6g}: {len(T)} points, T in [{T.min():.6g}, {T.max():.6g}]"
    r = subprocess.run(
        [sys.executable, script, str(tmp_path), "--check"], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 1 and r.stderr.strip().endswith(
        "no field series (the run writes one when output.interval > 0)"
    )


def test_output_fields_are_validated(case_path):
    with pytest.raises(CaseError, match="unknown field 'vorticity'"):
        load(case_path("cavity2d"), ["output.fields=['x', 'vorticity']"])
    with pytest.raises(CaseError, match="'curvature' exists only in bi-phase scenes"):
        load(case_path("cavity2d"), ["output.fields=['curvature']"])
    assert load(case_path("cavity2d")).output_interval == pytest.approx(40.0 / 100)


def test_checksum_is_split_independent_and_sees_one_bit():
    rng = np.random.default_rng(3)
    for a in (
        rng.normal(size=(101, 3)),
        rng.integers(-5, 5, size=77).astype(np.int8),
        np.arange(50, dtype=np.int64),
    ):
        whole = checksum.partial(a, 0)
        for cut in (0, 1, len(a) // 3, len(a)):
            assert (checksum.partial(a[:cut], 0) + checksum.partial(a[cut:], cut)) & checksum.MASK == whole
        b = a.copy()
        b.reshape(-1).view(np.uint8)[5] ^= 1    # one bit
        assert checksum.partial(b, 0) != whole
        # the same rows at other places are another dataset
        assert checksum.partial(a[::-1].copy(), 0) != whole
