"""Domain decomposition: ghost (halo) construction and updates.

On one rank the halo holds the periodic images and the reflections through
symmetry faces; the MPI path adds remote neighbours through the same plan
(`Halo.send_idx`, `Halo.send_shift`, `Halo.send_sign`).
"""
