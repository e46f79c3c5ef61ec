"""Axis-aligned plane walls (Hertz mode): their description and the kernel's wall table.

A wall is a flat body of infinite radius and mass, LIGGGHTS' ``fix wall/gran model hertz
tangential history primitive type T xplane|yplane|zplane C``. The grain-wall contact is the
Hertz contact with R = r, m* = m (docs/physics.md eq. 4 and its Hertz damping form):

* normal: F_n = (4/3) E* sqrt(r) delta^(3/2), delta = r - s (x_a - c) for a wall at x_a = c with
  grains on its side s = +1 (normal +e_a) or s = -1 (normal -e_a); 1/E* = (1 - nu^2)/E +
  (1 - nu_w^2)/E_w; dashpot gamma_n = -2 sqrt(5/6) beta_w sqrt(S_n m), S_n = 2 E* sqrt(r delta),
  beta_w = ln e_w / sqrt(ln^2 e_w + pi^2);
* tangential (only with wall friction mu_w > 0): the history spring of LIGGGHTS'
  ``tangential_model_history.h``: xi += v_t dt (v_t the velocity of the grain's contact point),
  k_t = 8 G* sqrt(r delta), 1/G* = 2(2 - nu)(1 + nu)/E + 2(2 - nu_w)(1 + nu_w)/E_w; if
  k_t |xi| > mu_w |F_n| the grain slides: xi is cut back to mu_w |F_n| / k_t and
  F_t = -k_t xi (no dashpot, as in LIGGGHTS); otherwise F_t = -k_t xi - gamma_t v_t with
  gamma_t = -2 sqrt(5/6) beta_w sqrt(S_t m), S_t = k_t (eq. 3 Coulomb limit). The torque on the
  grain is (-r n) x F_t (lever arm r; LIGGGHTS uses r - delta/2, an O(delta/r) difference).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from . import params as P
from .material import Material

_AXES = {"x": 0, "y": 1, "z": 2, 0: 0, 1: 1, 2: 2}


@dataclass(frozen=True)
class PlaneWall:
    """An axis-aligned plane wall.

    Parameters
    ----------
    axis : {"x", "y", "z"} or {0, 1, 2}
        The plane is ``x_axis = position``.
    position : float [m]
    side : {+1, -1}
        The side the grains live on: +1 (a floor, a "lo" wall; normal +e_axis) or -1
        (a ceiling, a "hi" wall; normal -e_axis).
    """

    axis: Any
    position: float
    side: int = 1

    def __post_init__(self) -> None:
        if self.axis not in _AXES or isinstance(self.axis, bool):
            raise ValueError(f"PlaneWall.axis = {self.axis!r}: must be 'x', 'y', 'z' or 0, 1, 2")
        object.__setattr__(self, "axis", _AXES[self.axis])
        try:
            pos = float(self.position)
        except (TypeError, ValueError):
            raise ValueError(f"PlaneWall.position = {self.position!r}: a finite coordinate [m] "
                             "is required") from None
        if not math.isfinite(pos):
            raise ValueError(f"PlaneWall.position = {self.position!r}: a finite coordinate [m] "
                             "is required")
        object.__setattr__(self, "position", pos)
        if self.side not in (1, -1) or isinstance(self.side, bool):
            raise ValueError(f"PlaneWall.side = {self.side!r}: must be +1 (grains on the + side) "
                             "or -1 (grains on the - side)")
        object.__setattr__(self, "side", int(self.side))

    @property
    def name(self) -> str:
        """E.g. ``'z >= 0'`` (the half space the grains live in)."""
        return f"{'xyz'[self.axis]} {'>=' if self.side > 0 else '<='} {self.position:g}"

    def overlap(self, x: np.ndarray, r: float) -> np.ndarray:
        """Compression delta = r - s (x_a - c) of grains at ``x`` (N, 3) [m], positive inside."""
        return r - self.side * (x[:, self.axis] - self.position)



def _restitution(value: Any) -> float | None:
    if value is None:
        return None
    try:
        e = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Walls.restitution = {value!r}: a number in (0, 1] is required") from None
    if not (math.isfinite(e) and 0.0 < e <= 1.0):
        raise ValueError(f"Walls.restitution = {value!r}: must lie in (0, 1]")
    return e


def _friction(value: Any) -> float:
    if value is None:
        return 0.0
    try:
        mu = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Walls.friction = {value!r}: a number >= 0 is required") from None
    if not (math.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"Walls.friction = {value!r}: must be a finite value >= 0")
    return mu


@dataclass(frozen=True)
class Walls:
    """The plane walls of a (Hertz-mode) simulation and their contact with the grains.

    Parameters
    ----------
    planes : sequence of PlaneWall
        At least one wall (a box: :func:`box_walls`).
    material : Material or None
        Elastic constants (E_w, nu_w) of the walls; None: the grain material.
    restitution : float or None
        Grain-wall coefficient of restitution e_w in (0, 1] (LIGGGHTS' damping form beside eq. 5 of
        docs/physics.md; it also damps the wall's tangential spring); None: ``Effects.restitution``.
    friction : float or None
        Grain-wall Coulomb coefficient mu_w >= 0 (eq. 3). None or 0: frictionless walls, and
        the kernel compiles no wall-friction code.
    """

    planes: Sequence[PlaneWall]
    material: Material | None = None
    restitution: float | None = None
    friction: float | None = 0.0

    def __post_init__(self) -> None:
        try:
            planes = tuple(self.planes)
        except TypeError:
            raise ValueError(f"Walls.planes = {self.planes!r}: a sequence of PlaneWall is "
                             "required") from None
        if not planes:
            raise ValueError("Walls.planes = (): give at least one wall (or no Walls at all)")
        for k, plane in enumerate(planes):
            if not isinstance(plane, PlaneWall):
                raise ValueError(f"Walls.planes[{k}] = {plane!r}: a jkr_kernel.walls.PlaneWall "
                                 "is required")
        object.__setattr__(self, "planes", planes)
        if self.material is not None and not isinstance(self.material, Material):
            raise ValueError(f"Walls.material = {self.material!r}: a jkr_kernel.Material is "
                             "required")
        object.__setattr__(self, "restitution", _restitution(self.restitution))
        object.__setattr__(self, "friction", _friction(self.friction))

    def resolved(self, grain: Material, restitution: float | None) -> "Walls":
        """These walls with the defaults filled in: the grain material and the grain-grain
        ``restitution`` where none was given."""
        return Walls(self.planes, self.material or grain,
                     self.restitution if self.restitution is not None else restitution,
                     self.friction)

    @property
    def damped(self) -> bool:
        """Whether the grain-wall contacts have dashpots (e_w < 1)."""
        return self.restitution is not None and self.restitution < 1.0

    def e_star(self, grain: Material) -> float:
        """Grain-wall E* [Pa] (the walls' material, else the grain's)."""
        return wall_e_star(grain, self.material or grain)

    def contact_time(self, grain: Material, v: float) -> float:
        """Hertz grain-wall contact duration at impact speed v [s]: eq. 1 with R = r, M = m,
        tau = 2.87 (m^2 / (r E*^2 v))^(1/5), E* the grain-wall modulus."""
        if not (v > 0):
            raise ValueError(f"v = {v!r}: the contact time needs an impact speed > 0 m/s")
        return 2.87 * (grain.mass**2 / (grain.radius * self.e_star(grain)**2 * v)) ** 0.2

    def table(self, grain: Material) -> np.ndarray:
        """The kernel's wall table (see :func:`wall_table`)."""
        return wall_table(self.planes, grain, self.material or grain, self.restitution,
                          self.friction)

def box_walls(lo: Sequence[float], hi: Sequence[float],
              faces: Iterable[str] = ("floor", "x", "y")) -> tuple[PlaneWall, ...]:
    """Walls of an axis-aligned box [m]: ``faces`` from "floor" (z = lo_z), "ceiling"
    (z = hi_z), "x" (x = lo_x and x = hi_x), "y" (both y walls), as the scene language's
    ``container.walls``."""
    out = []
    for face in faces:
        if face == "floor":
            out.append(PlaneWall("z", lo[2], 1))
        elif face == "ceiling":
            out.append(PlaneWall("z", hi[2], -1))
        elif face in ("x", "y"):
            k = "xy".index(face)
            out += [PlaneWall(k, lo[k], 1), PlaneWall(k, hi[k], -1)]
        else:
            raise ValueError(f"box_walls: face {face!r} is not 'floor', 'ceiling', 'x' or 'y'")
    return tuple(out)


def wall_e_star(grain: Material, wall: Material) -> float:
    """Grain-wall E* [Pa]: 1/E* = (1 - nu^2)/E + (1 - nu_w^2)/E_w (docs/physics.md eq. 4)."""
    return 1.0 / ((1.0 - grain.poisson**2) / grain.youngs_modulus
                  + (1.0 - wall.poisson**2) / wall.youngs_modulus)


def wall_g_star(grain: Material, wall: Material) -> float:
    """Grain-wall G* [Pa] as LIGGGHTS' Geff: 1/G* = 2(2 - nu)(1 + nu)/E + 2(2 - nu_w)(1 + nu_w)/E_w
    (for two grains of one material this is the kernel's G/(2(2 - nu)))."""
    return 1.0 / (2.0 * (2.0 - grain.poisson) * (1.0 + grain.poisson) / grain.youngs_modulus
                  + 2.0 * (2.0 - wall.poisson) * (1.0 + wall.poisson) / wall.youngs_modulus)


def damping_beta(e: float | None) -> float:
    """beta = ln e / sqrt(ln^2 e + pi^2) (docs/physics.md, the Hertz form beside eq. 5); 0 for
    e = None or 1."""
    if e is None or e >= 1.0:
        return 0.0
    le = math.log(e)
    return le / math.sqrt(le * le + math.pi**2)


def wall_table(walls: Sequence[PlaneWall], grain: Material, wall: Material,
               restitution: float | None, friction: float) -> np.ndarray:
    """The (n_walls, NWPARAM) float table the compiled kernel reads (columns ``params.W_*``)."""
    tab = np.zeros((len(walls), P.NWPARAM))
    for k, w in enumerate(walls):
        tab[k, P.W_AXIS] = w.axis
        tab[k, P.W_SIDE] = w.side
        tab[k, P.W_POS] = w.position
        tab[k, P.W_ESTAR] = wall_e_star(grain, wall)
        tab[k, P.W_GSTAR] = wall_g_star(grain, wall)
        tab[k, P.W_BETA] = damping_beta(restitution)
        tab[k, P.W_MU] = friction
    return tab
