"""Checkpoints: the complete state of a run in one HDF5 file, OUT/checkpoints/ckpt_<step>.h5.

Layout: /particles/<field> for every per-particle field (the owned particles of each rank as a
block of rows, blocks in rank order), each with a `checksum` attribute (io.checksum); the root
attributes hold the format, what wrote it (version, git revision and dirty flag, dim: see
mpsph.core.provenance.h5_attrs), the case (its source text, overrides, and resolved: as TOML in
`case_resolved`, as JSON in `case_json`), step, time, dt and `state`: a JSON document of everything else
the run needs to continue (partition, balance schedule, monitor history, output frames); `header_crc32`
covers it and the case.

A checkpoint is written to a temporary name, closed (flushed), then renamed, so that the newest
complete file is always intact whatever stops the run, a crash of the node included (the file
is forced to disk before the rename, the folder after it); the last `keep` are kept.  Reading
verifies every checksum; a damaged file raises CheckpointError naming file and dataset, on every
rank alike.
"""
import glob
import json
import os
import re
import time
import zlib

import numpy as np

from mpsph.core.provenance import h5_attrs

from . import checksum, parallel_h5

FORMAT = "mpsph-checkpoint"
FORMAT_VERSION = 1
NAME = "ckpt_{:010d}.h5"
_STEP = re.compile(r"ckpt_(\d{10})\.h5$")


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message names the file and what is wrong."""


def folder(out_dir):
    return os.path.join(out_dir, "checkpoints")


def listing(out_dir):
    """Complete checkpoints in out_dir, newest first (temporary files are not checkpoints)."""
    found = []
    for path in glob.glob(os.path.join(folder(out_dir), "ckpt_*.h5")):
        m = _STEP.search(path)
        if m:
            found.append((int(m.group(1)), path))
    return [p for _, p in sorted(found, reverse=True)]


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return {"__array__": v.tolist(), "dtype": v.dtype.name}
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def _from_json(v):
    if isinstance(v, dict):
        if "__array__" in v:
            return np.asarray(v["__array__"], dtype=v["dtype"])
        return {k: _from_json(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_from_json(x) for x in v]
    return v


def write(out_dir, comm, particles, case, state, keep, made_by, fields, collective=True, pause=0.0):
    """Write a checkpoint of the named fields of the owned particles and `state` (collective);
    returns its path.
    `made_by`: what wrote it (mpsph.core.provenance.stamp, the same on every rank).
    `pause` (seconds, for the fault tests) sleeps between datasets, widening the window in
    which a killed run leaves a half-written file behind."""
    p, n = particles, particles.n_own
    rank = comm.Get_rank()
    d = folder(out_dir)
    if rank == 0:
        os.makedirs(d, exist_ok=True)
    comm.Barrier()
    path = os.path.join(d, NAME.format(state["step"]))
    tmp = path + ".tmp"
    first, total = parallel_h5.row_layout(comm, n)
    doc = json.dumps(_jsonable(state), sort_keys=True)
    case_json = json.dumps(case.resolved(), sort_keys=True)
    crc = zlib.crc32((doc + case_json).encode())
    if comm.Get_size() > 1 and len(set(comm.allgather(crc))) > 1:
        # parallel HDF5 needs the same attribute values from every rank (rank 0's reach the file)
        raise RuntimeError(f"checkpoint at step {state['step']}: its state differs between ranks")
    with parallel_h5.open_file(tmp, "w", comm) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        for k, v in h5_attrs(made_by, case).items():
            f.attrs[k] = v
        f.attrs["case_toml"] = _source_text(case)
        f.attrs["case_json"] = case_json
        f.attrs["overrides"] = json.dumps(case.overrides, sort_keys=True)
        f.attrs["step"] = state["step"]
        f.attrs["time"] = state["t"]
        f.attrs["dt"] = state["dt"]
        f.attrs["ranks"] = comm.Get_size()
        f.attrs["particles"] = total
        f.attrs["state"] = doc
        f.attrs["header_crc32"] = crc
        g = f.create_group("particles")
        for name in fields:
            a = getattr(p, name)[:n]
            dset = g.create_dataset(name, (total,) + a.shape[1:], dtype=a.dtype)
            parallel_h5.write_rows(dset, first, a, collective)
            dset.attrs["checksum"] = np.uint64(checksum.combine(comm, checksum.partial(a, first)))
            if pause:
                time.sleep(pause)
    _fsync(tmp)       # every rank: on a parallel file system each client holds its own dirty pages
    comm.Barrier()
    if rank == 0:
        os.replace(tmp, path)
        _fsync(d)
        for old in listing(out_dir)[keep:]:
            os.remove(old)
        for stale in glob.glob(os.path.join(d, "*.tmp")):
            os.remove(stale)
    comm.Barrier()
    return path


def _fsync(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _source_text(case):
    try:
        with open(case.source) as fh:
            return fh.read()
    except OSError:
        return ""


def _agree(comm, error):
    """Every rank's error (or None) -> the first one, raised on every rank alike."""
    errors = comm.allgather(error) if comm.Get_size() > 1 else [error]
    found = [e for e in errors if e]
    if found:
        raise CheckpointError(found[0])


