"""The compression and bounce figures draw what the campaign tables hold."""
from __future__ import annotations

import pandas as pd

from orchestrator.campaign.dust_structure_figures import dust_bounce_map, dust_compression
from orchestrator.campaign.figures import get_figure


def _compression_table() -> pd.DataFrame:
    rows = []
    for mat, ratios in (("ice", [1.0, 0.99, 0.9, 0.75]), ("silicate", [1.0, 0.97, None, 0.8])):
        for e, q in zip([0.01, 0.3, 3.0, 100.0], ratios):
            rows.append({"status": "finished", "case_id": f"{mat}{e}",
                         "aggregates.material": mat, "aggregates.sizes": "[128, 128]",
                         "metric.impact_energy_over_e_roll": e,
                         "metric.compression_rg_ratio": q,
                         "metric.compression_rg_ratio_at_check": q,
                         "metric.largest_fractal_dimension": 2.0 + (1.0 - (q or 1.0)),
                         "metric.hit_and_stick_fractal_dimension": 2.0})
    return pd.DataFrame(rows)


def test_dust_compression_draws_one_line_per_material_and_the_review_marks():
    fig = dust_compression(_compression_table())
    left = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    right = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert {"ice", "silicate", "review: onset (0.1-1) E_roll"} <= set(left)
    assert "review: compressed D ~ 2.5" in right
    assert get_figure("dust_compression") is dust_compression
    assert dust_compression(pd.DataFrame({"status": ["failed"]})) is None


def test_dust_bounce_map_marks_classes_against_measured_structure():
    table = pd.DataFrame([
        {"status": "finished", "case_id": "a", "aggregates.speed": 5.0,
         "metric.initial_filling_factor": 0.14, "metric.initial_coordination_number": 2.0,
         "metric.outcome": "hit_and_stick"},
        {"status": "finished", "case_id": "b", "aggregates.speed": 20.0,
         "metric.initial_filling_factor": 0.5, "metric.initial_coordination_number": 5.9,
         "metric.outcome": "bouncing"}])
    fig = dust_bounce_map(table)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert {"hit and stick", "bouncing", "review: bouncing above 30 %"} <= set(labels)
    assert get_figure("dust_bounce_map") is dust_bounce_map
