"""The command line (click): thin; every verb calls the Python API.

    python -m orchestrator run SCENE [--out DIR] [--np N] [--set FIELD=VALUE ...] [--force] [--strict]
                                     [--checkpoint-every SECONDS] [--progress/--no-progress]
    python -m orchestrator render SCENE [--out DIR]
    python -m orchestrator presets
    python -m orchestrator demo                      # one tiny case of every scene + report
    python -m orchestrator post PATH [--to out.h5|out.csv]
"""
from __future__ import annotations

import contextlib
import json
import signal
import sys
from pathlib import Path

import click

from . import api
from .scene.support import brief_support_warnings
from .errors import (CaseBusyError, EngineError, InputRejectedError, OrchestratorError,
                     ProblemsError, ProgramNotFoundError)

DEMO_CAMPAIGN = "demo"


def _fail(err: Exception, code: int) -> None:
    click.secho(f"error: {err}", fg="red", err=True)
    sys.exit(code)


def _print_result(res: api.Result) -> None:
    head = "already finished (use --force to re-run)" if res.reused else res.status
    click.echo(f"{res.scene} [{res.case_id}] {head} in {res.run_dir}")
    if res.wall_time_s is not None:
        click.echo(f"  engine   {res.engine} {res.engine_version}, wall time {res.wall_time_s:.1f} s, "
                   f"{res.steps} steps")
    if res.dt_s is not None:
        kind = "t_c (JKR)" if res.timestep.get("tau_kind") == "jkr" else "tau_Hertz"
        click.echo(f"  dt       {res.dt_s:.4g} s = {res.dt_over_tau:.4f} {kind} "
                   f"({res.timestep.get('tau', res.timestep.get('tau_hertz', float('nan'))):.4g} s), "
                   f"{res.timestep.get('dt_over_rayleigh', float('nan')):.3f} t_Rayleigh")
    for note in res.notes:
        click.echo(f"  note     {note}")
    for key, value in res.metrics.items():
        if isinstance(value, float):
            click.echo(f"  {key:<24} {value:.6g}")
        elif not isinstance(value, (list, dict)):
            click.echo(f"  {key:<24} {value}")
    for w in res.warnings:
        click.secho(f"  warning  {w}", fg="yellow")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="dem-orchestrator")
def cli() -> None:
    """DEM collision studies: validated scenes, LIGGGHTS decks, runs, results."""


def _run(scene: str, out: str | None, np_: int, sets: tuple[str, ...], force: bool,
         engine: str | None, timeout: float | None, as_json: bool,
         checkpoint_every: float | None = 300.0, progress: bool | None = None) -> None:
    try:
        res = api.run(scene, out, overrides=list(sets), np=np_, force=force, engine=engine,
                      timeout=timeout,
                      progress=sys.stderr.isatty() if progress is None else progress,
                      checkpoint_every=checkpoint_every if checkpoint_every else None)
    except ProblemsError as err:  # the scene, an override or --out
        _fail(err, 2)
    except ProgramNotFoundError as err:
        _fail(err, 3)
    except InputRejectedError as err:
        _fail(err, 4)
    except CaseBusyError as err:
        _fail(err, 5)
    except EngineError as err:
        _fail(err, 1)
    except OrchestratorError as err:
        _fail(err, 1)
    else:
        click.echo(json.dumps(res.to_dict(), indent=2)) if as_json else _print_result(res)


@cli.command()
@click.argument("scene")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="root of the run directories (default: runs)")
@click.option("--np", "np_", type=click.IntRange(min=1), default=1, show_default=True,
              help="MPI ranks (mpirun -np N)")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE",
              help="override a scene field by dotted path (repeatable), e.g. contact.friction=0.3")
@click.option("--force", is_flag=True, help="re-run a case that already finished")
@click.option("--engine", type=click.Choice(["liggghts", "jkr"]), default=None,
              help="force an engine (default: chosen from the scene's physics)")
@click.option("--timeout", type=float, default=None, help="wall-clock limit of the run, s")
@click.option("--json", "as_json", is_flag=True, help="print result.json instead of a summary")
@click.option("--strict", is_flag=True, help="refuse a scene that cannot support its headline "
              "metric (bulk window, crater box, bed depth) instead of warning")
@click.option("--checkpoint-every", type=click.FloatRange(min=0), default=300.0,
              show_default=True, metavar="SECONDS",
              help="JKR kernel: wall time between checkpoints (0: none); running an unfinished "
              "case again continues from its last checkpoint")
@click.option("--progress/--no-progress", default=None,
              help="progress bar on stderr (default: when stderr is a terminal); kernel runs "
              "also log progress and ETA to progress.log in the case directory")
def run(scene: str, out: str | None, np_: int, sets: tuple[str, ...], force: bool,
        engine: str | None, timeout: float | None, as_json: bool, strict: bool,
        checkpoint_every: float, progress: bool | None) -> None:
    """Run SCENE (a TOML file or a bundled preset name)."""
    from .scene.support import strict_support

    with strict_support() if strict else contextlib.nullcontext():
        _run(scene, out, np_, sets, force, engine, timeout, as_json, checkpoint_every, progress)


@cli.command()
@click.argument("scene")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="directory for the deck (default: runs/<scene>/<case-id>)")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE", help="override a scene field")
@click.option("--np", "np_", type=click.IntRange(min=1), default=1, help="MPI ranks it will run on")
@click.option("--root", type=click.Path(file_okay=False), default=None,
              help="where finished scenes it starts from (an impact's bed) are (default: runs)")
