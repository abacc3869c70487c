"""What tests read from code they compile afresh (the PTX of the CUDA kernels, the LLVM IR of the
CPU loops), kept beside numba's cache.  numba keeps no IR with a cached function, so without this
those tests would compile every kernel again on every run: minutes of the suite for results that
are a function of the sources alone.

A result is filed under a digest of everything it is a function of: the folder numba's cache uses
for this state of the package's compiled sources (mpsph.core.numba_cache), the compilers' versions,
the text of the test files that compile and read it, and the test's own description of what it
compiled (a kernel's name and signature).  Any change to one of those compiles afresh."""
import hashlib
import json
import os
from importlib import metadata
from pathlib import Path

import mpsph  # noqa: F401  (sets NUMBA_CACHE_DIR to the folder of the sources' state)


def _versions():
    out = {}
    for dist in ("numba", "llvmlite", "numba-cuda"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def memo(what, files, make):
    """make()'s JSON value for `what` (a list of strings naming the compile), kept under the digest of
    `what`, the texts of `files` and the sources' state; make() is called only when none is kept,
    or where there is no cache folder."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        return make()
    h = hashlib.sha1(json.dumps([what, _versions(), base]).encode())
    for f in sorted({str(Path(f).resolve()) for f in [*files, __file__]}):
        h.update(Path(f).read_bytes())
    path = Path(base) / "inspected" / f"{h.hexdigest()[:24]}.json"
    try:
        return json.loads(path.read_text())["value"]
    except (OSError, ValueError, KeyError):
        pass
    value = make()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}")
        tmp.write_text(json.dumps({"what": what, "value": value}))
        os.replace(tmp, path)
    except OSError:         # a read-only cache: compiled again next time
        pass
    return value
