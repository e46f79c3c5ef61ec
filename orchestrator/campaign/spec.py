"""The campaign definition: TOML (or a dict) -> :class:`Campaign`, a list of :class:`Step`.

A campaign names a base scene and the variations over its fields, once (a single step called
``main``) or as several ``[[steps]]`` run in order, where a later step's scene may refer to an
earlier step's result through placeholders (:mod:`.placeholders`).  The format is described in
``orchestrator/campaign/README.md``; everything here only reads and checks it.  Scenes are
checked in :mod:`.expand`.
"""
from __future__ import annotations

import copy
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..api import RESULT_FIELDS
from ..errors import SceneError
from ..problems import dotted_path, validation_problems
from ..scene.loader import preset_names, scene_data, source_dir
from ..scene.sources import names_a_file
from ..scene.model import SceneModel
from ..scene.validate import scene_to_dict
from .errors import CampaignError
from .figures import known_figures
from .model import (CampaignDefinition, CampaignSpec, Distribution, RandomSpec,  # noqa: F401
                    ReportSpec, Step, StepSpec, Variations)
from .placeholders import placeholder_fields

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
SINGLE_STEP = "main"


class Campaign(CampaignDefinition):
    """A loaded campaign: its name, steps in run order and report figures.

    Use :meth:`expand` for its cases, :func:`orchestrator.campaign.run_campaign` to run it.
    """

    def expand(self, root: str | Path | None = None, np: int = 1) -> list[Any]:
        """The campaign's cases, duplicates collapsed (see :func:`.expand.expand_campaign`).

        Cases of steps that depend on earlier steps are resolved when ``root`` holds the
        finished earlier cases; otherwise they are returned unresolved (``case_id`` None).
        """
        from .expand import expand_campaign

        return expand_campaign(self, root, np)


# ---------------------------------------------------------------------------------------------
# loading

def campaign_preset_names() -> list[str]:
    """Names of the bundled campaigns."""
    folder = resources.files("orchestrator.campaign").joinpath("presets")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def campaign_preset_path(name: str) -> Path:
    """Path of a bundled campaign by name."""
    return Path(str(resources.files("orchestrator.campaign").joinpath("presets", f"{name}.toml")))


def campaign_data(source: str | Path | dict[str, Any]) -> tuple[dict[str, Any], str, Path]:
    """Raw campaign data, a label for messages, and the folder relative scene paths start from."""
    if isinstance(source, dict):
        data = copy.deepcopy(source)
        data.pop("source", None)
        return data, "<dict>", Path.cwd()
    path = Path(source)
    if names_a_file(path):
        return _read_toml(path), str(path), path.resolve().parent
    if str(source) in campaign_preset_names():
        preset = campaign_preset_path(str(source))
        return _read_toml(preset), f"campaign preset '{source}'", preset.parent
    raise CampaignError([("CAMPAIGN", str(source), "neither a TOML file nor a bundled campaign "
                          f"({', '.join(campaign_preset_names())})")])


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CampaignError([("<file>", str(path), f"not valid TOML: {err}")], str(path)) from err
    except OSError as err:
        raise CampaignError([("<file>", str(path), f"cannot be read: {err.strerror}")],
                            str(path)) from err


def load_campaign(source: "str | Path | dict[str, Any] | Campaign") -> Campaign:
    """Load and check a campaign.

    Parameters
    ----------
    source
        A campaign TOML path, the name of a bundled campaign, a dict of the same shape, or a
        :class:`Campaign` (returned as is).  Scene paths in it are relative to the file's
        folder (the current directory for a dict).

    Raises
    ------
    CampaignError
        Naming every bad field of the definition.  Scenes and their variations are checked
        by :meth:`Campaign.expand` (also before anything runs).
    """
    if isinstance(source, Campaign):
        return source
    data, label, base_dir = campaign_data(source)
    spec = _validate_spec(_normalise(data), label)
    steps = _steps(spec, base_dir, label)
    _check_steps(steps, label)
    _check_figures(spec.report.figures, label)
    return Campaign(name=spec.name, description=spec.description, steps=steps,
                    figures=list(spec.report.figures), source=label)


def _normalise(data: dict[str, Any]) -> dict[str, Any]:
    """A ``zip`` table becomes a one-group list, a scene object becomes plain data."""
    def fix(block: dict[str, Any]) -> None:
        if isinstance(block.get("zip"), dict):
            block["zip"] = [block["zip"]]
        if isinstance(block.get("scene"), SceneModel.__args__):  # type: ignore[attr-defined]
            block["scene"] = scene_to_dict(block["scene"])
    fix(data)
    for step in data.get("steps") if isinstance(data.get("steps"), list) else []:
        if isinstance(step, dict):
            fix(step)
    return data


def _validate_spec(data: dict[str, Any], label: str) -> CampaignSpec:
    try:
        spec = CampaignSpec.model_validate(data)
    except ValidationError as err:
        raise CampaignError(_problems(err), label) from err
    probs: list[tuple[str, object, str]] = []
    if not _NAME.match(spec.name):
        probs.append(("name", spec.name, "may contain letters, digits, '_', '.', '-' only "
                      "(it names the campaign folder)"))
    single = {k for k in ("scene", "engine", "timeout", "random") if getattr(spec, k) is not None}
    single |= {k for k in ("set", "grid", "zip") if getattr(spec, k)}
    if spec.steps is None and spec.scene is None:
        probs.append(("scene", None, "give the base scene (preset name, TOML path or table), "
                      "or [[steps]]"))
    if spec.steps is not None and single:
        probs.append((", ".join(sorted(single)), "...", "with [[steps]], put scene and "
                      "variations inside each step"))
    if spec.steps is not None and not spec.steps:
        probs.append(("steps", [], "at least one step"))
    if probs:
        raise CampaignError(probs, label)
    return spec


