"""Pre-run checks: can this scene give its headline metric at all?

A scene can be valid and still be unable to give the number it is run for: a bed too shallow
for a bulk porosity window, a crater box narrower than the expected crater, a penetration bed
shallower than the projectile's stopping depth.  These checks estimate the support the
analysis will have, from the scene alone, before anything runs:

* **bed**: expected height H = N <v_grain> / (Lx Ly phi_guess) (``grains.packing_guess``; or
  ``grains.fill_height``); the bulk window keeps ``WINDOW_MARGIN_DIAMETERS`` from floor,
  surface and side walls; expected grains in it = window volume x phi_guess / <v_grain>.
  Flagged below the analysis' minimum height or grain count
  (:mod:`orchestrator.post.bed`).
* **impact**: the gravity-regime pi-scaling crater radius R (Housen & Holsapple 2011, sand
  constants, :func:`orchestrator.physics.ejecta.crater_radius_gravity`, target bulk density
  phi_guess x grain density): flagged when the excavation zone n2 R (n2 = 1.3, where the
  ejecta launch zone ends) does not fit inside the analysed disc (half the smaller box edge
  minus a grain diameter, less the aim offset), or when R is narrower than the rings the
  crater profile needs (``MIN_CRATER_RINGS`` grain diameters).
* **penetration**: the inertial stopping length L = (8/3) R (rho_p / rho_t) / C_D (from
  m dv/dx = -1/2 C_D rho_t S v, the speed falls by e over L), with C_D =
  :data:`EXPECTED_DRAG_COEFFICIENT`; flagged when the expected bed is shallower than L plus one
  projectile diameter of grains below the stopped projectile.

:func:`support_problems` returns ``(field, value, reason)`` triples like validation.
:func:`check_support` is the validation hook: it warns (:class:`SupportWarning`) or, inside
:func:`strict_support`, returns the problems for validation to refuse the scene with.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import warnings
from collections.abc import Iterator

from .materials import library
from .model import BedScene, ImpactScene, PenetrationScene, SceneModel

#: Drag coefficient assumed for the stopping depth: the review's C_D ~ 1 (the project's own
#: fits at D/d = 10 give 3.5 with b = 0, which stops the sphere 3.5x sooner: 1 is the cautious
#: choice).
EXPECTED_DRAG_COEFFICIENT = 1.0

_STRICT: contextvars.ContextVar[bool] = contextvars.ContextVar("strict_support", default=False)

Problem = tuple[str, object, str]


class SupportWarning(UserWarning):
    """A scene that validates but is not expected to support its headline metric."""


@contextlib.contextmanager
def strict_support() -> Iterator[None]:
    """Inside this context, scenes that cannot support their headline metric are refused
    (validation raises :class:`~orchestrator.errors.SceneError`) instead of warned about."""
    token = _STRICT.set(True)
    try:
        yield
    finally:
        _STRICT.reset(token)


def _density(scene: SceneModel, name: str) -> float:
    return (scene.materials[name] if name in scene.materials else library()[name]).density


def expected_bed_height(bed: BedScene) -> float:
    """Settled bed height expected from the grain count and ``grains.packing_guess``, m."""
    g = bed.grains
    if g.fill_height is not None:
        return float(g.fill_height)
    lx, ly, _ = bed.container.size
    return float(g.count) * g.mean_volume / (lx * ly * g.packing_guess)


def bed_support_problems(bed: BedScene, prefix: str = "") -> list[Problem]:
    from ..post.bed import MIN_WINDOW_GRAINS, MIN_WINDOW_HEIGHT_DIAMETERS, WINDOW_MARGIN_DIAMETERS

    g, c = bed.grains, bed.container
    d = 2.0 * max(g.radii)
    margin = WINDOW_MARGIN_DIAMETERS * d
    height = expected_bed_height(bed)
    lx, ly, _ = c.size
    wx = lx - (2 * margin if "x" in c.walls else 0.0)
    wy = ly - (2 * margin if "y" in c.walls else 0.0)
    wz = height - 2 * margin
    grains = max(wx, 0.0) * max(wy, 0.0) * max(wz, 0.0) * g.packing_guess / g.mean_volume
    field = f"{prefix}grains.count" if g.count is not None else f"{prefix}grains.fill_height"
    value = g.count if g.count is not None else g.fill_height
    head = (f"the bed is expected to settle {height * 1e3:.3g} mm high (packing_guess "
            f"{g.packing_guess:g}): its bulk porosity window ({WINDOW_MARGIN_DIAMETERS:g} d from "
            "walls, floor and surface) ")
    if wx <= 0 or wy <= 0:
        return [("container.hi", list(c.hi), f"the box is narrower than the {2 * margin * 1e3:.3g}"
                 " mm the bulk porosity window keeps from two side walls: porosity and "
                 "coordination will be missing")]
    if wz < MIN_WINDOW_HEIGHT_DIAMETERS * d:
        return [(field, value, head + f"would be {wz / d:.2g} d high, below the "
                 f"{MIN_WINDOW_HEIGHT_DIAMETERS:g} d minimum: porosity and coordination will "
                 f"be missing (a bed at least {(MIN_WINDOW_HEIGHT_DIAMETERS * d + 2 * margin) * 1e3:.3g}"
                 " mm high is needed)")]
    if grains < MIN_WINDOW_GRAINS:
        return [(field, value, head + f"would hold about {grains:.0f} grains, below the "
                 f"{MIN_WINDOW_GRAINS} minimum: porosity and coordination will be missing "
                 "(pour more grains or widen the box)")]
    return []


def expected_crater_radius(scene: ImpactScene, bed: BedScene) -> float:
    """Gravity-regime pi-scaling crater radius for the scene's projectile and bed, m."""
    from ..physics.ejecta import crater_radius_gravity

    p = scene.projectile
    rho_t = bed.grains.packing_guess * _density(bed, bed.grains.material)
    return crater_radius_gravity(p.radius, p.speed, _density(scene, p.material), rho_t,
                                 scene.gravity.magnitude)


