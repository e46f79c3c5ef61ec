"""Impact into a small settled bed: the bed runs once, the crater is measured, plots appear."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import tomli_w

from conftest import SMALL_BED, needs_liggghts
from figures import saved_figures
from orchestrator import api
from orchestrator.errors import OrchestratorError, SceneError
from orchestrator.scene import load_scene

pytestmark = needs_liggghts
BED_LO, BED_HI = (0.0, 0.0), (0.03, 0.03)
#: what the impact run's post-processor drew, by file name (filled by ``impact_result``)
FIGURES: dict = {}


def _scenes(tmp_path):
    bed = copy.deepcopy(SMALL_BED)
    bed.update(name="bed-for-impact")
    bed["grains"].update(radius=1.5e-3, count=700)
    bed["container"]["hi"] = [0.03, 0.03, 0.12]
    bed["contact"]["softening"] = 1e-3
    bed_path = tmp_path / "bed.toml"
    bed_path.write_text(tomli_w.dumps(bed))
    impact = {
        "name": "impact-test", "kind": "impact", "effects": ["gravity", "walls", "friction"],
        "bed": {"scene": str(bed_path)},
        "projectile": {"material": "quartz", "radius": 3e-3, "speed": 3.0},
        "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-3},
        "crater": {"check_every": 1000, "min_time": 0.02, "max_time": 0.12, "ejecta_every": 100,
                   "profile_every": 2000},
        "output": {"thermo_every": 1000},
    }
    return bed, impact


@pytest.fixture(scope="module")
def impact_result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("impact")
    _, impact = _scenes(tmp)
    with saved_figures() as figs:
        res = api.run(impact, tmp / "runs")
    FIGURES.update(figs)
    return res, tmp


@pytest.mark.slow
def test_impact_runs_its_bed_once_and_makes_a_crater(impact_result):
    res, tmp = impact_result
    assert res.status == "finished"
    beds = list((tmp / "runs" / "bed-for-impact").iterdir())
    assert len(beds) == 1  # the bed ran once
    m = res.metrics
    # a 3 m/s, 3 mm sphere into 1.5 mm grains digs a bowl deeper than a grain radius, whose
    # deepest ring lies under the impact point (within one projectile radius)
    assert m["crater_depth_m"] > 1.5e-3
    assert m["crater_deepest_at_m"] <= 3e-3
    # the projectile ends inside the bowl it dug: below the surface, not below the transient
    # bowl's deepest point (measured 1.35 mm against 3.27 mm)
    assert 0 < m["projectile_penetration_m"] <= m["transient_crater_depth_m"]
    _crater_against_pi_scaling(m, tmp)
    for png in ("crater_profile.png", "ejecta_curve.png"):
        assert (res.path / png).stat().st_size > 1000
    _check_crater_figures(FIGURES, m)


def _crater_against_pi_scaling(m, tmp) -> None:
    """The reference radius is the gravity-regime pi-scaling law for this projectile (quartz,
    3 mm, 3 m/s) and the bed's own bulk density (solid fraction x grain density); the DEM
    crater lies within a factor 2 of it (HH2011's sand constants are fits with ~30 % scatter,
    and grains of half the projectile radius make a coarse bowl; measured 1.18 here, 1.49 for
    the README's review case)."""
    from orchestrator.physics.ejecta import crater_radius_gravity
    from orchestrator.scene.materials import library
    [bed] = list((tmp / "runs" / "bed-for-impact").iterdir())
    bed_metrics = json.loads((bed / "result.json").read_text())["metrics"]
    # the bulk window of this small bed may be too thin: then the whole bed's solid fraction
    key = "solid_fraction" if m["bulk_density_from"] == "bulk window" else "solid_fraction_whole_bed"
    solid = bed_metrics[key]
    quartz = library()["quartz"].density
    assert m["bulk_density_kg_m3"] == pytest.approx(solid * quartz, rel=1e-12, abs=0)
    r_pi = crater_radius_gravity(3e-3, 3.0, quartz, solid * quartz, 9.81)
    assert m["pi_scaling_radius_m"] == pytest.approx(r_pi, rel=1e-12, abs=0)
    if m["crater_radius_m"] is None:  # the bowl reaches the analysed disc's edge: a lower bound
        assert "lower bound" in m["missing"]["crater_radius_m"]
        return
    assert m["crater_radius_over_pi_scaling"] == pytest.approx(m["crater_radius_m"] / r_pi,
                                                               rel=1e-12, abs=0)
    assert 0.5 <= m["crater_radius_over_pi_scaling"] <= 2.0


def _check_crater_figures(figs, m) -> None:
    """crater_profile.png: up to 6 profiles (symmetric about the impact point) and the zero
    line; ejecta_curve.png: the DEM ejecta (one point each) and the HH2011 curve, log-log."""
    [profile] = figs["crater_profile.png"]
    assert profile["xlabel"] == "distance from impact point (mm)"
    if m["crater_radius_m"] is not None:
        assert f"radius {m['crater_radius_m'] * 1e3:.1f} mm" in profile["title"]
    curves = [ln for ln in profile["lines"] if ln[0].startswith("t = ")]
    assert len(curves) == min(6, m["crater_frames"])
    for _label, x, y in curves:
        np.testing.assert_allclose(x, -x[::-1], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(y, y[::-1])
    # the last profile is the final crater: its lowest point is the reported depth
    assert -np.nanmin(curves[-1][2]) == pytest.approx(m["crater_depth_m"] * 1e3, rel=1e-9, abs=0)
    [ejecta] = figs["ejecta_curve.png"]
    assert (ejecta["xscale"], ejecta["yscale"]) == ("log", "log")
    labels = {ln[0]: ln for ln in ejecta["lines"]}
    dem = labels.get(f"DEM ({m['ejecta_count']} ejecta)")
    assert m["ejecta_count"] == 0 or (dem is not None and len(dem[1]) == m["ejecta_count"])
    assert "Housen & Holsapple 2011 (sand)" in labels


@pytest.mark.slow
def test_impact_deck_reads_the_bed_and_renders_only_its_effects(impact_result):
    res, _ = impact_result
    deck = (res.path / "in.deck").read_text()
    cmds = [ln.strip() for ln in deck.splitlines() if ln.strip() and not ln.startswith("#")]
    assert "read_data bed.data" in cmds
    assert not any("insert/pack" in c or "create_atoms" in c for c in cmds)
    assert not any("cohesion" in c or "rolling_friction" in c for c in cmds)
    assert any(c.startswith("dump_modify ejecta") and "thresh z >" in c for c in cmds)


@pytest.mark.slow
def test_second_impact_on_same_bed_reuses_it(impact_result):
    res, tmp = impact_result
    _, impact = _scenes(tmp)
    impact["contact"]["friction"] = 0.1
    impact["crater"]["max_time"] = 0.03
    impact["crater"]["min_time"] = 0.01
    res2 = api.run(impact, tmp / "runs")
    assert res2.case_id != res.case_id
    assert len(list((tmp / "runs" / "bed-for-impact").iterdir())) == 1


def test_impact_refuses_stiffness_switch(tmp_path):
    _, impact = _scenes(tmp_path)
    impact["contact"]["softening"] = 1e-2
    with pytest.raises(SceneError, match="softening"):
        load_scene(impact)


def test_render_of_impact_needs_finished_bed(tmp_path):
    _, impact = _scenes(tmp_path)
    with pytest.raises(OrchestratorError, match="has not finished"):
        api.render(impact, tmp_path / "deck", root=tmp_path / "nothing")


@pytest.mark.slow
def test_penetration_fits_drag_and_dumps_nothing_else(impact_result):
    _, tmp = impact_result
    _, impact = _scenes(tmp)
    pen = {k: v for k, v in impact.items() if k != "crater"}
    pen.update(name="penetration-test", kind="penetration",
               projectile={"material": "steel", "radius": 4e-3, "speed": 4.0, "gap": 0.1},
               penetration={"max_time": 0.05, "min_time": 0.002, "check_every": 200,
                            "track_every": 5})
    res = api.run(pen, tmp / "runs")
    m = res.metrics
    assert res.status == "finished"
    assert m["max_depth_m"] > 1e-3 and m["samples_in_fit"] >= 10
    assert np_isfinite(m["drag_coefficient"]) and m["drag_coefficient_err"] > 0
    _fit_is_the_least_squares_of_its_series(res.path, m)
    files = {p.name for p in res.path.iterdir()}
    assert "drag.png" in files and "projectile.txt" in files
    assert "trajectory.dump" not in files and "ejecta.dump" not in files
    deck = (res.path / "in.deck").read_text()
    assert "dump trajectory" not in deck and "dump ejecta" not in deck
    # the fit window starts fit_from_depth (default 0.5) projectile radii below first contact
    series = json.loads((res.path / "penetration.json").read_text())
    depth = np.array(series["depth_m"])[np.array(series["in_fit"], bool)]
    assert depth.min() >= 0.5 * 4e-3 and m["fit_from_depth_m"] == pytest.approx(2e-3, rel=1e-12, abs=0)
    assert m["speed_at_fit_depth_m_s"] < 4.0


@pytest.mark.slow
def test_penetration_aim_moves_the_impact_point(impact_result):
    _, tmp = impact_result
    _, impact = _scenes(tmp)
    pen = {k: v for k, v in impact.items() if k != "crater"}
    pen.update(name="penetration-aim", kind="penetration",
               projectile={"material": "steel", "radius": 2e-3, "speed": 1.0, "gap": 0.1,
                           "aim": [0.003, -0.002]},
               penetration={"max_time": 0.001, "min_time": 0.001, "check_every": 200})
    deck = api.render(pen, tmp / "aim-deck", root=tmp / "runs")
    data = (deck / "bed.data").read_text().split("Atoms")[1].split("Velocities")[0]
    rows = [ln.split() for ln in data.strip().splitlines() if ln.strip()]
    projectile = max(rows, key=lambda r: int(r[0]))
    centre = [0.5 * (lo + hi) for lo, hi in zip(BED_LO, BED_HI)]
    assert float(projectile[4]) == pytest.approx(centre[0] + 0.003, rel=1e-12, abs=0)
    assert float(projectile[5]) == pytest.approx(centre[1] - 0.002, rel=1e-12, abs=0)


@pytest.mark.parametrize("aim,walled,field", [([0.02, 0.0], True, "projectile.aim[0]"),
                                              ([0.0, -0.02], True, "projectile.aim[1]")])
def test_aim_off_the_bed_is_refused(tmp_path, aim, walled, field):
    _, impact = _scenes(tmp_path)
    impact["projectile"]["aim"] = aim
    with pytest.raises(SceneError) as err:
        load_scene(impact)
    assert err.value.fields == [field] and "side wall" in str(err.value)


def _fit_is_the_least_squares_of_its_series(path, m) -> None:
    """The reported (C_D, b, c) are the least-squares fit of the recorded drag in the window:
    its residuals are orthogonal to the basis 1/2 rho S v^2, v, 1 (normal equations)."""
    series = json.loads((path / "penetration.json").read_text())
    sel = np.array(series["in_fit"], bool)
    v, f = np.array(series["speed_m_s"])[sel], np.array(series["drag_N"])[sel]
    basis = np.column_stack([0.5 * m["bulk_density_kg_m3"] * m["cross_section_m2"] * v**2, v,
                             np.ones_like(v)])
    coef = [m["drag_coefficient"], m["linear_coefficient_N_s_per_m"], m["constant_force_N"]]
    resid = f - basis @ coef
    # each normal equation to round-off against the size of its terms
    scale = np.abs(basis).T @ np.abs(f)
    assert np.all(np.abs(basis.T @ resid) <= 1e-9 * scale)


def np_isfinite(x) -> bool:
    import math
    return x is not None and math.isfinite(x)
