"""numba's on-disk cache for the package: outside the checkout, one folder per state of the
sources the compiled code depends on, shared by every checkout of that state, each function
compiled by one process at a time.  `configure()` runs when mpsph is imported, before any of its
functions is compiled."""
import ast
import hashlib
import importlib.util
import os
import re
import sys
from pathlib import Path

import mpsph

# what marks a module that defines numba functions (CPU or CUDA) or numba overloads
COMPILED = re.compile(r"@njit|@cuda\.jit|@overload|\bnjit\(|cuda\.jit\(")


def _source_roots():
    """{folder: name} of the package's sources: mpsph/ and the subpackages installed from
    elsewhere (decomposition/ and io/ of a checkout)."""
    roots = {Path(mpsph.__file__).parent.resolve(): "mpsph"}
    for sub in ("decomposition", "io"):
        spec = importlib.util.find_spec(f"mpsph.{sub}")
        for folder in (spec.submodule_search_locations or []) if spec else []:
            roots.setdefault(Path(folder).resolve(), sub)
    return roots


def _modules():
    """{dotted name: file} of the package's modules, wherever its subpackages are installed from."""
    out = {}
    for root, name in _source_roots().items():
        prefix = ["mpsph"] if name == "mpsph" else ["mpsph", name]
        for f in sorted(root.rglob("*.py")):
            parts = [q for q in f.relative_to(root).with_suffix("").parts if q != "__init__"]
            out.setdefault(".".join(prefix + parts), f)
    return out


def _imports(name, path, tree, modules):
    """The package's modules that module `name` imports, anywhere in it (inside functions too)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
    return found & set(modules)


def compiled_sources():
    """The modules whose state numba's cached code depends on: those that define numba functions,
    and every module of the package they import, down the imports (a compiled function takes in
    the functions it calls and the globals it reads, constants frozen into its code, from them)."""
    modules = _modules()
    texts = {m: f.read_text() for m, f in modules.items()}
    todo = [m for m, t in texts.items() if COMPILED.search(t)]
    found = set()
    while todo:
        m = todo.pop()
        if m not in found:
            found.add(m)
            todo.extend(_imports(m, modules[m], ast.parse(texts[m]), modules) - found)
    return {m: modules[m] for m in sorted(found)}


def _source_key(base):
    """A digest of the modules the compiled code depends on (compiled_sources): numba's cache
    notices a change only in the file of the function it compiled, not in the functions it
    inlined from other files (the stages inline the kernels) nor in the constants it read from
    them, so the cache is kept per state of these; a change elsewhere (the command line, the
    scenes, the set-up) keeps it.  Finding them parses the sources (a fifth of a second), so the
    digest is kept under `base` for each state of all the sources, which is quick to hash."""
    modules = _modules()
    whole = hashlib.sha1()
    for name, f in modules.items():
        whole.update(name.encode())
        whole.update(f.read_bytes())
    known = Path(base) / "keys" / whole.hexdigest()[:16]
    try:
        return known.read_text().strip()
    except OSError:
        pass
    h = hashlib.sha1()
    for name, f in compiled_sources().items():
        h.update(name.encode())
        h.update(f.read_bytes())
    key = h.hexdigest()[:16]
    try:
        known.parent.mkdir(parents=True, exist_ok=True)
        tmp = known.with_name(f"{known.name}.{os.getpid()}")
        tmp.write_text(key + "\n")
        os.replace(tmp, known)
    except OSError:         # a read-only cache folder: found again next time
        pass
    return key


def _cache_by_package_path():
    """numba files a function's cache under a digest of its source folder's absolute path, so a
    second checkout of the same sources (a fresh clone, a CI job) compiles everything again.  The
    folder per state of the sources already tells the states apart: inside it, file the cache
    by the source's path within the package instead, so that every checkout of that state
    shares it."""
    from numba.core import caching, config

    roots = _source_roots()

    def inside(py_file):
        """The source's folder as a path within the package, or None outside it."""
        folder = Path(py_file).resolve().parent
        for root, name in roots.items():
            if folder == root or root in folder.parents:
                return os.path.join(name, os.path.relpath(folder, root))
        return None

    class PackageCacheLocator(caching.UserProvidedCacheLocator):
        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = os.path.join(config.CACHE_DIR, inside(py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            return super().from_function(py_func, py_file) if inside(py_file) else None

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl     # numba >= 0.61 / before
    impl._locator_classes.insert(0, PackageCacheLocator)


def _compile_once_across_processes():
    """Processes that start together on a cold cache (the ranks of a run, the test workers)
    would each compile the same functions at once; instead each function's compilation holds a
    lock beside its cache index, so that one process compiles it and the others, once it is
    written, load it.  Locks are taken caller before callee, along the call graph, so they cannot
    deadlock; where the file system refuses them (some network file systems), numba compiles as
    it would without."""
    import fcntl

    from numba.core.dispatcher import Dispatcher

    compile_unlocked = Dispatcher.compile
    held = set()        # the locks this process holds (a compile may nest another of the same)

    def compile_locked(self, sig):
        index = getattr(getattr(getattr(self, "_cache", None), "_cache_file", None), "_index_path", None)
        if index is None or index in held:
            return compile_unlocked(self, sig)
        try:
            fd = os.open(index + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            return compile_unlocked(self, sig)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError:
                return compile_unlocked(self, sig)
            held.add(index)
            try:
                return compile_unlocked(self, sig)
            finally:
                held.discard(index)
        finally:
            os.close(fd)

    Dispatcher.compile = compile_locked


def configure():
    """NUMBA_CACHE_DIR set to the folder of this state of the compiled sources (the environment's
    value, or ~/.cache/mpsph/numba, as its base), the functions filed there by their path in the package,
    and compilation locked per function."""
    # numba writes its cache next to the sources by default; keep it out of the clone (so CI and
    # editable installs do not recompile or dirty the tree), in a folder per state of the sources
    base = (os.environ.get("NUMBA_CACHE_DIR")
            or os.path.join(os.path.expanduser("~"), ".cache", "mpsph", "numba"))
    if os.path.basename(base).startswith("src-"):      # inherited from a process that imported mpsph
        base = os.path.dirname(base)
    cache = os.path.join(base, "src-" + _source_key(base))
    os.environ["NUMBA_CACHE_DIR"] = cache
    if "numba.core.config" in sys.modules:     # numba read its configuration before mpsph was imported
        sys.modules["numba.core.config"].CACHE_DIR = cache
    _cache_by_package_path()
    _compile_once_across_processes()
