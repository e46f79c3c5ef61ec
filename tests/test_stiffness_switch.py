"""Switching the grains' stiffness between a settled bed and the impact started from it.

The bound (orchestrator/physics/stiffness_switch.py) is checked against hand-computed Hertz
energies, then against LIGGGHTS itself: a bed poured at softening 1e-4 is stiffened 10x under a
projectile that is still in free flight, and the kinetic energy the bed gains must stay below
the bound.  A switch to real stiffness is refused at set-up with the energy it would inject.
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import tomli_w

from conftest import SMALL_BED, needs_liggghts
from orchestrator import api
from orchestrator.engines.liggghts.logparse import parse_thermo
from orchestrator.errors import SceneError
from orchestrator.physics.contact_time import effective_modulus
from orchestrator.physics.stiffness_switch import (hertz_energy, stored_elastic_energy,
                                                   switch_energy_bound)
from orchestrator.post.track import read_track
from orchestrator.scene import load_scene
from orchestrator.scene.materials import library

E, NU = 1.0e8, 0.2


def test_pair_and_floor_energy_match_hertz():
    r = 1e-3
    d_pair, d_floor = 2e-6, 1e-6
    x = np.array([[0.005, 0.005, 0.010], [0.005, 0.005, 0.010 + 2 * r - d_pair],
                  [0.02, 0.02, r - d_floor]])
    u = stored_elastic_energy(x, np.full(3, r), E, NU, [0, 0, 0], [0.03, 0.03, 0.1],
                              [False, False, False], ["floor"], E, NU)
    e_star = effective_modulus(E, NU, E, NU)
    expected = 8 / 15 * e_star * (math.sqrt(r / 2) * d_pair**2.5 + math.sqrt(r) * d_floor**2.5)
    assert u == pytest.approx(expected, rel=1e-12, abs=0)


def test_periodic_image_contact_counts_once_and_side_walls_when_present():
    r, d = 1e-3, 3e-6
    x = np.array([[r - d / 2, 0.01, 0.01], [0.02 - r + d / 2, 0.01, 0.01]])
    periodic = stored_elastic_energy(x, np.full(2, r), E, NU, [0, 0, 0], [0.02, 0.02, 0.02],
                                     [True, True, False], [], E, NU)
    e_star = effective_modulus(E, NU, E, NU)
    assert periodic == pytest.approx(8 / 15 * e_star * math.sqrt(r / 2) * d**2.5, rel=1e-9, abs=0)
    walled = stored_elastic_energy(x, np.full(2, r), E, NU, [0, 0, 0], [0.02, 0.02, 0.02],
                                   [False, False, False], ["x"], E, NU)
    assert walled == pytest.approx(2 * float(hertz_energy(e_star, r, np.array([d / 2]))[0]),
                                   rel=1e-9, abs=0)


def test_bound_grows_with_the_switch_both_ways():
    assert switch_energy_bound(1.0, 1e-3, 1e-3) == 0.0
    assert switch_energy_bound(1.0, 1e-3, 1e-2) == pytest.approx(9.0, rel=1e-12, abs=0)
    assert switch_energy_bound(1.0, 1e-2, 1e-3) == pytest.approx(2.5 * (10 ** (2 / 3) - 1), rel=1e-12, abs=0)
    assert switch_energy_bound(1.0, 1e-3, 1.0) > switch_energy_bound(1.0, 1e-3, 1e-1)


def test_switch_without_opt_in_is_refused_before_anything_runs(tmp_path):
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(SMALL_BED))
    with pytest.raises(SceneError) as err:
        load_scene(_penetration(str(path), softening=1e-3, opt_in=False))
    assert err.value.fields == ["contact.softening"]
    assert "allow_stiffness_switch" in str(err.value)


def test_projectile_softening_needs_its_own_material(tmp_path):
    path = tmp_path / "bed.toml"
    path.write_text(tomli_w.dumps(SMALL_BED))
    scene = _penetration(str(path), softening=1e-4, opt_in=False)
    scene["projectile"].update(material="quartz", softening=1.0)
    with pytest.raises(SceneError) as err:
        load_scene(scene)
    assert err.value.fields == ["projectile.softening"]


def _penetration(bed_path: str, softening: float, opt_in: bool = True) -> dict:
    """A 2 mm steel sphere fired from 15 radii at 5 m/s: ~6 ms of free flight."""
    return {
        "name": "switch-test", "kind": "penetration", "effects": ["gravity", "walls", "friction"],
        "bed": {"scene": bed_path, "allow_stiffness_switch": opt_in},
        "projectile": {"material": "steel", "radius": 2e-3, "speed": 5.0, "gap": 15.0},
        "contact": {"restitution": 0.5, "friction": 0.5, "softening": softening},
        "penetration": {"min_time": 0.004, "max_time": 0.004, "check_every": 500,
                        "track_every": 20},
        "output": {"thermo_every": 20},
    }


@pytest.fixture(scope="module")
def soft_bed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("switch")
    bed = copy.deepcopy(SMALL_BED)
    bed["name"] = "bed-for-switch"
    path = tmp / "bed.toml"
    path.write_text(tomli_w.dumps(bed))
    api.run(bed, tmp / "runs")
    return tmp, str(path)


@needs_liggghts
def test_stiffening_injects_less_than_the_bound(soft_bed):
    tmp, path = soft_bed
    res = api.run(_penetration(path, softening=1e-3), tmp / "runs")
    note = next(n for n in res.notes if "stiffness switched" in n)
    bound = float(note.split("<=")[1].split("J")[0])
    th = parse_thermo((res.path / "log.lammps").read_text())
    track = read_track(res.path / "projectile.txt")
    m_p = 4 / 3 * math.pi * 2e-3**3 * library()["steel"].density
    ke_p = dict(zip(track["step"].astype(int),
                    0.5 * m_p * (track["vx"]**2 + track["vy"]**2 + track["vz"]**2)))
    col = th.columns.index
    ke_bed = [row[col("ke_trans")] + row[col("ke_rot")] - ke_p[int(row[col("Step")])]
              for row in th.rows if int(row[col("Step")]) in ke_p]
    assert len(ke_bed) > 20
    assert min(track["z"]) > 0.0  # never reached the bed in this window (free flight)
    # injected energy: the bed's kinetic energy after the switch (it was at rest to 1e-9 J/grain)
    print(f"bed KE after the switch: {max(ke_bed):.3g} J, bound {bound:.3g} J")
    assert 0.0 < max(ke_bed) <= bound
    assert max(ke_bed) > 1e-3 * bound  # the bound is not vacuous: it is within 3 decades


@needs_liggghts
def test_switch_to_real_stiffness_is_refused_with_the_energy(soft_bed):
    tmp, path = soft_bed
    with pytest.raises(SceneError) as err:
        api.run({**_penetration(path, softening=1.0), "name": "switch-refused"}, tmp / "runs")
    msg = str(err.value)
    assert err.value.fields == ["contact.softening"] and "can inject" in msg and "limit 0.01" in msg
    assert not (tmp / "runs" / "switch-refused").exists()  # refused before its directory