def _is_type_tag(part: Any) -> bool:
    return isinstance(part, str) and (("[" in part and part.endswith("]")) or part in
                                      {"str", "int", "float", "bool", "list", "dict"})


def _problems(err: ValidationError) -> list[tuple[str, object, str]]:
    return validation_problems(
        err, lambda loc: dotted_path(loc, skip=_is_type_tag, quote_dots=True, empty="<campaign>"),
        unknown_key="unknown key (misspelt, or not part of this section)", unique=True)


def _load_base_scene(scene: str | dict[str, Any], base_dir: Path, where: str,
                     label: str) -> tuple[dict[str, Any], str, Path]:
    """The base scene's data, its label, and the folder its relative paths resolve from."""
    if isinstance(scene, dict):
        return copy.deepcopy(scene), f"{where} (inline)", base_dir
    path = Path(scene)
    candidate = path if path.is_absolute() else base_dir / path
    try:
        if names_a_file(candidate):
            data, _ = scene_data(candidate)
            return data, str(candidate), source_dir(candidate)
        if scene in preset_names():
            data, _ = scene_data(scene)
            return data, f"preset '{scene}'", source_dir(scene)
    except SceneError as err:
        raise CampaignError([(where, scene, str(err))], label) from err
    raise CampaignError([(where, scene, f"neither a TOML file (relative to {base_dir}) nor a "
                          f"bundled scene preset ({', '.join(preset_names())})")], label)


def _steps(spec: CampaignSpec, base_dir: Path, label: str) -> list[Step]:
    blocks: list[tuple[str, Variations, str]]
    if spec.steps is None:
        blocks = [(SINGLE_STEP, spec, "scene")]
    else:
        blocks = [(s.name, s, f"steps[{i}].scene") for i, s in enumerate(spec.steps)]
    out = []
    for name, block, where in blocks:
        assert block.scene is not None
        scene, source, scene_dir = _load_base_scene(block.scene, base_dir, where, label)
        out.append(Step(name=name, scene=scene, scene_source=source, set=dict(block.set),
                        grid=dict(block.grid), zips=[dict(g) for g in block.zip],
                        random=block.random, engine=block.engine, timeout=block.timeout,
                        scene_dir=scene_dir, campaign_dir=base_dir))
    return out


def _check_steps(steps: list[Step], label: str) -> None:
    """Step names unique and safe; each field varied once; placeholders name earlier steps."""
    probs: list[tuple[str, object, str]] = []
    seen: list[str] = []
    for i, step in enumerate(steps):
        where = f"steps[{i}]" if len(steps) > 1 or step.name != SINGLE_STEP else "<campaign>"
        if not _NAME.match(step.name):
            probs.append((f"{where}.name", step.name, "letters, digits, '_', '.', '-' only"))
        if step.name in seen:
            probs.append((f"{where}.name", step.name, "step names must be unique"))
        blocks: dict[str, list[str]] = {}
        for block, fields in [("set", list(step.set)), ("grid", list(step.grid))] + \
                [(f"zip[{j}]", list(g)) for j, g in enumerate(step.zips)] + \
                [("random.fields", list(step.random.fields) if step.random else [])]:
            for f in fields:
                blocks.setdefault(f, []).append(block)
        for f, where_set in blocks.items():
            if len(where_set) > 1:
                probs.append((f'{where}."{f}"', where_set, "field given in more than one of "
                              "set / grid / zip / random; give it once"))
        for ref in step.depends_on:
            if ref == step.name:
                probs.append((f"{where}", f"${{steps.{ref}...}}", "a step cannot refer to itself"))
            elif ref not in seen:
                known = ", ".join(seen) or "none"
                later = " (it comes later: steps run in order)" if ref in [s.name for s in steps] \
                    else ""
                probs.append((f"{where}", f"${{steps.{ref}...}}",
                              f"unknown earlier step '{ref}'{later}; earlier steps: {known}"))
        probs += _check_references(step, where)
        seen.append(step.name)
    if probs:
        raise CampaignError(probs, label)


def _check_references(step: Step, where: str) -> list[tuple[str, object, str]]:
    probs = []
    for path, refs in placeholder_fields([step.scene, step.set, step.grid, step.zips]).items():
        for ref in refs:
            parts = ref.split(".")
            if parts[0] == "campaign" and parts[1:] == ["name"]:
                continue
            if parts[0] != "steps" or len(parts) < 3:
                probs.append((where, f"${{{ref}}}", "placeholders read ${steps.STEP.FIELD} "
                              "(e.g. ${steps.bed.run_dir}) or ${campaign.name}"))
            elif parts[2].split("[")[0] not in RESULT_FIELDS:
                probs.append((where, f"${{{ref}}}", f"'{parts[2]}' is not a field of an earlier "
                              f"case's result; known: {', '.join(RESULT_FIELDS)}"))
    return probs


def _check_figures(figures: list[str | dict[str, Any]], label: str) -> None:
    known = known_figures()
    probs = []
    for i, entry in enumerate(figures):
        name = entry if isinstance(entry, str) else entry.get("name")
        if not isinstance(name, str):
            probs.append((f"report.figures[{i}]", entry, "a table needs name = \"FIGURE\""))
        elif ":" not in name and name not in known:
            probs.append((f"report.figures[{i}]", name,
                          f"unknown figure; known: {', '.join(sorted(known))} "
                          "(or 'package.module:function')"))
    if probs:
        raise CampaignError(probs, label)
