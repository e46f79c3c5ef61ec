"""The JKR kernel engine: a plan becomes arrays for :mod:`jkr_kernel`, runs in process, and
writes its dumps through the shared post-processor's writer (``dump custom`` text).

Scenes it runs: ``pair`` (JKR, or Hertz mode for the cross-check with LIGGGHTS) and
``aggregate`` (two BPCA/BCCA aggregates).  It refuses effects it does not implement.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ImpossibleCombinationError, RunFailedError
from ..physics.jkr import grain_radius, kernel_material
from ..plan import Plan
from ..scene.model import AggregateScene, DropScene, PairScene
from .base import Execution, ProgressCallback

SETUP_FILE = "kernel.json"
TRAJECTORY_FILE = "trajectory.dump"
FINAL_FILE = "final.dump"
ENERGY_FILE = "energy.csv"
#: Effects the kernel implements.
SUPPORTED = {"adhesion", "sliding", "rolling", "twisting", "normal_damping", "friction", "gravity",
             "walls"}


def guard(plan: Plan) -> None:
    """Refuse what the kernel cannot run: other scene kinds, unsupported effects, mixed grains."""
    s = plan.scene
    probs: list[tuple[str, object, str]] = []
    if not isinstance(s, (PairScene, AggregateScene, DropScene)):
        probs.append(("engine", "jkr", f"the JKR kernel runs 'pair', 'aggregate' and 'drop' scenes, "
                      f"not '{s.kind}' (use engine 'liggghts')"))
    if isinstance(s, DropScene) and (s.has("adhesion") or s.has("friction")):
        probs.append(("effects", s.effects, "the kernel's plane wall is frictionless Hertz "
                      "(no adhesion, no friction)"))
    unsupported = sorted(set(s.effects) - SUPPORTED)
    if unsupported:
        probs.append(("effects", s.effects, f"the JKR kernel does not implement {unsupported}"))
    if s.has("adhesion") and s.has("sliding") and not s.has("rolling"):
        # Wada's sliding displacement is measured on the contact pointers, which only the
        # rolling spring keeps in place: without it the bookkeeping jumps (measured: 1-8 % of
        # the energy scale within ~1000 steps on 100 + 100 BPCA grains).
        probs.append(("effects", s.effects, "JKR 'sliding' needs 'rolling' (the sliding "
                      "displacement is measured on pointers that the rolling spring keeps in "
                      "place; without it the energy bookkeeping is not closed)"))
    if isinstance(s, PairScene):
        p = s.pair
        if p.radius2 != p.radius or p.material2 != p.material:
            probs.append(("pair.other_radius", p.other_radius, "the JKR kernel simulates identical "
                          "grains: give both the same radius and material"))
    if probs:
        raise ImpossibleCombinationError(probs, f"'{s.name}' on the JKR kernel")


def kernel_effects(plan: Plan):
    """The scene's effects as :class:`jkr_kernel.Effects` (JKR, or Hertz mode without adhesion)."""
    import jkr_kernel

    s = plan.scene
    c = s.contact
    if s.has("adhesion"):
        return jkr_kernel.Effects(rolling=s.has("rolling"), sliding=s.has("sliding"),
                                  twisting=s.has("twisting"),
                                  normal_damping=c.normal_damping if s.has("normal_damping") else None)
    return jkr_kernel.Effects.hertz(restitution=c.restitution, friction=c.friction or 0.0,
                                    sliding=s.has("friction"))


def wall_tau(plan: Plan) -> float:
    """Hertz contact time of a drop scene's grain on its (flat, rigid) wall, s."""
    from ..physics.contact_time import wall_hertz_contact_time

    d = plan.scene.drop
    g, w = plan.type_of(d.material), plan.type_of(d.wall)
    return wall_hertz_contact_time(d.radius, g.material.density, g.youngs_modulus,
                                   g.material.poisson_ratio, w.youngs_modulus,
                                   w.material.poisson_ratio, d.speed)


def _wall_material(plan: Plan):
    d = plan.scene.drop
    w = plan.type_of(d.wall)
    return kernel_material(w.material, d.radius, w.youngs_modulus, adhesive=False)


def _material(plan: Plan):
    t = plan.types[0]
    return kernel_material(t.material, grain_radius(plan.scene), t.youngs_modulus,
                           adhesive=plan.scene.has("adhesion"))


