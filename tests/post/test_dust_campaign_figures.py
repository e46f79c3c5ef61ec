"""The dust campaign figures and tables (orchestrator.campaign.dust_figures) on small synthetic
tables: run directories holding only a scene.toml, metrics chosen so the answers are known."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.campaign import dust_figures as df
from orchestrator.campaign.table import write_table
from orchestrator.scene import load_scene
from orchestrator.scene.loader import dump_scene_toml


def _scene(material: str, sizes: list[int], speed: float, b: float) -> dict:
    return {"name": "dust-synthetic", "kind": "aggregate", "seed": 7,
            "effects": ["adhesion", "sliding", "rolling", "twisting"],
            "aggregates": {"material": material, "radius": 1e-7, "structure": "BPCA",
                           "sizes": sizes, "speed": speed, "impact_parameter": b},
            "contact": {"model": "jkr"}}


def _row(tmp_path, campaign: str, k: int, material: str, sizes: list[int], speed: float,
         b: float, largest: float, outcome: str, phi: float | None = 0.14) -> dict:
    run = tmp_path / "root" / "dust-synthetic" / f"{campaign}-{k:03d}"
    run.mkdir(parents=True)
    (run / "scene.toml").write_text(dump_scene_toml(load_scene(_scene(material, sizes, speed, b))))
    n_big = max(sizes)
    return {"campaign": campaign, "step": "main", "case_id": f"{campaign}-{k:03d}",
            "status": "finished", "run_dir": str(run),
            "metric.largest_remnant_over_larger_aggregate": largest,
            "metric.largest_remnant_mass_fraction": largest * n_big / sum(sizes),
            "metric.outcome": outcome, "metric.converged": True,
            "metric.initial_filling_factor": phi}


def _growth_table(tmp_path) -> pd.DataFrame:
    """Ice 20+20: growth linear in speed with b-dependent offsets averaging 0, crossing at
    60 m/s; so u_crit / sqrt(E_break/m) = 60 / 3.82 = 15.7."""
    rows, k = [], 0
    for u in (40.0, 80.0):
        for b, off in ((0.35, 0.3), (0.61, 0.1), (0.79, -0.1), (0.94, -0.3)):
            g = (60.0 - u) / 40.0 + off
            rows.append(_row(tmp_path, "growth", k, "ice", [20, 20], u, b, 1.0 + g,
                             "fragmentation_with_growth" if g > 0 else
                             "fragmentation_without_growth"))
            k += 1
    return pd.DataFrame(rows)


def test_growth_threshold_of_a_known_sweep(tmp_path):
    th = df.growth_thresholds(_growth_table(tmp_path), samples=200)
    assert len(th) == 1
    g = th.iloc[0]
    assert g["u_crit_m_s"] == pytest.approx(60.0, rel=1e-9, abs=0)
    assert g["impact_parameters"] == 4 and g["cases"] == 8
    assert g["speed_scale_m_s"] == pytest.approx(3.82, rel=2e-3, abs=0)  # docs/physics.md, section 3
    assert g["u_crit_over_scale"] == pytest.approx(60.0 / g["speed_scale_m_s"], rel=1e-12, abs=0)
    assert g["u_crit_err_m_s"] > 0
    fig = df.dust_growth(_growth_table(tmp_path / "again"))
    assert fig is not None and len(fig.axes) == 2


def test_ejecta_fit_recovers_momentum_scaling(tmp_path):
    """Largest remnant chosen so that the ejecta are exactly M_proj u / u_crit (in grains)."""
    rows, k = [], 0
    u_crit = 20 * 3.8195  # ice, eq. 12 (docs/physics.md)
    for n_proj in (64, 128, 256):
        for u in (25.0, 50.0, 100.0):
            ej = n_proj * u / u_crit
            n_tot = 1024 + n_proj
            rows.append(_row(tmp_path, "ejecta", k, "ice", [1024, n_proj], u, 0.0,
                             (n_tot - ej) / 1024, "fragmentation_with_growth"))
            k += 1
    table = pd.DataFrame(rows)
    cases, fit = df.ejecta_fit(table)
    # ejecta are rounded to whole grains: exponent 1 within the rounding (<= 0.5 grain of >= 21)
    assert fit.alpha == pytest.approx(1.0, abs=0.02)
    assert fit.alpha_u == pytest.approx(1.0, abs=0.02) and fit.beta == pytest.approx(1.0, abs=0.02)
    assert df.dust_ejecta(table) is not None


def test_regime_figure_takes_whichever_campaign_tables_exist(tmp_path):
    own = pd.DataFrame([
        _row(tmp_path, "own", 0, "ice", [20, 20], 1.0, 0.0, 2.0, "hit_and_stick", 0.14),
        _row(tmp_path, "own", 1, "ice", [20, 20], 200.0, 0.0, 0.3, "fragmentation_without_growth")])
    other = pd.DataFrame([
        _row(tmp_path, "review-dust-bounce", 0, "ice", [20, 20], 5.0, 0.0, 1.0, "bouncing", 0.4),
        _row(tmp_path, "review-dust-bounce", 1, "ice", [20, 20], 5.0, 0.0, 1.0, "bouncing", None)])
    # a case whose scene this version cannot read: drawn from the row's own energy metric
    gone = dict(other.iloc[0], case_id="gone", run_dir=str(tmp_path / "nowhere"),
                **{"metric.impact_energy_over_e_roll": 50.0})
    other = pd.concat([other, pd.DataFrame([gone])], ignore_index=True)
    folder = tmp_path / "root" / "campaigns" / "review-dust-bounce"
    folder.mkdir(parents=True)
    write_table(other, folder, "review-dust-bounce")
    merged = df.campaign_tables(own, ["review-dust-bounce", "review-fig6-compression"])
    assert len(merged) == 5  # the compression campaign has no table: skipped
    cases = df.aggregate_cases(merged)
    # E_imp / E_roll = (1/2) (m N/2) u^2 / E_roll with ice m = 4.189e-18 kg, E_roll = 4.74e-16 J
    hit = cases[cases["outcome"] == "hit_and_stick"].iloc[0]
    assert hit["e_imp_over_e_roll"] == pytest.approx(0.5 * 4.189e-18 * 10 * 1.0 / 4.74e-16,
                                                     rel=2e-3, abs=0)
    fig = df.dust_regime(own, campaigns=["review-dust-bounce", "review-fig6-compression"])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "bouncing (3)" in labels and "hit and stick (1)" in labels
    assert cases[cases["case_id"] == "gone"]["e_imp_over_e_roll"].iloc[0] == 50.0
    assert df.growth_thresholds(merged, samples=10)["cases"].sum() == 4  # 'gone' left out
    assert "1 without a filling factor" in fig.axes[0].get_title()
