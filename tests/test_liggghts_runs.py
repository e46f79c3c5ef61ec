"""End-to-end runs on the real LIGGGHTS: pair collisions against eq. 1, a small bed, faults."""
from __future__ import annotations

import json
import os
import re
import stat

import numpy as np
import pytest

from conftest import needs_liggghts
from orchestrator import api
from orchestrator.engines.liggghts.engine import LiggghtsEngine
from orchestrator.engines.liggghts.profile import LiggghtsProfile
from orchestrator.errors import (CaseBusyError, InputRejectedError, ProgramNotFoundError,
                                 RunFailedError)
from orchestrator.plan import make_plan
from orchestrator.rundir import CaseLock, case_dir
from orchestrator.scene import load_scene

pytestmark = needs_liggghts


@pytest.fixture(scope="module")
def bed_result(tmp_path_factory):
    from conftest import SMALL_BED
    root = tmp_path_factory.mktemp("runs")
    return api.run(SMALL_BED, root)


def test_elastic_pair_matches_hertz_contact_time(tmp_path, pair_scene):
    pair_scene["contact"]["restitution"] = 1.0
    res = api.run(pair_scene, tmp_path)
    m = res.metrics
    # e = 1: LIGGGHTS' damping vanishes, the Hertz force is conservative; velocity Verlet at
    # dt = tau/64 keeps the rebound speed to well below 0.1 %
    assert abs(m["restitution_normal"] - 1.0) < 1e-3
    # eq. 1's prefactor 2.87 is the analytic 2.868 rounded (-0.07 %); the crossing times are
    # interpolated between frames of every step: measured 0.99927; 3e-3
    assert m["contact_time_over_tau"] == pytest.approx(1.0, rel=3e-3, abs=0)


def test_damped_pair_reproduces_restitution(tmp_path, pair_scene):
    res = api.run(pair_scene, tmp_path)
    # LIGGGHTS' Hertz damping reproduces e independently of speed (docs/physics.md section 1); the
    # remaining error is the time discretisation of the dashpot, ~dt/tau = 1.6 % at most,
    # measured -0.58 % (0.49711); 1 %
    assert res.metrics["restitution_normal"] == pytest.approx(0.5, rel=0.01, abs=0)
    assert res.metrics["contact_time_over_tau"] > 1.0  # damping lengthens the contact


def test_rayleigh_time_agrees_with_liggghts_check(tmp_path, pair_scene):
    plan = make_plan(load_scene(pair_scene))
    pair_scene["time"] = {"dt": 0.15 * plan.timestep.t_rayleigh}
    res = api.run(pair_scene, tmp_path)
    warned = [float(m.group(1)) for w in res.warnings
              for m in [re.search(r"time-step is ([\d.]+) % of rayleigh time", w)] if m]
    assert warned, res.warnings
    # LIGGGHTS prints the percentage with 6 decimals; our t_R formula is the same one
    assert warned[0] / 100 == pytest.approx(res.timestep["dt_over_rayleigh"], rel=1e-5, abs=0)


def test_small_bed_settles_and_reports(bed_result):
    res = bed_result
    assert res.status == "finished" and res.engine == "liggghts"
    assert res.engine_version.startswith("LIGGGHTS-PUBLIC 3.8")
    m = res.metrics
    assert m["settled"] is True
    assert m["grains_inserted"] == 400
    # a 400-grain bed in a 12 mm box leaves ~26 grains in its bulk window: too few for a bulk
    # porosity (the minimum is 200), so it is missing with the reason, also among the warnings
    assert m["porosity"] is None and m["mean_coordination"] is None
    assert m["grains_in_window"] == m["support"]["porosity"]["grains"] < 200
    assert "grains in the bulk window, below the 200 minimum" in m["missing"]["porosity"]
    assert any("porosity" in w and "below the 200 minimum" in w for w in res.warnings)
    assert any(w.startswith("before the run: grains.count = 400") for w in res.warnings)
    # the whole-bed solid fraction of a poured packing (wall and surface layers included):
    # 0.5-0.64 even for a 400-grain bed
    assert 0.50 < m["solid_fraction_whole_bed"] < 0.64
    _bed_height_follows_from_count_area_and_porosity(res)
    data = json.loads((res.path / "result.json").read_text())
    for key in ("status", "engine", "engine_version", "wall_time_s", "dt_s", "dt_over_tau",
                "steps", "metrics", "warnings"):
        assert key in data
    assert data["dt_over_tau"] == pytest.approx(data["dt_s"] / data["timestep"]["tau_hertz"], rel=1e-12, abs=0)
    for name in ("scene.toml", "in.deck", "log.lammps", "screen.txt", "final.dump",
                 "bed.restart", "trajectory.dump"):
        assert (res.path / name).exists(), name


