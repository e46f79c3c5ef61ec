"""Running a campaign: cases to an executor in dependency order, the table after every case.

The runner keeps the campaign's bookkeeping in the driving process only: which cases are
ready (their earlier cases finished), which case id is already submitted (a duplicate waits
for it instead of running twice), and what each case returned.  The cases themselves run in
the executor's processes through ``api.run``, which reuses a case that finished before (in
this campaign, an earlier run of it, or another campaign under the same root) and re-runs one
that failed or was interrupted.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from ..errors import SceneError
from .executors import Executor, check_cores, failed_outcome, make_executor
from ..plan import route_engine
from ..scene.validate import validate_scene
from .expand import Case, expand_nodes, paths_dir, resolve_case, scene_with
from .folder import (SPEC_FILE, CampaignLock, campaign_folder, close_log, open_log,
                     write_cases)
from .placeholders import PlaceholderError
from .spec import Campaign, load_campaign
from .table import build_table, case_row, write_table
from ..rundir import DEFAULT_ROOT, FINISHED, atomic_write_json
from ..rundir import utc_now as _now


def _ok(outcome: dict[str, Any]) -> bool:
    return outcome.get("error") is None and (outcome.get("result") or {}).get("status") == FINISHED


class _Progress:
    """The campaign's tqdm bar: cases done / total, failures and reuses in the postfix."""

    def __init__(self, enabled: bool, total: int, label: str):
        self.failed = self.reused = 0
        self._bar = None
        if enabled:
            from tqdm import tqdm
            self._bar = tqdm(total=total, desc=label, unit="case", dynamic_ncols=True)
            self._bar.set_postfix(failed=0, reused=0)

    def done(self, ok: bool, reused: bool) -> None:
        self.failed += not ok
        self.reused += bool(reused)
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(failed=self.failed, reused=self.reused)

    def shrink(self) -> None:
        """One expected case turned out to be a duplicate."""
        if self._bar is not None:
            self._bar.total -= 1
            self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class CampaignRun:
    """The state of one run of a campaign (use :func:`run_campaign`)."""

    def __init__(self, campaign: Campaign, nodes: list[Case], root: Path, folder: Path, np: int,
                 busy_timeout: float | None, progress: bool,
                 on_case: Callable[[Case, dict[str, Any]], None] | None = None):
        self.campaign = campaign
        self.order = [c.key for c in nodes]
        self.nodes = {c.key: c for c in nodes}
        self.root, self.folder, self.np, self.busy_timeout = root, folder, np, busy_timeout
        self.primary: dict[str, str] = {}          # case id -> key of the node that runs it
        self.alias: dict[str, str] = {}            # key -> key of the node it duplicates
        self.outcomes: dict[str, dict[str, Any]] = {}   # case id -> outcome of run_case
        self.results: dict[str, dict[str, Any]] = {}    # key -> result.json data (finished)
        self.node_errors: dict[str, tuple[str, dict[str, Any]]] = {}  # key -> (status, error)
        self.waiting: dict[str, list[str]] = {}    # case id -> alias keys waiting for it
        self.in_flight: dict[Any, tuple[str, dict[str, Any]]] = {}
        self.dependents: dict[str, list[str]] = {}
        for c in nodes:
            for up in c.upstream.values():
                self.dependents.setdefault(up, []).append(c.key)
        self.ready = [c.key for c in nodes if not c.upstream]
        self.log = open_log(folder, campaign.name)
        self.bar = _Progress(progress, len(nodes), campaign.name)  # duplicates shrink it
        #: Called with (case, outcome) as each case ends (the demo prints a line per case).
        self.on_case = on_case
        self.table_seconds = 0.0
        #: case id -> result.json data of the cases that had finished under the root before
        #: this run (shown as finished before the run reaches them: the table is whole from
        #: its first write when a campaign gains cases and is run again)
        self.finished_before = _finished_on_disk(nodes, root)

    # -- scheduling -------------------------------------------------------------------------

    def loop(self, executor: Executor) -> None:
        """Submit ready cases and collect finished ones until nothing is left."""
        while True:
            if self.ready:
                while self.ready:
                    self._start(self.ready.pop(0), executor)
                self._write_cases()
            if not self.in_flight:
                return
            done, _ = executor.wait_any(self.in_flight)
            for future in done:
                self._collect(future)

    def _start(self, key: str, executor: Executor) -> None:
        case = self.nodes[key]
        if not case.resolved:
            try:
                resolve_case(self.campaign, case, self.results, self.np)
            except (SceneError, PlaceholderError) as err:
                self._node_failed(key, "failed", {"type": type(err).__name__, "message": str(err),
                                                  "error_line": None, "log_tail": ""})
                return
        cid = case.case_id
        assert cid is not None and case.scene_name is not None
        if cid in self.primary:
            self.alias[key] = self.primary[cid]
            self.bar.shrink()
            if cid in self.outcomes:
                self._node_done(key, self.outcomes[cid])
            else:
                self.waiting.setdefault(cid, []).append(key)
            return
        self.primary[cid] = key
        task = {"key": key, "case_id": cid, "scene_name": case.scene_name, "scene": case.scene,
                "scene_dir": case.scene_dir, "out": str(self.root), "np": self.np, "engine": case.engine,
                "timeout": case.timeout, "busy_timeout": self.busy_timeout}
        self.in_flight[executor.submit(task)] = (cid, task)

    def _collect(self, future: Any) -> None:
        cid, task = self.in_flight.pop(future)
        try:
            outcome = future.result()
        except BaseException as err:  # the worker died (or the cluster lost it)
            outcome = failed_outcome(task, err)
        if outcome.get("case_id") != cid:
            self.log.warning("case %s: api.run computed case id %s, the campaign %s",
                             task["key"], outcome.get("case_id"), cid)
            outcome["case_id"] = cid
        self.outcomes[cid] = outcome
        ok = _ok(outcome)
        self._log_case(task["key"], cid, outcome, ok)
        self.bar.done(ok, outcome.get("reused", False))
        if self.on_case is not None:
            self.on_case(self.nodes[task["key"]], outcome)
        for key in [self.primary[cid]] + self.waiting.pop(cid, []):
            self._node_done(key, outcome)
        self.write()

    def _node_done(self, key: str, outcome: dict[str, Any]) -> None:
        if not _ok(outcome):
            self._skip_dependents(key, f"earlier case {key} ({outcome.get('case_id')}) failed")
            return
        self.results[key] = outcome["result"]
        for dep in self.dependents.get(key, []):
            if dep not in self.node_errors and \
                    all(up in self.results for up in self.nodes[dep].upstream.values()):
                self.ready.append(dep)

    def _node_failed(self, key: str, status: str, error: dict[str, Any]) -> None:
        self.node_errors[key] = (status, error)
        self.bar.done(False, False)
        self.log.error("%s %s: %s", status.upper(), key, error["message"])
        self._skip_dependents(key, f"earlier case {key} {status}")
        self.write()

    def _skip_dependents(self, key: str, why: str) -> None:
        for dep in self.dependents.get(key, []):
            if dep not in self.node_errors:
                self._node_failed(dep, "skipped", {"type": "Skipped", "message": why,
                                                   "error_line": None, "log_tail": ""})

    def _log_case(self, key: str, cid: str, outcome: dict[str, Any], ok: bool) -> None:
        res = outcome.get("result") or {}
        if ok:
            how = "reused (finished before)" if outcome.get("reused") else \
                f"finished, engine {res.get('wall_time_s', 0) or 0:.2f} s, " \
                f"case {outcome.get('case_time_s') or 0:.2f} s"
            self.log.info("%s %s %s on %s", key, cid, how, outcome.get("worker"))
        else:
            err = outcome.get("error") or {"type": "?", "message": f"status {res.get('status')}"}
            self.log.error("FAILED %s %s: %s: %s", key, cid, err.get("type"), err.get("message"))

    # -- output ------------------------------------------------------------------------------

    def rows(self) -> list[dict[str, Any]]:
        """One row per distinct case (and per case that could not be resolved), in order."""
        out = []
        name = self.campaign.name
        for key in self.order:
            if key in self.alias:
                continue
            case = self.nodes[key]
            ups = {step: self.nodes[k].case_id for step, k in case.upstream.items()}
            if key in self.node_errors:
                status, error = self.node_errors[key]
                out.append(case_row(name, case, None, ups, status=status, error=error))
            elif case.case_id in self.outcomes:
                out.append(case_row(name, case, self.outcomes[case.case_id], ups))
            elif case.case_id in self.finished_before:
                earlier = {"result": self.finished_before[case.case_id], "reused": True}
                out.append(case_row(name, case, earlier, ups))
            else:
                status = "submitted" if case.case_id in self.primary else "pending"
                out.append(case_row(name, case, None, ups, status=status))
        return out

    def table(self) -> pd.DataFrame:
        """The results table now."""
        return build_table(self.rows())

    def write(self) -> None:
        """Rewrite ``cases.json``, ``results.csv`` and ``results.h5`` (each atomically)."""
        t0 = time.perf_counter()
        self._write_cases()
        write_table(self.table(), self.folder, self.campaign.name)
        self.table_seconds += time.perf_counter() - t0

    def _write_cases(self) -> None:
        cases = []
        for key in self.order:
            d = self.nodes[key].to_dict()
            d["alias_of"] = self.alias.get(key)
            if key in self.node_errors:
                d["state"], d["error"] = self.node_errors[key]
            cases.append(d)
        write_cases(self.folder, {"campaign": self.campaign.name, "root": str(self.root),
                                  "written_at": _now(), "cases": cases})

    def counts(self) -> dict[str, int]:
        """Rows per status."""
        out: dict[str, int] = {}
        for r in self.rows():
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def close(self) -> None:
        self.bar.close()
        close_log(self.log)


