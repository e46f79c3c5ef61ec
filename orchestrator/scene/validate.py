"""Validation of scenes beyond field types: names that must resolve, parameters that effects need.

Field-level checks (signs, ranges, types, unknown keys) live on the models in
:mod:`orchestrator.scene.model`; the checks here need the whole scene.  Every problem is reported
as ``(field, value, reason)`` and all of them are collected before raising, so a user fixes a
scene in one pass.
"""
from __future__ import annotations

from typing import Any

from pydantic import TypeAdapter, ValidationError

from ..errors import SceneError
from .materials import Material, library
from .support import check_support
from .model import (KERNEL_EFFECTS, AggregateScene, BedScene, DropScene, HornScene, ImpactScene, PairScene, PenetrationScene,
                    ProjectileScene, Scene, SceneModel)

_ADAPTER: TypeAdapter = TypeAdapter(Scene)

#: Contact parameter required by each effect (the effect renders it; without the effect it
#: must be absent, so that a scene never carries a parameter it does not use).
EFFECT_PARAMETERS = {
    "friction": "friction",
    "rolling_resistance": "rolling_friction",
    "cohesion": "cohesion_energy_density",
    "normal_damping": "normal_damping",
}

_MISSING = "<missing>"


def _dotted(loc: tuple[Any, ...], kind: Any) -> str:
    parts = list(loc)
    if parts and parts[0] == kind:  # discriminated-union tag
        parts = parts[1:]
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "<scene>"


def problems_from_pydantic(err: ValidationError, data: Any) -> list[tuple[str, object, str]]:
    """Turn a pydantic error into ``(field, value, reason)`` triples."""
    kind = data.get("kind") if isinstance(data, dict) else None
    problems = []
    for e in err.errors(include_url=False):
        field = _dotted(tuple(e["loc"]), kind)
        value: object = _MISSING if e["type"] == "missing" else e.get("input")
        reason = e["msg"]
        if e["type"] == "union_tag_invalid" or e["type"] == "union_tag_not_found":
            field, value = "kind", (data.get("kind", _MISSING) if isinstance(data, dict) else data)
            reason = "scene kind must be one of 'bed', 'pair', 'impact', 'penetration', 'horn', 'aggregate', 'drop'"
        elif e["type"] == "extra_forbidden":
            reason = "unknown field (misspelt, or not part of this section)"
        elif e["type"] == "literal_error" and field.startswith("effects"):
            reason = "unknown effect; known effects: gravity, walls, friction, rolling_resistance, cohesion"
        if isinstance(value, dict):
            value = "{...}"
        problems.append((field, value, reason))
    return problems


def resolve_material(scene: SceneModel, name: str) -> Material:
    """Look a material up in the scene's own materials, then in the library."""
    if name in scene.materials:
        return scene.materials[name]
    return library()[name]


def _material_known(scene: SceneModel, name: str) -> bool:
    return name in scene.materials or name in library()


def _check_materials(scene: SceneModel) -> list[tuple[str, object, str]]:
    probs = []
    refs: list[tuple[str, str]] = []
    if isinstance(scene, BedScene):
        refs.append(("grains.material", scene.grains.material))
        if scene.container.wall_material is not None:
            refs.append(("container.wall_material", scene.container.wall_material))
    elif isinstance(scene, PairScene):
        refs.append(("pair.material", scene.pair.material))
        if scene.pair.other_material is not None:
            refs.append(("pair.other_material", scene.pair.other_material))
    elif isinstance(scene, ProjectileScene):
        refs.append(("projectile.material", scene.projectile.material))
    elif isinstance(scene, AggregateScene):
        refs.append(("aggregates.material", scene.aggregates.material))
    elif isinstance(scene, DropScene):
        refs.append(("drop.material", scene.drop.material))
        if scene.drop.wall_material is not None:
            refs.append(("drop.wall_material", scene.drop.wall_material))
    elif isinstance(scene, HornScene):
        refs.append(("grains.material", scene.grains.material))
        refs.append(("horn.wall_material", scene.horn.wall_material))
    for i, pc in enumerate(scene.contact.pairs):
        for j, n in enumerate(pc.between):
            refs.append((f"contact.pairs[{i}].between[{j}]", n))
    known = sorted(set(library()) | set(scene.materials))
    for field, name in refs:
        if not _material_known(scene, name):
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
    tangential = {"sliding", "rolling", "twisting", "normal_damping"} & set(scene.effects)
    if tangential and not jkr:
        probs.append(("effects", scene.effects, f"{sorted(tangential)} are parts of the JKR model: "
                      "add 'adhesion' (or use 'friction' for Hertz contacts)"))
    return probs


