"""The CUDA backend's kernels: the stages compiled from the CPU's very items, the device neighbour
build and rebuild, and the device inventory."""
