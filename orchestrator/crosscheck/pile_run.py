"""The settled pile on each engine: its ``pile`` scene through :func:`orchestrator.api.run`.

The scene (:func:`.pile.pile_scene`) is an ordinary ``pile`` scene
(:mod:`orchestrator.kinds.pile`), so the materials, the contact model, the walls, the boundary
flags, gravity and dt come from the same code as every other scene:

* LIGGGHTS reads the grains from a LAMMPS data file in ``templates/pile.deck.j2``;
* the JKR kernel runs in Hertz mode (LIGGGHTS' damping form) with its plane walls
  (``jkr_kernel.walls``: the same contact law, Coulomb wall friction).

Each run has its run directory ``<root>/<scene name>/<case id>/`` with the resolved scene, the
engine's files and ``result.json``, owned through the case lock while it runs; a finished case
is reused.
"""
from __future__ import annotations

import os
from typing import Any

from .. import api
from .pile import PileSpec, pile_scene

ENGINES = ("liggghts", "jkr")


def run_pile_case(spec: PileSpec, engine: str, root: str | os.PathLike[str],
                  timeout: float | None = None) -> api.Result:
    """Run one seed of the pile on ``engine`` in its case directory under ``root``."""
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r}: 'liggghts' or 'jkr'")
    return api.run(pile_scene(spec), root, engine=engine, timeout=timeout)


def run_pile(spec: PileSpec, out: str | os.PathLike[str], engines: tuple[str, ...] = ENGINES,
             timeout: float | None = None) -> dict[str, dict[str, Any]]:
    """Run one seed of the pile on the engines, each in its case directory under ``out``;
    metrics per engine."""
    return {engine: run_pile_case(spec, engine, out, timeout).metrics for engine in engines}
