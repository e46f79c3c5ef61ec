"""The sticking threshold of a JKR pair: bisection on the head-on speed.

Each step is one short head-on two-grain run on the kernel at a speed v (m/s), set up by the
kernel engine's own :func:`~orchestrator.kinds.pair.pair_state` and
:func:`~orchestrator.engines.kernel_setup.make_simulation`.  A run ends as soon as its outcome is
known: *bounced* when the contact made on impact has broken, *stuck* when the pair, still in
contact, has passed its outer turning point (the relative normal velocity turned from
separating back to approaching).  Without damping the head-on motion is one conservative
degree of freedom, so a pair that reaches its outer turning point unbroken never breaks later.

The model's threshold is the energy balance (1/2) m* v^2 = U(-delta_c) - U(0)
= 0.9355 F_c delta_c (``jkr_kernel.Material.e_cycle``, see ``jkr_kernel/README.md``): 5.95 m/s
for 0.1 um ice; with ``contact.breaking = "load"`` (the load-controlled pull-off) it is
U(-delta_p) - U(0) = 0.4620 F_c delta_c (``Material.e_cycle_load``): 4.18 m/s.  docs/physics.md §3 quotes the balance with eq. 10's E_break = 1.54 F_c delta_c
(7.64 m/s for ice), the energy to separate a contact at rest at delta_0; both are reported.

Touching phase: by default grain 2 starts so that the grains touch half a step before a force
evaluation (:func:`align_touching`), which makes the outcome monotone in speed and the error
O(dt^2); with ``sticking.align_touching = false`` the scene's gap sets a speed-dependent phase
and the outcome flips several times within a band around the threshold (measured: 5.913-5.991
m/s at 0.02 t_c, 5.71-6.19 m/s at 0.1 t_c for ice).

Stability (the bisection must converge without oscillating): every
step must shrink the bracket and keep it inside the previous one, and the outcome must be
monotone in speed on every sampled speed, including ``sticking.verify`` extra speeds spread
over the initial bracket; otherwise the run fails with :class:`StickingSearchError`.
"""
from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import RunFailedError
from ..plan import Plan
from .execution import Execution, ProgressCallback
from .kernel_setup import grain_material, make_simulation, pair_state

STICKING_FILE = "sticking.csv"
#: Steps between two outcome checks of a run (a decided run goes on at most this long).
CHECK_EVERY = 10


class StickingSearchError(RunFailedError):
    """The search cannot give a threshold: bad bracket, non-monotone outcome, no convergence."""


@dataclass(frozen=True)
class Outcome:
    """One head-on run.

    Attributes
    ----------
    speed : float
        Approach speed, m/s.
    stuck : bool
        Whether the grains stayed in contact.
    v_out : float
        Relative normal speed when the run stopped, m/s (positive: separating; for a bounced
        pair its rebound speed).
    steps : int
        Time steps of the run.
    """

    speed: float
    stuck: bool
    v_out: float
    steps: int


@dataclass
class Bisection:
    """A finished search: the final bracket [lo, hi] (m/s), the bisection steps, every run
    in order (rows of ``sticking.csv``) and the bracket width after each step (m/s)."""

    lo: float
    hi: float
    steps: int
    rows: list[dict[str, Any]] = field(default_factory=list)
    widths: list[float] = field(default_factory=list)

    @property
    def speed(self) -> float:
        """The threshold estimate, the bracket's midpoint, m/s."""
        return 0.5 * (self.lo + self.hi)


OutcomeAt = Callable[[float], Outcome]


# --- physics ------------------------------------------------------------------------------
def energy_balance_speeds(material: Any, breaking: str = "displacement") -> tuple[float, float]:
    """Head-on sticking speeds by energy balance, m/s: (model, eq. 10).

    Parameters
    ----------
    material : jkr_kernel.Material
        Grain material (JKR).
    breaking : {"displacement", "load"}
        The scene's ``contact.breaking``.

    Returns
    -------
    (float, float)
        ``sqrt(2 e / m*)`` with e the loss of one touch-and-break cycle (the model's threshold):
        U(-delta_c) - U(0) = 0.9355 F_c delta_c breaking at -delta_c, U(-delta_p) - U(0) =
        0.4620 F_c delta_c at the load-controlled pull-off; and ``sqrt(2 E_break / m*)`` with
        eq. 10's E_break = 1.54 F_c delta_c (docs/physics.md §3), m* = m/2 the reduced mass, kg.
    """
    m_red = material.reduced_mass
    return (math.sqrt(2.0 * material.cycle_loss(breaking) / m_red),
            math.sqrt(2.0 * material.e_break / m_red))