def read(path, comm):
    """This rank's equal share of the particles of a checkpoint (a Particles of owned rows, in
    file order) and its header: {step, t, dt, ranks, state..., case_json, version, rates (whether
    it holds the rates of the last evaluation)}.  Every
    dataset's checksum is verified (collectively)."""
    from mpsph.core.particles import FIELDS, RATES, Particles
    rank, size = comm.Get_rank(), comm.Get_size()
    error, f = None, None
    try:
        f = parallel_h5.open_file(path, "r", comm)
    except OSError as exc:
        error = f"checkpoint {path}: not a readable HDF5 file ({exc})"
    _agree(comm, error)
    try:
        with f:
            head = _header(path, f)
            total = head["particles"]
            a, b = parallel_h5.share(total, rank, size)
            dim = head["dim"]
            rows = Particles(dim, b - a)
            # a checkpoint of the midpoint rule (or of mpsph 0.2.0) keeps no rates: they stay zero
            head["rates"] = all(name in f["particles"] for name in RATES)
            for name in FIELDS:
                if name in RATES and not head["rates"]:
                    continue
                error = None
                where = f"checkpoint {path}: dataset /particles/{name}"
                try:
                    dset = f["particles"][name]
                    data = parallel_h5.read_rows(dset, a, b)
                    stored = int(dset.attrs["checksum"])
                    part = checksum.partial(data, a)
                except (KeyError, OSError) as exc:
                    error, part, stored = f"{where}: unreadable ({exc})", 0, 0
                _agree(comm, error)
                if checksum.combine(comm, part) != stored:
                    raise CheckpointError(f"{where}: checksum mismatch (the file is damaged)")
                setattr(rows, name, np.ascontiguousarray(data))
    except CheckpointError:
        raise
    except (KeyError, OSError, ValueError) as exc:   # a damaged header: the same on every rank
        raise CheckpointError(f"checkpoint {path}: damaged header ({exc})") from None
    return rows, head


def peek(path):
    """The header of a checkpoint (as read() gives it) without its particles, read by one process
    without MPI (`mpsph check`); CheckpointError when it is not a readable checkpoint."""
    import h5py
    try:
        with h5py.File(path, "r") as f:
            return _header(path, f)
    except CheckpointError:
        raise
    except (KeyError, OSError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path}: not a readable mpsph checkpoint ({exc})") from None


def _header(path, f):
    a = f.attrs
    if a.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: not an mpsph checkpoint")
    if int(a["format_version"]) != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path}: format version {a['format_version']}, this mpsph reads "
                              f"{FORMAT_VERSION}")
    doc, case_json = a["state"], a["case_json"]
    if zlib.crc32((doc + case_json).encode()) != int(a["header_crc32"]):
        raise CheckpointError(f"checkpoint {path}: attributes state/case_json: checksum mismatch (the file "
                              "is damaged)")
    state = _from_json(json.loads(doc))
    case = json.loads(case_json)
    return {
        **state,
        "particles": int(a["particles"]),
        "dim": int(case["case"]["dim"]),
        "case_json": case,
        "version": str(a["mpsph_version"]),
        "git_revision": str(a.get("git_revision", "")),
        "path": path,
    }
