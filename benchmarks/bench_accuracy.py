"""The cheap accuracy-cost maps: pair-quartz over dt (tau/5 .. tau/100) and over softening
(1 .. 1e-3), measured now, with wall-time ratios against each sweep's reference run in the
same process.

Usage::

    python benchmarks/bench_accuracy.py [--out DIR] [--keep] [--json]

Every variant runs into a fresh run root (nothing is reused, so every wall time is measured
here).  Two cost columns are printed: ``wall x`` (reference wall time / wall time, LIGGGHTS
process) and ``steps x`` (reference steps / steps).  For two grains LIGGGHTS' start-up
(~0.3-0.5 s) dominates the wall time, so ``steps x`` is the ratio that carries over to beds,
where the cost is proportional to grains x steps.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrator.accuracy import format_table, run_sweep, write_outputs  # noqa: E402

SCENE = "pair-quartz"
MAPS = [
    ("dt", [0.2, 0.1, 0.05, 0.02, 0.01]),
    ("softening", [1.0, 0.1, 0.01, 0.001]),
]
OBSERVABLES = ["restitution", "contact_time"]


def ratios(sw) -> list[dict]:
    """Per variant: value, errors, wall and steps ratios against the reference."""
    ref = sw.reference_variant
    out = []
    for v in sw.variants:
        row = {"value": v.value, "status": v.status, "wall_time_s": v.wall_time_s,
               "steps": v.steps, **{f"{k}_error": e for k, e in v.errors.items()}}
        if ref is not None and v.ok:
            row["wall_ratio"] = ref.wall_time_s / v.wall_time_s if v.wall_time_s else None
            row["steps_ratio"] = ref.steps / v.steps if v.steps else None
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="run root (default: a temporary folder)")
    ap.add_argument("--keep", action="store_true", help="keep the run root")
    ap.add_argument("--json", action="store_true", help="print the ratios as JSON")
    args = ap.parse_args(argv)
    root = args.out or Path(tempfile.mkdtemp(prefix="bench-accuracy-"))
    shutil.rmtree(root, ignore_errors=True)
    results = {}
    t0 = time.perf_counter()
    try:
        for knob, values in MAPS:
            sw = run_sweep(SCENE, knob, OBSERVABLES, values=values, root=root)
            write_outputs(sw, root / "accuracy" / sw.scene)
            results[knob] = ratios(sw)
            if not args.json:
                print(format_table(sw))
                print(f"  {'value':>8}  {'wall x':>7}  {'steps x':>8}")
                for r in results[knob]:
                    print(f"  {r['value']:>8g}  {r.get('wall_ratio') or float('nan'):>7.3g}  "
                          f"{r.get('steps_ratio') or float('nan'):>8.3g}")
                print()
    finally:
        if not args.keep and args.out is None:
            shutil.rmtree(root, ignore_errors=True)
    total = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"scene": SCENE, "maps": results, "total_s": total}, indent=2))
    else:
        print(f"total {total:.1f} s" + (f"; runs in {root}" if args.keep or args.out else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
