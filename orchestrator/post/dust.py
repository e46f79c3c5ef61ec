"""Dust-aggregate collision analysis: fragments, the largest remnant, sticking or bouncing,
structure (filling factor, coordination) and the energy channels over time.

Fragments are the connected components of the final contact graph.  The collision *stuck*
when the largest fragment holds grains of both aggregates, *bounced* when the two largest
fragments are the two (nearly whole) aggregates, and *fragmented* otherwise.  Filling factor:
phi = N r^3 / R_c^3 with R_c = sqrt(5/3) R_g (PHYSICS.md §3; the alternative with R_g itself
is (5/3)^(3/2) ~ 2.15 times larger and is reported as ``filling_factor_rg``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

#: A fragment holding at least this fraction of an aggregate's grains counts as that aggregate.
WHOLE = 0.9


def fragments(n: int, contact_index: np.ndarray) -> np.ndarray:
    """Fragment label of every grain from the contact pairs (P, 2) of 0-based indices."""
    if len(contact_index) == 0:
        return np.arange(n)
    i, j = contact_index[:, 0], contact_index[:, 1]
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def structure(x: np.ndarray, r: float, n_contacts: int) -> dict[str, float]:
    """Radius of gyration (m), filling factors (both definitions), coordination number."""
    n = len(x)
    rg = float(np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean())) if n > 1 else r
    rc = math.sqrt(5.0 / 3.0) * rg
    return {"radius_of_gyration_m": rg, "filling_factor": n * r**3 / rc**3 if rg > 0 else None,
            "filling_factor_rg": n * r**3 / rg**3 if rg > 0 else None,
            "coordination_number": 2.0 * n_contacts / n}


def aggregate_metrics(state: dict[str, Any], labels: np.ndarray, r: float, plan: Any,
                      energies: dict[str, float], directory: Path,
                      energy_rows: list[dict[str, float]]) -> dict[str, Any]:
    """Metrics of an aggregate collision (see module docstring); writes ``energy.png``."""
    x, v = state["positions"], state["velocities"]
    n = len(x)
    idx = (np.asarray(state["contacts"], dtype=np.int64) - 1).reshape(-1, 2)
    frag = fragments(n, idx)
    sizes = np.bincount(frag)
    order = np.argsort(-sizes)
    big = frag == order[0]
    n_a = int((labels == 0).sum())
    both = bool((labels[big] == 0).any() and (labels[big] == 1).any())
    outcome = "stuck" if both else "fragmented"
    if not both and len(order) > 1:
        second = frag == order[1]
        la, lb = labels[big], labels[second]
        whole = lambda sel, lab: (labels[sel] == lab).sum() >= WHOLE * (labels == lab).sum()  # noqa: E731
        if (whole(big, la[0]) and whole(second, lb[0]) and la[0] != lb[0]):
            outcome = "bounced"
    rel = None
    if len(order) > 1:
        v1 = v[frag == order[0]].mean(axis=0)
        v2 = v[frag == order[1]].mean(axis=0)
        rel = float(np.linalg.norm(v1 - v2))
    in_big = np.isin(idx, np.flatnonzero(big)).all(axis=1) if len(idx) else np.zeros(0, bool)
    st = structure(x[big], r, int(in_big.sum()))
    counts = np.bincount(sizes)
    dist = {int(k): int(c) for k, c in enumerate(counts) if c}
    out = {
        "outcome": outcome, "stuck": outcome == "stuck",
        "largest_remnant_mass_fraction": float(sizes[order[0]] / n),
        "largest_remnant_over_larger_aggregate": float(sizes[order[0]] / max(n_a, n - n_a)),
        "fragments": int(len(sizes)),
        "fragment_size_distribution": dist,
        "final_relative_speed_m_s": rel,
        **{f"largest_{k}": val for k, val in st.items()},
        "energy": {k: float(val) for k, val in energies.items()},
    }
    _state_support(out, n, int(big.sum()), len(sizes))
    _plot_energy(directory, energy_rows)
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
