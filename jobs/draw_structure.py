"""Draw the package's structure from its imports: before (the package at a revision, one box a
module, placed by floor: a module stands above every module it imports) beside now (one box a
subpackage, placed by its layer in tests/test_layers.py), into docs/structure.png.

    .venv/bin/python jobs/draw_structure.py                 # before = 4f591f1
    .venv/bin/python jobs/draw_structure.py --before REV
"""
import argparse
import ast
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from test_layers import LAYERS  # noqa: E402

OUT = ROOT / "docs" / "structure.png"
FOLDERS = {"decomposition": "decomposition", "io": "io"}


def git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout


def imports(text, own):
    """The modules of the package (dotted, under mpsph.) that a file's text imports; `own` is the
    file's package, for relative imports."""
    out = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = own.split(".")[:len(own.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.update([mod] + [f"{mod}.{a.name}" for a in node.names])
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m.startswith("mpsph.")}


def modules_at(rev):
    """{module: set of modules it imports} of the package's flat folder at `rev`, and its lines."""
    files = [f for f in git("ls-tree", "-r", "--name-only", rev, "mpsph/").split() if f.endswith(".py")]
    texts = {f: git("show", f"{rev}:{f}") for f in files}
    names = {f[len("mpsph/"):-3].replace("/", ".").removesuffix(".__init__"): f for f in files}
    graph, size = {}, {}
    for name, f in names.items():
        own = "mpsph." + name if f.endswith("__init__.py") else "mpsph." + name.rpartition(".")[0]
        own = own.rstrip(".")
        found = {m[len("mpsph."):] for m in imports(texts[f], own)}
        graph[name] = {m for m in found if m in names and m != name}
        size[name] = texts[f].count("\n")
    return graph, size


def subpackages_now():
    """{subpackage: set of subpackages it imports} of the working tree, and their lines."""
    graph, size = defaultdict(set), defaultdict(int)
    roots = [(sub.name, sub) for sub in sorted((ROOT / "mpsph").iterdir())
             if sub.is_dir() and not sub.is_symlink() and (sub / "__init__.py").exists()]
    roots += [(name, ROOT / folder) for name, folder in FOLDERS.items()]
    for name, folder in roots:
        graph[name] = set()
        for f in folder.rglob("*.py"):
            text = f.read_text()
            size[name] += text.count("\n")
            for m in imports(text, "mpsph." + name):
                other = m.split(".")[1]
                if other != name and other in {n for n, _ in roots}:
                    graph[name].add(other)
    return graph, size


def floors(graph):
    """Floor of each node: 1 + the highest floor of what it imports (1 for none)."""
    out = {}

    def floor(n, seen=()):
        if n not in out:
            below = [floor(m, seen + (n,)) for m in graph[n] if m not in seen]
            out[n] = 1 + max(below, default=0)
        return out[n]

    for n in graph:
        floor(n)
    return out


def draw(ax, graph, level, size, title):
    rows = defaultdict(list)
    for n in sorted(graph, key=lambda n: (-size[n], n)):
        rows[level[n]].append(n)
    pos = {}
    top = max(rows)
    for f, names in rows.items():
        for k, n in enumerate(names):
            pos[n] = ((k + 0.5) / len(names), (f - 0.5) / top)
    for a, targets in graph.items():
        for b in targets:
            (x0, y0), (x1, y1) = pos[a], pos[b]
            up = level[b] >= level[a]
            ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                        arrowprops=dict(arrowstyle="-|>", lw=0.5, alpha=0.35 if not up else 0.9,
                                        color="crimson" if up else "0.35", shrinkA=8, shrinkB=8))
    biggest = max(size.values())
    for n, (x, y) in pos.items():
        ax.text(x, y, n, ha="center", va="center", fontsize=6 + 4 * (size[n] / biggest) ** 0.5,
                bbox=dict(boxstyle="round,pad=0.25", fc="#e8eef7", ec="#4a6fa5", lw=0.6))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.set_title(title, fontsize=10)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="4f591f1", help="the revision drawn on the left (default 4f591f1)")
    a = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    old, old_size = modules_at(a.before)
    new, new_size = subpackages_now()
    rank = {name: len(LAYERS) - i for i, layer in enumerate(LAYERS) for name in layer}
    fig, (left, right) = plt.subplots(1, 2, figsize=(15, 8), gridspec_kw=dict(width_ratios=[1.5, 1]))
    arrows = sum(len(v) for v in old.values())
    draw(left, old, floors(old), old_size,
         f"before ({a.before}): {len(old)} modules ({sum('.' not in n for n in old)} in one folder), "
         f"{arrows} imports, "
         f"{max(floors(old).values())} floors")
    draw(right, new, {n: rank[n] for n in new}, new_size,
         f"now: {len(new)} subpackages in {len(LAYERS)} layers, every import pointing down")
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(OUT.relative_to(ROOT))


if __name__ == "__main__":
    main()
