"""Hard cases on the LIGGGHTS side that must stay numerically stable, or be refused clearly.

* a 300 m/s projectile into a small real-stiffness bed at the default dt: no NaN, no lost
  atoms, and the kinetic energy never exceeds what the impact and gravity can supply;
* impossible starts (overlapping pair, over-full bed, horn layer that does not fit): refused
  with the field, before a run directory exists;
* a bed prepared with softened grains cannot be hit with real stiffness: refused, naming
  the softening;
* a user dt above the guard: TimeStepError naming time.dt and the bound;
* a NaN inside the engine: the case fails (never 'finished') naming the step and the grains;
* a collision at dt = 5 tau (allowed on purpose) is not reported clean: it warns or fails.
"""
from __future__ import annotations

import copy
import json
import math
import re

import numpy as np
import pytest
import tomli_w

from conftest import PAIR, SMALL_BED, needs_liggghts
from orchestrator import api
from orchestrator.engines.liggghts.logparse import parse_thermo
from orchestrator.errors import RunFailedError, SceneError, TimeStepError
from orchestrator.plan import make_plan
from orchestrator.post.dump_text import DumpReader
from orchestrator.scene import load_scene

#: Energy tolerance of the 300 m/s impact, as a fraction of the available energy.  The pair
#: dt map (orchestrator/accuracy/README.md) puts the integration error of one Hertz contact at
#: the default dt below 0.5 % of its energy, and every contact here also dissipates
#: (e = 0.5, friction 0.5), so kinetic energy cannot legitimately rise above the impact energy
#: plus the gravitational energy released; 1 % leaves room for the thermo's 6-digit print and
#: for summing many contacts, while an instability multiplies the energy by orders of magnitude.
ENERGY_TOLERANCE = 0.01
G = 9.81
_NONFINITE = re.compile(r"(?<![\w.])[-+]?(nan|inf)(?![\w.])", re.IGNORECASE)


# --- a 300 m/s projectile into a small real-stiffness bed -------------------------------------

def _real_bed() -> dict:
    """~250 quartz grains (r = 1 mm) at real stiffness (E = 95.5 GPa), dt at the Hertz bound
    of the pour (3x the Rayleigh-capped default, to pour in seconds)."""
    bed = copy.deepcopy(SMALL_BED)
    bed.update(name="bed-real-stiffness", seed=3)
    bed["grains"].update(count=250, insertion_speed=1.0)
    bed["container"]["hi"] = [0.012, 0.012, 0.06]
    bed["contact"]["softening"] = 1.0
    bed["settle"].update(min_time=0.04, max_time=0.2, check_every=2000, ke_threshold=1e-8)
    bed["output"] = {"thermo_every": 2000}
    tau = make_plan(load_scene(bed)).timestep.tau_hertz
    bed["time"] = {"dt": 0.05 * tau}
    return bed


def _fast_impact(bed_path: str) -> dict:
    """A 2 mm quartz sphere at 300 m/s, real stiffness (overlaps stay ~0.2 r at 300 m/s; a
    softened 1e-2 bed would let grains overlap by more than a radius), default dt."""
    return {
        "name": "impact-300", "kind": "impact", "effects": ["gravity", "walls", "friction"],
        "bed": {"scene": bed_path},
        "projectile": {"material": "quartz", "radius": 2e-3, "speed": 300.0, "gap": 0.5},
        "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1.0},
        "crater": {"check_every": 1000, "min_time": 5e-4, "max_time": 2e-3, "ke_fraction": 1e-3,
                   "ejecta_every": 500, "profile_every": 5000},
        "output": {"thermo_every": 50},
    }


