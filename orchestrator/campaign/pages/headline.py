"""Headline metrics of each scene kind, with units and the reference the physics gives.

A headline is what a reader looks at first: the porosity of a bed beside the random loose and
close packing range, the ejecta slope beside Housen & Holsapple's -1.23, the restitution out
beside the restitution asked for.  References are text (``docs/physics.md`` gives the sources).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

#: A reference: fixed text, or a function of (metrics, resolved scene dict) giving text (or None).
Reference = str | Callable[[dict[str, Any], dict[str, Any]], str | None] | None


@dataclass(frozen=True)
class Headline:
    """One headline metric.

    Attributes
    ----------
    key : str
        Metric name in ``result.json``.
    label : str
        What it is, in words.
    unit : str
        SI unit ("" for a dimensionless number).
    reference : str or callable or None
        The value physics leads one to expect, as text.
    scale : float
        Factor applied before display (1e3 shows metres as millimetres); ``unit`` is the
        displayed unit.
    """

    key: str
    label: str
    unit: str = ""
    reference: Reference = None
    scale: float = 1.0


def _dig(d: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def _restitution_in(_metrics: dict[str, Any], scene: dict[str, Any]) -> str | None:
    e = _dig(scene, "contact.restitution")
    return None if e is None else f"e asked for = {e:g} (out against in)"


def _sticking_balance(metrics: dict[str, Any], _scene: dict[str, Any]) -> str | None:
    v = metrics.get("sticking_energy_balance_m_s")
    return None if v is None else f"model energy balance 0.9355 F_c delta_c: {v:.5g} m/s"


def _pi_scaling(metrics: dict[str, Any], _scene: dict[str, Any]) -> str | None:
    r = metrics.get("pi_scaling_radius_m")
    return None if r is None else f"pi-scaling (Holsapple): {1e3 * r:.3g} mm"


POROSITY_RANGE = "random close 0.36 to random loose 0.45 (solid fraction 0.64 to 0.55)"

HEADLINES: dict[str, tuple[Headline, ...]] = {
    "bed": (
        Headline("porosity", "porosity of the bulk window", "", POROSITY_RANGE),
        Headline("mean_coordination", "mean coordination number", "",
                 "6 frictionless (isostatic) down to about 4 at high friction"),
        Headline("bed_height_m", "bed height", "mm", None, 1e3),
        Headline("grains", "grains", ""),
    ),
    "impact": (
        Headline("crater_radius_m", "crater radius", "mm", _pi_scaling, 1e3),
        Headline("crater_depth_m", "crater depth", "mm", None, 1e3),
        Headline("ejecta_slope", "ejecta slope d log M(>x) / d log x", "",
                 "-1.23 (Housen & Holsapple 2011, sand)"),
        Headline("ejecta_count", "ejecta grains", ""),
    ),
    "penetration": (
        Headline("drag_coefficient", "drag coefficient C_D", "", "about 1 (the review's Fig. 4)"),
        Headline("max_depth_m", "deepest point", "mm", None, 1e3),
        Headline("samples_in_fit", "samples in the drag fit", ""),
    ),
    "horn": (
        Headline("recovered_mass_fraction", "recovered mass fraction", ""),
        Headline("recovered_fraction_hh_weighted", "recovery, Housen-Holsapple weighted", ""),
        Headline("launched_grains", "grains launched", ""),
    ),
    "aggregate": (
        Headline("outcome", "collision outcome", ""),
        Headline("largest_remnant_mass_fraction", "largest remnant / total mass", ""),
        Headline("largest_remnant_over_larger_aggregate", "largest remnant / larger aggregate", "",
                 "> 1 is net growth (the review's criterion for u_crit)"),
        Headline("fragments", "fragments", ""),
    ),
    "pair": (
        Headline("restitution_normal", "normal restitution", "", _restitution_in),
        Headline("contact_time_over_tau", "contact time / Hertz time (eq. 1)", "",
                 "1 for an elastic Hertz contact"),
        Headline("sticking_speed_m_s", "sticking speed", "m/s", _sticking_balance),
        Headline("outcome", "outcome", ""),
    ),
    "drop": (
        Headline("restitution_normal", "wall restitution", "", _restitution_in),
        Headline("contact_time_over_tau", "contact time / Hertz time (eq. 1, R = r, M = m)", "",
                 "1 for an elastic Hertz contact"),
        Headline("rebound_height_m", "rebound height", "mm", None, 1e3),
    ),
    "pile": (
        Headline("porosity", "porosity of the bulk window", "", POROSITY_RANGE),
        Headline("mean_coordination", "mean coordination number (window)", "",
                 "6 frictionless (isostatic) down to about 4 at high friction"),
        Headline("t_ke_1e-4_s", "time for KE to fall below 1e-4 of its peak", "s"),
    ),
}


def _uncertainty(metrics: dict[str, Any], key: str) -> float | None:
    for suffix in ("_err", "_stderr", "_sd"):
        name = key.removesuffix("_m").removesuffix("_m_s") + suffix
        for cand in (key + suffix, name):
            v = metrics.get(cand)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
                return float(v)
    return None


def round_to_uncertainty(value: float, err: float | None, digits: int = 4) -> str:
    """``value`` as text, to the uncertainty's leading digit (two where it starts with 1 or 2).

    Without an uncertainty the value keeps ``digits`` significant digits.

    >>> round_to_uncertainty(0.39678, 0.0052)
    '0.397 ± 0.005'
    >>> round_to_uncertainty(3.4967, 0.3)
    '3.5 ± 0.3'
    """
    if not math.isfinite(value):
        return str(value)
    if err is None or not math.isfinite(err) or err <= 0:
        return f"{value:.{digits}g}"
    mantissa, _, exponent = f"{err:.6e}".partition("e")  # exact decimal digits, no log10 round-off
    lead = int(exponent)
    keep = 1 if float(mantissa) >= 3 else 2
    decimals = keep - 1 - lead
    if decimals > 0:
        return f"{value:.{decimals}f} ± {err:.{decimals}f}"
    step = 10.0 ** (-decimals)
    return f"{round(value / step) * step:.0f} ± {round(err / step) * step:.0f}"


def format_value(headline: Headline, metrics: dict[str, Any]) -> str | None:
    """The displayed value of a headline with its unit and uncertainty (None when absent)."""
    v = metrics.get(headline.key)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    if isinstance(v, int):
        text = f"{v:d}"
    else:
        err = _uncertainty(metrics, headline.key)
        text = round_to_uncertainty(v * headline.scale, None if err is None else err * headline.scale)
    return f"{text} {headline.unit}".strip()


def reference_text(headline: Headline, metrics: dict[str, Any], scene: dict[str, Any]) -> str:
    """The reference of a headline as text ("" when it has none)."""
    ref = headline.reference
    if ref is None:
        return ""
    if callable(ref):
        return ref(metrics, scene) or ""
    return ref


def headline_rows(kind: str, metrics: dict[str, Any], scene: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(label, value, reference) for each headline of ``kind`` present in ``metrics``."""
    rows = []
    for h in HEADLINES.get(kind, ()):
        value = format_value(h, metrics)
        if value is not None:
            rows.append((h.label, value, reference_text(h, metrics, scene)))
    return rows


def first_headline(kind: str, metrics: dict[str, Any]) -> str:
    """The first present headline as ``key = value`` (for one-line progress output)."""
    for h in HEADLINES.get(kind, ()):
        value = format_value(h, metrics)
        if value is not None:
            return f"{h.key} = {value}"
    return ""
