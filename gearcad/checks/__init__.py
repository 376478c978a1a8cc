"""Meshing checks: the exact 2D clearance engine and backlash, trajectories, coning sections,
the 3D interference check (trimesh, FCL), the staged check pipeline and its report."""
