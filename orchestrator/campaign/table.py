"""The results table: one row per case, as a pandas DataFrame, saved as CSV and HDF5.

Columns, in order: ``campaign``, ``step``, ``key``, ``case_id``, ``scene``, one ``upstream.<step>``
column per earlier step a case depends on (its case id), one column per varied parameter
(named by its dotted path; ``param.<path>`` where that would clash with a fixed column), then
``status``, ``error``, ``error_line``, ``log_tail``, ``wall_time_s`` (the engine's own run),
``case_time_s`` (the whole ``api.run`` call in the worker), ``dt_s``, ``dt_over_tau``,
``steps``, ``np``, ``engine``, ``engine_version``, ``reused``, ``started_at``, ``finished_at``,
``worker``, ``run_dir``, and one ``metric.<name>`` column per scalar metric (sorted).  A
metric's support and the reason it is missing come beside it: ``metric.support.<name>.<what>``
(grains in the window, samples in a fit, ...: see :mod:`orchestrator.post.support`) and
``metric.missing.<name>`` (the reason, where the value is None).

HDF5 layout (written with h5py; pandas' ``to_hdf`` needs PyTables): one group ``/results``
with one 1-D dataset per column, named by the column (``/`` written as ``%2F``), in rows order.
``/results`` carries ``attrs["columns"]`` (JSON list: the column order), ``attrs["campaign"]``,
``attrs["rows"]`` and ``attrs["written_at"]``; each dataset carries ``attrs["kind"]``: ``float``
(float64, missing = NaN), ``int`` (int64), ``bool`` (stored as int8 0/1), ``bool?`` (a bool
column with missing values: float64 1/0/NaN) or ``str`` (variable-length UTF-8, missing = "").
Both files are replaced atomically, so a reader sees a whole table while the campaign runs.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..rundir import atomic_write_text, utc_now

HEAD = ["campaign", "step", "key", "case_id", "scene"]
TAIL = ["status", "error", "error_line", "log_tail", "wall_time_s", "case_time_s", "dt_s",
        "dt_over_tau", "steps", "np", "engine", "engine_version", "reused", "started_at",
        "finished_at", "worker", "run_dir"]
FIXED = set(HEAD) | set(TAIL)
GROUP = "results"


def param_column(name: str) -> str:
    """The column of a varied field: its dotted path, or ``param.<path>`` on a clash."""
    return f"param.{name}" if name in FIXED or name.startswith(("metric.", "upstream.")) else name


def _scalar(value: Any) -> Any:
    """Table cell of a parameter value: scalars as they are, anything else as JSON."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value, sort_keys=True)


def case_row(campaign: str, case: Any, outcome: dict[str, Any] | None,
             upstream_ids: dict[str, str], status: str | None = None,
             error: dict[str, Any] | None = None) -> dict[str, Any]:
    """One row of the table from a case and its outcome (:func:`.executors.run_case`)."""
    row: dict[str, Any] = {"campaign": campaign, "step": case.step, "key": case.key,
                           "case_id": case.case_id, "scene": case.scene_name}
    for step, cid in upstream_ids.items():
        row[f"upstream.{step}"] = cid
    for name, value in case.params.items():
        row[param_column(name)] = _scalar(value)
    res = (outcome or {}).get("result") or {}
    err = error or (outcome or {}).get("error")
    row["status"] = status or ("failed" if err else res.get("status", "pending"))
    row["error"] = f"{err.get('type')}: {err.get('message')}" if err else None
    row["error_line"] = err.get("error_line") if err else None
    row["log_tail"] = err.get("log_tail") if err else None
    for col in ("wall_time_s", "dt_s", "dt_over_tau", "steps", "np", "engine", "engine_version",
                "started_at", "finished_at", "run_dir"):
        row[col] = res.get(col)
    row["case_time_s"] = (outcome or {}).get("case_time_s")
    row["reused"] = (outcome or {}).get("reused") if outcome else None
    row["worker"] = (outcome or {}).get("worker")
    metrics = res.get("metrics") or {}
    for name, value in sorted(metrics.items()):
        if value is None or isinstance(value, (bool, int, float, str)):
            row[f"metric.{name}"] = value
    row.update(support_cells(metrics))
    return row


