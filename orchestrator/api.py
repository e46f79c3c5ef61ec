"""The Python API: ``run(scene) -> Result`` and ``render(scene)``; the CLI calls these."""
from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from .engines.base import Engine, get_engine
from .errors import OrchestratorError, RunFailedError
from .plan import Plan, make_plan
from .rundir import (DEFAULT_ROOT, FINISHED, RESULT_FILE, SCENE_FILE, CaseLock,
                     atomic_write_json, atomic_write_text, case_dir, case_id, clear_case,
                     read_result)
from .rundir import utc_now as _now
from .scene.canonical import canonical_scene
from .scene.kind import kind_of
from .scene.loader import base_dir_of, dump_scene_toml, load_scene, read_toml
from .scene.model import SceneModel
from .scene.support import support_warnings
from .user_errors import make_dir, planning_errors, run_failed
from .version import __version__

@dataclass
class Result:
    """The outcome of one case, as stored in ``result.json``.

    Attributes
    ----------
    status : str
        ``finished``, ``running``, ``failed``, ``interrupted``.
    dt_s : float
        Time step, s.  ``dt_over_tau`` is dt over the Hertz contact time (docs/physics.md eq. 1).
    wall_time_s : float
        Wall-clock time of the engine run, s.
    metrics : dict
        Scene-specific results (SI units, names carry the unit where not obvious).
    """

    status: str
    scene: str
    case_id: str
    run_dir: str
    engine: str
    engine_version: str
    orchestrator_version: str = __version__
    wall_time_s: float | None = None
    dt_s: float | None = None
    dt_over_tau: float | None = None
    steps: int | None = None
    np: int = 1
    metrics: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    timestep: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    error: dict[str, Any] | None = None
    started_at: str | None = None
    finished_at: str | None = None
    info: dict[str, Any] = field(default_factory=dict)
    reused: bool = False

    @property
    def ok(self) -> bool:
        """Whether the case finished."""
        return self.status == FINISHED

    @property
    def path(self) -> Path:
        """The case directory."""
        return Path(self.run_dir)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``result.json`` (the fields of :data:`RESULT_FIELDS`)."""
        d = asdict(self)
        return {name: d[name] for name in RESULT_FIELDS}

    @classmethod
    def from_dict(cls, data: dict[str, Any], reused: bool = False) -> "Result":
        """Rebuild from ``result.json`` data (unknown keys ignored)."""
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in known}, reused=reused)


#: The fields of ``result.json``: every field of :class:`Result` but ``reused`` (which says how
#: this process came by the result, not what the case produced).
RESULT_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Result) if f.name != "reused")


def case_id_of(sc: SceneModel, plan: Plan) -> str:
    """Case id: the resolved scene, its engine, and the case ids of the scenes it starts from."""
    data = canonical_scene(sc)  # fields added since the id schema are left out at their default
    extras = kind_of(sc).id_extras(sc)
    if extras:  # a kind's set-up version (absent for kinds whose set-up never changed)
        data["__set_up__"] = extras
    if plan.dependencies:
        data["__dependencies__"] = {name: case_id_of(dep, make_plan(dep))
                                    for name, dep in plan.dependencies.items()}
    return case_id(data, plan.engine)


def _prepare(scene: str | Path | dict | SceneModel, overrides: list[str] | None,
             engine: str | None) -> tuple[SceneModel, Plan, str]:
    with planning_errors(str(scene) if isinstance(scene, (str, Path)) else "<scene>"):
        sc = load_scene(scene, overrides)
    with planning_errors(sc.name):
        plan = make_plan(sc, engine)
        return sc, plan, case_id_of(sc, plan)


def _dependency_dir(dep: SceneModel, root: Path) -> Path:
    return case_dir(root, dep.name, case_id_of(dep, make_plan(dep)))


def _attach_finished_dependencies(plan: Plan, root: Path) -> None:
    """Point the plan at its dependencies' finished run directories, or explain what to run."""
    for name, dep in plan.dependencies.items():
        directory = _dependency_dir(dep, root)
        res = read_result(directory)
        if not res or res.get("status") != FINISHED:
            raise OrchestratorError(
                f"the {name} scene '{dep.name}' has not finished under {root} yet: run it first "
                f"(python -m orchestrator run {dep.name} --out {root}) or run this scene, which "
                "runs it for you")
        plan.inputs[name] = str(directory)
    plan.cache_root = str(root)