def _bed_height_follows_from_count_area_and_porosity(res) -> None:
    """Mass balance: N (4/3) pi r^3 = A H (1 - phi_xy), with phi_xy the porosity of the full
    cross-section (wall layers included) between 2 d above the floor and 2 d below the surface.

    The bed height is where the solid-fraction profile falls to half its bulk value, so the
    surface's smoothing cancels to first order; what is left is the looser floor layer (~r of
    excess porosity ~0.1: ~1 % of H) and the surface's asymmetry. Measured: 0.6 %; 3 %.
    """
    from conftest import SMALL_BED
    from orchestrator.post import metrics
    from orchestrator.post.dump_text import DumpReader
    g, c = SMALL_BED["grains"], SMALL_BED["container"]
    r, n = g["radius"], g["count"]
    area = (c["hi"][0] - c["lo"][0]) * (c["hi"][1] - c["lo"][1])
    h = res.metrics["bed_height_m"]
    with DumpReader(res.path / "final.dump") as reader:
        frame = reader[-1]
    lo = [c["lo"][0], c["lo"][1], c["lo"][2] + 4 * r]
    hi = [c["hi"][0], c["hi"][1], c["lo"][2] + h - 4 * r]
    phi_xy = float(metrics.porosity_in_window(frame.positions, frame["radius"], lo, hi))
    solid = n * 4.0 / 3.0 * np.pi * r**3
    print(f"\nbed: H = {h * 100:.3f} cm, from N, A and phi_xy = {phi_xy:.4f}: "
          f"{solid / (area * (1 - phi_xy)) * 100:.3f} cm")
    assert h == pytest.approx(solid / (area * (1.0 - phi_xy)), rel=0.03, abs=0)


def test_finished_case_is_not_rerun(bed_result):
    from conftest import SMALL_BED
    again = api.run(SMALL_BED, bed_result.path.parent.parent)
    assert again.reused and again.case_id == bed_result.case_id
    assert again.metrics == bed_result.metrics


def test_trajectory_has_empty_first_frame_and_settled_last(bed_result):
    from orchestrator.post.dump_text import DumpReader
    with DumpReader(bed_result.path / "trajectory.dump") as reader:
        counts = [f.n_atoms for f in reader]
    assert counts[0] == 0 and counts[-1] == 400


@pytest.mark.slow
def test_mpi_run_matches_serial(tmp_path, small_bed, bed_result):
    res = api.run(small_bed, tmp_path, np=2)
    assert res.status == "finished" and res.np == 2
    # a different domain decomposition changes the trajectory, not the packing statistics
    assert res.metrics["solid_fraction_whole_bed"] == pytest.approx(
        bed_result.metrics["solid_fraction_whole_bed"], abs=0.03)


def test_rejected_deck_names_error_and_line(tmp_path, pair_scene):
    plan = make_plan(load_scene(pair_scene))
    eng = LiggghtsEngine()
    eng.prepare(plan, tmp_path, "x")
    # an allowed command with an argument LIGGGHTS refuses (an unknown fix style would be
    # refused by the deck guard before LIGGGHTS runs: tests/test_hostile_inputs.py)
    deck = (tmp_path / "in.deck").read_text().replace("fix integrate all nve/sphere",
                                                       "fix integrate all nve/sphere bogus")
    (tmp_path / "in.deck").write_text(deck)
    eng._deck_text = deck
    with pytest.raises(InputRejectedError) as info:
        eng.execute(plan, tmp_path)
    err = info.value
    assert err.error_line.startswith("ERROR") and "nve/sphere" in err.error_line
    assert err.deck_line == "fix integrate all nve/sphere bogus"
    assert deck.splitlines()[err.deck_lineno - 1].strip() == err.deck_line


