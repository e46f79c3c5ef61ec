"""The cross-check's small settled pile: the same grains settle on both engines.

N identical quartz-like grains (softened, E_sim = softening x E) start at rest on a jittered
simple-cubic lattice in a box with a floor and four side walls (steel, softened by the same
factor) and settle under gravity for a fixed time.  Both engines get the same initial positions,
the same dt, the same grain-grain and grain-wall e and mu (no rolling resistance, no cohesion).
A :class:`PileSpec` is the case's set-up; :func:`pile_scene` writes it as an ordinary ``pile``
scene (:mod:`orchestrator.kinds.pile`: lattice, walls, gravity, dt), which :mod:`.pile_run`
runs on the two engines through :func:`orchestrator.api.run`.

Compared (settling is chaotic: the engines cannot agree grain by grain, only statistically):
the bulk porosity and mean coordination number (exact sphere-box porosity in a window
``window_margin`` diameters from the walls, the floor and the surface; contacts by cKDTree), the
wall-free coordination of all grains, and the kinetic-energy decay (the time KE falls below 1e-3
and 1e-4 of its peak, interpolated in log KE between samples): :mod:`orchestrator.post.pile`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any


@dataclass(frozen=True)
class PileSpec:
    """A pile set-up; SI units.

    Parameters
    ----------
    count : int
        Grains (<= 1000 for the cross-check).
    box_diameters : int
        Floor edge L in grain diameters (L x L); the lattice has box_diameters - 1 sites a row.
    radius : float [m]
    material, wall_material : str
        Scene-language material names (``materials.toml``).
    softening : float
        E_sim / E for grains and walls (1e-4: quartz 9.55 MPa, steel 20 MPa).
    restitution, friction : float
        Grain-grain e and mu.
    wall_restitution, wall_friction : float
        Grain-wall e_w and mu_w.
    duration : float [s]
        Simulated time.
    jitter : float
        Lattice jitter: uniform in +-jitter d per coordinate.
    sample_every : int
        Steps between kinetic-energy samples (LIGGGHTS' thermo interval).
    window_margin : float
        Distance of the porosity window from the side walls, the floor and the free surface,
        in grain diameters (1: a 300-grain pile keeps 4 d x 4 d x 4.4 d, ~60 grains' volume;
        the bed analysis' 2 d would leave ~20 grains and a noisier porosity).
    seed : int
        Seed of the jitter.
    """

    count: int = 300
    box_diameters: int = 6
    radius: float = 1.0e-3
    material: str = "quartz"
    wall_material: str = "steel"
    softening: float = 1.0e-4
    restitution: float = 0.5
    friction: float = 0.5
    wall_restitution: float = 0.6
    wall_friction: float = 0.3
    duration: float = 0.4
    jitter: float = 0.08
    sample_every: int = 200
    window_margin: float = 1.0
    seed: int = 1

    @property
    def box_lo(self) -> list[float]:
        """Box corner, m."""
        return [0.0, 0.0, 0.0]

    @property
    def box_hi(self) -> list[float]:
        """Opposite corner, m (z: one diameter above the lattice top)."""
        length = self.box_diameters * 2.0 * self.radius
        return [length, length, self.lattice_top + 2.0 * self.radius]

    @property
    def per_row(self) -> int:
        """Lattice sites along x and y."""
        return self.box_diameters - 1

    @property
    def spacing(self) -> float:
        """Lattice spacing a = L / (sites per row), m (1.2 d for the default box)."""
        return self.box_diameters * 2.0 * self.radius / self.per_row

    @property
    def lattice_top(self) -> float:
        """Height of the highest lattice site, m."""
        layers = math.ceil(self.count / self.per_row**2)
        return (layers - 0.5) * self.spacing

    @property
    def walls(self) -> list[str]:
        """The box faces that are walls (scene language)."""
        return ["floor", "x", "y"]

    def __post_init__(self) -> None:
        if not (1 <= self.count <= 1000):
            raise ValueError(f"PileSpec.count = {self.count}: the cross-check pile has 1..1000 grains")
        if self.box_diameters < 3:
            raise ValueError(f"PileSpec.box_diameters = {self.box_diameters}: needs >= 3")


def pile_scene(spec: PileSpec) -> dict[str, Any]:
    """The pile as ``pile`` scene data: the lattice, the box with its walls, the materials,
    the contact parameters (the grain-wall pair as a ``contact.pairs`` override), gravity and
    the kinetic-energy sample interval (``output.thermo_every``)."""
    return {
        "name": f"crosscheck-pile-{spec.count}-s{spec.seed}", "kind": "pile",
        "effects": ["gravity", "walls", "friction"], "seed": spec.seed,
        "pile": {"material": spec.material, "radius": spec.radius, "count": spec.count,
                 "sites_per_row": spec.per_row, "jitter": spec.jitter,
                 "duration": spec.duration, "window_margin": spec.window_margin},
        "container": {"lo": spec.box_lo, "hi": spec.box_hi, "walls": spec.walls,
                      "wall_material": spec.wall_material},
        "contact": {"restitution": spec.restitution, "friction": spec.friction,
                    "softening": spec.softening,
                    "pairs": [{"between": [spec.material, spec.wall_material],
                               "restitution": spec.wall_restitution,
                               "friction": spec.wall_friction}]},
        "gravity": {"magnitude": 9.81},
        "output": {"thermo_every": spec.sample_every},
    }


def seeds_of(spec: PileSpec, seeds: list[int]) -> list[PileSpec]:
    """The spec once per seed."""
    return [replace(spec, seed=s) for s in seeds]
