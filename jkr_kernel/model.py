"""The contact model of a simulation: grain material, contact effects, Hertz or JKR mode and
gravity, and the kernel's parameter vector built from them."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import params as P
from .contact_jkr import jkr_equilibrium_stiffness
from .effects import Effects, KernelSpec
from .material import Material
from .walls import Walls


def _gravity(gravity: Any) -> np.ndarray | None:
    if gravity is None:
        return None
    g = np.array(gravity, dtype=np.float64).reshape(-1)
    if g.shape != (3,) or not np.isfinite(g).all():
        raise ValueError(f"gravity = {gravity!r}: a finite 3-vector [m/s^2] is required")
    return g if g.any() else None


@dataclass(frozen=True)
class ContactModel:
    """Grain material, contact effects, contact mode (``hertz``: True for Hertz, False for
    JKR contacts) and gravity [m/s^2] (None: no gravity code is compiled)."""

    material: Material
    effects: Effects
    hertz: bool
    gravity: np.ndarray | None

    @classmethod
    def build(cls, material: Any, effects: Any, gravity: Any) -> "ContactModel":
        """Validated model; ``effects`` None means ``Effects()``, a zero gravity means none."""
        if not isinstance(material, Material):
            raise ValueError(f"material = {material!r}: a jkr_kernel.Material is required")
        effects = Effects() if effects is None else effects
        if not isinstance(effects, Effects):
            raise ValueError(f"effects = {effects!r}: a jkr_kernel.Effects is required")
        return cls(material, effects, effects.resolve_hertz(material), _gravity(gravity))

    def kernel_spec(self, walls: Walls | None) -> KernelSpec:
        """The compile-time effect set of this model with these (resolved) walls."""
        return self.effects.kernel_key(self.material, gravity=self.gravity is not None,
                                       wall=walls is not None,
                                       wall_friction=walls is not None and walls.friction > 0.0,
                                       wall_damping=walls is not None and walls.damped)

    def kernel_params(self, dt: float, skin: float, max_overlap: float) -> np.ndarray:
        """The kernel's parameter vector (indices ``params.P_*``) for time step dt [s],
        neighbour skin [m] and interpenetration limit max_overlap [m]."""
        m = self.material
        prm = np.zeros(P.NPARAM)
        prm[P.P_RADIUS] = m.radius
        prm[P.P_MASS] = m.mass
        prm[P.P_INERTIA] = m.moment_of_inertia
        prm[P.P_DT] = dt
        prm[P.P_RED_R] = m.reduced_radius
        prm[P.P_RED_M] = m.reduced_mass
        prm[P.P_ESTAR] = m.e_star
        prm[P.P_GSTAR] = m.g_star
        prm[P.P_MU] = self.effects.friction
        if not self.hertz:
            self._jkr_params(prm)
        elif self.effects.restitution is not None and self.effects.restitution < 1.0:
            le = math.log(self.effects.restitution)
            prm[P.P_BETA] = le / math.sqrt(le * le + math.pi**2)
        if self.gravity is not None:
            prm[P.P_GX], prm[P.P_GY], prm[P.P_GZ] = self.gravity
        prm[P.P_HALF_SKIN2] = (0.5 * skin) ** 2
        prm[P.P_CUTOFF] = 2.0 * m.radius + skin
        prm[P.P_FORM] = 2.0 * m.radius
        prm[P.P_MAX_OVERLAP] = max_overlap
        return prm

    def _jkr_params(self, prm: np.ndarray) -> None:
        m = self.material
        prm[P.P_FC] = m.f_c
        prm[P.P_DELTA0] = m.delta_0
        prm[P.P_DELTAC] = m.delta_c
        prm[P.P_KR] = m.k_roll
        prm[P.P_KS] = m.k_slide
        prm[P.P_KT] = m.k_twist
        prm[P.P_XIR2] = m.xi_crit**2
        prm[P.P_XIS2] = m.xi_slide_crit**2
        prm[P.P_PHIC] = m.phi_twist_crit
        if self.effects.normal_damping:
            k_n0 = jkr_equilibrium_stiffness(m.f_c, m.delta_0)
            prm[P.P_ETA] = 2.0 * self.effects.normal_damping * math.sqrt(m.reduced_mass * k_n0)
