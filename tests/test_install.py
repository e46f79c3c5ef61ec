"""The package installs like any other: a wheel, installed into a fresh virtual environment
outside the checkout, renders every preset and runs pair-quartz from another folder.

The fresh environment reuses the test interpreter's site-packages for the dependencies (a
``.pth`` line) so that nothing is downloaded; the wheel itself is installed with
``--no-deps``.  Building the wheel needs setuptools from the index or its cache (pip's build
isolation), as any ``pip install .`` does.
"""
from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from conftest import needs_liggghts

REPO = Path(__file__).resolve().parents[1]
SMOKE = Path(__file__).with_name("install") / "smoke_installed.py"


def _pip(*args: str) -> list[str]:
    return [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q", *args]


@needs_liggghts
@pytest.mark.timeout(300)
def test_wheel_installs_and_renders_outside_the_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(_pip("wheel", "--no-deps", "-w", str(wheels), str(REPO)), check=True,
                   capture_output=True, text=True, timeout=240)
    (wheel,) = wheels.glob("dem_orchestrator-*.whl")
    env_dir = tmp_path / "fresh-venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    purelib = Path(subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True).stdout.strip())
    # dependencies from the test interpreter's environment, after the fresh site-packages
    (purelib / "deps-from-test-env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(_pip("--python", str(python), "install", "--no-deps", str(wheel)),
                   check=True, capture_output=True, text=True, timeout=120)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "ORCHESTRATOR_TEMPLATES")}
    proc = subprocess.run([str(python), str(SMOKE), str(elsewhere / "out")], cwd=elsewhere,
                          capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"orchestrator from {purelib}" in proc.stdout, proc.stdout
    assert "pair-quartz: finished" in proc.stdout, proc.stdout
    cli = subprocess.run([str(env_dir / "bin" / "demorch"), "render", "bed-quick", "--out",
                          "deck"], cwd=elsewhere, capture_output=True, text=True, timeout=120,
                         env=env)
    assert cli.returncode == 0, cli.stdout + cli.stderr
    assert (elsewhere / "deck" / "in.deck").read_text().startswith("# LIGGGHTS deck")
