"""The sampler horn: a cylinder joined to a cone, as a surface of revolution (trimesh).

The horn's axis is z; its open bottom stands on the floor (z = 0, the asteroid surface), a
cylinder of inner radius ``cylinder_radius`` rises ``cylinder_length``, then a cone narrows to
``top_radius`` over ``cone_length``.  The catcher is the top ``catcher_height`` of the horn.
All lengths in m.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:   # trimesh (and meshio under it) costs ~26 MiB: imported when a mesh is built
    import trimesh


@dataclass(frozen=True)
class HornGeometry:
    """Dimensions of the horn, m."""

    cylinder_radius: float
    cylinder_length: float
    cone_length: float
    top_radius: float
    catcher_height: float
    sections: int = 48

    @property
    def length(self) -> float:
        """Total length, m."""
        return self.cylinder_length + self.cone_length

    @property
    def catcher_z(self) -> float:
        """Height above which a grain has reached the catcher, m."""
        return self.length - self.catcher_height


def horn_profile(g: HornGeometry) -> np.ndarray:
    """The (r, z) polyline revolved into the horn wall."""
    return np.array([[g.cylinder_radius, 0.0],
                     [g.cylinder_radius, g.cylinder_length],
                     [g.top_radius, g.length]])


def horn_mesh(g: HornGeometry) -> "trimesh.Trimesh":
    """The horn wall as a triangle mesh (open at both ends)."""
    import trimesh

    return trimesh.creation.revolve(horn_profile(g), sections=g.sections)


def write_stl(mesh: "trimesh.Trimesh", path: Path) -> None:
    """Write an ASCII STL (the form LIGGGHTS' ``fix mesh/surface`` reads)."""
    data = mesh.export(file_type="stl_ascii")
    Path(path).write_bytes(data.encode() if isinstance(data, str) else data)
