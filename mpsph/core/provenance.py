"""What made an output: the mpsph version (from the package metadata, its one source) and, when
mpsph runs from a git checkout of itself, the revision and whether the package's tracked files
differ from it (the code; what else makes a run, the resolved case, is recorded beside it, and an
edit to the docs or the jobs does not make a run's code modified)."""
import functools
import subprocess
from importlib import metadata
from pathlib import Path

# the checkout mpsph would be running from: the folder holding the package folder (mpsph/core/..)
SOURCE_ROOT = Path(__file__).resolve().parents[2]
PACKAGE = Path(__file__).resolve().parents[1].name


def version():
    try:
        return metadata.version("mpsph")
    except metadata.PackageNotFoundError:   # a source tree that was never installed
        return "0+unknown"


def _git(*args):
    return subprocess.run(["git", "-C", str(SOURCE_ROOT), *args], capture_output=True, text=True,
                          timeout=20, stdin=subprocess.DEVNULL)


@functools.lru_cache(maxsize=None)
def git_state():
    """(revision, dirty) of the checkout mpsph runs from, or (None, None) outside one (an
    installed package, or a package folder inside some other repository)."""
    try:
        top = _git("rev-parse", "--show-toplevel")
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != SOURCE_ROOT:
            return None, None
        rev = _git("rev-parse", "HEAD").stdout.strip() or None
        status = _git("status", "--porcelain", "--untracked-files=no", "--", PACKAGE)
        return rev, (bool(status.stdout.strip()) if status.returncode == 0 else None)
    except (OSError, subprocess.SubprocessError):
        return None, None


def stamp(comm=None):
    """{mpsph_version, git_revision, git_dirty}: asked once by rank 0 and shared, so that every
    rank writes the same file attributes."""
    if comm is not None and comm.Get_size() > 1:
        return comm.bcast(stamp() if comm.Get_rank() == 0 else None, root=0)
    rev, dirty = git_state()
    return {"mpsph_version": version(), "git_revision": rev, "git_dirty": dirty}


def describe(st):
    """One line: 'mpsph 0.2.0 (git 1a2b3c4d, modified)'."""
    rev = st.get("git_revision")
    git = f" (git {rev[:12]}{', modified' if st.get('git_dirty') else ''})" if rev else ""
    return f"mpsph {st.get('mpsph_version')}{git}"


def h5_attrs(st, case):
    """The attributes every HDF5 file of a run carries (HDF5 has no null: '' for no revision, -1
    for an unknown dirty flag): version, revision, dirty flag, dimension and the resolved case."""
    dirty = st.get("git_dirty")
    return {"mpsph_version": st["mpsph_version"], "git_revision": st.get("git_revision") or "",
            "git_dirty": -1 if dirty is None else int(dirty), "dim": case.dim,
            "case_resolved": case.resolved_toml()}
