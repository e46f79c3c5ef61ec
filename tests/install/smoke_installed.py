"""Run by the installed package (a fresh virtual environment, outside the checkout): render
every bundled preset and run pair-quartz.  Prints one line per preset; exits non-zero on the
first failure.  Scenes built on a bed (impact, penetration) need that bed finished first: for
them the deck of the bed is rendered and the scene itself is validated and planned."""
from __future__ import annotations

import sys
from pathlib import Path

import orchestrator
from orchestrator import api, load_scene
from orchestrator.plan import make_plan
from orchestrator.scene.loader import preset_names


def main(out: Path) -> int:
    """Render every preset under ``out``, run pair-quartz, report what was done."""
    source = Path(orchestrator.__file__).resolve()
    print(f"orchestrator from {source}")
    for name in preset_names():
        scene = load_scene(name)
        plan = make_plan(scene)
        if plan.dependencies:
            dep = next(iter(plan.dependencies.values()))
            directory = api.render(dep, out / "decks" / f"{name}-bed")
            print(f"{name}: planned on {plan.engine}; its bed rendered: {sorted(p.name for p in directory.iterdir())}")
            continue
        directory = api.render(name, out / "decks" / name)
        print(f"{name}: rendered {sorted(p.name for p in directory.iterdir())}")
    res = api.run("pair-quartz", out / "runs")
    print(f"pair-quartz: {res.status}, restitution {res.metrics.get('restitution_normal')}")
    return 0 if res.ok else 1


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
