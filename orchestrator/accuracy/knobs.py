"""Knobs of an accuracy sweep: the settings that trade accuracy for time, per engine.

A knob turns a value into ``FIELD=VALUE`` overrides of the scene, knows which end of its range
is the most accurate (the sweep's reference), and gives default values.  Knobs live in one
registry per engine, so an engine with different time scales (the JKR kernel: ``dt`` against
the JKR time t_c) plugs in its own set under the same names::

    from orchestrator.accuracy.knobs import Knob, register_knob

    register_knob(Knob(name="dt", engine="jkr", ...))

The LIGGGHTS knobs (this module):

``dt``
    ``time.dt = f x tau_Hertz`` (docs/physics.md eq. 1 at the scene's largest expected speed); the
    value is ``f = dt/tau``.  ``time.allow_large_dt = true`` is added where ``f`` exceeds the
    scene's bound ``time.hertz_fraction``.  The scene's own rule (``min(tau/20, 0.1 t_R)``: the
    Rayleigh cap often wins) is swept as one more point.  Most accurate: the smallest ``f``.
``softening``
    ``contact.softening = s`` (E_sim = s E).  The time step follows the scene's rule at each
    softness, so the cost falls with s.  For scenes that start from a bed (impact,
    penetration) the bed is re-run at the same softening (``bed.set``), so the map holds the
    bed's cost too.  Most accurate: the largest ``s`` (1 = real).
``impact_softening``
    ``contact.softening = s`` of the impact alone: the bed stays as poured and is stiffened at
    impact (a scene with ``bed.allow_stiffness_switch``; the switch's energy bound is checked
    for every value, and a value it refuses is recorded as refused).  One bed for the whole
    map.  Defaults: the stiffer values of the ``softening`` list; most accurate: the largest.
``skin``
    ``numerics.skin_fraction`` (neighbour skin / largest radius).  LIGGGHTS rebuilds the lists
    whenever a grain has moved half the skin, so the skin changes the cost, and the results
    only when a grain crosses more than that in one step (dangerous builds).  Most accurate:
    the largest skin.
``seed``
    ``seed`` (and the bed's seed for impact/penetration): the error against the first seed is
    the noise floor of the observable, to read the other maps against.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Callable, Literal

import tomli_w

from ..plan import Plan
from ..scene.kind import kind_of
from ..scene.model import SceneModel

Accurate = Literal["min", "max", "first"]
#: In a list of knob values: the scene's own setting (e.g. the default dt rule).
SCENE_VALUE = "scene"


@dataclass(frozen=True)
class Setting:
    """One value of a knob as it is run: the overrides, and whether it is the scene's own."""

    value: float
    overrides: list[str]
    is_scene_setting: bool = False


@dataclass(frozen=True)
class Knob:
    """A setting that trades accuracy for cost.

    Attributes
    ----------
    name : str
        ``--knob`` name.
    engine : str
        The engine whose knob set it belongs to.
    field : str
        The scene field it sets (for messages and the table).
    label : str
        Column header of its value (e.g. ``dt/tau``).
    description : str
        One line for ``--help`` and the README.
    most_accurate : {"min", "max", "first"}
        Which value is the reference: the smallest, the largest, or the first given.
    default_values : callable
        ``(scene, plan) -> list[float]`` when the user gives none.
    current : callable
        ``(scene, plan) -> float``: the scene's own setting.
    overrides : callable
        ``(scene, plan, value) -> list[str]``: what to ``--set`` for a value.
    changes_dependencies : callable
        ``scene -> bool``: whether each value needs its own bed (then the bed's run time is
        part of the cost).
    check : callable
        ``value -> str | None``: why a value is refused (None: fine).
    """

    name: str
    engine: str
    field: str
    label: str
    description: str
    most_accurate: Accurate
    default_values: Callable[[SceneModel, Plan], list[float]]
    current: Callable[[SceneModel, Plan], float]
    overrides: Callable[[SceneModel, Plan, float], list[str]]
    changes_dependencies: Callable[[SceneModel], bool] = field(default=lambda scene: False)
    check: Callable[[float], "str | None"] = field(default=lambda value: None)

    def settings(self, scene: SceneModel, plan: Plan,
                 values: list[float | str] | None = None) -> list[Setting]:
        """The settings to run, most accurate first, duplicates dropped.

        ``values`` as given (the word ``"scene"`` stands for the scene's own setting), or the
        scene's own setting followed by the defaults (for a ``first`` knob the scene's own
        setting is then the reference).
        """
        cur = self.current(scene, plan)
        if values:
            chosen = [cur if v == SCENE_VALUE else float(v) for v in values]
        else:
            chosen = [cur] + self.default_values(scene, plan)
        out: list[Setting] = []
        for v in _unique(chosen):
            own = math.isclose(v, cur, rel_tol=1e-9, abs_tol=0.0)
            out.append(Setting(v, [] if own else self.overrides(scene, plan, v), own))
        if self.most_accurate == "min":
            out.sort(key=lambda s: s.value)
        elif self.most_accurate == "max":
            out.sort(key=lambda s: -s.value)
        return out


