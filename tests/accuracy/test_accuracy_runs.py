"""Accuracy sweeps that run LIGGGHTS: a pair dt map, a skin map with a refused value, a
softening map of a penetration whose bed is re-run per softening, and the command line."""
from __future__ import annotations

import copy

import pytest
import tomli_w
from click.testing import CliRunner

from conftest import PAIR, SMALL_BED, needs_liggghts
from orchestrator.accuracy import format_table, run_sweep, write_outputs
from orchestrator.cli import cli

pytestmark = needs_liggghts


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("accuracy") / "runs"


@pytest.fixture(scope="module")
def pair_dt(root):
    return run_sweep(copy.deepcopy(PAIR), "dt", ["restitution", "contact_time"],
                     values=[0.2, 0.05, 0.01], root=root)


def test_pair_dt_map_reference_errors_and_costs(pair_dt):
    sw = pair_dt
    assert [v.value for v in sw.variants] == [0.01, 0.05, 0.2]
    assert sw.reference == 0 and all(v.ok for v in sw.variants)
    ref, mid, coarse = sw.variants
    assert ref.dt_over_tau == pytest.approx(0.01, rel=1e-12, abs=0)
    assert "time.allow_large_dt=true" in coarse.overrides and mid.overrides == [mid.overrides[0]]
    # tau/100 reproduces the input restitution; tau/5 is visibly off
    assert ref.values["restitution"] == pytest.approx(0.5, rel=0.005, abs=0)
    assert ref.exact_errors["restitution"] < 0.005
    assert coarse.errors["restitution"] > 0.02 > mid.errors["restitution"]
    assert coarse.errors["contact_time"] > mid.errors["contact_time"]
    assert ref.steps > 15 * coarse.steps
    for v in sw.variants:
        assert v.wall_time_s > 0 and v.cost_s == v.wall_time_s and v.peak_rss_bytes > 0


def test_pair_dt_map_outputs_and_reuse(pair_dt, root):
    paths = write_outputs(pair_dt, root.parent / "report")
    assert all(p.stat().st_size > 0 for p in paths.values())
    text = format_table(pair_dt)
    assert "0.01 (ref)" in text and "contact_time [s]" in text
    again = run_sweep(copy.deepcopy(PAIR), "dt", ["restitution"], values=[0.05, 0.01], root=root)
    assert all(v.reused for v in again.variants)  # every finished case is reused


def test_skin_map_records_a_refused_value_and_goes_on(root):
    sw = run_sweep(copy.deepcopy(PAIR), "skin", ["restitution"], values=[5.0, 0.4, 0.1], root=root)
    refused, default, small = sw.variants
    assert refused.status == "refused" and "numerics.skin_fraction" in refused.error
    assert default.ok and small.ok and sw.reference == 1 and sw.notes
    # the skin changes the cost only: same collision to the last digits
    assert small.errors["restitution"] < 1e-9


def _penetration(tmp_path) -> dict:
    bed = copy.deepcopy(SMALL_BED)
    bed["grains"]["count"] = 250
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(bed))
    return {"name": "pen-acc", "kind": "penetration", "effects": ["gravity", "walls", "friction"],
            "bed": {"scene": str(path)},
            "projectile": {"material": "steel", "radius": 2e-3, "speed": 2.0, "gap": 0.1},
            "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1e-4},
            "penetration": {"max_time": 0.02, "min_time": 0.002, "check_every": 200,
                            "track_every": 5}}


def test_softening_map_re_runs_the_bed_and_counts_its_cost(tmp_path):
    sw = run_sweep(_penetration(tmp_path), "softening", ["penetration_depth"],
                   values=[3e-4, 1e-4], root=tmp_path / "runs")
    stiff, soft = sw.variants
    assert stiff.ok and soft.ok and sw.includes_bed_cost
    assert stiff.bed_case_id != soft.bed_case_id  # one bed per softening
    assert len(list((tmp_path / "runs" / "bed-test").iterdir())) == 2
    for v in sw.variants:
        assert v.bed_wall_time_s > 0
        assert v.cost_s == pytest.approx(v.wall_time_s + v.bed_wall_time_s, rel=1e-12, abs=0)
    assert stiff.dt_s < soft.dt_s  # softer grains: larger default dt
    assert "bed [s]" in format_table(sw)


def test_command_line_writes_the_map(root):
    src = root.parent / "pair.toml"
    src.write_text(tomli_w.dumps(copy.deepcopy(PAIR)))
    res = CliRunner().invoke(cli, ["accuracy", str(src), "-o", "restitution", "--values",
                                   "0.05,0.01", "--out", str(root), "--tolerance", "0.01"])
    assert res.exit_code == 0, res.output
    assert "0.01 (ref)" in res.output and "within tolerance" in res.output
    folder = root / "accuracy" / "pair-test"
    assert {p.suffix for p in folder.iterdir()} >= {".csv", ".json", ".png", ".txt"}


def test_a_failed_run_is_recorded_and_leaves_no_reference(tmp_path):
    bed = copy.deepcopy(SMALL_BED)
    sw = run_sweep(bed, "seed", ["porosity"], values=[1, 2], root=tmp_path, timeout=0.3)
    assert [v.status for v in sw.variants] == ["failed", "failed"]
    assert "timeout" in sw.variants[0].error and sw.reference is None
    assert "no variant finished" in sw.notes[0]
    assert "failed seed = 2" in format_table(sw)
