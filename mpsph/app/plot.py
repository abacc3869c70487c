"""`mpsph plot OUT`: PNGs of a finished or running output folder, into OUT/plots/:
history.png, the run's histories from summary.json (the monitored quantity, and every column
of the scene's own history: Nu, kinetic energy, U*, deformation ...), and fields.png, a field
frame (the last by default) of the fluid particles: T, speed and phase where written, as points
in 2D, on the mid-planes z = 1/2 and y = 1/2 of the box in 3D (a slab one spacing thick)."""
import math
import os

import numpy as np

from mpsph.io import frames as frames_io
from mpsph.io import summary as summary_io

FLUID = 0


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def histories(summary):
    """[(title, t, values)] of a summary: the monitored quantity, then the scene's columns."""
    out = []
    mon = np.asarray(summary.get("monitor_history") or [], dtype=np.float64).reshape(-1, 3)
    if len(mon):
        out.append((f"monitored: {summary.get('monitored', 'the steady-state test')}", mon[:, 1], mon[:, 2]))
    s = summary_io.normalized(summary)
    cols, rows = s["history_columns"], s["history"]
    if cols and rows:
        rows = np.asarray(rows, dtype=np.float64).reshape(len(rows), -1)
        out += [(name, rows[:, 0], rows[:, k]) for k, name in enumerate(cols) if k > 0]
    return out


def plot_history(summary, path):
    series = histories(summary)
    if not series:
        return None
    plt = _pyplot()
    ncol = min(3, len(series))
    nrow = math.ceil(len(series) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow), squeeze=False)
    for ax, (title, t, v) in zip(axes.flat, series):
        ax.plot(t, v, lw=1.2)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("t")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(series):]:
        ax.set_visible(False)
    fig.suptitle(
        f"{summary.get('case', '')}: {summary.get('steps', '?')} steps to t = "
        f"{summary.get('t_end', 0):.4g}"
        + ("" if summary.get("completed", True) else f" (stopped: {summary.get('stopped_by')})"),
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _quantities(frame):
    """(name, values) of the frame's fluid rows that the picture shows."""
    out = []
    if "T" in frame:
        out.append(("T", frame["T"]))
    if "v" in frame:
        out.append(("speed", np.linalg.norm(frame["v"], axis=1)))
    if "phase" in frame:
        out.append(("phase", frame["phase"].astype(np.float64)))
    if not out and "p" in frame:
        out.append(("p", frame["p"]))
    return out


def planes(frame, dim, dx):
    """[(label, rows, (axis, axis))] of the pictures: in 2D every fluid row; in 3D the fluid
    rows within dx/2 of the layer of particles nearest the mid-planes z and y of the fluid's
    extent (between two layers, a slab of one spacing would cut both in halves)."""
    x = frame["x"]
    fluid = frame["kind"] == FLUID if "kind" in frame else np.ones(len(x), dtype=bool)
    if dim == 2:
        return [("", fluid, (0, 1))]
    xf = x[fluid]
    out = []
    for axis, shown in ((2, (0, 1)), (1, (0, 2))):
        mid = 0.5 * (xf[:, axis].min() + xf[:, axis].max())
        layer = xf[np.argmin(np.abs(xf[:, axis] - mid)), axis]
        out.append((f"{'xyz'[axis]} = {layer:.3g}", fluid & (np.abs(x[:, axis] - layer) <= 0.5 * dx), shown))
    return out


def plot_fields(frame, dim, dx, path):
    """A frame's pictures: one panel per quantity; 3D a row per mid-plane."""
    plt = _pyplot()
    x = frame["x"]
    fluid = frame["kind"] == FLUID if "kind" in frame else np.ones(len(x), dtype=bool)
    quantities = _quantities(frame)
    planes_ = planes(frame, dim, dx)
    ncol = max(1, len(quantities))
    span = np.ptp(x[fluid][:, :2], axis=0)
    aspect = float(span[0] / span[1]) if span[1] > 0 else 1.0
    w = min(5.5, max(3.0, 3.6 * aspect))
    fig, axes = plt.subplots(len(planes_), ncol, figsize=(w * ncol, 3.6 * len(planes_)), squeeze=False)
    for row, (label, sel, (a, b)) in zip(axes, planes_):
        size = max(0.5, min(12.0, 12000.0 / max(1, np.count_nonzero(sel))))
        for ax, (name, values) in zip(row, quantities):
            pts = ax.scatter(
                x[sel, a],
                x[sel, b],
                c=values[sel],
                s=size,
                cmap="coolwarm" if name == "T" else "viridis",
                linewidths=0,
            )
            fig.colorbar(pts, ax=ax, shrink=0.85)
            ax.set_aspect("equal")
            ax.set_title(f"{name}{', ' + label if label else ''}", fontsize=10)
            ax.set_xlabel("xyz"[a])
            ax.set_ylabel("xyz"[b])
    fig.suptitle(f"t = {frame['time']:.4g} (step {frame['step']}), {np.count_nonzero(fluid):,} fluid "
                 "particles", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot(out_dir, which=-1):
    """Write OUT/plots/history.png (when summary.json has histories) and fields.png (frame
    `which`, when field files exist); returns the paths written.  Raises NoFrames (one line)
    when the folder has neither."""
    summary_path = os.path.join(out_dir, "summary.json")
    summary = summary_io.read(summary_path) if os.path.isfile(summary_path) else None
    try:
        found = frames_io.paths(out_dir)
    except frames_io.NoFrames:
        if summary is None:
            raise
        found = []              # a run without field output: its histories alone
    frame = frames_io.load(out_dir, which) if found else None    # a frame that is not there: NoFrames
    folder = os.path.join(out_dir, "plots")
    os.makedirs(folder, exist_ok=True)
    written = []
    if summary is not None:
        written.append(plot_history(summary, os.path.join(folder, "history.png")))
    if frame is not None:
        x = frame["x"]
        dim = int(summary["dim"]) if summary else (3 if np.ptp(x[:, 2]) > 0 else 2)
        # the spacing: the run's, or the mean one of the rows in their extent
        dx = (
            float(summary["dx"])
            if summary
            else float(np.prod(np.ptp(x[:, :dim], axis=0)) / len(x)) ** (1 / dim)
        )
        written.append(plot_fields(frame, dim, dx, os.path.join(folder, "fields.png")))
    return [p for p in written if p]