def _unique(values: list[float]) -> list[float]:
    out: list[float] = []
    for v in values:
        if not any(math.isclose(v, u, rel_tol=1e-9, abs_tol=0.0) for u in out):
            out.append(float(v))
    return out


def toml_value(value: object) -> str:
    """A value as one-line TOML text for a ``FIELD=VALUE`` override.

    Strings, numbers, booleans and flat lists of them; JSON's string escapes are TOML's, so
    a list of strings is written as JSON (one line), everything else through tomli-w.
    """
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return json.dumps(value)
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


_REGISTRY: dict[str, dict[str, Knob]] = {}


def register_knob(knob: Knob, *, replace: bool = False) -> Knob:
    """Add a knob to its engine's knob set."""
    knobs = _REGISTRY.setdefault(knob.engine, {})
    if knob.name in knobs and not replace:
        raise ValueError(f"knob {knob.name!r} is already registered for engine {knob.engine!r}")
    if knob.most_accurate not in ("min", "max", "first"):
        raise ValueError(f"knob {knob.name!r}: most_accurate must be 'min', 'max' or 'first'")
    knobs[knob.name] = knob
    return knob


def knobs_for(engine: str) -> dict[str, Knob]:
    """The knob set of an engine, name -> knob (empty when it has none)."""
    return dict(_REGISTRY.get(engine, {}))


def get_knob(name: str, engine: str) -> Knob:
    """The knob ``name`` of ``engine`` (KeyError lists that engine's knobs)."""
    knobs = _REGISTRY.get(engine, {})
    if name not in knobs:
        known = ", ".join(sorted(knobs)) or "none"
        raise KeyError(f"no knob {name!r} for engine {engine!r}; its knobs: {known}")
    return knobs[name]


# --- the LIGGGHTS knob set -----------------------------------------------------------------
#: dt/tau_Hertz from tau/5 to tau/100.
DT_FRACTIONS = [0.2, 0.1, 0.05, 0.02, 0.01]
#: E_sim / E_real from real stiffness down to 1e-3.
SOFTENINGS = [1.0, 0.1, 0.01, 0.001]
#: neighbour skin / largest grain radius.
SKIN_FRACTIONS = [0.1, 0.2, 0.4, 0.8, 1.6]
SEEDS = [1, 2, 3]


def _dt_overrides(scene: SceneModel, plan: Plan, f: float) -> list[str]:
    ts = plan.timestep
    dt = f * ts.tau_hertz
    out = [f"time.dt={dt!r}"]
    if dt > scene.time.hertz_fraction * ts.tau_hertz:  # the guard's own comparison
        out.append("time.allow_large_dt=true")
    return out


def _starts_from_other_scenes(scene: SceneModel) -> bool:
    """Whether the scene starts from others (impact, penetration: a bed), whose own runs then
    change with the knob."""
    return bool(kind_of(scene).dependency_sources(scene))


