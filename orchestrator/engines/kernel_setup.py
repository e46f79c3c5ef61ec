"""The JKR kernel's set-up of a plan: its grain material, effects and :class:`jkr_kernel.Simulation`.

The lower layer of the kernel engine: :mod:`.kernel` (the engine), :mod:`.sticking` (the
sticking-threshold search) and the scene kinds' kernel set-ups use it; it imports neither
engine.  The per-kind parts (initial grains, walls, radius) come from the scene's kind; the
two-grain set-up is here because the sticking search reruns it at many speeds.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import RunFailedError
from ..physics.contact_time import approach_time
from ..physics.gravity import gravity_vector
from ..physics.jkr import kernel_material
from ..scene.kind import kind_of


def grain_material(plan: Any):
    """The :class:`jkr_kernel.Material` of the plan's grains (atom type 1, E softened; JKR
    surface energy only with the effect ``adhesion``)."""
    t = plan.types[0]
    return kernel_material(t.material, kind_of(plan.scene).kernel_radius(plan.scene),
                           t.youngs_modulus, adhesive=plan.scene.has("adhesion"))


def kernel_effects(plan: Any):
    """The scene's effects as :class:`jkr_kernel.Effects` (JKR, or Hertz mode without adhesion)."""
    import jkr_kernel

    s = plan.scene
    c = s.contact
    if s.has("adhesion"):
        return jkr_kernel.Effects(rolling=s.has("rolling"), sliding=s.has("sliding"),
                                  twisting=s.has("twisting"),
                                  normal_damping=c.normal_damping if s.has("normal_damping") else None,
                                  breaking=c.breaking)
    return jkr_kernel.Effects.hertz(restitution=c.restitution, friction=c.friction or 0.0,
                                    sliding=s.has("friction"))


def make_simulation(plan: Any, st: dict[str, Any], take: bool = False):
    """A :class:`jkr_kernel.Simulation` of the plan from the state ``st`` (the kind's
    ``kernel_state``); a set-up the kernel refuses raises :class:`RunFailedError`.

    ``take=True`` moves the grains (positions, velocities, omegas) out of ``st`` into the
    simulation, which frees them once it holds its own (Morton-ordered) copies: a
    512,000-grain set-up is then not held twice while the kernel's arrays are built."""
    import jkr_kernel

    s = plan.scene
    kind = kind_of(s)
    gravity = gravity_vector(s) if s.has("gravity") else None
    n = len(st["positions"])
    keys = ("positions", "velocities", "omegas")
    grains = {k: st.pop(k) for k in keys} if take else {k: st[k] for k in keys}
    try:
        return jkr_kernel.Simulation.taking_grains(
            grains, grain_material(plan), kernel_effects(plan), dt=plan.timestep.dt,
            gravity=gravity, allow_large_dt=s.time.allow_large_dt, ids=np.arange(1, n + 1),
            **kind.kernel_walls(plan), **kind.kernel_options(plan))
    except (ValueError, jkr_kernel.JKRKernelError) as err:
        raise RunFailedError(f"the JKR kernel refused the set-up: {err}") from err


def pair_state(plan: Any, speed: float) -> dict[str, Any]:
    """A kernel pair's two grains, grain 2 approaching grain 1 (at rest) at ``speed`` (m/s):
    positions (m), velocities (m/s), omegas (rad/s), labels, the approach time ``approach_s``
    (s) and the run length (steps)."""
    s = plan.scene
    p = s.pair
    dt = plan.timestep.dt
    contact = 2.0 * p.radius
    x2 = contact * (1.0 + p.gap)
    x = np.array([[0.0, 0.0, 0.0], [x2, p.impact_parameter, 0.0]])
    v = np.array([[0.0, 0.0, 0.0], [-speed, 0.0, 0.0]])
    approach = approach_time(x2, contact, p.impact_parameter, speed)
    contact_time = p.duration_contact_times * plan.timestep.tau_hertz
    if s.has("adhesion"):  # sticking collisions ring; give them time to show it
        contact_time = max(contact_time, 50.0 * plan.timestep.tau)
    steps = math.ceil((approach + contact_time) / dt)
    return {"positions": x, "velocities": v, "omegas": np.zeros((2, 3)),
            "labels": np.array([0, 1]), "steps": steps, "callback_every": 1,
            "approach_s": approach}
