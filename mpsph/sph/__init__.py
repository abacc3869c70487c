"""The SPH discretisation (paper eqs 1-5, 11; docs/model.md §2-4): the kernels, the stages of an
evaluation, and the per-particle updates of the integrators.

Each stage is a module (number_density, walls, interface, curvature, rates, continuity) whose
particle bodies, `<stage>_at(i, P, L, M[, O])`, say what particle i gathers from its neighbours:
the same functions for the CPU and the GPU, compiled to PTX by tests/test_ptx.py.  Bodies take
scalars and arrays only, bundled by name (mpsph.sph.model): P the particle arrays (`Parts`), L
the neighbour lists and the kernel (`Pairs`), M the model's constants (`Model`), O the
owned-only outputs (`Owned`); they allocate nothing.  `<stage>_item(k, items, P, L, M, O)`
stores the body's values for particle items[k]: the one piece that the stage's CPU loop
(mpsph.sph.loops) runs over `items` in parallel spans and that a GPU kernel runs in one thread
per item.  Sums over j run in the neighbour list's canonical order and never use fastmath, so
they are bitwise reproducible on any rank count.  One definition serves 2D and 3D: vectors are
carried as three scalars, the third zero in 2D (mpsph.sph.vectors).  The loops compile once per
form of the model (dimension, kernel, the case's switches), with those known at compile time, so
that a 2D scene does no third-component arithmetic and a single-phase isothermal one carries no
interface or energy branch.  What each stage reads and writes, and so the halo updates between
them, is declared in mpsph.solver.stages.
"""
