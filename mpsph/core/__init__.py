"""What every layer stands on: the particle arrays, the neighbour lists, the static switches that
specialise compiled code, the k-d-tree pairs, the timers and the provenance of an output."""
