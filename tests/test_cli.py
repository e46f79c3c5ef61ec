"""The command line: every verb calls the API; errors exit with a code and a clear message."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from conftest import needs_liggghts
from orchestrator.cli import cli


def test_presets_lists_bundled_scenes():
    out = CliRunner().invoke(cli, ["presets"])
    assert out.exit_code == 0
    for name in ("bed-quick", "bed-quick-frictionless", "bed-paper", "pair-quartz"):
        assert name in out.output


def test_render_writes_deck_and_runs_nothing(tmp_path):
    out = CliRunner().invoke(cli, ["render", "bed-quick", "--out", str(tmp_path / "d"),
                                   "--set", "contact.friction=0.2"])
    assert out.exit_code == 0, out.output
    deck = (tmp_path / "d" / "in.deck").read_text()
    assert "coefficientFriction peratomtypepair 1 0.2" in deck
    assert (tmp_path / "d" / "scene.toml").exists()
    assert not (tmp_path / "d" / "log.lammps").exists()


def test_invalid_set_exits_2_naming_field(tmp_path):
    out = CliRunner().invoke(cli, ["run", "bed-quick", "--out", str(tmp_path),
                                   "--set", "contact.restitution=1.5"])
    assert out.exit_code == 2
    assert "contact.restitution = 1.5" in out.output
    assert not any(tmp_path.iterdir())


def test_python_dash_m_entry_point():
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "--help"], capture_output=True,
                          text=True, check=True)
    for verb in ("run", "render", "presets", "demo", "post"):
        assert verb in proc.stdout


@needs_liggghts
@pytest.mark.slow
def test_run_json_and_post_summary(tmp_path, pair_scene):
    import tomli_w
    scene = tmp_path / "pair.toml"
    scene.write_text(tomli_w.dumps(pair_scene))
    out = CliRunner().invoke(cli, ["run", str(scene), "--out", str(tmp_path / "runs"), "--json"])
    assert out.exit_code == 0, out.output
    res = json.loads(out.output)
    assert res["status"] == "finished" and res["metrics"]["collided"]
    traj = f"{res['run_dir']}/trajectory.dump"
    out = CliRunner().invoke(cli, ["post", traj, "--to", str(tmp_path / "t.h5")])
    assert out.exit_code == 0, out.output
    assert (tmp_path / "t.h5").exists()