@pytest.fixture(scope="module")
def fast_impact(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("impact300")
    bed_path = tmp / "bed.toml"
    bed_path.write_text(tomli_w.dumps(_real_bed()))
    scene = _fast_impact(str(bed_path))
    return api.run(scene, tmp / "runs"), scene


def _releasable_gravitational_energy(res) -> float:
    """The most gravitational energy the impact can release, J: every grain and the projectile
    dropping from where it was at step 0 onto the floor (z = 0)."""
    from orchestrator.scene.materials import library

    rho = library()["quartz"].density  # grains and projectile
    with DumpReader(res.path / "trajectory.dump") as reader:
        f0 = reader[0]
    assert f0.timestep == 0
    r, z = f0["radius"], f0.positions[:, 2]
    return float(np.sum(4.0 / 3.0 * math.pi * r**3 * rho * G * (z - r)))


@needs_liggghts
def test_300_m_s_impact_has_no_nan_and_no_lost_atoms(fast_impact):
    res, _ = fast_impact
    assert res.status == "finished"
    # the default rule, not a user dt: dt = min(0.05 tau_Hertz, 0.1 t_Rayleigh)
    ts = res.timestep
    assert ts["user_dt"] is False and (ts["hertz_fraction"], ts["rayleigh_fraction"]) == (0.05, 0.1)
    assert res.dt_over_tau == pytest.approx(min(0.05, 0.1 * ts["t_rayleigh"] / ts["tau_hertz"]),
                                            rel=1e-12, abs=0)
    assert res.info["lost_atoms"] == 0
    assert not any("lost" in w.lower() for w in res.warnings), res.warnings
    text = (res.path / "final.dump").read_text()
    assert not _NONFINITE.search(text.split("ITEM: ATOMS", 1)[1])
    with DumpReader(res.path / "final.dump") as reader:
        f = reader[-1]
    assert len(f) == 251  # every grain and the projectile are still there
    for col in ("x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"):
        assert np.all(np.isfinite(f[col])), col
    assert not any("dangerous" in w for w in res.warnings), res.warnings


@needs_liggghts
def test_300_m_s_impact_never_creates_kinetic_energy(fast_impact):
    res, scene = fast_impact
    th = parse_thermo((res.path / "log.lammps").read_text())
    steps = np.array([row[th.columns.index("Step")] for row in th.rows])
    ke = np.array([row[th.columns.index("ke_trans")] + row[th.columns.index("ke_rot")]
                   for row in th.rows])
    assert np.all(np.isfinite(ke)) and len(ke) > 20
    from orchestrator.scene.materials import library

    pe_max = _releasable_gravitational_energy(res)
    mp = 4.0 / 3.0 * math.pi * scene["projectile"]["radius"] ** 3 * library()["quartz"].density
    e_imp = 0.5 * mp * scene["projectile"]["speed"] ** 2
    ke0 = float(ke[steps == steps.min()][0])
    # the bed is at rest: KE(0) is the impact's, up to the settled grains' residual motion and
    # the thermo output's 6 digits (measured 6.2e-7); 1e-5
    assert ke0 == pytest.approx(e_imp, rel=1e-5, abs=0)
    available = ke0 + pe_max
    assert pe_max < 1e-3 * e_imp  # gravity is a small term at 300 m/s
    assert ke.max() <= available * (1.0 + ENERGY_TOLERANCE), (ke.max(), available)
    # the impact did something: the projectile lost most of its energy into the bed
    assert ke[-1] < 0.5 * e_imp


# --- impossible starts are refused before anything runs ---------------------------------------

@pytest.mark.parametrize("gap", [-0.5, 0.0])
def test_overlapping_pair_is_refused(gap, tmp_path):
    d = copy.deepcopy(PAIR)
    d["pair"]["gap"] = gap
    with pytest.raises(SceneError) as err:
        api.run(d, tmp_path)
    assert "pair.gap" in err.value.fields
    assert not any(tmp_path.iterdir())


def test_pair_that_cannot_meet_is_refused(tmp_path):
    d = copy.deepcopy(PAIR)
    d["pair"]["impact_parameter"] = 2.5e-3
    with pytest.raises(SceneError, match="pair.impact_parameter"):
        api.run(d, tmp_path)


@needs_liggghts
def test_pair_starting_a_hair_apart_is_fine(tmp_path):
    d = copy.deepcopy(PAIR)
    d["pair"]["gap"] = 1e-9  # the closest start the model allows: one step from contact
    res = api.run(d, tmp_path)
    # LIGGGHTS' dashpot at dt = tau/64: measured -0.58 % from a normal start; 1 %
    assert res.metrics["complete"] and res.metrics["restitution_normal"] == pytest.approx(0.5, rel=0.01, abs=0)


def test_overfull_bed_is_refused_before_a_run_directory(tmp_path):
    d = copy.deepcopy(SMALL_BED)
    d["grains"]["count"] = 20000  # 20,000 grains cannot be poured into a 1.2 cm x 1.2 cm x 10 cm box
    with pytest.raises(SceneError) as err:
        api.run(d, tmp_path)
    assert "container.hi[2]" in err.value.fields and "solid fraction" in str(err.value)
    assert not any(tmp_path.iterdir())


def test_bed_box_smaller_than_its_grains_is_refused(tmp_path):
    d = copy.deepcopy(SMALL_BED)
    d["container"]["hi"] = [0.003, 0.012, 0.1]
    with pytest.raises(SceneError, match=r"container.hi\[0\].*two grain diameters"):
        api.run(d, tmp_path)


def test_horn_layer_that_does_not_fit_is_refused(tmp_path):
    with pytest.raises(SceneError) as err:
        load_scene("horn-quick", ["grains.count=100000"])
    assert "grains.count" in err.value.fields and "one layer" in str(err.value)


# --- softened bed, real-stiffness impact --------------------------------------------------------

def test_switching_a_softened_bed_to_real_stiffness_is_refused(tmp_path):
    bed = copy.deepcopy(SMALL_BED)  # softening 1e-4
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(bed))
    impact = _fast_impact(str(path))  # real stiffness
    with pytest.raises(SceneError) as err:
        api.run(impact, tmp_path / "runs")
    assert "contact.softening" in err.value.fields
    msg = str(err.value)
    assert "softening" in msg and "0.0001" in msg and "same softening" in msg
    assert not (tmp_path / "runs").exists()  # refused before the bed ran