def _check_bed(scene: BedScene) -> list[tuple[str, object, str]]:
    probs = []
    if not scene.has("gravity"):
        probs.append(("effects", scene.effects, "a bed scene settles under gravity: add 'gravity'"))
    if not scene.has("walls"):
        probs.append(("effects", scene.effects, "a bed scene needs its container: add 'walls'"))
    if "floor" not in scene.container.walls:
        probs.append(("container.walls", scene.container.walls, "a bed needs a 'floor'"))
    dmax = 2.0 * max(scene.grains.radii)
    for axis, length in zip("xyz", scene.container.size):
        if length < 2.0 * dmax:
            probs.append((f"container.hi[{'xyz'.index(axis)}]", scene.container.hi['xyz'.index(axis)],
                          f"box edge {axis} = {length:.6g} m is smaller than two grain diameters "
                          f"({2 * dmax:.6g} m)"))
    return probs


def _check_pair(scene: PairScene) -> list[tuple[str, object, str]]:
    probs = []
    p = scene.pair
    if p.impact_parameter >= p.radius + p.radius2:
        probs.append(("pair.impact_parameter", p.impact_parameter,
                      f"must be below r1 + r2 = {p.radius + p.radius2:.6g} m or the grains miss"))
    if scene.has("walls"):
        probs.append(("effects", scene.effects, "a pair scene has no container: remove 'walls'"))
    return probs + scene.sticking_problems()


def load_bed_of(scene: ImpactScene | PenetrationScene) -> BedScene:
    """The bed scene an impact or penetration scene starts from, validated (errors prefixed with ``bed``)."""
    from .loader import load_scene

    try:
        bed = load_scene(scene.bed.scene, scene.bed.set)
    except SceneError as err:
        raise SceneError([(f"bed.scene -> {f}", v, r) for f, v, r in err.problems]) from err
    if not isinstance(bed, BedScene):
        raise SceneError([("bed.scene", scene.bed.scene, f"is a '{bed.kind}' scene, not a 'bed'")])
    return bed


def _check_impact(scene: ImpactScene | PenetrationScene) -> list[tuple[str, object, str]]:
    probs: list[tuple[str, object, str]] = []
    try:
        bed = load_bed_of(scene)
    except SceneError as err:
        return list(err.problems)
    for effect in ("gravity", "walls"):
        if not scene.has(effect):
            probs.append(("effects", scene.effects, f"an impact into a settled bed needs '{effect}'"))
    if scene.contact.softening != bed.contact.softening and not scene.bed.allow_stiffness_switch:
        probs.append(("contact.softening", scene.contact.softening,
                      f"differs from the bed's ({bed.contact.softening!r}); use the same "
                      "softening, or set bed.allow_stiffness_switch = true (the elastic energy "
                      "the switch injects is then bounded at set-up)"))
    p = scene.projectile
    bed_materials = {bed.grains.material, bed.container.wall_material or bed.grains.material}
    if p.softening is not None and p.softening != scene.contact.softening \
            and p.material in bed_materials:
        probs.append(("projectile.softening", p.softening,
                      f"the projectile is made of the bed's '{p.material}' (one atom type): it "
                      "cannot be softened differently from contact.softening "
                      f"({scene.contact.softening!r})"))
    lx, ly, _ = bed.container.size
    if 2.0 * scene.projectile.radius >= 0.5 * min(lx, ly):
        probs.append(("projectile.radius", scene.projectile.radius,
                      f"too large for the bed's box ({lx:.4g} m x {ly:.4g} m)"))
    for axis, (name, length) in enumerate((("x", lx), ("y", ly))):
        off = abs(p.aim[axis])
        walled = name in bed.container.walls
        limit = 0.5 * length - (2.0 * p.radius if walled else 0.0)
        if off > limit:
            probs.append((f"projectile.aim[{axis}]", p.aim[axis],
                          f"the aim must stay within {limit:.4g} m of the bed's centre along {name} "
                          + ("(its footprint clear of the side wall by a radius)" if walled
                             else "(half the periodic box)")))
    return probs