def support_cells(metrics: dict[str, Any]) -> dict[str, Any]:
    """``metric.support.<metric>.<what>`` and ``metric.missing.<metric>`` cells of a case's
    metrics (scalars only; lists and dicts inside a support entry are left out)."""
    cells: dict[str, Any] = {}
    for name, sample in sorted((metrics.get("support") or {}).items()):
        for what, value in sorted((sample or {}).items()):
            if value is None or isinstance(value, (bool, int, float, str)):
                cells[f"metric.support.{name}.{what}"] = value
    for name, reason in sorted((metrics.get("missing") or {}).items()):
        cells[f"metric.missing.{name}"] = str(reason)
    return cells


def build_table(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The DataFrame of ``rows`` with the documented column order."""
    seen: dict[str, None] = {}
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    upstream = [c for c in seen if c.startswith("upstream.")]
    metrics = sorted(c for c in seen if c.startswith("metric."))
    params = [c for c in seen if c not in FIXED and c not in upstream and c not in metrics]
    columns = HEAD + upstream + params + TAIL + metrics
    return pd.DataFrame(rows, columns=columns)


def _kind(series: pd.Series) -> str:
    values = [v for v in series.tolist() if not _missing(v)]
    if not values:
        return "float"
    if all(isinstance(v, (bool, np.bool_)) for v in values):
        return "bool" if len(values) == len(series) else "bool?"
    if all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in values):
        return "int" if len(values) == len(series) else "float"
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
           for v in values):
        return "float"
    return "str"


def _missing(v: Any) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v)) or v is pd.NA


def write_hdf5(df: pd.DataFrame, path: Path, campaign: str) -> None:
    """Write the table to ``path`` (layout in the module docstring), atomically."""
    import h5py

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as fh:
            grp = fh.create_group(GROUP)
            grp.attrs["columns"] = json.dumps(list(df.columns))
            grp.attrs["campaign"] = campaign
            grp.attrs["rows"] = len(df)
            grp.attrs["written_at"] = utc_now()
            for col in df.columns:
                kind = _kind(df[col])
                vals = df[col].tolist()
                if kind == "str":
                    data = np.array(["" if _missing(v) else str(v) for v in vals], dtype=object)
                    ds = grp.create_dataset(col.replace("/", "%2F"), data=data,
                                            dtype=h5py.string_dtype("utf-8"))
                elif kind == "bool":
                    ds = grp.create_dataset(col.replace("/", "%2F"), data=np.array(vals, dtype=np.int8))
                elif kind == "int":
                    ds = grp.create_dataset(col.replace("/", "%2F"), data=np.array(vals, dtype=np.int64))
                else:
                    data = np.array([np.nan if _missing(v) else float(v) for v in vals], dtype=np.float64)
                    ds = grp.create_dataset(col.replace("/", "%2F"), data=data)
                ds.attrs["kind"] = kind
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_hdf5(path: str | Path) -> pd.DataFrame:
    """Read a table written by :func:`write_hdf5` back into a DataFrame."""
    import h5py

    with h5py.File(path, "r") as fh:
        grp = fh[GROUP]
        columns = json.loads(grp.attrs["columns"])
        data: dict[str, Any] = {}
        for col in columns:
            ds = grp[col.replace("/", "%2F")]
            kind = ds.attrs["kind"]
            if kind == "str":
                raw = [v.decode() if isinstance(v, bytes) else v for v in ds[()]]
                data[col] = [None if v == "" else v for v in raw]
            elif kind == "bool":
                data[col] = ds[()].astype(bool)
            elif kind == "bool?":
                data[col] = [None if math.isnan(v) else bool(v) for v in ds[()]]
            else:
                data[col] = ds[()]
    return pd.DataFrame(data, columns=columns)


def write_table(df: pd.DataFrame, folder: Path, campaign: str) -> None:
    """Write ``results.csv`` and ``results.h5`` into the campaign folder, each atomically."""
    atomic_write_text(folder / "results.csv", df.to_csv(index=False))
    write_hdf5(df, folder / "results.h5", campaign)


def read_table(folder_or_file: str | Path) -> pd.DataFrame:
    """The results table of a campaign folder (``results.h5``, else ``results.csv``), or a file."""
    p = Path(folder_or_file)
    if p.is_dir():
        p = p / "results.h5" if (p / "results.h5").exists() else p / "results.csv"
    if p.suffix in (".h5", ".hdf5"):
        return read_hdf5(p)
    return pd.read_csv(p)
