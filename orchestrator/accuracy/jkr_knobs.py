"""The JKR kernel's knobs and observables for accuracy maps.

Knobs: ``dt`` as a fraction of the JKR time t_c (the kernel's bound is 0.1 t_c; the
recommended step 0.02 t_c), and ``effect_off``: the optional effects switched off one at a time
(value 0 = all of the scene's effects, the reference; value k = without the k-th of
``OPTIONAL``, in that order, when the scene has it).
Observables: ``largest_remnant`` and ``filling_factor`` (aggregates), ``final_speed`` and
``sticking_threshold`` (pairs; the latter from a ``[sticking]`` bisection, exact: the model's
energy balance 0.9355 F_c delta_c, docs/physics.md §3).
"""
from __future__ import annotations

from ..plan import Plan
from ..scene.model import SceneModel
from .knobs import Knob, register_knob, toml_value
from .observables import Observable, register_observable

#: Effects an accuracy map may switch off, in ``effect_off`` order (1-based values).
OPTIONAL = ("twisting", "rolling", "sliding", "normal_damping")
JKR_DT_FRACTIONS = (0.1, 0.05, 0.02, 0.01, 0.005)
KERNEL_DT_BOUND = 0.1  # of t_c: jkr_kernel.timestep.DT_MAX_FRACTION


def _dt_overrides(scene: SceneModel, plan: Plan, f: float) -> list[str]:
    out = [f"time.dt={f * plan.timestep.tau!r}"]
    if f > KERNEL_DT_BOUND:
        out.append("time.allow_large_dt=true")
    return out


def _effect_off_overrides(scene: SceneModel, plan: Plan, k: float) -> list[str]:
    i = int(round(k))
    if i == 0:
        return []
    effect = OPTIONAL[i - 1]
    if effect not in scene.effects:
        return []
    return [f"effects={toml_value([e for e in scene.effects if e != effect])}"]


def _effect_off_values(scene: SceneModel, plan: Plan) -> list[float]:
    return [float(i) for i, e in enumerate(OPTIONAL, start=1) if e in scene.effects]


def _check_index(v: float) -> str | None:
    if v != int(v) or not 0 <= v <= len(OPTIONAL):
        return f"effect_off takes 0 (all effects) or 1..{len(OPTIONAL)} ({', '.join(OPTIONAL)})"
    return None


register_knob(Knob(
    name="dt", engine="jkr", field="time.dt", label="dt/t_c",
    description="time step as a fraction of the JKR time t_c (bound 0.1, recommended 0.02)",
    most_accurate="min", default_values=lambda scene, plan: list(JKR_DT_FRACTIONS),
    current=lambda scene, plan: plan.timestep.dt / plan.timestep.tau,
    overrides=_dt_overrides,
    check=lambda v: None if v > 0 else "dt/t_c must be > 0"))
register_knob(Knob(
    name="effect_off", engine="jkr", field="effects", label="effect off",
    description=f"switch off one optional effect: 0 = none (reference), 1..4 = {', '.join(OPTIONAL)}",
    most_accurate="first", default_values=_effect_off_values,
    current=lambda scene, plan: 0.0, overrides=_effect_off_overrides, check=_check_index))

register_observable(Observable(
    "largest_remnant", "largest_remnant_mass_fraction", "-", "absolute", ("aggregate",),
    "largest fragment / total mass after an aggregate collision", engines=("jkr",)))
register_observable(Observable(
    "filling_factor", "largest_filling_factor", "-", "relative", ("aggregate",),
    "filling factor N r^3 / R_c^3 (R_c = sqrt(5/3) R_g) of the largest fragment", engines=("jkr",)))
register_observable(Observable(
    "final_speed", "final_relative_speed_m_s", "m/s", "relative", ("pair",),
    "relative speed of the two grains at the end of the run", engines=("jkr",)))


def _model_sticking_speed(scene: SceneModel) -> float | None:
    from ..engines.sticking import model_sticking_speed

    return model_sticking_speed(scene)


register_observable(Observable(
    "sticking_threshold", "sticking_speed_m_s", "m/s", "relative", ("pair",),
    "head-on sticking speed of two grains, bisection (pair scenes with [sticking]); exact: the "
    "model's energy balance (1/2) m* v^2 = 0.9355 F_c delta_c", engines=("jkr",),
    exact=_model_sticking_speed))
