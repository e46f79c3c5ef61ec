"""Grain material and the derived JKR / Wada et al. (2007) contact constants.

All grains of a simulation share one material (monodisperse spheres). Reduced quantities
are those of two identical grains: R = r/2 (reduced radius), m* = m/2 (reduced mass),
1/E* = 2 (1 - nu^2)/E, G* = G / (2 (2 - nu)) with G = E / (2 (1 + nu)).

Equation numbers ("eq. N") are those of the project's physics reference, docs/physics.md (the
review's numbering). Constants are those of its JKR section, "as both public Wada-model codes
implement them"
(Seizinger's DustSimulation `Simulation::setMaterialConstants`, Wada et al. 2007 ApJ 661, 320).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

# Normalised JKR constants (see contact_jkr.py for the derivation).
#: sqrt(a/a0) at the pull-off edge, a = a0 (1/6)^(2/3)
Y_CRIT: float = 6.0 ** (-1.0 / 3.0)
#: delta_c / delta_0 = 3 / (2 * 6^(1/3)) = 0.8255 (docs/physics.md, JKR constants: 0.825)
DELTA_C_OVER_DELTA_0: float = 1.5 * Y_CRIT


def _u_hat(y: float) -> float:
    """Antiderivative of F dδ in units of 4 F_c δ_0, as a function of y = sqrt(a/a0)."""
    return 1.2 * y**10 - 2.0 * y**7 + 0.5 * y**4


#: y at touching (δ = 0): 3 y^4 = 2 y
Y_TOUCH: float = (2.0 / 3.0) ** (1.0 / 3.0)
#: U(-δc) - U(δ0) in units of F_c δ_c: the well depth, = 1.5426 (eq. 10 quotes 1.54)
WELL_DEPTH_FC_DC: float = 4.0 * (_u_hat(Y_CRIT) - _u_hat(1.0)) / DELTA_C_OVER_DELTA_0
#: U(-δc) - U(0) in units of F_c δ_c: energy lost in one touch (δ=0) -> break (δ=-δc) cycle, = 0.9355
CYCLE_LOSS_FC_DC: float = 4.0 * (_u_hat(Y_CRIT) - _u_hat(Y_TOUCH)) / DELTA_C_OVER_DELTA_0
#: sqrt(a/a0) at the load-controlled pull-off, a = a0 / 4^(1/3), where F = -F_c (the maximum
#: tensile force of eq. 8)
Y_PULL: float = 4.0 ** (-1.0 / 6.0)
#: δ_p / δ_0 = 4^(-2/3) = 0.3969: the stretch of the load-controlled pull-off (eq. 9 at Y_PULL)
DELTA_P_OVER_DELTA_0: float = 4.0 ** (-2.0 / 3.0)
#: U(-δp) - U(0) in units of F_c δ_c: the loss of a touch -> load-controlled pull-off cycle, = 0.4620
CYCLE_LOSS_LOAD_FC_DC: float = 4.0 * (_u_hat(Y_PULL) - _u_hat(Y_TOUCH)) / DELTA_C_OVER_DELTA_0
#: The breaking criteria of ``Effects.breaking``
BREAKING_RULES: tuple[str, ...] = ("displacement", "load")


def _check(name: str, value: Any, ok: bool, reason: str) -> None:
    if not ok:
        raise ValueError(f"Material.{name} = {value!r}: {reason}")


def _breaking_rule(breaking: str) -> str:
    if breaking not in BREAKING_RULES:
        raise ValueError(f"breaking = {breaking!r}: must be one of {', '.join(BREAKING_RULES)}")
    return breaking


def _finite_number(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Material.{name} = {value!r}: must be a real number") from None
    _check(name, value, math.isfinite(v), "must be finite")
    return v


@dataclass(frozen=True)
class Material:
    """Material of identical spherical grains (SI units).

    Parameters
    ----------
    radius : float
        Grain radius r [m], > 0.
    density : float
        Bulk density rho [kg/m^3], > 0.
    youngs_modulus : float
        Young's modulus E [Pa], > 0.
    poisson : float
        Poisson ratio nu, in (-1, 0.5).
    surface_energy : float
        Surface energy gamma [J/m^2], >= 0. gamma = 0 selects the Hertz mode (no adhesion).
    xi_crit : float
        Critical rolling displacement xi_crit [m] (Wada et al. 2007: 8 Angstrom), > 0.
    name : str
        Free label.

    Notes
    -----
    Derived constants (docs/physics.md, JKR constants, R reduced radius):
    a0 = (9 pi gamma R^2 / E*)^(1/3); F_c = 3 pi gamma R; delta_0 = a0^2/(3R);
    delta_c = a0^2 / (2 6^(1/3) R); k_r = 4 F_c / R; k_s = 8 G* a0; k_t = (16/3)(G/2) a0^3;
    critical sliding displacement (2 - nu) a0 / (16 pi); critical twisting angle 1/(16 pi).
    """

    radius: float
    density: float
    youngs_modulus: float
    poisson: float
    surface_energy: float
    xi_crit: float = 8e-10
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        r = _finite_number("radius", self.radius)
        _check("radius", self.radius, r > 0, "grain radius must be > 0 m")
        rho = _finite_number("density", self.density)
        _check("density", self.density, rho > 0, "density must be > 0 kg/m^3")
        e = _finite_number("youngs_modulus", self.youngs_modulus)
        _check("youngs_modulus", self.youngs_modulus, e > 0, "Young's modulus must be > 0 Pa")
        nu = _finite_number("poisson", self.poisson)
        _check("poisson", self.poisson, -1.0 < nu < 0.5, "Poisson ratio must lie in (-1, 0.5)")
        g = _finite_number("surface_energy", self.surface_energy)
        _check("surface_energy", self.surface_energy, g >= 0,
               "surface energy must be >= 0 J/m^2 (0 selects Hertz mode)")
        xi = _finite_number("xi_crit", self.xi_crit)
        _check("xi_crit", self.xi_crit, xi > 0, "critical rolling displacement must be > 0 m")
        for k, v in (("radius", r), ("density", rho), ("youngs_modulus", e), ("poisson", nu),
                     ("surface_energy", g), ("xi_crit", xi)):
            object.__setattr__(self, k, v)

    # ------------------------------------------------------------------ presets
    @classmethod
    def ice(cls, radius: float = 1e-7, **kw: Any) -> "Material":
        """Water ice (docs/physics.md): E = 7 GPa, gamma = 0.1 J/m^2, rho = 1000, nu = 0.25."""
        return cls(radius=radius, density=1000.0, youngs_modulus=7e9, poisson=0.25,
                   surface_energy=0.1, name=kw.pop("name", "ice"), **kw)

    @classmethod
    def silicate(cls, radius: float = 1e-7, **kw: Any) -> "Material":
        """Silicate (docs/physics.md): E = 54 GPa, gamma = 0.025 J/m^2, rho = 2650, nu = 0.17."""
        return cls(radius=radius, density=2650.0, youngs_modulus=54e9, poisson=0.17,
                   surface_energy=0.025, name=kw.pop("name", "silicate"), **kw)

    # ------------------------------------------------------------------ grain
    @property
    def is_hertz(self) -> bool:
        """True when gamma == 0 (no adhesion: Hertz contacts)."""
        return self.surface_energy == 0.0

    @property
    def mass(self) -> float:
        """Grain mass m = 4/3 pi r^3 rho [kg]."""
        return 4.0 / 3.0 * math.pi * self.radius**3 * self.density

    @property
    def moment_of_inertia(self) -> float:
        """Solid-sphere moment of inertia I = 2/5 m r^2 [kg m^2]."""
        return 0.4 * self.mass * self.radius**2

    @property
    def reduced_radius(self) -> float:
        """R = r1 r2 / (r1 + r2) = r/2 [m]."""
        return 0.5 * self.radius

    @property
    def reduced_mass(self) -> float:
        """m* = m/2 [kg]."""
        return 0.5 * self.mass

    @property
    def e_star(self) -> float:
        """E* with 1/E* = (1-nu^2)/E + (1-nu^2)/E [Pa] (docs/physics.md eq. 4)."""
        return self.youngs_modulus / (2.0 * (1.0 - self.poisson**2))

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson))

    @property
    def g_star(self) -> float:
        """G* = G / (2 (2 - nu)) [Pa] (docs/physics.md, JKR constants; LIGGGHTS' 1/G* =
        2 (2-nu)(1+nu)/E summed)."""
        return self.shear_modulus / (2.0 * (2.0 - self.poisson))

    # ------------------------------------------------------------------ JKR
    def _need_jkr(self, what: str) -> None:
        if self.is_hertz:
            raise ValueError(f"Material.surface_energy = 0.0: {what} is undefined in Hertz mode")

    @property
    def a0(self) -> float:
        """Equilibrium contact radius a0 = (9 pi gamma R^2 / E*)^(1/3) [m]."""
        self._need_jkr("a0")
        return (9.0 * math.pi * self.surface_energy * self.reduced_radius**2 / self.e_star) ** (1.0 / 3.0)

    @property
    def f_c(self) -> float:
        """Maximum pull-off force F_c = 3 pi gamma R [N]."""
        self._need_jkr("F_c")
        return 3.0 * math.pi * self.surface_energy * self.reduced_radius

    @property
    def delta_0(self) -> float:
        """Equilibrium compression delta_0 = a0^2 / (3 R) [m]."""
        return self.a0**2 / (3.0 * self.reduced_radius)

    @property
    def delta_c(self) -> float:
        """Critical (breaking) stretch delta_c = a0^2/(2 6^(1/3) R) = 0.8255 delta_0 [m]."""
        return self.a0**2 / (2.0 * 6.0 ** (1.0 / 3.0) * self.reduced_radius)

    @property
    def k_roll(self) -> float:
        """Rolling stiffness k_r = 4 F_c / R [N/m]."""
        return 4.0 * self.f_c / self.reduced_radius

    @property
    def k_slide(self) -> float:
        """Sliding stiffness k_s = 8 G* a0 [N/m]."""
        return 8.0 * self.g_star * self.a0

    @property
    def k_twist(self) -> float:
        """Twisting stiffness k_t = (16/3) (G/2) a0^3 [N m]."""
        return 16.0 / 3.0 * 0.5 * self.shear_modulus * self.a0**3

    @property
    def xi_slide_crit(self) -> float:
        """Critical sliding displacement (2 - nu) a0 / (16 pi) [m]."""
        return (2.0 - self.poisson) * self.a0 / (16.0 * math.pi)

    @property
    def phi_twist_crit(self) -> float:
        """Critical twisting angle 1/(16 pi) [rad]."""
        return 1.0 / (16.0 * math.pi)

    @property
    def e_break(self) -> float:
        """E_break = 1.54 F_c delta_c [J] (eq. 10), energy to separate a contact from delta_0."""
        return 1.54 * self.f_c * self.delta_c

    @property
    def e_well(self) -> float:
        """Exact U(-delta_c) - U(delta_0) = 1.5426 F_c delta_c [J] (what eq. 10 rounds)."""
        return WELL_DEPTH_FC_DC * self.f_c * self.delta_c

    @property
    def e_cycle(self) -> float:
        """U(-delta_c) - U(0) = 0.9355 F_c delta_c [J]: kinetic energy lost by a contact made at
        touching (delta = 0) and broken at -delta_c. This is the head-on sticking energy of the
        model (Seizinger's `main_normal_interaction.cpp` prints the same quantity)."""
        return CYCLE_LOSS_FC_DC * self.f_c * self.delta_c

    @property
    def delta_pull(self) -> float:
        """Stretch of the load-controlled pull-off delta_p = 4^(-2/3) delta_0 = 0.4807 delta_c [m]
        (a = a0/4^(1/3), F = -F_c; where ``Effects(breaking="load")`` breaks a contact)."""
        return DELTA_P_OVER_DELTA_0 * self.delta_0

    @property
    def e_cycle_load(self) -> float:
        """U(-delta_p) - U(0) = 0.4620 F_c delta_c [J]: kinetic energy lost by a contact made at
        touching and broken at the load-controlled pull-off (``Effects(breaking="load")``)."""
        return CYCLE_LOSS_LOAD_FC_DC * self.f_c * self.delta_c

    def breaking_stretch(self, breaking: str = "displacement") -> float:
        """The stretch [m] beyond which a contact breaks: delta_c ("displacement", Wada et al.
        2007) or delta_p ("load", the load-controlled pull-off)."""
        return self.delta_c if _breaking_rule(breaking) == "displacement" else self.delta_pull

    def cycle_loss(self, breaking: str = "displacement") -> float:
        """The head-on collision's loss [J] under a breaking rule: ``e_cycle`` or
        ``e_cycle_load``; (1/2) m* v^2 below it sticks (without damping)."""
        return self.e_cycle if _breaking_rule(breaking) == "displacement" else self.e_cycle_load

    @property
    def e_roll(self) -> float:
        """E_roll = 6 pi^2 gamma r xi_crit = 12 pi^2 gamma R xi_crit [J] (eq. 11, r grain radius,
        R reduced radius; energy to roll a contact by 90 degrees)."""
        return 6.0 * math.pi**2 * self.surface_energy * self.radius * self.xi_crit

    @property
    def jkr_time(self) -> float:
        """JKR time t_c = sqrt(m delta_c / F_c) [s], m the grain mass (docs/physics.md, Wada
        2007)."""
        return math.sqrt(self.mass * self.delta_c / self.f_c)

    def summary(self) -> dict[str, float]:
        """All derived constants as a dict (SI)."""
        out: dict[str, float] = {
            "radius": self.radius, "mass": self.mass, "moment_of_inertia": self.moment_of_inertia,
            "e_star": self.e_star, "g_star": self.g_star, "shear_modulus": self.shear_modulus,
        }
        if not self.is_hertz:
            for k in ("a0", "f_c", "delta_0", "delta_c", "k_roll", "k_slide", "k_twist",
                      "xi_slide_crit", "phi_twist_crit", "e_break", "e_well", "e_cycle",
                      "delta_pull", "e_cycle_load", "e_roll", "jkr_time"):
                out[k] = getattr(self, k)
        return out
