"""Expansion: a campaign's variations become cases, each a validated scene with its case id.

The cases of a step are the product of three blocks: the Cartesian product of the ``grid``
lists, each ``zip`` group (its lists varied together), and ``random.samples`` seeded draws.
A step that refers to earlier steps (placeholders) has those cases once for every combination
of the earlier steps' cases it refers to; it is resolved (placeholders substituted, validated,
case id computed) when those earlier cases have finished.  Two cases with the same resolved
scene and engine have the same case id and are one case.
"""
from __future__ import annotations

import copy
import itertools
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..api import case_id_of
from ..user_errors import planning_errors
from ..engines.base import get_engine
from ..errors import SceneError
from ..plan import make_plan
from ..rundir import FINISHED, case_dir, case_id, read_result
from ..scene.loader import apply_override
from ..scene.validate import names_a_path, scene_to_dict, validate_scene
from .errors import CampaignError
from .placeholders import PlaceholderError, get_path, placeholder_fields, substitute
from .model import CampaignDefinition as Campaign
from .model import RandomSpec, Step

ResultLookup = Callable[["Case"], "dict[str, Any] | None"]
"""Returns the ``result.json`` data of a finished case, or ``None``."""


@dataclass
class Case:
    """One case of a campaign.

    Attributes
    ----------
    key : str
        Its place in the expansion: ``step:index``, followed by the keys of the earlier cases
        it depends on in parentheses (``impact:2(bed:0)``).
    params : dict
        The varied fields (and the fields whose value came from a placeholder) and their
        values, by dotted path.
    upstream : dict
        ``step -> key`` of the earlier cases it depends on.
    scene : dict or None
        The resolved scene (``scene_to_dict``), ``None`` until it is resolved.
    case_id : str or None
        Hash of the resolved scene and engine (:func:`orchestrator.rundir.case_id`).
    """

    key: str
    step: str
    index: int
    params: dict[str, Any] = field(default_factory=dict)
    upstream: dict[str, str] = field(default_factory=dict)
    scene: dict[str, Any] | None = None
    scene_name: str | None = None
    case_id: str | None = None
    engine: str | None = None
    timeout: float | None = None
    #: Where the scene's relative paths resolve from (:func:`paths_dir`; None: the current
    #: directory).
    scene_dir: str | None = None

    @property
    def resolved(self) -> bool:
        """Whether the scene and case id are known."""
        return self.case_id is not None

    def run_dir(self, root: str | Path) -> Path:
        """The case directory under the run root ``root``."""
        if self.case_id is None or self.scene_name is None:
            raise ValueError(f"case {self.key} is not resolved yet (it waits for "
                             f"{', '.join(self.upstream.values())})")
        return case_dir(root, self.scene_name, self.case_id)

    def finished_result(self, root: str | Path) -> dict[str, Any] | None:
        """This case's ``result.json`` data where it finished under ``root``; None where it
        is not resolved yet or has not finished there."""
        if not self.resolved or self.scene_name is None:
            return None
        res = read_result(self.run_dir(root))
        return res if res and res.get("status") == FINISHED else None

    def to_dict(self) -> dict[str, Any]:
        """Plain data (for ``cases.json``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Case":
        """Rebuild from :meth:`to_dict`."""
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in data.items() if k in known})


# ---------------------------------------------------------------------------------------------
# variations

def sample_random(spec: RandomSpec) -> list[dict[str, Any]]:
    """``spec.samples`` draws, reproducible from ``spec.seed``.

    Draws are made sample by sample, fields in sorted order, so the first ``n`` samples do
    not change when ``samples`` grows or the fields are listed in another order.
    """
    rng = np.random.default_rng(spec.seed)
    out = []
    for _ in range(spec.samples):
        draw: dict[str, Any] = {}
        for name in sorted(spec.fields):
            d = spec.fields[name]
            if d.uniform is not None:
                draw[name] = float(rng.uniform(d.uniform[0], d.uniform[1]))
            elif d.loguniform is not None:
                lo, hi = math.log(d.loguniform[0]), math.log(d.loguniform[1])
                draw[name] = float(math.exp(rng.uniform(lo, hi)))
            else:
                assert d.choice is not None
                draw[name] = copy.deepcopy(d.choice[int(rng.integers(len(d.choice)))])
        out.append({k: draw[k] for k in spec.fields})
    return out


def variation_combos(step: Step) -> list[dict[str, Any]]:
    """Every combination of the step's variations, ``dotted field -> value``, in order."""
    factors: list[list[dict[str, Any]]] = []
    for name, values in step.grid.items():
        factors.append([{name: v} for v in values])
    for group in step.zips:
        length = len(next(iter(group.values())))
        factors.append([{k: vals[i] for k, vals in group.items()} for i in range(length)])
    if step.random is not None:
        factors.append(sample_random(step.random))
    combos = []
    for parts in itertools.product(*factors):
        combo: dict[str, Any] = {}
        for p in parts:
            combo.update(p)
        combos.append(copy.deepcopy(combo))
    return combos


