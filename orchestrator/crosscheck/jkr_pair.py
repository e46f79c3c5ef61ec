"""The ``jkr-pair`` case: the JKR contact of two 0.1 um grains against LAMMPS' GRANULAR ``jkr``.

For each material (ice and silicate, docs/physics.md §3), head-on collisions of two equal grains:

* the sticking threshold by bisection: the kernel's sticking search (a ``pair`` scene from the
  ``dust-sticking`` preset with ``contact.breaking = "load"``, run through ``api.run``) and the
  same bisection (``engines.sticking.bisect_sticking``, same bracket, tolerance and checks) on
  LAMMPS runs (:mod:`.head_on`);
* the rebound speed and the contact time (touching to break) at 1.5x and 2x the kernel's
  threshold, on both codes from the same initial state;
* the kernel's own thresholds against their energy balances, for both breaking rules: load
  (U(-delta_p) - U(0) = 0.4620 F_c delta_c) and displacement (Wada's default, U(-delta_c) -
  U(0) = 0.9355 F_c delta_c), so that the table shows both conventions.

Every run uses the kernel's JKR time step of the scene (``plan.timestep.dt``, 0.02 t_c by
default), no damping, and the normal force only (head-on: the tangential springs carry no load).

Tolerances (relative):

* LAMMPS vs kernel, sticking speed: 3e-6.  Both bisections start from the same bracket and
  stop at a relative half width of ``sticking_tolerance`` (1e-6); with the same outcome at every
  sampled speed they end on the same bracket, and one outcome flip at the last steps would move
  the midpoint by at most about twice the half width.
* LAMMPS vs kernel, rebound speed and contact time: 1e-8.  The two codes run the same scheme
  (velocity Verlet, contact made at the first step with an overlap, dropped at the first step
  beyond delta_p) with the same dt; they differ in the contact-radius solve of eq. 9 (LAMMPS'
  closed-form root, the kernel's Newton iteration), i.e. in round-off, measured 1e-14.  A
  modelling difference shows far above it: breaking one step earlier or later changes the
  rebound speed by ~F_c v dt / (m* v_out), ~1e-3 here.
* Kernel vs energy balance: 1e-4, both rules.  The touching phase of the search makes the
  first kick match the continuous impulse to O(dt^2), and at the threshold the break happens at
  the outer turning point (the relative speed is ~0 there), so the discrete loss differs from
  the continuous cycle only by O(dt^2): measured +1.04e-5 (load) and -1.19e-5 (displacement)
  for both materials at 0.02 t_c, with the bisection's half width 1e-6.

Where ``lammps`` is not importable the case is skipped (:func:`skip_reason`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import api
from ..engines.kernel_setup import grain_material
from ..engines.sticking import Outcome, bisect_sticking, energy_balance_speeds
from ..plan import make_plan
from ..scene.loader import apply_override, load_scene, scene_data
from .head_on import HeadOn, kernel_head_on, lammps_head_on, lammps_problem
from .table import Row

#: Rebound runs at these multiples of the kernel's (load) sticking speed.
REBOUND_FACTORS = (1.5, 2.0)


@dataclass(frozen=True)
class JkrPairCase:
    """The case's set-up: grain materials (scene library names), grain radius (m), the
    bisection's relative half width, and the relative tolerances (module docstring)."""

    name: str = "jkr-pair"
    materials: tuple[str, ...] = ("ice", "silicate")
    radius: float = 1.0e-7
    sticking_tolerance: float = 1.0e-6
    tol_sticking: float = 3.0e-6
    tol_rebound: float = 1.0e-8
    tol_contact_time: float = 1.0e-8
    tol_energy_balance: float = 1.0e-4

    def scene(self, material: str, breaking: str) -> dict[str, Any]:
        """The kernel's sticking-search scene for ``material`` and a breaking rule; the initial
        bracket is [0.8, 1.25] times the rule's energy-balance speed."""
        data, _ = scene_data("dust-sticking")
        for dotted, value in (("name", f"crosscheck-{self.name}-{material}-{breaking}"),
                              ("effects", ["adhesion"]), ("pair.material", material),
                              ("pair.radius", self.radius), ("contact.breaking", breaking),
                              ("sticking.tolerance", self.sticking_tolerance)):
            apply_override(data, dotted, value)
        plan = make_plan(load_scene(data), "jkr")
        v_eb = energy_balance_speeds(grain_material(plan), breaking)[0]
        apply_override(data, "sticking.lo", 0.8 * v_eb)
        apply_override(data, "sticking.hi", 1.25 * v_eb)
        apply_override(data, "pair.speed", v_eb)
        return data


