"""Files on disk: run summaries, parallel HDF5 output, XDMF and checkpoints (docs/model.md §8);
`load(OUT)`, a run's field frames for scripts (io.frames)."""
from .frames import load  # noqa: F401
