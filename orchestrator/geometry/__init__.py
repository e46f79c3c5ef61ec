"""Geometry: wall meshes (the horn, built with trimesh, written as STL for LIGGGHTS) and the
contact geometry of spheres (:mod:`.contacts`).

The horn's names are imported on first use, so that the contact geometry (used by every bed
analysis) does not pay for importing trimesh.
"""
from __future__ import annotations

import importlib
from typing import Any

_WHERE = {"HornGeometry": "horn", "horn_mesh": "horn", "horn_profile": "horn", "write_stl": "horn"}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'orchestrator.geometry' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