def _fake_binary(tmp_path, body: str) -> str:
    path = tmp_path / "fake-liggghts"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return str(path)


def test_crash_becomes_error_that_says_so(tmp_path, pair_scene):
    binary = _fake_binary(tmp_path, 'echo "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, fake)"\nkill -SEGV $$')
    plan = make_plan(load_scene(pair_scene))
    eng = LiggghtsEngine(LiggghtsProfile(binary=binary))
    work = tmp_path / "case"
    work.mkdir()
    eng.prepare(plan, work, "x")
    with pytest.raises(RunFailedError) as info:
        eng.execute(plan, work)
    assert "crashed" in str(info.value) and "SIGSEGV" in str(info.value)


def test_missing_program_explains_install(tmp_path, pair_scene, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ProgramNotFoundError, match="apt-get install"):
        api.run(pair_scene, tmp_path / "runs")
    assert not (tmp_path / "runs").exists()


def test_timeout_leaves_failed_status_and_reruns(tmp_path, small_bed):
    with pytest.raises(RunFailedError, match="timeout"):
        api.run(small_bed, tmp_path, timeout=1.0)
    [case] = list((tmp_path / "bed-test").iterdir())
    data = json.loads((case / "result.json").read_text())
    assert data["status"] == "failed" and "timeout" in data["error"]["message"]
    # killed before its end: no final state that a later reader could take for a result
    assert not (case / "final.dump").exists()
    assert not data.get("metrics")


def test_busy_case_is_refused(tmp_path, pair_scene):
    from orchestrator.api import case_id_of
    from orchestrator.plan import make_plan
    sc = load_scene(pair_scene)
    # the id api.run computes (canonical scene: fields added later are left out at default)
    directory = case_dir(tmp_path, sc.name, case_id_of(sc, make_plan(sc)))
    with CaseLock(directory):
        with pytest.raises(CaseBusyError):
            api.run(pair_scene, tmp_path)


@pytest.mark.slow
def test_frictionless_bed_settles_denser(tmp_path, small_bed):
    """mu = 0 packs towards random close packing, mu = 0.5 towards loose packing (docs/physics.md §2:
    porosity rises with friction). 1000 grains each; the gap measured on bed-quick (8000 grains)
    is 0.044 in porosity and 1.3 in coordination, so 0.015 and 0.5 leave room for the noise of
    a bulk window of ~270 grains (1200 grains: 1000 would leave ~195 in the window, below the
    200-grain minimum)."""
    small_bed["grains"]["count"] = 1200
    small_bed["container"]["hi"] = [0.02, 0.02, 0.09]
    rough = api.run(small_bed, tmp_path)
    smooth_scene = {**small_bed, "effects": ["gravity", "walls"],
                    "contact": {k: v for k, v in small_bed["contact"].items() if k != "friction"}}
    smooth = api.run(smooth_scene, tmp_path)
    assert smooth.metrics["porosity"] < rough.metrics["porosity"] - 0.015
    assert smooth.metrics["mean_coordination"] > rough.metrics["mean_coordination"] + 0.5


def test_grain_on_a_wall_matches_eq1_with_a_flat_rigid_body(tmp_path):
    """A flat wall is a body of infinite radius and mass: eq. 1 with R = r, M = m. Elastic:
    contact time within 3e-3 (the rounded prefactor, -0.07 %, and interpolated crossings;
    measured 0.999275); e = 0.5 within 1 % (LIGGGHTS' damping form reproduces e, up to
    ~dt/tau = 1.6 %; measured 0.49856)."""
    scene = load_scene("drop-quartz", ["contact.restitution=1.0"])
    elastic = api.run(scene, tmp_path)
    assert elastic.metrics["restitution_normal"] == pytest.approx(1.0, abs=1e-3)
    assert elastic.metrics["contact_time_over_tau"] == pytest.approx(1.0, rel=3e-3, abs=0)
    damped = api.run("drop-quartz", tmp_path)
    assert damped.metrics["restitution_normal"] == pytest.approx(0.5, rel=0.01, abs=0)
    deck = (damped.path / "in.deck").read_text()
    assert "wall/gran model hertz tangential no_history primitive type 2 zplane 0.0" in deck
    assert "fix gravity" not in deck
