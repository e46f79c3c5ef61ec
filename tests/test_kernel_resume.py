"""Long kernel runs survive: a case killed with SIGKILL after a checkpoint continues from it
when run again, and the continued run is bit-identical to an uninterrupted one.

The kill is real: the case runs in a subprocess (``api.run`` with a checkpoint every
:data:`EVERY` steps), which gets ``kill -9`` as soon as its first checkpoint is on disk; the
case lock it held (``flock``) dies with it, its ``result.json`` still says ``running``.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from jkr_kernel.checkpoint import load
from orchestrator import api
from orchestrator.engines.kernel_checkpoint import (CHECKPOINT_FILE, CheckpointPolicy,
                                                    poll_interval)
from orchestrator.post.dump_text import DumpReader

ROOT = Path(__file__).resolve().parents[1]
#: Two BPCA aggregates of 150 ice grains, head-on at 40 m/s (fragmentation with growth):
#: ~9,700 steps, contacts made and broken all through the run.
SCENE = {
    "name": "agg-resume", "kind": "aggregate", "seed": 7,
    "effects": ["adhesion", "sliding", "rolling", "twisting"],
    "aggregates": {"material": "ice", "radius": 1e-7, "structure": "BPCA", "sizes": [150, 150],
                   "speed": 40.0, "duration_crossings": 1.0},
    "contact": {"model": "jkr"},
    "output": {"dump_every": 3000},
}
EVERY = 1500
RUNNER = ("import json, sys\nfrom orchestrator import api\n"
          "api.run(json.loads(sys.argv[1]), sys.argv[2], checkpoint_every=None, "
          "checkpoint_every_steps=int(sys.argv[3]))\n")


def _final(res: api.Result) -> dict[str, np.ndarray]:
    with DumpReader(res.path / "final.dump") as reader:
        frame = list(reader)[-1]
    return frame.columns


def _start(root: Path, every: int) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT),
                                                                     os.environ.get("PYTHONPATH")])))
    return subprocess.Popen([sys.executable, "-c", RUNNER, json.dumps(SCENE), str(root),
                             str(every)], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def _wait_for(proc: subprocess.Popen, root: Path, pattern: str) -> Path:
    deadline = time.monotonic() + 100
    while True:
        found = list(root.glob(pattern))
        if found or proc.poll() is not None or time.monotonic() > deadline:
            break
        time.sleep(0.005)
    assert found, f"no {pattern} appeared (exit {proc.poll()}): {proc.stderr.read()[-2000:]}"
    return found[0]


def _kill_after_first_checkpoint(root: Path) -> Path:
    proc = _start(root, EVERY)
    try:
        found = _wait_for(proc, root, f"agg-resume/*/{CHECKPOINT_FILE}")
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(30) == -signal.SIGKILL      # killed, not finished
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return found.parent


def test_sigterm_writes_a_checkpoint_and_the_resumed_run_is_bit_identical(tmp_path):
    # no periodic checkpoint (one per 10^6 steps): SIGTERM alone makes one, at the next
    # consistent point of the run loop, and the process ends with 143 (interrupted)
    straight = api.run(SCENE, tmp_path / "straight", checkpoint_every=None)
    proc = _start(tmp_path / "term", 10**6)
    try:
        # progress.log appears as the run loop starts; the signal is acted on at its first
        # callback (after the first chunk of steps)
        log = _wait_for(proc, tmp_path / "term", "agg-resume/*/progress.log")
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(60) == 128 + signal.SIGTERM, proc.stderr.read()[-2000:]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    case = log.parent
    assert json.loads((case / "result.json").read_text())["status"] == "interrupted"
    step = load(case / CHECKPOINT_FILE).step
    assert 0 < step < straight.steps and "SIGTERM" in log.read_text()
    resumed = api.run(SCENE, tmp_path / "term", checkpoint_every=None)
    assert resumed.info["resumed_from_step"] == step
    a, b = _final(straight), _final(resumed)
    for k in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"):
        assert np.array_equal(a[k], b[k]), k
    assert resumed.metrics["energy"] == straight.metrics["energy"]


def test_killed_run_resumes_bit_identical(tmp_path):
    straight = api.run(SCENE, tmp_path / "straight", checkpoint_every=None)
    assert straight.ok and straight.info["checkpoints_written"] == 0
    case = _kill_after_first_checkpoint(tmp_path / "killed")
    assert json.loads((case / "result.json").read_text())["status"] == "running"
    assert (case / ".lock").exists()                # left behind; its flock died with the process
    step = load(case / CHECKPOINT_FILE).step
    assert 0 < step < straight.steps
    half = case / f".{CHECKPOINT_FILE}.x1y2.tmp"     # as a kill during a checkpoint write leaves
    half.write_bytes(b"PK half a checkpoint")

    resumed = api.run(SCENE, tmp_path / "killed", checkpoint_every=None,
                      checkpoint_every_steps=EVERY)
    assert resumed.ok and resumed.case_id == straight.case_id
    assert resumed.info["sittings"] == 2 and resumed.info["resumed_from_step"] >= step
    assert resumed.steps == straight.steps
    a, b = _final(straight), _final(resumed)
    for k in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"):
        assert np.array_equal(a[k], b[k]), k
    assert resumed.metrics["energy"] == straight.metrics["energy"]
    for key in ("outcome", "largest_remnant_over_larger_aggregate", "fragments",
                "fragment_size_distribution", "convergence"):
        assert resumed.metrics[key] == straight.metrics[key], key
    # the samples before the kill came from the checkpoint, the rest from the second sitting
    for name in ("energy.csv", "remnant.csv", "trajectory.dump"):
        assert (case / name).read_bytes() == (straight.path / name).read_bytes(), name
    assert not (case / CHECKPOINT_FILE).exists()    # removed once the case finished
    assert not half.exists()
    assert "sitting 2 starts" in (case / "progress.log").read_text()


def test_force_starts_a_killed_case_over(tmp_path):
    case = _kill_after_first_checkpoint(tmp_path)
    res = api.run(SCENE, tmp_path, force=True, checkpoint_every=None)
    assert res.ok and res.info["sittings"] == 1 and res.info["resumed_from_step"] is None
    assert res.path == case


def test_a_damaged_checkpoint_is_reported(tmp_path):
    from orchestrator.errors import RunFailedError

    res = api.run(SCENE, tmp_path, checkpoint_every=None)
    (res.path / "result.json").write_text('{"status": "running"}')
    (res.path / CHECKPOINT_FILE).write_bytes(b"not a checkpoint")
    with pytest.raises(RunFailedError, match="--force"):
        api.run(SCENE, tmp_path, checkpoint_every=None)


def test_poll_interval_divides_the_sample_interval():
    assert poll_interval(72, 300) == 72                      # small runs: callbacks as before
    assert poll_interval(450, 512_000) == 6                  # ~4e6 grain-steps: 7 -> divisor 6
    assert poll_interval(449, 512_000) == 1                  # a prime: every step
    assert poll_interval(1000, 300, every_steps=300) == 250
    for s, n in ((450, 512_000), (1000, 300), (97, 10)):
        assert s % poll_interval(s, n) == 0


def test_checkpoint_policy():
    p = CheckpointPolicy(every_s=10.0, every_steps=None)
    assert not p.due(5, 9.9) and p.due(5, 10.0) and not p.due(0, 100.0)
    assert CheckpointPolicy(None, 100).due(100, 0.0)
    assert not CheckpointPolicy(None, None).enabled
    with pytest.raises(ValueError):
        CheckpointPolicy(every_s=0.0)


def test_case_lock_names_its_holder_and_dies_with_it(tmp_path):
    from orchestrator.errors import CaseBusyError
    from orchestrator.rundir import CaseLock

    code = ("import sys, time\nfrom pathlib import Path\nfrom orchestrator.rundir import CaseLock\n"
            "with CaseLock(Path(sys.argv[1])):\n    print('locked', flush=True)\n"
            "    time.sleep(60)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT),
                                                                     os.environ.get("PYTHONPATH")])))
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(CaseBusyError, match=f"pid {proc.pid}"):
            with CaseLock(tmp_path):
                pass
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    with CaseLock(tmp_path):          # the killed holder's lock file is there, and free
        assert (tmp_path / ".lock").read_text() == str(os.getpid())


def test_cli_checkpoint_flags(tmp_path):
    from click.testing import CliRunner

    from orchestrator.cli import cli

    scene = tmp_path / "agg.toml"
    scene.write_text('name = "agg-cli"\nkind = "aggregate"\n'
                     'effects = ["adhesion", "sliding", "rolling", "twisting"]\n'
                     '[aggregates]\nmaterial = "ice"\nradius = 1e-7\nsizes = [20, 20]\n'
                     'speed = 10.0\nduration_crossings = 0.5\nmin_duration_jkr_times = 20.0\n'
                     '[contact]\nmodel = "jkr"\n')
    # 1 ms: the whole run takes ~0.1 s, and faster kernels have brought it under the 50 ms
    # this test used to wait for (then only the final checkpoint was written)
    for every, written in (("0", 0), ("0.001", None)):
        out = tmp_path / f"runs{every}"
        res = CliRunner().invoke(cli, ["run", str(scene), "--out", str(out), "--json",
                                       "--checkpoint-every", every, "--no-progress"])
        assert res.exit_code == 0, res.output
        info = json.loads(res.output)["info"]
        if written is not None:
            assert info["checkpoints_written"] == written
        else:   # one at least 1 ms into the run, and the final one
            assert info["checkpoints_written"] >= 2


def test_resume_across_kernel_builds_is_flagged(tmp_path):
    # a checkpoint of another kernel build with the same layout restores, and the case says
    # that it is not bit-identical (carried to the end through later sittings)
    import numpy as np_

    from jkr_kernel.checkpoint import load as load_ck
    from jkr_kernel.checkpoint import save as save_ck

    case = _kill_after_first_checkpoint(tmp_path)
    ck = load_ck(case / CHECKPOINT_FILE)
    ck.meta["kernel"] = "jkr_kernel._generated_older_build"
    meta = {k: v for k, v in ck.meta.items() if k != "format"}
    save_ck(case / CHECKPOINT_FILE, ck.arrays, meta, ck.extra)
    res = api.run(SCENE, tmp_path, checkpoint_every=None, checkpoint_every_steps=EVERY)
    assert res.ok and res.info["sittings"] == 2
    assert any("not bit-identical" in w and "older_build" in w for w in res.warnings)
    assert np_.isfinite(res.metrics["energy"]["total"])
