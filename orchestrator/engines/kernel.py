"""The JKR kernel engine: a plan becomes arrays for :mod:`jkr_kernel`, runs in process, and
writes its dumps through the shared post-processor's writer (``dump custom`` text).

Scenes it runs: the kinds with ``kernel = True`` (:mod:`orchestrator.kinds`): ``pair`` (JKR, or
Hertz mode for the cross-check with LIGGGHTS), ``aggregate`` (two BPCA/BCCA aggregates),
``drop`` (a grain on a plane wall) and ``pile`` (a settling pile in a walled box); each kind
gives its initial grains, walls and metrics.  It
refuses effects it does not implement.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ImpossibleCombinationError, OrchestratorError, RunFailedError
from ..plan import Plan
from ..scene.kind import kind_of, registered_kinds
from .execution import Execution, ProgressCallback
from .kernel_checkpoint import (CHECKPOINT_FILE, PROGRESS_FILE, CaseCheckpoint,
                                CheckpointPolicy, ProgressLog, peak_rss_bytes, poll_interval)
from .kernel_setup import (grain_material, kernel_effects, make_simulation,  # noqa: F401
                           pair_state)

SETUP_FILE = "kernel.json"
TRAJECTORY_FILE = "trajectory.dump"
FINAL_FILE = "final.dump"
INITIAL_FILE = "initial.dump"
ENERGY_FILE = "energy.csv"
#: Effects the kernel implements.
SUPPORTED = {"adhesion", "sliding", "rolling", "twisting", "normal_damping", "friction", "gravity",
             "walls"}


def _kinds_run() -> str:
    """The kinds the kernel runs, for messages (``'pair', 'aggregate' and 'drop'``)."""
    names = [k.name for k in registered_kinds().values() if k.kernel]
    return ", ".join(f"'{n}'" for n in names[:-1]) + f" and '{names[-1]}'"


def guard(plan: Plan) -> None:
    """Refuse what the kernel cannot run: other scene kinds, unsupported effects, mixed grains."""
    s = plan.scene
    kind = kind_of(s)
    probs: list[tuple[str, object, str]] = []
    if not kind.kernel:
        probs.append(("engine", "jkr", f"the JKR kernel runs {_kinds_run()} scenes, "
                      f"not '{s.kind}' (use engine 'liggghts')"))
    probs += kind.kernel_problems(plan)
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
    if probs:
        raise ImpossibleCombinationError(probs, f"'{s.name}' on the JKR kernel")


def grain_radius(scene: Any) -> float:
    """The (single) grain radius of a kernel scene, m."""
    return kind_of(scene).kernel_radius(scene)


def initial_state(plan: Plan) -> dict[str, Any]:
    """Positions (m), velocities (m/s), omegas (rad/s), labels and the run length (steps)."""
    return kind_of(plan.scene).kernel_state(plan)


class KernelEngine:
    """Runs the scene kinds that declare ``kernel = True`` (pair, aggregate, drop, pile) on
    :mod:`jkr_kernel`; their set-up and metrics come from the kind."""

    name = "jkr"

    def __init__(self, threads: int | None = None, checkpoint_every_s: float | None = 300.0,
                 checkpoint_every_steps: int | None = None, warm_up: bool = False):
        self.threads = threads
        #: When aggregate runs write checkpoints (wall seconds or steps).
        self.checkpoints = CheckpointPolicy(checkpoint_every_s, checkpoint_every_steps)
        #: Compile in a child process before a large run's set-up (:mod:`.kernel_warmup`).
        self.warm_up = warm_up
        #: (wall s, problem or None) of the last warm-up; None: none ran.
        self.warm_up_outcome: tuple[float, str | None] | None = None
        self._state: dict[str, Any] | None = None
        self._files: tuple[int, str, str] | None = None  # (id(plan), case id, set-up JSON)

    def version(self) -> str:
        """Kernel and numba versions."""
        import numba

        import jkr_kernel
        return f"jkr_kernel {getattr(jkr_kernel, '__version__', '0.1.0')} (numba {numba.__version__})"

    def check(self, plan: Plan) -> None:
        """Refuse what the kernel cannot run."""
        guard(plan)

    def _setup(self, plan: Plan, case_id: str) -> str:
        """The set-up JSON, guarded; the initial state behind it is built once per plan and
        case (aggregate generation is not free) and kept for :meth:`execute`."""
        if self._files is None or self._files[:2] != (id(plan), case_id):
            guard(plan)
            if self.warm_up:
                self._compile_in_child(plan)
            st = initial_state(plan)
            self._state = st
            self._files = (id(plan), case_id, self._setup_json(plan, case_id, st))
        return self._files[2]

    def _compile_in_child(self, plan: Plan) -> None:
        """Before the set-up of a large case: its small copy, run in a child process, compiles
        every kernel function into numba's cache (:mod:`.kernel_warmup`)."""
        from .kernel_warmup import warm_up

        small = kind_of(plan.scene).kernel_warm_up_scene(plan.scene)
        self.warm_up_outcome = None if small is None else warm_up(small)

    def _warm_up_report(self) -> tuple[dict[str, Any], list[str]]:
        """The warm-up's entry of ``result.json``'s info, and its warning if it failed."""
        if self.warm_up_outcome is None:
            return {}, []
        wall, problem = self.warm_up_outcome
        warnings = [] if problem is None else [
            f"compiling the kernel in a child process failed ({problem}); the run compiled "
            "for itself and holds the compiler's memory (57-170 MiB)"]
        return {"warm_up_s": wall}, warnings

    def input_files(self, plan: Plan, case_id: str) -> dict[str, str]:
        """The kernel's inputs as files: the setup (JSON) and the initial grains (dump)."""
        setup = self._setup(plan, case_id)
        st = self._state
        return {SETUP_FILE: setup,
                INITIAL_FILE: _dump_text(st["positions"], st["velocities"], st["omegas"],
                                         st["labels"], grain_radius(plan.scene))}

    def render(self, plan: Plan, case_id: str) -> str:
        """The kernel's setup as text (the counterpart of a deck), guarded."""
        return self._setup(plan, case_id)

    def prepare(self, plan: Plan, directory: Path, case_id: str) -> None:
        """Write the setup and the initial grains (streamed to the file: a 512,000-grain
        initial dump is 0.1 GB of text)."""
        (directory / SETUP_FILE).write_text(self._setup(plan, case_id))
        st = self._state
        _write_dump(directory / INITIAL_FILE, 0, st["positions"], st["velocities"], st["omegas"],
                    st["labels"], grain_radius(plan.scene))

    @staticmethod
    def _setup_json(plan: Plan, case_id: str, st: dict[str, Any]) -> str:
        m = grain_material(plan)
        e = kernel_effects(plan)
        setup = {"case": case_id, "material": {k: getattr(m, k) for k in (
            "radius", "density", "youngs_modulus", "poisson", "surface_energy", "xi_crit")},
            "effects": {k: getattr(e, k) for k in ("rolling", "sliding", "twisting",
                                                    "normal_damping", "restitution", "friction",
                                                    "hertz_mode", "breaking")},
            "dt_s": plan.timestep.dt, "steps": st["steps"], "grains": len(st["positions"])}
        setup.update(kind_of(plan.scene).kernel_setup_extra(plan))
        return json.dumps(setup, indent=2)

    def execute(self, plan: Plan, directory: Path, *, timeout: float | None = None,
                progress: ProgressCallback | None = None) -> Execution:
        """Run the kernel; write trajectory, final state and energies; collect metrics.

        Aggregate runs write checkpoints (:mod:`.kernel_checkpoint`) and continue from
        the case's checkpoint when there is one (a re-run after the process was killed)."""
        import numba

        s = plan.scene
        if self.threads:
            numba.set_num_threads(self.threads)
        if getattr(s, "finds_sticking", False):
            from .sticking import execute_sticking
            return execute_sticking(plan, directory, timeout=timeout, progress=progress)
        st = self._state or initial_state(plan)
        t0 = time.perf_counter()
        n_grains = len(st["positions"])
        self._state = None
        # the simulation takes the grains over: no second copy (72 bytes per grain) beside it
        sim = make_simulation(plan, st, take=True)
        st = {**st, "n_grains": n_grains}
        session = _Session(plan, st, directory, sim, self.checkpoints)
        session.run(progress, timeout, t0)
        wall = time.perf_counter() - t0
        metrics = session.record.metrics(sim)
        session.finished()
        steps_now = int(sim.step) - session.start_step
        warm_info, warm_warnings = self._warm_up_report()
        info = {"threads": numba.get_num_threads(), "counters": sim.counters,
                "atom_steps_per_s": st["n_grains"] * steps_now / wall if wall > 0 else None,
                **session.info(wall), **warm_info}
        return Execution(wall_time_s=session.wall_before + wall, steps=int(sim.step),
                         metrics=metrics, warnings=[*warm_warnings, *session.warnings,
                                                    *metrics.pop("warnings", [])], info=info)

    def reanalyse(self, plan: Plan, directory: Path, case_id: str) -> tuple[dict[str, Any], list[str]]:
        """Refused: a kernel case is analysed from what the run held in memory (the contact
        graph of its final state, the remnant history, a pair's full trajectory), which its
        files do not keep; the case has to run again."""
        raise OrchestratorError(
            f"{directory}: a {plan.scene.kind} case of the JKR kernel cannot be re-analysed "
            "from its files (its analysis needs the final contact graph and the samples the run "
            "kept in memory); run it again with force=True (--force) instead")

    def resume_files(self, directory: Path) -> set[str]:
        """The files of an unfinished case that a re-run continues from (``api.run`` keeps
        them): the checkpoint, the trajectory written up to it, the progress log."""
        if (directory / CHECKPOINT_FILE).exists():
            return {CHECKPOINT_FILE, TRAJECTORY_FILE, PROGRESS_FILE}
        return set()


