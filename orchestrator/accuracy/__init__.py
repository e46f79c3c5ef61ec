"""Accuracy-cost maps: sweep the knobs that trade accuracy for time (dt, stiffness softening,
neighbour skin, seed), measure observables against the most accurate setting, tabulate and plot.

    from orchestrator.accuracy import run_sweep, write_outputs, format_table

    sw = run_sweep("pair-quartz", "dt", ["restitution", "contact_time"], root="runs")
    print(format_table(sw))
    write_outputs(sw, "runs/accuracy/pair-quartz")

Knobs are registered per engine (:mod:`.knobs`), observables by name (:mod:`.observables`);
see ``orchestrator/accuracy/README.md`` for the measured maps and the defaults they support.
"""
from . import jkr_knobs as _jkr_knobs  # noqa: F401  (registers the kernel's knobs)
from .knobs import Knob, get_knob, knobs_for, register_knob
from .observables import Observable, get_observable, known_observables, register_observable
from .report import format_table, pareto_plot, to_frame, write_outputs
from .sweep import AccuracyError, Sweep, Variant, recommend, run_sweep

__all__ = ["AccuracyError", "Knob", "Observable", "Sweep", "Variant", "format_table",
           "get_knob", "get_observable", "known_observables", "knobs_for", "pareto_plot",
           "recommend", "register_knob", "register_observable", "run_sweep", "to_frame",
           "write_outputs"]
