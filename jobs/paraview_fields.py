"""Open a run's field series (OUT/fields.xdmf) in ParaView, drawn as points coloured by a field
(T unless told), at the last frame, with the time slider over the whole series.

    pvpython jobs/paraview_fields.py runs/cavity2d                  # a window to look around in
    pvpython jobs/paraview_fields.py runs/cavity2d --png cavity.png # a picture of the last frame
    xvfb-run -a pvbatch jobs/paraview_fields.py runs/cavity2d --png cavity.png   # the same without a screen
    python jobs/paraview_fields.py runs/cavity2d --check    # without ParaView (CI): open the series with
                                                            # the reader ParaView's "XDMF Reader" wraps

Both open the file with vtkXdmfReader (ParaView's XDMF Reader is that class): --check reads every
frame through it and prints the frames, their particle counts and the field's range, so what the
picture would show is checked where no ParaView is installed (tests/test_output.py runs it).
The picture itself was made with ParaView 5.11 (Debian's paraview and python3-paraview).
"""
import argparse
import math
import os
import sys


def series(out):
    """The path of the run's XDMF series, with a clear error when there is none."""
    path = os.path.join(out, "fields.xdmf")
    if not os.path.isfile(path):
        sys.exit(f"paraview_fields: {path}: no field series (the run writes one when output.interval > 0)")
    return path


def check(path, field):
    """Every frame through vtkXdmfReader: (time, points, min, max) of `field`; exit 1 when a frame lacks
    it."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
    r = vtkXdmfReader()
    r.SetFileName(path)
    r.UpdateInformation()
    times = r.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS()) or [0.0]
    rows = []
    for t in times:
        r.UpdateTimeStep(t)
        grid = r.GetOutputDataObject(0)
        arr = grid.GetPointData().GetArray(field)
        if arr is None:
            names = [
                grid.GetPointData().GetArrayName(i) for i in range(grid.GetPointData().GetNumberOfArrays())
            ]
            sys.exit(f"paraview_fields: {path} at t = {t:g}: no point field '{field}' (there are: "
                     f"{', '.join(names)})")
        a = vtk_to_numpy(arr)
        rows.append((t, grid.GetNumberOfPoints(), float(a.min()), float(a.max())))
    return rows


def show(path, field, png):
    """The ParaView pipeline: the reader, its points coloured by `field`, the last frame."""
    from paraview import simple as pv

    reader = pv.XDMFReader(
        registrationName=os.path.basename(os.path.dirname(os.path.abspath(path))), FileNames=[path]
    )
    scene = pv.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = reader.TimestepValues[-1] if reader.TimestepValues else 0.0
    view = pv.GetActiveViewOrCreate("RenderView")
    shown = pv.Show(reader, view)
    # each particle a disc of its spacing's diameter, whatever the zoom: the spacing from the
    # points' bounding box and count (a 2D scene lies at z = 0)
    info = reader.GetDataInformation()
    lo_hi = info.GetBounds()
    sides = [lo_hi[2 * a + 1] - lo_hi[2 * a] for a in range(3) if lo_hi[2 * a + 1] > lo_hi[2 * a]]
    spacing = (math.prod(sides) / max(info.GetNumberOfPoints(), 1)) ** (1.0 / max(len(sides), 1))
    shown.SetRepresentationType("Point Gaussian")
    shown.ShaderPreset = "Plain circle"
    shown.GaussianRadius = 0.5 * spacing
    if len(sides) == 2:
        view.InteractionMode = "2D"
    pv.ColorBy(shown, ("POINTS", field))
    shown.RescaleTransferFunctionToDataRange(True, False)
    shown.SetScalarBarVisibility(view, True)
    view.ResetCamera()
    pv.GetActiveCamera().Zoom(0.85)      # room for the colour bar
    if png:
        pv.SaveScreenshot(png, view, ImageResolution=[1200, 900])
        print(f"wrote {png}")
    else:
        pv.Render(view)
        pv.Interact(view)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "out", nargs="?", default=os.environ.get("MPSPH_OUT"), help="the run's output folder (or MPSPH_OUT)"
    )
    ap.add_argument("--field", default="T", help="the point field to colour by (default T)")
    ap.add_argument("--png", help="save a picture of the last frame instead of opening a window")
    ap.add_argument(
        "--check", action="store_true", help="read the series with VTK's XDMF reader, without ParaView"
    )
    a = ap.parse_args(argv)
    if not a.out:
        ap.error("name the run's output folder (or set MPSPH_OUT)")
    path = series(a.out)
    if a.check:
        for t, n, lo, hi in check(path, a.field):
            print(f"t = {t:.6g}: {n} points, {a.field} in [{lo:.6g}, {hi:.6g}]")
        return
    show(path, a.field, a.png)


if __name__ == "__main__":
    main()
