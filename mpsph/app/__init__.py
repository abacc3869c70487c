"""What a user calls: the `mpsph` command (cli), its plots, the summary beside its references
(compare), the size and time estimate (check) and the interface-force check (surface_check)."""