@click.option("--engine", type=click.Choice(["liggghts", "jkr"]), default=None, help="force an engine")
def render(scene: str, out: str | None, sets: tuple[str, ...], np_: int, root: str | None,
           engine: str | None) -> None:
    """Validate SCENE and write its deck (or kernel set-up) and resolved scene; run nothing."""
    try:
        directory = api.render(scene, out, overrides=list(sets), np=np_, root=root, engine=engine)
    except ProblemsError as err:  # the scene, an override or --out
        _fail(err, 2)
    except OrchestratorError as err:
        _fail(err, 1)
    else:
        click.echo(f"wrote {', '.join(sorted(p.name for p in directory.iterdir()))} in {directory}")


@cli.command()
def presets() -> None:
    """List the bundled scene presets."""
    from .scene.loader import preset_summaries

    rows = preset_summaries()
    width = max(len(n) for n, _, _ in rows)
    for name, kind, desc in rows:
        click.echo(f"{name:<{width}}  {kind:<6}  {desc}")


@cli.command()
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="root of the run directories (default: runs)")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="cases run in parallel")
def demo(out: str | None, workers: int) -> None:
    """The README's main job: one tiny case of every scene (bed, impact, penetration, horn,
    dust aggregates, a Hertz pair on both engines), then the campaign report."""
    from .campaign import campaign_report, run_campaign
    from .campaign.pages.html import REPORT_HTML

    table = run_campaign(DEMO_CAMPAIGN, out, workers=workers, progress=sys.stderr.isatty(),
                         on_case=_print_case_line)
    report = campaign_report(DEMO_CAMPAIGN, out)
    failed = table[table["status"] != "finished"] if "status" in table.columns else table.iloc[0:0]
    for row in failed.itertuples(index=False):
        click.secho(f"  {row.step:<12} {row.status}: {row.error}", fg="red")
    click.echo(f"report: {report.parent / REPORT_HTML}")
    if len(failed):
        sys.exit(1)


def _print_case_line(case: object, outcome: dict) -> None:
    """One line per finished case: step, scene, engine, wall time, headline metric."""
    from .campaign.pages.headline import first_headline

    res = outcome.get("result") or {}
    kind = (getattr(case, "scene", None) or {}).get("kind", "")
    step = getattr(case, "step", "?")
    if outcome.get("error"):
        err = outcome["error"]
        click.secho(f"{step:<12} {res.get('scene', ''):<20} failed: {err.get('type')}: "
                    f"{err.get('message')}", fg="red")
        return
    wall = res.get("wall_time_s")
    how = "reused" if outcome.get("reused") else (f"{wall:7.1f} s" if wall is not None else "")
    click.echo(f"{step:<12} {res.get('scene', ''):<20} {res.get('engine', ''):<9} {how:>9}  "
               f"{first_headline(kind, res.get('metrics') or {})}")


@cli.command()
@click.option("--out", type=click.Path(file_okay=False), default=None, help="root of the run directories")
@click.option("--case", "cases", multiple=True,
              help="run only these cases (repeatable; e.g. head-on, wall, jkr-pair, pile-300, "
                   "pile-1000)")
@click.option("--seeds", default="1", show_default=True,
              help="seeds of the pile cases, comma-separated (rows show their means and spread)")
def crosscheck(out: str | None, cases: tuple[str, ...], seeds: str) -> None:
    """Run shared-physics scenes on LIGGGHTS and on the JKR kernel's Hertz mode, and two JKR
    grains on LAMMPS and on the kernel (jkr-pair); compare."""
    from .crosscheck import format_rows, run_crosscheck

    try:
        seed_list = [int(s) for s in seeds.split(",") if s.strip()]
    except ValueError:
        raise click.BadParameter(f"{seeds!r}: comma-separated integers", param_hint="--seeds")
    skipped: list[str] = []
    rows = run_crosscheck(out or "runs", list(cases) or None, seed_list or None, skipped)
    if rows:
        click.echo(format_rows(rows))
    for line in skipped:
        click.echo(line)
    if not all(r.ok for r in rows):
        sys.exit(1)


@cli.command()
@click.argument("path")
@click.option("--to", "to", type=click.Path(dir_okay=False), default=None,
              help="convert to this file (.h5/.hdf5 or .csv)")
def post(path: str, to: str | None) -> None:
    """Summarise a dump (file, .gz, or a 'dump.*' series) and optionally convert it."""
    from .post import api as post_api

    try:
        click.echo(post_api.format_summary(post_api.summarize(path)))
        if to is not None:
            post_api.convert(path, Path(to))
            click.echo(f"wrote {to}")
    except (ValueError, OSError) as err:
        _fail(err, 2)


def _terminate(signum: int, _frame: object) -> None:
    """SIGTERM ends the command like Ctrl-C: running engines are stopped and the case is
    marked ``interrupted``."""
    raise SystemExit(128 + signum)


def main() -> None:
    """Entry point of ``python -m orchestrator`` and the ``demorch`` script."""
    signal.signal(signal.SIGTERM, _terminate)
    brief_support_warnings()
    cli(prog_name="python -m orchestrator")

from .campaign.cli import campaign as _campaign_group  # noqa: E402
cli.add_command(_campaign_group)
from .accuracy.cli import accuracy as _accuracy_command  # noqa: E402
cli.add_command(_accuracy_command)
