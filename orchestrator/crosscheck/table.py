"""The cross-check's rows: one compared observable each, and the printed table."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class Row:
    """One compared observable (pile rows: means over ``seeds`` seeds; ``spread``: the larger
    of the two engines' relative seed-to-seed standard deviations, None for one seed).

    ``liggghts`` is the reference value, given by ``reference``: LIGGGHTS for the Hertz cases;
    LAMMPS or an analytic "energy balance" for the ``jkr-pair`` case."""

    case: str
    observable: str
    liggghts: float
    kernel: float
    tolerance: float
    seeds: int = 1
    spread: float | None = None
    reference: str = "LIGGGHTS"

    @property
    def rel_diff(self) -> float:
        """|kernel - liggghts| / |liggghts|."""
        return abs(self.kernel - self.liggghts) / abs(self.liggghts) if self.liggghts else math.inf

    @property
    def ok(self) -> bool:
        """Within the stated tolerance."""
        return self.rel_diff <= self.tolerance


def mean_spread(values: list[float]) -> tuple[float, float | None]:
    """The mean and the relative sample standard deviation (None for one value or a zero
    mean) of ``values``."""
    mean = math.fsum(values) / len(values)
    if len(values) < 2 or mean == 0:
        return mean, None
    var = math.fsum((v - mean) ** 2 for v in values) / (len(values) - 1)
    return mean, math.sqrt(var) / abs(mean)


def format_rows(rows: list[Row]) -> str:
    """A plain-text table: the LIGGGHTS rows, then (if any) the rows against other
    references, with a column naming the reference."""
    lig = [r for r in rows if r.reference == "LIGGGHTS"]
    other = [r for r in rows if r.reference != "LIGGGHTS"]
    blocks = [_liggghts_table(lig)] if lig or not other else []
    if other:
        blocks.append(_reference_table(other))
    return "\n\n".join(blocks)


def _liggghts_table(rows: list[Row]) -> str:
    head = (f"{'case':<18} {'observable':<24} {'LIGGGHTS':>13} {'kernel':>13} {'rel. diff':>10} "
            f"{'tol':>7}  ok   seeds  seed spread")
    lines = [head, "-" * len(head)]
    for r in rows:
        spread = f"{r.spread:.2e}" if r.spread is not None else "-"
        lines.append(f"{r.case:<18} {r.observable:<24} {r.liggghts:>13.6g} {r.kernel:>13.6g} "
                     f"{r.rel_diff:>10.2e} {r.tolerance:>7.2g}  {'yes' if r.ok else 'NO ':<3}  "
                     f"{r.seeds:>5}  {spread:>11}")
    return "\n".join(lines)


def _reference_table(rows: list[Row]) -> str:
    head = (f"{'case':<10} {'observable':<36} {'reference':<15} {'ref. value':>17} "
            f"{'kernel':>17} {'rel. diff':>10} {'tol':>7}  ok")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r.case:<10} {r.observable:<36} {r.reference:<15} {r.liggghts:>17.10g} "
                     f"{r.kernel:>17.10g} {r.rel_diff:>10.2e} {r.tolerance:>7.2g}  "
                     f"{'yes' if r.ok else 'NO'}")
    return "\n".join(lines)
