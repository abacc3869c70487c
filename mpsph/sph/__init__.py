"""The SPH discretisation: the kernels, the pair bodies of every stage, and the per-particle
updates of the integrators, each a numba function that the CPU runs and the GPU compiles."""
