"""The figure registry: figure names and where their functions live.

A figure function takes the results DataFrame (and keyword options from the campaign's
``report.figures`` entry) and returns a matplotlib ``Figure``, a dict ``{suffix: Figure}`` for
several, or ``None`` when it has nothing to draw.  The bundled figures are listed in
:data:`BUNDLED` by name and ``module:function`` and imported only when drawn, so that checking
a campaign's figure names (which every ``load_campaign`` does) imports neither pandas nor
matplotlib.  Other figures are added with :func:`register_figure`, or named in a campaign as
``"package.module:function"``; modules in :data:`PLUGIN_MODULES` are imported before names are
looked up.
"""
from __future__ import annotations

import importlib
from typing import Any, Callable

from .errors import CampaignError

FigureFunction = Callable[..., Any]

#: The bundled figures: name -> ``module:function`` (imported when drawn).
BUNDLED: dict[str, str] = {
    "metric_vs_param": "orchestrator.campaign.report:metric_vs_param",
    "case_table": "orchestrator.campaign.report:case_table",
    "ejecta_curves": "orchestrator.campaign.review_figures:ejecta_curves",
    "drag_curves": "orchestrator.campaign.review_figures:drag_curves",
    "drag_ensemble": "orchestrator.campaign.review_figures:drag_ensemble",
    "drag_fig4_depth": "orchestrator.campaign.drag_fig4:drag_fig4_depth",
    "drag_speed_ensemble": "orchestrator.campaign.drag_speeds:drag_speed_ensemble",
    "horn_recovery": "orchestrator.campaign.review_figures:horn_recovery",
    "dust_remnant": "orchestrator.campaign.review_figures:dust_remnant",
    "dust_growth": "orchestrator.campaign.dust_figures:dust_growth",
    "dust_ejecta": "orchestrator.campaign.dust_figures:dust_ejecta",
    "dust_regime": "orchestrator.campaign.dust_figures:dust_regime",
    "dust_compression": "orchestrator.campaign.dust_structure_figures:dust_compression",
    "dust_bounce_map": "orchestrator.campaign.dust_structure_figures:dust_bounce_map",
}
#: Modules that register figures when imported (missing ones are skipped).
PLUGIN_MODULES: list[str] = []
_REGISTRY: dict[str, FigureFunction] = {}


def register_figure(name: str) -> Callable[[FigureFunction], FigureFunction]:
    """Decorator: register a figure function under ``name`` (replacing one of that name)."""
    def deco(fn: FigureFunction) -> FigureFunction:
        _REGISTRY[name] = fn
        return fn
    return deco


def _import_plugins() -> None:
    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError:
            continue


def known_figures() -> list[str]:
    """Names of the bundled and the registered figures."""
    _import_plugins()
    return sorted({*BUNDLED, *_REGISTRY})


def import_function(target: str, name: str | None = None) -> FigureFunction:
    """The function ``module:function`` names; ``name``: the figure asked for (for errors)."""
    mod, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as err:
        raise CampaignError([("report.figures", name or target, f"cannot import: {err}")]) from err


def get_figure(name: str) -> FigureFunction:
    """The figure function called ``name`` (or ``module:function``)."""
    if ":" in name:
        return import_function(name)
    _import_plugins()
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name in BUNDLED:
        return import_function(BUNDLED[name], name)
    raise CampaignError([("report.figures", name,
                          f"unknown figure; known: {', '.join(known_figures())}")])
