"""Golden decks: what ``render`` writes for every bundled preset, kept to show that a refactor
changes no deck.

Run ``python -m tests.golden.regen`` from the repository root to rewrite them when a change to
a deck is intended (then review ``git diff tests/golden/decks``).

Each preset is planned and rendered with the engine its plan routes to (LIGGGHTS decks; for
the JKR kernel its set-up JSON and initial grains) under the fixed case id ``golden``, next to
the resolved ``scene.toml``.  An
impact or penetration starts from its bed's ``final.dump``; the golden render does not run
LIGGGHTS, so that file is a synthetic bed (:func:`synthetic_bed_dump`): a square lattice of
the bed's largest grains, two layers deep, at rest on the floor.  Files above
``MAX_VERBATIM_BYTES`` are kept as their SHA-256 digest and line count (``<name>.sha256``).
"""
from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "decks"
CASE_ID = "golden"
#: Larger files are stored as a digest (the bed data files of are 0.1-1 MB).
MAX_VERBATIM_BYTES = 20_000
#: Grains per lattice row of the synthetic bed at most (keeps its data file small).
LATTICE_MAX = 30


def synthetic_bed_dump(bed, directory: Path) -> Path:
    """Write a deterministic ``final.dump`` of ``bed`` into ``directory`` (what the golden
    renders of impacts and penetrations read instead of a LIGGGHTS run)."""
    from orchestrator.engines.liggghts.render import FINAL_COLUMNS, FINAL_FILE
    from orchestrator.post.dump_writer import DumpWriter

    c = bed.container
    r = max(bed.grains.radii)
    lx, ly, _ = c.size
    nx = max(1, min(LATTICE_MAX, int(lx // (2.0 * r))))
    ny = max(1, min(LATTICE_MAX, int(ly // (2.0 * r))))
    xs = c.lo[0] + (np.arange(nx) + 0.5) * lx / nx
    ys = c.lo[1] + (np.arange(ny) + 0.5) * ly / ny
    zs = c.lo[2] + r * np.array([1.0, 3.0])
    gx, gy, gz = np.meshgrid(xs, ys, zs, indexing="ij")
    n = gx.size
    density = 2650.0
    cols = {"id": np.arange(1, n + 1), "type": np.ones(n, dtype=np.int64),
            "x": gx.ravel(), "y": gy.ravel(), "z": gz.ravel()}
    for name in FINAL_COLUMNS:
        if name not in cols:
            cols[name] = np.zeros(n)
    cols["radius"] = np.full(n, r)
    cols["mass"] = np.full(n, 4.0 / 3.0 * np.pi * r**3 * density)
    path = directory / FINAL_FILE
    with DumpWriter(path, boundary=("pp", "pp", "fm")) as wr:
        wr.write_frame(0, np.array([c.lo, c.hi]), {k: cols[k] for k in FINAL_COLUMNS})
    return path


#: Renders beyond the presets as they are, name -> (preset, --set overrides, MPI ranks): the
#: ``processors`` line of multi-rank beds and impacts, and the effects no preset asks for.
VARIANTS: dict[str, tuple[str, list[str], int]] = {
    "bed-quick@np4": ("bed-quick", [], 4),
    "impact-quick@np4": ("impact-quick", [], 4),
    "pile-quick@jkr": ("pile-quick", ['engine="jkr"'], 1),
    "bed-quick@cohesion-rolling": (
        "bed-quick", ['effects=["gravity", "walls", "friction", "cohesion", "rolling_resistance"]',
                      "contact.cohesion_energy_density=1000.0", "contact.rolling_friction=0.1"], 1),
}


def render_preset(name: str) -> dict[str, str]:
    """Every text file ``render`` writes for preset (or variant) ``name`` (the engine's
    inputs), name -> text."""
    from orchestrator.engines.base import get_engine
    from orchestrator.plan import make_plan
    from orchestrator.rundir import SCENE_FILE
    from orchestrator.scene.loader import dump_scene_toml, load_scene

    preset, overrides, np_ranks = VARIANTS.get(name, (name, [], 1))
    scene = load_scene(preset, overrides)
    plan = make_plan(scene)
    with tempfile.TemporaryDirectory() as tmp:
        for dep_name, dep in plan.dependencies.items():
            folder = Path(tmp) / dep_name
            folder.mkdir()
            synthetic_bed_dump(dep, folder)
            plan.inputs[dep_name] = str(folder)
        files = dict(get_engine(plan.engine, np_ranks).input_files(plan, CASE_ID))
    files[SCENE_FILE] = dump_scene_toml(scene)  # the resolved scene, as render writes it
    return files


def stored_form(name: str, text: str) -> tuple[str, str]:
    """The file name and text under which a rendered file is kept (verbatim, or a digest)."""
    data = text.encode()
    if len(data) <= MAX_VERBATIM_BYTES:
        return name, text
    digest = hashlib.sha256(data).hexdigest()
    return f"{name}.sha256", f"{digest}  {text.count(chr(10))} lines\n"


def preset_names() -> list[str]:
    """The bundled presets and the variants."""
    from orchestrator.scene.loader import preset_names as names
    return names() + sorted(VARIANTS)


def regenerate(names: list[str] | None = None) -> list[Path]:
    """Rewrite the golden files of ``names`` (default: every preset); returns the files."""
    written = []
    for name in names or preset_names():
        folder = GOLDEN / name
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.iterdir():
            old.unlink()
        for fname, text in render_preset(name).items():
            stored, content = stored_form(fname, text)
            (folder / stored).write_text(content)
            written.append(folder / stored)
    return written


if __name__ == "__main__":
    for p in regenerate(sys.argv[1:] or None):
        print(p.relative_to(GOLDEN.parents[2]))
