"""The deterministic two-body cases: a bundled ``pair`` or ``drop`` preset with some fields set,
run on both engines through :func:`orchestrator.api.run`.

The presets are read when a case's scene is asked for, not when this module is imported.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import api
from ..scene.loader import apply_override, scene_data
from .table import Row


@dataclass(frozen=True)
class PairCase:
    """One case: the preset, the fields set on it (dotted path -> value, as ``--set`` does),
    and the relative tolerance per compared metric."""

    name: str
    preset: str
    tolerances: dict[str, float]
    fields: dict[str, Any] = field(default_factory=dict)

    def scene(self) -> dict[str, Any]:
        """The preset's scene data with the case's name and fields."""
        data, _ = scene_data(self.preset)
        apply_override(data, "name", f"crosscheck-{self.name}")
        for dotted, value in self.fields.items():
            apply_override(data, dotted, value)
        return data


def _cases(*cases: PairCase) -> dict[str, PairCase]:
    return {c.name: c for c in cases}


#: The two-body cases, in the table's order (tolerances: see the package docstring).
PAIR_CASES: dict[str, PairCase] = _cases(
    PairCase("head-on", "pair-quartz", {"restitution_normal": 1e-2, "contact_time_s": 1e-2}),
    PairCase("head-on-elastic", "pair-quartz",
             {"restitution_normal": 1e-3, "contact_time_s": 1e-3, "contact_time_over_tau": 2e-2},
             {"contact.restitution": 1.0}),
    PairCase("oblique-friction", "pair-quartz",
             {"restitution_normal": 1e-2, "restitution_tangential": 4e-3, "spin_after_rad_s": 1e-2},
             {"effects": ["friction"], "contact.friction": 0.3, "pair.impact_parameter": 1.0e-3}),
    PairCase("wall", "drop-quartz", {"restitution_normal": 1e-2, "contact_time_s": 1e-2}),
    PairCase("wall-elastic", "drop-quartz",
             {"restitution_normal": 1e-3, "contact_time_s": 1e-3, "contact_time_over_tau": 2e-2},
             {"contact.restitution": 1.0}),
)


def metric_value(metrics: dict[str, Any], key: str) -> float:
    """A compared metric as a number; a per-grain list (the spin) gives the incoming grain's."""
    v = metrics[key]
    return float(v[1]) if isinstance(v, list) else float(v)


def pair_rows(case: PairCase, out: str | Path) -> list[Row]:
    """Run the case on LIGGGHTS and on the kernel (run directories under ``out``); its rows."""
    scene = case.scene()
    lig = api.run(scene, out, engine="liggghts")
    ker = api.run(scene, out, engine="jkr")
    return [Row(case.name, key, metric_value(lig.metrics, key), metric_value(ker.metrics, key), tol)
            for key, tol in case.tolerances.items()]
