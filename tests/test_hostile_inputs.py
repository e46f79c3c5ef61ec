"""Scene and campaign files are untrusted: hostile strings are refused before anything runs.

Each hostile input tries to make LIGGGHTS (or the shell) create a sentinel file.  The input
must be refused with exit 2 and a message naming the field; the sentinel must not exist and
no run directory may be left behind.  A second group checks the deck guard directly: values
and decks that slip past the model (built without validation) are still refused.
"""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import tomli_w
from click.testing import CliRunner

from orchestrator.cli import cli
from orchestrator.engines.liggghts import deck_guard
from orchestrator.errors import SceneError
from orchestrator.scene.loader import load_scene, preset_path, read_toml

SENTINEL = "SENTINEL_RAN"
PAIR = read_toml(preset_path("pair-quartz"))
IMPACT = read_toml(preset_path("impact-quick"))
HORN = read_toml(preset_path("horn-quick"))
BED = read_toml(preset_path("bed-quick"))
QUARTZ = {"density": 2650.0, "youngs_modulus": 9.55e10, "poisson_ratio": 0.08}


def _with(base: dict, path: str, value: object) -> dict:
    data = copy.deepcopy(base)
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return data


def _material_key(key: str) -> dict:
    """A scene material whose key smuggles a line into the deck."""
    data = _with(PAIR, "materials", {key: QUARTZ})
    data["pair"]["material"] = key
    return data


def _cmd(sentinel: Path) -> str:
    return f"shell touch {sentinel}"


# (id, builder(sentinel) -> scene dict, field the message must name)
HOSTILE_SCENES = [
    ("material-key-newline", lambda s: _material_key(f"ev\n{_cmd(s)}"), "materials"),
    ("material-key-cr", lambda s: _material_key(f"ev\r{_cmd(s)}"), "materials"),
    ("material-key-ampersand", lambda s: _material_key("ev&"), "materials"),
    ("material-key-v-variable", lambda s: _material_key("v_ke_grain"), "materials"),
    ("material-key-bell", lambda s: _material_key("ev\x07"), "materials"),
    ("pair-material-newline", lambda s: _with(PAIR, "pair.material", f"quartz\n{_cmd(s)}"),
     "pair.material"),
    ("pair-material-shell-subst", lambda s: _with(PAIR, "pair.material", f"$(touch {s})"),
     "pair.material"),
    ("pair-other-material-liggghts-var", lambda s: _with(PAIR, "pair.other_material",
                                                           "${ke_grain}"), "pair.other_material"),
    ("name-liggghts-immediate", lambda s: _with(PAIR, "name", "x$(step)"), "name"),
    ("name-hash-comment", lambda s: _with(PAIR, "name", "pair#x"), "name"),
    ("name-traversal", lambda s: _with(PAIR, "name", "../../escape"), "name"),
    ("name-very-long", lambda s: _with(PAIR, "name", "a" * 5000), "name"),
    ("name-bidi-override", lambda s: _with(PAIR, "name", "pair\u202eztrauq"), "name"),
    ("description-newline", lambda s: _with(PAIR, "description", f"x\n{_cmd(s)}"),
     "description"),
    ("description-shell-subst", lambda s: _with(PAIR, "description", f"$(touch {s})"),
     "description"),
    ("description-very-long", lambda s: _with(PAIR, "description", "d" * 100_000),
     "description"),
    ("description-line-separator", lambda s: _with(PAIR, "description", "a\u2028b"),
     "description"),
    ("material-source-newline", lambda s: _with(
        _material_key("mine"), "materials.mine.source", f"lab\n{_cmd(s)}"),
     "materials.mine.source"),
    ("dump-column-newline", lambda s: _with(PAIR, "output.columns", ["id", f"x\n{_cmd(s)}"]),
     "output.columns"),
    ("contact-pair-between-cr", lambda s: _with(PAIR, "contact.pairs", [
        {"between": ["quartz", f"quartz\r{_cmd(s)}"], "restitution": 0.5}]),
     "contact.pairs[0].between"),
    ("bed-wall-material-semicolon", lambda s: _with(BED, "container.wall_material",
                                                      f"quartz;{_cmd(s)}"),
     "container.wall_material"),
    ("horn-wall-material-nul", lambda s: _with(HORN, "horn.wall_material", "alu\x00"),
     "horn.wall_material"),
    ("bed-scene-traversal", lambda s: _with(IMPACT, "bed.scene", "../../../etc/bed.toml"),
     "bed.scene"),
    ("bed-scene-home", lambda s: _with(IMPACT, "bed.scene", "~/bed.toml"), "bed.scene"),
    ("bed-scene-inner-traversal", lambda s: _with(IMPACT, "bed.scene", "beds/../../x.toml"),
     "bed.scene"),
    ("bed-scene-newline", lambda s: _with(IMPACT, "bed.scene", f"bed\n{_cmd(s)}"),
     "bed.scene"),
    ("bed-set-newline", lambda s: _with(IMPACT, "bed.set", [f"grains.count=10\n{_cmd(s)}"]),
     "bed.set"),
    ("bed-set-field-traversal", lambda s: _with(IMPACT, "bed.set", ["../x=1"]), "bed.set"),
]


