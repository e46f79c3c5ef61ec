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
  wall) -- restitution and contact time, the elastic one against eq. 1 with R = r, M = m;
* ``pile-300``, ``pile-1000``: a small settled pile (``crosscheck_pile.py``): the same grains,
  at rest on a jittered lattice in a box (floor + 4 side walls, Coulomb wall friction), settle
  under gravity on both engines -- bulk porosity, mean coordination number (bulk window and
  all grains), the time the kinetic energy falls below 1e-3 and 1e-4 of its peak.

Tolerances: 1 % between engines for damped normal quantities (the schemes feed the dashpot
different sub-step velocities: an O(dt/tau) = 1.6 % effect at most, 0.4 % measured), 2 % for
the tangential ones (the history spring integrates that difference over the contact: 0.23 % in
the tangential restitution, 0.59 % in the spin, measured since the kernel caps only the spring
at mu |F_n| as LIGGGHTS does; 0.5 % and 1.4 % when it capped spring plus dashpot), 0.1 % for elastic contacts; 2 %
against eq. 1 (its prefactor 2.87 is rounded, and crossings are interpolated).

Pile tolerances: settling is chaotic, so the engines agree only statistically. With s the
relative seed-to-seed spread (sample standard deviation over seeds / mean, the larger of the
two engines, measured with 3-4 seeds on that pile), one seed per engine differs with a
standard deviation of sqrt(2) s; each tolerance is 2 sqrt(2) s rounded up, i.e. twice the spread
of a one-seed comparison (README, "Cross-check", has the numbers). ``seeds`` runs several seeds
per engine and compares the means (whose difference scatters sqrt(n) times less).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import api
from .crosscheck_pile import PileSpec, run_pile, seeds_of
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

#: Pile cases: the set-up and the relative tolerance per observable (~2x the measured seed
#: spread, see the module docstring and the README's cross-check section).
PILE_CASES: dict[str, tuple[PileSpec, dict[str, float]]] = {
    "pile-300": (PileSpec(count=300, box_diameters=6, duration=0.4),
                 {"porosity": 0.08, "mean_coordination": 0.08, "coordination_all": 0.07,
                  "t_ke_1e-3_s": 0.45, "t_ke_1e-4_s": 0.40}),
    "pile-1000": (PileSpec(count=1000, box_diameters=7, duration=0.5),
                  {"porosity": 0.03, "mean_coordination": 0.04, "coordination_all": 0.04,
                   "t_ke_1e-3_s": 0.08, "t_ke_1e-4_s": 0.35}),
}


@dataclass
class Row:
    """One compared observable (pile rows: means over ``seeds`` seeds; ``spread``: the larger
    of the two engines' relative seed-to-seed standard deviations, None for one seed)."""

    case: str
    observable: str
    liggghts: float
    kernel: float
    tolerance: float
    seeds: int = 1
    spread: float | None = None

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


def run_crosscheck(out: str | Path = "runs", cases: list[str] | None = None,
                   seeds: list[int] | None = None) -> list[Row]:
    """Run the cases on both engines and compare (see module docstring for tolerances).

    ``seeds``: the pile cases' seeds (default [1]); the other cases are deterministic.
    """
    rows = []
    for name in cases or [*CASES, *PILE_CASES]:
        if name in PILE_CASES:
            rows += _pile_rows(name, out, seeds or [1])
            continue
        if name not in CASES:
            raise ValueError(f"crosscheck case {name!r}: not one of {[*CASES, *PILE_CASES]}")
        scene, tolerances = CASES[name]
        lig = api.run(scene, out, engine="liggghts")
        ker = api.run(scene, out, engine="jkr")
        for key, tol in tolerances.items():
            rows.append(Row(name, key, _value(lig.metrics, key), _value(ker.metrics, key), tol))
    return rows


def _mean_spread(values: list[float]) -> tuple[float, float | None]:
    mean = math.fsum(values) / len(values)
    if len(values) < 2 or mean == 0:
        return mean, None
    var = math.fsum((v - mean) ** 2 for v in values) / (len(values) - 1)
    return mean, math.sqrt(var) / abs(mean)


def _pile_rows(name: str, out: str | Path, seeds: list[int]) -> list[Row]:
    """The pile case on both engines, once per seed; rows of seed means."""
    spec, tolerances = PILE_CASES[name]
    runs = [run_pile(sp, Path(out) / "crosscheck-piles") for sp in seeds_of(spec, seeds)]
    rows = []
    for key, tol in tolerances.items():
        lig, s_lig = _mean_spread([float(r["liggghts"][key]) for r in runs])
        ker, s_ker = _mean_spread([float(r["jkr"][key]) for r in runs])
        spread = None if s_lig is None or s_ker is None else max(s_lig, s_ker)
        rows.append(Row(name, key, lig, ker, tol, seeds=len(seeds), spread=spread))
    return rows


def format_rows(rows: list[Row]) -> str:
    """A plain-text table."""
    head = (f"{'case':<18} {'observable':<24} {'LIGGGHTS':>13} {'kernel':>13} {'rel. diff':>10} "
            f"{'tol':>7}  ok   seeds  seed spread")
    lines = [head, "-" * len(head)]
    for r in rows:
        spread = f"{r.spread:.2e}" if r.spread is not None else "-"
        lines.append(f"{r.case:<18} {r.observable:<24} {r.liggghts:>13.6g} {r.kernel:>13.6g} "
                     f"{r.rel_diff:>10.2e} {r.tolerance:>7.2g}  {'yes' if r.ok else 'NO ':<3}  "
                     f"{r.seeds:>5}  {spread:>11}")
    return "\n".join(lines)
