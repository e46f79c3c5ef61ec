"""Dust-aggregate collision analysis: fragments, the outcome class, the largest remnants,
structure (filling factor, coordination) and the energy channels over time.

Fragments are the connected components of the final contact graph; the outcome classes and
their thresholds are defined in :mod:`.dust_outcome`.  Filling factor: phi = N r^3 / R_c^3 with
R_c = sqrt(5/3) R_g (the common definition, e.g. Wada et al. 2008, ApJ 677, 1296; the
alternative with R_g itself is (5/3)^(3/2) ~ 2.15 times larger and is reported as
``filling_factor_rg``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .dust_outcome import (Classification, RemnantHistory, classify_state,
                           contact_indices, convergence, detachment_warning, fragments)
from .dust_views import (DUMP_FILE, PICTURE_FILE, draw_remnant, largest_fragments,
                         remnant_origin, write_remnant_dump)

__all__ = ["aggregate_metrics", "fragments", "outcome_metrics", "structure"]


def structure(x: np.ndarray, r: float, n_contacts: int) -> dict[str, float]:
    """Radius of gyration (m), filling factors (both definitions), coordination number."""
    n = len(x)
    rg = float(np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean())) if n > 1 else r
    rc = math.sqrt(5.0 / 3.0) * rg
    return {"radius_of_gyration_m": rg, "filling_factor": n * r**3 / rc**3 if rg > 0 else None,
            "filling_factor_rg": n * r**3 / rg**3 if rg > 0 else None,
            "coordination_number": 2.0 * n_contacts / n}


def outcome_metrics(cls: Classification, n: int) -> dict[str, Any]:
    """The class and the remnant numbers of a collision of ``n`` grains in all, as metrics."""
    rem = cls.remnants
    return {"outcome": cls.outcome.value, "net_growth": rem.largest > 1.0,
            "largest_remnant_over_larger_aggregate": rem.largest,
            "second_remnant_over_larger_aggregate": rem.second,
            "largest_remnant_mass_fraction": rem.largest_grains / n,
            "fragments": rem.fragments, "restructuring_rg_change": cls.restructuring}


#: The largest remnant sampled during the run (step, time_s, largest, second, fragments).
REMNANT_FILE = "remnant.csv"


def _history_metrics(history: RemnantHistory, final: Classification,
                     directory: Path) -> tuple[dict[str, Any], list[str]]:
    check = None if history.check is None else history.check["classification"]
    report, warnings = convergence(final, check, None if check is None else history.check["step"],
                                   history.total_steps)
    report["first_contact_step"] = history.first_contact_step
    report["grains_detached_before_contact"] = history.detached_before_contact
    warnings += detachment_warning(history)
    if history.rows:
        import pandas as pd

        pd.DataFrame(history.rows).to_csv(directory / REMNANT_FILE, index=False)
    return report, warnings


def aggregate_metrics(state: dict[str, Any], labels: np.ndarray, r: float, plan: Any,
                      energies: dict[str, float], directory: Path,
                      energy_rows: list[dict[str, float]],
                      history: RemnantHistory) -> dict[str, Any]:
    """Metrics of an aggregate collision; writes ``energy.png``, and the final state as
    ``remnant.dump`` (OVITO-readable, origin and fragment per grain) and ``remnant.png``
    (:mod:`.dust_views`).

    Parameters
    ----------
    state : dict
        The final kernel state (``positions`` m, ``velocities`` m/s, ``contacts`` ids).
    labels : ndarray of int, shape (N,)
        Original aggregate of each grain (0 or 1).
    r : float
        Grain radius, m.
    plan : Plan
        The case's plan (unused here; kept for the engine's call).
    energies : dict
        Final energy bookkeeping, J.
    directory : Path
        The case directory (``energy.png`` and :data:`REMNANT_FILE` go there).
    energy_rows : list of dict
        Energies over time (for the figure).
    history : RemnantHistory
        The remnant sampled during the run (start state, state at two thirds of the run).

    Returns
    -------
    dict
        Outcome class and remnants (:func:`outcome_metrics`), the largest remnant's grains by
        origin (``largest_remnant_origin``), the ten largest fragments
        (``largest_fragments_grains``), the convergence report under
        ``convergence``, its warnings under ``warnings`` (the engine moves them to the case's
        warnings), the largest remnant's structure, fragment sizes, energies.
    """
    x, v = state["positions"], state["velocities"]
    n = len(x)
    idx = contact_indices(state)
    frag = fragments(n, idx)
    if history.start is None:
        raise ValueError("history.start = None: the remnant history holds no start state "
                         "(sample the state before the run)")
    final = classify_state(np.asarray(labels), history.start, x, v, frag)
    sizes = np.bincount(frag)
    order = np.argsort(-sizes, kind="stable")
    big = frag == order[0]
    rel = None
    if len(order) > 1:
        rel = float(np.linalg.norm(v[big].mean(axis=0) - v[frag == order[1]].mean(axis=0)))
    in_big = np.isin(idx, np.flatnonzero(big)).all(axis=1) if len(idx) else np.zeros(0, bool)
    st = structure(x[big], r, int(in_big.sum()))
    conv, warnings = _history_metrics(history, final, directory)
    counts = np.bincount(sizes)
    out = {
        **outcome_metrics(final, n),
        "converged": conv.get("converged"),
        "fragment_size_distribution": {int(k): int(c) for k, c in enumerate(counts) if c},
        "final_relative_speed_m_s": rel,
        **{f"largest_{k}": val for k, val in st.items()},
        "convergence": conv,
        "energy": {k: float(val) for k, val in energies.items()},
        "warnings": warnings,
    }
    out["largest_remnant_origin"] = remnant_origin(labels, frag)
    out["largest_fragments_grains"] = largest_fragments(frag)
    _state_support(out, n, int(big.sum()), len(sizes))
    _plot_energy(directory, energy_rows)
    write_remnant_dump(directory / DUMP_FILE, x, r, labels, frag, int(state.get("step", 0)))
    draw_remnant(directory / PICTURE_FILE, x, labels, frag,
                 f"{n} grains: {final.outcome.value}, largest remnant / larger aggregate "
                 f"{final.remnants.largest:.3f}, {final.remnants.fragments} fragments")
    return out


def _state_support(out: dict[str, Any], n: int, n_largest: int, n_fragments: int) -> None:
    """The sample behind the dust metrics: grains, fragments, grains in the largest fragment."""
    from .support import set_missing, set_support

    set_support(out, "largest_remnant_mass_fraction", grains=n, fragments=n_fragments)
    set_support(out, "largest_filling_factor", grains=n_largest)
    set_support(out, "largest_coordination_number", grains=n_largest)
    if n_fragments < 2:
        set_missing(out, "a single fragment: there is no second body to move relative to",
                    "final_relative_speed_m_s")
    if n_largest < 2:
        set_missing(out, "the largest fragment is one grain: no structure to measure",
                    "largest_filling_factor", "largest_filling_factor_rg")


def _plot_energy(directory: Path, rows: list[dict[str, float]]) -> None:
    if len(rows) < 2:
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r["time_s"] for r in rows]) * 1e9
    fig, ax = plt.subplots(figsize=(6, 4))
    for key in ("kinetic", "stored", "dissipated_breaking", "dissipated_rolling",
                "dissipated_sliding", "dissipated_twisting", "dissipated_damping", "total"):
        vals = np.array([r.get(key, 0.0) for r in rows])
        if np.any(vals != 0):
            ax.plot(t, vals, label=key, lw=2 if key == "total" else 1)
    ax.set_xlabel("time (ns)")
    ax.set_ylabel("energy (J)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(directory / "energy.png", dpi=120)
    plt.close(fig)