class _Session:
    """One sitting of a kernel run: the recorder, the checkpoint (restored when the case has
    one), the progress log, and the run loop between them."""

    def __init__(self, plan: Plan, st: dict[str, Any], directory: Path, sim: Any,
                 policy: CheckpointPolicy):
        from ..post.dump_writer import DumpWriter

        self.sim, self.st, self.total = sim, st, int(st["steps"])
        self.pair = kind_of(plan.scene).kernel_samples_trajectory
        # two-grain runs take seconds and sample the whole trajectory: no checkpoints
        self.ckpt = CaseCheckpoint(directory, policy if not self.pair else CheckpointPolicy(None))
        self.warnings: list[str] = []
        ck = self._load()
        self.record = _Recorder(plan, st, directory, DumpWriter, grain_radius(plan.scene),
                                resume=None if ck is None else ck.extra_meta)
        self.wall_before, self.sittings = 0.0, 1
        if ck is not None:
            self._restore(ck)
        else:
            self.record.sample(sim)
        self.start_step = int(sim.step)
        self.ckpt.start_at(sim.step)
        self.log = ProgressLog(directory / PROGRESS_FILE, self.total, sim.step, st["n_grains"])

    def _load(self) -> Any:
        from jkr_kernel.checkpoint import CheckpointError

        try:
            return self.ckpt.load()
        except CheckpointError as err:
            raise RunFailedError(f"the case's checkpoint cannot be read: {err}; run with "
                                 "--force (force=True) to start the case over") from err

    def _restore(self, ck: Any) -> None:
        from jkr_kernel.checkpoint import CheckpointError

        try:
            self.sim.restore_checkpoint(ck)
        except CheckpointError as err:
            raise RunFailedError(f"the case's checkpoint does not fit this run: {err}; run "
                                 "with --force (force=True) to start the case over") from err
        self.record.restore(ck)
        meta = ck.extra_meta
        self.wall_before = float(meta.get("wall_time_s", 0.0))
        self.sittings = int(meta.get("sittings", 1)) + 1
        self.warnings = list(meta.get("warnings", []))  # of earlier sittings
        if ck.meta.get("kernel") != self.sim.kernel.__name__:
            self.warnings.append(
                f"sitting {self.sittings} resumed from a checkpoint written by kernel build "
                f"{ck.meta.get('kernel')} with build {self.sim.kernel.__name__}: the run is "
                "not bit-identical to an uninterrupted one")

    def run(self, progress: ProgressCallback | None, timeout: float | None, t0: float) -> None:
        """Run to the end, sampling, checkpointing and logging on the way."""
        import jkr_kernel

        sample_every = int(self.st["callback_every"])
        tick = poll_interval(sample_every, self.st["n_grains"],
                             self.ckpt.policy.every_steps)
        stop = _TermSignal()

        def callback(sim_: Any) -> bool:
            if stop.received:   # between two chunks: the state and the samples are consistent
                self._stop_on_signal(time.perf_counter() - t0)
            if sim_.step % sample_every == 0 or sim_.step == self.total:
                self.record.sample(sim_)
            if progress is not None:
                progress(sim_.step, self.total)
            if self.ckpt.due(sim_.step):
                self.save(time.perf_counter() - t0)
                self.log.write(sim_.step, f"checkpoint at step {sim_.step}, "
                               f"{self.record.closure_note()}", force=True)
            else:
                self.log.write(sim_.step)
            if timeout is not None and time.perf_counter() - t0 > timeout:
                raise RunFailedError(f"the JKR kernel ran past the timeout of {timeout:g} s")
            return True

        try:
            with stop:   # installed before the log says the run started
                self.log.write(self.sim.step, f"sitting {self.sittings} starts", force=True)
                self.sim.run(self.total - self.sim.step, callback_every=tick, callback=callback)
            if stop.received:   # after the last callback
                self._stop_on_signal(time.perf_counter() - t0)
            if self.ckpt.policy.enabled and self.ckpt.last_step != self.sim.step:
                self.save(time.perf_counter() - t0)   # the analysis can fail; the run is kept
        except jkr_kernel.NumericalInstabilityError as err:
            raise RunFailedError(f"the JKR kernel stopped at step {err.step}: {err} "
                                 f"(grains {list(err.grain_ids)[:10]})") from err
        finally:
            self.record.close()
        self.log.write(self.sim.step, "run done", force=True)

    def _stop_on_signal(self, wall_now: float) -> None:
        """SIGTERM arrived: write a checkpoint at this consistent point, then end the process
        the way the command line does (SystemExit 143: the case is marked interrupted)."""
        import signal

        if self.ckpt.policy.enabled and self.ckpt.last_step != self.sim.step:
            self.save(wall_now)
        self.log.write(self.sim.step, f"SIGTERM: checkpoint at step {self.ckpt.last_step}, "
                       "stopped", force=True)
        raise SystemExit(128 + signal.SIGTERM)

    def save(self, wall_now: float) -> None:
        """Write the checkpoint (the simulation and the recorder's samples)."""
        extra, meta = self.record.checkpoint_data()
        meta.update(wall_time_s=self.wall_before + wall_now, sittings=self.sittings,
                    warnings=self.warnings)
        self.ckpt.save(self.sim, extra, meta)

    def finished(self) -> None:
        """The case's metrics are in: its checkpoint is no longer needed."""
        self.ckpt.remove()

    def info(self, wall: float) -> dict[str, Any]:
        """Facts of the run for ``result.json``'s info."""
        rss = peak_rss_bytes()
        return {"sittings": self.sittings, "resumed_from_step": self.start_step or None,
                "checkpoints_written": self.ckpt.written, "wall_time_this_sitting_s": wall,
                "peak_rss_bytes": rss, "peak_rss_bytes_per_grain": rss / self.st["n_grains"]}


