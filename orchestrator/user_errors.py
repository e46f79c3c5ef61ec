"""Turning failures a user can cause into the product's errors (never a Python traceback).

* :func:`planning_errors`: arithmetic or value errors while a valid scene is planned or
  rendered (a combination of values no single field bound excludes) become a
  :class:`~orchestrator.errors.SceneError`, before any run directory exists.
* :func:`make_dir`: a folder that cannot be created (``--out`` under a file, no permission,
  disk full) becomes an :class:`OutputDirError` naming the option.
* :func:`run_failed`: anything an engine's run or its analysis raises that is not already an
  engine error (a dump that was never written, a truncated file) becomes a
  :class:`~orchestrator.errors.RunFailedError` that says "run failed" with the engine log's
  ``ERROR`` line, if it has one.
"""
from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator
from pathlib import Path

from .errors import (OrchestratorError, OutputUnreadableError, ProblemsError, RunFailedError,
                     SceneError)

_ERROR_LINE = re.compile(r"^(ERROR.*)$", re.MULTILINE)
#: Files an engine's ERROR line is looked for in, in this order.
LOG_FILES = ("screen.txt", "log.lammps", "stderr.txt")


class OutputDirError(ProblemsError):
    """An output folder cannot be created or written."""

    what = "output folder"


@contextlib.contextmanager
def planning_errors(scene_name: str) -> Iterator[None]:
    """Re-raise arithmetic and value errors of planning or rendering as a scene error."""
    try:
        yield
    except OrchestratorError:
        raise
    except (ArithmeticError, ValueError, TypeError, IndexError, MemoryError) as err:
        raise SceneError([("<scene>", scene_name,
                           f"cannot be planned or rendered ({type(err).__name__}: {err}): its "
                           "values together are outside what this scene kind can simulate")]
                         ) from err


def make_dir(path: Path, option: str) -> Path:
    """``mkdir -p path``; an :class:`OutputDirError` naming ``option`` if that fails."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputDirError([(option, str(path), f"cannot be created: {err.strerror or err}")]
                             ) from err
    return path


def log_error_line(directory: Path) -> str | None:
    """The first ``ERROR`` line of the engine's screen, log or stderr in ``directory``."""
    for name in LOG_FILES:
        try:
            m = _ERROR_LINE.search((directory / name).read_text(errors="replace"))
        except OSError:
            continue
        if m:
            return m.group(1).strip()
    return None


def run_failed(err: Exception, directory: Path) -> Exception:
    """The error to record and raise for ``err`` from an engine run in ``directory``: engine
    and scene errors unchanged, anything else as a :class:`RunFailedError`."""
    if isinstance(err, (RunFailedError, OutputUnreadableError)) \
            and not str(err).startswith("run failed"):
        line = log_error_line(directory) if isinstance(err, OutputUnreadableError) else None
        # the same error, said plainly, with the engine's own ERROR line when it left one
        err.args = (f"run failed: {err}" + (f"; the log says: {line}" if line else ""),
                    *err.args[1:])
    if isinstance(err, OrchestratorError):
        return err
    line = log_error_line(directory)
    why = f"{type(err).__name__}: {err}"
    message = (f"run failed: {line} ({why})" if line else
               f"run failed: {why} (the engine reported no ERROR; see {directory})")
    failed = RunFailedError(message, error_line=line)
    failed.__cause__ = err
    return failed
