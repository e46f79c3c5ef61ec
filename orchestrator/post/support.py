"""The support of a metric: the sample it rests on, and what happens when that sample is too small.

Every analysis states, beside each headline value, the sample it was computed from (grains in
a window, the window's volume and height, samples in a fit, fragments, ejecta grains) under
``metrics["support"][<metric>]``, and its uncertainty as ``<metric>_err`` where one can be
estimated.  A metric whose sample is below its stated minimum is ``None``, and
``metrics["missing"][<metric>]`` says why; :func:`missing_warnings` turns those reasons into
the case's warnings, so a missing number is never only a quiet ``None``.

These helpers know nothing of scenes or files: plain dicts and arrays.
"""
from __future__ import annotations

from typing import Any

import numpy as np

#: Largest condition number of a fit's column-scaled design matrix for its coefficients to be
#: reported: above it the columns are collinear to within about 1e-8 of machine precision.
MAX_FIT_CONDITION = 1e8


def set_missing(out: dict[str, Any], reason: str, *names: str) -> None:
    """Set each metric in ``names`` to None and record ``reason`` under ``out["missing"]``.

    Parameters
    ----------
    out : dict
        A metrics dict, changed in place.
    reason : str
        Why the metrics cannot be given (stated with the numbers that decided it).
    names : str
        Metric keys.
    """
    missing = out.setdefault("missing", {})
    for name in names:
        out[name] = None
        missing[name] = reason


def set_support(out: dict[str, Any], name: str, **sample: Any) -> None:
    """Record the sample metric ``name`` rests on under ``out["support"][name]`` (merged)."""
    out.setdefault("support", {}).setdefault(name, {}).update(sample)


def missing_warnings(metrics: dict[str, Any]) -> list[str]:
    """One warning per missing metric: ``"<metric> not reported: <reason>"``.

    Metrics sharing one reason are named together in one warning.
    """
    by_reason: dict[str, list[str]] = {}
    for name, reason in (metrics.get("missing") or {}).items():
        by_reason.setdefault(str(reason), []).append(name)
    return [f"{', '.join(names)} not reported: {reason}" for reason, names in by_reason.items()]


def fit_problem(columns: np.ndarray, names: list[str] | None = None) -> str | None:
    """Why a least-squares fit on this design matrix cannot give its coefficients, or None.

    Parameters
    ----------
    columns : (n, p) array
        The design matrix: one row per sample, one column per coefficient.
    names : list of str, optional
        Names of the columns, for the message.

    Returns
    -------
    str or None
        A reason when there are fewer samples than coefficients plus one (no residual left to
        judge the fit by), a column is not finite, or the columns are collinear (condition
        number of the column-normalised matrix above :data:`MAX_FIT_CONDITION`); else None.
    """
    a = np.asarray(columns, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"columns must be a 2-D design matrix, got shape {a.shape}")
    n, p = a.shape
    if n < p + 1:
        return f"{n} samples for {p} fit parameters (need at least {p + 1})"
    if not np.all(np.isfinite(a)):
        return "the fit's design matrix holds non-finite values"
    norms = np.linalg.norm(a, axis=0)
    if np.any(norms == 0):
        zero = [names[k] if names else str(k) for k in np.flatnonzero(norms == 0)]
        return f"fit column(s) {', '.join(zero)} are zero for every sample"
    cond = float(np.linalg.cond(a / norms))
    if not cond < MAX_FIT_CONDITION:
        what = f" ({', '.join(names)})" if names else ""
        return (f"the fit's columns{what} are collinear over the samples (condition number "
                f"{cond:.3g} > {MAX_FIT_CONDITION:.0e})")
    return None
