"""Campaign throughput (1 vs 2 workers) and orchestration overhead per case.

Usage::

    python benchmarks/bench_campaign.py [--cases 8] [--out DIR] [--bed-quick-case DIR]
                                        [--bed-quick-seconds S]

Runs the same ``--cases`` cases twice, on a local pool of 1 and of 2 workers, each time into a
fresh run root (so nothing is reused), for two kinds of small case:

* ``bed``: a 400-grain bed (the test suite's small bed) at different restitutions, ~2 s of
  LIGGGHTS each, so the ratio of throughputs measures parallel speed-up;
* ``pair``: the two-grain pair scene at different speeds, ~0.4 s of LIGGGHTS each, where the
  fixed costs per case dominate.

For every case the table holds ``wall_time_s`` (LIGGGHTS' process, measured by the profile
around ``Popen`` ... ``wait``) and ``case_time_s`` (the whole ``api.run`` call in the worker).
Their difference is the orchestration overhead in the worker: validation, plan, the deck
rendered twice (refusal check + prepare), the version probe (cached per process), result.json
writes, reading the dump and computing the metrics.  The campaign's own overhead per case
(pool start, expansion, table rewrites, IPC) is ``(campaign wall x workers - sum case_time_s)
/ cases``; ``busy %`` is ``sum case_time_s / (campaign wall x workers)``.  The machine's load
average is printed before and after: on a shared machine the 2-worker figures are only
meaningful when nothing else holds a core (LIGGGHTS' own time per case then stays the same).

The overhead as a fraction of a bed-quick run is ``(worker overhead of a small bed, without
its analysis) + (bed analysis timed on a real bed-quick final dump, if one is given) + the
campaign's own overhead``, all divided by bed-quick's LIGGGHTS wall time (from the given case's
``result.json``, else ``--bed-quick-seconds``).
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestrator.campaign import run_campaign  # noqa: E402
from orchestrator.scene.loader import scene_data  # noqa: E402

BED = {
    "name": "bench-bed", "kind": "bed", "effects": ["gravity", "walls", "friction"],
    "grains": {"material": "quartz", "radius": 1.0e-3, "count": 400, "insertion_speed": 0.5},
    "container": {"lo": [0.0, 0.0, 0.0], "hi": [0.012, 0.012, 0.1], "walls": ["floor", "x", "y"]},
    "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1.0e-4},
    "settle": {"check_every": 500, "min_time": 0.05, "max_time": 1.0},
    "output": {"dump_every": 5000, "thermo_every": 500},
}
PAIR = scene_data("pair-quartz")[0] | {"name": "bench-pair"}  # the bundled preset, renamed


def campaign(kind: str, n: int) -> dict:
    """``n`` distinct small cases of ``kind``."""
    if kind == "bed":
        values = [round(0.3 + 0.6 * i / max(n - 1, 1), 4) for i in range(n)]
        return {"name": f"bench-{kind}", "scene": copy.deepcopy(BED),
                "grid": {"contact.restitution": values}}
    values = [round(0.5 + 1.5 * i / max(n - 1, 1), 4) for i in range(n)]
    return {"name": f"bench-{kind}", "scene": copy.deepcopy(PAIR), "grid": {"pair.speed": values}}


def measure(kind: str, n: int, workers: int, root: Path) -> dict:
    """Run the campaign once into a fresh root; timings from the returned table."""
    shutil.rmtree(root, ignore_errors=True)
    t0 = time.perf_counter()
    table = run_campaign(campaign(kind, n), root, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    ok = table[table["status"] == "finished"]
    if len(ok) != n:
        raise SystemExit(f"{kind}: {n - len(ok)} cases did not finish:\n{table[['key', 'error']]}")
    engine = ok["wall_time_s"].astype(float)
    case = ok["case_time_s"].astype(float)
    over = case - engine
    return {"kind": kind, "workers": workers, "cases": n, "wall": wall,
            "throughput": n / wall, "engine_mean": engine.mean(), "case_mean": case.mean(),
            "overhead_mean": over.mean(), "overhead_median": over.median(),
            "overhead_min": over.min(), "first_case_overhead": over.max(),
            "campaign_overhead": (wall * workers - case.sum()) / n,
            "busy": case.sum() / (wall * workers)}


def bed_analysis_seconds(case: Path, repeat: int = 3) -> float | None:
    """Time the bed analysis (final dump -> metrics) on a finished bed case directory."""
    from orchestrator.post import bed as bed_analysis
    from orchestrator.scene import load_scene

    final = case / "final.dump"
    if not final.exists():
        return None
    scene = load_scene(case / "scene.toml")
    bed_analysis.analyse_final(final, scene)  # warm (imports, JIT)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        bed_analysis.analyse_final(final, scene)
        times.append(time.perf_counter() - t0)
    return min(times)


def small_bed_analysis_seconds(root: Path) -> float | None:
    """Bed analysis time on one of the small benchmark beds (to subtract it)."""
    cases = sorted((root / "bench-bed").glob("*/final.dump"))
    return bed_analysis_seconds(cases[0].parent) if cases else None


def find_bed_quick() -> Path | None:
    """A finished bed-quick case under ``runs/`` of the repository, if any."""
    for res in sorted((REPO / "runs" / "bed-quick").glob("*/result.json")):
        if json.loads(res.read_text()).get("status") == "finished":
            return res.parent
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--out", type=Path, default=None, help="scratch root (default: a temp dir)")
    ap.add_argument("--bed-quick-case", type=Path, default=None,
                    help="a finished bed-quick case directory (default: runs/bed-quick/*)")
    ap.add_argument("--bed-quick-seconds", type=float, default=180.0,
                    help="bed-quick's LIGGGHTS wall time when no case is given")
    ap.add_argument("--kinds", default="bed,pair")
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    scratch = args.out or Path(tempfile.mkdtemp(prefix="bench-campaign-"))
    load_before = os.getloadavg()[0]
    rows = []
    for kind in args.kinds.split(","):
        for workers in (1, 2):
            rows.append(measure(kind, args.cases, workers, scratch / f"{kind}-w{workers}"))

    print(f"\ncampaign benchmark: {args.cases} cases per run, os.cpu_count() = {cores}, "
          f"1-min load average before {load_before:.2f}")
    head = (f"{'kind':<5} {'workers':>7} {'wall s':>7} {'cases/s':>8} {'engine s':>9} "
            f"{'case s':>7} {'worker ovh s':>13} {'(median)':>9} {'(1st case)':>10} "
            f"{'campaign ovh s':>15} {'busy %':>7}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['kind']:<5} {r['workers']:>7} {r['wall']:>7.2f} {r['throughput']:>8.3f} "
              f"{r['engine_mean']:>9.3f} {r['case_mean']:>7.3f} {r['overhead_mean']:>13.3f} "
              f"{r['overhead_median']:>9.3f} {r['first_case_overhead']:>10.3f} "
              f"{r['campaign_overhead']:>15.3f} {100 * r['busy']:>7.1f}")
    print()
    for kind in args.kinds.split(","):
        one, two = [r for r in rows if r["kind"] == kind]
        print(f"{kind}: throughput 2 workers / 1 worker = {two['throughput'] / one['throughput']:.2f}x "
              f"(target >= 1.9x); LIGGGHTS' own time per case 2 w / 1 w = "
              f"{two['engine_mean'] / one['engine_mean']:.2f} (> 1: the cores were contended)")
    print(f"1-min load average after: {os.getloadavg()[0]:.2f}")

    bed1 = next((r for r in rows if r["kind"] == "bed" and r["workers"] == 1), None)
    if bed1 is None:
        return
    quick = args.bed_quick_case or find_bed_quick()
    quick_wall = args.bed_quick_seconds
    quick_analysis = None
    if quick is not None and (quick / "result.json").exists():
        quick_wall = json.loads((quick / "result.json").read_text())["wall_time_s"]
        quick_analysis = bed_analysis_seconds(quick)
    small_analysis = small_bed_analysis_seconds(scratch / "bed-w1") or 0.0
    fixed = bed1["overhead_median"] - small_analysis
    total = fixed + (quick_analysis if quick_analysis is not None else small_analysis) \
        + max(bed1["campaign_overhead"], 0.0)
    print(f"\nbed-quick estimate: worker overhead of a small bed (median) {bed1['overhead_median']:.3f} s"
          f" - its analysis {small_analysis:.3f} s = {fixed:.3f} s fixed;"
          f" + bed-quick analysis {quick_analysis if quick_analysis is not None else float('nan'):.3f} s"
          f" (timed on {quick if quick_analysis is not None else 'no bed-quick case: small bed value used'})"
          f" + campaign overhead {max(bed1['campaign_overhead'], 0.0):.3f} s per case"
          f"\n  = {total:.3f} s per case over bed-quick's {quick_wall:.1f} s of LIGGGHTS"
          f" = {100 * total / quick_wall:.2f} % (target <= 1 %)")
    if args.out is None:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