def _assert_refused(result, root: Path, sentinel: Path, field: str) -> None:
    assert result.exit_code == 2, result.output
    lines = [ln.strip() for ln in result.output.splitlines()]
    assert any(ln.startswith(field) and " = " in ln for ln in lines), result.output
    assert "Traceback" not in result.output
    assert not sentinel.exists()
    assert not root.exists() or not any(root.iterdir())


@pytest.mark.parametrize("name,build,field", HOSTILE_SCENES, ids=[c[0] for c in HOSTILE_SCENES])
def test_hostile_scene_is_refused_and_runs_nothing(tmp_path, name, build, field):
    sentinel = tmp_path / SENTINEL
    scene = tmp_path / "hostile.toml"
    scene.write_text(tomli_w.dumps(build(sentinel)))
    root = tmp_path / "runs"
    result = CliRunner().invoke(cli, ["run", str(scene), "--out", str(root)])
    _assert_refused(result, root, sentinel, field)


HOSTILE_SETS = [
    ("set-newline", 'pair.material="quartz\\nshell touch {s}"', "pair.material"),
    ("set-name-traversal", 'name="../../escape"', "name"),
    ("set-description-subst", 'description="$(touch {s})"', "description"),
    ("set-bidi", 'pair.material="quartz\\u202e"', "pair.material"),
]


@pytest.mark.parametrize("name,text,field", HOSTILE_SETS, ids=[c[0] for c in HOSTILE_SETS])
def test_hostile_set_is_refused_and_runs_nothing(tmp_path, name, text, field):
    sentinel = tmp_path / SENTINEL
    root = tmp_path / "runs"
    result = CliRunner().invoke(cli, ["run", "pair-quartz", "--out", str(root),
                                      "--set", text.format(s=sentinel)])
    _assert_refused(result, root, sentinel, field)


def _campaign(**over: object) -> dict:
    data = {"name": "hostile", "scene": "pair-quartz",
            "grid": {"pair.speed": [0.5, 1.0]}}
    data.update(over)
    return data


HOSTILE_CAMPAIGNS = [
    ("campaign-name-traversal", lambda s: _campaign(name="../../x"), "name"),
    ("campaign-description-cr", lambda s: _campaign(description=f"a\r{_cmd(s)}"),
     "description"),
    ("campaign-set-value-newline", lambda s: _campaign(set={"pair.material": f"q\n{_cmd(s)}"}),
     "set"),
    ("campaign-grid-key-newline", lambda s: _campaign(grid={f"pair.speed\n{_cmd(s)}": [1.0]}),
     "grid"),
    ("campaign-grid-value-bidi", lambda s: _campaign(grid={"pair.material": ["q\u2066"]}),
     "grid"),
    ("campaign-scene-traversal", lambda s: _campaign(scene="../../../etc/scene.toml"), "scene"),
    ("campaign-step-name-subst", lambda s: {"name": "hostile", "steps": [
        {"name": f"$(touch {s})", "scene": "pair-quartz"}]}, "steps[0].name"),
    ("campaign-engine-newline", lambda s: _campaign(engine=f"liggghts\n{_cmd(s)}"), "engine"),
    ("campaign-set-value-v-variable", lambda s: _campaign(set={"pair.material": "v_ke_grain"}),
     "pair.material"),
]