def model_sticking_speed(scene: Any) -> float | None:
    """The model's head-on sticking speed of a JKR pair scene, m/s (0.9355 F_c delta_c energy
    balance); None where it is not the expected answer (no adhesion, an oblique pair, or
    normal damping, which raises the threshold)."""
    from ..plan import make_plan

    if scene.kind != "pair" or not scene.has("adhesion") or scene.has("normal_damping") \
            or scene.pair.impact_parameter != 0.0:
        return None
    return energy_balance_speeds(grain_material(make_plan(scene, "jkr")),
                                 scene.contact.breaking)[0]


# --- one run -------------------------------------------------------------------------------
class _Watch:
    """Callback deciding a head-on run: bounced (contact broken) or stuck (outer turning
    point passed in contact)."""

    def __init__(self) -> None:
        self.stuck: bool | None = None
        self.v_n = math.nan
        self._separating = False

    def __call__(self, sim: Any) -> bool:
        if sim.counters["formed"] == 0:
            return True
        st = sim.state()
        d = st["positions"][1] - st["positions"][0]
        self.v_n = float(np.dot(st["velocities"][1] - st["velocities"][0], d) / np.linalg.norm(d))
        if sim.n_contacts == 0:
            self.stuck = False
        elif self.v_n > 0.0:
            self._separating = True
        elif self._separating:
            self.stuck = True
        return self.stuck is None


def align_touching(plan: Plan, st: dict[str, Any], speed: float) -> None:
    """Move grain 2 of a head-on pair state (in place) so that the grains touch half a step
    before a force evaluation: the surface gap becomes (k - 1/2) v dt, k >= 1 the first whole
    number of steps covering the scene's gap.

    The kernel makes the contact at the first step with delta >= 0 and velocity Verlet applies
    that step's force over [t_k - dt/2, t_k + dt/2]; touching at t_k - dt/2 makes this first
    impulse the continuous one to first order, so the threshold error is O(dt^2).  Touching
    just before t_k instead lowers the threshold speed by ~0.24 v dt / delta_c (the
    attraction, -(8/9) F_c at touching, acts half a step early; measured -0.92 % at
    0.02 t_c), just after t_(k-1) raises it as much, and an arbitrary phase (the scene's gap)
    scatters it between the two with the speed: the outcome is then non-monotone near the
    threshold.
    """
    r = plan.scene.pair.radius
    step = speed * plan.timestep.dt                     # m per time step
    gap = float(st["positions"][1, 0]) - 2.0 * r
    k = max(1, math.ceil(gap / step))
    st["positions"][1, 0] = 2.0 * r + (k - 0.5) * step
    st["approach_s"] = (k - 0.5) * step / speed


def collide(plan: Plan, speed: float, max_jkr_times: float) -> Outcome:
    """Run the pair head-on at ``speed`` (m/s) until its outcome is known.

    Parameters
    ----------
    plan : Plan
        A JKR pair plan (its dt, material, effects and gap are used).
    speed : float
        Approach speed, m/s.
    max_jkr_times : float
        Simulated time after touching, in JKR times t_c, before the run counts as undecided.

    Raises
    ------
    StickingSearchError
        Undecided within the time limit, or the kernel stopped (NaN, energy check).
    """
    import jkr_kernel

    st = pair_state(plan, speed)
    if plan.scene.sticking is None or plan.scene.sticking.align_touching:
        align_touching(plan, st, speed)
    sim = make_simulation(plan, st)
    limit = math.ceil((st["approach_s"] + max_jkr_times * plan.timestep.tau) / plan.timestep.dt)
    watch = _Watch()
    try:
        sim.run(limit, callback_every=CHECK_EVERY, callback=watch)
    except jkr_kernel.NumericalInstabilityError as err:
        raise StickingSearchError(f"the JKR kernel stopped at step {err.step} of the run at "
                                  f"{speed!r} m/s: {err}") from err
    if watch.stuck is None:
        raise StickingSearchError(
            f"the run at {speed!r} m/s is undecided after {max_jkr_times:g} t_c "
            f"({sim.n_contacts} contact(s), v_n = {watch.v_n:.4g} m/s): raise "
            "sticking.max_jkr_times")
    return Outcome(speed, watch.stuck, watch.v_n, int(sim.step))


