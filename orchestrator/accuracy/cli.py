"""``python -m orchestrator accuracy ...``: thin; calls :func:`orchestrator.accuracy.run_sweep`.

    accuracy SCENE --observable NAME [--observable ...] [--knob dt|softening|skin|seed ...]
             [--values V,V,...] [--set FIELD=VALUE ...] [--out DIR] [--np N] [--timeout S]
             [--force] [--tolerance [NAME=]TOL ...]

Exit codes: 0 every sweep has its reference (failed variants are part of the map and listed),
1 some sweep has no finished variant, 2 invalid scene, knob, observable or value (nothing
ran), 3 program missing, 130 interrupted.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from ..errors import OrchestratorError, ProgramNotFoundError, SceneError

#: Largest error a recommendation accepts, when --tolerance is not given: 1 % for relative
#: errors, 0.01 in the observable's unit for absolute ones.
DEFAULT_TOLERANCE = 0.01


def _fail(err: Exception, code: int) -> None:
    click.secho(f"error: {err}", fg="red", err=True)
    sys.exit(code)


def _value(text: str) -> float | str:
    text = text.strip()
    return text if text == "scene" else float(text)


def parse_values(texts: tuple[str, ...], knobs: list[str]) -> dict[str, list[float | str]]:
    """``--values`` options -> knob -> values.  ``V,V,...`` applies to the only knob;
    ``KNOB=V,V,...`` names its knob; ``scene`` stands for the scene's own setting."""
    out: dict[str, list[float | str]] = {}
    for text in texts:
        name, sep, rest = text.partition("=")
        if not sep:
            if len(knobs) != 1:
                raise SceneError([("--values", text, "several knobs: write KNOB=V,V,...")])
            name, rest = knobs[0], text
        name = name.strip()
        if name not in knobs:
            raise SceneError([("--values", text, f"knob {name!r} is not swept (--knob {name})")])
        try:
            out.setdefault(name, []).extend(_value(v) for v in rest.split(",") if v.strip())
        except ValueError:
            raise SceneError([("--values", text, "expected numbers (or 'scene') separated by "
                               "commas")]) from None
    return out


def parse_tolerances(texts: tuple[str, ...], observables: list[str]) -> dict[str, float]:
    """``--tolerance`` options -> observable -> largest accepted error."""
    tol = {name: DEFAULT_TOLERANCE for name in observables}
    for text in texts:
        name, sep, rest = text.rpartition("=")
        try:
            value = float(rest)
        except ValueError:
            raise SceneError([("--tolerance", text, "expected TOL or NAME=TOL")]) from None
        if not sep:
            tol = {n: value for n in observables}
        elif name in tol:
            tol[name] = value
        else:
            raise SceneError([("--tolerance", text, f"{name!r} is not an --observable of this sweep")])
    return tol


@click.command("accuracy", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("scene")
@click.option("--observable", "-o", "observables", multiple=True, required=True, metavar="NAME",
              help="what to measure (repeatable): restitution, contact_time (pair), porosity "
                   "(bed), crater_radius, ejecta_slope (impact), drag_coefficient, "
                   "penetration_depth (penetration), recovered_fraction (horn)")
@click.option("--knob", "knobs", multiple=True, metavar="NAME",
              help="what to sweep (repeatable; default dt): dt (dt/tau_Hertz), softening "
                   "(E_sim/E, the bed too), skin (skin/r), seed (noise floor)")
@click.option("--values", "values", multiple=True, metavar="[KNOB=]V,V,...",
              help="knob values; 'scene' is the scene's own setting (default: the scene's "
                   "setting plus tau/5..tau/100, softening 1..1e-3, skin 0.1..1.6, seeds 1..3)")
@click.option("--set", "sets", multiple=True, metavar="FIELD=VALUE",
              help="override a scene field first (repeatable), e.g. grains.count=1500")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="run root shared by every variant (default: runs); the tables and plots go "
                   "to OUT/accuracy/SCENE")
@click.option("--np", "np_", type=click.IntRange(min=1), default=1, show_default=True,
              help="MPI ranks per run")
@click.option("--timeout", type=float, default=None, help="wall-clock limit of each run, s")
@click.option("--force", is_flag=True, help="re-run variants that already finished (not beds)")
@click.option("--tolerance", "tolerances", multiple=True, metavar="[NAME=]TOL",
              help="largest error a recommended setting may have (relative, or in the "
                   f"observable's unit for porosity/ejecta_slope); default {DEFAULT_TOLERANCE}")
@click.option("--progress/--no-progress", default=None,
              help="progress bar over the variants (default: when stderr is a terminal)")
@click.option("--json", "as_json", is_flag=True, help="print the sweeps as JSON instead of tables")
def accuracy(scene: str, observables: tuple[str, ...], knobs: tuple[str, ...],
             values: tuple[str, ...], sets: tuple[str, ...], out: str | None, np_: int,
             timeout: float | None, force: bool, tolerances: tuple[str, ...],
             progress: bool | None, as_json: bool) -> None:
    """Sweep the knobs that trade accuracy for time on SCENE; print the accuracy-cost table and
    write it (CSV, JSON, text) with a Pareto plot (PNG).  The reference of each sweep is its
    most accurate setting.  With --knob seed as well, the seed-to-seed spread is drawn on the
    other maps as their noise floor."""
    from .report import format_table, noise_floor, write_outputs
    from .sweep import recommend, run_sweep

    knob_names = list(dict.fromkeys(knobs or ("dt",)))
    if "seed" in knob_names:  # first: its spread is the noise floor drawn on the other maps
        knob_names.remove("seed")
        knob_names.insert(0, "seed")
    root = Path(out) if out is not None else Path("runs")
    show = sys.stderr.isatty() if progress is None else progress
    sweeps = []
    noise: dict[str, float] = {}
    try:
        per_knob = parse_values(values, knob_names)
        tol = parse_tolerances(tolerances, list(observables))
        for name in knob_names:
            sw = run_sweep(scene, name, list(observables), values=per_knob.get(name), root=root,
                           overrides=list(sets), np=np_, timeout=timeout, force=force,
                           progress=show)
            if name == "seed":
                noise = noise_floor(sw)
            elif noise:
                sw.notes.append("seed-to-seed spread (noise floor): " + ", ".join(
                    f"{k} {v:.3g}" for k, v in noise.items()))
            paths = write_outputs(sw, root / "accuracy" / sw.scene, noise=noise or None)
            sweeps.append(sw)
            if not as_json:
                click.echo(format_table(sw))
                best = recommend(sw, tol)
                if best is not None:
                    limits = ", ".join(f"{k} <= {v:g}" for k, v in tol.items())
                    faster = f", {best.speedup:.3g}x faster than the reference" if best.speedup else ""
                    click.secho(f"  least accurate setting still within tolerance ({limits}): "
                                f"{sw.knob_label} = {best.value:g}{faster}", fg="green")
                click.echo(f"  wrote {paths['csv']}, {paths['json'].name}, {paths['png'].name}\n")
    except ProgramNotFoundError as err:
        _fail(err, 3)
    except SceneError as err:
        _fail(err, 2)
    except KeyboardInterrupt:
        click.secho("interrupted; the same command resumes (finished variants are reused)",
                    fg="yellow", err=True)
        sys.exit(130)
    except OrchestratorError as err:
        _fail(err, 1)
    if as_json:
        click.echo(json.dumps([s.to_dict() for s in sweeps], indent=2, default=str))
    sys.exit(0 if all(s.reference is not None for s in sweeps) else 1)
