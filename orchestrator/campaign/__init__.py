"""Campaigns: parameter studies over scene fields, run locally or on a Dask cluster.

    from orchestrator.campaign import load_campaign, run_campaign, campaign_status

    camp = load_campaign("pair-restitution-sweep")   # bundled name, TOML path or dict
    cases = camp.expand()                             # validated cases with their case ids
    table = run_campaign(camp, out="runs", workers=2) # pandas DataFrame, one row per case
    print(campaign_status(camp, out="runs").format())

See ``orchestrator/campaign/README.md`` for the TOML format, the table and the folder layout.
Names are imported on first use, so that a worker process unpickling
:func:`.executors.run_case` does not pay for pandas and matplotlib helpers it never uses.
"""
from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "CampaignBusyError": "errors", "CampaignError": "errors", "Case": "expand",
    "campaign_report": "report", "register_figure": "figures", "run_campaign": "runner",
    "refresh_table": "runner",
    "Campaign": "spec", "Step": "spec", "campaign_preset_names": "spec", "load_campaign": "spec",
    "CampaignStatus": "status", "campaign_status": "status", "read_table": "table",
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'orchestrator.campaign' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
