"""Campaigns on the real LIGGGHTS: local pool vs Dask, dependent steps, failures, kill -9, sharing."""
from __future__ import annotations

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import PAIR, SMALL_BED, needs_liggghts
from orchestrator.campaign import (CampaignBusyError, campaign_status, load_campaign, read_table,
                                   run_campaign)
from orchestrator.campaign.folder import CampaignLock, campaign_folder
from orchestrator.rundir import read_result

pytestmark = needs_liggghts
REPO = Path(__file__).resolve().parents[2]
#: columns that legitimately differ between two runs of the same cases
VOLATILE = ["wall_time_s", "case_time_s", "started_at", "finished_at", "worker", "run_dir", "reused"]


@pytest.fixture
def tmp_path():
    """A private temporary directory: pytest's numbered ones are pruned by other pytest
    sessions running at the same time, which would delete a campaign under its feet."""
    d = Path(tempfile.mkdtemp(prefix="campaign-test-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orchestrator", "campaign", *args],
                          capture_output=True, text=True, cwd=REPO, timeout=120, **kw)


def two_step(name: str = "two", first=(0.5, 0.8), speeds=(2.0,)) -> dict:
    return {"name": name, "steps": [
        {"name": "first", "scene": copy.deepcopy(PAIR),
         "grid": {"contact.restitution": list(first)}},
        {"name": "second", "scene": copy.deepcopy(PAIR),
         "set": {"contact.restitution": "${steps.first.metrics.restitution_normal}"},
         "grid": {"pair.speed": list(speeds)}}]}


@pytest.mark.slow
def test_local_pool_and_dask_give_identical_tables(tmp_path):
    from distributed import LocalCluster

    camp = two_step()
    local = run_campaign(camp, tmp_path / "local", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, local_directory=str(tmp_path / "dask")) as cluster:
        dask = run_campaign(camp, tmp_path / "dask", scheduler=cluster.scheduler_address,
                            progress=False)
    assert len(local) == 4 and set(local["status"]) == {"finished"}
    assert not dask["reused"].any()  # really computed on the cluster, not reused
    workers = {w.split(":")[1] for w in dask["worker"]}
    assert str(os.getpid()) not in workers
    pd.testing.assert_frame_equal(local.drop(columns=VOLATILE), dask.drop(columns=VOLATILE))
    # the files say the same as the returned frame
    on_disk = read_table(campaign_folder(tmp_path / "dask", "two"))
    assert on_disk["case_id"].tolist() == dask["case_id"].tolist()


@pytest.mark.slow
def test_dependent_steps_share_the_earlier_case_and_rerun_reuses(tmp_path, capsys):
    camp = two_step("dep", first=(0.8,), speeds=(0.5, 2.0))
    table = run_campaign(camp, tmp_path, workers=2, progress=True)
    bar = capsys.readouterr().err
    assert "dep: 100%" in bar and "3/3" in bar and "failed=0" in bar
    first = table[table["step"] == "first"].iloc[0]
    second = table[table["step"] == "second"]
    assert len(second) == 2 and set(table["status"]) == {"finished"}
    assert (second["upstream.first"] == first["case_id"]).all()
    # the measured restitution of the first case is the input of every second case, exactly
    assert (second["contact.restitution"] == first["metric.restitution_normal"]).all()
    folder = campaign_folder(tmp_path, "dep")
    log = (folder / "campaign.log").read_text()
    assert log.count(f"first:0 {first['case_id']} finished") == 1
    started = {cid: read_result(Path(d))["started_at"] for cid, d in zip(table["case_id"], table["run_dir"])}

    again = run_campaign(load_campaign(camp), tmp_path, workers=1, progress=False)
    assert again["reused"].all()
    assert again["case_id"].tolist() == table["case_id"].tolist()
    assert {cid: read_result(Path(d))["started_at"] for cid, d in
            zip(again["case_id"], again["run_dir"])} == started

    st = cli("status", str(folder))
    assert st.returncode == 0 and "3 cases: 3 done, 0 running, 0 failed, 0 pending" in st.stdout
    rep = cli("report", str(folder))
    assert rep.returncode == 0, rep.stderr
    text = (folder / "report.md").read_text()
    assert "3 cases: 3 finished" in text and first["case_id"] in text
    # step 'first' has a single case: no curve to draw there
    assert sorted(p.name for p in (folder / "figures").iterdir()) == [
        "case_table.png", "metric_vs_param-second.png"]


