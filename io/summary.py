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
    """A summary, its scene's history under "history" and "history_columns" (see normalized)."""
    with open(path) as fh:
        return normalized(json.load(fh))


# where summaries written by mpsph 0.2.0 kept their scene's history: (columns, or their key; rows)
LEGACY_HISTORIES = ((("t", "amplitude"), "amplitude_history"), ("drop_history_columns", "drop_history"),
                    ("scene_history_columns", "scene_history"))


def normalized(s):
    """Summary `s` with its scene's history rows under "history" and their column names under
    "history_columns", whichever the scene; a summary from before they had one key is given them
    from its scene's own (LEGACY_HISTORIES)."""
    if "history" in s:
        return s
    for cols, rows in LEGACY_HISTORIES:
        if rows in s:
            names = cols if isinstance(cols, tuple) else s[cols]
            return {**s, "history": s[rows], "history_columns": list(names)}
    return {**s, "history": [], "history_columns": []}


def history(s, column):
    """The named column of summary `s`'s history, as a list (KeyError naming the columns there are)."""
    s = normalized(s)
    cols = s["history_columns"]
    if column not in cols:
        raise KeyError(f"{column!r}: the history's columns are {cols}")
    k = cols.index(column)
    return [row[k] for row in s["history"]]
