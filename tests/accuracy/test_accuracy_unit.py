"""The accuracy sweep's pieces without LIGGGHTS: knobs, observables, errors, Pareto, report, CLI."""
from __future__ import annotations

import copy
import json
import math

import pytest
from click.testing import CliRunner

from conftest import PAIR, SMALL_BED
from orchestrator.accuracy import knobs as knobs_mod
from orchestrator.accuracy.knobs import Knob, get_knob, knobs_for, register_knob
from orchestrator.accuracy.observables import (Observable, get_observable, observables_for,
                                               register_observable)
from orchestrator.accuracy.report import format_table, rows, write_outputs
from orchestrator.accuracy.sweep import (AccuracyError, Sweep, Variant, finish, pareto_front,
                                         recommend, run_sweep)
from orchestrator.api import Result
from orchestrator.cli import cli
from orchestrator.plan import make_plan
from orchestrator.scene import load_scene


def _impact(tmp_path, bed_seed: int = 1) -> dict:
    import tomli_w

    bed = copy.deepcopy(SMALL_BED)
    bed["seed"] = bed_seed
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(bed))
    return {"name": "impact-acc", "kind": "impact", "effects": ["gravity", "walls", "friction"],
            "bed": {"scene": str(path), "set": ["grains.count=300"]},
            "projectile": {"material": "quartz", "radius": 2e-3, "speed": 3.0},
            "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-4}}


def test_liggghts_knob_set_and_unknown_knob():
    assert {"dt", "softening", "skin", "seed"} <= set(knobs_for("liggghts"))
    with pytest.raises(KeyError, match="no knob 'cfl' for engine 'liggghts'"):
        get_knob("cfl", "liggghts")
    assert knobs_for("no-such-engine") == {}


def test_dt_knob_sets_dt_from_tau_and_allows_large_dt_only_above_the_bound():
    sc = load_scene(copy.deepcopy(PAIR))
    plan = make_plan(sc)
    knob = get_knob("dt", "liggghts")
    tau = plan.timestep.tau_hertz
    assert knob.overrides(sc, plan, 0.2) == [f"time.dt={0.2 * tau!r}", "time.allow_large_dt=true"]
    assert knob.overrides(sc, plan, 0.01) == [f"time.dt={0.01 * tau!r}"]
    # every override is accepted by the scene loader (the guard passes where it must)
    for f in (0.2, 0.05, 0.01):
        assert load_scene(copy.deepcopy(PAIR), knob.overrides(sc, plan, f)).time.dt == pytest.approx(f * tau, rel=1e-12, abs=0)
    settings = knob.settings(sc, plan)
    values = [s.value for s in settings]
    assert values == sorted(values)  # most accurate (smallest dt/tau) first
    own = [s for s in settings if s.is_scene_setting]
    # the default rule is capped by the Rayleigh time: dt/tau = 0.0156, not 1/20
    assert len(own) == 1 and own[0].overrides == [] and own[0].value == pytest.approx(plan.timestep.dt_over_tau, rel=1e-12, abs=0)
    assert own[0].value < 0.05


def test_softening_knob_re_runs_the_bed_at_the_same_softening(tmp_path):
    sc = load_scene(_impact(tmp_path))
    plan = make_plan(sc)
    knob = get_knob("softening", "liggghts")
    ovr = knob.overrides(sc, plan, 1e-3)
    assert ovr[0] == "contact.softening=0.001"
    assert ovr[1] == 'bed.set=["grains.count=300", "contact.softening=0.001"]'
    varied = load_scene(_impact(tmp_path), ovr)  # the stiffness-switch check passes
    assert make_plan(varied).dependencies["bed"].contact.softening == 1e-3
    assert knob.changes_dependencies(sc)
    assert not knob.changes_dependencies(load_scene(copy.deepcopy(PAIR)))
    values = [s.value for s in knob.settings(sc, plan)]
    assert values[0] == 1.0 and values == sorted(values, reverse=True)


def test_seed_knob_keeps_the_scene_seed_as_reference(tmp_path):
    sc = load_scene(_impact(tmp_path, bed_seed=5))
    settings = get_knob("seed", "liggghts").settings(sc, make_plan(sc))
    # an impact's result is shaped by its bed's seed: that one is the scene's setting
    assert settings[0].is_scene_setting and settings[0].value == 5
    assert [s.value for s in settings] == [5, 1, 2, 3]
    assert settings[1].overrides == ["seed=1", 'bed.set=["grains.count=300", "seed=1"]']


def test_observables_read_metrics_and_measure_errors():
    r = Result(status="finished", scene="s", case_id="c", run_dir="d", engine="liggghts",
               engine_version="v", metrics={"restitution_normal": 0.45, "porosity": float("nan")})
    e = get_observable("restitution")
    assert e.value(r) == 0.45 and e.error_of(0.45, 0.5) == pytest.approx(0.1, rel=1e-12, abs=0)
    assert get_observable("porosity").value(r) is None  # NaN is missing, not a number
    assert get_observable("porosity").error_of(0.41, 0.40) == pytest.approx(0.01, rel=1e-12, abs=0)
    assert math.isnan(e.error_of(None, 0.5))
    assert e.exact(load_scene(copy.deepcopy(PAIR))) == 0.5
    names = {o.name for o in observables_for("pair", "liggghts")}
    assert {"restitution", "contact_time"} <= names and "porosity" not in names
    with pytest.raises(KeyError, match="unknown observable 'nope'"):
        get_observable("nope")


def test_registries_take_engine_specific_entries():
    obs = register_observable(Observable(
        "test_only_sticking", lambda res: res.metrics.get("v_stick"), "m/s", "relative",
        ("pair",), "test entry", engines=("jkr",)), replace=True)
    assert not obs.applies_to("pair", "liggghts") and obs.applies_to("pair", "jkr")
    knob = register_knob(Knob(
        name="dt", engine="test-engine", field="time.dt", label="dt/t_c", description="test",
        most_accurate="min", default_values=lambda s, p: [0.01], current=lambda s, p: 0.005,
        overrides=lambda s, p, v: [f"time.dt={v}"]), replace=True)
    assert get_knob("dt", "test-engine") is knob
    assert get_knob("dt", "liggghts") is not knob
    with pytest.raises(ValueError, match="already registered"):
        register_knob(knob)


def test_sweep_setup_errors_name_the_option_and_run_nothing(tmp_path):
    with pytest.raises(AccuracyError) as err:
        run_sweep(copy.deepcopy(PAIR), "dt", ["porosity"], root=tmp_path)
    assert "--observable = 'porosity'" in str(err.value) and "pair" in str(err.value)
    with pytest.raises(AccuracyError, match="--values = -0.1"):
        run_sweep(copy.deepcopy(PAIR), "dt", ["restitution"], values=[-0.1, 0.01], root=tmp_path)
    with pytest.raises(AccuracyError, match="softening: must be in"):
        run_sweep(copy.deepcopy(PAIR), "softening", ["restitution"], values=[2.0], root=tmp_path)
    assert not any(tmp_path.iterdir())


def test_pareto_front():
    pts = [(1.0, 0.0), (0.5, 0.1), (0.6, 0.05), (0.7, 0.2), (None, None), (0.2, math.nan)]
    assert pareto_front(pts) == [True, True, True, False, False, False]


def _fake_sweep() -> Sweep:
    sw = Sweep(scene="pair-test", kind="pair", engine="liggghts", knob="dt", knob_field="time.dt",
               knob_label="dt/tau", observables=["restitution"], units={"restitution": "-"},
               error_kinds={"restitution": "relative"}, base_overrides=[], root="r",
               tau_hertz_s=5e-6, scene_dt_s=8e-8, includes_bed_cost=False)
    for f, e, wall in [(0.01, 0.500, 4.0), (0.02, 0.499, 2.0), (0.05, 0.495, 1.0), (0.1, 0.47, 0.5)]:
        sw.variants.append(Variant(value=f, overrides=[f"time.dt={f * 5e-6}"], status="finished",
                                   dt_s=f * 5e-6, dt_over_tau=f, wall_time_s=wall, cost_s=wall,
                                   steps=int(100 / f), peak_rss_bytes=2**20 * 40,
                                   values={"restitution": e}))
    sw.variants.append(Variant(value=0.2, overrides=[], status="failed", error="RunFailedError: boom"))
    finish(sw, [get_observable("restitution")])
    return sw


def test_errors_speedups_and_recommendation():
    sw = _fake_sweep()
    assert sw.reference == 0
    v = sw.variants
    assert v[0].errors["restitution"] == 0 and v[1].errors["restitution"] == pytest.approx(0.002, rel=1e-12, abs=0)
    assert v[2].speedup == pytest.approx(4.0, rel=1e-12, abs=0)
    assert recommend(sw, {"restitution": 0.02}) is v[2]
    assert recommend(sw, {"restitution": 0.001}) is v[0]
    assert not v[4].errors and v[4].status == "failed"


def test_reference_falls_back_when_the_most_accurate_failed():
    sw = _fake_sweep()
    sw.variants[0].status = "failed"
    sw.notes.clear()
    finish(sw, [get_observable("restitution")])
    assert sw.reference == 1 and "did not finish" in sw.notes[0]


def test_report_writes_table_csv_json_png(tmp_path):
    sw = _fake_sweep()
    text = format_table(sw)
    assert "0.01 (ref)" in text and "RunFailedError: boom" in text and "0.2%" in text
    paths = write_outputs(sw, tmp_path)
    assert paths["png"].stat().st_size > 5000
    back = Sweep.from_dict(json.loads(paths["json"].read_text()))
    assert back.variants[2].errors == sw.variants[2].errors
    header = paths["csv"].read_text().splitlines()[0]
    assert "restitution_error[rel]" in header and "wall_time_s" in header and "peak_rss_MiB" in header
    assert rows(sw)[4]["status"] == "failed"


def test_cli_refuses_bad_options_with_exit_2(tmp_path):
    runner = CliRunner()
    res = runner.invoke(cli, ["accuracy", "pair-quartz", "-o", "porosity", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "porosity" in res.output
    res = runner.invoke(cli, ["accuracy", "pair-quartz", "-o", "restitution", "--knob", "dt",
                              "--knob", "skin", "--values", "0.1,0.2", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "KNOB=V" in res.output
    res = runner.invoke(cli, ["accuracy", "no-such-scene", "-o", "restitution", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "SCENE" in res.output
    res = runner.invoke(cli, ["accuracy", "pair-quartz", "-o", "restitution", "--set",
                              "pair.gap=-1", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "pair.gap" in res.output
    assert not any(tmp_path.iterdir())


def test_default_values_span_the_issue_ranges():
    assert min(knobs_mod.DT_FRACTIONS) == 0.01 and max(knobs_mod.DT_FRACTIONS) == 0.2
    assert max(knobs_mod.SOFTENINGS) == 1.0 and min(knobs_mod.SOFTENINGS) == 1e-3


def test_scene_value_stands_for_the_scene_setting():
    sc = load_scene(copy.deepcopy(PAIR))
    plan = make_plan(sc)
    settings = get_knob("dt", "liggghts").settings(sc, plan, ["scene", 0.2])
    assert [s.is_scene_setting for s in settings] == [True, False]
    assert settings[0].overrides == [] and settings[0].value == pytest.approx(plan.timestep.dt_over_tau, rel=1e-12, abs=0)


def test_jkr_knobs_and_observables_are_registered():
    from orchestrator.accuracy import get_knob, get_observable
    from orchestrator.accuracy.jkr_knobs import OPTIONAL
    from orchestrator.plan import make_plan
    from orchestrator.scene import load_scene

    scene = load_scene("dust-bpca-collision")
    plan = make_plan(scene)
    dt = get_knob("dt", "jkr")
    assert dt.current(scene, plan) == pytest.approx(0.02, rel=1e-12, abs=0)
    assert dt.overrides(scene, plan, 0.2)[-1] == "time.allow_large_dt=true"
    off = get_knob("effect_off", "jkr")
    values = off.default_values(scene, plan)
    assert values == [float(i) for i, e in enumerate(OPTIONAL, 1) if e in scene.effects]
    assert "rolling" not in off.overrides(scene, plan, 2.0)[0]
    assert get_observable("largest_remnant").applies_to("aggregate", "jkr")


def test_impact_softening_knob_keeps_the_poured_bed(tmp_path):
    # the cheap stiffness map of a penetration: one poured bed, stiffened at impact
    raw = _impact(tmp_path)
    raw["bed"]["allow_stiffness_switch"] = True
    sc = load_scene(raw)
    plan = make_plan(sc)
    knob = get_knob("impact_softening", "liggghts")
    ovr = knob.overrides(sc, plan, 1e-2)
    assert ovr == ["contact.softening=0.01"]       # no bed.set: the bed is not re-run
    varied = load_scene(copy.deepcopy(raw), ovr)
    assert varied.contact.softening == 1e-2
    assert make_plan(varied).dependencies["bed"].model_dump() == plan.dependencies["bed"].model_dump()
    assert not knob.changes_dependencies(sc)
    # defaults: only stiffer than the scene (the switch never softens), most accurate first
    values = [s.value for s in knob.settings(sc, plan)]
    assert values == [1.0, 0.1, 0.01, 0.001, 1e-4]
    # without the switch the stiffer impact is refused, naming the field
    with pytest.raises(Exception, match="allow_stiffness_switch"):
        make_plan(load_scene(_impact(tmp_path), ovr))
