"""Validation of scenes beyond field types: names that must resolve, parameters that effects need.

Field-level checks (signs, ranges, types, unknown keys) live on the models in
:mod:`orchestrator.scene.model`; the checks here need the whole scene.  Every problem is reported
as ``(field, value, reason)`` and all of them are collected before raising, so a user fixes a
scene in one pass.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, get_args

from pydantic import TypeAdapter, ValidationError

from ..errors import SceneError
from ..problems import MISSING, Problem, dotted_path, validation_problems
from ..scene.kind import kind_of
from .materials import library, material_known, resolve_material  # noqa: F401  (re-exported)
from .model import EFFECTS, Scene, SceneModel
from .sources import apply_override, parse_override, resolve_source, scene_data, source_dir
from .support import check_support

_ADAPTER: TypeAdapter = TypeAdapter(Scene)
#: The scene kinds of the model's union, in its order.
KIND_NAMES = [get_args(m.model_fields["kind"].annotation)[0] for m in get_args(SceneModel)]

#: Contact parameter required by each effect (the effect renders it; without the effect it
#: must be absent, so that a scene never carries a parameter it does not use).
EFFECT_PARAMETERS = {
    "friction": "friction",
    "rolling_resistance": "rolling_friction",
    "cohesion": "cohesion_energy_density",
    "normal_damping": "normal_damping",
}

def problems_from_pydantic(err: ValidationError, data: Any) -> list[tuple[str, object, str]]:
    """Turn a pydantic error into ``(field, value, reason)`` triples (the scene's kind tag left
    out of the paths; an unknown kind or effect answered with the known ones)."""
    kind = data.get("kind") if isinstance(data, dict) else None

    def path(loc: tuple[Any, ...]) -> str:
        return dotted_path(loc[1:] if loc and loc[0] == kind else loc, empty="<scene>")

    def adjust(e: dict[str, Any], problem: Problem) -> Problem | None:
        field, value, _ = problem
        if e["type"] in ("union_tag_invalid", "union_tag_not_found"):
            given = data.get("kind", MISSING) if isinstance(data, dict) else data
            return ("kind", given, "scene kind must be one of "
                    + ", ".join(f"'{k}'" for k in KIND_NAMES))
        if e["type"] == "literal_error" and field.startswith("effects"):
            return (field, value, "unknown effect; known effects: " + ", ".join(EFFECTS))
        return None

    return validation_problems(err, path, adjust=adjust)


def _check_materials(scene: SceneModel) -> list[tuple[str, object, str]]:
    probs = []
    refs = kind_of(scene).material_refs(scene)
    for i, pc in enumerate(scene.contact.pairs):
        for j, n in enumerate(pc.between):
            refs.append((f"contact.pairs[{i}].between[{j}]", n))
    known = sorted(set(library()) | set(scene.materials))
    for field, name in refs:
        if not material_known(scene, name):
            probs.append((field, name, f"unknown material; known: {', '.join(known)}"))
    return probs


def _check_effect_parameters(scene: SceneModel) -> list[tuple[str, object, str]]:
    probs = []
    for effect, param in EFFECT_PARAMETERS.items():
        value = getattr(scene.contact, param)
        if scene.has(effect) and value is None:
            probs.append((f"contact.{param}", None, f"effect '{effect}' needs this parameter"))
        if not scene.has(effect) and value is not None:
            probs.append((f"contact.{param}", value,
                          f"set, but effect '{effect}' is not in effects (add it or remove this)"))
        for i, pc in enumerate(scene.contact.pairs):
            pv = getattr(pc, param, None)
            if pv is not None and not scene.has(effect):
                probs.append((f"contact.pairs[{i}].{param}", pv,
                              f"set, but effect '{effect}' is not in effects"))
    return probs


def _check_contact_law(scene: SceneModel) -> list[tuple[str, object, str]]:
    """Hertz scenes need a restitution; JKR scenes (adhesion) need an adhesive material."""
    probs: list[tuple[str, object, str]] = []
    c = scene.contact
    jkr = scene.has("adhesion")
    if not jkr and c.restitution is None:
        probs.append(("contact.restitution", None, "required: the Hertz contact law needs a "
                      "coefficient of restitution"))
    if jkr and c.model != "jkr":
        probs.append(("contact.model", c.model, "effect 'adhesion' means the JKR law: set 'jkr'"))
    if not jkr and c.model == "jkr":
        probs.append(("contact.model", c.model, "the JKR law needs the effect 'adhesion'"))
    if jkr and c.restitution is not None:
        probs.append(("contact.restitution", c.restitution, "JKR contacts dissipate through "
                      "breaking and the springs; use normal_damping instead"))
    if not jkr and c.breaking != "displacement":
        probs.append(("contact.breaking", c.breaking, "a JKR breaking rule: needs the effect "
                      "'adhesion' (Hertz contacts end when the overlap does)"))
    tangential = {"sliding", "rolling", "twisting", "normal_damping"} & set(scene.effects)
    if tangential and not jkr:
        probs.append(("effects", scene.effects, f"{sorted(tangential)} are parts of the JKR model: "
                      "add 'adhesion' (or use 'friction' for Hertz contacts)"))
    return probs


def names_a_path(field: str) -> bool:
    """Whether an override sets the path of a scene this one starts from (``bed.scene``)."""
    return field.rsplit(".", 1)[-1] == "scene"


def load_source(source: str | Path | dict[str, Any], overrides: list[str] | None = None,
                label: str | None = None, base_dir: Path | None = None) -> SceneModel:
    """Read a scene from a TOML path, a preset name or a dict, apply ``FIELD=VALUE``
    overrides and validate it (``label`` names it in messages).

    Relative paths in the scene resolve from the folder of the file that names them: a TOML
    file's own folder, the presets' folder, ``base_dir`` for a dict (None: the current
    directory); a path an override names (``--set bed.scene=...``) from the current directory.
    """
    data, default_label = scene_data(source)
    paths_dir = source_dir(source, base_dir)
    for text in overrides or []:
        field, value = parse_override(text)
        apply_override(data, field, value)
        if names_a_path(field):
            paths_dir = None
    return validate_scene(data, label or default_label, paths_dir)


def base_dir_of(scene: SceneModel) -> Path | None:
    """The folder the scene's relative paths resolve from (None: the current directory)."""
    return scene._base_dir


