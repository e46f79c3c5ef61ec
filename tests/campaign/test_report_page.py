"""The HTML report: rounding, step tables, the report's own figures, and the page in a real
browser (headless Chromium renders it; every figure must decode and its region not be blank)."""
from __future__ import annotations

import copy
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

from conftest import PAIR, needs_liggghts
from orchestrator.campaign.table import build_table
from orchestrator.campaign.pages.browser import chromium, image_states, screenshot
from orchestrator.post.metrics import solid_fraction_profile
from orchestrator.campaign.pages.headline import headline_rows, round_to_uncertainty
from orchestrator.campaign.pages.html import CaseView, missing_headlines
from orchestrator.campaign.pages.step_tables import step_table, step_tables


@pytest.mark.parametrize("value, err, text", [
    (0.39678, 0.0052, "0.397 ± 0.005"),      # leading digit 5: one significant digit
    (3.4967, 0.30, "3.5 ± 0.3"),
    (5.81, 1.5, "5.8 ± 1.5"),                # leading digit 1: two significant digits
    (1234.5, 37.0, "1230 ± 40"),
    (0.1, None, "0.1"),
    (2.0 / 3.0, None, "0.6667"),
])
def test_numbers_are_rounded_to_their_uncertainty(value, err, text):
    assert round_to_uncertainty(value, err) == text


def _row(step, cid, params, metrics):
    row = {"campaign": "c", "step": step, "key": f"{step}:{cid}", "case_id": cid, "scene": step,
           "status": "finished", "wall_time_s": 1.0}
    row.update(params)
    row.update({f"metric.{k}": v for k, v in metrics.items()})
    return row


def test_each_step_table_has_only_its_own_columns_varied_parameters_first():
    table = build_table([
        _row("bed", "a1", {"contact.friction": 0.1, "seed": 1}, {"porosity": 0.41, "porosity_err": 0.004}),
        _row("bed", "a2", {"contact.friction": 0.5, "seed": 1}, {"porosity": 0.44, "porosity_err": 0.004}),
        _row("pair", "b1", {"pair.speed": 1.0}, {"restitution_normal": 0.5}),
        _row("pair", "b2", {"pair.speed": 2.0}, {"restitution_normal": 0.49}),
    ])
    tables = dict(step_tables(table))
    bed, pair = tables["bed"], tables["pair"]
    assert list(bed.columns)[:2] == ["case", "contact.friction"]  # varied first, seed (fixed) left out
    assert "seed" not in bed.columns and "restitution_normal" not in bed.columns
    assert "porosity_err" not in bed.columns  # folded into the value
    assert list(bed["porosity"]) == ["0.410 ± 0.004", "0.440 ± 0.004"]
    assert "porosity" not in pair.columns and "contact.friction" not in pair.columns
    assert list(pair["restitution_normal"]) == ["0.5", "0.49"]


def test_missing_values_stay_empty_cells():
    table = build_table([_row("bed", "a1", {"x": 1.0}, {"porosity": None}),
                         _row("bed", "a2", {"x": 2.0}, {"porosity": 0.4})])
    assert list(step_table(table)["porosity"]) == ["", "0.4"]


def test_the_bed_profile_counts_exact_slab_volumes():
    r, area = 1e-3, 4e-6
    edges = np.linspace(-2e-3, 2e-3, 9)  # slabs of half a radius: thinner than the grain
    solid = solid_fraction_profile(np.array([[0.0, 0.0, 0.0]]), np.array([r]), edges, area)
    total = float((solid * area * np.diff(edges)).sum())
    assert total == pytest.approx(4.0 / 3.0 * math.pi * r**3, rel=1e-12, abs=0)
    # the slab [0, r/2]: pi (r^2 h - h^3/3) with h = r/2 (spherical segment)
    h = 0.5 * r
    assert solid[4] * area * h == pytest.approx(math.pi * (r * r * h - h**3 / 3), rel=1e-12, abs=0)


def test_headlines_stand_beside_their_references():
    rows = headline_rows("pair", {"restitution_normal": 0.4971, "contact_time_over_tau": 1.089},
                         {"contact": {"restitution": 0.5}})
    assert rows[0] == ("normal restitution", "0.4971", "e asked for = 0.5 (out against in)")
    assert rows[1][2] == "1 for an elastic Hertz contact"
    bed = headline_rows("bed", {"porosity": 0.3968, "bed_height_m": 0.02347}, {})
    assert bed[0][1] == "0.3968" and bed[1] == ("bed height", "23.47 mm", "")


def test_a_case_without_its_headline_is_listed_with_the_reason():
    ok = CaseView("bed:0", "bed", "a", "bed", "liggghts", "finished", kind="bed",
                  metrics={"porosity": 0.4})
    thin = CaseView("bed:1", "bed", "b", "bed", "liggghts", "finished", kind="bed",
                    metrics={"porosity": None},
                    warnings=["porosity not reported: the bulk window is 0.3 grain diameters high"])
    listed = missing_headlines([ok, thin])
    assert [v.case_id for v, _ in listed] == ["b"]
    assert "0.3 grain diameters" in listed[0][1]
    # the metric's own recorded reason comes first (post.support: metrics.missing.<metric>)
    thin.metrics["missing"] = {"porosity": "12 grains in the bulk window, below the 200 minimum"}
    assert "below the 200 minimum" in missing_headlines([thin])[0][1]


@pytest.fixture
def private_dir():
    d = Path(tempfile.mkdtemp(prefix="report-test-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def _need_chromium() -> None:
    if chromium() is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: ./dev.sh test installs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")


@needs_liggghts
def test_report_html_renders_in_chromium_with_every_figure(private_dir):
    """A two-case pair campaign on LIGGGHTS: report.html is self-contained (no file or
    network reference), every image decodes in Chromium, and each figure's region of the
    screenshot holds a drawing (not a blank or broken box)."""
    _need_chromium()
    from orchestrator.campaign import campaign_report, run_campaign

    scene = copy.deepcopy(PAIR)
    scene["output"]["dump_every"] = 5
    camp = {"name": "report-test", "description": "two pair speeds", "scene": scene,
            "grid": {"pair.speed": [0.5, 1.0]}, "report": {"figures": ["case_table"]}}
    table = run_campaign(camp, private_dir, progress=False)
    assert list(table["status"]) == ["finished", "finished"]
    campaign_report(camp, private_dir)
    page = private_dir / "campaigns" / "report-test" / "report.html"
    text = page.read_text()
    assert "src=\"data:image/png;base64," in text
    assert "http://" not in text and "https://" not in text and "file:" not in text
    states = image_states(page)
    assert len(states) == 3  # one overlap/force figure per case + the campaign's case table
    assert all(s["ok"] and s["w"] > 100 and s["h"] > 100 for s in states), states
    shot = screenshot(page, private_dir / "shot.png", 1200, int(max(s["y"] + s["ch"] for s in states)) + 50)
    from matplotlib.image import imread
    pixels = imread(shot)[..., :3]
    for s in states:
        y0, y1 = int(s["y"]) + 2, int(s["y"] + s["ch"]) - 2
        x0, x1 = int(s["x"]) + 2, int(s["x"] + s["cw"]) - 2
        region = pixels[y0:y1, x0:x1]
        drawn = float((region.min(axis=2) < 0.6).mean())  # dark pixels: lines, text, markers
        assert 0.005 < drawn < 0.6, (s, drawn)
