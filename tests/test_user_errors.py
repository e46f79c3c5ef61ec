"""User mistakes end in a message naming what is wrong and an exit code, never a traceback."""
from __future__ import annotations

import pytest
from click.testing import CliRunner

from orchestrator.cli import cli


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e308", "1e-300"])
def test_non_physical_radius_is_refused(tmp_path, value):
    result = CliRunner().invoke(cli, ["run", "pair-quartz", "--out", str(tmp_path / "runs"),
                                      "--set", f"pair.radius={value}"])
    assert result.exit_code == 2, result.output
    assert "pair.radius = " in result.output and result.exception.__class__ is SystemExit
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("command", ["run", "render"])
def test_out_that_cannot_be_created_is_refused(tmp_path, command):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    result = CliRunner().invoke(cli, [command, "pair-quartz", "--out", str(blocker / "runs")])
    assert result.exit_code == 2, result.output
    assert "--out = " in result.output and "cannot be created" in result.output, result.output
    assert isinstance(result.exception, SystemExit)


def test_huge_count_is_refused(tmp_path):
    result = CliRunner().invoke(cli, ["render", "bed-quick", "--out", str(tmp_path / "d"),
                                      "--set", "grains.count=99999999999"])
    assert result.exit_code == 2 and "grains.count = " in result.output, result.output
