"""The settled pile on each engine, each run in a run directory of its own.

* LIGGGHTS reads the grains from a LAMMPS data file (``datafile.data_file_text``) in a deck
  (``templates/pile.deck.j2``) rendered from the deck context of the pile's ``bed`` plan, so the
  materials, the contact model (``hertz`` + ``tangential history``), the walls, the boundary
  flags, gravity and dt come from the same code and the same scene as every other deck;
* the JKR kernel runs in Hertz mode (LIGGGHTS' damping form) with its plane walls
  (``jkr_kernel.walls``: the same contact law, Coulomb wall friction), gravity from the scene.

A run's directory is ``<root>/<scene name>/<case id>/`` (:mod:`orchestrator.rundir`): the case
id hashes the resolved scene, the pile's set-up and the engine; the directory holds the
resolved scene, the engine's files and ``result.json`` (an :class:`orchestrator.api.Result`),
and a process owns it through the case lock while it runs.  A finished case is reused.
"""
from __future__ import annotations

import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..api import Result
from ..engines.base import get_engine
from ..rundir import (FINISHED, RESULT_FILE, SCENE_FILE, CaseLock, atomic_write_json,
                      atomic_write_text, case_dir, case_id, clear_case, read_result, utc_now)
from ..scene.loader import dump_scene_toml
from ..scene.validate import scene_to_dict
from .pile import PileInputs, PileRun, PileSpec, pile_inputs, pile_metrics, steps_of

#: Files of a LIGGGHTS pile run.
DATA_FILE = "pile.data"
DECK_FILE = "in.deck"
#: The final grains, as both engines' runs name it.
FINAL_FILE = "final.dump"
ENGINES = ("liggghts", "jkr")