def render(scene: str | Path | dict | SceneModel, out: str | os.PathLike[str] | None = None, *,
           overrides: list[str] | None = None, engine: str | None = None, np: int = 1,
           root: str | os.PathLike[str] | None = None) -> Path:
    """Validate a scene and write its deck and resolved scene; run nothing.

    Returns the directory written (``out``, default ``runs/<scene>/<case-id>``).  A scene that
    starts from another (an impact from its bed) needs that one finished under ``root``.
    """
    sc, plan, cid = _prepare(scene, overrides, engine)
    _attach_finished_dependencies(plan, Path(root) if root is not None else DEFAULT_ROOT)
    eng = get_engine(plan.engine, np)
    with planning_errors(sc.name):
        files = eng.input_files(plan, cid)  # type: ignore[attr-defined]
    directory = Path(out) if out is not None else case_dir(DEFAULT_ROOT, sc.name, cid)
    make_dir(directory, "--out")
    for name, text in files.items():
        atomic_write_text(directory / name, text)
    atomic_write_text(directory / SCENE_FILE, dump_scene_toml(sc))
    return directory


def run(scene: str | Path | dict | SceneModel, out: str | os.PathLike[str] | None = None, *,
        overrides: list[str] | None = None, np: int = 1, force: bool = False,
        engine: str | None = None, timeout: float | None = None,
        progress: bool = False, checkpoint_every: float | None = 300.0,
        checkpoint_every_steps: int | None = None) -> Result:
    """Validate, plan, run and analyse one scene.

    Parameters
    ----------
    scene
        Preset name, TOML path, dict or scene object.
    out
        Root of the run directories (default ``runs``); the case goes to
        ``<out>/<scene>/<case-id>/``.
    overrides
        ``FIELD=VALUE`` strings (dotted paths), validated like the file.
    np
        MPI ranks for LIGGGHTS.
    force
        Re-run a case that already finished.
    timeout
        Wall-clock limit of the engine run, s.
    progress
        Show a progress bar on stderr.
    checkpoint_every, checkpoint_every_steps
        JKR-kernel aggregate runs (pair and drop runs take seconds and write none): wall
        time between checkpoints, s (None: never), and/or steps between them. A case that did not finish (killed, timed out, failed)
        and left a checkpoint continues from it when run again (``force`` starts it over);
        the continued run is bit-identical to an uninterrupted one.

    Returns
    -------
    Result
        Also written to ``result.json``.  Engine failures are raised after the failure has been
        recorded in ``result.json`` (status ``failed``).
    """
    sc, plan, cid = _prepare(scene, overrides, engine)
    options = {"checkpoint_every_s": checkpoint_every, "warm_up": True,
               "checkpoint_every_steps": checkpoint_every_steps} if plan.engine == "jkr" else {}
    eng = get_engine(plan.engine, np, **options)
    root = Path(out) if out is not None else DEFAULT_ROOT
    directory = case_dir(root, sc.name, cid)
    existing = read_result(directory)
    if existing and existing.get("status") == FINISHED and not force:
        return Result.from_dict(existing, reused=True)
    for dep in plan.dependencies.values():  # computed once, shared by every scene built on it
        run(dep, root, np=np, timeout=timeout, progress=progress)
    _attach_finished_dependencies(plan, root)
    # everything that can refuse the case happens before its directory exists
    with planning_errors(sc.name):
        eng.render(plan, cid)  # type: ignore[attr-defined]
    version = eng.version()
    make_dir(directory, "--out")
    with CaseLock(directory):
        existing = read_result(directory)  # another process may have finished it meanwhile
        if existing and existing.get("status") == FINISHED and not force:
            return Result.from_dict(existing, reused=True)
        resume = getattr(eng, "resume_files", None)
        clear_case(directory, keep=resume(directory) if resume is not None and not force else set())
        return _run_locked(sc, plan, cid, eng, version, directory, np, timeout, progress)