def test_a_failing_case_does_not_stop_the_others(tmp_path):
    # a per-case timeout of 5 s: the middle case asks for ~135 million steps (dt = 1e-6 t_R,
    # minutes of LIGGGHTS) and is killed at the first check after 5 s; the others take ~0.5 s
    camp = {"name": "fails", "steps": [
        {"name": "a", "scene": copy.deepcopy(PAIR), "timeout": 5.0,
         "zip": {"time.rayleigh_fraction": [0.1, 1e-6, 0.1], "output.dump_every": [1, 100000, 1],
                 "contact.restitution": [0.5, 0.5, 0.7]}},
        {"name": "b", "scene": copy.deepcopy(PAIR),
         "set": {"contact.restitution": "${steps.a.metrics.restitution_normal}",
                 "pair.speed": 2.0}}]}
    table = run_campaign(camp, tmp_path, workers=2, progress=False)
    a, b = table[table["step"] == "a"], table[table["step"] == "b"]
    assert a["status"].tolist() == ["finished", "failed", "finished"]
    bad = a.iloc[1]
    assert "RunFailedError" in bad["error"] and "timeout of 5 s" in bad["error"]
    assert isinstance(bad["log_tail"], str) and len(bad["log_tail"].splitlines()) >= 10  # screen.txt
    assert b["status"].tolist() == ["finished", "skipped", "finished"]
    assert "failed" in b.iloc[1]["error"]
    st = campaign_status(campaign_folder(tmp_path, "fails"))
    assert st.counts == {"done": 4, "running": 0, "failed": 1, "pending": 0, "skipped": 1}
    assert "timeout" in st.format()
    assert "FAILED a:1" in (campaign_folder(tmp_path, "fails") / "campaign.log").read_text()


def _states(root: Path) -> dict[str, str]:
    out = {}
    for res in root.glob("bed-test/*/result.json"):
        data = read_result(res.parent)
        if data:
            out[res.parent.name] = data["status"]
    return out


def _engine_processes_under(root: Path) -> list[int]:
    """Pids whose working directory is under ``root`` (LIGGGHTS runs in its case directory)."""
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if str(Path(os.readlink(proc / "cwd"))).startswith(str(root)):
                    pids.append(int(proc.name))
            except OSError:
                continue
    return pids


def test_sigterm_stops_the_running_case_and_starts_no_other(tmp_path):
    """SIGTERM to the driver: its running case ends ``interrupted``, its engine stops, and the
    case the pool had already queued for the worker never starts."""
    proc, path, root, argv = _start_four_bed_campaign(tmp_path, "term")
    try:
        deadline = time.monotonic() + 90
        while "running" not in _states(root).values():
            assert time.monotonic() < deadline and proc.poll() is None
            time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) != 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    time.sleep(3.0)  # a wrongly started next case would have written its result.json by now
    states = _states(root)
    assert list(states.values()).count("interrupted") == 1, states
    assert set(states.values()) <= {"finished", "interrupted"}, states
    assert not _engine_processes_under(root)


