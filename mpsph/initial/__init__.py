"""The starting state: the particle lattice of each group, or a coarser run's state continued."""
