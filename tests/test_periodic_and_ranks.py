"""Periodic containers and multi-rank processor grids: rendered, and one tiny run of each.

A container without side walls is periodic in x and y (``boundary p p fm``, no x/y wall
fixes); a bed or projectile scene on more than one MPI rank splits x and y only
(``processors * * 1``: its grains fill the bottom of a tall box), other kinds and one rank
leave the grid to LIGGGHTS.
"""
from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from conftest import PAIR, SMALL_BED, needs_liggghts
from orchestrator import api
from orchestrator.engines.liggghts.render import render_deck
from orchestrator.plan import make_plan
from orchestrator.post.dump_text import DumpReader
from orchestrator.scene import load_scene


def _periodic_bed() -> dict:
    """150 grains (r = 1 mm) on a 1 cm x 1 cm periodic floor: settles in well under a second."""
    bed = copy.deepcopy(SMALL_BED)
    bed.update(name="bed-periodic-test")
    bed["grains"]["count"] = 150
    bed["container"].update(hi=[0.01, 0.01, 0.06], walls=["floor"])
    bed["settle"].update(min_time=0.03, max_time=0.6)
    return bed


def _commands(deck: str) -> list[str]:
    return [ln.strip() for ln in deck.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def _deck(data: dict, np_ranks: int = 1) -> list[str]:
    return _commands(render_deck(make_plan(load_scene(data)), "testcase", np_ranks).text)


def test_periodic_container_renders_periodic_boundaries_and_no_side_walls():
    cmds = _deck(_periodic_bed())
    assert "boundary p p fm" in cmds
    walls = [c for c in cmds if "wall/gran" in c]
    assert len(walls) == 1 and walls[0].endswith("zplane 0.0")
    assert not any(re.search(r"\b[xy]plane\b", c) for c in cmds)
    # one periodic axis: the other keeps its two walls
    one = _periodic_bed()
    one["container"]["walls"] = ["floor", "x"]
    cmds = _deck(one)
    assert "boundary f p fm" in cmds
    assert sum(bool(re.search(r"\bxplane\b", c)) for c in cmds) == 2
    assert not any(re.search(r"\byplane\b", c) for c in cmds)


@pytest.mark.parametrize("np_ranks,expect", [(1, None), (2, "processors * * 1"),
                                             (4, "processors * * 1")])
def test_bed_splits_x_and_y_only_on_several_ranks(np_ranks, expect):
    cmds = _deck(_periodic_bed(), np_ranks)
    grids = [c for c in cmds if c.startswith("processors")]
    assert grids == ([expect] if expect else [])
    # the grid comes before the box is made (LIGGGHTS refuses it afterwards)
    if expect:
        assert cmds.index(expect) < cmds.index("boundary p p fm")


def test_other_kinds_leave_the_grid_to_liggghts():
    assert not [c for c in _deck(copy.deepcopy(PAIR), 2) if c.startswith("processors")]


def _final_frame(res):
    with DumpReader(res.path / "final.dump") as reader:
        return reader[-1]


@needs_liggghts
@pytest.mark.slow
@pytest.mark.parametrize("np_ranks", [1, 2])
def test_tiny_periodic_bed_runs(tmp_path, np_ranks):
    res = api.run(_periodic_bed(), tmp_path, np=np_ranks)
    assert res.status == "finished" and res.np == np_ranks and res.metrics["settled"] is True
    log = (res.path / "log.lammps").read_text()
    grid = re.findall(r"(\d+) by (\d+) by (\d+) MPI processor grid", log)
    assert grid and all(int(a) * int(b) * int(c) == np_ranks and c == "1" for a, b, c in grid), grid
    frame = _final_frame(res)
    assert frame.n_atoms == 150
    # periodic in x and y: every grain is wrapped into the box, and grains straddle the
    # boundaries (the packing is continuous across them, no wall layer)
    x = frame.positions
    assert np.all((x[:, :2] >= 0.0) & (x[:, :2] < 0.01))
    r = 1e-3
    near = np.any((x[:, :2] < r) | (x[:, :2] > 0.01 - r), axis=1)
    assert near.sum() >= 10
    # the bed is on the floor, the grains all at rest below the insertion region
    assert x[:, 2].min() >= r * (1 - 0.01) and res.metrics["bed_height_m"] > 2 * r
