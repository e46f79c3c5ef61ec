"""Faults: a full disk (a file-size limit, RLIMIT_FSIZE) while a dump or result.json is being
written, LIGGGHTS killed by a signal mid-run, an engine that writes no dump.  Each case ends
``failed`` with the reason named; finished cases and the campaign table stay intact; a re-run
continues where the failure left off.
"""
from __future__ import annotations

import errno
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
import tomli_w
from click.testing import CliRunner

from conftest import needs_liggghts
from orchestrator import api
from orchestrator.cli import cli
from orchestrator.errors import RunFailedError

REPO = Path(__file__).resolve().parents[1]
FIXTURE = Path(__file__).with_name("data") / "runroot_v1"
#: Largest file the limited process may write, bytes: Open MPI's start-up (PMIx) needs a
#: shared-memory file of 4-16 MB, the campaign table's files stay below 30 kB, and
#: pair-quartz over 1000 contact times dumps 23 MB (dump_every = 1).
FSIZE_LIMIT = 16 * 2**20
LONG = "pair.duration_contact_times=1000.0"


def _old_root(tmp_path: Path) -> Path:
    root = tmp_path / "runs"
    shutil.copytree(FIXTURE, root)
    for path in root.rglob("*"):
        if path.is_file() and path.suffix in (".json", ".csv"):
            path.write_text(path.read_text().replace("@RUNROOT@", str(root)))
    return root


def _cli(args: list[str], cwd: Path, fsize: int | None = None, **kw) -> subprocess.Popen:
    def limit() -> None:
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen([sys.executable, "-m", "orchestrator", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=limit, **kw)


def _result(case: Path) -> dict:
    return json.loads((case / "result.json").read_text())


@needs_liggghts
@pytest.mark.timeout(300)
def test_disk_full_while_dumping_fails_the_case_and_keeps_the_campaign(tmp_path):
    root = _old_root(tmp_path)
    finished = {p: p.read_bytes() for p in root.glob("pair-quartz/*/result.json")}
    camp = tmp_path / "camp.toml"
    camp.write_text(tomli_w.dumps({"name": "fsize", "scene": "pair-quartz", "zip": {
        "contact.restitution": [0.5, 0.8, 0.3], "pair.duration_contact_times": [3.0, 3.0, 1e3]}}))
    proc = _cli(["campaign", "run", str(camp), "--out", str(root), "--no-progress"], tmp_path,
                fsize=FSIZE_LIMIT)
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 1, out + err
    assert "Traceback" not in out + err
    assert "SIGXFSZ" in out, out
    # the finished cases are untouched, the failed one says why
    assert {p: p.read_bytes() for p in finished} == finished
    table = pd.read_csv(root / "campaigns" / "fsize" / "results.csv")
    assert sorted(table["status"]) == ["failed", "finished", "finished"]
    (failed,) = [d for d in root.glob("pair-quartz/*") if _result(d)["status"] == "failed"]
    assert "SIGXFSZ" in _result(failed)["error"]["message"]
    assert _result(failed)["error"]["message"].startswith("run failed")
    # a re-run (no limit) runs only the failed case
    proc = _cli(["campaign", "run", str(camp), "--out", str(root), "--no-progress"], tmp_path)
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, out + err
    assert _result(failed)["status"] == "finished"
    assert {p: p.read_bytes() for p in finished} == finished


@needs_liggghts
@pytest.mark.timeout(120)
def test_disk_full_while_dumping_a_single_run(tmp_path):
    proc = _cli(["run", "pair-quartz", "--out", str(tmp_path / "runs"), "--set", LONG],
                tmp_path, fsize=FSIZE_LIMIT)
    out, err = proc.communicate(timeout=100)
    assert proc.returncode == 1, out + err
    assert "run failed" in err and "SIGXFSZ" in err and "Traceback" not in err, err
    (case,) = (tmp_path / "runs" / "pair-quartz").iterdir()
    assert _result(case)["status"] == "failed"


@needs_liggghts
@pytest.mark.timeout(120)
def test_disk_full_while_writing_result_json(tmp_path, monkeypatch):
    real = api.atomic_write_json

    def full_disk(path: Path, data: dict) -> None:
        if data.get("status") == "finished":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, data)

    monkeypatch.setattr(api, "atomic_write_json", full_disk)
    with pytest.raises(RunFailedError, match="run failed: result.json could not be written"):
        api.run("pair-quartz", tmp_path)
    (case,) = (tmp_path / "pair-quartz").iterdir()
    assert _result(case)["status"] == "failed"
    assert "No space left" in _result(case)["error"]["message"]
    monkeypatch.setattr(api, "atomic_write_json", real)
    res = api.run("pair-quartz", tmp_path)
    assert res.ok and not res.reused


def _liggghts_child(parent: psutil.Process, timeout: float) -> psutil.Process:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for child in parent.children(recursive=True):
            try:
                if "liggghts" in child.name() and "-in" in child.cmdline():
                    return child  # the run, not the version query
            except psutil.NoSuchProcess:
                continue
        time.sleep(0.05)
    raise AssertionError("LIGGGHTS did not start")


@needs_liggghts
@pytest.mark.timeout(120)
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSEGV])
def test_liggghts_killed_mid_run_fails_with_the_signal(tmp_path, sig):
    root = tmp_path / "runs"
    proc = _cli(["run", "pair-quartz", "--out", str(root), "--set",
                 "pair.duration_contact_times=1e5", "--set", "output.dump_every=1000000",
                 "--set", "output.thermo_every=100000"], tmp_path)
    child = _liggghts_child(psutil.Process(proc.pid), 60)
    (case,) = (root / "pair-quartz").iterdir()
    t0 = time.monotonic()
    while "Setting up run" not in (case / "screen.txt").read_text(errors="replace"):
        assert time.monotonic() - t0 < 60, "LIGGGHTS never started its run"
        time.sleep(0.05)
    child.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, out + err
    assert "Traceback" not in err
    assert "run failed" in err and sig.name in err, err
    res = _result(case)
    assert res["status"] == "failed" and sig.name in res["error"]["message"]


FAKE_LIGGGHTS = """#!{python}
import sys
banner = "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2026-01-01)\\n"
sys.stdout.write(banner)
if "-in" in sys.argv:
    with open("log.lammps", "w") as log:
        log.write(banner + "Setting up run ...\\n")
    sys.stdout.write("Setting up run ...\\nORCHESTRATOR_DONE step=10\\n")
    sys.stderr.write({stderr!r})
"""


@pytest.mark.parametrize("stderr", ["", "ERROR: Cannot open dump file final.dump\n"])
def test_engine_that_wrote_no_dump_says_run_failed(tmp_path, monkeypatch, stderr):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake = bindir / "liggghts"
    fake.write_text(FAKE_LIGGGHTS.format(python=sys.executable, stderr=stderr))
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    result = CliRunner().invoke(cli, ["run", "pair-quartz", "--out", str(tmp_path / "runs")])
    assert result.exit_code == 1, result.output
    assert "run failed" in result.output and "Traceback" not in result.output, result.output
    assert "final.dump" in result.output, result.output
    assert stderr.strip() in result.output
    (case,) = (tmp_path / "runs" / "pair-quartz").iterdir()
    assert _result(case)["status"] == "failed"
