"""Every preset renders exactly its golden files, and no deck carries an effect it did not ask for.

The golden files are what ``render`` wrote before the last intended change; regenerate them
with ``python -m tests.golden.regen`` (tests/golden/README.md).
"""
from __future__ import annotations

import difflib
import json
import re

import pytest

from golden.regen import GOLDEN, VARIANTS, preset_names, render_preset, stored_form
from orchestrator.scene.loader import load_scene
from orchestrator.scene.model import EFFECTS, KERNEL_EFFECTS

#: Presets whose render takes tens of seconds (dust-paper generates and places 2 x 256,000
#: grains and digests a 59 MB initial dump, ~30 s on the loaded 2-core machine).
SLOW = {"dust-paper"}
NAMES = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in preset_names()]

#: The deck commands each LIGGGHTS effect renders (a regular expression on a command line);
#: None for the effects only the JKR kernel implements (no LIGGGHTS deck has them: the
#: deck guard refuses them).
DECK_SIGNATURES: dict[str, str | None] = {
    "gravity": r"^fix \S+ all gravity ",
    "walls": r"^fix \S+ all wall/gran .* primitive ",
    "friction": r"tangential history",
    "rolling_resistance": r"rolling_friction|coefficientRollingFriction",
    "cohesion": r"cohesion sjkr|cohesionEnergyDensity",
    "adhesion": None,
    "sliding": None,
    "rolling": None,
    "twisting": None,
    "normal_damping": None,
}
#: The kernel set-up flag of each kernel effect in ``kernel.json`` (off: false or null).
KERNEL_FLAGS = {"rolling": "rolling", "sliding": "sliding", "twisting": "twisting",
                "normal_damping": "normal_damping"}


def _commands(deck: str) -> list[str]:
    return [ln.strip() for ln in deck.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def _rendered(name: str) -> dict[str, str]:
    return dict(stored_form(f, t) for f, t in render_preset(name).items())


@pytest.mark.parametrize("name", NAMES)
def test_render_matches_golden(name):
    folder = GOLDEN / name
    assert folder.is_dir(), f"no golden files for {name}: run python -m tests.golden.regen {name}"
    expected = {p.name: p.read_text() for p in folder.iterdir()}
    got = _rendered(name)
    assert sorted(got) == sorted(expected), f"{name}: rendered files differ from the golden set"
    for fname, text in expected.items():
        if got[fname] != text:
            diff = difflib.unified_diff(text.splitlines(), got[fname].splitlines(),
                                        f"golden/{name}/{fname}", f"rendered/{name}/{fname}",
                                        lineterm="", n=2)
            pytest.fail(f"{name}/{fname} differs from its golden copy:\n"
                        + "\n".join(list(diff)[:80]))


def test_every_effect_has_a_signature():
    assert set(DECK_SIGNATURES) == set(EFFECTS)
    assert {e for e, sig in DECK_SIGNATURES.items() if sig is None} <= KERNEL_EFFECTS


@pytest.mark.parametrize("name", NAMES)
def test_deck_has_only_the_effects_asked_for(name):
    preset, overrides, _ = VARIANTS.get(name, (name, [], 1))
    scene = load_scene(preset, overrides)
    files = render_preset(name)
    if "in.deck" in files:
        cmds = _commands(files["in.deck"])
        for effect, sig in DECK_SIGNATURES.items():
            if sig is None or scene.has(effect):
                continue
            hits = [c for c in cmds if re.search(sig, c)]
            assert not hits, f"{name}: effect '{effect}' not asked for, but rendered: {hits[:3]}"
        for effect in scene.effects:  # and what is asked for is there
            sig = DECK_SIGNATURES[effect]
            if sig is not None and effect != "walls":  # the horn's walls are its mesh
                assert any(re.search(sig, c) for c in cmds), f"{name}: '{effect}' not rendered"
    else:
        effects = json.loads(files["kernel.json"])["effects"]
        flags = dict(KERNEL_FLAGS)
        if effects["hertz_mode"]:  # Hertz mode: the kernel's sliding spring is Coulomb friction
            flags["friction"] = flags.pop("sliding")
        for effect, flag in flags.items():
            if not scene.has(effect):
                assert effects[flag] in (False, None), f"{name}: kernel '{flag}' is on"
