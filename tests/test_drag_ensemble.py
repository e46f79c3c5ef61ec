"""Pooling penetrations into one drag fit: synthetic runs with a known drag law plus
correlated noise (the force chains of a real bed), and the campaign figure's grouping."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.campaign.review_figures import drag_ensemble, drag_ensembles
from orchestrator.post.penetration import fit_drag, pooled_drag_fit

RHO, S = 1570.0, math.pi * 0.01**2
C_D, B, C = 1.2, 2.0, 5.0


def _run(rng: np.random.Generator, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """One run: speed 10 -> 2 m/s, drag = law + noise correlated over ~20 samples (sd 20 N)."""
    v = np.linspace(10.0, 2.0, n)
    noise = np.convolve(rng.normal(0, 20.0 * math.sqrt(20), n + 19), np.ones(20) / 20, "valid")
    return v, 0.5 * C_D * RHO * S * v**2 + B * v + C + noise


def test_pooled_fit_recovers_the_law_and_its_interval_covers_the_truth():
    rng = np.random.default_rng(3)
    hits, z = 0, []
    for _ in range(40):
        fit = pooled_drag_fit([_run(rng) for _ in range(4)], RHO, S)
        assert fit["runs"] == 4 and fit["samples"] == 1600 and fit["drag_coefficient_err"] > 0
        hits += abs(fit["drag_coefficient"] - C_D) <= fit["drag_coefficient_ci95"]
        z.append((fit["drag_coefficient"] - C_D) / fit["drag_coefficient_err"])
    # the 95 % interval holds the truth in 38 of 40 trials on average; below 34 (binomial
    # p < 0.01 for a true 95 %) the error would be too small
    assert hits >= 34
    assert abs(np.mean(z)) < 0.6  # no bias beyond ~2 standard errors of the mean of 40 trials


def test_pooling_beats_a_single_run():
    rng = np.random.default_rng(5)
    singles = [fit_drag(*_run(rng), RHO, S)[0] for _ in range(40)]
    pooled = [pooled_drag_fit([_run(rng) for _ in range(4)], RHO, S)["drag_coefficient"]
              for _ in range(10)]
    # four runs pooled: the scatter of C_D shrinks by about sqrt(4) = 2
    assert np.std(pooled) < 0.75 * np.std(singles)


def test_fit_without_the_linear_term():
    rng = np.random.default_rng(4)
    v = np.linspace(10.0, 2.0, 500)
    f = 0.5 * C_D * RHO * S * v**2 + C + rng.normal(0, 0.01, v.size)
    cd, b, c = fit_drag(v, f, RHO, S, linear=False)
    # noise of 0.01 N on 500 samples: measured 5.8e-5 on C_D and 1.3e-4 on c (seeded); the
    # tolerances are ~1/10 of a standard error, set at 17x and 75x those
    assert b == 0.0 and cd == pytest.approx(C_D, rel=1e-3, abs=0) and c == pytest.approx(C, rel=1e-2, abs=0)
    fit = pooled_drag_fit([(v, f), (v, f + 0.02)], RHO, S)
    assert fit["drag_coefficient_no_linear"] == pytest.approx(C_D, rel=1e-3, abs=0)  # as above
    assert fit["drag_coefficient_no_linear_err"] < 1e-3


def test_one_run_gives_no_error():
    rng = np.random.default_rng(1)
    fit = pooled_drag_fit([_run(rng)], RHO, S)
    assert math.isnan(fit["drag_coefficient_err"]) and math.isfinite(fit["drag_coefficient"])
    empty = pooled_drag_fit([], RHO, S)
    assert empty["runs"] == 0 and empty["samples"] == 0 and "drag_coefficient" not in empty
    assert "no run" in empty["missing"]["drag_coefficient"]


def test_campaign_groups_by_physics_and_pools_over_aims(tmp_path):
    rng = np.random.default_rng(2)
    rows = []
    for e in (0.2, 0.8):
        for k, aim in enumerate(([0.0, 0.0], [0.03, 0.0], [0.0, 0.03])):
            d = tmp_path / f"case-{e}-{k}"
            d.mkdir()
            v, f = _run(rng)
            (d / "penetration.json").write_text(json.dumps(
                {"speed_m_s": v.tolist(), "drag_N": f.tolist(), "in_fit": [True] * len(v)}))
            rows.append({"status": "finished", "run_dir": str(d), "case_id": d.name,
                         "contact.restitution": e, "projectile.aim": str(aim),
                         "metric.cross_section_m2": S, "metric.bulk_density_kg_m3": RHO,
                         "metric.drag_coefficient": 1.0})
    groups = drag_ensembles(pd.DataFrame(rows))
    assert list(groups["runs"]) == [3, 3]
    assert sorted(groups["contact.restitution"]) == [0.2, 0.8]
    # three noisy runs per group: within the (wide, t with 2 dof) 95 % interval
    assert all(abs(groups["drag_coefficient"] - C_D) <= groups["drag_coefficient_ci95"])
    # paired with the first group aim by aim; the first against itself is exactly 0
    assert list(groups["paired_runs"]) == [3, 3]
    assert groups["paired_diff_no_linear"].iloc[0] == 0.0
    assert abs(groups["paired_diff_no_linear"].iloc[1]) < 4 * groups["paired_diff_no_linear_err"].iloc[1]
    _check_drag_ensemble_figure(drag_ensemble(pd.DataFrame(rows)), groups)
    assert drag_ensemble(pd.DataFrame(rows).assign(status="failed")) is None


def _check_drag_ensemble_figure(fig, groups) -> None:
    """One axes: per group its binned drag (11 speed bins, error bars) labelled with its pooled
    C_D, and its fitted law as a line; then the three reference curves C_D = 0.5, 1, 2."""
    from figures import figure_summary
    [ax] = figure_summary(fig)
    assert (ax["xlabel"], ax["ylabel"]) == ("speed (m/s)", "drag force (N)")
    assert [n for _label, n in ax["errorbars"]] == [11] * len(groups)
    for (label, _n), (_, g) in zip(ax["errorbars"], groups.iterrows()):
        assert label.startswith(f"{g['group']} ({g['runs']} runs): C_D = {g['drag_coefficient']:.2g}")
    fits = [ln for ln in ax["lines"] if ln[0].startswith("_")]   # unlabelled: the fitted laws
    law_lines = [(x, y) for _label, x, y in fits if len(x) == 100]
    assert len(law_lines) == len(groups)
    for (x, y), (_, g) in zip(law_lines, groups.iterrows()):
        expect = (0.5 * g["drag_coefficient"] * RHO * S * x**2
                  + g["linear_coefficient_N_s_per_m"] * x + g["constant_force_N"])
        np.testing.assert_allclose(y, expect, rtol=1e-12, atol=0)
    refs = [label for label, _x, _y in ax["lines"] if label.startswith("1/2 C_D")]
    assert [r.split("C_D = ")[1] for r in refs] == ["0.5", "1", "2"]
