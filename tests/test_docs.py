"""The README's case-file reference lists every key the validator accepts, and only those."""
import re
import typing
from pathlib import Path

from mpsph.setup import schema
from mpsph.setup.case import load

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def keys(model, prefix=""):
    for name, field in model.model_fields.items():
        ann = field.annotation
        inner = [a for a in typing.get_args(ann) if isinstance(a, type) and issubclass(a, schema._Strict)]
        if inner:   # an optional table, e.g. geometry.drop
            ann = inner[0]
        if isinstance(ann, type) and issubclass(ann, schema._Strict):
            sub = "<face>." if ann is schema.Face else f"{name}."
            if ann is schema.Boundary:
                yield from keys(schema.Face, prefix + "boundary.<face>.")
                continue
            yield from keys(ann, prefix + (sub if ann is not schema.Face else ""))
        else:
            yield prefix + name


def test_every_case_key_is_documented():
    documented = set(re.findall(r"^\| `([a-z_<>.]+[A-Za-z_]*)` \|", README, flags=re.M))
    accepted = set(keys(schema.CaseModel))
    assert accepted - documented == set(), f"undocumented keys: {sorted(accepted - documented)}"
    assert documented - accepted == set(), (
        f"documented keys the validator rejects: {sorted(documented - accepted)}"
    )


def test_the_readme_shows_what_mpsph_check_prints():
    """The sizing example in the README is the command's output as the code stands."""
    from mpsph.app.check import report
    block = README.split("$ mpsph check cases/cavity3d.toml --ranks 64 --set geometry.resolution=100\n", 1)[1]
    shown = block.split("```", 1)[0].strip().splitlines()
    case = load(
        Path(__file__).resolve().parents[1] / "cases" / "cavity3d.toml", ["geometry.resolution=100"]
    )
    assert shown == report(case, 64)
