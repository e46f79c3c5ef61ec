"""No function in orchestrator/ or jkr_kernel/ is longer than the standards allow."""
from __future__ import annotations

from architecture.function_length import MAX_LINES, function_lengths


def test_the_counter_counts_from_def_to_the_last_line(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text("@dec\ndef f():\n    x = 1\n    return x\n\n\nclass C:\n"
                              "    def g(self):\n        pass\n")
    assert function_lengths(tmp_path, ("pkg",)) == [(3, "pkg/m.py::f"), (2, "pkg/m.py::g")]


def test_no_function_is_longer_than_the_limit():
    too_long = [(n, name) for n, name in function_lengths() if n > MAX_LINES]
    assert not too_long, too_long
