"""The references a run is compared with: published tables, analytic solutions and the linear
stability of the layer heated from below."""
