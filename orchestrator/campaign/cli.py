"""``python -m orchestrator campaign ...``: thin; every verb calls the campaign API.

    campaign run FILE [--workers N] [--np N] [--scheduler ADDRESS] [--out DIR]
    campaign status FILE_OR_DIR [--out DIR] [--json]
    campaign report FILE_OR_DIR [--out DIR]
    campaign expand FILE                      # list the cases, run nothing
    campaign list                             # bundled campaigns

Exit codes of ``run``: 0 every case finished, 1 some case failed, 2 invalid campaign (nothing
ran), 5 the campaign is already running, 130 interrupted.
"""
from __future__ import annotations

import json
import sys
from dataclasses import asdict

import click

from ..errors import OrchestratorError
from .errors import CampaignBusyError, CampaignError

FILE_HELP = "a campaign TOML file or the name of a bundled campaign"


def _fail(err: Exception, code: int) -> None:
    click.secho(f"error: {err}", fg="red", err=True)
    sys.exit(code)


@click.group("campaign", context_settings={"help_option_names": ["-h", "--help"]})
def campaign() -> None:
    """Parameter studies: expand a campaign into cases, run them locally or on Dask, report."""


@campaign.command("run")
@click.argument("file")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="cases run in parallel on this machine")
@click.option("--np", "np_", type=click.IntRange(min=1), default=1, show_default=True,
              help="MPI ranks per case (workers x np <= cores)")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="run the cases on this Dask scheduler (tcp://host:8786) instead")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="run root (default: runs); the campaign folder is OUT/campaigns/NAME")
@click.option("--progress/--no-progress", default=None,
              help="progress bar on stderr (default: when stderr is a terminal)")
@click.option("--busy-timeout", type=float, default=None,
              help="s to wait for a case another process is running (default: no limit)")
def run_cmd(file: str, workers: int, np_: int, scheduler: str | None, out: str | None,
            progress: bool | None, busy_timeout: float | None) -> None:
    """Run every case of FILE (cases that finished before are reused)."""
    from .folder import campaign_folder
    from ..rundir import DEFAULT_ROOT
    from .runner import run_campaign
    from .spec import load_campaign

    try:
        camp = load_campaign(file)
        table = run_campaign(camp, out, workers=workers, np=np_, scheduler=scheduler,
                             progress=sys.stderr.isatty() if progress is None else progress,
                             busy_timeout=busy_timeout)
    except CampaignError as err:
        _fail(err, 2)
    except CampaignBusyError as err:
        _fail(err, 5)
    except KeyboardInterrupt:
        click.secho("interrupted; run the same command again to resume", fg="yellow", err=True)
        sys.exit(130)
    except OrchestratorError as err:
        _fail(err, 2)
    counts = table["status"].value_counts().to_dict()
    folder = campaign_folder(out if out is not None else DEFAULT_ROOT, camp.name)
    click.echo(f"campaign {camp.name}: {len(table)} cases, "
               + ", ".join(f"{n} {s}" for s, n in counts.items()) + f"; table in {folder}")
    for row in table[table["status"] != "finished"].itertuples(index=False):
        r = row._asdict()
        click.secho(f"  {r['status']} {r['key']} [{r['case_id']}]: {r['error']}", fg="red")
    sys.exit(0 if set(counts) == {"finished"} else 1)


@campaign.command("status")
@click.argument("source")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="run root of a campaign given by FILE (default: runs)")
@click.option("--json", "as_json", is_flag=True, help="print the counts and cases as JSON")
def status_cmd(source: str, out: str | None, as_json: bool) -> None:
    """Done / running / failed / pending cases of a campaign (FILE or campaign folder)."""
    from .status import campaign_status

    try:
        st = campaign_status(source, out)
    except OrchestratorError as err:
        _fail(err, 2)
    if as_json:
        click.echo(json.dumps({"campaign": st.name, "folder": str(st.folder), "counts": st.counts,
                               "cases": [asdict(c) for c in st.cases]}, indent=2))
    else:
        click.echo(st.format())


@campaign.command("table")
@click.argument("file")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="run root (default: runs); the campaign folder is OUT/campaigns/NAME")
def table_cmd(file: str, out: str | None) -> None:
    """Rewrite FILE's table from the run root, running nothing (cases finished there are
    listed with their results, the others as pending); then `campaign report` draws it."""
    from .runner import refresh_table

    try:
        table = refresh_table(file, out)
    except OrchestratorError as err:
        _fail(err, 2)
    if table is None:
        click.echo("the campaign is being run by another process: its run keeps the table")
        return
    counts = table["status"].value_counts().to_dict()
    click.echo(f"{len(table)} cases: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())))


@campaign.command("report")
@click.argument("source")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="run root of a campaign given by FILE (default: runs)")
def report_cmd(source: str, out: str | None) -> None:
    """Draw the campaign's figures and write report.md into its folder."""
    from .report import campaign_report

    try:
        path = campaign_report(source, out)
    except OrchestratorError as err:
        _fail(err, 2)
    click.echo(f"wrote {path}")


@campaign.command("expand")
@click.argument("file")
def expand_cmd(file: str) -> None:
    """List the cases of FILE (validated, with their case ids); run nothing."""
    from .spec import load_campaign

    try:
        camp = load_campaign(file)
        cases = camp.expand()
    except OrchestratorError as err:
        _fail(err, 2)
    click.echo(f"campaign {camp.name}: {len(cases)} cases")
    for c in cases:
        params = ", ".join(f"{k}={v!r}" for k, v in c.params.items())
        click.echo(f"  {c.key:<20} {c.case_id or '(after ' + ', '.join(c.upstream.values()) + ')':<14} "
                   f"{c.scene_name or '':<20} {params}")


@campaign.command("list")
def list_cmd() -> None:
    """List the bundled campaigns."""
    from .spec import campaign_data, campaign_preset_names

    for name in campaign_preset_names():
        data, _, _ = campaign_data(name)
        click.echo(f"{name:<26} {data.get('description', '')}")
