"""Observables of an accuracy sweep: a name, how to read it from a Result, its unit, and how
its error against the reference is measured.

An observable is registered once and can then be named on the command line
(``--observable NAME``)::

    from orchestrator.accuracy.observables import Observable, register_observable

    register_observable(Observable(
        name="sticking_threshold", metric="sticking_speed_m_s", unit="m/s", error="relative",
        kinds=("pair",), engines=("jkr",),
        description="highest speed at which two dust grains stick"))

``metric`` is either the key of a number in ``Result.metrics`` or a function
``Result -> float | None`` for observables that need more than one metric.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

from ..api import Result
from ..scene.model import SceneModel

MetricReader = Callable[[Result], "float | None"]
ErrorKind = Literal["relative", "absolute"]


@dataclass(frozen=True)
class Observable:
    """One quantity whose accuracy a sweep measures.

    Attributes
    ----------
    name : str
        The name used on the command line and in tables.
    metric : str or callable
        Key in ``Result.metrics`` or a function of the Result returning the value (or None).
    unit : str
        SI unit of the value (``"-"`` for dimensionless).
    error : {"relative", "absolute"}
        ``relative``: ``|x - x_ref| / |x_ref|`` (dimensionless); ``absolute``: ``|x - x_ref|``
        in the observable's unit.
    kinds : tuple of str
        Scene kinds that produce it.
    engines : tuple of str or None
        Engines that produce it (None: any engine).
    description : str
        One line for ``--help`` and the README.
    exact : callable or None
        ``scene -> float | None``: the value the physics should give, where one is known
        (the input restitution of a pair); the table then also shows the error against it.
    """

    name: str
    metric: str | MetricReader
    unit: str
    error: ErrorKind
    kinds: tuple[str, ...]
    description: str
    engines: tuple[str, ...] | None = None
    exact: Callable[[SceneModel], "float | None"] | None = None

    def value(self, result: Result) -> float | None:
        """The observable's value in a finished Result, or None when missing or not finite."""
        if callable(self.metric):
            raw = self.metric(result)
        else:
            raw = result.metrics.get(self.metric)
        if raw is None or isinstance(raw, bool) or not isinstance(raw, (int, float)):
            return None
        x = float(raw)
        return x if math.isfinite(x) else None

    def error_of(self, value: float | None, reference: float | None) -> float:
        """Error of ``value`` against ``reference`` (NaN when either is missing).

        Relative errors are dimensionless; absolute errors carry :attr:`unit`.
        """
        if value is None or reference is None:
            return math.nan
        diff = abs(value - reference)
        if self.error == "absolute":
            return diff
        return diff / abs(reference) if reference != 0 else (0.0 if diff == 0 else math.inf)

    @property
    def error_unit(self) -> str:
        """Unit of :meth:`error_of` (``"-"`` for relative errors)."""
        return "-" if self.error == "relative" else self.unit

    def applies_to(self, kind: str, engine: str) -> bool:
        """Whether a scene of ``kind`` run on ``engine`` produces this observable."""
        return kind in self.kinds and (self.engines is None or engine in self.engines)


_REGISTRY: dict[str, Observable] = {}


def register_observable(obs: Observable, *, replace: bool = False) -> Observable:
    """Add an observable to the registry (``replace=True`` to redefine one)."""
    if obs.name in _REGISTRY and not replace:
        raise ValueError(f"observable {obs.name!r} is already registered")
    if obs.error not in ("relative", "absolute"):
        raise ValueError(f"observable {obs.name!r}: error must be 'relative' or 'absolute', "
                         f"not {obs.error!r}")
    _REGISTRY[obs.name] = obs
    return obs


