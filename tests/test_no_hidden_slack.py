"""The suite's own comparisons state their absolute tolerance.

``pytest.approx(x, rel=r)`` also accepts any absolute error below 1e-12 (its default ``abs``),
and ``numpy.isclose``/``allclose`` accept any error below ``atol = 1e-8``: for JKR energies of
1e-19 J, overlaps of 1e-10 m or times of 1e-11 s such a check cannot fail. Every ``approx``
call in ``tests/`` therefore passes ``abs=`` (the absolute scale of the quantity, or 0), and
every ``isclose``/``allclose`` call passes ``atol=``. This test parses the test files and names
each offending call.
"""
from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent

#: call name -> the keyword that must be given explicitly
REQUIRED = {"approx": "abs", "isclose": "atol", "allclose": "atol"}


def _call_name(node: ast.Call) -> str | None:
    f = node.func
    if isinstance(f, ast.Attribute):
        return f.attr
    if isinstance(f, ast.Name):
        return f.id
    return None


def offending_calls(source: str, filename: str) -> list[str]:
    """``file:line: call`` for each comparison call in ``source`` lacking its absolute tolerance.

    Parameters
    ----------
    source : str
        Python source text.
    filename : str
        Name used in the returned messages.

    Returns
    -------
    list of str
        One message per offending call.
    """
    bad = []
    for node in ast.walk(ast.parse(source, filename)):
        if not isinstance(node, ast.Call):
            continue
        name = _call_name(node)
        need = REQUIRED.get(name or "")
        if need is None:
            continue
        if any(k.arg == need or k.arg is None for k in node.keywords):   # k.arg None: **kwargs
            continue
        bad.append(f"{filename}:{node.lineno}: {name}(...) without {need}=")
    return bad


def test_every_approx_states_its_absolute_tolerance():
    files = sorted(TESTS.rglob("*.py"))
    assert len(files) > 20                       # the walk really found the suite
    bad = [msg for p in files for msg in offending_calls(p.read_text(), str(p.relative_to(TESTS)))]
    assert not bad, "comparisons with a hidden absolute slack:\n" + "\n".join(bad)


def test_the_checker_catches_hidden_slack():
    src = ("import pytest, numpy as np\n"
           "a = 1e-17 == pytest.approx(5e-13, rel=1e-3)\n"
           "b = pytest.approx(1.0)\n"
           "c = np.isclose(1e-9, 0.0)\n"
           "d = pytest.approx(1.0, rel=1e-3, abs=0)\n"
           "e = np.allclose(1.0, 1.0, atol=0)\n")
    bad = offending_calls(src, "x.py")
    assert sorted(int(m.split(":")[1]) for m in bad) == [2, 3, 4]
    # the slack it guards against is real: approx's default abs accepts a 5e4-fold error
    # (keywords passed as **kwargs so that the checker above leaves this demonstration alone)
    import pytest
    assert 1e-17 == pytest.approx(5e-13, **{"rel": 1e-3})
    assert 1e-17 != pytest.approx(5e-13, rel=1e-3, abs=0)