def scene_with(step: Step, combo: dict[str, Any]) -> dict[str, Any]:
    """The step's base scene with its ``set`` values and one combination applied."""
    data = copy.deepcopy(step.scene)
    for name, value in list(step.set.items()) + list(combo.items()):
        apply_override(data, name, copy.deepcopy(value))
    return data


def _origin(step: Step, scene_field: str) -> str:
    """Where in the campaign a scene field is set (``grid."contact.friction"``), if anywhere."""
    def matches(f: str) -> bool:
        return scene_field == f or scene_field.startswith((f + ".", f + "["))
    for f in step.grid:
        if matches(f):
            return f'grid."{f}"'
    for j, group in enumerate(step.zips):
        for f in group:
            if matches(f):
                return f'zip[{j}]."{f}"'
    if step.random is not None:
        for f in step.random.fields:
            if matches(f):
                return f'random.fields."{f}"'
    for f in step.set:
        if matches(f):
            return f'set."{f}"'
    return f"scene.{scene_field}"


def _describe(combo: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in combo.items()) or "base scene"


def _scene_problems(step: Step, combo: dict[str, Any], err: SceneError,
                    ignore: list[str] | None = None) -> list[tuple[str, object, str]]:
    def ignored(f: str, reason: str) -> bool:
        if reason.startswith("unknown field"):
            return False
        return any(f == p or f.startswith((p + ".", p + "[")) for p in ignore or [])
    prefix = f"steps.{step.name}" if step.name else ""
    return [(f"{prefix}.{_origin(step, f)}", value, f"{reason} (case {_describe(combo)})")
            for f, value, reason in err.problems if not ignored(f, reason)]


# ---------------------------------------------------------------------------------------------
# resolving one case

def engine_check(plan: Any, cid: str, np: int) -> None:
    """Let the case's engine refuse it now (its guard), as ``api.run`` would before creating
    the case directory.  The guard needs no finished dependency (an impact's bed)."""
    try:
        eng = get_engine(plan.engine, np)
    except ValueError as err:
        raise SceneError([("engine", plan.engine, str(err))]) from err
    eng.check(plan)


def paths_dir(step: Step, combo: dict[str, Any]) -> Path | None:
    """Where a case's relative paths (``bed.scene``) resolve from: the campaign file's folder
    when the campaign sets the path (``set`` or a variation), else the base scene's folder."""
    if any(names_a_path(f) for f in [*step.set, *combo]):
        return step.campaign_dir
    return step.scene_dir


