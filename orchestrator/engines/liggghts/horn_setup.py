"""Setting up the sampler horn: the STL wall, the launched grains (data file) and the facts of
the set-up its deck needs."""
from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ...geometry.horn import HornGeometry, horn_mesh
from ...physics.contact_time import sphere_mass
from ...physics.launch import floor_layer, inner_radius, launch_velocities
from ...scene.model import HornScene
from .datafile import data_file_text
from .deck import Box, dump_spec

if TYPE_CHECKING:
    from ...plan import Plan

DATA_FILE = "horn.data"
MESH_FILE = "horn.stl"
CATCH_FILE = "catcher.dump"
LAUNCH_FILE = "launch.json"
CATCH_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]


def geometry_of(scene: HornScene) -> HornGeometry:
    """The horn geometry of a scene."""
    h = scene.horn
    return HornGeometry(h.cylinder_radius, h.cylinder_length, h.cone_length, h.top_radius,
                        h.catcher_height, h.sections)


def horn_fields(plan: "Plan") -> tuple[dict[str, Any], dict[str, str]]:
    """The horn's own deck fields (beyond the common ones, some of which it replaces) and its
    input files (data file, STL mesh, launch record)."""
    s = plan.scene
    geo = geometry_of(s)
    g = s.grains
    x = floor_layer(geo.cylinder_radius, g.radius, g.count, inner_radius(s), s.seed)
    v = launch_velocities(x, s.launch, s.gravity.magnitude)
    grain, wall = plan.type_of(g.material), plan.type_of(s.horn.wall_material)
    n = len(x)
    margin = 4.0 * g.radius
    lo = [-geo.cylinder_radius - margin, -geo.cylinder_radius - margin, 0.0]
    hi = [geo.cylinder_radius + margin, geo.cylinder_radius + margin, geo.length + margin]
    data = data_file_text(np.arange(1, n + 1), np.full(n, grain.index), np.full(n, g.radius),
                          np.full(n, grain.material.density), x, v, np.zeros((n, 3)),
                          len(plan.types), lo, hi)
    mesh = horn_mesh(geo).export(file_type="stl_ascii")
    mesh = mesh.decode() if isinstance(mesh, bytes) else mesh
    dt = plan.timestep.dt
    L = s.launch
    max_checks = max(1, math.ceil(L.max_time / (L.check_every * dt)))
    fields = {
        "boundary": "f f f",
        "thermo_extra": ["c_n_rising"],
        "box": Box(lo, hi),
        "data_file": DATA_FILE,
        "mesh_file": MESH_FILE,
        "wall_type": wall.index,
        "floor_z": 0.0,
        "catcher_z": geo.catcher_z,
        "catch": dump_spec(L.catch_every, CATCH_FILE, CATCH_COLUMNS, 10),
        "check_every_steps": L.check_every,
        "max_checks": max_checks,
        "max_steps": max_checks * L.check_every,
        "launched_grains": n,
        "launch_speed_range": [float(np.linalg.norm(v, axis=1).min()),
                               float(np.linalg.norm(v, axis=1).max())],
    }
    launch = {"id": list(range(1, n + 1)), "x_m": np.hypot(x[:, 0], x[:, 1]).tolist(),
              "speed_m_s": np.linalg.norm(v, axis=1).tolist(),
              "mass_kg": sphere_mass(g.radius, grain.material.density)}
    return fields, {DATA_FILE: data, MESH_FILE: mesh, LAUNCH_FILE: json.dumps(launch)}
