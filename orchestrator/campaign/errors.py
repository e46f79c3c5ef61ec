"""Errors of campaigns: a bad campaign definition, a campaign that is already running."""
from __future__ import annotations

from ..errors import OrchestratorError


class CampaignError(OrchestratorError, ValueError):
    """A campaign definition (or a request to run one) is invalid.  Raised before anything runs.

    Parameters
    ----------
    problems
        One ``(field, value, reason)`` triple per problem; ``field`` is the dotted path in the
        campaign (``steps.bed.grid."contact.friction"``) or the run option (``workers``).
    source
        Where the campaign came from (file path, preset name or ``<dict>``).
    """

    def __init__(self, problems: list[tuple[str, object, str]], source: str | None = None):
        self.problems = list(problems)
        self.source = source
        head = f"invalid campaign{f' {source!s}' if source else ''}"
        lines = [f"  {field} = {value!r}: {reason}" for field, value, reason in self.problems]
        super().__init__(head + ":\n" + "\n".join(lines))

    @property
    def fields(self) -> list[str]:
        """Dotted paths of the offending fields."""
        return [field for field, _, _ in self.problems]


class CampaignBusyError(OrchestratorError):
    """The same campaign is already being run by another live process (its folder is locked)."""