def _finished_on_disk(nodes: list[Case], root: Path) -> dict[str, dict[str, Any]]:
    """``result.json`` of every case whose id is known before it runs (no placeholder) and
    that finished under ``root`` before (read once: a run reuses such a case when reached)."""
    out = {}
    for c in nodes:
        data = None if c.case_id in out else c.finished_result(root)
        if data is not None:
            out[str(c.case_id)] = data
    return out


def refresh_table(campaign: "str | Path | dict[str, Any] | Campaign",
                  out: str | os.PathLike[str] | None = None) -> pd.DataFrame | None:
    """Rewrite a campaign's table from its run root, running nothing: a row per case, the
    cases that finished under the root (this campaign's runs, another campaign's, single
    runs) with their results and the others ``pending`` (dependent cases are resolved from
    finished earlier cases as :func:`~.expand.expand_campaign` does).  For a campaign whose
    definition gained cases since it last ran, or whose cases another campaign ran.

    Returns
    -------
    pandas.DataFrame or None
        The table written to the campaign folder; None when another process is running the
        campaign (its run keeps the table up to date).
    """
    from .errors import CampaignBusyError
    from .expand import expand_campaign

    camp = load_campaign(campaign)
    root = Path(out if out is not None else DEFAULT_ROOT).resolve()
    folder = campaign_folder(root, camp.name)
    nodes = expand_campaign(camp, root)
    try:
        with CampaignLock(folder):
            atomic_write_json(folder / SPEC_FILE, camp.to_dict())
            state = CampaignRun(camp, nodes, root, folder, 1, None, False)
            try:
                state.log.info("table rewritten from the run root %s (nothing run): %s", root,
                               state.counts())
                state.write()
                return state.table()
            finally:
                state.close()
    except CampaignBusyError:
        return None