def impact_support_problems(scene: ImpactScene, bed: BedScene) -> list[Problem]:
    from ..physics.ejecta import SAND
    from ..post.crater import MIN_CRATER_RINGS

    R = expected_crater_radius(scene, bed)
    d = 2.0 * max(bed.grains.radii)
    lx, ly, _ = bed.container.size
    room = 0.5 * min(lx, ly) - d - max(abs(a) for a in scene.projectile.aim)
    probs: list[Problem] = []
    if SAND.n2 * R > room:
        probs.append(("bed.scene", scene.bed.scene,
                      f"the expected crater (pi-scaling R = {R * 1e3:.3g} mm, excavation to "
                      f"{SAND.n2:g} R = {SAND.n2 * R * 1e3:.3g} mm) does not fit in the analysed "
                      f"disc of radius {room * 1e3:.3g} mm: the crater radius will be missing or a "
                      "lower bound (use a wider bed or a smaller or slower projectile)"))
    if R < MIN_CRATER_RINGS * d:
        probs.append(("projectile.radius", scene.projectile.radius,
                      f"the expected crater (pi-scaling R = {R * 1e3:.3g} mm) is narrower than "
                      f"{MIN_CRATER_RINGS:g} grain diameters ({MIN_CRATER_RINGS * d * 1e3:.3g} mm): "
                      "the profile cannot resolve it"))
    return probs


def expected_stopping_depth(scene: PenetrationScene, bed: BedScene,
                            drag_coefficient: float = EXPECTED_DRAG_COEFFICIENT) -> float:
    """Inertial stopping length L = (8/3) R (rho_p / rho_t) / C_D, m."""
    p = scene.projectile
    rho_t = bed.grains.packing_guess * _density(bed, bed.grains.material)
    return 8.0 / 3.0 * p.radius * _density(scene, p.material) / rho_t / drag_coefficient


def penetration_support_problems(scene: PenetrationScene, bed: BedScene) -> list[Problem]:
    L = expected_stopping_depth(scene, bed)
    height = expected_bed_height(bed)
    need = L + 2.0 * scene.projectile.radius
    if height >= need:
        return []
    return [("bed.scene", scene.bed.scene,
             f"the bed is expected to be {height * 1e3:.3g} mm deep, shallower than the "
             f"projectile's stopping length L = (8/3) R rho_p/rho_t / C_D = {L * 1e3:.3g} mm "
             f"(C_D = {EXPECTED_DRAG_COEFFICIENT:g}) plus one projectile diameter "
             f"({need * 1e3:.3g} mm): the sphere will feel the floor and the drag fit will not "
             "describe the bulk")]


def support_problems(scene: SceneModel, deps: dict[str, SceneModel]) -> list[Problem]:
    """Why the scene is not expected to support its headline metric (empty when it is): its
    kind's :meth:`~orchestrator.scene.kind.SceneKind.support_problems`.  ``deps``: the scenes it
    starts from (``{"bed": ...}`` for an impact), as validation loaded them."""
    from .kind import kind_of

    return kind_of(scene).support_problems(scene, deps)


def support_warnings(scene: SceneModel, deps: dict[str, SceneModel]) -> list[str]:
    """:func:`support_problems` as warning lines (``field = value: reason``), for result.json."""
    return [f"before the run: {f} = {v!r}: {r}" for f, v, r in support_problems(scene, deps)]


def check_support(scene: SceneModel, deps: dict[str, SceneModel]) -> list[Problem]:
    """The validation hook: the problems to refuse the scene with under :func:`strict_support`;
    otherwise each is issued as a :class:`SupportWarning` and none is returned."""
    probs = support_problems(scene, deps)
    if _STRICT.get():
        return probs
    for f, v, r in probs:
        # one place of issue: Python shows each distinct message once per process
        warnings.warn(f"{f} = {v!r}: {r}", SupportWarning, stacklevel=1)
    return []


def brief_support_warnings() -> None:
    """Show :class:`SupportWarning` as one ``warning: ...`` line on stderr (the command line
    and campaign workers call this); every other warning is shown as Python shows it."""
    import sys

    python_show = warnings.showwarning
    if getattr(python_show, "_brief_support", False):
        return

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, SupportWarning):
            print(f"warning: {message}", file=sys.stderr if file is None else file)
        else:
            python_show(message, category, filename, lineno, file, line)

    show._brief_support = True  # type: ignore[attr-defined]
    warnings.showwarning = show
