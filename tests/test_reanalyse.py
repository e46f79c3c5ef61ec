"""``api.reanalyse``: a finished LIGGGHTS case recomputes the same metrics from its files; a
kernel case, whose analysis needs what the run held in memory, is refused with a clear error."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from conftest import PAIR, needs_liggghts
from orchestrator import api
from orchestrator.errors import OrchestratorError
from orchestrator.rundir import RESULT_FILE

DUST_PAIR = {
    "name": "dust-pair-reanalyse", "kind": "pair",
    "effects": ["adhesion", "sliding", "rolling", "twisting"],
    "pair": {"material": "ice", "radius": 1e-7, "speed": 2.0},
    "contact": {"model": "jkr"},
}


@needs_liggghts
def test_a_liggghts_case_gives_its_metrics_again(tmp_path):
    res = api.run(copy.deepcopy(PAIR), tmp_path)
    again = api.reanalyse(res.run_dir)
    assert again.metrics["restitution_normal"] == pytest.approx(
        res.metrics["restitution_normal"], rel=1e-12, abs=0)
    data = json.loads((Path(res.run_dir) / RESULT_FILE).read_text())
    assert "reanalysed_at" in data["info"]


def test_a_kernel_case_is_refused_with_the_reason_and_left_as_it_was(tmp_path):
    res = api.run(copy.deepcopy(DUST_PAIR), tmp_path, engine="jkr")
    before = (Path(res.run_dir) / RESULT_FILE).read_text()
    with pytest.raises(OrchestratorError, match="cannot be re-analysed.*force"):
        api.reanalyse(res.run_dir)
    assert (Path(res.run_dir) / RESULT_FILE).read_text() == before


def test_an_unfinished_case_is_refused(tmp_path):
    with pytest.raises(OrchestratorError, match="no finished case"):
        api.reanalyse(tmp_path)