def load_dependencies(scene: SceneModel) -> dict[str, SceneModel]:
    """The validated scenes ``scene`` starts from (its kind's ``dependency_sources``), by name;
    the name is the kind each must be; a relative path resolves from :func:`base_dir_of`.
    Errors name the field as ``<name>.scene -> <field>``."""
    deps: dict[str, SceneModel] = {}
    for name, (source, overrides) in kind_of(scene).dependency_sources(scene).items():
        try:
            dep = load_source(resolve_source(source, base_dir_of(scene)), overrides)
        except SceneError as err:
            raise SceneError([(f"{name}.scene -> {f}", v, r) for f, v, r in err.problems]) from err
        if dep.kind != name:
            raise SceneError([(f"{name}.scene", source, f"is a '{dep.kind}' scene, not a '{name}'")])
        deps[name] = dep
    return deps


def load_bed_of(scene: SceneModel) -> SceneModel:
    """The bed scene an impact or penetration scene starts from, validated (errors prefixed with ``bed``)."""
    return load_dependencies(scene)["bed"]


def validate_scene(data: dict[str, Any], source: str | None = None,
                   base_dir: Path | None = None) -> SceneModel:
    """Validate a scene given as a plain dict (parsed TOML), returning the scene object;
    its relative paths resolve from ``base_dir`` (None: the current directory).

    Raises
    ------
    SceneError
        With every problem found, each naming the field, the value and the reason.
    """
    try:
        scene = _ADAPTER.validate_python(data)
    except ValidationError as err:
        raise SceneError(problems_from_pydantic(err, data), source) from err
    scene._base_dir = Path(base_dir) if base_dir is not None else None
    probs = _check_materials(scene) + _check_effect_parameters(scene) + _check_contact_law(scene)
    try:
        deps = load_dependencies(scene)
    except SceneError as err:
        probs += list(err.problems)
    else:
        probs += kind_of(scene).checks(scene, deps)
    if not probs:  # can it give its headline metric? (warns; refuses under strict_support)
        probs += check_support(scene, deps)
    if probs:
        raise SceneError(probs, source)
    return scene


def scene_to_dict(scene: SceneModel) -> dict[str, Any]:
    """The scene as plain data (the resolved scene; TOML-serialisable, ``None`` values dropped)."""
    return scene.model_dump(mode="json", exclude_none=True)
