"""A TOML writer for the resolved case (nested tables of numbers, strings, booleans and lists of
them), which tomllib reads back to the same tree: floats by repr, which round-trips them."""
import json


def value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)            # repr round-trips every (finite) float exactly
    if isinstance(v, str):
        return json.dumps(v)      # a JSON string is a TOML basic string
    return "[" + ", ".join(value(x) for x in v) + "]"


def document(tree, prefix=""):
    """A TOML document of nested tables of numbers, strings, booleans and lists of them."""
    lines = [f"[{prefix}]"] if prefix and any(not isinstance(v, dict) for v in tree.values()) else []
    lines += [f"{k} = {value(v)}" for k, v in tree.items() if not isinstance(v, dict)]
    text = "\n".join(lines) + ("\n\n" if lines else "")
    for k, v in tree.items():
        if isinstance(v, dict):
            text += document(v, f"{prefix}.{k}" if prefix else k)
    return text


def drop_none(tree):
    return {k: drop_none(v) if isinstance(v, dict) else v for k, v in tree.items() if v is not None}
