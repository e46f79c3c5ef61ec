"""The sampler horn: an STL mesh made with trimesh, grains launched by the ejecta law, walls with
their own type, and a recovery fraction that depends on the wall's dissipation."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import needs_liggghts
from orchestrator import api
from orchestrator.errors import SceneError
from orchestrator.geometry import HornGeometry, horn_mesh
from orchestrator.physics.launch import floor_layer
from orchestrator.scene import load_scene

HORN = {
    "name": "horn-test", "kind": "horn", "effects": ["gravity", "walls", "friction"],
    "gravity": {"magnitude": 1e-4},
    "horn": {"cylinder_radius": 0.05, "cylinder_length": 0.15, "cone_length": 0.1,
             "top_radius": 0.02, "catcher_height": 0.03, "sections": 24},
    "grains": {"material": "glass", "radius": 2.5e-3, "count": 60},
    "launch": {"min_distance": 0.012, "max_time": 0.5, "check_every": 2000, "catch_every": 200},
    "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-2,
                "pairs": [{"between": ["glass", "aluminium"], "restitution": 0.9, "friction": 0.1}]},
    "output": {"thermo_every": 2000},
}


def test_horn_mesh_is_a_surface_of_revolution():
    g = HornGeometry(0.1, 0.6, 0.4, 0.03, 0.05, sections=32)
    m = horn_mesh(g)
    v = m.vertices
    r = np.hypot(v[:, 0], v[:, 1])
    # every vertex lies on the profile: r = R on the cylinder, linear in z on the cone
    on_cyl = v[:, 2] <= 0.6 + 1e-12
    assert np.allclose(r[on_cyl], 0.1, rtol=1e-12, atol=0)
    cone = ~on_cyl
    assert np.allclose(r[cone], 0.1 + (0.03 - 0.1) * (v[cone, 2] - 0.6) / 0.4, rtol=1e-12, atol=0)
    assert np.allclose(m.bounds, [[-0.1, -0.1, 0.0], [0.1, 0.1, 1.0]], rtol=1e-12, atol=0)


def test_floor_layer_has_no_overlaps():
    x = floor_layer(0.1, 2.5e-3, 500, 0.02, seed=3)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(x).query(x, k=2)
    assert d[:, 1].min() >= 2 * 2.5e-3
    rho = np.hypot(x[:, 0], x[:, 1])
    assert rho.min() >= 0.02 and rho.max() <= 0.1 - 2.5e-3


def test_horn_refuses_shared_wall_material():
    bad = copy.deepcopy(HORN)
    bad["horn"]["wall_material"] = "glass"
    with pytest.raises(SceneError, match="own atom type"):
        load_scene(bad)


def test_horn_refuses_overfull_floor():
    bad = copy.deepcopy(HORN)
    bad["grains"]["count"] = 5000
    with pytest.raises(SceneError, match="one layer"):
        load_scene(bad)


@needs_liggghts
@pytest.mark.slow
def test_horn_recovery_falls_with_wall_restitution_and_friction(tmp_path):
    bouncy = api.run(HORN, tmp_path)  # wall e = 0.9, mu = 0.1
    rough_scene = copy.deepcopy(HORN)
    rough_scene["contact"]["pairs"][0].update(restitution=0.9, friction=0.9)
    rough = api.run(rough_scene, tmp_path)
    soft_scene = copy.deepcopy(HORN)
    soft_scene["contact"]["pairs"][0].update(restitution=0.1, friction=0.1)
    soft = api.run(soft_scene, tmp_path)
    deck = (bouncy.path / "in.deck").read_text()
    assert "fix horn_mesh all mesh/surface file horn.stl type 2" in deck
    assert "coefficientRestitution peratomtypepair 2 0.5 0.9 0.9 0.5" in deck
    assert (bouncy.path / "horn_recovery.png").exists()
    f = {k: r.metrics["recovered_mass_fraction"] for k, r in
         (("e0.9 mu0.1", bouncy), ("e0.9 mu0.9", rough), ("e0.1 mu0.1", soft))}
    # few grain-grain contacts, so the wall's e and mu decide (review Fig. 5): grains that
    # bounce off the cone fall back, grains that lose their normal speed slide up into the
    # catcher. Measured on this 60-grain horn: 0.97 / 0.45 / 0.25 for (0.1, 0.1) / (0.9, 0.1)
    # / (0.9, 0.9); the margins below are a third of the measured gaps.
    assert f["e0.1 mu0.1"] > f["e0.9 mu0.1"] + 0.15, f
    assert f["e0.9 mu0.1"] > f["e0.9 mu0.9"] + 0.05, f
    # the review's Fig. 5 from these cases, as a campaign report would draw it
    import pandas as pd
    from orchestrator.campaign.review_figures import horn_recovery
    table = pd.DataFrame([{"status": r.status, "run_dir": r.run_dir, "case_id": r.case_id,
                           "contact.pairs[0].restitution": e, "contact.pairs[0].friction": mu,
                           "metric.recovered_mass_fraction": r.metrics["recovered_mass_fraction"]}
                          for r, e, mu in ((bouncy, 0.9, 0.1), (rough, 0.9, 0.9), (soft, 0.1, 0.1))])
    # the figure: one series per wall friction, points sorted by restitution, fractions in [0, 1]
    from figures import figure_summary
    [ax] = figure_summary(horn_recovery(table))
    assert ax["xlabel"] == "grain-wall restitution" and ax["ylim"] == (0.0, 1.0)
    series = {label: (x.tolist(), y.tolist()) for label, x, y in ax["lines"]}
    assert series == {"wall mu = 0.1": ([0.1, 0.9], [f["e0.1 mu0.1"], f["e0.9 mu0.1"]]),
                      "wall mu = 0.9": ([0.9], [f["e0.9 mu0.9"]])}