def _run_locked(sc: SceneModel, plan: Plan, cid: str, eng: Engine, version: str, directory: Path,
                np: int, timeout: float | None, progress: bool) -> Result:
    result = Result(status="running", scene=sc.name, case_id=cid, run_dir=str(directory),
                    engine=eng.name, engine_version=version, dt_s=plan.timestep.dt,
                    dt_over_tau=plan.timestep.dt_over_tau, np=np,
                    timestep=plan.timestep.as_dict(), notes=list(plan.notes), started_at=_now(),
                    info={"pid": os.getpid(), "inputs": dict(plan.inputs)})
    if plan.dependencies and base_dir_of(sc) is not None:  # where scene.toml's paths start
        result.info["scene_dir"] = str(base_dir_of(sc))
    atomic_write_text(directory / SCENE_FILE, dump_scene_toml(sc))
    atomic_write_json(directory / RESULT_FILE, result.to_dict())
    bar = _ProgressBar(enabled=progress, label=f"{sc.name}/{cid}")
    t0 = time.perf_counter()
    try:
        eng.prepare(plan, directory, cid)
        ex = eng.execute(plan, directory, timeout=timeout, progress=bar.update)
    except Exception as caught:  # recorded as failed, then re-raised
        err = run_failed(caught, directory)
        result.status = "failed"
        result.error = {"type": type(err).__name__, "message": str(err),
                        "error_line": getattr(err, "error_line", None),
                        "deck_line": getattr(err, "deck_line", None),
                        "log_tail": getattr(err, "log_tail", "")}
        result.wall_time_s = time.perf_counter() - t0
        result.finished_at = _now()
        _write_failed(directory, result)
        if err is caught:
            raise
        raise err from caught
    except BaseException:  # Ctrl-C, SystemExit: the case was interrupted
        result.status = "interrupted"
        result.wall_time_s = time.perf_counter() - t0
        result.finished_at = _now()
        atomic_write_json(directory / RESULT_FILE, result.to_dict())
        raise
    finally:
        bar.close()
    result.wall_time_s = ex.wall_time_s
    result.steps = ex.steps
    result.metrics = ex.metrics
    from .post.support import missing_warnings  # the post package is imported on first use

    result.warnings = [*support_warnings(sc, plan.dependencies), *ex.warnings,
                       *missing_warnings(ex.metrics)]
    result.info.update(ex.info)
    result.finished_at = _now()
    result.status = FINISHED
    try:
        atomic_write_json(directory / RESULT_FILE, result.to_dict())
    except OSError as err:  # disk full, file size limit: the case did not finish
        message = f"run failed: {RESULT_FILE} could not be written: {err.strerror or err}"
        result.status, result.metrics = "failed", {}
        result.error = {"type": "RunFailedError", "message": message, "error_line": None,
                        "deck_line": None, "log_tail": ""}
        _write_failed(directory, result)
        raise RunFailedError(message) from err
    return result


def _write_failed(directory: Path, result: Result) -> None:
    """Record a failed case; when even that cannot be written (disk full), the record stays
    ``running`` from a process that is gone, which a re-run also treats as unfinished."""
    try:
        atomic_write_json(directory / RESULT_FILE, result.to_dict())
    except OSError:
        pass


class _ProgressBar:
    """A tqdm bar fed with ``(step, total)`` from the engine."""

    def __init__(self, enabled: bool, label: str):
        self._bar = None
        if enabled:
            from tqdm import tqdm
            self._bar = tqdm(total=0, desc=label, unit="step", dynamic_ncols=True)

    def update(self, step: int, total: int) -> None:
        if self._bar is None:
            return
        if total and self._bar.total != total:
            self._bar.total = total
            # a run continued from a checkpoint starts at its step: rate and ETA count from it
            self._bar.initial = self._bar.n = min(step, total)
            self._bar.start_t = self._bar._time()
        self._bar.n = min(step, total) if total else step
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def reanalyse(case: str | os.PathLike[str], root: str | os.PathLike[str] | None = None) -> Result:
    """Recompute the metrics of a finished case from the files it left (no new simulation):
    for when the analysis improved after the run.  ``root`` locates the scenes it started from
    (default: two levels above the case, ``<root>/<scene>/<case-id>``)."""
    directory = Path(case)
    data = read_result(directory)
    if not data or data.get("status") != FINISHED:
        raise OrchestratorError(f"{directory} holds no finished case to re-analyse")
    # relative paths in scene.toml resolve from where the case's scene came from
    sc = load_scene(read_toml(directory / SCENE_FILE),
                    base_dir=data.get("info", {}).get("scene_dir"))
    plan = make_plan(sc, data["engine"])
    recorded = data.get("info", {}).get("inputs") or {}
    if root is None and all(Path(v).exists() for v in recorded.values()) and \
            set(recorded) == set(plan.dependencies):
        plan.inputs.update(recorded)
    else:
        _attach_finished_dependencies(plan, Path(root) if root is not None else directory.parent.parent)
    eng = get_engine(plan.engine, int(data.get("np", 1)))
    metrics, warnings = eng.reanalyse(plan, directory, data["case_id"])  # type: ignore[attr-defined]
    from .post.support import missing_warnings
    data["metrics"] = metrics
    data["warnings"] = list(dict.fromkeys([*data.get("warnings", []), *warnings,
                                           *missing_warnings(metrics)]))
    data.setdefault("info", {})["reanalysed_at"] = _now()
    atomic_write_json(directory / RESULT_FILE, data)
    return Result.from_dict(data)
