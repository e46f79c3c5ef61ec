"""The product's exception hierarchy.

Every error a user can meet derives from :class:`OrchestratorError`.  Scene problems are found
before anything runs (:class:`SceneError` and its children); engine problems are raised while or
after a program runs, always ``from`` the underlying cause.
"""
from __future__ import annotations


class OrchestratorError(Exception):
    """Base class of every error raised by the orchestrator."""


class ProblemsError(OrchestratorError, ValueError):
    """Invalid input, reported as one ``(field, value, reason)`` triple per problem.

    Parameters
    ----------
    problems
        One ``(field, value, reason)`` triple per problem; ``field`` is the dotted path.
    source
        Where the input came from (file path or preset name), for the message.
    """

    #: What was invalid, for the message ("scene", "campaign").
    what = "input"

    def __init__(self, problems: list[tuple[str, object, str]], source: str | None = None):
        self.problems = list(problems)
        self.source = source
        head = f"invalid {self.what}{f' {source!s}' if source else ''}"
        lines = [f"  {_printable(field)} = {value!r}: {reason}"
                 for field, value, reason in self.problems]
        super().__init__(head + ":\n" + "\n".join(lines))

    @property
    def fields(self) -> list[str]:
        """Dotted paths of the offending fields."""
        return [field for field, _, _ in self.problems]


def _printable(field: object) -> str:
    """A field path for a message, escaped when it holds line breaks or control characters
    (a hostile key must not forge lines of the message)."""
    text = str(field)
    return text if text.isprintable() else ascii(text)[1:-1]


class SceneError(ProblemsError):
    """A scene is invalid.  Raised before any run directory is created."""

    what = "scene"


class TimeStepError(SceneError):
    """The requested time step exceeds the stability bound and the scene does not allow it."""


class ImpossibleCombinationError(SceneError):
    """The scene asks for effects or settings that cannot be rendered together."""


class EngineError(OrchestratorError):
    """Base class for failures of an engine (a program or the kernel)."""


class ProgramNotFoundError(EngineError):
    """The engine's program (e.g. ``liggghts`` or ``mpirun``) is not installed."""


class InputRejectedError(EngineError):
    """The engine refused the input deck.

    Attributes
    ----------
    error_line
        The engine's ``ERROR:`` line.
    deck_line
        The deck line the engine was reading when it stopped (``None`` if unknown).
    deck_lineno
        1-based line number of ``deck_line`` in the rendered deck (``None`` if unknown).
    """

    def __init__(self, message: str, error_line: str, deck_line: str | None = None,
                 deck_lineno: int | None = None):
        super().__init__(message)
        self.error_line = error_line
        self.deck_line = deck_line
        self.deck_lineno = deck_lineno


class RunFailedError(EngineError):
    """The engine started but did not finish: crash, signal, timeout or an ``ERROR`` at run time."""

    def __init__(self, message: str, returncode: int | None = None, error_line: str | None = None,
                 log_tail: str = ""):
        super().__init__(message)
        self.returncode = returncode
        self.error_line = error_line
        self.log_tail = log_tail


class OutputUnreadableError(EngineError):
    """The engine finished but its output (dump, log, restart) could not be read."""


class CaseBusyError(OrchestratorError):
    """Another live process is running the same case in the same run directory."""