# ----------------------------------------------------------------------------- LIGGGHTS
def liggghts_deck(spec: PileSpec, inputs: PileInputs) -> tuple[str, str]:
    """(deck text, data file text) of the pile on LIGGGHTS (one rank)."""
    from ..engines.liggghts.datafile import data_file_text
    from ..engines.liggghts.render import deck_values, environment

    plan, x = inputs.plan, inputs.positions
    grain = plan.type_of(spec.material)
    n = len(x)
    steps = steps_of(spec, plan.timestep.dt)
    ctx = deck_values(plan, plan.scene.name)
    ctx.update({
        "processors": None, "data_file": DATA_FILE, "count": n, "steps": steps,
        "max_steps": steps,
        "check_every": max(1, min(plan.scene.output.thermo_every, steps // 20)),
    })
    deck = environment().get_template("pile.deck.j2").render(**ctx)
    zeros = np.zeros((n, 3))
    data = data_file_text(np.arange(1, n + 1), np.full(n, grain.index), np.full(n, spec.radius),
                          np.full(n, grain.material.density), x, zeros, zeros, len(plan.types),
                          spec.box_lo, spec.box_hi)
    return deck, data


def run_liggghts(spec: PileSpec, inputs: PileInputs, directory: Path,
                 timeout: float | None = None) -> PileRun:
    """Run the pile on LIGGGHTS (1 rank) in ``directory``; KE from the thermo lines."""
    from ..engines.liggghts import logparse
    from ..engines.liggghts.engine import run_deck
    from ..engines.liggghts.profile import LiggghtsProfile
    from ..post.dump_text import DumpReader

    deck, data = liggghts_deck(spec, inputs)
    atomic_write_text(directory / DECK_FILE, deck)
    atomic_write_text(directory / DATA_FILE, data)
    out, screen, log = run_deck(LiggghtsProfile(), directory, DECK_FILE, deck, timeout=timeout)
    th = logparse.parse_thermo(log or screen)
    rows = np.array(th.rows)
    col = {c: k for k, c in enumerate(th.columns)}
    t = rows[:, col["Step"]] * inputs.plan.timestep.dt
    ke = rows[:, col["ke_trans"]] + rows[:, col["ke_rot"]]
    with DumpReader(directory / FINAL_FILE, sort_by_id=True) as reader:
        fr = reader[-1]
    return PileRun("liggghts", fr.positions, t, ke, out.wall_time_s)


# ----------------------------------------------------------------------------- kernel
def kernel_simulation(spec: PileSpec, inputs: PileInputs):
    """The pile as a :class:`jkr_kernel.Simulation` (Hertz mode, plane walls)."""
    import jkr_kernel
    from jkr_kernel.walls import box_walls

    from ..physics.jkr import kernel_material

    plan, x = inputs.plan, inputs.positions
    s = plan.scene
    grain, wall = plan.type_of(spec.material), plan.type_of(spec.wall_material)
    mat = kernel_material(grain.material, spec.radius, grain.youngs_modulus, adhesive=False)
    wmat = kernel_material(wall.material, spec.radius, wall.youngs_modulus, adhesive=False)
    eff = jkr_kernel.Effects.hertz(restitution=spec.restitution, friction=spec.friction)
    return jkr_kernel.Simulation(
        x, None, None, mat, eff, dt=plan.timestep.dt, gravity=s.gravity.vector,
        walls=jkr_kernel.Walls(box_walls(s.container.lo, s.container.hi, s.container.walls),
                               material=wmat, restitution=spec.wall_restitution,
                               friction=spec.wall_friction),
        v_ref=plan.timestep.speed, energy_check_every=spec.sample_every,
        skin=plan.max_radius * s.numerics.skin_fraction,   # LIGGGHTS' neighbor skin
        ids=np.arange(1, len(x) + 1))


def run_kernel(spec: PileSpec, inputs: PileInputs, directory: Path,
               timeout: float | None = None) -> PileRun:
    """Run the pile on the JKR kernel; KE sampled every ``sample_every`` steps; the final
    grains written to ``directory``.  (``timeout`` is not used: the kernel runs in-process.)"""
    sim = kernel_simulation(spec, inputs)
    t, ke = [0.0], [sim.energies()["kinetic"]]

    def sample(s: Any) -> bool:
        t.append(s.time)
        ke.append(s.energies()["kinetic"])
        return True

    t0 = time.perf_counter()
    sim.run(steps_of(spec, inputs.plan.timestep.dt), callback_every=spec.sample_every,
            callback=sample)
    wall = time.perf_counter() - t0
    e = sim.energies()
    run = PileRun("jkr", sim.state()["positions"], np.array(t), np.array(ke), wall)
    run.metrics["energy_closure"] = abs(e["total"] - sim.history[0]["total"]) / e["scale"]
    write_final(directory / FINAL_FILE, inputs, run.positions, spec.radius)
    return run


def write_final(path: Path, inputs: PileInputs, x: np.ndarray, r: float) -> None:
    """Grains at rest as a full-precision dump in the pile's box, with its boundary flags."""
    from ..post.dump_writer import DumpWriter

    c = inputs.plan.scene.container
    flags = tuple(b * 2 if len(b) == 1 else b for b in c.boundary.split())
    n = len(x)
    zeros = np.zeros(n)
    columns = {"id": np.arange(1, n + 1), "type": np.ones(n, dtype=np.int64),
               "x": x[:, 0], "y": x[:, 1], "z": x[:, 2], "vx": zeros, "vy": zeros, "vz": zeros,
               "omegax": zeros, "omegay": zeros, "omegaz": zeros, "radius": np.full(n, r)}
    with DumpWriter(path, boundary=flags) as wr:  # type: ignore[arg-type]
        wr.write_frame(0, np.array([c.lo, c.hi]), columns)


_RUNNERS: dict[str, Callable[..., PileRun]] = {"liggghts": run_liggghts, "jkr": run_kernel}


# ----------------------------------------------------------------------------- run directories
def pile_case_id(spec: PileSpec, inputs: PileInputs, engine: str) -> str:
    """The case id of one engine's run: the resolved scene and the pile's set-up (lattice,
    jitter, duration, sampling and analysis window, which the scene does not hold)."""
    return case_id({"scene": scene_to_dict(inputs.plan.scene), "pile": asdict(spec)}, engine)


def run_pile_case(spec: PileSpec, inputs: PileInputs, engine: str, root: str | os.PathLike[str],
                  timeout: float | None = None) -> Result:
    """Run the pile on one engine in its case directory under ``root`` (a finished case is
    reused); the metrics of :func:`.pile.pile_metrics` plus ``dt_s`` and ``steps``."""
    if engine not in _RUNNERS:
        raise ValueError(f"engine = {engine!r}: 'liggghts' or 'jkr'")
    plan = inputs.plan
    cid = pile_case_id(spec, inputs, engine)
    directory = case_dir(root, plan.scene.name, cid)
    existing = read_result(directory)
    if existing and existing.get("status") == FINISHED:
        return Result.from_dict(existing, reused=True)
    version = get_engine(engine).version()
    with CaseLock(directory):
        existing = read_result(directory)  # another process may have finished it meanwhile
        if existing and existing.get("status") == FINISHED:
            return Result.from_dict(existing, reused=True)
        clear_case(directory)
        result = Result(status="running", scene=plan.scene.name, case_id=cid,
                        run_dir=str(directory), engine=engine, engine_version=version,
                        dt_s=plan.timestep.dt, dt_over_tau=plan.timestep.dt_over_tau,
                        steps=steps_of(spec, plan.timestep.dt), timestep=plan.timestep.as_dict(),
                        started_at=utc_now(), info={"pid": os.getpid(), "pile": asdict(spec)})
        atomic_write_text(directory / SCENE_FILE, dump_scene_toml(plan.scene))
        atomic_write_json(directory / RESULT_FILE, result.to_dict())
        _run_recorded(spec, inputs, result, directory, timeout)
    return result


def _run_recorded(spec: PileSpec, inputs: PileInputs, result: Result, directory: Path,
                  timeout: float | None) -> None:
    """Run and record the outcome in ``result.json``: ``failed`` (then re-raised),
    ``interrupted`` (Ctrl-C, SIGTERM) or ``finished`` with the metrics."""
    t0 = time.perf_counter()
    try:
        run = _RUNNERS[result.engine](spec, inputs, directory, timeout)
    except BaseException as err:
        failed = isinstance(err, Exception)
        result.status = "failed" if failed else "interrupted"
        if failed:
            result.error = {"type": type(err).__name__, "message": str(err),
                            "log_tail": getattr(err, "log_tail", "")}
        result.wall_time_s = time.perf_counter() - t0
        result.finished_at = utc_now()
        atomic_write_json(directory / RESULT_FILE, result.to_dict())
        raise
    metrics = pile_metrics(spec, run)
    metrics["dt_s"] = result.dt_s
    metrics["steps"] = result.steps
    result.metrics = metrics
    result.wall_time_s = run.wall_time_s
    result.finished_at = utc_now()
    result.status = FINISHED
    atomic_write_json(directory / RESULT_FILE, result.to_dict())


def run_pile(spec: PileSpec, out: str | os.PathLike[str], engines: tuple[str, ...] = ENGINES,
             timeout: float | None = None) -> dict[str, dict[str, Any]]:
    """Run one seed of the pile on the engines, each in its case directory under ``out``;
    metrics per engine."""
    inputs = pile_inputs(spec)
    return {engine: run_pile_case(spec, inputs, engine, out, timeout).metrics
            for engine in engines}