def pair_state(plan: Plan, speed: float) -> dict[str, Any]:
    """A pair scene's two grains, grain 2 approaching grain 1 (at rest) at ``speed`` (m/s):
    positions (m), velocities (m/s), omegas (rad/s), labels, the approach time ``approach_s``
    (s) and the run length (steps)."""
    s = plan.scene
    p = s.pair
    dt = plan.timestep.dt
    contact = 2.0 * grain_radius(s)
    x2 = contact * (1.0 + p.gap)
    x = np.array([[0.0, 0.0, 0.0], [x2, p.impact_parameter, 0.0]])
    v = np.array([[0.0, 0.0, 0.0], [-speed, 0.0, 0.0]])
    approach = (x2 - math.sqrt(max(contact**2 - p.impact_parameter**2, 0.0))) / speed
    contact_time = p.duration_contact_times * plan.timestep.tau_hertz
    if s.has("adhesion"):  # sticking collisions ring; give them time to show it
        contact_time = max(contact_time, 50.0 * plan.timestep.tau)
    steps = math.ceil((approach + contact_time) / dt)
    return {"positions": x, "velocities": v, "omegas": np.zeros((2, 3)),
            "labels": np.array([0, 1]), "steps": steps, "callback_every": 1,
            "approach_s": approach}


def make_simulation(plan: Plan, st: dict[str, Any]):
    """A :class:`jkr_kernel.Simulation` of the plan from the state ``st`` (see
    :func:`initial_state`); a set-up the kernel refuses raises :class:`RunFailedError`."""
    import jkr_kernel

    s = plan.scene
    gravity = None
    if s.has("gravity"):
        g = np.array(s.gravity.direction, float)
        gravity = s.gravity.magnitude * g / np.linalg.norm(g)
    wall = {"walls": jkr_kernel.Walls([jkr_kernel.PlaneWall("z", 0.0, 1)],
                                      material=_wall_material(plan))} \
        if isinstance(s, DropScene) else {}
    try:
        return jkr_kernel.Simulation(st["positions"], st["velocities"], st["omegas"],
                                     _material(plan), kernel_effects(plan), dt=plan.timestep.dt,
                                     gravity=gravity, allow_large_dt=s.time.allow_large_dt,
                                     ids=np.arange(1, len(st["positions"]) + 1), **wall)
    except (ValueError, jkr_kernel.JKRKernelError) as err:
        raise RunFailedError(f"the JKR kernel refused the set-up: {err}") from err


