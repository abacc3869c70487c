"""The package's layers (docs/architecture.md): every import of a module of mpsph/ points to a
lower layer, never up nor sideways, so the subpackages form no cycle; and every dotted name
mpsph.x.y that the code's comments and docstrings, the docs and the README cite exists."""
import ast
import importlib
import re

import pytest
from conftest import ROOT

# from the top down; a subpackage imports only from the layers below its own
LAYERS = [
    ("app",),
    ("run",),
    ("setup",),
    ("scenes", "solver"),
    ("initial", "gpu", "measures", "validation"),
    ("sph", "decomposition", "io"),
    ("core",),
]
RANK = {name: len(LAYERS) - i for i, layer in enumerate(LAYERS) for name in layer}
FOLDERS = {"decomposition": ROOT / "decomposition", "io": ROOT / "io"}


def sources():
    """(layer, path) of every module: mpsph's subpackages, decomposition/ and io/."""
    for sub in sorted((ROOT / "mpsph").iterdir()):
        if sub.is_dir() and not sub.is_symlink() and (sub / "__init__.py").exists():
            yield from ((sub.name, f) for f in sorted(sub.rglob("*.py")))
    for name, folder in FOLDERS.items():
        yield from ((name, f) for f in sorted(folder.rglob("*.py")))


def imported_layers(path):
    """(line, layer) of each import of another layer of mpsph in the file."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "mpsph" and len(parts) > 1 and parts[1] in RANK:
                yield node.lineno, parts[1]


def test_every_subpackage_has_a_layer():
    found = {p.parent.name for p in (ROOT / "mpsph").glob("*/__init__.py") if not p.parent.is_symlink()}
    assert found == set(RANK) - set(FOLDERS), "a subpackage without a layer, or a layer without a folder"


def test_imports_point_down():
    wrong = [f"{path.relative_to(ROOT)}:{line}: {layer} imports {other}"
             for layer, path in sources() for line, other in imported_layers(path)
             if other != layer and RANK[other] >= RANK[layer]]
    assert not wrong, "\n".join(wrong)


def test_the_check_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from mpsph.app.cli import main\nfrom mpsph.core import particles\n")
    assert [(line, layer) for line, layer in imported_layers(bad) if RANK[layer] >= RANK["sph"]] \
        == [(1, "app"), (1, "app")]


DOTTED = re.compile(r"\bmpsph(?:\.[A-Za-z_][A-Za-z0-9_]*)+")


def cited_names():
    """Every dotted name mpsph.… in the package's comments and docstrings, the docs and the README."""
    texts = [p for p in (ROOT / "mpsph").rglob("*.py")]
    texts += [p for p in FOLDERS.values() for p in p.rglob("*.py")]
    texts += [ROOT / "README.md", ROOT / "jobs" / "README.md"] + sorted((ROOT / "docs").rglob("*.md"))
    found = {}
    for path in texts:
        for name in DOTTED.findall(path.read_text()):
            found.setdefault(name.rstrip("."), path.relative_to(ROOT))
    return found


def resolves(name):
    """Whether mpsph.a.b.c names a module, or an attribute reached from the longest module prefix."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_cited_names_exist():
    missing = [f"{where}: {name}" for name, where in sorted(cited_names().items()) if not resolves(name)]
    assert not missing, "names cited that the package does not have:\n" + "\n".join(missing)


@pytest.mark.parametrize("name, ok", [("mpsph.solver.simulation.Simulation", True),
                                      ("mpsph.solver.Simulation", False), ("mpsph.io.load", True),
                                      ("mpsph.sph.scheme.nowhere", False)])
def test_resolves_can_fail(name, ok):
    assert resolves(name) is ok
