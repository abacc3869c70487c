"""The command line's `--set key.sub=value` overrides, applied to the raw TOML tree before it is
validated (an unknown key is then refused by the schema)."""
from __future__ import annotations

import tomllib

from mpsph.setup.schema import CaseError


def parse_value(text):
    """A --set value: TOML syntax when it parses (numbers, booleans, lists), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict, sets) -> dict:
    """Apply `key.sub=value` overrides to the raw TOML tree; unknown keys are caught by validation."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for item in sets or ():
        if "=" not in item:
            raise CaseError(f"--set {item!r}: expected key=value, e.g. physics.Ra=1e5")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            raise CaseError(f"--set {item!r}: empty key part")
        node = out
        for p in parts[:-1]:
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            elif not isinstance(nxt, dict):
                raise CaseError(f"--set {key}: '{p}' is a value, not a table")
            else:
                nxt = node[p] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in nxt.items()}
            node = nxt
        node[parts[-1]] = parse_value(value.strip())
    return out
