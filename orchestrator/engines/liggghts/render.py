"""Rendering LIGGGHTS decks from Jinja templates (what to run).

Follows signac-flow's use of Jinja: a base deck with blocks that scene decks extend, values
formatted by filters (``num`` keeps full float precision), ``StrictUndefined`` so a missing
value is an error, and a guard that refuses impossible combinations before rendering.  The
scene's kind (:mod:`orchestrator.kinds`) names the template and builds its typed context.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2

from ...errors import ImpossibleCombinationError
from ...plan import Plan
from ...scene.kind import kind_of
from ...scene.model import KERNEL_EFFECTS
from . import deck_guard
from .deck import (CHECK_MARGIN, FINAL_COLUMNS, FINAL_FILE, RESTART_FILE,  # noqa: F401
                   TRAJECTORY_FILE, DeckContext, common_fields, container_walls, contact_model,
                   distinct_primes, dump_format, num, vec)


def templates_dir() -> Path:
    """The deck templates: ``$ORCHESTRATOR_TEMPLATES`` if set, else the installed package data
    ``orchestrator.templates`` (the repository's ``templates/``, mapped by ``setup.py``; an
    editable install maps it to the checkout), else ``templates/`` of an uninstalled checkout."""
    env = os.environ.get("ORCHESTRATOR_TEMPLATES")
    if env:
        return Path(env)
    spec = importlib.util.find_spec("orchestrator.templates")
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    return Path(__file__).resolve().parents[3] / "templates"


def refuse(message: str) -> None:
    """Template-side guard: raise from inside a template."""
    raise ImpossibleCombinationError([("<template>", None, message)])


@lru_cache(maxsize=4)
def _environment(folder: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folder),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
        lstrip_blocks=False,
        autoescape=False,
    )
    env.filters["num"] = num
    env.filters["vec"] = vec
    env.globals["refuse"] = refuse
    return deck_guard.harden(env)


def environment() -> jinja2.Environment:
    """The Jinja environment for decks (built once per templates folder; Jinja re-reads a
    template whose file changed)."""
    return _environment(str(templates_dir()))


@dataclass(frozen=True)
class Deck:
    """A rendered deck and the values the engine needs to read its results."""

    text: str
    template: str
    context: DeckContext
    #: Other input files the deck reads, name -> text (e.g. the bed's data file).
    files: dict[str, str] = field(default_factory=dict)


def guard(plan: Plan, np_ranks: int = 1) -> None:
    """Refuse combinations LIGGGHTS cannot run or that cannot mean what the scene says."""
    s = plan.scene
    kind = kind_of(s)
    probs: list[tuple[str, object, str]] = []
    kernel_only = sorted(KERNEL_EFFECTS & set(s.effects))
    if kernel_only or kind.template is None:
        probs.append(("engine", "liggghts", f"LIGGGHTS has no JKR adhesion with rolling, sliding and "
                      f"twisting resistance ({kernel_only or f'{s.kind} scenes'}): run this scene "
                      "on the JKR kernel (engine 'jkr', the default for it)"))
        raise ImpossibleCombinationError(probs, f"'{s.name}'")
    if "rolling_resistance" in s.effects and "friction" not in s.effects:
        probs.append(("effects", s.effects, "LIGGGHTS' rolling_friction cdt acts through the "
                      "tangential history model: 'rolling_resistance' needs 'friction'"))
    if np_ranks > plan.grain_count:
        probs.append(("--np", np_ranks, f"more MPI ranks than grains ({plan.grain_count})"))
    probs += kind.deck_problems(plan)
    if probs:
        raise ImpossibleCombinationError(probs, f"'{s.name}'")


def deck_values(plan: Plan, case_id: str) -> dict[str, Any]:
    """The template values of a plan's deck, as its kind builds them (for decks of the same
    scene that are not the kind's own template, such as the pile cross-check's)."""
    ctx, _ = kind_of(plan.scene).deck(plan, case_id, common_fields(plan, case_id))
    return ctx.template_values()


def render_deck(plan: Plan, case_id: str, np_ranks: int = 1) -> Deck:
    """Guard and render the deck of a plan: the kind names the template and builds the context."""
    guard(plan, np_ranks)
    s = plan.scene
    kind = kind_of(s)
    ctx, files = kind.deck(plan, case_id, common_fields(plan, case_id))
    # a settled bed fills the bottom of its box: splitting z would leave ranks idle
    changes: dict[str, Any] = {"processors": "* * 1" if np_ranks > 1 and kind.splits_xy else None}
    if ctx.max_steps:  # short runs: let LIGGGHTS' time-step check look >= ~20 times
        changes["check_every"] = max(1, min(s.output.thermo_every, int(ctx.max_steps) // 20))
    ctx = dataclasses.replace(ctx, **changes)
    text = deck_guard.check_deck(
        environment().get_template(kind.template).render(**ctx.template_values()))
    return Deck(text=text, template=kind.template, context=ctx, files=files)
