"""Rendered decks contain the commands for the effects a scene calls for, and nothing else."""
from __future__ import annotations

import copy
import re

import jinja2
import pytest

from orchestrator.engines.liggghts.render import environment, num, render_deck
from orchestrator.plan import make_plan
from orchestrator.scene import load_scene


def deck_of(data) -> str:
    plan = make_plan(load_scene(data))
    return render_deck(plan, "testcase").text


def commands(deck: str) -> list[str]:
    """Deck lines that are commands (comments and blanks removed)."""
    return [ln.strip() for ln in deck.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def has(deck: str, pattern: str) -> bool:
    return any(re.search(pattern, c) for c in commands(deck))


def test_bed_renders_exactly_its_effects(small_bed):
    deck = deck_of(small_bed)
    assert has(deck, r"^fix gravity all gravity 9\.81 vector 0\.0 0\.0 -1\.0$")
    assert has(deck, r"wall/gran .* zplane 0\.0$")
    assert has(deck, r"^pair_style gran model hertz tangential history$")
    assert has(deck, r"coefficientFriction peratomtypepair 1 0\.5$")
    for absent in ("cohesion", "rolling_friction", "RollingFriction", "cohesionEnergyDensity",
                   "hard_particles", "create_atoms"):
        assert not has(deck, absent), absent


def test_pair_has_no_gravity_walls_or_insertion(pair_scene):
    deck = deck_of(pair_scene)
    for absent in ("gravity", "wall/gran", "insert/", "particletemplate", "cohesion",
                   "rolling_friction", "tangential history"):
        assert not has(deck, absent), absent
    assert has(deck, r"^pair_style gran model hertz tangential no_history$")
    assert has(deck, r"coefficientFriction peratomtypepair 2 0\.0 0\.0 0\.0 0\.0$") or \
        has(deck, r"coefficientFriction peratomtypepair 1 0\.0$")


def test_frictionless_bed_has_no_friction():
    deck = deck_of("bed-quick-frictionless")
    assert has(deck, r"tangential no_history")
    assert not has(deck, r"tangential history")
    assert has(deck, r"coefficientFriction peratomtypepair 1 0\.0$")


def test_cohesion_and_rolling_rendered_when_asked(small_bed):
    small_bed["effects"] += ["cohesion", "rolling_resistance"]
    small_bed["contact"].update(cohesion_energy_density=5.0e4, rolling_friction=0.2)
    deck = deck_of(small_bed)
    assert has(deck, r"^pair_style gran model hertz tangential history cohesion sjkr rolling_friction cdt$")
    assert has(deck, r"cohesionEnergyDensity peratomtypepair 1 50000\.0$")
    assert has(deck, r"coefficientRollingFriction peratomtypepair 1 0\.2$")
    walls = [c for c in commands(deck) if "wall/gran" in c]
    assert walls and all("cohesion sjkr rolling_friction cdt" in w for w in walls)


@pytest.mark.parametrize("softening,hard", [(1.0e9 / 9.55e10 * 0.999, False),
                                            (1.0e9 / 9.55e10 * 1.001, True), (1.0, True)])
def test_hard_particles_exactly_above_1e9(small_bed, softening, hard):
    small_bed["contact"]["softening"] = softening
    small_bed["time"] = {"dt": 1e-8}
    assert has(deck_of(small_bed), r"^hard_particles yes$") is hard


@pytest.mark.parametrize("softening,soft", [(5.0e6 / 9.55e10 * 1.001, False),
                                            (5.0e6 / 9.55e10 * 0.999, True)])
def test_soft_particles_exactly_below_5e6(small_bed, softening, soft):
    small_bed["contact"]["softening"] = softening
    assert has(deck_of(small_bed), r"^soft_particles yes$") is soft


def test_wall_material_gets_its_own_type_and_pair_values(small_bed):
    small_bed["container"]["wall_material"] = "steel"
    small_bed["contact"]["pairs"] = [{"between": ["quartz", "steel"], "restitution": 0.9, "friction": 0.1}]
    deck = deck_of(small_bed)
    assert has(deck, r"^create_box 2 domain$")
    assert has(deck, r"coefficientRestitution peratomtypepair 2 0\.5 0\.9 0\.9 0\.5$")
    assert has(deck, r"coefficientFriction peratomtypepair 2 0\.5 0\.1 0\.1 0\.5$")
    assert all(" type 2 " in c for c in commands(deck) if "wall/gran" in c)


def test_numbers_keep_full_precision(small_bed):
    plan = make_plan(load_scene(small_bed))
    deck = render_deck(plan, "x").text
    dt = float(re.search(r"^timestep (\S+)$", deck, re.M).group(1))
    assert dt == plan.timestep.dt  # bit-for-bit
    assert num(0.1 + 0.2) == "0.30000000000000004"
    assert num(3) == "3"
    with pytest.raises(ValueError):
        num(float("nan"))
    with pytest.raises(TypeError):
        num(True)


def test_strict_undefined():
    env = environment()
    with pytest.raises(jinja2.UndefinedError):
        env.from_string("timestep {{ dt | num }}").render()


def test_size_distribution_uses_number_fractions_and_distinct_prime_seeds(small_bed):
    del small_bed["grains"]["radius"]
    small_bed["grains"]["distribution"] = [{"radius": 1.0e-3, "fraction": 0.3},
                                           {"radius": 0.8e-3, "fraction": 0.7}]
    deck = deck_of(small_bed)
    assert has(deck, r"particledistribution/discrete/numberbased \d+ 2 tmpl1 0\.3 tmpl2 0\.7$")
    seeds = [int(s) for s in re.findall(r"(?:sphere|numberbased|seed) (\d+)", deck)]
    assert len(seeds) == 4 and len(set(seeds)) == 4
    assert all(s > 10000 and all(s % p for p in range(2, int(s**0.5) + 1)) for s in seeds)


def test_time_check_fix_is_rendered(small_bed):
    assert has(deck_of(small_bed), r"^fix check_dt all check/timestep/gran \d+ ")


def test_render_is_deterministic(small_bed):
    assert deck_of(copy.deepcopy(small_bed)) == deck_of(small_bed)