# --- the search ----------------------------------------------------------------------------
#: 1/golden ratio: the fractions k/phi mod 1 spread evenly and never hit a bisection midpoint.
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


def verify_speeds(lo0: float, hi0: float, lo: float, hi: float, n: int) -> list[float]:
    """``n`` speeds spread over the initial bracket [lo0, hi0] (m/s) at the fractions
    k/phi mod 1 (k = 1..n; never a dyadic midpoint that bisection has sampled), in increasing
    order, without those inside the final bracket [lo, hi] (their outcome is not known)."""
    out = sorted(lo0 + (hi0 - lo0) * ((k * _INV_PHI) % 1.0) for k in range(1, n + 1))
    return [v for v in out if not lo <= v <= hi]


def monotonicity_violation(outcomes: list[Outcome]) -> tuple[float, float] | None:
    """(highest stuck speed, lowest bounced speed) when some stuck speed is not below every
    bounced one (m/s); None when the outcome is monotone in speed."""
    stuck = [o.speed for o in outcomes if o.stuck]
    bounced = [o.speed for o in outcomes if not o.stuck]
    if stuck and bounced and max(stuck) >= min(bounced):
        return max(stuck), min(bounced)
    return None


def converged(lo: float, hi: float, tolerance: float) -> bool:
    """Whether the bracket's half width is at most ``tolerance`` times its midpoint."""
    return 0.5 * (hi - lo) <= tolerance * 0.5 * (hi + lo)


def bisect_sticking(outcome_at: OutcomeAt, lo: float, hi: float, tolerance: float,
                    max_steps: int, verify: int = 0,
                    rows: list[dict[str, Any]] | None = None) -> Bisection:
    """Bisect the sticking speed between ``lo`` (must stick) and ``hi`` (must bounce), m/s.

    Parameters
    ----------
    outcome_at : callable
        ``speed (m/s) -> Outcome``, one run.
    lo, hi : float
        Initial bracket, m/s.
    tolerance : float
        Stop at a relative half width ``(hi - lo) / (hi + lo) <= tolerance``.
    max_steps : int
        Bisection steps at most.
    verify : int
        Extra speeds over the initial bracket checked for a monotone outcome.
    rows : list, optional
        Filled in place with one dict per run (kept when the search fails).

    Raises
    ------
    StickingSearchError
        lo bounces or hi sticks; a step did not shrink the bracket (round-off); no
        convergence within ``max_steps``; the outcome is not monotone in speed.
    """
    rows = [] if rows is None else rows
    lo0, hi0 = lo, hi

    def sample(v: float, phase: str) -> Outcome:
        o = outcome_at(v)
        rows.append({"run": len(rows) + 1, "phase": phase, "speed_m_s": v, "stuck": o.stuck,
                     "v_out_m_s": o.v_out, "steps": o.steps})
        return o

    outcomes = [sample(lo, "bracket"), sample(hi, "bracket")]
    if not outcomes[0].stuck:
        raise StickingSearchError(f"sticking.lo = {lo!r}: the grains bounce at this speed "
                                  f"(rebound {outcomes[0].v_out:.4g} m/s); lower it")
    if outcomes[1].stuck:
        raise StickingSearchError(f"sticking.hi = {hi!r}: the grains stick at this speed; "
                                  "raise it")
    widths = [hi - lo]
    steps = 0
    while not converged(lo, hi, tolerance):
        if steps >= max_steps:
            raise StickingSearchError(f"sticking.max_steps = {max_steps}: bracket [{lo!r}, "
                                      f"{hi!r}] m/s not within the tolerance {tolerance!r}")
        mid = 0.5 * (lo + hi)
        o = sample(mid, "bisect")
        outcomes.append(o)
        steps += 1
        new_lo, new_hi = (mid, hi) if o.stuck else (lo, mid)
        if not (lo <= new_lo < new_hi <= hi and new_hi - new_lo < hi - lo):
            raise StickingSearchError(f"step {steps}: the bracket [{lo!r}, {hi!r}] m/s did not "
                                      "shrink (round-off): raise sticking.tolerance")
        lo, hi = new_lo, new_hi
        widths.append(hi - lo)
        rows[-1].update(lo_m_s=lo, hi_m_s=hi)
    outcomes += [sample(v, "verify") for v in verify_speeds(lo0, hi0, lo, hi, verify)]
    bad = monotonicity_violation(outcomes)
    if bad is not None:
        raise StickingSearchError(f"the outcome is not monotone in speed: stuck at {bad[0]!r} "
                                  f"m/s, bounced at {bad[1]!r} m/s (see {STICKING_FILE}); "
                                  "lower time.dt")
    return Bisection(lo, hi, steps, rows, widths)


