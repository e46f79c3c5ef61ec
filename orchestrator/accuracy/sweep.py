"""Running an accuracy sweep: one knob over its values, every variant through ``api.run``.

Every variant runs into the same run root, so scenes built on a bed share it (one bed per
softening or seed; one bed for a whole dt or skin sweep), and a sweep that is run again reuses
every case that finished.  A variant that is refused or fails is recorded (status, error) and
the sweep goes on; only a missing engine program stops it.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .. import api
from ..errors import CaseBusyError, OrchestratorError, ProgramNotFoundError, SceneError
from ..plan import make_plan
from ..scene.loader import load_scene
from ..scene.model import SceneModel
from ..scene.validate import scene_to_dict
from .knobs import SCENE_VALUE, Knob, Setting, get_knob
from .observables import Observable, get_observable

#: Warnings kept per variant in the table (the count is always kept).
MAX_WARNINGS = 5

FINISHED = "finished"
FAILED = "failed"
REFUSED = "refused"
BUSY = "busy"


class AccuracyError(SceneError):
    """A sweep that cannot be set up (unknown knob or observable, bad values); nothing ran."""


@dataclass
class Variant:
    """One run of a sweep and what it measured.

    Times in s, memory in bytes; ``values`` and ``errors`` map observable names to the value
    (its unit) and the error against the reference (relative: dimensionless; absolute: the
    observable's unit).  ``cost_s`` is the variant's engine wall time plus, when the knob
    changes the bed, the wall time of its bed.
    """

    value: float
    overrides: list[str]
    is_scene_setting: bool = False
    status: str = "pending"
    case_id: str | None = None
    run_dir: str | None = None
    dt_s: float | None = None
    dt_over_tau: float | None = None
    dt_over_rayleigh: float | None = None
    steps: int | None = None
    wall_time_s: float | None = None
    call_time_s: float | None = None
    peak_rss_bytes: int | None = None
    bed_case_id: str | None = None
    bed_wall_time_s: float | None = None
    bed_peak_rss_bytes: int | None = None
    bed_reused: bool | None = None
    cost_s: float | None = None
    speedup: float | None = None
    values: dict[str, float | None] = field(default_factory=dict)
    errors: dict[str, float] = field(default_factory=dict)
    exact_errors: dict[str, float] = field(default_factory=dict)
    pareto: dict[str, bool] = field(default_factory=dict)
    warning_count: int = 0
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    reused: bool = False

    @property
    def ok(self) -> bool:
        """Whether the variant finished."""
        return self.status == FINISHED


@dataclass
class Sweep:
    """A finished sweep: the knob, the observables, every variant, and which one is the reference."""

    scene: str
    kind: str
    engine: str
    knob: str
    knob_field: str
    knob_label: str
    observables: list[str]
    units: dict[str, str]
    error_kinds: dict[str, str]
    base_overrides: list[str]
    root: str
    tau_hertz_s: float | None
    scene_dt_s: float | None
    includes_bed_cost: bool
    variants: list[Variant] = field(default_factory=list)
    reference: int | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def reference_variant(self) -> Variant | None:
        """The reference variant (the most accurate one that finished), or None."""
        return None if self.reference is None else self.variants[self.reference]

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Sweep":
        """Rebuild from :meth:`to_dict` data."""
        d = dict(data)
        d["variants"] = [Variant(**v) for v in d.get("variants", [])]
        return cls(**d)


def scene_source(scene: str | Path | dict | SceneModel) -> str | Path | dict:
    """What ``load_scene`` and ``api.run`` accept with overrides (a scene object as a dict)."""
    if isinstance(scene, (str, Path, dict)):
        return scene
    return scene_to_dict(scene)


def _problems(problems: list[tuple[str, object, str]]) -> None:
    if problems:
        raise AccuracyError(problems, "accuracy sweep")


def resolve(scene: SceneModel, engine: str, knob: str,
            observables: list[str]) -> tuple[Knob, list[Observable]]:
    """The knob and observables of a sweep, checked against the scene's kind and engine."""
    probs: list[tuple[str, object, str]] = []
    k = None
    try:
        k = get_knob(knob, engine)
    except KeyError as err:
        probs.append(("--knob", knob, str(err.args[0])))
    if not observables:
        probs.append(("--observable", None, "name at least one observable"))
    obs: list[Observable] = []
    for name in observables:
        try:
            o = get_observable(name)
        except KeyError as err:
            probs.append(("--observable", name, str(err.args[0])))
            continue
        if not o.applies_to(scene.kind, engine):
            probs.append(("--observable", name,
                          f"not produced by {scene.kind!r} scenes on {engine!r} (it comes from "
                          f"{', '.join(o.kinds)} scenes)"))
        obs.append(o)
    _problems(probs)
    assert k is not None
    return k, obs


def check_values(knob: Knob, values: list[float | str] | None) -> None:
    """Refuse knob values the knob cannot take (all problems at once)."""
    if values is None:
        return
    probs = []
    if not values:
        probs.append(("--values", values, "give at least one value"))
    for v in values:
        if v == SCENE_VALUE:
            continue
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        why = knob.check(v) if ok else f"not a finite number (or '{SCENE_VALUE}')"
        if why:
            probs.append(("--values", v, f"{knob.name}: {why}"))
    _problems(probs)


def run_sweep(scene: str | Path | dict | SceneModel, knob: str = "dt",
              observables: list[str] | tuple[str, ...] = ("restitution",), *,
              values: list[float | str] | None = None, root: str | Path = "runs",
              overrides: list[str] | None = None, np: int = 1, timeout: float | None = None,
              force: bool = False, progress: bool = False) -> Sweep:
    """Sweep one knob and measure observables against the most accurate setting.

    Parameters
    ----------
    scene
        Preset name, TOML path, dict or scene object.
    knob
        Knob name in the scene's engine's knob set (LIGGGHTS: ``dt``, ``softening``, ``skin``,
        ``seed``; see :mod:`orchestrator.accuracy.knobs`).
    observables
        Observable names (see :mod:`orchestrator.accuracy.observables`).
    values
        Knob values (``dt``: dt/tau_Hertz; ``softening``: E_sim/E; ``skin``: skin/r_max;
        ``seed``: integers; ``"scene"``: the scene's own setting).  Default: the scene's own
        setting plus the knob's defaults.
    root
        Run root shared by every variant (``<root>/<scene>/<case-id>/``).
    overrides
        ``FIELD=VALUE`` applied to the scene before the knob's (to scale a scene down).
    np, timeout, force
        Passed to :func:`orchestrator.api.run` (``timeout`` in s, per run).
    progress
        A tqdm bar over the variants on stderr.

    Returns
    -------
    Sweep
        Variants most accurate first; ``reference`` indexes the most accurate one that finished.

    Raises
    ------
    SceneError
        The scene (with ``overrides``) is invalid, or the knob, observables or values do not
        fit it (:class:`AccuracyError`); nothing ran.
    ProgramNotFoundError
        The engine's program is missing.
    """
    source = scene_source(scene)
    base_overrides = list(overrides or [])
    base = load_scene(source, base_overrides)
    plan = make_plan(base)
    k, obs = resolve(base, plan.engine, knob, list(observables))
    check_values(k, values)
    settings = k.settings(base, plan, values)
    sw = Sweep(scene=base.name, kind=base.kind, engine=plan.engine, knob=k.name,
               knob_field=k.field, knob_label=k.label, observables=[o.name for o in obs],
               units={o.name: o.unit for o in obs}, error_kinds={o.name: o.error for o in obs},
               base_overrides=base_overrides, root=str(root),
               tau_hertz_s=plan.timestep.tau_hertz, scene_dt_s=plan.timestep.dt,
               includes_bed_cost=k.changes_dependencies(base))
    sw.variants = [Variant(s.value, list(s.overrides), s.is_scene_setting) for s in settings]
    for variant, setting in _progress(list(zip(sw.variants, settings)), progress, sw):
        run_variant(source, base_overrides, setting, variant, obs, Path(root), np=np,
                    timeout=timeout, force=force, bed_cost=sw.includes_bed_cost)
    finish(sw, obs)
    return sw


def _progress(items: list, enabled: bool, sw: Sweep):
    if not enabled:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=f"{sw.scene} {sw.knob}", unit="variant", dynamic_ncols=True)