def skip_reason() -> str | None:
    """Why the case cannot run here (no usable ``lammps`` module), or None."""
    return lammps_problem()


def _max_steps(plan: Any, speed: float) -> int:
    """Steps before a run counts as undecided: the approach plus the search's contact-time
    limit (``sticking.max_jkr_times`` JKR times)."""
    p = plan.scene.pair
    approach = p.gap * 2.0 * p.radius / speed + plan.timestep.dt
    return math.ceil((approach + plan.scene.sticking.max_jkr_times * plan.timestep.tau)
                     / plan.timestep.dt)


def lammps_threshold(plan: Any) -> float:
    """LAMMPS' sticking speed (m/s) by the kernel search's bisection and checks, on the
    plan's material, dt, bracket and tolerance."""
    sc = plan.scene.sticking
    material = grain_material(plan)

    def outcome_at(v: float) -> Outcome:
        h = lammps_head_on(material, v, plan.timestep.dt, _max_steps(plan, v), plan.scene.pair.gap)
        return Outcome(v, h.stuck, h.v_out, h.steps)

    return bisect_sticking(outcome_at, sc.lo, sc.hi, sc.tolerance, sc.max_steps, sc.verify).speed


def _rebound_rows(case: JkrPairCase, material: str, plan: Any, v_stick: float) -> list[Row]:
    mat = grain_material(plan)
    rows = []
    for f in REBOUND_FACTORS:
        v = f * v_stick
        runs: list[HeadOn] = [run(mat, v, plan.timestep.dt, _max_steps(plan, v),
                                  plan.scene.pair.gap) for run in (lammps_head_on, kernel_head_on)]
        if any(r.stuck for r in runs):
            raise RuntimeError(f"jkr-pair {material}: stuck at {f:g} x the sticking speed")
        lam, ker = runs
        rows += [Row(case.name, f"{material} v_out {f:g}x (m/s)", lam.v_out, ker.v_out,
                     case.tol_rebound, reference="LAMMPS"),
                 Row(case.name, f"{material} t_contact {f:g}x (s)", lam.contact_time_s,
                     ker.contact_time_s, case.tol_contact_time, reference="LAMMPS")]
    return rows


def material_rows(case: JkrPairCase, material: str, out: str | Path) -> list[Row]:
    """The rows of one material (runs the kernel's searches under ``out``)."""
    rows: list[Row] = []
    v_kernel: dict[str, float] = {}
    load_plan = None
    for breaking in ("load", "displacement"):
        scene = load_scene(case.scene(material, breaking))
        plan = make_plan(scene, "jkr")
        res = api.run(scene, out, engine="jkr")
        v_kernel[breaking] = float(res.metrics["sticking_speed_m_s"])
        v_eb = float(res.metrics["sticking_energy_balance_m_s"])
        rows.append(Row(case.name, f"{material} v_stick {breaking} (m/s)", v_eb,
                        v_kernel[breaking], case.tol_energy_balance, reference="energy balance"))
        if breaking == "load":
            load_plan = plan
    assert load_plan is not None
    rows.insert(0, Row(case.name, f"{material} v_stick load (m/s)", lammps_threshold(load_plan),
                       v_kernel["load"], case.tol_sticking, reference="LAMMPS"))
    return rows[:1] + _rebound_rows(case, material, load_plan, v_kernel["load"]) + rows[1:]


def jkr_pair_rows(case: JkrPairCase, out: str | Path) -> list[Row]:
    """Every row of the case; the caller checks :func:`skip_reason` first."""
    return [row for material in case.materials for row in material_rows(case, material, out)]
