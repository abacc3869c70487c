"""summary.json: written to a temporary name and renamed, so a reader never sees half a file."""
import json
import math
import os


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if hasattr(v, "item"):
        return _clean(v.item())
    return v


def write(path, summary):
    write_whole(path, json.dumps(_clean(summary), indent=2, sort_keys=False) + "\n")


def write_whole(path, text):
    """Write `text` to a temporary name, force it to disk and rename it: whole or not at all."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read(path):
    with open(path) as fh:
        return json.load(fh)
