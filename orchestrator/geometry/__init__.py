"""Wall geometries as triangle meshes (built with trimesh, written as STL for LIGGGHTS)."""
from .horn import HornGeometry, horn_mesh, horn_profile, write_stl

__all__ = ["HornGeometry", "horn_mesh", "horn_profile", "write_stl"]
