"""The speed-ensemble drag figure: the pooled depth-aware fit over a campaign's impacts at
several speeds recovers a known law (synthetic trajectories from tests/test_drag_depth.py's
integrator), groups impacts by speed, and draws the speed and depth parts of the fit."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.campaign.drag_speeds import drag_speed_ensemble, speed_ensemble_fit
from orchestrator.post.drag_depth import integrate_penetration

R, RHO_P, RHO_T = 0.01, 2500.0, 1600.0
MASS, AREA = 4.0 / 3.0 * math.pi * R**3 * RHO_P, math.pi * R**2
CD, K, C = 1.3, 4000.0, 50.0


def _case(tmp_path, name, speed, cd=CD):
    d = tmp_path / name
    d.mkdir()
    v, z, f = integrate_penetration(speed, MASS, cd, K, C, RHO_T, AREA, dt=1e-5)
    (d / "penetration.json").write_text(json.dumps({
        "speed_m_s": v.tolist(), "depth_m": z.tolist(), "drag_N": f.tolist(),
        "in_fit": [True] * len(v)}))
    return {"status": "finished", "run_dir": str(d), "case_id": name,
            "metric.cross_section_m2": AREA, "metric.bulk_density_kg_m3": RHO_T}


def _table(tmp_path, cds=(CD,) * 8):
    speeds = [10.0, 10.0, 20.0, 20.0, 40.0, 40.0, 70.0, 70.0]
    return pd.DataFrame([_case(tmp_path, f"c{i}", s, cd)
                         for i, (s, cd) in enumerate(zip(speeds, cds))])


def test_pooled_fit_over_speeds_recovers_the_law(tmp_path):
    fit, cases = speed_ensemble_fit(_table(tmp_path))
    assert fit["runs"] == 8 and len(cases) == 8
    # noise-free, one law for all: round-off only, and no scatter between impacts
    assert fit["drag_coefficient"] == pytest.approx(CD, rel=1e-7, abs=0)
    assert fit["depth_coefficient_N_per_m"] == pytest.approx(K, rel=1e-6, abs=0)
    assert fit["constant_force_N"] == pytest.approx(C, rel=1e-6, abs=0)
    assert fit["drag_coefficient_err"] < 1e-6
    # pooled over speeds, v^2 and z are far less collinear than inside one impact
    assert fit["speed_depth_correlation"] > -0.9
    assert sorted({c["speed"] for c in cases}) == [10.0, 20.0, 40.0, 70.0]


def test_scatter_between_impacts_shows_in_the_error(tmp_path):
    fit, _ = speed_ensemble_fit(_table(tmp_path, cds=(1.1, 1.5) * 4))
    assert fit["drag_coefficient"] == pytest.approx(1.3, abs=0.1)
    assert 0.01 < fit["drag_coefficient_err"] < 0.5


def test_figure_has_one_series_per_speed_and_both_parts_of_the_fit(tmp_path):
    from figures import figure_summary
    fig = drag_speed_ensemble(_table(tmp_path))
    left, right = figure_summary(fig)
    labels = [lab for lab, _n in left["errorbars"]]
    assert labels == [f"2 impacts from {s} m/s" for s in (10, 20, 40, 70)]
    fits = [lab for lab, _x, _y in left["lines"] if lab.startswith("fit:")]
    assert len(fits) == 1 and fits[0].startswith("fit: C_D = 1.3 +- ")
    refs = [lab for lab, _x, _y in left["lines"] if lab.startswith("1/2 C_D")]
    assert [r.split("C_D = ")[1] for r in refs] == ["0.5", "1", "2"]
    assert any(lab.startswith("fit: k = 4e+03") for lab, _x, _y in right["lines"])
    assert right["xlabel"] == "depth below first contact (mm)"


def test_no_finished_case_draws_nothing(tmp_path):
    table = _table(tmp_path).assign(status="failed")
    assert speed_ensemble_fit(table) == ({}, [])
    assert drag_speed_ensemble(table) is None


def test_impacts_are_grouped_by_the_scenes_speed_not_the_fit_start(tmp_path):
    # the fit window starts 0.5 R down, where impacts at one nominal speed have slowed by
    # different amounts: the group is the scene's projectile.speed
    table = _table(tmp_path)
    for i, speed in enumerate([10.0, 10.0, 20.0, 20.0, 40.0, 40.0, 70.0, 70.0]):
        (tmp_path / f"c{i}" / "scene.toml").write_text(f"[projectile]\nspeed = {speed}\n")
    path = tmp_path / "c1" / "penetration.json"
    data = json.loads(path.read_text())
    data["in_fit"] = [i > 40 for i in range(len(data["in_fit"]))]   # starts slower
    path.write_text(json.dumps(data))
    _, cases = speed_ensemble_fit(table)
    assert [c["speed"] for c in cases] == [10.0, 10.0, 20.0, 20.0, 40.0, 40.0, 70.0, 70.0]
    assert cases[1]["samples"][0][0] < 9.5
