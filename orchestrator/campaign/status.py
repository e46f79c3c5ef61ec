"""Campaign status: done / running / failed / pending, read live from the cases' ``result.json``.

The state of a case is what its case directory says, not what the table said when it was last
written: ``finished`` is done; ``running`` is running while the process that owns it (``info.pid``
in ``result.json``) is alive on this machine, and pending (interrupted) once it is gone;
``failed`` is failed; ``interrupted`` and no directory at all are pending.  Cases that could not
be resolved (their earlier case failed) are ``skipped``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..rundir import DEFAULT_ROOT, FINISHED, case_dir, read_result
from .expand import Case, expand_campaign
from .folder import campaign_folder, is_campaign_folder, read_cases, read_spec, run_root_of
from .spec import Campaign, load_campaign

STATES = ("done", "running", "failed", "pending", "skipped")


@dataclass
class CaseState:
    """The state of one case (``state`` is one of :data:`STATES`)."""

    key: str
    step: str
    case_id: str | None
    scene: str | None
    state: str
    detail: str = ""
    error: str | None = None
    log_tail: str = ""
    run_dir: str | None = None


@dataclass
class CampaignStatus:
    """Where a campaign stands."""

    name: str
    folder: Path
    root: Path
    cases: list[CaseState] = field(default_factory=list)

    @property
    def counts(self) -> dict[str, int]:
        """Cases per state (every state of :data:`STATES`, zeros included but ``skipped``)."""
        out = {s: 0 for s in STATES if s != "skipped"}
        for c in self.cases:
            out[c.state] = out.get(c.state, 0) + 1
        return out

    @property
    def failed(self) -> list[CaseState]:
        """The failed and skipped cases."""
        return [c for c in self.cases if c.state in ("failed", "skipped")]

    @property
    def complete(self) -> bool:
        """Whether every case is done."""
        return all(c.state == "done" for c in self.cases)

    def format(self, tail_lines: int = 8) -> str:
        """A human summary: counts, then each failed case with its error and log tail."""
        counts = ", ".join(f"{n} {s}" for s, n in self.counts.items())
        lines = [f"campaign {self.name} ({self.folder})", f"  {len(self.cases)} cases: {counts}"]
        interrupted = [c for c in self.cases if c.detail.startswith("interrupted")]
        if interrupted:
            lines.append(f"  {len(interrupted)} pending case(s) were interrupted and will re-run")
        for c in self.failed:
            lines.append(f"  {c.state} {c.key} [{c.case_id or '-'}] {c.scene or ''}: {c.error}")
            for t in (c.log_tail or "").splitlines()[-tail_lines:]:
                lines.append(f"      | {t}")
        return "\n".join(lines)


def _pid_alive(pid: Any) -> bool:
    """Whether process ``pid`` exists on this machine and is not a zombie."""
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    try:  # Linux: a killed process stays a zombie until its (new) parent reaps it
        stat = Path(f"/proc/{pid}/stat").read_text()
        return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):
        return True


def case_state(directory: Path) -> tuple[str, str, str | None, str]:
    """``(state, detail, error, log tail)`` of a case directory."""
    res = read_result(directory)
    if res is None:
        return "pending", "not started", None, ""
    status = res.get("status")
    if status == FINISHED:
        return "done", "", None, ""
    if status == "running":
        pid = (res.get("info") or {}).get("pid")
        if _pid_alive(pid):
            return "running", f"pid {pid}", None, ""
        return "pending", f"interrupted (its process {pid} is gone)", None, ""
    if status == "failed":
        err = res.get("error") or {}
        return "failed", "", f"{err.get('type')}: {err.get('message')}", err.get("log_tail") or ""
    return "pending", f"{status}", None, ""


def _from_case(case: Case, root: Path, recorded: dict[str, Any] | None) -> CaseState:
    if recorded and recorded.get("state") in ("failed", "skipped") and not recorded.get("case_id"):
        err = recorded.get("error") or {}
        return CaseState(case.key, case.step, None, None, recorded["state"],
                         error=f"{err.get('type')}: {err.get('message')}")
    if not case.resolved:
        waits = ", ".join(case.upstream.values())
        return CaseState(case.key, case.step, None, None, "pending", detail=f"waits for {waits}")
    assert case.scene_name is not None and case.case_id is not None
    directory = case_dir(root, case.scene_name, case.case_id)
    state, detail, error, tail = case_state(directory)
    return CaseState(case.key, case.step, case.case_id, case.scene_name, state, detail, error,
                     tail, str(directory))


def campaign_status(source: "str | Path | dict[str, Any] | Campaign",
                    out: str | os.PathLike[str] | None = None) -> CampaignStatus:
    """The status of a campaign.

    Parameters
    ----------
    source
        A campaign folder (``<root>/campaigns/<name>``), or a campaign file, bundled name,
        dict or :class:`Campaign` (its folder is then looked up under ``out``).
    out
        Run root for a campaign given by definition (default ``runs``).
    """
    if isinstance(source, (str, Path)) and Path(source).is_dir() and is_campaign_folder(source):
        folder = Path(source).resolve()
        root = run_root_of(folder)
        camp = load_campaign(read_spec(folder))
    else:
        camp = load_campaign(source)
        root = Path(out if out is not None else DEFAULT_ROOT).resolve()
        folder = campaign_folder(root, camp.name)
    recorded = {c["key"]: c for c in (read_cases(folder) or {}).get("cases", [])}
    cases = []
    for case in expand_campaign(camp, root):
        rec = recorded.get(case.key)
        if rec and rec.get("alias_of"):
            continue
        cases.append(_from_case(case, root, rec))
    return CampaignStatus(camp.name, folder, root, cases)
