"""Files on disk: run summaries now; parallel HDF5 output, XDMF and checkpoints (docs/model.md §8)."""
