"""A missing metric in a campaign: its support and reason are columns of the table, figures draw
it as a gap (no zero, no line through it), and the report lists it with its reason."""
from __future__ import annotations

from types import SimpleNamespace

import matplotlib
import numpy as np

matplotlib.use("Agg")

from orchestrator.campaign.report import metric_vs_param, missing_markdown, plot_with_gaps  # noqa: E402
from orchestrator.campaign.table import build_table, case_row, read_hdf5, write_hdf5  # noqa: E402

REASON = "bulk window 0.005 grain diameters high, below the 1 d minimum"


def _row(k: int, friction: float, porosity: float | None) -> dict:
    metrics = {"porosity": porosity, "grains_in_window": 0 if porosity is None else 900,
               "support": {"porosity": {"grains": 0 if porosity is None else 900,
                                        "window_height_d": 0.005 if porosity is None else 6.0}}}
    if porosity is None:
        metrics["missing"] = {"porosity": REASON, "mean_coordination": REASON}
    case = SimpleNamespace(step="bed", key=f"friction={friction}", case_id=f"c{k}",
                           scene_name="bed-quick", params={"contact.friction": friction})
    return case_row("c", case, {"result": {"status": "finished", "metrics": metrics}}, {})


def _table():
    values = [(0.0, 0.38), (0.2, 0.39), (0.4, None), (0.6, 0.41), (0.8, 0.42)]
    return build_table([_row(k, f, p) for k, (f, p) in enumerate(values)])


def test_table_carries_support_and_reasons(tmp_path):
    t = _table()
    assert t["metric.support.porosity.grains"].tolist() == [900, 900, 0, 900, 900]
    assert t["metric.missing.porosity"].tolist()[2] == REASON
    assert t["metric.missing.porosity"].isna().tolist() == [True, True, False, True, True]
    write_hdf5(t, tmp_path / "r.h5", "c")
    back = read_hdf5(tmp_path / "r.h5")
    assert np.isnan(back["metric.porosity"][2]) and back["metric.missing.porosity"][2] == REASON


def test_figure_draws_a_gap_not_a_line_through():
    figs = metric_vs_param(_table(), metric="porosity", x="contact.friction")
    ax = figs[""].axes[0]
    data_line, marks = ax.lines[0], ax.lines[1]
    y = np.asarray(data_line.get_ydata(), float)
    assert np.isnan(y[2]) and np.isfinite(np.delete(y, 2)).all()  # the line breaks at 0.4
    assert list(marks.get_xdata()) == [0.4]  # and the missing case is marked on the axis
    assert marks.get_marker() == "v"


def test_plot_with_gaps_leaves_complete_data_alone():
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    plot_with_gaps(ax, [1, 2, 3], [1.0, 2.0, 3.0])
    assert len(ax.lines) == 1


def test_report_lists_missing_metrics_and_why():
    lines = missing_markdown(_table())
    assert lines[0] == "## Missing metrics"
    assert f"- `friction=0.4` [c2]: mean_coordination, porosity: {REASON}" in lines
    complete = _table().drop(columns=[c for c in _table().columns if c.startswith("metric.missing.")])
    assert missing_markdown(complete) == []


def test_support_columns_are_not_default_figure_panels():
    from orchestrator.campaign.report import numeric_metrics

    assert not any(c.startswith("metric.support.") for c in numeric_metrics(_table()))
