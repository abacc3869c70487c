"""The scenes mpsph runs, one module each (docs/architecture.md, "Add a scene"): its groups and
their units, its initial state, its measures, monitored quantity, summary keys, result line and
references.  Every module of this package but `base` defines SCENE; they are found here by
name, so a new scene is its module alone."""
import importlib
import pkgutil

from mpsph.scenes.base import NoReference, Scene  # noqa: F401  (the names a scene module and mpsph.app.compare use)


def _discover():
    found = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        if info.name != "base":
            scene = importlib.import_module(f"{__name__}.{info.name}").SCENE
            found[scene.flow] = scene
    return found


SCENES = _discover()
FLOWS = tuple(SCENES)
