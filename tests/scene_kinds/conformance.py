"""The conformance tests every registered scene kind passes (in the manner of MDAnalysis'
reader tests): subclass :class:`SceneKindConformance` in ``test_kinds.py`` for a new kind and
fill in its class attributes.

For every kind: its presets validate and plan; each renders its LIGGGHTS deck (kinds with a
template) or sets up the JKR kernel (kinds it runs); an impossible variant is refused with a
problem naming the field; and a tiny run (seconds) is analysed.  Runs that start from a bed
read the synthetic two-layer bed of the golden decks instead of running one.
"""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any, ClassVar

import pytest

from golden.regen import synthetic_bed_dump
from orchestrator.engines.base import get_engine
from orchestrator.errors import SceneError
from orchestrator.plan import make_plan
from orchestrator.post.bed import analyse_final
from orchestrator.scene.kind import kind_named
from orchestrator.scene.loader import load_scene, preset_summaries
from orchestrator.scene.model import SceneModel

HAVE_LIGGGHTS = shutil.which("liggghts") is not None


def presets_of(kind: str) -> list[str]:
    """The bundled presets of a kind."""
    return [name for name, k, _ in preset_summaries() if k == kind]


def _layer_solid_fraction(final: Path) -> float:
    """Solid fraction of a synthetic bed's layers: grain volume over the floor area times the
    height of the topmost grain's top (dimensionless)."""
    from orchestrator.post.dump_text import DumpReader

    with DumpReader(final) as reader:
        fr = reader[-1]
    lo, hi = fr.box.lo, fr.box.hi
    r = fr["radius"]
    height = float((fr.positions[:, 2] + r).max() - lo[2])
    return float((4.0 / 3.0 * math.pi * r**3).sum() / ((hi[0] - lo[0]) * (hi[1] - lo[1]) * height))


#: Kernel presets above this many grains are planned but not set up here (generating and
#: placing 2 x 256,000 grains takes ~10 s and 0.3 GB; benchmarks/bench_jkr.py measures it).
MAX_SET_UP_GRAINS = 50_000


def tiny_plan(preset: str, overrides: list[str], engine: str | None, folder: Path):
    """The plan of a tiny variant of ``preset``, its dependencies replaced by synthetic beds
    (their final dump and a ``result.json`` with the bed's metrics)."""
    plan = make_plan(load_scene(preset, overrides), engine)
    for name, dep in plan.dependencies.items():
        d = folder / f"dep-{name}"
        d.mkdir()
        final = synthetic_bed_dump(dep, d)
        metrics = analyse_final(final, dep)
        if metrics.get("solid_fraction") is None:  # two layers: too thin for a bulk window
            metrics["solid_fraction"] = _layer_solid_fraction(final)
        result = {"status": "finished", "metrics": metrics}
        (d / "result.json").write_text(json.dumps(result))
        plan.inputs[name] = str(d)
    return plan


class SceneKindConformance:
    """Base of the per-kind conformance tests (not collected itself: no ``Test`` prefix).

    Attributes
    ----------
    kind : str
        The registered kind's name.
    impossible : (list of str, str)
        ``--set`` overrides of the first preset that make it impossible, and the field the
        refusal must name.
    tiny : (str, list of str, str or None)
        A preset, the overrides that make its run take seconds, and the engine (None: the
        routed one).
    metrics : list of str
        Metrics the tiny run's analysis must report (finite numbers or booleans).
    """

    kind: ClassVar[str]
    impossible: ClassVar[tuple[list[str], str]]
    tiny: ClassVar[tuple[str, list[str], str | None]]
    metrics: ClassVar[list[str]]

    def test_registered_with_its_model(self):
        k = kind_named(self.kind)
        assert k.name == self.kind
        assert k.model in SceneModel.__args__  # type: ignore[attr-defined]
        assert k.template is not None or k.kernel, "a kind no engine runs"

    def test_has_presets_that_validate_and_plan(self):
        names = presets_of(self.kind)
        assert names, f"no bundled preset of kind {self.kind!r}"
        for name in names:
            plan = make_plan(load_scene(name))
            assert plan.scene.kind == self.kind
            assert plan.grain_count >= 1 and plan.timestep.dt > 0 and plan.max_radius > 0

    def test_renders_or_sets_up(self, tmp_path):
        for i, name in enumerate(presets_of(self.kind)):
            folder = tmp_path / str(i)
            folder.mkdir()
            plan = tiny_plan(name, [], None, folder)
            if plan.engine == "jkr" and plan.grain_count > MAX_SET_UP_GRAINS:
                continue  # dust-paper: its set-up is measured by bench_jkr.py --setup-only
            files = get_engine(plan.engine).input_files(plan, "conformance")
            if plan.engine == "liggghts":
                assert kind_named(self.kind).template is not None
                assert "pair_style gran" in files["in.deck"]
            else:
                assert json.loads(files["kernel.json"])["grains"] == plan.grain_count

    def test_impossible_variant_names_the_field(self):
        overrides, field = self.impossible
        with pytest.raises(SceneError) as err:
            load_scene(presets_of(self.kind)[0], overrides)
        fields = [f for f, _, _ in err.value.problems]
        assert field in fields, f"refusal names {fields}, not {field!r}"

    def test_tiny_run_is_analysed(self, tmp_path):
        preset, overrides, engine = self.tiny
        plan = tiny_plan(preset, overrides, engine, tmp_path)
        if plan.engine == "liggghts" and not HAVE_LIGGGHTS:
            pytest.skip("liggghts is not on PATH")
        eng = get_engine(plan.engine)
        case = tmp_path / "case"
        case.mkdir()
        eng.prepare(plan, case, "tiny")
        ex = eng.execute(plan, case, timeout=120)
        assert ex.steps > 0
        for key in self.metrics:
            assert key in ex.metrics, f"{self.kind}: no metric {key!r} in {sorted(ex.metrics)}"
            value: Any = ex.metrics[key]
            assert isinstance(value, bool) or (isinstance(value, (int, float)) and math.isfinite(value)), \
                f"{self.kind}: metric {key!r} = {value!r}"
