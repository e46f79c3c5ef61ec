"""Errors of campaigns: a bad campaign definition, a campaign that is already running."""
from __future__ import annotations

from ..errors import OrchestratorError, ProblemsError


class CampaignError(ProblemsError):
    """A campaign definition (or a request to run one) is invalid.  Raised before anything runs.

    ``field`` is the dotted path in the campaign (``steps.bed.grid."contact.friction"``) or the
    run option (``workers``); ``source`` is the file path, preset name or ``<dict>``.
    """

    what = "campaign"


class CampaignBusyError(OrchestratorError):
    """The same campaign is already being run by another live process (its folder is locked)."""