def run_campaign(campaign: "str | Path | dict[str, Any] | Campaign",
                 out: str | os.PathLike[str] | None = None, *, workers: int = 1, np: int = 1,
                 scheduler: Any = None, progress: bool = True,
                 busy_timeout: float | None = None,
                 on_case: Callable[[Case, dict[str, Any]], None] | None = None) -> pd.DataFrame:
    """Run every case of a campaign; return the results table.

    Parameters
    ----------
    campaign
        A campaign file, bundled campaign name, dict or :class:`Campaign`.
    out
        Run root (default ``runs``): cases go to ``<out>/<scene>/<case-id>/``, the campaign
        folder is ``<out>/campaigns/<name>/``.
    workers
        Parallel cases on the local pool (ignored with ``scheduler``).
    np
        MPI ranks per case.  ``workers * np`` must not exceed ``os.cpu_count()`` locally.
    scheduler
        A Dask scheduler address, ``distributed.Client`` or cluster: run the cases there.
    progress
        Show a tqdm bar on stderr.
    busy_timeout
        Seconds a case waits while another process runs the same case (None: as long as it
        takes; the other process then finished it and it is reused).
    on_case
        Called in this process as each case ends, with the :class:`Case` and its outcome
        (``outcome["result"]`` is the case's ``result.json`` data).

    Returns
    -------
    pandas.DataFrame
        The table also written to the campaign folder (:mod:`.table`).  Failed cases are rows
        with ``status = failed`` and their error; they do not stop the others.

    Raises
    ------
    CampaignError
        Before anything runs: a bad definition, an invalid case, ``workers * np`` too large.
    CampaignBusyError
        Another process is running this campaign under the same root.
    """
    camp = load_campaign(campaign)
    if scheduler is None:
        check_cores(workers, np)
    # local workers start (and warm up) while the cases are expanded and checked here
    executor = make_executor(workers, np, scheduler, _engines(camp, np))
    try:
        nodes = expand_nodes(camp, np)
    except BaseException:
        executor.close(wait=False)  # nothing ran: do not wait for the workers to warm up
        raise
    try:
        root = Path(out if out is not None else DEFAULT_ROOT).resolve()
        folder = campaign_folder(root, camp.name)
        with CampaignLock(folder):
            return _run(camp, nodes, root, folder, executor, np, busy_timeout, progress, on_case)
    except BaseException:
        if hasattr(executor, "interrupt"):  # Ctrl-C / SIGTERM: stop the workers' cases too
            executor.interrupt()
        raise
    finally:
        executor.close()


