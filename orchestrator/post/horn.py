"""Sampler-horn recovery: which launched grains reach the catcher (review Fig. 5).

Two fractions are reported: of the launched grain mass as laid (a uniform layer), and weighted
as the Housen & Holsapple ejecta law distributes mass (dM/dx ~ x^2 against a layer's dA/dx ~ x,
so each grain counts with weight ~ x, its distance from the impact point).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .dump_text import DumpReader
from .support import set_missing, set_support


def caught_ids(catcher_dump: Path) -> set[int]:
    """Ids of grains that were ever above the catcher line."""
    ids: set[int] = set()
    if not catcher_dump.exists():
        return ids
    with DumpReader(catcher_dump) as reader:
        for fr in reader:
            if fr.n_atoms:
                ids.update(int(i) for i in fr["id"])
    return ids


def analyse_horn(case: Path) -> dict[str, Any]:
    """Recovery fractions of a horn case; writes ``horn_recovery.png``."""
    launch = json.loads((case / "launch.json").read_text())
    ids = np.array(launch["id"])
    x = np.array(launch["x_m"])
    speed = np.array(launch["speed_m_s"])
    caught = np.isin(ids, sorted(caught_ids(case / "catcher.dump")))
    if len(ids) == 0:
        out: dict[str, Any] = {"launched_grains": 0, "caught_grains": 0}
        set_missing(out, "no grain was launched", "recovered_mass_fraction",
                    "recovered_fraction_hh_weighted")
        return out
    weights = x / x.sum()
    p = float(caught.mean())
    out = {"launched_grains": int(len(ids)), "caught_grains": int(caught.sum()),
           "recovered_mass_fraction": p,
           # binomial standard error of a fraction of independent grains
           "recovered_mass_fraction_err": float(np.sqrt(p * (1.0 - p) / len(ids))),
           "recovered_fraction_hh_weighted": float(weights[caught].sum()),
           "recovered_mass_kg": float(caught.sum() * launch["mass_kg"]),
           "launch_speed_min_m_s": float(speed.min()), "launch_speed_max_m_s": float(speed.max())}
    set_support(out, "recovered_mass_fraction", grains=int(len(ids)))
    _plot(case, speed, caught, out)
    return out


def _plot(case: Path, speed: np.ndarray, caught: np.ndarray, m: dict[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = np.geomspace(speed.min(), speed.max() * 1.0001, 12)
    idx = np.digitize(speed, bins) - 1
    frac = [caught[idx == k].mean() if np.any(idx == k) else np.nan for k in range(len(bins) - 1)]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.semilogx(np.sqrt(bins[:-1] * bins[1:]), frac, "o-")
    ax.set_xlabel("launch speed (m/s)")
    ax.set_ylabel("fraction reaching the catcher")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"recovered {m['recovered_mass_fraction']:.1%} of launched mass")
    fig.tight_layout()
    fig.savefig(case / "horn_recovery.png", dpi=120)
    plt.close(fig)
