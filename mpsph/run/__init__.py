"""One run from start to finish: the simulation built from a case, the step loop, the handlers it
calls (progress, monitor, checkpoints), the stop requests (signals, wall time) and the summary."""
