"""Fig. 4 at one speed with the depth friction held fixed: the single-run fit, its k error,
the group error, the campaign figure's grouping by (e, mu), and the penetration observables
of the accuracy maps.  Synthetic trajectories with a known law (tests/test_drag_depth.py)."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from orchestrator.accuracy.observables import get_observable
from orchestrator.campaign.drag_fig4 import drag_fig4_depth, drag_fig4_groups
from orchestrator.post.drag_depth import (drag_at_depth, fit_samples, fixed_depth_fit,
                                          fixed_depth_group_fit, integrate_penetration)

R, RHO_P, RHO_T = 0.01, 2500.0, 1600.0
MASS, AREA = 4.0 / 3.0 * math.pi * R**3 * RHO_P, math.pi * R**2
K, C = 4000.0, 50.0


def _traj(cd: float, speed: float = 70.0, k: float = K):
    return integrate_penetration(speed, MASS, cd, k, C, RHO_T, AREA, dt=1e-5)


def test_fixed_k_fit_recovers_the_law_and_its_k_error_is_the_finite_difference():
    v, z, f = _traj(1.0)
    fit = fixed_depth_fit(v, z, f, RHO_T, AREA, K, k_err=1000.0)
    # noise-free, the law exactly: round-off only
    assert fit["drag_coefficient"] == pytest.approx(1.0, rel=1e-9, abs=0)
    assert fit["constant_force_N"] == pytest.approx(C, rel=1e-7, abs=0)
    # linear in k: moving k by k_err moves C_D by exactly the stated k error
    moved = fixed_depth_fit(v, z, f, RHO_T, AREA, K + 1000.0)["drag_coefficient"]
    assert abs(moved - 1.0) == pytest.approx(fit["drag_coefficient_k_err"], rel=1e-6, abs=0)
    assert fit["drag_coefficient_k_err"] > 1e-3   # z and v^2 correlate, so k matters
    # the wrong k (0 instead of 4000 N/m): the friction, growing as the sphere slows, is read
    # as a larger c and a smaller C_D (measured 0.84)
    assert fixed_depth_fit(v, z, f, RHO_T, AREA, 0.0)["drag_coefficient"] < 0.9


def test_group_error_combines_scatter_and_k():
    runs = [_traj(cd) for cd in (0.9, 1.0, 1.2)]
    fit = fixed_depth_group_fit(runs, RHO_T, AREA, K, k_err=500.0)
    assert fit["runs"] == 3
    assert fit["runs_drag_coefficient"] == pytest.approx([0.9, 1.0, 1.2], rel=1e-8, abs=0)
    assert fit["drag_coefficient"] == pytest.approx(31.0 / 30.0, rel=1e-8, abs=0)
    sd = float(np.std([0.9, 1.0, 1.2], ddof=1))
    assert fit["drag_coefficient_scatter_err"] == pytest.approx(sd / math.sqrt(3), rel=1e-6, abs=0)
    assert fit["drag_coefficient_err"] == pytest.approx(
        math.hypot(fit["drag_coefficient_scatter_err"], fit["drag_coefficient_k_err"]), rel=1e-12, abs=0)
    one = fixed_depth_group_fit(runs[:1], RHO_T, AREA, K, one_run_sd=0.7)
    assert one["runs"] == 1 and one["drag_coefficient_err"] == pytest.approx(0.7, rel=1e-12, abs=0)
    assert math.isnan(fixed_depth_group_fit(runs[:1], RHO_T, AREA, K)["drag_coefficient_err"])
    empty = fixed_depth_group_fit([(np.ones(3),) * 3], RHO_T, AREA, K)
    assert empty["runs"] == 0 and "no run" in empty["note"]


def _case(tmp_path, name, e, mu, aim, cd):
    d = tmp_path / name
    d.mkdir(exist_ok=True)
    v, z, f = _traj(cd)
    (d / "penetration.json").write_text(json.dumps({
        "speed_m_s": v.tolist(), "depth_m": z.tolist(), "drag_N": f.tolist(),
        "in_fit": [True] * len(v)}))
    (d / "scene.toml").write_text(f"[contact]\nrestitution = {e}\nfriction = {mu}\n"
                                  f"[projectile]\nradius = {R}\naim = {aim}\n")
    return {"status": "finished", "run_dir": str(d), "case_id": name,
            "metric.cross_section_m2": AREA, "metric.bulk_density_kg_m3": RHO_T,
            "metric.max_depth_m": float(z.max())}


def _table(tmp_path):
    rows = [_case(tmp_path, f"ref{i}", 0.5, 0.5, aim, cd)
            for i, (aim, cd) in enumerate((([0.0, 0.0], 1.0), ([0.03, 0.0], 1.4)))]
    rows += [_case(tmp_path, "e02", 0.2, 0.5, [0.0, 0.0], 1.1),
             _case(tmp_path, "mu01", 0.5, 0.1, [0.0, 0.0], 0.6)]
    return pd.DataFrame(rows)


def test_groups_by_material_with_the_reference_scatter_for_single_impacts(tmp_path):
    groups = drag_fig4_groups(_table(tmp_path), depth_coefficient_N_per_m=K)
    by = {(g.e, g.mu): g for g in groups.itertuples()}
    assert sorted(by) == [(0.2, 0.5), (0.5, 0.1), (0.5, 0.5)]
    ref, e02, mu01 = by[(0.5, 0.5)], by[(0.2, 0.5)], by[(0.5, 0.1)]
    assert ref.runs == 2 and ref.drag_coefficient == pytest.approx(1.2, rel=1e-8, abs=0)
    sd = float(np.std([1.0, 1.4], ddof=1))
    assert e02.runs == 1 and e02.drag_coefficient_err == pytest.approx(sd, rel=1e-6, abs=0)
    # paired at the common aim [0, 0] with the reference's 1.0
    assert e02.paired_diff == pytest.approx(0.1, rel=1e-6, abs=0) and e02.paired_runs == 1
    assert mu01.paired_diff == pytest.approx(-0.4, rel=1e-6, abs=0)
    assert ref.paired_diff == 0.0 and ref.paired_runs == 2


def test_figure_draws_the_e_and_mu_panels_with_the_reference_lines(tmp_path):
    from figures import figure_summary
    fig = drag_fig4_depth(_table(tmp_path), depth_coefficient_N_per_m=K)
    left, right = figure_summary(fig)
    assert left["title"] == "grain e at mu = 0.5" and right["title"] == "grain mu at e = 0.5"
    assert [lab.split(" (")[0] for lab, _n in left["errorbars"]] == ["e = 0.2", "e = 0.5"]
    assert [lab.split(" (")[0] for lab, _n in right["errorbars"]] == ["mu = 0.1", "mu = 0.5"]
    for ax in (left, right):
        refs = [lab for lab, _x, _y in ax["lines"] if lab.startswith("1/2 C_D")]
        assert [r.split("C_D = ")[1] for r in refs] == ["0.5", "1", "2"]
        assert (ax["xlabel"], ax["ylabel"]) == ("speed (m/s)", "drag force (N)")
    assert drag_fig4_depth(_table(tmp_path).assign(status="failed"),
                           depth_coefficient_N_per_m=K) is None


def test_penetration_observables_read_the_fit_window(tmp_path):
    row = _case(tmp_path, "obs", 0.5, 0.5, [0.0, 0.0], 1.0)
    result = SimpleNamespace(run_dir=row["run_dir"], metrics={
        "bulk_density_kg_m3": RHO_T, "cross_section_m2": AREA})
    samples = fit_samples(row["run_dir"])
    v, z, f = samples
    near = np.abs(z - R) <= 0.1 * R
    assert get_observable("drag_at_one_radius").value(result) == pytest.approx(
        float(f[near].mean()), rel=1e-12, abs=0)
    assert drag_at_depth(samples, 10.0, 0.001) is None      # never that deep
    # b = 0, no depth term: the same fit as k = 0 above (C_D 0.84 instead of 1)
    assert get_observable("drag_coefficient_no_linear").value(result) == pytest.approx(
        fixed_depth_fit(v, z, f, RHO_T, AREA, 0.0)["drag_coefficient"], rel=1e-9, abs=0)
    assert fit_samples(tmp_path) is None
    assert get_observable("drag_at_one_radius").value(
        SimpleNamespace(run_dir=str(tmp_path), metrics={})) is None
