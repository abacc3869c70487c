"""Print a run's summary beside its published references, as its scene compares them
(mpsph.scenes): the square cavity against de Vahl Davis (1983) and the paper's Table 1, the
cube against Tric et al. (2000) with Wakashima & Saitoh and Fusegi et al. beside it
(mpsph.validation.reference gives the sources).

    python -m mpsph.compare runs/cavity2d/summary.json

A summary with no reference table (another scene, an Ra that is not tabulated, a summary that
does not say its dimension) is refused with a one-line reason and exit 2.  A run whose physics
went wrong though it ran to its end (its summary's "failed": mpsph.scenes.base.Scene.failures)
is flagged first, a line "FAILED: why" each, and the command exits 1.
"""
import argparse
import sys

from mpsph.io import summary as summary_io
from mpsph.scenes import SCENES, NoReference


def scene_of(s):
    """The summary's scene; NoReference when it names none mpsph knows."""
    scene = SCENES.get(s.get("flow"))
    if scene is None:
        raise NoReference(f"{s.get('case', '?')}: the summary names no flow mpsph knows ({s.get('flow')!r})")
    return scene


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m mpsph.compare", description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="path to a summary.json of a cavity run")
    a = ap.parse_args(argv)
    try:
        s = summary_io.read(a.summary)
        scene = scene_of(s)
        failed = scene.failures(s)
        for why in failed:
            print(f"FAILED: {why}")
        print(scene.compare(s))
    except (OSError, ValueError) as exc:
        why = exc if isinstance(exc, NoReference) else f"cannot read {a.summary}: {exc}"
        print(f"mpsph.compare: error: {why}", file=sys.stderr)
        return 2
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