def _engines(camp: Campaign, np: int) -> tuple[tuple[str, int], ...]:
    """The engines the base scenes route to (for warming the workers; best effort)."""
    names = set()
    for step in camp.steps:
        try:
            names.add(route_engine(validate_scene(scene_with(step, {}), None,
                                                  paths_dir(step, {})), step.engine))
        except Exception:
            continue
    return tuple((n, np) for n in sorted(names))


def _run(camp: Campaign, nodes: list[Case], root: Path, folder: Path, executor: Executor,
         np: int, busy_timeout: float | None, progress: bool,
         on_case: Callable[[Case, dict[str, Any]], None] | None = None) -> pd.DataFrame:
    atomic_write_json(folder / SPEC_FILE, camp.to_dict())
    state = CampaignRun(camp, nodes, root, folder, np, busy_timeout, progress, on_case)
    t0 = time.perf_counter()
    try:
        state.log.info("start: %d cases in %d step(s) on %s, root %s, pid %d", len(nodes),
                       len(camp.steps), executor.description, root, os.getpid())
        state.write()
        state.loop(executor)
    except BaseException as err:
        state.log.error("stopped: %s %s", type(err).__name__, err)
        raise
    finally:
        state.write()
        state.log.info("end after %.1f s: %s (table writes %.2f s)", time.perf_counter() - t0,
                       state.counts(), state.table_seconds)
        state.close()
    return state.table()
