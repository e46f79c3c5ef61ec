"""Run directories: ``<root>/<scene>/<case-id>/``, case ids, atomic writes, ``result.json``.

A case directory holds the resolved scene (``scene.toml``), the engine input, logs, dumps and
``result.json``.  ``result.json`` is written atomically; its ``status`` is ``running`` while a
process owns the case (held by an exclusive lock on ``.lock``), and only the very last write
of a successful run sets ``finished``.  A failed or interrupted case says so and is re-run
cleanly next time; a finished case is not re-run unless forced.
"""
from __future__ import annotations

import datetime as _dt
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from .errors import CaseBusyError, OrchestratorError

#: Root of the run directories when none is given (relative to the working directory).
DEFAULT_ROOT = Path("runs")
#: Bump when the meaning of a resolved scene changes, so old case ids are not reused.
CASE_SCHEMA = 1
RESULT_FILE = "result.json"
SCENE_FILE = "scene.toml"
LOCK_FILE = ".lock"
FINISHED = "finished"


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second (``2026-01-31T12:00:00+00:00``): the time
    stamps of ``result.json``, campaign logs, tables and reports."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def case_id(scene_data: dict[str, Any], engine: str) -> str:
    """12 hex digits of the SHA-256 of the canonical JSON of the resolved scene and its engine."""
    blob = json.dumps({"schema": CASE_SCHEMA, "engine": engine, "scene": scene_data},
                      sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def case_dir(root: str | os.PathLike[str], scene_name: str, cid: str) -> Path:
    """The directory of one case."""
    return Path(root) / scene_name / cid


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so readers see either the old or the new file, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_json(path: Path, data: dict[str, Any]) -> None:
    """Atomically write JSON (indented, keys sorted)."""
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")


def _jsonable(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def read_result(directory: Path) -> dict[str, Any] | None:
    """The case's ``result.json``, or ``None`` if absent or unreadable."""
    try:
        return json.loads((directory / RESULT_FILE).read_text())
    except (OSError, ValueError):
        return None


def is_finished(directory: Path) -> bool:
    """Whether the case finished successfully."""
    res = read_result(directory)
    return bool(res) and res.get("status") == FINISHED


class FolderLock:
    """Exclusive, non-blocking lock on a folder for the life of a ``with`` block.

    An ``flock`` on ``<folder>/.lock``: the operating system releases it when the holding
    process ends in any way (``kill -9`` included), so a lock file left by a killed run is
    never stale. The holder writes its process id into the file, for the message another
    process gets from :meth:`busy`.
    """

    def __init__(self, folder: Path):
        self.folder = folder
        self._fh: Any = None

    def busy(self, holder: str) -> Exception:
        """The error for a folder another process holds (``holder``: its pid, or '')."""
        return OrchestratorError(f"{self.folder} is locked by another process{_pid(holder)}")

    def __enter__(self) -> "FolderLock":
        self.folder.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.folder / LOCK_FILE, "a+")
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as err:
            self._fh.seek(0)
            holder = self._fh.read().strip()
            self._fh.close()
            raise self.busy(holder) from err
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(str(os.getpid()))
        self._fh.flush()
        return self

    def __exit__(self, *exc: object) -> None:
        fcntl.flock(self._fh.fileno(), fcntl.LOCK_UN)
        self._fh.close()


class CaseLock(FolderLock):
    """The lock of a case directory while one process runs the case (:class:`FolderLock`)."""

    def busy(self, holder: str) -> Exception:
        return CaseBusyError(f"case {self.folder} is being run by another process{_pid(holder)}")


def _pid(holder: str) -> str:
    """`` (pid N)`` for a lock file's holder, empty when it wrote none."""
    return f" (pid {holder})" if holder.isdigit() else ""


def clear_case(directory: Path, keep: set[str] | frozenset[str] = frozenset()) -> None:
    """Remove everything in a case directory except its lock and the files named in ``keep``
    (for a clean re-run, or one that continues from a checkpoint the engine keeps)."""
    for child in directory.iterdir():
        if child.name == LOCK_FILE or child.name in keep:
            continue
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()
