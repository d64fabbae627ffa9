"""Geometry of the flat panel: outline polygon, region arrangement, meshing, curvature."""