def run_variant(source: str | Path | dict, base_overrides: list[str], setting: Setting,
                variant: Variant, observables: list[Observable], root: Path, *, np: int = 1,
                timeout: float | None = None, force: bool = False, bed_cost: bool = False) -> None:
    """Run one variant (its bed first) and fill ``variant`` in place; never raises but for a
    missing program or an interrupt."""
    ovr = base_overrides + setting.overrides
    t0 = time.perf_counter()
    try:
        sc = load_scene(source, ovr)
        vplan = make_plan(sc)
    except SceneError as err:
        variant.status, variant.error = REFUSED, _short(err)
        return
    variant.dt_s = vplan.timestep.dt
    variant.dt_over_tau = vplan.timestep.dt_over_tau  # the engine's contact time (Hertz here)
    variant.dt_over_rayleigh = vplan.timestep.dt_over_rayleigh
    if not _run_dependencies(vplan.dependencies, variant, root, np, timeout):
        variant.call_time_s = time.perf_counter() - t0
        return
    try:
        res = api.run(sc, root, np=np, force=force, timeout=timeout)
    except ProgramNotFoundError:
        raise
    except CaseBusyError as err:
        variant.status, variant.error = BUSY, _short(err)
    except SceneError as err:  # refused at render time (guard)
        variant.status, variant.error = REFUSED, _short(err)
    except OrchestratorError as err:
        variant.status, variant.error = FAILED, f"{type(err).__name__}: {_short(err)}"
    else:
        _record(variant, res, sc, observables, bed_cost)
    variant.call_time_s = time.perf_counter() - t0


