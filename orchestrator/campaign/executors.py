"""Executors: where a campaign's cases run.  Every case is one call of :func:`run_case`.

* :class:`LocalExecutor` - a ``concurrent.futures.ProcessPoolExecutor`` (spawned processes).
* :class:`DaskExecutor` - a Dask ``distributed`` cluster; each task calls ``api.run`` in the
  worker (the run root must be on a file system the workers share).

Both run the same function, :func:`run_case`, so every engine goes through ``api.run`` the same
way.  :func:`run_case` never raises: it returns the case's outcome as plain data.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import random
import signal
import socket
import time
from pathlib import Path
from typing import Any, Iterable, Protocol

from ..errors import CaseBusyError, OrchestratorError
from ..rundir import case_dir, read_result
from .errors import CampaignError

#: Seconds between attempts on a case that another process is running.
BUSY_POLL_S = 0.5


def available_cores() -> int:
    """``os.cpu_count()`` (1 if unknown)."""
    return os.cpu_count() or 1


def check_cores(workers: int, np: int, cores: int | None = None) -> None:
    """Refuse ``workers x np`` MPI ranks above the machine's cores.

    Raises
    ------
    CampaignError
        Naming ``workers``, ``np`` and the number of cores.
    """
    cores = available_cores() if cores is None else cores
    probs: list[tuple[str, object, str]] = []
    if workers < 1:
        probs.append(("workers", workers, "must be at least 1"))
    if np < 1:
        probs.append(("np", np, "must be at least 1"))
    if not probs and workers * np > cores:
        probs.append(("workers x np", f"{workers} x {np} = {workers * np}",
                      f"exceeds the {cores} cores of this machine (os.cpu_count()); use fewer "
                      "workers or ranks, or a cluster (--scheduler)"))
    if probs:
        raise CampaignError(probs, "run options")


def _log_tail(directory: Path, n: int = 25) -> str:
    for name in ("screen.txt", "log.lammps"):
        try:
            lines = (directory / name).read_text(errors="replace").splitlines()
        except OSError:
            continue
        if lines:
            return "\n".join(lines[-n:])
    return ""


def _error_of(err: BaseException, directory: Path) -> dict[str, Any]:
    recorded = (read_result(directory) or {}).get("error") or {}
    error = {"type": type(err).__name__, "message": str(err), "error_line": None, "log_tail": ""}
    error.update({k: v for k, v in recorded.items() if v not in (None, "")})
    if not error.get("log_tail"):
        error["log_tail"] = _log_tail(directory)
    return error


def run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Run one case through ``api.run`` (in whatever process calls this); never raises.

    Parameters
    ----------
    task
        ``scene`` (resolved scene data), ``scene_dir`` (where its relative paths resolve
        from; None: the current directory), ``out`` (run root), ``np``, ``engine``, ``timeout``,
        ``busy_timeout`` (s to wait while another process runs the same case; None: no limit),
        ``key``, ``case_id`` (expected), ``scene_name``.

    Returns
    -------
    dict
        ``key``, ``case_id``, ``result`` (``result.json`` data or None), ``reused``,
        ``error`` (None, or ``type``, ``message``, ``error_line``, ``log_tail``),
        ``case_time_s`` (the whole call, s), ``busy_wait_s`` and ``worker`` (``host:pid``).
    """
    from .. import api
    from ..scene.loader import load_scene

    if _STOPPING:  # this worker was stopped (SIGTERM): run nothing more
        raise SystemExit(128 + signal.SIGTERM)
    t0 = time.perf_counter()
    directory = case_dir(task["out"], task["scene_name"], task["case_id"])
    out: dict[str, Any] = {"key": task["key"], "case_id": task["case_id"], "result": None,
                           "reused": False, "error": None, "busy_wait_s": 0.0,
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    busy_since: float | None = None
    while True:
        try:
            scene = task["scene"] if task.get("scene_dir") is None else \
                load_scene(task["scene"], base_dir=task["scene_dir"])
            res = api.run(scene, task["out"], np=task.get("np", 1),
                          engine=task.get("engine"), timeout=task.get("timeout"))
        except CaseBusyError as err:
            now = time.perf_counter()
            busy_since = now if busy_since is None else busy_since
            limit = task.get("busy_timeout")
            if limit is not None and now - busy_since > limit:
                out["error"] = {"type": "CaseBusyError", "message": f"{err} (waited {limit:g} s)",
                                "error_line": None, "log_tail": ""}
                break
            time.sleep(BUSY_POLL_S * (0.5 + random.random()))
            continue
        except OrchestratorError as err:
            out["error"] = _error_of(err, directory)
            out["result"] = read_result(directory)
        except Exception as err:  # a bug or an OS error: recorded, the campaign goes on
            out["error"] = _error_of(err, directory)
            out["error"]["type"] = f"unexpected {type(err).__name__}"
            out["result"] = read_result(directory)
        else:
            out["result"] = res.to_dict()
            out["reused"] = res.reused
            out["case_id"] = res.case_id
        break
    if busy_since is not None:
        out["busy_wait_s"] = time.perf_counter() - busy_since
    out["case_time_s"] = time.perf_counter() - t0
    return out


def failed_outcome(task: dict[str, Any], err: BaseException) -> dict[str, Any]:
    """The outcome of a task whose worker died (or that could not be sent)."""
    directory = case_dir(task["out"], task["scene_name"], task["case_id"])
    return {"key": task["key"], "case_id": task["case_id"], "result": read_result(directory),
            "reused": False, "busy_wait_s": 0.0, "worker": None, "case_time_s": None,
            "error": {"type": type(err).__name__, "error_line": None,
                      "message": f"the worker running this case died or was lost: {err}",
                      "log_tail": _log_tail(directory)}}


class Executor(Protocol):
    """What the campaign runner needs from an executor."""

    description: str

    def submit(self, task: dict[str, Any]) -> Any:
        """Start :func:`run_case` on ``task``; return a future."""

    def wait_any(self, futures: Iterable[Any]) -> tuple[set[Any], set[Any]]:
        """Block until at least one future is done; ``(done, not_done)``."""

    def close(self, wait: bool = True) -> None:
        """Release the workers (``wait``: until the running cases ended)."""


#: Set in a worker once it was told to stop: the pool may already hold the worker's next case
#: in its call queue, which must not start.
_STOPPING = False


def _terminate(signum: int, _frame: object) -> None:
    global _STOPPING
    _STOPPING = True
    raise SystemExit(128 + signum)


def warm_worker(engines: tuple[tuple[str, int], ...]) -> None:
    """Pool initializer: SIGTERM ends a running case like Ctrl-C (``api.run`` stops the engine
    and marks the case ``interrupted``); import ``api`` and ask each engine its version (cached
    per process), so a fresh worker does that while the driver still expands the campaign.
    Never raises."""
    signal.signal(signal.SIGTERM, _terminate)
    try:
        from ..scene.support import brief_support_warnings

        brief_support_warnings()
        from .. import api  # noqa: F401
        from ..engines.base import get_engine

        for name, ranks in engines:
            get_engine(name, ranks).version()
    except Exception:  # a missing program is reported by the case that needs it
        pass


def _ready() -> int:
    return os.getpid()


class LocalExecutor:
    """A pool of ``workers`` spawned processes on this machine.

    Parameters
    ----------
    engines
        ``(engine, np)`` pairs each worker warms up when it starts (see :func:`warm_worker`).
    """

    def __init__(self, workers: int, engines: tuple[tuple[str, int], ...] = ()):
        self.workers = workers
        self.engines = engines
        self.description = f"local pool, {workers} worker process{'es' if workers > 1 else ''}"
        self._pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, initializer=warm_worker,
                                      initargs=(self.engines,),
                                      mp_context=multiprocessing.get_context("spawn"))

    def start(self) -> None:
        """Start every worker now (the pool starts one process per submitted task)."""
        for _ in range(self.workers):
            self._pool.submit(_ready)

    def submit(self, task: dict[str, Any]) -> cf.Future:
        """Submit; a pool broken by a dead worker is replaced first."""
        try:
            return self._pool.submit(run_case, task)
        except cf.process.BrokenProcessPool:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(run_case, task)

    def wait_any(self, futures: Iterable[cf.Future]) -> tuple[set[Any], set[Any]]:
        done, pending = cf.wait(list(futures), return_when=cf.FIRST_COMPLETED)
        return set(done), set(pending)

    def close(self, wait: bool = True) -> None:
        self._pool.shutdown(wait=wait, cancel_futures=True)

    def interrupt(self) -> None:
        """Stop the running cases: SIGTERM to every worker (each marks its case
        ``interrupted`` and stops its engine), then release the pool."""
        for proc in list(getattr(self._pool, "_processes", {}).values()):
            if proc.is_alive():
                proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Cases as tasks on a Dask ``distributed`` cluster.

    Parameters
    ----------
    scheduler
        The scheduler's address (``tcp://host:8786``), a ``distributed.Client``, or a cluster
        object (``LocalCluster``, ``SLURMCluster``, ...).  A client made here is closed by
        :meth:`close`; one given is left open.
    """

    def __init__(self, scheduler: Any):
        from distributed import Client

        if isinstance(scheduler, Client):
            self.client, self._own = scheduler, False
        else:
            try:
                self.client, self._own = Client(scheduler, timeout="30s"), True
            except (OSError, TimeoutError) as err:
                raise CampaignError([("scheduler", str(scheduler),
                                      f"cannot connect to the Dask scheduler: {err}")],
                                    "run options") from err
        self.description = f"dask scheduler {self.client.scheduler.address}"

    def submit(self, task: dict[str, Any]) -> Any:
        return self.client.submit(run_case, task, pure=False,
                                  key=f"case-{task['case_id']}-{os.urandom(4).hex()}")

    def wait_any(self, futures: Iterable[Any]) -> tuple[set[Any], set[Any]]:
        from distributed import wait

        done, pending = wait(list(futures), return_when="FIRST_COMPLETED")
        return set(done), set(pending)

    def close(self, wait: bool = True) -> None:
        if self._own:
            self.client.close()


def make_executor(workers: int, np: int, scheduler: Any = None,
                  engines: tuple[tuple[str, int], ...] = ()) -> Executor:
    """A :class:`DaskExecutor` when ``scheduler`` is given, else a checked and started
    :class:`LocalExecutor` whose workers warm up ``engines``."""
    if scheduler is not None:
        return DaskExecutor(scheduler)
    check_cores(workers, np)
    pool = LocalExecutor(workers, engines)
    pool.start()
    return pool
