"""The time-step rule shared by every engine that integrates soft-sphere contacts.

Rule (documented default): ``dt = min(f_H * tau_H, f_R * t_R)`` with ``f_H = 1/20`` of the
Hertz contact time at the largest expected relative speed (the review's recommendation,
docs/physics.md eq. 1) and ``f_R = 0.1`` of the Rayleigh time (the level at which LIGGGHTS'
``fix check/timestep/gran`` starts to warn).  A user-given dt above ``f_H * tau_H`` is refused
unless the scene sets ``time.allow_large_dt``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import TimeStepError
from .contact_time import hertz_contact_time, rayleigh_time, wall_hertz_contact_time


@dataclass(frozen=True)
class Body:
    """One kind of grain (or a wall when ``radius`` is ``inf``) as the time-step rule sees it.

    Attributes: radius (m), density (kg/m^3), youngs_modulus (Pa, already softened), poisson_ratio.
    """

    radius: float
    density: float
    youngs_modulus: float
    poisson_ratio: float

    @property
    def is_wall(self) -> bool:
        """Walls are flat (infinite radius) and immovable."""
        return math.isinf(self.radius)


@dataclass(frozen=True)
class TimeStepChoice:
    """The chosen time step and the time scales it came from (all in s, speeds in m/s)."""

    dt: float
    tau_hertz: float
    t_rayleigh: float
    speed: float
    hertz_fraction: float
    rayleigh_fraction: float
    user_dt: bool
    #: which contact time dt is measured against: "hertz" (eq. 1) or "jkr" (t_c, §3)
    tau_kind: str = "hertz"
    tau_jkr: float | None = None

    @property
    def tau(self) -> float:
        """The reference contact time, s: tau_Hertz, or the JKR time t_c for JKR scenes."""
        return self.tau_jkr if self.tau_kind == "jkr" and self.tau_jkr else self.tau_hertz

    @property
    def dt_over_tau(self) -> float:
        """dt / tau (tau_Hertz of docs/physics.md eq. 1 at the largest expected speed, or t_c)."""
        return self.dt / self.tau

    @property
    def dt_over_rayleigh(self) -> float:
        """dt / t_Rayleigh."""
        return self.dt / self.t_rayleigh

    def as_dict(self) -> dict[str, float | bool]:
        """Plain data for result.json."""
        d = asdict(self)
        d["tau"] = self.tau
        d["dt_over_tau"] = self.dt_over_tau
        d["dt_over_rayleigh"] = self.dt_over_rayleigh
        return d


def shortest_hertz_time(bodies: list[Body], speed: float) -> float:
    """Smallest Hertz contact time over every grain-grain and grain-wall pairing, s."""
    grains = [b for b in bodies if not b.is_wall]
    walls = [b for b in bodies if b.is_wall]
    times = []
    for i, a in enumerate(grains):
        for b in grains[i:]:
            times.append(hertz_contact_time(a.radius, a.density, a.youngs_modulus, a.poisson_ratio,
                                            b.radius, b.density, b.youngs_modulus, b.poisson_ratio,
                                            speed))
        for w in walls:
            times.append(wall_hertz_contact_time(a.radius, a.density, a.youngs_modulus,
                                                 a.poisson_ratio, w.youngs_modulus,
                                                 w.poisson_ratio, speed))
    return min(times)


def shortest_rayleigh_time(bodies: list[Body]) -> float:
    """Smallest Rayleigh time over the grains, s."""
    return min(rayleigh_time(b.radius, b.density, b.youngs_modulus, b.poisson_ratio)
               for b in bodies if not b.is_wall)


def choose_time_step(bodies: list[Body], speed: float, *, dt: float | None = None,
                     hertz_fraction: float = 0.05, rayleigh_fraction: float = 0.1,
                     allow_large_dt: bool = False, field: str = "time.dt") -> TimeStepChoice:
    """Choose (or check) the time step.

    Parameters
    ----------
    bodies
        Grain kinds and walls, with the moduli the simulation will use (softened).
    speed
        Largest expected relative speed, m/s.
    dt
        A user time step, s, or ``None`` to take the default rule.
    hertz_fraction, rayleigh_fraction
        The fractions of the rule (see module docstring).
    allow_large_dt
        Accept a user dt above ``hertz_fraction * tau_Hertz``.

    Raises
    ------
    TimeStepError
        If the user dt exceeds the bound and ``allow_large_dt`` is false.
    """
    tau = shortest_hertz_time(bodies, speed)
    t_r = shortest_rayleigh_time(bodies)
    bound = hertz_fraction * tau
    if dt is None:
        chosen = min(bound, rayleigh_fraction * t_r)
    else:
        if dt > bound and not allow_large_dt:
            raise TimeStepError([(field, dt,
                                  f"above the stability bound {bound:.4g} s = {hertz_fraction:g} x "
                                  f"tau_Hertz ({tau:.4g} s at {speed:.4g} m/s, docs/physics.md eq. 1); "
                                  "lower it, or set time.allow_large_dt = true")])
        chosen = dt
    return TimeStepChoice(dt=chosen, tau_hertz=tau, t_rayleigh=t_r, speed=speed,
                          hertz_fraction=hertz_fraction, rayleigh_fraction=rayleigh_fraction,
                          user_dt=dt is not None)
