"""Input validation happens in Python, before any compiled code runs."""
from __future__ import annotations

import numpy as np
import pytest

from jkr_kernel import (Effects, Material, OverlapError, Simulation, TimeStepError, jkr_time,
                        max_dt, recommended_dt)


@pytest.mark.parametrize("field,value,match", [
    ("radius", 0.0, "radius"), ("radius", -1e-7, "radius"), ("density", 0.0, "density"),
    ("youngs_modulus", -5.0, "youngs_modulus"), ("poisson", 0.5, "poisson"),
    ("poisson", -1.0, "poisson"), ("surface_energy", -0.1, "surface_energy"),
    ("xi_crit", 0.0, "xi_crit"), ("radius", float("nan"), "radius"), ("density", "x", "density"),
])
def test_material_validation(field, value, match):
    kw = dict(radius=1e-7, density=1000.0, youngs_modulus=7e9, poisson=0.25, surface_energy=0.1)
    kw[field] = value
    with pytest.raises(ValueError, match=f"Material.{match}"):
        Material(**kw)


def test_effects_validation(ice):
    with pytest.raises(ValueError, match="normal_damping"):
        Effects(normal_damping=-1)
    with pytest.raises(ValueError, match="restitution"):
        Effects(restitution=1.5)
    with pytest.raises(ValueError, match="friction"):
        Effects(friction=-0.1)
    hertz_mat = Material(radius=1e-3, density=2650, youngs_modulus=5e7, poisson=0.25,
                         surface_energy=0.0)
    with pytest.raises(ValueError, match="rolling"):
        Effects().resolve_hertz(hertz_mat)                 # rolling has no Hertz counterpart
    with pytest.raises(ValueError, match="hertz_mode"):
        Effects.normal_only().__class__(rolling=False, sliding=False, twisting=False,
                                        hertz_mode=False).resolve_hertz(hertz_mat)
    with pytest.raises(ValueError, match="restitution"):
        Effects(restitution=0.5).resolve_hertz(ice)


def test_simulation_input_validation(ice):
    r = ice.radius
    x = np.array([[0.0, 0, 0], [3 * r, 0, 0]])
    dt = recommended_dt(ice)
    with pytest.raises(ValueError, match="positions: shape"):
        Simulation(np.zeros((3, 2)), None, None, ice, dt=dt)
    with pytest.raises(ValueError, match="velocities: shape"):
        Simulation(x, np.zeros((3, 3)), None, ice, dt=dt)
    with pytest.raises(ValueError, match="row 1 is not finite"):
        Simulation(np.array([[0.0, 0, 0], [np.nan, 0, 0]]), None, None, ice, dt=dt)
    with pytest.raises(ValueError, match="ids"):
        Simulation(x, None, None, ice, dt=dt, ids=[1, 1])
    with pytest.raises(ValueError, match="material"):
        Simulation(x, None, None, "ice", dt=dt)
    with pytest.raises(ValueError, match="gravity"):
        Simulation(x, None, None, ice, dt=dt, gravity=[0, 1])


def test_overlap_is_refused_with_grains_and_amount(ice):
    r = ice.radius
    x = np.array([[0.0, 0, 0], [2 * r - 3 * ice.delta_0, 0, 0], [10 * r, 0, 0]])
    with pytest.raises(OverlapError) as err:
        Simulation(x, None, None, ice, dt=recommended_dt(ice), ids=[7, 8, 9])
    msg = str(err.value)
    assert "(7, 8)" in msg and "3 delta_0" in msg
    assert err.value.pairs[0][:2] == (7, 8)
    assert err.value.pairs[0][2] == pytest.approx(3 * ice.delta_0, rel=1e-6, abs=0)
    # up to delta_0 (the equilibrium compression) is accepted by default
    Simulation(x + np.array([[0, 0, 0], [2 * ice.delta_0, 0, 0], [0, 0, 0]]), None, None, ice,
               dt=recommended_dt(ice))


def test_time_step_bound(ice):
    tc = jkr_time(ice)
    assert tc == pytest.approx(np.sqrt(ice.mass * ice.delta_c / ice.f_c), rel=1e-12, abs=0)
    bound = max_dt(ice, Effects())
    assert bound <= 0.1 * tc and bound <= 0.05 * 2 * np.pi * np.sqrt(ice.mass / ice.k_slide)
    assert recommended_dt(ice) == pytest.approx(0.02 * tc, rel=1e-12, abs=0)
    r = ice.radius
    x = np.array([[0.0, 0, 0], [3 * r, 0, 0]])
    with pytest.raises(TimeStepError, match="allow_large_dt"):
        Simulation(x, None, None, ice, dt=1.01 * bound)
    sim = Simulation(x, None, None, ice, dt=1.01 * bound, allow_large_dt=True)
    assert sim.dt == pytest.approx(1.01 * bound, rel=1e-12, abs=0)
    assert sim.max_dt() == pytest.approx(bound, rel=1e-12, abs=0) and sim.jkr_time() == pytest.approx(tc, rel=1e-12, abs=0)
