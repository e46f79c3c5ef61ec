"""Cross-check of the JKR kernel (Hertz mode, LIGGGHTS' damping form) against LIGGGHTS on the
same scenes: each scene runs on both engines and the observables are compared with stated
tolerances (``python -m orchestrator crosscheck``).

Cases (:mod:`.pair`: the presets ``pair-quartz`` and ``drop-quartz``, 1 mm quartz grains, real
stiffness, the default dt = tau/64, run through ``api.run``):

* ``head-on``: e = 0.5 at 1 m/s -- restitution and contact time (and both against eq. 1);
* ``head-on-elastic``: e = 1 -- contact time against eq. 1 (tau), restitution 1;
* ``oblique-friction``: impact parameter 0.5 (r1 + r2), mu = 0.3 -- normal and tangential
  restitution and the spin after the collision;
* ``wall``, ``wall-elastic``: a grain on a steel floor (a ``drop`` scene; the kernel's plane
  wall) -- restitution and contact time, the elastic one against eq. 1 with R = r, M = m;
* ``pile-300``, ``pile-1000`` (:mod:`.pile`, :mod:`.pile_run`): a small settled pile: the same
  grains, at rest on a jittered lattice in a box (floor + 4 side walls, Coulomb wall friction),
  settle under gravity on both engines -- bulk porosity, mean coordination number (bulk window
  and all grains), the time the kinetic energy falls below 1e-3 and 1e-4 of its peak.

* ``jkr-pair`` (:mod:`.jkr_pair`, :mod:`.head_on`): the JKR contact of two 0.1 um ice and
  silicate grains against LAMMPS' GRANULAR ``jkr`` (load-controlled breaking on both codes):
  the sticking threshold by bisection, the rebound speed and the contact time at 1.5x and 2x
  it; and the kernel's thresholds under both breaking rules against their energy balances.
  Skipped, with the reason, where the ``lammps`` module is not importable.  Its tolerances
  are stated in :mod:`.jkr_pair`.

Every run has its run directory ``<out>/<scene>/<case id>/`` with ``result.json`` and the case
lock; a finished case is reused.

Tolerances: 1 % between engines for damped normal quantities (the schemes feed the dashpot
different sub-step velocities: an O(dt/tau) = 1.6 % effect at most, 0.4 % measured), 0.4 % for
the tangential restitution and 1 % for the spin (the history spring integrates that difference
over the contact: 0.23 % and 0.59 % measured since the kernel caps only the spring at mu |F_n|
as LIGGGHTS does, so about 1.7x the measured difference; 0.5 % and 1.4 % when it capped spring
plus dashpot), 0.1 % for
elastic contacts; 2 % against eq. 1 (its prefactor 2.87 is rounded, and crossings are
interpolated).

Pile tolerances: settling is chaotic, so the engines agree only statistically.  With s the
relative seed-to-seed spread (sample standard deviation over seeds / mean, the larger of the
two engines, measured with 3-4 seeds on that pile), one seed per engine differs with a
standard deviation of sqrt(2) s; each tolerance is 2 sqrt(2) s rounded up, i.e. twice the spread
of a one-seed comparison (README, "Cross-check", has the numbers).  ``seeds`` runs several seeds
per engine and compares the means (whose difference scatters sqrt(n) times less).
"""
from __future__ import annotations

import math
from pathlib import Path

from .jkr_pair import JkrPairCase, jkr_pair_rows, skip_reason
from .pair import PAIR_CASES, PairCase, pair_rows
from .pile import PileSpec, seeds_of
from .pile_run import run_pile
from .table import Row, format_rows, mean_spread

__all__ = ["JKR_CASES", "PAIR_CASES", "PILE_CASES", "JkrPairCase", "PairCase", "PileSpec", "Row",
           "case_names", "format_rows", "run_crosscheck"]

#: The JKR cases against LAMMPS (skipped where ``lammps`` is not importable).
JKR_CASES: dict[str, JkrPairCase] = {"jkr-pair": JkrPairCase()}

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


def case_names() -> list[str]:
    """Every case, in the table's order."""
    return [*PAIR_CASES, *JKR_CASES, *PILE_CASES]


def run_crosscheck(out: str | Path = "runs", cases: list[str] | None = None,
                   seeds: list[int] | None = None,
                   skipped: list[str] | None = None) -> list[Row]:
    """Run the cases on both engines and compare (see the package docstring for tolerances).

    ``out``: the run root.  ``seeds``: the pile cases' seeds (default [1]); the other cases are
    deterministic.  ``skipped``: filled with one line per case that could not run here (why).
    """
    rows: list[Row] = []
    for name in cases or case_names():
        if name in PILE_CASES:
            rows += pile_rows(name, out, seeds or [1])
        elif name in PAIR_CASES:
            rows += pair_rows(PAIR_CASES[name], out)
        elif name in JKR_CASES:
            reason = skip_reason()
            if reason is None:
                rows += jkr_pair_rows(JKR_CASES[name], out)
            elif skipped is not None:
                skipped.append(f"{name}: skipped: {reason}")
        else:
            raise ValueError(f"crosscheck case {name!r}: not one of {case_names()}")
    return rows


def pile_rows(name: str, out: str | Path, seeds: list[int]) -> list[Row]:
    """The pile case on both engines, once per seed; rows of seed means."""
    spec, tolerances = PILE_CASES[name]
    runs = [run_pile(sp, out) for sp in seeds_of(spec, seeds)]
    rows = []
    for key, tol in tolerances.items():
        lig, s_lig = mean_spread([_value(r["liggghts"], key) for r in runs])
        ker, s_ker = mean_spread([_value(r["jkr"], key) for r in runs])
        spread = None if s_lig is None or s_ker is None else max(s_lig, s_ker)
        rows.append(Row(name, key, lig, ker, tol, seeds=len(seeds), spread=spread))
    return rows


def _value(metrics: dict, key: str) -> float:
    """A pile metric as a number (NaN where the analysis reports it missing)."""
    v = metrics.get(key)
    return math.nan if v is None else float(v)