def get_observable(name: str) -> Observable:
    """The registered observable called ``name`` (KeyError lists the known ones)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown observable {name!r}; known: {', '.join(sorted(_REGISTRY))}") from None


def known_observables() -> list[Observable]:
    """Every registered observable, sorted by name."""
    return [_REGISTRY[n] for n in sorted(_REGISTRY)]


def observables_for(kind: str, engine: str) -> list[Observable]:
    """The observables a scene of ``kind`` on ``engine`` produces."""
    return [o for o in known_observables() if o.applies_to(kind, engine)]


# --- the LIGGGHTS scenes' observables ------------------------------------------------------
def _input_restitution(scene: SceneModel) -> float | None:
    """LIGGGHTS' Hertz damping reproduces the input e exactly (docs/physics.md §1), unless a
    per-pair value applies."""
    return None if scene.contact.pairs else scene.contact.restitution


register_observable(Observable(
    "restitution", "restitution_normal", "-", "relative", ("pair",),
    "normal coefficient of restitution of a two-grain collision (-v_n after / v_n before)",
    exact=_input_restitution))
register_observable(Observable(
    "contact_time", "contact_time_s", "s", "relative", ("pair",),
    "duration of the two-grain contact (overlap > 0), s"))
register_observable(Observable(
    "porosity", "porosity", "-", "absolute", ("bed",),
    "bulk porosity of the settled bed (window two diameters from walls, floor, surface); "
    "error in porosity units (0.01 = one percentage point)"))
register_observable(Observable(
    "crater_radius", "crater_radius_m", "m", "relative", ("impact",),
    "final crater radius (rim crest), m"))
register_observable(Observable(
    "ejecta_slope", "ejecta_slope", "-", "absolute", ("impact",),
    "slope of log V(>v)/R^3 against log v/sqrt(gR) (HH2011: -1.23); error in slope units"))
register_observable(Observable(
    "drag_coefficient", "drag_coefficient", "-", "relative", ("penetration",),
    "C_D of the granular drag fit F = C_D rho_t S v^2 / 2 + b v + c"))
register_observable(Observable(
    "penetration_depth", "max_depth_m", "m", "relative", ("penetration",),
    "deepest point reached by the projectile below the surface, m"))
register_observable(Observable(
    "recovered_fraction", "recovered_mass_fraction", "-", "absolute", ("horn",),
    "fraction of the launched grains (equal masses) that reach the catcher"))


def _projectile_radius(result: Result) -> float | None:
    """The projectile radius (m) from the case's resolved ``scene.toml``."""
    import tomllib
    from pathlib import Path

    path = Path(result.run_dir) / "scene.toml"
    if not path.exists():
        return None
    return tomllib.loads(path.read_text()).get("projectile", {}).get("radius")


def _drag_coefficient_no_linear(result: Result) -> float | None:
    """C_D of the two-term fit F = 1/2 C_D rho_t S v^2 + c (b = 0, no depth term) of the
    case's fit window (``penetration.json``)."""
    from ..post.drag_depth import fit_samples
    from ..post.penetration import MIN_FIT_SAMPLES, fit_drag

    samples = fit_samples(result.run_dir)
    rho_t, area = result.metrics.get("bulk_density_kg_m3"), result.metrics.get("cross_section_m2")
    if samples is None or len(samples[0]) < MIN_FIT_SAMPLES or not rho_t or not area:
        return None
    return float(fit_drag(samples[0], samples[2], rho_t, area, linear=False)[0])


def _drag_at_one_radius(result: Result) -> float | None:
    """Mean drag (N) at depth R +- 0.1 R below first contact (R the projectile radius)."""
    from ..post.drag_depth import drag_at_depth, fit_samples

    samples, radius = fit_samples(result.run_dir), _projectile_radius(result)
    if samples is None or not radius:
        return None
    return drag_at_depth(samples, float(radius), 0.1 * float(radius))


register_observable(Observable(
    "drag_coefficient_no_linear", _drag_coefficient_no_linear, "-", "relative", ("penetration",),
    "C_D of the two-term fit F = C_D rho_t S v^2 / 2 + c (b = 0) of one penetration"))
register_observable(Observable(
    "drag_at_one_radius", _drag_at_one_radius, "N", "relative", ("penetration",),
    "mean drag force at depth R +- 0.1 R below first contact (R the projectile radius), N"))
