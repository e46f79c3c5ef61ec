"""The campaign's dust figure and report read the outcome classes."""
from __future__ import annotations

import pandas as pd

from orchestrator import api
from orchestrator.campaign.report import summary_columns
from orchestrator.campaign.review_figures import dust_remnant


def _row(tmp_path, sizes, speed):
    scene = {"name": "dust-figure", "kind": "aggregate", "seed": 7,
             "effects": ["adhesion", "sliding", "rolling", "twisting"],
             "aggregates": {"material": "ice", "radius": 1e-7, "structure": "BPCA",
                            "sizes": sizes, "speed": speed},
             "contact": {"model": "jkr"}, "output": {"dump_every": 10**9}}
    res = api.run(scene, tmp_path)
    row = {"step": "main", "case_id": res.case_id, "status": res.status,
           "aggregates.speed": speed, "run_dir": str(res.path)}
    row.update({f"metric.{k}": v for k, v in res.metrics.items()
                if v is None or isinstance(v, (bool, int, float, str))})
    return row


def test_dust_remnant_marks_each_case_with_its_class(tmp_path):
    table = pd.DataFrame([_row(tmp_path, [1, 1], 3.0), _row(tmp_path, [1, 1], 20.0),
                          _row(tmp_path, [20, 20], 300.0)])
    fig = dust_remnant(table)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert {"hit and stick", "bouncing", "fragmentation without growth",
            "growth boundary"} <= set(labels)
    assert "metric.outcome" in summary_columns(table)
