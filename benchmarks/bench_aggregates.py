"""Benchmark of the aggregate generators: time and peak memory of BPCA and BCCA at large N.

    python benchmarks/bench_aggregates.py                        # bpca(512000), bcca(2**17)
    python benchmarks/bench_aggregates.py --bpca 64000 --bcca 16384 --seeds 1,2,3

One core (the generators are serial). Numba compiles (or loads from its cache) on a small
aggregate first, so the times are of the generation alone. Peak memory: the resident set
sampled every 5 ms during the call, above its value before, per grain. The structure of each
aggregate is printed with it (filling factor with R_c = sqrt(5/3) R_g, coordination number,
largest |d - 2r| / 2r over touching pairs, overlaps).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_jkr import PeakRSS  # noqa: E402

from jkr_kernel import aggregates as A  # noqa: E402

RADIUS = 1e-7


def measure(kind: str, n: int, seed: int) -> dict:
    """Generate one aggregate; its time [s], peak RSS above the start [bytes/grain], structure."""
    build = A.bpca if kind == "bpca" else A.bcca
    with PeakRSS() as mem:
        t0 = time.perf_counter()
        x = build(n, RADIUS, seed=seed)
        el = time.perf_counter() - t0
    overlaps = len(cKDTree(x).query_pairs(2 * RADIUS * (1 - 1e-12)))
    return {"kind": kind, "n": n, "seed": seed, "seconds": el,
            "peak_bytes_per_grain": (mem.peak - mem.start) / n, "process_peak_mib": mem.peak / 2**20,
            "phi_Rc": A.filling_factor(x, RADIUS), "coordination": A.coordination_number(x, RADIUS),
            "contact_error": A.contact_distance_error(x, RADIUS, tol=1e-9), "overlaps": overlaps}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bpca", type=int, default=512_000, help="BPCA grains (512000; 0: skip)")
    ap.add_argument("--bcca", type=int, default=2**17, help="BCCA grains, 2^k (131072; 0: skip)")
    ap.add_argument("--seeds", default="1", help="comma-separated seeds (1)")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    A.bpca(100, RADIUS, seed=0)
    A.bcca(64, RADIUS, seed=0)
    print(f"# aggregate generators, r = {RADIUS} m, one core; load average {os.getloadavg()}")
    print("| generator | N | seed | s | peak B/grain | process peak MiB | phi(R_c) | C "
          "| max abs(d/2r - 1), contacts | overlaps |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind, n in (("bpca", args.bpca), ("bcca", args.bcca)):
        for seed in seeds if n > 0 else []:
            row = measure(kind, n, seed)
            print(f"| {kind} | {n} | {seed} | {row['seconds']:.1f} "
                  f"| {row['peak_bytes_per_grain']:.0f} | {row['process_peak_mib']:.0f} "
                  f"| {row['phi_Rc']:.4f} | {row['coordination']:.6f} "
                  f"| {row['contact_error']:.1e} | {row['overlaps']} |", flush=True)
    print(f"# load average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