def _run_dependencies(deps: dict[str, SceneModel], variant: Variant, root: Path, np: int,
                      timeout: float | None) -> bool:
    """Run (or reuse) the scenes a variant starts from; False (variant failed) if one fails."""
    for name, dep in deps.items():
        try:
            dres = api.run(dep, root, np=np, timeout=timeout)
        except ProgramNotFoundError:
            raise
        except OrchestratorError as err:
            variant.status = FAILED
            variant.error = f"its {name} '{dep.name}' failed: {type(err).__name__}: {_short(err)}"
            return False
        variant.bed_case_id = dres.case_id
        variant.bed_wall_time_s = dres.wall_time_s
        variant.bed_peak_rss_bytes = dres.info.get("peak_rss_bytes")
        variant.bed_reused = dres.reused
    return True


def _record(variant: Variant, res: api.Result, scene: SceneModel,
            observables: list[Observable], bed_cost: bool) -> None:
    variant.status = FINISHED
    variant.case_id, variant.run_dir, variant.reused = res.case_id, res.run_dir, res.reused
    variant.steps, variant.wall_time_s = res.steps, res.wall_time_s
    variant.peak_rss_bytes = res.info.get("peak_rss_bytes")
    variant.warning_count = len(res.warnings)
    variant.warnings = list(res.warnings[:MAX_WARNINGS])
    variant.values = {o.name: o.value(res) for o in observables}
    variant.exact_errors = {o.name: o.error_of(variant.values[o.name], o.exact(scene))
                            for o in observables if o.exact is not None}
    extra = variant.bed_wall_time_s if bed_cost and variant.bed_wall_time_s else 0.0
    variant.cost_s = (res.wall_time_s or 0.0) + extra


def _short(err: Exception, lines: int = 6) -> str:
    return "\n".join(str(err).splitlines()[:lines])


def finish(sw: Sweep, observables: list[Observable]) -> None:
    """Pick the reference, then fill errors, speed-ups and the Pareto fronts."""
    sw.reference = next((i for i, v in enumerate(sw.variants) if v.ok), None)
    if sw.reference is None:
        sw.notes.append("no variant finished: no reference, no errors")
        return
    ref = sw.variants[sw.reference]
    if sw.reference != 0:
        sw.notes.append(f"the most accurate setting ({sw.knob_label} = {sw.variants[0].value:g}) "
                        f"did not finish ({sw.variants[0].status}); the reference is "
                        f"{sw.knob_label} = {ref.value:g}")
    for o in observables:
        if ref.values.get(o.name) is None:
            sw.notes.append(f"the reference has no {o.name} (metric missing or not finite)")
    for v in sw.variants:
        if not v.ok:
            continue
        v.errors = {o.name: o.error_of(v.values.get(o.name), ref.values.get(o.name))
                    for o in observables}
        v.speedup = ref.cost_s / v.cost_s if ref.cost_s and v.cost_s else None
    for o in observables:
        front = pareto_front([(v.cost_s, v.errors.get(o.name)) if v.ok else (None, None)
                              for v in sw.variants])
        for v, on in zip(sw.variants, front):
            v.pareto[o.name] = on


def pareto_front(points: list[tuple[float | None, float | None]]) -> list[bool]:
    """Which (cost, error) points no other point beats on both (lower or equal on both and
    lower on one); points with a missing or NaN coordinate are never on the front."""
    def usable(p: tuple[float | None, float | None]) -> bool:
        return p[0] is not None and p[1] is not None and math.isfinite(p[0]) and math.isfinite(p[1])

    out = []
    for i, p in enumerate(points):
        if not usable(p):
            out.append(False)
            continue
        beaten = any(usable(q) and q[0] <= p[0] and q[1] <= p[1] and (q[0] < p[0] or q[1] < p[1])
                     for j, q in enumerate(points) if j != i)
        out.append(not beaten)
    return out


def recommend(sw: Sweep, tolerance: dict[str, float]) -> Variant | None:
    """The least accurate (cheapest) setting such that it and every more accurate setting of
    the sweep finished within ``tolerance`` (observable name -> largest error, relative or in
    the observable's unit); None when even the first one after the reference is out, or the
    knob has no accuracy order (seed).

    Walking the ordered settings rather than taking the cheapest wall time keeps the answer
    stable where wall times are dominated by start-up noise (two-grain scenes).
    """
    if sw.reference is None or sw.knob == "seed":
        return None
    best = None
    for v in sw.variants[sw.reference:]:
        if not v.ok or not all(math.isfinite(v.errors.get(n, math.nan))
                               and v.errors[n] <= tolerance[n] for n in sw.observables):
            break
        best = v
    return best
