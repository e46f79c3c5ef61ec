"""Which contact effects a scene uses; each set selects a separately compiled kernel.

The kernel is specialised at compile time on the effect set (see ``codegen.py``): a scene
without rolling runs code that has no rolling branch, and its contact table has no rolling
columns.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .material import BREAKING_RULES, Material


def _bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool,)) and value not in (0, 1):
        raise ValueError(f"Effects.{name} = {value!r}: must be a bool")
    return bool(value)


@dataclass(frozen=True)
class Effects:
    """Contact effects switched on for a scene.

    Parameters
    ----------
    rolling, sliding, twisting : bool
        JKR mode: the Wada et al. (2007) rolling / sliding / twisting springs with their
        critical displacements. Hertz mode: ``sliding`` is the LIGGGHTS-style tangential
        history spring with Coulomb limit ``friction``; rolling and twisting are not offered.
    normal_damping : float or None
        JKR mode only: dimensionless damping ratio zeta of a normal dashpot
        F_d = -eta v_n with eta = 2 zeta sqrt(m* k_n0), k_n0 = dF/d(delta) at delta_0 =
        1.2 F_c/delta_0 (zeta = 1 critically damps the linearised equilibrium oscillation).
        None (or 0) compiles no damping code.
    restitution : float or None
        Hertz mode only: coefficient of restitution e in (0, 1]; the LIGGGHTS damping form
        gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R delta),
        beta = ln e / sqrt(ln^2 e + pi^2) (docs/physics.md, the Hertz form beside eq. 5), which
        reproduces e independently of the impact speed (eq. 5 with the Hertz k would not). The same beta damps the
        tangential spring (S_t = 8 G* sqrt(R delta)), as LIGGGHTS does. None or 1 -> no damping.
    friction : float
        Hertz mode: Coulomb coefficient mu (eq. 3), >= 0.
    hertz_mode : bool or None
        None: decided by the material (gamma == 0 -> Hertz). True forces Hertz contacts even for
        an adhesive material (gamma ignored); False with gamma == 0 is an error.
    breaking : {"displacement", "load"}
        JKR mode: where a stretched contact breaks. "displacement" (default, Wada et al. 2007):
        at delta = -delta_c, the end of the stable JKR branch (pull-off under displacement
        control). "load": at delta = -delta_p = -4^(-2/3) delta_0, the maximum tensile force
        F = -F_c (a = a0/4^(1/3), pull-off under load control), as LAMMPS GRANULAR's ``jkr``
        breaks a contact. A compile-time flag (its own kernel). Hertz mode: "displacement" only.
    """

    rolling: bool = True
    sliding: bool = True
    twisting: bool = True
    normal_damping: float | None = None
    restitution: float | None = None
    friction: float = 0.5
    hertz_mode: bool | None = None
    breaking: str = "displacement"

    def __post_init__(self) -> None:
        for name in ("rolling", "sliding", "twisting"):
            object.__setattr__(self, name, _bool(name, getattr(self, name)))
        if self.normal_damping is not None:
            z = float(self.normal_damping)
            if not (math.isfinite(z) and z >= 0.0):
                raise ValueError(f"Effects.normal_damping = {self.normal_damping!r}: must be a finite "
                                 "damping ratio >= 0 (or None)")
            object.__setattr__(self, "normal_damping", z)
        if self.restitution is not None:
            e = float(self.restitution)
            if not (math.isfinite(e) and 0.0 < e <= 1.0):
                raise ValueError(f"Effects.restitution = {self.restitution!r}: must lie in (0, 1]")
            object.__setattr__(self, "restitution", e)
        mu = float(self.friction)
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ValueError(f"Effects.friction = {self.friction!r}: must be a finite value >= 0")
        object.__setattr__(self, "friction", mu)
        if self.hertz_mode is not None:
            object.__setattr__(self, "hertz_mode", _bool("hertz_mode", self.hertz_mode))
        if self.breaking not in BREAKING_RULES:
            raise ValueError(f"Effects.breaking = {self.breaking!r}: must be one of "
                             + ", ".join(f"'{b}'" for b in BREAKING_RULES))

    @classmethod
    def hertz(cls, restitution: float | None = None, friction: float = 0.5,
              sliding: bool = True) -> "Effects":
        """Hertz contacts (LIGGGHTS-comparable): Coulomb friction and restitution damping."""
        return cls(rolling=False, sliding=sliding, twisting=False, restitution=restitution,
                   friction=friction, hertz_mode=True)

    @classmethod
    def normal_only(cls, normal_damping: float | None = None) -> "Effects":
        """JKR normal force only (no tangential springs)."""
        return cls(rolling=False, sliding=False, twisting=False, normal_damping=normal_damping)

    def resolve_hertz(self, material: Material) -> bool:
        """Return whether Hertz contacts are used for ``material``; validate the combination."""
        hertz = material.is_hertz if self.hertz_mode is None else self.hertz_mode
        if not hertz and material.is_hertz:
            raise ValueError("Effects.hertz_mode = False: the material has surface_energy = 0, "
                             "JKR contacts need gamma > 0")
        if hertz:
            if self.rolling or self.twisting:
                raise ValueError(f"Effects.rolling/twisting = {self.rolling}/{self.twisting}: "
                                 "Hertz mode offers only sliding friction; use Effects.hertz(...)")
            if self.normal_damping:
                raise ValueError(f"Effects.normal_damping = {self.normal_damping!r}: in Hertz mode "
                                 "damping is set by Effects.restitution")
            if self.breaking != "displacement":
                raise ValueError(f"Effects.breaking = {self.breaking!r}: a JKR breaking rule; "
                                 "Hertz contacts end when the overlap does")
        elif self.restitution is not None and self.restitution != 1.0:
            raise ValueError(f"Effects.restitution = {self.restitution!r}: only used in Hertz mode; "
                             "JKR scenes use normal_damping")
        return hertz

    def kernel_key(self, material: Material, gravity: bool, wall: bool = False,
                   wall_friction: bool = False, wall_damping: bool = False) -> "KernelSpec":
        """The compile-time specialisation key for this effect set (``wall``: plane walls,
        Hertz mode only; ``wall_friction``: their tangential history spring; ``wall_damping``:
        their dashpot, which needs the damping code even when grain pairs are elastic)."""
        hertz = self.resolve_hertz(material)
        if wall and not hertz:
            raise ValueError("walls: plane walls are offered in Hertz mode only (JKR walls are "
                             "not implemented)")
        if (wall_friction or wall_damping) and not wall:
            raise ValueError("wall_friction/wall_damping: the scene has no wall")
        if hertz:
            damping = (self.restitution is not None and self.restitution < 1.0) or wall_damping
            return KernelSpec(hertz=True, rolling=False, sliding=self.sliding, twisting=False,
                              damping=bool(damping), gravity=bool(gravity), wall=bool(wall),
                              wall_friction=bool(wall_friction))
        return KernelSpec(hertz=False, rolling=self.rolling, sliding=self.sliding,
                          twisting=self.twisting, damping=bool(self.normal_damping),
                          gravity=bool(gravity), load_breaking=self.breaking == "load")


@dataclass(frozen=True)
class KernelSpec:
    """Compile-time flags of one specialised kernel (one generated module per spec)."""

    hertz: bool
    rolling: bool
    sliding: bool
    twisting: bool
    damping: bool
    gravity: bool
    wall: bool = False      # Hertz plane walls (any number, axis-aligned; Hertz mode only)
    wall_friction: bool = False   # their tangential history spring (Coulomb wall friction)
    load_breaking: bool = False   # JKR contacts break at the load-controlled pull-off

    @property
    def key(self) -> str:
        """Short identifier, e.g. ``jkr_r1s1t1d0g0`` (``..._w1`` with walls, ``..._w1f1`` with
        frictional walls, ``..._bl`` with load-controlled breaking)."""
        b = lambda v: "1" if v else "0"  # noqa: E731
        return (("hertz" if self.hertz else "jkr") + f"_r{b(self.rolling)}s{b(self.sliding)}"
                f"t{b(self.twisting)}d{b(self.damping)}g{b(self.gravity)}"
                + ("_w1" if self.wall else "") + ("f1" if self.wall_friction else "")
                + ("_bl" if self.load_breaking else ""))

    @property
    def pointers(self) -> bool:
        """Contact pointers n1, n2 are stored (JKR rolling or sliding)."""
        return (not self.hertz) and (self.rolling or self.sliding)

    @property
    def history(self) -> bool:
        """Hertz tangential history vector is stored."""
        return self.hertz and self.sliding

    @property
    def torques(self) -> bool:
        """Any torque-producing effect."""
        return self.rolling or self.sliding or self.twisting or self.wall_friction

    def wall_layout(self) -> dict[str, int]:
        """Column offsets of the per-grain wall state, one block of 'WC' columns per wall.

        Columns: normal dashpot force along the wall normal at the last evaluation (1) and its
        booked work (1); with wall friction also the history xi (3), the tangential dashpot
        force (3) and its torque (3) at the last evaluation, the booked sliding dissipation (1),
        the spring energy lost at separation (1) and an in-contact flag (1).
        """
        cols = {"FD": 0, "DD": 1}
        c = 2
        if self.wall_friction:
            for name, width in (("XI", 3), ("FT", 3), ("TT", 3), ("DS", 1), ("EB", 1),
                                ("IN", 1)):
                cols[name] = c
                c += width
        cols["WC"] = c
        return cols

    def layout(self) -> dict[str, int]:
        """Column offsets of the per-contact float table for this spec; 'NC' is the width.

        Columns: force on grain i (3); JKR contact-radius root y = sqrt(a/a0) of the last
        evaluation (1, warm start of the solve); torques on i and j (3+3) if any tangential effect;
        pointers n1, n2 (3+3) if JKR rolling/sliding; twist angle (1); Hertz shear history (3);
        normal damping force on i at the last evaluation (3, with damping); energy booked at
        breaking (1) and at formation (1); per-channel dissipation accumulators (1 each).
        Disabled effects have no columns at all.
        """
        cols: dict[str, int] = {}
        c = 0

        def add(name: str, width: int) -> None:
            nonlocal c
            cols[name] = c
            c += width

        add("F", 3)
        if not self.hertz:
            add("Y", 1)
        if self.torques:
            add("TI", 3)
            add("TJ", 3)
        if self.pointers:
            add("N1", 3)
            add("N2", 3)
        if self.twisting:
            add("PHI", 1)
        if self.history:
            add("XI", 3)
        if self.damping:
            add("FD", 3)
        if self.damping and self.history:
            add("FT", 3)     # Hertz tangential damping force on j
            add("TT", 3)     # and its torque (the same on i and j)
        add("EBRK", 1)
        add("DF", 1)
        if self.rolling:
            add("DR", 1)
        if self.sliding:
            add("DS", 1)
        if self.twisting:
            add("DT", 1)
        if self.damping:
            add("DD", 1)
        cols["NC"] = c
        return cols
