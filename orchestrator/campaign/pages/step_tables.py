"""Campaign tables that fit their steps: one table per step, with only the columns that step
has, varied parameters first, numbers rounded to their uncertainty where one is known."""
from __future__ import annotations

import math
from typing import Any

import pandas as pd

from ..table import FIXED
from .headline import round_to_uncertainty

#: Suffixes of the uncertainty column of a metric (``metric.x_err`` belongs to ``metric.x``).
ERROR_SUFFIXES = ("_err", "_stderr")


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA or v == ""


def _has_values(series: pd.Series) -> bool:
    return any(not _missing(v) for v in series.tolist())


def varied_parameters(sub: pd.DataFrame) -> list[str]:
    """Parameter columns of a step that take more than one value there."""
    params = [c for c in sub.columns if c not in FIXED and not c.startswith(("metric.", "upstream."))]
    return [c for c in params if _has_values(sub[c]) and sub[c].dropna().astype(str).nunique() > 1]


def _error_column(columns: list[str], metric: str) -> str | None:
    for suffix in ERROR_SUFFIXES:
        if metric + suffix in columns:
            return metric + suffix
    return None


def _cell(value: Any, err: Any = None) -> str:
    if _missing(value):
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        e = float(err) if isinstance(err, (int, float)) and not _missing(err) else None
        return round_to_uncertainty(value, e)
    return str(value)


def step_table(sub: pd.DataFrame) -> pd.DataFrame:
    """The display table of one step's rows: case, varied parameters, status, engine time and
    every metric the step has (each with its uncertainty folded in as ``value ± err``)."""
    columns = list(sub.columns)
    metrics = [c for c in columns if c.startswith("metric.") and _has_values(sub[c])
               and not any(c.endswith(s) and c.removesuffix(s) in columns for s in ERROR_SUFFIXES)]
    shown: dict[str, list[str]] = {"case": [str(v) for v in sub["case_id"]]}
    for p in varied_parameters(sub):
        shown[p] = [_cell(v) for v in sub[p]]
    shown["status"] = [str(v) for v in sub["status"]]
    if "wall_time_s" in columns and _has_values(sub["wall_time_s"]):
        shown["engine time (s)"] = [_cell(v) if _missing(v) else f"{float(v):.3g}"
                                    for v in sub["wall_time_s"]]
    for m in metrics:
        err = _error_column(columns, m)
        errs = sub[err].tolist() if err else [None] * len(sub)
        shown[m.removeprefix("metric.")] = [_cell(v, e) for v, e in zip(sub[m].tolist(), errs)]
    return pd.DataFrame(shown)


def step_tables(table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """(step name, display table) per step, in the campaign's order."""
    return [(str(step), step_table(sub)) for step, sub in table.groupby("step", sort=False)]