class _TermSignal:
    """While the ``with`` block runs (in the main thread), SIGTERM only raises a flag that the
    run loop checks between two chunks (a handler raising at once could stop the process
    between a kernel call and the step count that goes with it, leaving a state no checkpoint
    may hold); the previous handler is put back afterwards."""

    def __init__(self) -> None:
        self.received = False
        self._previous: Any = None

    def _handler(self, _signum: int, _frame: Any) -> None:
        self.received = True

    def __enter__(self) -> "_TermSignal":
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def _box(x: np.ndarray, r: float) -> np.ndarray:
    return np.array([x.min(axis=0) - r, x.max(axis=0) + r])


def _columns(x: np.ndarray, v: np.ndarray, w: np.ndarray, labels: np.ndarray, r: float) -> dict:
    n = len(x)
    return {"id": np.arange(1, n + 1), "type": labels.astype(np.int64) + 1,
            "x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2],
            "omegax": w[:, 0], "omegay": w[:, 1], "omegaz": w[:, 2], "radius": np.full(n, r)}


def _write_dump(path: Path, step: int, x, v, w, labels, r) -> None:
    """One frame of the grains to ``path``, streamed (no text of the whole frame in memory)."""
    from ..post.dump_writer import DumpWriter

    with DumpWriter(path, boundary=("ss", "ss", "ss")) as wr:
        wr.write_frame(int(step), _box(x, r), _columns(x, v, w, labels, r))