@pytest.mark.parametrize("name,build,field", HOSTILE_CAMPAIGNS,
                         ids=[c[0] for c in HOSTILE_CAMPAIGNS])
def test_hostile_campaign_is_refused_and_runs_nothing(tmp_path, name, build, field):
    sentinel = tmp_path / SENTINEL
    path = tmp_path / "hostile.toml"
    path.write_text(tomli_w.dumps(build(sentinel)))
    root = tmp_path / "runs"
    result = CliRunner().invoke(cli, ["campaign", "run", str(path), "--out", str(root)])
    assert result.exit_code == 2, result.output
    assert field in result.output, result.output
    assert "Traceback" not in result.output
    assert not sentinel.exists()
    assert not root.exists() or not any(root.rglob("result.json"))


# ---------------------------------------------------------------------------------------------
# defence in depth: the deck guard, whatever the model let through

@pytest.mark.parametrize("value", ["a\nshell touch x", "a\rb", "${HOME}", "a # b", "a &",
                                   "\u202e", "\x00", "a\"b", "a;b"])
def test_finalize_refuses_unsafe_interpolated_values(value):
    env = deck_guard.harden(__import__("jinja2").Environment())
    with pytest.raises(SceneError, match="interpolated"):
        env.from_string("# materials: {{ v }}\n").render(v=value)


def test_finalize_passes_parent_blocks_and_numbers():
    env = deck_guard.harden(__import__("jinja2").Environment(loader=__import__("jinja2").DictLoader({
        "base": "{% block b %}units si\nnewton off{% endblock %}",
        "child": "{% extends 'base' %}{% block b %}{{ super() }}\ntimestep {{ dt }}{% endblock %}",
    })))
    assert env.get_template("child").render(dt=1e-6) == "units si\nnewton off\ntimestep 1e-06"


HOSTILE_DECKS = [
    "shell touch x",
    "include other.deck",
    "python f input 1 SELF",
    "variable h getenv HOME",
    "variable p python f",
    "variable f file names.txt",
    "variable a atomfile a.txt",
    "dump d all custom 10 /tmp/out.dump id x",
    "dump d all custom 10 ../out.dump id x",
    "write_restart /etc/bed.restart",
    "fix t all print 10 \"x\" file ../../t.txt",
    'if "1 > 0" then "shell touch x"',
    'if "1 > 0" then "variable s string a" "include x"',
    "jump other.deck label",
    "log /tmp/log.txt",
    "units si &\nshell touch x",
    "# note &\nshell touch x",
    'print """x"""',
    "fix p all python/invoke 10 end_of_step f",
    "compute c all property/atom x",
    "print \"hi\" universe yes",
]


@pytest.mark.parametrize("line", HOSTILE_DECKS)
def test_deck_allow_list_refuses(line):
    with pytest.raises(SceneError):
        deck_guard.check_deck("units si\n" + line + "\nrun 0\n")


def test_deck_guard_reads_comments_like_liggghts():
    assert deck_guard.check_deck('# shell touch x\nprint "a # shell" # shell\n')
    with pytest.raises(SceneError):
        deck_guard.check_deck("units si # x\nshell touch x\n")


def test_every_bundled_deck_passes_the_allow_list(tmp_path):
    for preset in ("pair-quartz", "drop-quartz", "bed-quick", "horn-quick", "bed-paper",
                   "pile-quick"):
        result = CliRunner().invoke(cli, ["render", preset, "--out", str(tmp_path / preset)])
        assert result.exit_code == 0, result.output
        deck_guard.check_deck((tmp_path / preset / "in.deck").read_text())


def test_pile_crosscheck_deck_passes_the_allow_list():
    from orchestrator.crosscheck.pile import PileSpec, pile_scene
    from orchestrator.engines.base import get_engine
    from orchestrator.plan import make_plan

    plan = make_plan(load_scene(pile_scene(PileSpec())), "liggghts")
    deck = get_engine("liggghts").input_files(plan, "allow-list")["in.deck"]
    assert "read_data pile.data" in deck and deck_guard.check_deck(deck) == deck