def resolve_scene(step: Step, combo: dict[str, Any],
                  lookup: Callable[[str], Any] | None = None, np: int = 1,
                  check_engine: bool = True) -> tuple[dict[str, Any], dict[str, Any], str, str]:
    """Build, substitute and validate one case's scene (and let its engine refuse it).

    Returns
    -------
    scene, params, engine, case_id
        The resolved scene (``scene_to_dict``), the varied and substituted fields with their
        final values, the engine it runs on and its case id.

    Raises
    ------
    SceneError
        The scene is invalid, or its engine refuses it (fields named as in the scene).
    PlaceholderError
        A placeholder cannot be resolved.
    """
    raw = scene_with(step, combo)
    holders = list(placeholder_fields(raw))
    if holders:
        if lookup is None:
            raise PlaceholderError(f"step '{step.name}' needs the results of "
                                   f"{', '.join(step.depends_on)}")
        raw = substitute(raw, lookup)
    with planning_errors(f"step '{step.name}'"):  # no traceback for any combination of values
        sc = validate_scene(raw, f"step '{step.name}'", paths_dir(step, combo))
        plan = make_plan(sc, step.engine)
    params = {}
    for name in list(combo) + [h for h in holders if h not in combo]:
        try:
            params[name] = get_path(raw, name)
        except KeyError:
            params[name] = combo.get(name)
    data = scene_to_dict(sc)
    cid = case_id_of(sc, plan)  # exactly api.run's id (dependencies' ids included)
    if check_engine:
        with planning_errors(sc.name):
            engine_check(plan, cid, np)
    return data, params, plan.engine, cid


def check_template(step: Step, combo: dict[str, Any]) -> list[tuple[str, object, str]]:
    """Problems of a dependent step's case that can be found before its earlier steps ran.

    Placeholder fields take the base scene's value where it has one; problems on placeholder
    fields (except unknown fields) are left for when the case is resolved.
    """
    raw = scene_with(step, combo)
    holders = list(placeholder_fields(raw))
    for path in holders:
        try:
            base_value = get_path(step.scene, path)
        except KeyError:
            continue
        if not placeholder_fields(base_value):
            try:
                apply_override(raw, path, copy.deepcopy(base_value))
            except SceneError:
                pass
    try:
        validate_scene(raw, f"step '{step.name}'", paths_dir(step, combo))
    except SceneError as err:
        return _scene_problems(step, combo, err, ignore=holders)
    return []


# ---------------------------------------------------------------------------------------------
# the whole campaign

def _keys(step: Step, upstream_sets: list[list[Case]], n: int) -> list[tuple[str, int, dict[str, str]]]:
    out = []
    for ups in itertools.product(*upstream_sets) if upstream_sets else [()]:
        tail = f"({','.join(u.key for u in ups)})" if ups else ""
        for i in range(n):
            out.append((f"{step.name}:{i}{tail}", i, {u.step: u.key for u in ups}))
    return out


def fields_set_differently(campaign: Campaign) -> list[str]:
    """Fields that the ``set`` tables of steps on the same base scene give different values
    (a step that leaves a field alone counts as one more value): they tell those steps' cases
    apart, so the results table carries them as columns beside the varied fields (e.g. the
    material of an ice step and a silicate step).  Steps on different scenes are told apart
    by the ``scene`` column already; ``name`` and ``description`` are labels, not parameters."""
    unset = object()
    by_scene: dict[str, list[Step]] = {}
    for step in campaign.steps:
        by_scene.setdefault(str(step.scene.get("name")), []).append(step)
    fields: dict[str, None] = {}
    for steps in by_scene.values():
        for path in dict.fromkeys(p for step in steps for p in step.set):
            if path not in ("name", "description") and len({repr(step.set.get(path, unset)) for step in steps}) > 1:
                fields[path] = None
    return list(fields)


def _with_step_fields(case: Case, fields: list[str]) -> None:
    """Add the resolved values of ``fields`` to a resolved case's ``params`` (varied fields
    first, as they were)."""
    for name in fields:
        if name not in case.params and case.scene is not None:
            try:
                case.params[name] = get_path(case.scene, name)
            except KeyError:
                continue


