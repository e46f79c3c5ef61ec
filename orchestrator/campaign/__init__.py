"""Campaigns: parameter studies over scene fields, run locally or on a Dask cluster.

    from orchestrator.campaign import load_campaign, run_campaign, campaign_status

    camp = load_campaign("pair-restitution-sweep")   # bundled name, TOML path or dict
    cases = camp.expand()                             # validated cases with their case ids
    table = run_campaign(camp, out="runs", workers=2) # pandas DataFrame, one row per case
    print(campaign_status(camp, out="runs").format())

See ``orchestrator/campaign/README.md`` for the TOML format, the table and the folder layout.
"""
from .errors import CampaignBusyError, CampaignError
from .expand import Case
from .report import campaign_report, register_figure
from .runner import run_campaign
from .spec import Campaign, Step, campaign_preset_names, load_campaign
from .status import CampaignStatus, campaign_status
from .table import read_table

__all__ = ["Campaign", "CampaignBusyError", "CampaignError", "CampaignStatus", "Case", "Step",
           "campaign_preset_names", "campaign_report", "campaign_status", "load_campaign",
           "read_table", "register_figure", "run_campaign"]
