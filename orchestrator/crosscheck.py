"""Cross-check of the JKR kernel (Hertz mode, LIGGGHTS' damping form) against LIGGGHTS on the
same scenes (issue 7 §3): the same scene runs on both engines through ``api.run`` and the
observables are compared with stated tolerances.

Cases (the presets ``pair-quartz`` and ``drop-quartz``: 1 mm quartz grains, real stiffness, the
default dt = tau/64):

* ``head-on``: e = 0.5 at 1 m/s -- restitution and contact time (and both against eq. 1);
* ``head-on-elastic``: e = 1 -- contact time against eq. 1 (tau), restitution 1;
* ``oblique-friction``: impact parameter 0.5 (r1 + r2), mu = 0.3 -- normal and tangential
  restitution and the spin after the collision;
* ``wall``, ``wall-elastic``: a grain on a steel floor (a ``drop`` scene; the kernel's plane
  wall) -- restitution and contact time, the elastic one against eq. 1 with R = r, M = m.

Tolerances: 1 % between engines for damped normal quantities (the schemes feed the dashpot
different sub-step velocities: an O(dt/tau) = 1.6 % effect at most, 0.4 % measured), 2 % for
the tangential ones (the history spring integrates that difference over the contact: 0.5 % in
the tangential restitution, 1.4 % in the spin, measured), 0.1 % for elastic contacts; 2 %
against eq. 1 (its prefactor 2.87 is rounded, and crossings are interpolated).
Not yet covered: a small settled pile (the kernel's wall is a single frictionless floor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import api
from .scene.loader import apply_override, scene_data

def _case(preset: str, name: str, **fields: Any) -> dict[str, Any]:
    """The bundled preset's scene with ``fields`` set by dotted path (as ``--set`` does)."""
    data, _ = scene_data(preset)
    apply_override(data, "name", f"crosscheck-{name}")
    for dotted, value in fields.items():
        apply_override(data, dotted, value)
    return data


CASES: dict[str, tuple[dict[str, Any], dict[str, float]]] = {
    "head-on": (_case("pair-quartz", "head-on"),
                {"restitution_normal": 1e-2, "contact_time_s": 1e-2}),
    "head-on-elastic": (_case("pair-quartz", "head-on-elastic", **{"contact.restitution": 1.0}),
                        {"restitution_normal": 1e-3, "contact_time_s": 1e-3,
                         "contact_time_over_tau": 2e-2}),
    "oblique-friction": (_case("pair-quartz", "oblique-friction", effects=["friction"],
                               **{"contact.friction": 0.3, "pair.impact_parameter": 1.0e-3}),
                         {"restitution_normal": 1e-2, "restitution_tangential": 2e-2,
                          "spin_after_rad_s": 2e-2}),
    "wall": (_case("drop-quartz", "wall"), {"restitution_normal": 1e-2, "contact_time_s": 1e-2}),
    "wall-elastic": (_case("drop-quartz", "wall-elastic", **{"contact.restitution": 1.0}),
                     {"restitution_normal": 1e-3, "contact_time_s": 1e-3,
                      "contact_time_over_tau": 2e-2}),
}


@dataclass
class Row:
    """One compared observable."""

    case: str
    observable: str
    liggghts: float
    kernel: float
    tolerance: float

    @property
    def rel_diff(self) -> float:
        """|kernel - liggghts| / |liggghts|."""
        return abs(self.kernel - self.liggghts) / abs(self.liggghts) if self.liggghts else math.inf

    @property
    def ok(self) -> bool:
        """Within the stated tolerance."""
        return self.rel_diff <= self.tolerance


def _value(metrics: dict[str, Any], key: str) -> float:
    v = metrics[key]
    return float(v[1]) if isinstance(v, list) else float(v)  # spin: the incoming grain


def run_crosscheck(out: str | Path = "runs", cases: list[str] | None = None) -> list[Row]:
    """Run the cases on both engines and compare (see module docstring for tolerances)."""
    rows = []
    for name in cases or list(CASES):
        scene, tolerances = CASES[name]
        lig = api.run(scene, out, engine="liggghts")
        ker = api.run(scene, out, engine="jkr")
        for key, tol in tolerances.items():
            rows.append(Row(name, key, _value(lig.metrics, key), _value(ker.metrics, key), tol))
    return rows


def format_rows(rows: list[Row]) -> str:
    """A plain-text table."""
    head = f"{'case':<18} {'observable':<24} {'LIGGGHTS':>13} {'kernel':>13} {'rel. diff':>10} {'tol':>7}  ok"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r.case:<18} {r.observable:<24} {r.liggghts:>13.6g} {r.kernel:>13.6g} "
                     f"{r.rel_diff:>10.2e} {r.tolerance:>7.0e}  {'yes' if r.ok else 'NO'}")
    return "\n".join(lines)
