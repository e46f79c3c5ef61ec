"""Property-based fuzzing (hypothesis): no input file or ``--set`` string ends in a traceback.

Random mutations of every bundled preset's fields (wrong types, nan, inf, negative, zero,
huge, empty, unknown keys, wrong sections, deleted fields), random ``--set`` strings and
mutated campaign files are fed to the command line (``render`` and ``campaign expand``: they
validate, plan and render but never start LIGGGHTS).  Each must end in either a valid scene
(exit 0; or, for a scene built on a bed, the message that the bed has not run) or exit 2 with
``field = value: reason`` lines, never a Python traceback, and a refused scene leaves no
directory behind.  ``FUZZ_EXAMPLES`` scales the number of examples (the default keeps the
module well under a minute).
"""
from __future__ import annotations

import contextlib
import copy
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import tomli_w
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.campaign.spec import campaign_data, campaign_preset_names
from orchestrator.cli import cli
from orchestrator.scene.loader import preset_names, preset_path, read_toml

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))
PRESETS = preset_names()
RAW = {name: read_toml(preset_path(name)) for name in PRESETS}
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize="FUZZ_RANDOM" not in os.environ,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

#: Values a user might put anywhere by mistake.
NASTY = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1, 0, 0.0, -0.0, -1e-3, 1e300, -1e300,
                     5e-324, 10**19, 2**63 - 1, -(2**63), "", [], {}, True, False, "1 mm",
                     "quartz", [0.0], [1.0, 2.0, 3.0, 4.0], {"x": 1}, [[1.0]], "nan"]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-1000, max_value=10_000),  # larger valid counts are slow to render
    st.text(max_size=12),
    st.lists(st.floats(allow_nan=False, width=32), max_size=4),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a parsed TOML document (tables and list items included)."""
    out: list[tuple] = []
    items = node.items() if isinstance(node, dict) else enumerate(node) \
        if isinstance(node, list) else []
    for key, value in items:
        out.append((*prefix, key))
        out += _paths(value, (*prefix, key))
    return out


def _dotted(path: tuple) -> str:
    return "".join(f"[{k}]" if isinstance(k, int) else (f".{k}" if i else k)
                   for i, k in enumerate(path))


def _locate(data: dict[str, Any], path: tuple) -> tuple[Any, Any]:
    """(container, key) of a key path from :func:`_paths`."""
    node: Any = data
    for key in path[:-1]:
        node = node[key]
    return node, path[-1]


def _mutate(data: dict[str, Any], draw: Any) -> dict[str, Any]:
    """Apply one random mutation to ``data`` in place."""
    paths = _paths(data)
    path = draw(st.sampled_from(paths))
    node, key = _locate(data, path)
    op = draw(st.sampled_from(["replace", "replace", "delete", "unknown", "section"]))
    if op == "replace":
        node[key] = copy.deepcopy(draw(NASTY))
    elif op == "delete" and isinstance(node, dict):
        del node[key]
    elif op == "unknown":
        target = node[key] if isinstance(node[key], dict) else data
        target[draw(st.sampled_from(["radious", "extra", "Grains", "1", "pair"]))] = copy.deepcopy(draw(NASTY))
    elif op == "section":  # a table moved to the wrong place or replaced by a scalar
        tables = [p for p in paths if isinstance(_locate(data, p)[0][_locate(data, p)[1]], dict)]
        if tables and isinstance(node, dict):
            src_node, src_key = _locate(data, draw(st.sampled_from(tables)))
            node[key] = copy.deepcopy(src_node[src_key]) if draw(st.booleans()) else copy.deepcopy(draw(NASTY))
    return data


def _toml(data: dict[str, Any]) -> str | None:
    try:
        return tomli_w.dumps(data)
    except (TypeError, ValueError):  # not representable in TOML (then no user can write it)
        return None


def _check_outcome(result: Any, out: Path, label: str) -> None:
    """Valid (exit 0 / bed not yet run) or exit 2 with field lines; never a traceback."""
    text = result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        (label, repr(result.exception), text)
    assert "Traceback" not in text, (label, text)
    if result.exit_code == 0:
        return
    if result.exit_code == 1 and "has not finished" in text:
        return  # a valid impact or penetration scene whose bed has not run
    assert result.exit_code == 2, (label, result.exit_code, text)
    lines = [ln for ln in text.splitlines() if ln.startswith("  ")]
    assert lines and all(" = " in ln and ": " in ln for ln in lines), (label, text)
    assert not out.exists(), (label, "a refused input left", out)


@SETTINGS
@given(data=st.data())
def test_mutated_preset_fields_never_crash(data):
    preset = data.draw(st.sampled_from(PRESETS))
    scene: dict[str, Any] = copy.deepcopy(RAW[preset])
    for _ in range(data.draw(st.integers(1, 3))):
        if scene:
            _mutate(scene, data.draw)
    text = _toml(scene)
    if text is None:
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_text(text)
        out = Path(tmp) / "out"
        result = CliRunner().invoke(cli, ["render", str(path), "--out", str(out), "--root",
                                          str(Path(tmp) / "root")])
        _check_outcome(result, out, f"{preset}: {scene}")


SET_TEXT = st.one_of(
    st.text(max_size=30),
    st.builds(lambda f, v: f"{f}={v}",
              st.sampled_from(sorted({_dotted(p) for raw in RAW.values() for p in _paths(raw)})),
              st.one_of(st.text(max_size=15), st.sampled_from(
                  ["inf", "nan", "-inf", "1e400", "-1", "0", "[]", "{}", '""', "[1,", "true",
                   "1e-400", "99999999999999999999", "{a = 1}", "[1, 2, 3, 4]", "'x'"]))),
)


@SETTINGS
@given(preset=st.sampled_from(PRESETS), sets=st.lists(SET_TEXT, min_size=1, max_size=3))
def test_random_set_strings_never_crash(preset, sets):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        args = ["render", preset, "--out", str(out), "--root", str(Path(tmp) / "root")]
        for s in sets:
            args += ["--set", s]
        result = CliRunner().invoke(cli, args)
        _check_outcome(result, out, f"{preset} {sets}")


CAMPAIGNS = {name: campaign_data(name)[0] for name in campaign_preset_names()}


@SETTINGS
@given(data=st.data())
def test_mutated_campaign_files_never_crash(data):
    name = data.draw(st.sampled_from(sorted(CAMPAIGNS)))
    camp: dict[str, Any] = copy.deepcopy(CAMPAIGNS[name])
    for _ in range(data.draw(st.integers(1, 3))):
        if camp:
            _mutate(camp, data.draw)
    text = _toml(camp)
    if text is None:
        return
    with tempfile.TemporaryDirectory() as tmp, _cwd(Path(tmp)):
        Path("camp.toml").write_text(text)
        result = CliRunner().invoke(cli, ["campaign", "expand", "camp.toml"])
        _check_outcome(result, Path("runs"), f"{name}: {camp}")
        assert sorted(p.name for p in Path(".").iterdir()) == ["camp.toml"]


@contextlib.contextmanager
def _cwd(path: Path) -> Iterator[None]:
    old = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)
