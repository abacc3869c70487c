"""A run's field frames read back for scripts and plots: `mpsph.io.load(OUT)` (serial h5py, any
rank count that wrote them), each frame's rows sorted by global id."""
import glob
import os
import re

import numpy as np

_NUMBER = re.compile(r"fields_(\d{6})\.h5$")


class NoFrames(FileNotFoundError):
    """The folder holds no field files (one line: which folder, and why)."""


def paths(out_dir):
    """The field files of output folder out_dir, in the order they were written."""
    if not os.path.isdir(out_dir):
        raise NoFrames(f"{out_dir}: no such output folder")
    found = sorted(p for p in glob.glob(os.path.join(out_dir, "fields", "fields_*.h5")) if _NUMBER.search(p))
    if not found:
        raise NoFrames(f"{out_dir}: no field files in {os.path.join(out_dir, 'fields')} "
                       "(output.interval = 0, or the run wrote none yet)")
    return found


def read(path):
    """One frame: {"time", "step", "file", and each field's rows sorted by gid}."""
    import h5py
    with h5py.File(path, "r") as f:
        order = np.argsort(f["gid"][...], kind="stable") if "gid" in f else slice(None)
        frame = {name: f[name][...][order] for name in f}
        frame.update(time=float(f.attrs["time"]), step=int(f.attrs["step"]), file=path)
    return frame


def load(out_dir, which=None):
    """The frames of output folder out_dir (a list, oldest first); `which`: one index (negative
    from the last), that frame alone."""
    found = paths(out_dir)
    if which is None:
        return [read(p) for p in found]
    if not -len(found) <= which < len(found):
        raise NoFrames(f"{out_dir}: frame {which} asked for, {len(found)} written")
    return read(found[which])