# --- dt above the guard -------------------------------------------------------------------------

def test_dt_above_the_guard_is_refused_with_the_bound(tmp_path):
    d = copy.deepcopy(PAIR)
    tau = make_plan(load_scene(d)).timestep.tau_hertz
    d["time"] = {"dt": 0.2 * tau}
    with pytest.raises(TimeStepError) as err:
        api.run(d, tmp_path)
    assert err.value.fields == ["time.dt"]
    msg = str(err.value)
    assert f"{0.05 * tau:.4g} s" in msg and "tau_Hertz" in msg and "allow_large_dt" in msg
    assert not any(tmp_path.iterdir())
    # just below the bound is accepted
    d["time"] = {"dt": 0.049 * tau}
    assert make_plan(load_scene(d)).timestep.dt == pytest.approx(0.049 * tau, rel=1e-12, abs=0)


def test_dt_above_the_guard_of_an_impact_is_refused(tmp_path):
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(_real_bed()))
    impact = _fast_impact(str(path))
    impact["time"] = {"dt": 1e-6}
    with pytest.raises(TimeStepError, match=r"time.dt = 1e-06: above the stability bound"):
        api.run(impact, tmp_path / "runs")
    assert not (tmp_path / "runs").exists()  # refused before its bed ran


# --- a NaN inside the engine --------------------------------------------------------------------

def _nan_pair() -> dict:
    """Grain 2 lands exactly on grain 1's centre in its first step (every number a power of
    two, so x2 - v dt is exactly 0): the contact normal is 0/0 and LIGGGHTS' forces, then
    velocities and positions of both grains, become NaN at step 1."""
    r = 2.0**-10  # m
    d = copy.deepcopy(PAIR)
    d["name"] = "pair-nan"
    d["pair"].update(radius=r, gap=0.5, speed=3072.0, duration_contact_times=50.0)
    d["time"] = {"dt": 2.0**-20, "allow_large_dt": True}  # 3 r / 3072 m/s
    return d


@needs_liggghts
def test_nan_in_the_engine_fails_the_case(tmp_path):
    with pytest.raises(RunFailedError) as err:
        api.run(_nan_pair(), tmp_path)
    case = next((tmp_path / "pair-nan").iterdir())
    res = api.Result.from_dict(json.loads((case / "result.json").read_text()))
    assert res.status == "failed" and not res.metrics  # never 'finished' with NaN metrics
    assert res.error["type"] == "RunFailedError"
    # LIGGGHTS dumped the NaN at step 1 (both grains) before it crashed
    traj = case / "trajectory.dump"
    frames = traj.read_text().split("ITEM: TIMESTEP")
    assert not _NONFINITE.search(frames[1]) and _NONFINITE.search(frames[2])
    assert "crashed" in str(err.value) or "nan" in str(err.value).lower()


@needs_liggghts
def test_nan_in_the_engine_is_named_with_step_and_grains(tmp_path):
    with pytest.raises(RunFailedError) as err:
        api.run(_nan_pair(), tmp_path)
    msg = str(err.value).lower()
    assert "nan" in msg and "step 1" in msg and re.search(r"grains? .*\b1\b.*\b2\b", msg)


@needs_liggghts
def test_energy_creating_collision_is_not_reported_clean(tmp_path):
    d = copy.deepcopy(PAIR)
    tau = make_plan(load_scene(d)).timestep.tau_hertz
    d["time"] = {"dt": 5.0 * tau, "allow_large_dt": True}
    # at dt = 5 tau LIGGGHTS 3.8 finishes the run (measured: e = 261, the grains jump through
    # each other's overlap in one step); the run must then carry the warning that names it
    res = api.run(d, tmp_path)
    assert res.status == "finished"
    e = res.metrics["restitution_normal"]
    assert math.isfinite(e) and e > 1.0
    flagged = [w for w in res.warnings if "created energy" in w]
    assert len(flagged) == 1 and f"restitution {e:.4g} > 1" in flagged[0], res.warnings