def _start_four_bed_campaign(tmp_path: Path, name: str):
    """A 4-case campaign of 150-grain beds started in its own session, one worker."""
    import tomli_w

    bed = copy.deepcopy(SMALL_BED)
    bed["grains"]["count"] = 150
    bed["container"]["hi"] = [0.008, 0.008, 0.1]
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps({"name": name, "scene": bed,
                                   "grid": {"contact.restitution": [0.3, 0.5, 0.7, 0.9]}}))
    root = tmp_path / "runs"
    argv = [sys.executable, "-m", "orchestrator", "campaign", "run", str(path), "--workers", "1",
            "--out", str(root), "--no-progress"]
    proc = subprocess.Popen(argv, cwd=REPO, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    return proc, path, root, argv


@pytest.mark.slow
def test_kill_9_and_resume(tmp_path):
    proc, path, root, argv = _start_four_bed_campaign(tmp_path, "kill")
    deadline = time.monotonic() + 90
    folder = campaign_folder(root, "kill")
    reads = 0
    try:
        while time.monotonic() < deadline:
            if (folder / "results.h5").exists():  # readable while the campaign rewrites it
                assert len(read_table(folder)) == 4
                assert len(pd.read_csv(folder / "results.csv")) == 4
                reads += 1
            states = list(_states(root).values())
            if "finished" in states and "running" in states:
                break
            assert proc.poll() is None, "the campaign ended before it could be killed"
            time.sleep(0.02)
        else:
            pytest.fail(f"no finished + running case within 90 s: {_states(root)}")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = {cid: read_result(root / "bed-test" / cid) for cid in _states(root)}
    finished = {cid: r["started_at"] for cid, r in before.items() if r["status"] == "finished"}
    killed = [cid for cid, r in before.items() if r["status"] == "running"]
    assert finished and killed and reads > 0
    # LIGGGHTS runs in its own session and outlives kill -9 of the campaign; let it end
    for _ in range(300):
        if not _engine_processes_under(root):
            break
        time.sleep(0.1)
    for _ in range(100):  # the killed worker's exit is asynchronous
        st = campaign_status(path, root)
        if st.counts["running"] == 0:
            break
        time.sleep(0.1)
    assert st.counts["done"] == len(finished) and st.counts["running"] == 0
    assert any(c.detail.startswith("interrupted") for c in st.cases if c.case_id in killed)

    again = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stdout + again.stderr
    table = read_table(campaign_folder(root, "kill"))
    assert len(table) == 4 and set(table["status"]) == {"finished"}
    for cid, started in finished.items():
        assert read_result(root / "bed-test" / cid)["started_at"] == started
        assert table.set_index("case_id").loc[cid, "reused"]
    for cid in killed:
        assert not table.set_index("case_id").loc[cid, "reused"]
    assert campaign_status(path, root).complete


@pytest.mark.slow
def test_two_campaigns_share_a_root_without_corruption(tmp_path):
    import tomli_w

    tomls = []
    for name, values in (("a", [0.3, 0.5, 0.7]), ("b", [0.7, 0.5, 0.9])):
        camp = {"name": name, "scene": copy.deepcopy(PAIR), "grid": {"contact.restitution": values}}
        tomls.append(tmp_path / f"{name}.toml")
        tomls[-1].write_text(tomli_w.dumps(camp))
    root = tmp_path / "runs"
    procs = [subprocess.Popen([sys.executable, "-m", "orchestrator", "campaign", "run", str(t),
                               "--out", str(root), "--no-progress"], cwd=REPO,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for t in tomls]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    ta, tb = (read_table(campaign_folder(root, n)) for n in "ab")
    assert set(ta["status"]) == set(tb["status"]) == {"finished"}
    shared = set(ta["case_id"]) & set(tb["case_id"])
    assert len(shared) == 2
    ea = ta.set_index("case_id")["metric.restitution_normal"]
    eb = tb.set_index("case_id")["metric.restitution_normal"]
    for cid in shared:
        assert ea[cid] == eb[cid]
    assert len(list((root / "pair-test").iterdir())) == 4  # 3 + 3 - 2 shared
    # a later campaign under the same root reuses what the others finished
    later = run_campaign({"name": "c", "scene": copy.deepcopy(PAIR),
                          "grid": {"contact.restitution": [0.3, 0.9]}}, root, progress=False)
    assert later["reused"].all() and set(later["status"]) == {"finished"}
    # the same campaign twice at once: the second refuses
    with CampaignLock(campaign_folder(root, "a")):
        with pytest.raises(CampaignBusyError, match="being run by another process"):
            run_campaign(load_campaign(tomls[0]), root, progress=False)


def test_a_rerun_campaign_lists_its_finished_cases_before_reaching_them(tmp_path):
    """A campaign that gained a case in front of finished ones shows those as finished from its
    first table on (before this, they read 'pending' until the run reached them)."""
    from orchestrator.campaign.expand import expand_nodes
    from orchestrator.campaign.runner import CampaignRun

    first = {"name": "grow", "steps": [{"name": "s", "scene": copy.deepcopy(PAIR),
                                         "grid": {"contact.restitution": [0.5]}}]}
    done = run_campaign(first, tmp_path, progress=False)
    assert done["status"].tolist() == ["finished"]
    grown = copy.deepcopy(first)
    grown["steps"][0]["grid"]["contact.restitution"] = [0.8, 0.5]
    camp = load_campaign(grown)
    folder = campaign_folder(tmp_path, "grow")
    state = CampaignRun(camp, expand_nodes(camp), tmp_path, folder, 1, None, False)
    try:
        rows = {r["contact.restitution"]: r for r in state.rows()}
    finally:
        state.close()
    assert rows[0.8]["status"] == "pending"
    assert rows[0.5]["status"] == "finished"
    assert rows[0.5]["case_id"] == done["case_id"].iloc[0]
    assert rows[0.5]["metric.restitution_normal"] == pytest.approx(
        done["metric.restitution_normal"].iloc[0], rel=0, abs=0)


def test_the_table_is_rewritten_from_the_run_root_without_running(tmp_path):
    """`campaign table`: a campaign whose cases another campaign ran gets its table from the
    run root, and nothing runs (the pending case stays pending)."""
    from orchestrator.campaign import refresh_table

    other = {"name": "other", "steps": [{"name": "s", "scene": copy.deepcopy(PAIR),
                                          "grid": {"contact.restitution": [0.5]}}]}
    done = run_campaign(other, tmp_path, progress=False)
    mine = copy.deepcopy(other)
    mine["name"] = "mine"
    mine["steps"][0]["grid"]["contact.restitution"] = [0.8, 0.5]
    table = refresh_table(mine, tmp_path)
    assert table["status"].tolist() == ["pending", "finished"]
    assert table["case_id"].iloc[1] == done["case_id"].iloc[0]
    on_disk = read_table(campaign_folder(tmp_path, "mine"))
    assert on_disk["status"].tolist() == ["pending", "finished"]
    pending = table["case_id"].iloc[0]
    assert not any(pending in p.name for p in (tmp_path / PAIR["name"]).iterdir())
    # the command line takes a campaign file
    import tomli_w

    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(mine))
    out = cli("table", str(path), "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    assert "2 cases: 1 finished, 1 pending" in out.stdout
    # while the campaign runs elsewhere, the table is left to that run
    with CampaignLock(campaign_folder(tmp_path, "mine")):
        assert refresh_table(mine, tmp_path) is None
