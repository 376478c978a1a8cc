"""Pictures: plots of the analysis and shaded renders of meshes (matplotlib, trimesh)."""
