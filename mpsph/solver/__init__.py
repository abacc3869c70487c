"""The simulation: its state and stages, the time integrators, the time step, the backends that run
the stages (CPU, or the GPU of mpsph.gpu), and the stability checks."""
