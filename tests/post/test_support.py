"""Every metric states its support and is None, with a reason, below its minimum: the audit of
degenerate input (empty window, one grain, no ejecta, a projectile that never touches or
rebounds at once, fits without enough samples or with collinear columns, aggregates that never
touch, a single fragment, zero-atom frames)."""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from orchestrator.post import bed, crater, penetration
from orchestrator.post.dump_writer import DumpWriter
from orchestrator.post.dust import aggregate_metrics
from orchestrator.post.support import fit_problem, missing_warnings, set_missing

R = 1.0e-3  # grain radius, m
RHO_GRAIN = 2650.0
LO, HI, WALLS = [0.0, 0.0, 0.0], [0.03, 0.03, 0.1], ["floor", "x", "y"]


def lattice(nx: int, ny: int, nz: int, top_shift: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Simple cubic packing of touching grains of radius R from the floor; the top layer
    raised by ``top_shift`` (m)."""
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    x = np.column_stack([(2 * i.ravel() + 1) * R, (2 * j.ravel() + 1) * R, (2 * k.ravel() + 1) * R])
    x[k.ravel() == nz - 1, 2] += top_shift
    return x, np.full(len(x), R)


def test_lattice_bed_reports_porosity_with_its_support():
    x, r = lattice(15, 15, 12)
    m = bed.bed_metrics(x, r, LO, HI, WALLS)
    # the window spans whole lattice periods (22 mm x 22 mm x 16 mm), so the porosity is the
    # lattice's 1 - pi/6 up to the partial-volume quadrature (< 1e-10 relative)
    assert m["porosity"] == pytest.approx(1 - math.pi / 6, rel=1e-9, abs=1e-9)
    # every block of the 2 x 2 x 2 split also spans whole periods: no spread between them
    assert m["porosity_err"] == pytest.approx(0.0, abs=1e-9)
    assert m["mean_coordination"] == 6.0 and m["mean_coordination_err"] == 0.0
    sup = m["support"]["porosity"]
    assert sup["grains"] == m["grains_in_window"] == 11 * 11 * 8
    assert sup["window_height_d"] == pytest.approx(8.0, abs=1e-6)  # 16 mm of 2 mm grains
    assert sup["window_volume_m3"] == pytest.approx(0.022 * 0.022 * 0.016, rel=1e-6, abs=0)
    assert "missing" not in m
    assert m["solid_fraction_whole_bed"] == pytest.approx(math.pi / 6, rel=1e-6, abs=0)


def test_sliver_window_gives_no_porosity():
    """The reported case: the bulk window 10 um high (the top layer 10 um higher than a
    4-layer bed that leaves no window) holds no grain centre; it used to give 0.366."""
    x, r = lattice(15, 15, 4, top_shift=1e-5)
    m = bed.bed_metrics(x, r, LO, HI, WALLS)
    assert m["window_height_d"] < 0.01
    assert m["porosity"] is None and m["mean_coordination"] is None and m["solid_fraction"] is None
    assert "below the 1 d minimum" in m["missing"]["porosity"]
    assert any("porosity" in w and "1 d minimum" in w for w in missing_warnings(m))
    assert m["solid_fraction_whole_bed"] > 0.4  # still there, for the crater's bulk density


@pytest.mark.parametrize("layers", [1, 2, 4])
def test_bed_too_shallow_for_any_window(layers):
    x, r = lattice(15, 15, layers)
    m = bed.bed_metrics(x, r, LO, HI, WALLS)
    assert m["porosity"] is None and m["grains_in_window"] == 0
    # 4 layers leave a window of round-off height (1e-15 d): too thin rather than none
    assert "too shallow" in m["missing"]["porosity"] or "below the 1 d" in m["missing"]["porosity"]


def test_few_grains_in_the_window():
    x, r = lattice(6, 6, 10)  # 12 mm box: a 4 mm x 4 mm x 12 mm window, 24 grains
    m = bed.bed_metrics(x, r, [0, 0, 0], [0.012, 0.012, 0.1], WALLS)
    assert m["grains_in_window"] == 24 and m["porosity"] is None
    assert m["missing"]["mean_coordination"] == "24 grains in the bulk window, below the 200 minimum"


def test_one_grain_and_no_grain():
    one = bed.bed_metrics(np.array([[0.015, 0.015, R]]), np.array([R]), LO, HI, WALLS)
    assert one["porosity"] is None and one["grains"] == 1 and "missing" in one
    none = bed.bed_metrics(np.empty((0, 3)), np.empty(0), LO, HI, WALLS)
    assert none["porosity"] is None and none["missing"]["porosity"] == "no grains in the bed"
    assert none["bed_height_m"] == 0.0


def test_zero_atom_final_frame(tmp_path):
    path = tmp_path / "final.dump"
    empty = {k: np.zeros(0) for k in ("x", "y", "z", "radius")}
    with DumpWriter(path) as w:
        w.write_frame(0, (LO, HI), {"id": np.zeros(0, dtype=np.int64), **empty})
    scene = SimpleNamespace(container=SimpleNamespace(lo=LO, hi=HI, walls=WALLS))
    m = bed.analyse_final(path, scene)
    assert m["porosity"] is None and m["missing"]["porosity"] == "no grains in the bed"


def test_subwindow_error_of_a_jittered_lattice_is_positive_and_small():
    rng = np.random.default_rng(3)
    x, r = lattice(15, 15, 12)
    x = x + rng.normal(0.0, 0.05 * R, x.shape)  # jitter: the blocks no longer agree exactly
    s = bed.porosity_support(x, r, np.array([0.004, 0.004, 0.004]), np.array([0.026, 0.026, 0.02]))
    # the porosity moves by O(jitter/r) = 5 % of its value at most, the error is a fraction of it
    assert s["porosity"] == pytest.approx(1 - math.pi / 6, abs=0.02)
    assert 0.0 < s["porosity_err"] < 0.01


# ------------------------------------------------------------------------------------ fits

def test_fit_with_fewer_samples_than_parameters():
    assert fit_problem(np.ones((2, 3))) == "2 samples for 3 fit parameters (need at least 4)"


def test_fit_with_collinear_columns():
    v = np.linspace(1.0, 2.0, 50)
    assert "collinear" in fit_problem(np.column_stack([v, 2 * v, np.ones_like(v)]))
    # a single speed: v^2, v and 1 are the same column up to a factor
    assert "collinear" in penetration.drag_fit_problem(np.full(50, 3.0), 1500.0, 1e-4)
    assert "zero for every sample" in fit_problem(np.column_stack([v, np.zeros_like(v)]))
    assert fit_problem(np.column_stack([v**2, v, np.ones_like(v)])) is None


def test_drag_fit_needs_its_minimum_samples():
    v = np.linspace(1.0, 5.0, penetration.MIN_FIT_SAMPLES - 1)
    assert "below the minimum of 10" in penetration.drag_fit_problem(v, 1500.0, 1e-4)
    assert penetration.drag_fit_problem(np.linspace(1.0, 5.0, 40), 1500.0, 1e-4) is None


# ----------------------------------------------------------------------------- penetration

MASS = 0.01  # projectile mass, kg
G = 9.81


def _bed_dir(tmp_path, solid_fraction=None):
    d = tmp_path / "bed"
    d.mkdir()
    (d / "result.json").write_text(json.dumps({"metrics": {
        "solid_fraction": solid_fraction, "solid_fraction_whole_bed": 0.57,
        "missing": {} if solid_fraction else {"solid_fraction": "too few grains"}}}))
    with DumpWriter(d / "final.dump") as w:
        w.write_frame(0, (LO, HI), {"id": np.array([1]), "x": np.array([0.01]),
                                    "y": np.array([0.01]), "z": np.array([R]),
                                    "radius": np.array([R]),
                                    "mass": np.array([RHO_GRAIN * 4 / 3 * math.pi * R**3])})
    return d


def _penetration_scene(speed=2.0):
    return SimpleNamespace(
        projectile=SimpleNamespace(radius=5e-3, speed=speed),
        gravity=SimpleNamespace(direction=[0.0, 0.0, -1.0], magnitude=G),
        has=lambda effect: effect == "gravity",
        penetration=SimpleNamespace(fit_from_depth=0.5), seed=1)


def _write_track(case, z, vz, fz_contact):
    n = len(z)
    rows = np.column_stack([np.arange(n) * 10, np.zeros(n), np.zeros(n), z, np.zeros(n),
                            np.zeros(n), vz, np.zeros(n), np.zeros(n),
                            np.asarray(fz_contact) - MASS * G])
    np.savetxt(case / "projectile.txt", rows)


def _analyse(tmp_path, z, vz, fz):
    case = tmp_path / "case"
    case.mkdir()
    _write_track(case, z, vz, fz)
    context = SimpleNamespace(projectile=SimpleNamespace(mass=MASS))  # the deck context's field
    return penetration.analyse_penetration(case, _bed_dir(tmp_path), _penetration_scene(),
                                           context, 1e-5)


def test_projectile_that_never_touches(tmp_path):
    n = 50
    z = 0.05 - 0.001 * np.arange(n)
    m = _analyse(tmp_path, z, np.full(n, -2.0), np.zeros(n))
    assert m["drag_coefficient"] is None and m["samples_in_fit"] == 0
    assert m["missing"]["drag_coefficient"] == "the projectile never touched the bed"
    assert missing_warnings(m) and "never touched" in missing_warnings(m)[0]


def test_projectile_that_rebounds_at_once(tmp_path):
    n = 40
    vz = np.where(np.arange(n) < 21, -2.0, 1.0)  # moving up from the second record in contact
    z = 0.05 + np.cumsum(vz) * 1e-4
    fz = np.where(np.arange(n) >= 20, 5.0, 0.0)
    m = _analyse(tmp_path, z, vz, fz)
    assert m["drag_coefficient"] is None and m["samples_in_fit"] < penetration.MIN_FIT_SAMPLES
    assert "stopped moving into the bed 1 records after first contact" in m["missing"]["drag_coefficient"]
    assert m["support"]["drag_coefficient"]["bulk_density_from"] == "whole bed"


def test_penetration_without_a_record(tmp_path):
    case = tmp_path / "case"
    case.mkdir()
    m = penetration.analyse_penetration(case, _bed_dir(tmp_path), _penetration_scene(),
                                        SimpleNamespace(projectile=SimpleNamespace(mass=MASS)), 1e-5)
    assert m["max_depth_m"] is None and "no projectile record" in m["missing"]["drag_coefficient"]


def test_pooled_fit_of_collinear_runs_is_missing():
    series = [(np.full(30, 2.0), np.full(30, 1.0)), (np.full(30, 2.0), np.full(30, 1.1))]
    fit = penetration.pooled_drag_fit(series, 1500.0, 1e-4)
    assert "drag_coefficient" not in fit and "collinear" in fit["missing"]["drag_coefficient"]


# --------------------------------------------------------------------------------- craters

def test_crater_support_reasons():
    out: dict = {}
    crater._crater_support(out, {"radius": 0.0, "reaches_edge": False}, 2e-3, 0.02, 5)
    assert out["crater_radius_m"] is None and out["missing"]["crater_radius_m"] == \
        "no depression below the initial surface"
    out = {}
    crater._crater_support(out, {"radius": 0.019, "reaches_edge": True}, 2e-3, 0.02, 5)
    assert "lower bound" in out["missing"]["crater_radius_m"] and out["crater_volume_m3"] is None
    out = {}
    crater._crater_support(out, {"radius": 3e-3, "reaches_edge": False}, 2e-3, 0.02, 5)
    assert out["support"]["crater_radius_m"]["rings"] == pytest.approx(1.5, rel=1e-12, abs=0)
    assert "below the 2 rings" in out["missing"]["crater_radius_m"]
    out = {"crater_radius_m": 0.01}
    crater._crater_support(out, {"radius": 0.01, "reaches_edge": False}, 2e-3, 0.02, 5)
    assert out["crater_radius_m"] == 0.01 and "missing" not in out


def test_no_ejecta_and_too_few_ejecta():
    out: dict = {}
    crater._ejecta_support(out, 0, None, None, np.array([]))
    assert out["missing"]["ejecta_slope"] == "no ejecta"
    assert out["support"]["ejecta_slope"]["ejecta_grains"] == 0
    out = {}
    crater._ejecta_support(out, 5, None, None, np.ones(5))
    assert "5 ejecta grains, below the 20" in out["missing"]["ejecta_slope"]
    assert crater._middle_slope(np.ones(5), np.ones(5)) == (None, None)


def test_impact_with_only_zero_atom_frames(tmp_path):
    bed_dir = _bed_dir(tmp_path, solid_fraction=0.6)
    case = tmp_path / "impact"
    case.mkdir()
    empty = {k: np.zeros(0) for k in ("x", "y", "z", "vx", "vy", "vz", "radius")}
    for name in ("trajectory.dump", "ejecta.dump"):
        with DumpWriter(case / name) as w:
            for step in (0, 100):
                w.write_frame(step, (LO, HI), {"id": np.zeros(0, dtype=np.int64), **empty})
    scene = SimpleNamespace(gravity=SimpleNamespace(magnitude=G))
    bed_scene = SimpleNamespace(container=SimpleNamespace(lo=LO, hi=HI, walls=WALLS))
    ctx = SimpleNamespace(impact_centre=[0.015, 0.015],
                          projectile=SimpleNamespace(id=2, mass=MASS), surface_z=None)
    m = crater.analyse_impact(case, bed_dir, scene, bed_scene, ctx, 1e-5)
    assert m["crater_frames"] == 0 and m["frames_without_atoms"] == 2
    assert m["crater_radius_m"] is None and "no trajectory frame" in m["missing"]["crater_radius_m"]
    ej = crater.find_ejecta(case / "ejecta.dump", np.zeros((3, 3)), LO, 0.01, (0.015, 0.015), 2)
    assert len(ej["id"]) == 0


def test_bulk_density_falls_back_on_the_whole_bed(tmp_path):
    phi, source = crater.bed_solid_fraction(_bed_dir(tmp_path))
    assert (phi, source) == (0.57, "whole bed")
    (tmp_path / "bed" / "result.json").write_text(json.dumps({"metrics": {"solid_fraction": None}}))
    with pytest.raises(ValueError, match="solid_fraction is missing"):
        crater.bed_solid_fraction(tmp_path / "bed")


# ------------------------------------------------------------------------------------ dust

def _dust(tmp_path, x, contacts, labels):
    state = {"positions": np.asarray(x, float), "velocities": np.zeros((len(x), 3)),
             "contacts": np.asarray(contacts, dtype=np.int64).ravel()}
    from orchestrator.post.dust_outcome import RemnantHistory

    history = RemnantHistory(np.asarray(labels), 1, 1e-9)  # the start state is the final one
    history.sample({"step": 0, **state, "contacts": np.asarray(contacts, dtype=np.int64)})
    return aggregate_metrics(state, np.asarray(labels), 1e-6, None, {"total": 0.0}, tmp_path, [],
                             history)


def test_aggregates_that_never_touch(tmp_path):
    x = [[0, 0, 0], [2e-6, 0, 0], [1e-4, 0, 0], [1.02e-4, 0, 0]]
    m = _dust(tmp_path, x, [[1, 2], [3, 4]], [0, 0, 1, 1])
    assert m["fragments"] == 2
    assert m["support"]["largest_remnant_mass_fraction"] == {"grains": 4, "fragments": 2}
    assert m["final_relative_speed_m_s"] == 0.0


def test_single_fragment(tmp_path):
    x = [[0, 0, 0], [2e-6, 0, 0], [4e-6, 0, 0], [6e-6, 0, 0]]
    m = _dust(tmp_path, x, [[1, 2], [2, 3], [3, 4]], [0, 0, 1, 1])
    assert m["fragments"] == 1 and m["final_relative_speed_m_s"] is None
    assert "single fragment" in m["missing"]["final_relative_speed_m_s"]


def test_single_grains_apart(tmp_path):
    m = _dust(tmp_path, [[0, 0, 0], [1e-4, 0, 0]], np.zeros((0, 2)), [0, 1])
    assert m["largest_filling_factor"] is None and "one grain" in m["missing"]["largest_filling_factor"]


def test_missing_warnings_group_metrics_by_reason():
    out: dict = {}
    set_missing(out, "why", "a", "b")
    set_missing(out, "other", "c")
    assert missing_warnings(out) == ["a, b not reported: why", "c not reported: other"]
    assert missing_warnings({}) == []


# ------------------------------------------------------------------------------------ horn

def test_horn_recovery_states_its_grains_and_none_launched(tmp_path):
    from orchestrator.post.horn import analyse_horn

    (tmp_path / "launch.json").write_text(json.dumps({"id": [], "x_m": [], "speed_m_s": [],
                                                      "mass_kg": 1e-6}))
    m = analyse_horn(tmp_path)
    assert m["recovered_mass_fraction"] is None and "no grain" in m["missing"]["recovered_mass_fraction"]
    (tmp_path / "launch.json").write_text(json.dumps({"id": [1, 2, 3, 4], "x_m": [1, 2, 3, 4],
                                                      "speed_m_s": [1, 2, 3, 4], "mass_kg": 1e-6}))
    with DumpWriter(tmp_path / "catcher.dump") as w:
        w.write_frame(0, (LO, HI), {"id": np.array([3]), "x": np.zeros(1), "y": np.zeros(1),
                                    "z": np.zeros(1)})
    m = analyse_horn(tmp_path)
    assert m["recovered_mass_fraction"] == 0.25 and m["support"]["recovered_mass_fraction"]["grains"] == 4
    assert m["recovered_mass_fraction_err"] == pytest.approx(math.sqrt(0.25 * 0.75 / 4), rel=1e-12, abs=0)


# ------------------------------------------------------------------------------------ pair

def test_pair_trajectory_of_zero_atom_frames(tmp_path):
    from orchestrator.post.pair import analyse_trajectory, collision_warnings

    empty = {k: np.zeros(0) for k in ("x", "y", "z", "vx", "vy", "vz", "radius")}
    with DumpWriter(tmp_path / "t.dump") as w:
        for step in (0, 10):
            w.write_frame(step, (LO, HI), {"id": np.zeros(0, dtype=np.int64), **empty})
    m = analyse_trajectory(tmp_path / "t.dump", 1e-7, 1e-5, None)
    assert "both grains" in m["missing"]["restitution_normal"]
    assert collision_warnings(m) == []  # not "never touched": it was never measured
    assert missing_warnings(m) == ["restitution_normal, contact_time_s not reported: no "
                                   "trajectory frame holds both grains"]