def _check_horn(scene: HornScene) -> list[tuple[str, object, str]]:
    probs: list[tuple[str, object, str]] = []
    for effect in ("gravity", "walls"):
        if not scene.has(effect):
            probs.append(("effects", scene.effects, f"the horn scene needs '{effect}'"))
    h, g = scene.horn, scene.grains
    if g.radius * 4 > h.top_radius:
        probs.append(("grains.radius", g.radius,
                      f"grains must be well below the catcher entrance (horn.top_radius = {h.top_radius})"))
    from ..physics.launch import floor_layer, inner_radius

    try:
        floor_layer(h.cylinder_radius, g.radius, g.count, inner_radius(scene), scene.seed)
    except ValueError as err:
        probs.append(("grains.count", g.count, f"does not fit in one layer on the horn floor: {err}"))
    if scene.horn.wall_material == g.material:
        probs.append(("horn.wall_material", scene.horn.wall_material,
                      "must differ from the grain material: the walls need their own atom type "
                      "so that grain-wall e and mu are set apart from grain-grain"))
    return probs


def _check_aggregate(scene: AggregateScene) -> list[tuple[str, object, str]]:
    probs: list[tuple[str, object, str]] = []
    if not scene.has("adhesion"):
        probs.append(("effects", scene.effects, "dust aggregates are held by JKR adhesion: add 'adhesion'"))
    if scene.has("walls"):
        probs.append(("effects", scene.effects, "an aggregate collision has no container: remove 'walls'"))
    return probs


def validate_scene(data: dict[str, Any], source: str | None = None) -> SceneModel:
    """Validate a scene given as a plain dict (parsed TOML), returning the scene object.

    Raises
    ------
    SceneError
        With every problem found, each naming the field, the value and the reason.
    """
    try:
        scene = _ADAPTER.validate_python(data)
    except ValidationError as err:
        raise SceneError(problems_from_pydantic(err, data), source) from err
    probs = _check_materials(scene) + _check_effect_parameters(scene) + _check_contact_law(scene)
    if isinstance(scene, BedScene):
        probs += _check_bed(scene)
    elif isinstance(scene, PairScene):
        probs += _check_pair(scene)
    elif isinstance(scene, ProjectileScene):
        probs += _check_impact(scene)
    elif isinstance(scene, HornScene):
        probs += _check_horn(scene)
    elif isinstance(scene, AggregateScene):
        probs += _check_aggregate(scene)
    elif isinstance(scene, DropScene) and not scene.has("walls"):
        probs.append(("effects", scene.effects, "a grain dropped on the floor needs 'walls'"))
    if not probs:  # can it give its headline metric? (warns; refuses under strict_support)
        probs += check_support(scene)
    if probs:
        raise SceneError(probs, source)
    return scene


def scene_to_dict(scene: SceneModel) -> dict[str, Any]:
    """The scene as plain data (the resolved scene; TOML-serialisable, ``None`` values dropped)."""
    return scene.model_dump(mode="json", exclude_none=True)
