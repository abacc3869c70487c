"""Field output: one HDF5 file per output time under OUT/fields/, written collectively by all
ranks (each its owned particles as one block of rows, blocks in rank order, a `gid` dataset for
the global ids), and OUT/fields.xdmf listing them as a time series.  2D scenes write z = 0 and
3-component vectors so that ParaView treats every scene alike.
"""
import glob
import os
import re
import time

import numpy as np

from mpsph.core.provenance import h5_attrs

from . import parallel_h5, xdmf


def _normal(sim, sel):
    g = sim.p.gc[sel]
    norm = np.linalg.norm(g, axis=1)
    return g / np.where(norm > 0, norm, 1.0)[:, None]


# output name -> (values of the rows `sel` of a simulation, dtype, width)
FIELD_SPEC = {
    name: ((lambda sim, sel, f=name: getattr(sim.p, f)[sel]), dt, w)
    for name, dt, w in (
        ("x", np.float64, 3),
        ("v", np.float64, 3),
        ("p", np.float64, 1),
        ("rho", np.float64, 1),
        ("T", np.float64, 1),
        ("phase", np.int8, 1),
        ("gid", np.int64, 1),
        ("kind", np.int8, 1),
    )
}
FIELD_SPEC["normal"] = (_normal, np.float64, 3)           # unit normal of the interface, out of the own phase
FIELD_SPEC["curvature"] = ((lambda sim, sel: sim.curv[sel]), np.float64, 1)   # as the CSF force uses it

NAME = "fields_{:06d}.h5"
_NUMBER = re.compile(r"fields_(\d{6})\.h5$")


def _padded(a, width):
    """A (n, d) array as (n, 3), zero-filled: 2D positions at z = 0."""
    if width == 1 or a.shape[1] == 3:
        return a
    out = np.zeros((a.shape[0], 3), dtype=a.dtype)
    out[:, :a.shape[1]] = a
    return out


class FieldWriter:
    """Writes the field files and keeps the XDMF index; `frames` is what a checkpoint keeps so
    that a restarted run extends the same series."""

    def __init__(self, out_dir, case, comm, frames=(), made_by=None):
        o = case.model.output
        # what made the files (mpsph.core.provenance.stamp), written into each
        self.attrs = h5_attrs(made_by, case) if made_by else {}
        self.dir = os.path.join(out_dir, "fields")
        self.xdmf = os.path.join(out_dir, "fields.xdmf")
        self.comm = comm
        self.names = ["x"] + [f for f in o.fields if f != "x"]
        self.walls = o.walls
        self.collective = o.collective
        self.interval = case.output_interval
        self.frames = [dict(f) for f in frames]
        self.write_time = 0.0   # seconds spent writing (this rank), for the reports
        self.writes = 0
        if comm.Get_rank() == 0:
            os.makedirs(self.dir, exist_ok=True)
            self._drop_later_files()
        comm.Barrier()

    @property
    def enabled(self):
        return self.interval > 0

    def due(self, t):
        """Whether an output is due at time t: the first step at or past each multiple of the
        interval (dt is not shortened to hit it, so as not to change the dynamics)."""
        if not self.enabled:
            return False
        k = len(self.frames)
        return t >= k * self.interval * (1 - 1e-12)

    def _drop_later_files(self):
        """Files numbered past the frames held were written by a run stopped after its last
        checkpoint; the restarted run writes them again."""
        for path in glob.glob(os.path.join(self.dir, "fields_*.h5")):
            m = _NUMBER.search(path)
            if m and int(m.group(1)) >= len(self.frames):
                os.remove(path)

    def write(self, sim):
        """Write the state of `sim` as the next frame (collective)."""
        t0 = time.perf_counter()
        p, n = sim.p, sim.p.n_own
        sel = slice(0, n) if self.walls else p.fluid_rows()[1]
        rows = {name: FIELD_SPEC[name][0](sim, sel) for name in self.names}
        count = len(rows["x"])
        first, total = parallel_h5.row_layout(self.comm, count)
        k = len(self.frames)
        fname = NAME.format(k)
        path = os.path.join(self.dir, fname)
        with parallel_h5.open_file(path, "w", self.comm) as f:
            f.attrs["time"] = sim.t
            f.attrs["step"] = sim.step_count
            for k, v in self.attrs.items():
                f.attrs[k] = v
            for name in self.names:
                _, dtype, width = FIELD_SPEC[name]
                shape = (total, 3) if width == 3 else (total,)
                d = f.create_dataset(name, shape, dtype=dtype)
                parallel_h5.write_rows(d, first, _padded(rows[name], width), self.collective)
        frame = {
            "time": sim.t,
            "step": sim.step_count,
            "file": f"fields/{fname}",
            "n": total,
            "fields": [
                (name, FIELD_SPEC[name][2], np.dtype(FIELD_SPEC[name][1]).name) for name in self.names
            ],
        }
        self.frames.append(frame)
        if self.comm.Get_rank() == 0:
            xdmf.write(self.xdmf, self.frames)
        self.write_time += time.perf_counter() - t0
        self.writes += 1