def _with_bed(scene: SceneModel, own: list[str], bed_extra: list[str]) -> list[str]:
    """``own`` overrides plus, for scenes that start from others, their ``set`` extended."""
    out = list(own)
    for name, (_, sets) in kind_of(scene).dependency_sources(scene).items():
        out.append(f"{name}.set={toml_value(list(sets) + bed_extra)}")
    return out


def _softening_overrides(scene: SceneModel, plan: Plan, s: float) -> list[str]:
    return _with_bed(scene, [f"contact.softening={s!r}"], [f"contact.softening={s!r}"])


def _impact_softening_values(scene: SceneModel, plan: Plan) -> list[float]:
    """Stiffer than the scene, up to real stiffness: the switch only ever stiffens a bed."""
    return [s for s in SOFTENINGS if s > scene.contact.softening]


def _seed_overrides(scene: SceneModel, plan: Plan, seed: float) -> list[str]:
    return _with_bed(scene, [f"seed={int(seed)}"], [f"seed={int(seed)}"])


def _check_fraction(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


def _check_softening(v: float) -> str | None:
    return None if 0 < v <= 1 else "must be in (0, 1] (E_sim = softening x E)"


def _check_seed(v: float) -> str | None:
    return None if v >= 0 and float(v).is_integer() else "must be a non-negative integer"


register_knob(Knob(
    name="dt", engine="liggghts", field="time.dt", label="dt/tau",
    description="time step as a fraction f of the Hertz contact time (time.dt = f tau_Hertz)",
    most_accurate="min",
    default_values=lambda scene, plan: list(DT_FRACTIONS),
    current=lambda scene, plan: plan.timestep.dt / plan.timestep.tau_hertz,
    overrides=_dt_overrides, check=_check_fraction))
register_knob(Knob(
    name="softening", engine="liggghts", field="contact.softening", label="softening",
    description="E_sim / E_real (the bed is re-run at the same softening for impact/penetration)",
    most_accurate="max",
    default_values=lambda scene, plan: list(SOFTENINGS),
    current=lambda scene, plan: scene.contact.softening,
    overrides=_softening_overrides,
    changes_dependencies=_starts_from_other_scenes,
    check=_check_softening))
register_knob(Knob(
    name="impact_softening", engine="liggghts", field="contact.softening", label="impact softening",
    description="E_sim / E_real of the impact only: the bed keeps the softening it was poured at "
                "and is stiffened when the projectile arrives (bed.allow_stiffness_switch; the "
                "switch's energy bound is checked per value), so one poured bed serves every value",
    most_accurate="max",
    default_values=_impact_softening_values,
    current=lambda scene, plan: scene.contact.softening,
    overrides=lambda scene, plan, s: [f"contact.softening={s!r}"],
    check=_check_softening))
register_knob(Knob(
    name="skin", engine="liggghts", field="numerics.skin_fraction", label="skin/r",
    description="neighbour-list skin as a fraction of the largest grain radius",
    most_accurate="max",
    default_values=lambda scene, plan: list(SKIN_FRACTIONS),
    current=lambda scene, plan: scene.numerics.skin_fraction,
    overrides=lambda scene, plan, v: [f"numerics.skin_fraction={v!r}"],
    check=_check_fraction))
def _current_seed(scene: SceneModel, plan: Plan) -> float:
    """The seed that shapes the result: the bed's for impact/penetration (the projectile's
    path is deterministic), else the scene's."""
    return float(kind_of(scene).seed_scene(scene, plan.dependencies).seed)


register_knob(Knob(
    name="seed", engine="liggghts", field="seed", label="seed",
    description="random seed (and the bed's): the spread is the noise floor of the other maps",
    most_accurate="first",
    default_values=lambda scene, plan: [float(s) for s in SEEDS
                                        if s != _current_seed(scene, plan)],
    current=_current_seed,
    overrides=_seed_overrides,
    changes_dependencies=_starts_from_other_scenes,
    check=_check_seed))
