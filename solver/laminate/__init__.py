"""The laminate: materials, classical lamination theory, per-face ply fields, shell model."""
