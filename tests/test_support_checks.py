"""Pre-run support checks: a scene that cannot give its headline metric is warned about, or
refused under ``run --strict``, before anything runs."""
from __future__ import annotations

import copy
import math
import warnings

import pytest
import tomli_w
from click.testing import CliRunner

from conftest import SMALL_BED
from orchestrator.cli import cli
from orchestrator.errors import SceneError
from orchestrator.scene import load_scene
from orchestrator.scene.validate import load_dependencies
from orchestrator.scene.support import (SupportWarning, expected_bed_height,
                                        expected_stopping_depth, strict_support,
                                        support_problems, support_warnings)


def test_bed_quick_has_its_bulk_window():
    with warnings.catch_warnings():
        warnings.simplefilter("error", SupportWarning)
        sc = load_scene("bed-quick")
    assert support_problems(sc, load_dependencies(sc)) == []
    # 8000 grains of 1 mm in 30 mm x 30 mm at phi = 0.6 (the settled bed is 65.5 mm: phi 0.57)
    assert expected_bed_height(sc) == pytest.approx(8000 * 4 / 3 * math.pi * 1e-9 / (9e-4 * 0.6),
                                                    rel=1e-12, abs=0)


def test_shallow_bed_warns_and_strict_refuses():
    with pytest.warns(SupportWarning, match="7.76 mm high .* below the 1 d minimum"):
        sc = load_scene("bed-quick", ["grains.count=1000"])
    assert support_warnings(sc, load_dependencies(sc))[0].startswith("before the run: grains.count = 1000")
    with strict_support(), pytest.raises(SceneError, match="grains.count = 1000"):
        load_scene("bed-quick", ["grains.count=1000"])


def test_small_test_bed_is_flagged_for_its_grain_count():
    with pytest.warns(SupportWarning, match="about 26 grains, below the 200 minimum"):
        load_scene(copy.deepcopy(SMALL_BED))


def test_narrow_box_is_flagged():
    bed = copy.deepcopy(SMALL_BED)
    bed["container"]["hi"] = [0.007, 0.007, 0.5]
    with pytest.warns(SupportWarning, match="narrower than the 8 mm"):
        load_scene(bed)


def _bed_file(tmp_path, hi, count):
    bed = copy.deepcopy(SMALL_BED)
    bed["container"]["hi"] = hi
    bed["grains"]["count"] = count
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(bed))
    return path


def test_crater_box_too_small_for_the_expected_crater(tmp_path):
    impact = {"name": "impact-x", "kind": "impact", "effects": ["gravity", "walls", "friction"],
              "bed": {"scene": str(_bed_file(tmp_path, [0.03, 0.03, 0.1], 4000))},
              "projectile": {"material": "quartz", "radius": 3e-3, "speed": 30.0},
              "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-4}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SupportWarning)
        sc = load_scene(impact)
    probs = support_problems(sc, load_dependencies(sc))
    assert probs and probs[0][0] == "bed.scene" and "does not fit in the analysed disc" in probs[0][2]
    slow = copy.deepcopy(impact)
    slow["projectile"].update(radius=1e-3, speed=0.05)  # a crater narrower than 2 grains
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SupportWarning)
        probs = support_problems(load_scene(slow), load_dependencies(load_scene(slow)))
    assert [p[0] for p in probs] == ["projectile.radius"] and "narrower than 2" in probs[0][2]


def test_penetration_bed_shallower_than_the_stopping_depth(tmp_path):
    pen = {"name": "pen-x", "kind": "penetration", "effects": ["gravity", "walls", "friction"],
           "bed": {"scene": str(_bed_file(tmp_path, [0.04, 0.04, 0.1], 3000))},
           "projectile": {"material": "steel", "radius": 5e-3, "speed": 2.0},
           "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-4}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SupportWarning)
        sc = load_scene(pen)
    bed = load_scene(pen["bed"]["scene"])
    L = expected_stopping_depth(sc, bed)
    # (8/3) R rho_steel / (phi rho_quartz) with C_D = 1
    assert L == pytest.approx(8 / 3 * 5e-3 * 7850 / (0.6 * 2650), rel=1e-12, abs=0)  # round-off
    probs = support_problems(sc, load_dependencies(sc))
    assert probs and "stopping length" in probs[0][2]
    with strict_support(), pytest.raises(SceneError, match="stopping length"):
        load_scene(pen)


def test_run_strict_refuses_before_running(tmp_path):
    res = CliRunner().invoke(cli, ["run", "bed-quick", "--set", "grains.count=1000", "--strict",
                                   "--out", str(tmp_path)])
    assert res.exit_code == 2, res.output
    assert "below the 1 d minimum" in res.output
    assert not any(tmp_path.iterdir())  # nothing ran
