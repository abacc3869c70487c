"""Files on disk: run summaries now; parallel HDF5 output, XDMF and checkpoints (DESIGN §7)."""