def _dump_text(x, v, w, labels, r) -> str:
    import io

    from ..post.dump_writer import DumpWriter

    buf = io.StringIO()
    with DumpWriter(buf, boundary=("ss", "ss", "ss")) as wr:
        wr.write_frame(0, _box(x, r), _columns(x, v, w, labels, r))
    return buf.getvalue()


#: Grains from which an aggregate run keeps its reference positions (start, two-thirds check)
#: in files of the case directory instead of memory (:class:`~..post.dust_outcome.SpilledArray`).
SPILL_FROM_GRAINS = 20_000


class _Recorder:
    """Samples the simulation: dump frames, energies, and (pairs) the trajectory for analysis."""

    def __init__(self, plan: Plan, st: dict[str, Any], directory: Path, writer_cls: Any, r: float,
                 resume: dict[str, Any] | None = None):
        self.plan, self.st, self.dir, self.r = plan, st, directory, r
        every = plan.scene.output.dump_every
        self.dump_every = every
        self.writer = None
        if every:
            path = directory / TRAJECTORY_FILE
            if resume is not None:  # drop the frames written after the checkpoint
                with open(path, "ab") as fh:
                    fh.truncate(int(resume.get("trajectory_bytes", 0)))
            self.writer = writer_cls(path, boundary=("ss", "ss", "ss"), append=resume is not None)
        self.energy_rows: list[dict[str, float]] = []
        self.steps: list[int] = []
        self.pos: list[np.ndarray] = []
        self.vel: list[np.ndarray] = []
        self.omega: list[np.ndarray] = []
        kind = kind_of(plan.scene)
        self.pair = kind.kernel_samples_trajectory
        from ..post.dust_outcome import RemnantHistory
        #: The largest remnant in time (aggregate collisions: its convergence is checked).
        spill = directory if len(st["labels"]) >= SPILL_FROM_GRAINS else None
        self.remnants = RemnantHistory(st["labels"], st["steps"], plan.timestep.dt,
                                       spill_dir=spill) if kind.kernel_tracks_remnants else None

    def sample(self, sim: Any) -> None:
        """One sample: the remnant history, a dump frame when due, the energies. The grains'
        positions, velocities and spins are copied out only where a sample keeps or writes
        them (a 512,000-grain copy is 37 MB)."""
        step = int(sim.step)
        dump = self.writer is not None and step % self.dump_every == 0
        if self.pair or dump:
            state = sim.state(forces=False)
        elif self.remnants is not None and self.remnants.wants_positions(step):
            state = sim.state(forces=False, spins=False, ids=False, contacts=False)
        else:
            state = {"step": np.int64(step)}
        if self.remnants is not None:
            state["contact_index"] = sim.contact_index()
            self.remnants.sample(state)
        if self.pair:
            self.steps.append(step)
            self.pos.append(state["positions"])
            self.vel.append(state["velocities"])
            self.omega.append(state["omegas"])
        if dump:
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

    def closure_note(self) -> str:
        """The energy books so far: (total - total at the start) over the kinetic energy at the
        start, at the last sample, and the share of it dissipated."""
        if len(self.energy_rows) < 2:
            return "energy closure: no samples yet"
        first, last = self.energy_rows[0], self.energy_rows[-1]
        k0 = first["kinetic"] or float("nan")
        return (f"energy closure (total - total_0)/K_0 = {(last['total'] - first['total']) / k0:.2e}"
                f" at step {last['step']}, dissipated {last['dissipated'] / k0:.3g} K_0")

    def checkpoint_data(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The samples so far as arrays and JSON-able data (for the run's checkpoint)."""
        from ..post.dust_outcome import history_to_checkpoint

        meta: dict[str, Any] = {"energy_rows": self.energy_rows, "trajectory_bytes": 0}
        extra: dict[str, np.ndarray] = {}
        if self.writer is not None:
            self.writer.flush()
            meta["trajectory_bytes"] = (self.dir / TRAJECTORY_FILE).stat().st_size
        if self.remnants is not None:
            arrays, meta["remnants"] = history_to_checkpoint(self.remnants)
            extra.update({f"remnants_{k}": v for k, v in arrays.items()})
        return extra, meta

    def restore(self, ck: Any) -> None:
        """Take the samples back from a checkpoint written by :meth:`checkpoint_data`."""
        from ..post.dust_outcome import history_from_checkpoint

        meta = ck.extra_meta
        self.energy_rows = list(meta["energy_rows"])
        if self.remnants is not None:
            arrays = {k[len("remnants_"):]: v for k, v in ck.extra.items()
                      if k.startswith("remnants_")}
            history_from_checkpoint(self.remnants, arrays, meta["remnants"])

    def metrics(self, sim: Any) -> dict[str, Any]:
        """The final dump and energies, then the kind's metrics.

        Kinds that track remnants (aggregate collisions) analyse a copy of the final state:
        it is kept as :attr:`final_state` (with :attr:`final_energies`) and the simulation's
        arrays are freed (:meth:`jkr_kernel.Simulation.release`) before anything is written,
        so the dumps, figures and analysis of 512,000 grains do not sit beside the kernel's
        ~300 MB. The other kinds take their own state from ``sim``."""
        kind = kind_of(self.plan.scene)
        if kind.kernel_tracks_remnants:
            self.final_energies = sim.energies()
            state = self.final_state = sim.release_state()
        else:
            state = sim.state(forces=False)
        _write_dump(self.dir / FINAL_FILE, int(state["step"]), state["positions"],
                    state["velocities"], state["omegas"], self.st["labels"], self.r)
        del state
        out = kind.kernel_metrics(self.plan, self, sim)
        self._write_energies()
        if self.remnants is not None:
            self.remnants.drop_spilled()
        return out

    def _write_energies(self) -> None:
        import pandas as pd

        if self.energy_rows:
            pd.DataFrame(self.energy_rows).to_csv(self.dir / ENERGY_FILE, index=False)