# --- the engine's entry point --------------------------------------------------------------
def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    """``sticking.csv``: one row per run (phase bracket/bisect/verify, speed, outcome, rebound,
    steps, and for bisection steps the bracket after it)."""
    cols = ["run", "phase", "speed_m_s", "stuck", "v_out_m_s", "steps", "lo_m_s", "hi_m_s"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in cols})


def sticking_metrics(plan: Plan, b: Bisection) -> dict[str, Any]:
    """result.json metrics of a finished search (speeds in m/s)."""
    v_model, v_eq10 = energy_balance_speeds(grain_material(plan), plan.scene.contact.breaking)
    return {"sticking_speed_m_s": b.speed, "sticking_bracket_m_s": [b.lo, b.hi],
            "sticking_relative_half_width": (b.hi - b.lo) / (b.hi + b.lo),
            "sticking_bisection_steps": b.steps, "sticking_runs": len(b.rows),
            "sticking_monotone": True,
            "sticking_energy_balance_m_s": v_model, "sticking_eq10_m_s": v_eq10,
            "sticking_over_energy_balance": b.speed / v_model,
            "sticking_bracket_widths_m_s": b.widths}


def execute_sticking(plan: Plan, directory: Path, *, timeout: float | None = None,
                     progress: ProgressCallback | None = None) -> Execution:
    """Run the search of a pair scene with ``sticking.find``; write ``sticking.csv``.

    The Execution's steps are the time steps of all runs together; wall time in s.
    """
    import numba

    sc = plan.scene.sticking
    t0 = time.perf_counter()
    expect = 2 + sc.verify + max(1, math.ceil(math.log2(max(
        (sc.hi - sc.lo) / (2.0 * sc.tolerance * sc.lo), 1.0))))
    rows: list[dict[str, Any]] = []

    def outcome_at(v: float) -> Outcome:
        if timeout is not None and time.perf_counter() - t0 > timeout:
            raise StickingSearchError(f"the sticking search ran past the timeout of {timeout:g} s")
        o = collide(plan, v, sc.max_jkr_times)
        if progress is not None:
            progress(len(rows) + 1, expect)
        return o

    try:
        b = bisect_sticking(outcome_at, sc.lo, sc.hi, sc.tolerance, sc.max_steps, sc.verify, rows)
    finally:
        write_rows(directory / STICKING_FILE, rows)
    wall = time.perf_counter() - t0
    warnings = []
    if plan.scene.has("normal_damping"):
        warnings.append("normal damping raises the threshold above the energy balance "
                        "of one JKR cycle (sticking_energy_balance_m_s is a lower bound)")
    return Execution(wall_time_s=wall, steps=sum(r["steps"] for r in rows),
                     metrics=sticking_metrics(plan, b), warnings=warnings,
                     info={"threads": numba.get_num_threads(), "runs": len(rows)})
