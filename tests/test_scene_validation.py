"""Invalid scenes are refused before anything runs, naming the field, the value and the reason,
and leave no run directory behind."""
from __future__ import annotations

import copy

import pytest

from conftest import SMALL_BED
from orchestrator import api
from orchestrator.errors import ImpossibleCombinationError, SceneError, TimeStepError
from orchestrator.scene import load_scene


def _set(d: dict, path: str, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


_DELETE = object()
CUSTOM = {"density": 2000.0, "youngs_modulus": 1e8, "poisson_ratio": 0.3}

# (description, modification, expected field, expected text in the reason)
INVALID = [
    ("negative radius", ("grains.radius", -1e-3), "grains.radius", "greater than 0"),
    ("zero radius", ("grains.radius", 0.0), "grains.radius", "greater than 0"),
    ("poisson ratio 0.5", ("materials", {"soft": {**CUSTOM, "poisson_ratio": 0.5}}),
     "materials.soft.poisson_ratio", "less than 0.5"),
    ("negative Young's modulus", ("materials", {"soft": {**CUSTOM, "youngs_modulus": -1.0}}),
     "materials.soft.youngs_modulus", "greater than 0"),
    ("restitution above 1", ("contact.restitution", 1.2), "contact.restitution", "less than or equal to 1"),
    ("restitution zero", ("contact.restitution", 0.0), "contact.restitution", "greater than 0"),
    ("negative friction", ("contact.friction", -0.1), "contact.friction", "greater than or equal to 0"),
    ("unknown material", ("grains.material", "unobtainium"), "grains.material", "unknown material"),
    ("unknown effect", ("effects", ["gravity", "walls", "friction", "magnetism"]), "effects[3]",
     "unknown effect"),
    ("missing restitution", ("contact.restitution", _DELETE), "contact.restitution", "required"),
    ("wrong unit type", ("grains.radius", "1 mm"), "grains.radius", "valid number"),
    ("unknown field (typo)", ("grains.radious", 1e-3), "grains.radious", "unknown field"),
    ("box smaller than grains", ("container.hi", [0.002, 0.012, 0.1]), "container.hi[0]",
     "smaller than two grain diameters"),
    ("box inside out", ("container.hi", [-0.01, 0.012, 0.1]), "container", "must exceed"),
    ("zero grains", ("grains.count", 0), "grains.count", "greater than 0"),
    ("friction effect without parameter", ("contact.friction", _DELETE), "contact.friction",
     "needs this parameter"),
    ("parameter without its effect", ("contact.rolling_friction", 0.1), "contact.rolling_friction",
     "not in effects"),
    ("bed without gravity", ("effects", ["walls", "friction"]), "effects", "gravity"),
    ("unknown kind", ("kind", "volcano"), "kind", "scene kind"),
    ("unknown dump column", ("output.columns", ["id", "x", "charge"]), "output.columns", "unknown dump column"),
    ("softening above 1", ("contact.softening", 2.0), "contact.softening", "less than or equal to 1"),
    ("bad scene name", ("name", "../escape"), "name", "may contain letters"),
    ("size fractions not summing to 1",
     ("grains.distribution", [{"radius": 1e-3, "fraction": 0.5}, {"radius": 8e-4, "fraction": 0.4}]),
     "grains", "sum to"),
    ("boolean for a number", ("contact.restitution", True), "contact.restitution", "valid number"),
]


@pytest.mark.parametrize("desc,mod,field,reason", INVALID, ids=[c[0] for c in INVALID])
def test_invalid_scene_refused_before_run(tmp_path, desc, mod, field, reason):
    data = _set(SMALL_BED, *mod)
    if desc == "size fractions not summing to 1":
        del data["grains"]["radius"]
    with pytest.raises(SceneError) as info:
        api.run(data, tmp_path / "runs")
    err = info.value
    assert any(f.startswith(field) for f in err.fields), (err.fields, str(err))
    assert reason.lower() in str(err).lower(), str(err)
    # the message names the field and shows the value
    line = next(ln for ln in str(err).splitlines() if ln.strip().startswith(field))
    assert "=" in line and ":" in line
    assert not (tmp_path / "runs").exists(), "a refused scene must leave no run directory"


def test_dt_above_bound_refused_with_numbers(tmp_path):
    data = _set(SMALL_BED, "time", {"dt": 1e-3})
    with pytest.raises(TimeStepError) as info:
        api.run(data, tmp_path / "runs")
    msg = str(info.value)
    assert "time.dt = 0.001" in msg and "tau_Hertz" in msg and "allow_large_dt" in msg
    assert not (tmp_path / "runs").exists()


def test_dt_above_bound_accepted_when_allowed():
    data = _set(SMALL_BED, "time", {"dt": 1e-4, "allow_large_dt": True})
    from orchestrator.plan import make_plan
    plan = make_plan(load_scene(data))
    assert plan.timestep.dt == 1e-4 and plan.timestep.dt_over_tau > 0.05


def test_guard_refuses_rolling_without_friction(tmp_path):
    data = _set(SMALL_BED, "effects", ["gravity", "walls", "rolling_resistance"])
    data["contact"].pop("friction")
    data["contact"]["rolling_friction"] = 0.1
    with pytest.raises(ImpossibleCombinationError) as info:
        api.run(data, tmp_path / "runs")
    assert "needs 'friction'" in str(info.value)
    assert not (tmp_path / "runs").exists()


def test_guard_refuses_overfull_pour_region(tmp_path):
    data = _set(SMALL_BED, "grains.count", 5000)
    with pytest.raises(ImpossibleCombinationError) as info:
        api.run(data, tmp_path / "runs")
    assert "container.hi[2]" in str(info.value) and "at least" in str(info.value)
    assert not (tmp_path / "runs").exists()


def test_all_problems_reported_at_once():
    data = _set(_set(SMALL_BED, "grains.radius", -1.0), "contact.restitution", 3.0)
    with pytest.raises(SceneError) as info:
        load_scene(data)
    assert {"grains.radius", "contact.restitution"} <= set(info.value.fields)


def test_set_override_is_validated_like_the_file():
    with pytest.raises(SceneError) as info:
        load_scene("bed-quick", ["contact.restitution=1.5"])
    assert info.value.fields == ["contact.restitution"]
    sc = load_scene("bed-quick", ["contact.friction=0.1", "grains.count=1000"])
    assert sc.contact.friction == 0.1 and sc.grains.count == 1000


def test_set_override_bad_syntax():
    with pytest.raises(SceneError, match="FIELD=VALUE"):
        load_scene("bed-quick", ["contact.friction"])


def test_toml_roundtrip_of_every_preset():
    from orchestrator.scene import dump_scene_toml, preset_names
    import tomllib
    for name in preset_names():
        sc = load_scene(name)
        again = load_scene(tomllib.loads(dump_scene_toml(sc)))
        assert again == sc, name


def test_unknown_scene_source():
    with pytest.raises(SceneError, match="neither a TOML file nor a bundled preset"):
        load_scene("no-such-preset")


def test_invalid_toml_names_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("name = \n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(p)
