"""The campaign folder ``<root>/campaigns/<name>/``: definition, case list, table, lock, log.

``campaign.json``  the campaign as loaded, base scenes inline (``status``/``report`` read it)
``cases.json``     the expanded cases (key, step, params, upstream, case id, scene, ...) and
                   the campaign-level failures (cases that could not be resolved)
``results.csv``, ``results.h5``   the results table (:mod:`.table`)
``campaign.log``   one line per event (start, case done / failed / reused, end)
``.lock``          held (``flock``) by the process running the campaign; holds its pid
``report.md``, ``figures/``      written by ``campaign report``

The case directories themselves stay where ``api.run`` puts them, ``<root>/<scene>/<case-id>/``,
so campaigns under one root share (and reuse) cases.
"""
from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

from ..rundir import FolderLock, atomic_write_json
from .errors import CampaignBusyError

CAMPAIGNS = "campaigns"
SPEC_FILE = "campaign.json"
CASES_FILE = "cases.json"
LOG_FILE = "campaign.log"


def campaign_folder(root: str | os.PathLike[str], name: str) -> Path:
    """``<root>/campaigns/<name>``."""
    return Path(root) / CAMPAIGNS / name


def is_campaign_folder(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a campaign folder (it holds ``campaign.json``)."""
    return (Path(path) / SPEC_FILE).is_file()


def run_root_of(folder: Path) -> Path:
    """The run root a campaign folder belongs to (``<root>/campaigns/<name>`` -> ``<root>``)."""
    return folder.resolve().parent.parent


class CampaignLock(FolderLock):
    """Exclusive, non-blocking lock of a campaign folder while one process runs it."""

    def busy(self, holder: str) -> Exception:
        return CampaignBusyError(f"campaign {self.folder} is being run by another process "
                                 f"(pid {holder or '?'})")


def write_cases(folder: Path, data: dict[str, Any]) -> None:
    """Atomically write ``cases.json``."""
    atomic_write_json(folder / CASES_FILE, data)


def read_cases(folder: Path) -> dict[str, Any] | None:
    """``cases.json`` of a campaign folder, or None."""
    try:
        return json.loads((folder / CASES_FILE).read_text())
    except (OSError, ValueError):
        return None


def read_spec(folder: Path) -> dict[str, Any]:
    """``campaign.json`` of a campaign folder."""
    return json.loads((folder / SPEC_FILE).read_text())


def open_log(folder: Path, name: str) -> logging.Logger:
    """A logger writing to ``campaign.log`` (appending); close it with :func:`close_log`."""
    logger = logging.getLogger(f"orchestrator.campaign.{name}.{os.getpid()}")
    logger.setLevel(logging.INFO)
    logger.propagate = False
    handler = logging.FileHandler(folder / LOG_FILE)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)-7s %(message)s"))
    logger.addHandler(handler)
    return logger


def close_log(logger: logging.Logger) -> None:
    """Flush and detach the log file."""
    for h in list(logger.handlers):
        h.close()
        logger.removeHandler(h)