def initial_state(plan: Plan) -> dict[str, Any]:
    """Positions (m), velocities (m/s), omegas (rad/s), labels and the run length (steps)."""
    import jkr_kernel.aggregates as agg

    s = plan.scene
    dt = plan.timestep.dt
    r = grain_radius(s)
    if isinstance(s, DropScene):
        d = s.drop
        z0 = r * (1.0 + d.gap)
        steps = math.ceil((d.gap * r / d.speed + d.duration_contact_times * wall_tau(plan)) / dt)
        return {"positions": np.array([[0.0, 0.0, z0]]), "velocities": np.array([[0.0, 0.0, -d.speed]]),
                "omegas": np.zeros((1, 3)), "labels": np.array([0]), "steps": steps,
                "callback_every": 1}
    if isinstance(s, PairScene):
        return pair_state(plan, s.pair.speed)
    a = s.aggregates
    rng = np.random.default_rng(s.seed)
    build = agg.bpca if a.structure == "BPCA" else agg.bcca
    parts = [np.asarray(build(n, r, rng)) for n in a.sizes]
    rc = [math.sqrt(5.0 / 3.0) * agg.radius_of_gyration(xx) if len(xx) > 1 else r for xx in parts]
    b = a.impact_parameter * (rc[0] + rc[1])
    setup = agg.collision_setup(parts[0], parts[1], r, a.speed, impact_parameter=b, seed=rng)
    duration = max(a.duration_crossings * (rc[0] + rc[1]) / a.speed,
                   a.min_duration_jkr_times * plan.timestep.tau)
    steps = math.ceil(duration / dt)
    return {"positions": setup.positions, "velocities": setup.velocities,
            "omegas": setup.omegas, "labels": setup.labels, "steps": steps,
            "callback_every": max(1, steps // 200), "aggregate_radii_m": rc}


class KernelEngine:
    """Runs pair and aggregate scenes on :mod:`jkr_kernel`."""

    name = "jkr"

    def __init__(self, threads: int | None = None):
        self.threads = threads
        self._state: dict[str, Any] | None = None
        self._files: tuple[int, str, dict[str, str]] | None = None  # (id(plan), case id, files)

    def version(self) -> str:
        """Kernel and numba versions."""
        import numba

        import jkr_kernel
        return f"jkr_kernel {getattr(jkr_kernel, '__version__', '0.1.0')} (numba {numba.__version__})"

    def check(self, plan: Plan) -> None:
        """Refuse what the kernel cannot run."""
        guard(plan)

    def input_files(self, plan: Plan, case_id: str) -> dict[str, str]:
        """The kernel's inputs as files: the setup (JSON) and the initial grains (dump).
        Built once per plan and case (aggregate generation is not free)."""
        if self._files is not None and self._files[:2] == (id(plan), case_id):
            return self._files[2]
        guard(plan)
        st = initial_state(plan)
        self._state = st
        files = {SETUP_FILE: self._setup_json(plan, case_id, st),
                 "initial.dump": _dump_text(st["positions"], st["velocities"], st["omegas"],
                                            st["labels"], grain_radius(plan.scene))}
        self._files = (id(plan), case_id, files)
        return files

    def render(self, plan: Plan, case_id: str) -> str:
        """The kernel's setup as text (the counterpart of a deck), guarded."""
        return self.input_files(plan, case_id)[SETUP_FILE]

    def prepare(self, plan: Plan, directory: Path, case_id: str) -> None:
        """Write the setup and the initial grains."""
        for name, text in self.input_files(plan, case_id).items():
            (directory / name).write_text(text)

    @staticmethod
    def _setup_json(plan: Plan, case_id: str, st: dict[str, Any]) -> str:
        m = _material(plan)
        e = kernel_effects(plan)
        setup = {"case": case_id, "material": {k: getattr(m, k) for k in (
            "radius", "density", "youngs_modulus", "poisson", "surface_energy", "xi_crit")},
            "effects": {k: getattr(e, k) for k in ("rolling", "sliding", "twisting",
                                                    "normal_damping", "restitution", "friction",
                                                    "hertz_mode")},
            "dt_s": plan.timestep.dt, "steps": st["steps"], "grains": len(st["positions"])}
        if isinstance(plan.scene, PairScene) and plan.scene.finds_sticking:
            setup["sticking"] = plan.scene.sticking.model_dump()  # the steps are per speed
        return json.dumps(setup, indent=2)

    def execute(self, plan: Plan, directory: Path, *, timeout: float | None = None,
                progress: ProgressCallback | None = None) -> Execution:
        """Run the kernel; write trajectory, final state and energies; collect metrics."""
        import numba

        import jkr_kernel
        from ..post.dump_writer import DumpWriter

        s = plan.scene
        if self.threads:
            numba.set_num_threads(self.threads)
        if isinstance(s, PairScene) and s.finds_sticking:
            from .sticking import execute_sticking
            return execute_sticking(plan, directory, timeout=timeout, progress=progress)
        st = self._state or initial_state(plan)
        r = grain_radius(s)
        t0 = time.perf_counter()
        sim = make_simulation(plan, st)
        record = _Recorder(plan, st, directory, DumpWriter, r)
        total = st["steps"]

        def callback(sim_: Any) -> bool:
            record.sample(sim_)
            if progress is not None:
                progress(sim_.step, total)
            if timeout is not None and time.perf_counter() - t0 > timeout:
                raise RunFailedError(f"the JKR kernel ran past the timeout of {timeout:g} s")
            return True

        try:
            record.sample(sim)
            sim.run(total, callback_every=st["callback_every"], callback=callback)
        except jkr_kernel.NumericalInstabilityError as err:
            raise RunFailedError(f"the JKR kernel stopped at step {err.step}: {err} "
                                 f"(grains {list(err.grain_ids)[:10]})") from err
        finally:
            record.close()
        wall = time.perf_counter() - t0
        metrics = record.metrics(sim)
        info = {"threads": numba.get_num_threads(), "counters": sim.counters,
                "atom_steps_per_s": len(st["positions"]) * total / wall if wall > 0 else None}
        return Execution(wall_time_s=wall, steps=int(sim.step), metrics=metrics, warnings=[],
                         info=info)


def _box(x: np.ndarray, r: float) -> np.ndarray:
    return np.array([x.min(axis=0) - r, x.max(axis=0) + r])


def _columns(x: np.ndarray, v: np.ndarray, w: np.ndarray, labels: np.ndarray, r: float) -> dict:
    n = len(x)
    return {"id": np.arange(1, n + 1), "type": labels.astype(np.int64) + 1,
            "x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2],
            "omegax": w[:, 0], "omegay": w[:, 1], "omegaz": w[:, 2], "radius": np.full(n, r)}


def _dump_text(x, v, w, labels, r) -> str:
    import io

    from ..post.dump_writer import DumpWriter

    buf = io.StringIO()
    with DumpWriter(buf, boundary=("ss", "ss", "ss")) as wr:
        wr.write_frame(0, _box(x, r), _columns(x, v, w, labels, r))
    return buf.getvalue()


class _Recorder:
    """Samples the simulation: dump frames, energies, and (pairs) the trajectory for analysis."""

    def __init__(self, plan: Plan, st: dict[str, Any], directory: Path, writer_cls: Any, r: float):
        self.plan, self.st, self.dir, self.r = plan, st, directory, r
        every = plan.scene.output.dump_every
        self.dump_every = every
        self.writer = writer_cls(directory / TRAJECTORY_FILE, boundary=("ss", "ss", "ss")) \
            if every else None
        self.energy_rows: list[dict[str, float]] = []
        self.steps: list[int] = []
        self.pos: list[np.ndarray] = []
        self.vel: list[np.ndarray] = []
        self.omega: list[np.ndarray] = []
        self.pair = isinstance(plan.scene, (PairScene, DropScene))

    def sample(self, sim: Any) -> None:
        state = sim.state()
        step = int(state["step"])
        if self.pair:
            self.steps.append(step)
            self.pos.append(state["positions"])
            self.vel.append(state["velocities"])
            self.omega.append(state["omegas"])
        if self.writer is not None and step % self.dump_every == 0:
            self.writer.write_frame(step, _box(state["positions"], self.r),
                                    _columns(state["positions"], state["velocities"],
                                             state["omegas"], self.st["labels"], self.r))
        if not self.pair or step % max(1, self.st["steps"] // 200) == 0:
            e = sim.energies()
            e["step"] = step
            e["time_s"] = step * self.plan.timestep.dt
            self.energy_rows.append(e)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

    def metrics(self, sim: Any) -> dict[str, Any]:
        state = sim.state()
        (self.dir / FINAL_FILE).write_text(_dump_text(state["positions"], state["velocities"],
                                                      state["omegas"], self.st["labels"], self.r))
        self._write_energies()
        if self.pair:
            return self._pair_metrics(sim)
        from ..post.dust import aggregate_metrics

        return aggregate_metrics(state, self.st["labels"], self.r, self.plan, sim.energies(),
                                 self.dir, self.energy_rows)

    def _write_energies(self) -> None:
        import pandas as pd

        if self.energy_rows:
            pd.DataFrame(self.energy_rows).to_csv(self.dir / ENERGY_FILE, index=False)

    def _pair_metrics(self, sim: Any) -> dict[str, Any]:
        from ..post.pair import collision_metrics, wall_bounce_metrics

        if isinstance(self.plan.scene, DropScene):
            pos, vel = np.stack(self.pos), np.stack(self.vel)
            m = wall_bounce_metrics(np.array(self.steps), pos[:, 0, 2], vel[:, 0, 2], self.r,
                                    self.plan.timestep.dt, wall_tau(self.plan))
            m["energy"] = {k: float(v) for k, v in sim.energies().items()}
            return m

        m = collision_metrics(np.array(self.steps), np.stack(self.pos), np.stack(self.vel),
                              np.full(2, self.r), self.plan.timestep.dt, self.plan.timestep.tau_hertz,
                              np.stack(self.omega))
        v_final = self.vel[-1][1] - self.vel[-1][0]
        m["stuck"] = bool(sim.n_contacts > 0)
        m["final_relative_speed_m_s"] = float(np.linalg.norm(v_final))
        e = sim.energies()
        m["energy"] = {k: float(v) for k, v in e.items()}
        return m