def expand_nodes(campaign: Campaign, np: int = 1) -> list[Case]:
    """Every case of every step, structurally: independent steps resolved, duplicates kept.

    Raises
    ------
    CampaignError
        Every invalid case of an independent step, and every problem of a dependent step
        that can be found before its earlier steps ran, each naming the campaign field.
    """
    by_step: dict[str, list[Case]] = {}
    nodes: list[Case] = []
    probs: list[tuple[str, object, str]] = []
    step_fields = fields_set_differently(campaign)
    for step in campaign.steps:
        combos = variation_combos(step)
        ups = [collapse(by_step[name]) for name in step.depends_on]
        step_nodes = []
        for key, i, upstream in _keys(step, ups, len(combos)):
            case = Case(key=key, step=step.name, index=i, params=dict(combos[i]), upstream=upstream,
                        timeout=step.timeout)
            if not step.depends_on:
                try:
                    case.scene, case.params, case.engine, case.case_id = resolve_scene(
                        step, combos[i], np=np)
                    case.scene_name = case.scene["name"]
                    case.scene_dir = _dir_text(paths_dir(step, combos[i]))
                    _with_step_fields(case, step_fields)
                except SceneError as err:
                    probs += _scene_problems(step, combos[i], err)
            step_nodes.append(case)
        if step.depends_on:
            for combo in combos:
                probs += check_template(step, combo)
        by_step[step.name] = step_nodes
        nodes += step_nodes
    if probs:
        unique = list({repr(p): p for p in probs}.values())  # values may be unhashable
        raise CampaignError(unique, campaign.source)
    return nodes


def upstream_lookup(campaign: Campaign, case: Case,
                    results: dict[str, dict[str, Any]]) -> Callable[[str], Any]:
    """The placeholder lookup of ``case``: ``results`` maps upstream case keys to result data."""
    def lookup(ref: str) -> Any:
        parts = ref.split(".", 2)
        if parts[0] == "campaign" and ref == "campaign.name":
            return campaign.name
        step = parts[1]
        key = case.upstream.get(step)
        if key is None or key not in results:
            raise PlaceholderError(f"${{{ref}}}: no finished case of step '{step}'")
        try:
            value = get_path(results[key], parts[2])
        except KeyError as err:
            raise PlaceholderError(f"${{{ref}}}: {err.args[0]}") from err
        if value is None:
            raise PlaceholderError(f"${{{ref}}}: the earlier case {results[key].get('case_id')} "
                                   "has no value there")
        return value
    return lookup


def resolve_case(campaign: Campaign, case: Case, results: dict[str, dict[str, Any]],
                 np: int = 1) -> Case:
    """Resolve a dependent case in place from its earlier cases' results (see
    :func:`resolve_scene` for what is raised)."""
    step = campaign.step(case.step)
    combos = variation_combos(step)
    combo = combos[case.index]
    case.scene, case.params, case.engine, case.case_id = resolve_scene(
        step, combo, upstream_lookup(campaign, case, results), np=np)
    case.scene_name = case.scene["name"]
    case.scene_dir = _dir_text(paths_dir(step, combo))
    _with_step_fields(case, fields_set_differently(campaign))
    return case


def _dir_text(path: Path | None) -> str | None:
    return None if path is None else str(path)


def collapse(nodes: list[Case]) -> list[Case]:
    """Resolved duplicates (same case id) collapse onto the first; unresolved ones are kept."""
    seen: set[str] = set()
    out = []
    for case in nodes:
        if case.case_id is not None:
            if case.case_id in seen:
                continue
            seen.add(case.case_id)
        out.append(case)
    return out


def expand_campaign(campaign: Campaign, root: str | Path | None = None, np: int = 1) -> list[Case]:
    """The campaign's cases in order, duplicates collapsed.

    Parameters
    ----------
    root
        A run root: dependent cases whose earlier cases finished there are resolved too.
        Without it (or while they have not finished) dependent cases stay unresolved.
    np
        MPI ranks the cases will run on (the engine's checks may depend on it).
    """
    nodes = expand_nodes(campaign, np)
    if root is not None:
        results: dict[str, dict[str, Any]] = {}
        for case in nodes:
            if case.step and campaign.step(case.step).depends_on and \
                    all(k in results for k in case.upstream.values()):
                try:
                    resolve_case(campaign, case, results, np)
                except (SceneError, PlaceholderError):
                    continue
            res = case.finished_result(root)
            if res is not None:
                results[case.key] = res
    return collapse(nodes)
