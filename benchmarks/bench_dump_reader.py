"""Throughput of the dump custom reader against pandas' C engine and numpy.loadtxt.

Usage::

    python benchmarks/bench_dump_reader.py [--mb 200] [--repeat 2] [--threads N]

Generates once (cached in ``benchmarks/_data/``, git-ignored) two multi-frame
dumps of at least ``--mb`` MB each, ~100 000 atoms per frame, columns
``id type x y z vx vy vz radius``: one with 6 significant digits (``%.6g``, what
LIGGGHTS writes) and one with ``%.17g`` (what our writer writes).  Then, for
each file, with the file in the page cache:

(a) ``DumpReader`` iterating all frames (streaming; 1 thread, then the default),
(b) ``pandas.read_csv`` (C engine) on every frame's atom block, read from its
    byte range (offsets from our index, outside the timing), both with
    ``sep=" "`` and ``sep=r"\\s+"`` -- best of the two is the baseline,
(c) ``numpy.loadtxt`` on the same blocks.

All passes include reading the bytes from the file.  MB/s is file bytes over
wall time (best of ``--repeat``).  The peak RSS of a reader pass is measured in
a fresh subprocess (``resource.getrusage``) and compared with the size of one
frame's arrays.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DATA = Path(__file__).resolve().parent / "_data"
ATOMS = 100_000
COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]
VARIANTS = {"g6": "%.6g", "g17": "%.17g"}


# ----------------------------------------------------------------------------- data


def _frame_columns(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    return {
        "id": rng.permutation(np.arange(1, n + 1)),
        "type": rng.integers(1, 3, n),
        "x": rng.uniform(0.0, 0.2, n),
        "y": rng.uniform(0.0, 0.2, n),
        "z": rng.uniform(0.0, 0.4, n),
        "vx": rng.normal(0.0, 0.05, n),
        "vy": rng.normal(0.0, 0.05, n),
        "vz": rng.normal(-0.2, 0.1, n),
        "radius": rng.uniform(0.0015, 0.0025, n),
    }


def ensure_data(mb: float) -> dict[str, Path]:
    """Create (once) one dump per variant of at least ``mb`` MB."""
    from orchestrator.post import Box, DumpWriter

    DATA.mkdir(parents=True, exist_ok=True)
    warm = DATA / "_warmup.dump"
    if not warm.exists():
        warm.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
                        "ITEM: ATOMS id x\n1 0.5\n")
    paths = {}
    box = Box([0, 0, 0], [0.2, 0.2, 0.4], boundary=("ff", "ff", "ff"))
    for name, fmt in VARIANTS.items():
        path = DATA / f"bench_{name}_{int(mb)}MB.dump"
        paths[name] = path
        if path.exists() and path.stat().st_size >= mb * 1e6:
            continue
        rng = np.random.default_rng(2024)
        tmp = path.with_suffix(".tmp")
        t0 = time.perf_counter()
        with DumpWriter(tmp, float_format=fmt) as w:
            step = 0
            while tmp.stat().st_size < mb * 1e6:
                w.write_frame(step, box, _frame_columns(rng, ATOMS))
                w.flush()
                step += 1000
        tmp.rename(path)
        print(f"generated {path} ({path.stat().st_size / 1e6:.0f} MB, {step // 1000} frames) "
              f"in {time.perf_counter() - t0:.1f} s", flush=True)
    return paths


def _warm_cache(path: Path) -> None:
    with open(path, "rb") as f:
        while f.read(64 << 20):
            pass


# ----------------------------------------------------------------------------- passes


def pass_reader(path: Path, threads: int) -> int:
    from orchestrator.post import DumpReader

    atoms = 0
    for frame in DumpReader(path, threads=threads):
        atoms += frame.n_atoms
    return atoms


def atom_block_ranges(path: Path) -> list[tuple[int, int, int]]:
    """(start, length, natoms) of every frame's atom block, from our index."""
    from orchestrator.post import DumpReader

    with DumpReader(path) as r:
        return [(e.offset + e.header.size, e.size - e.header.size, e.header.natoms) for e in r.index]


def pass_pandas(path: Path, ranges, sep: str) -> int:
    import pandas as pd

    atoms = 0
    kw = {"usecols": range(len(COLUMNS))} if sep == " " else {}
    with open(path, "rb") as f:
        for start, length, n in ranges:
            f.seek(start)
            block = f.read(length)
            df = pd.read_csv(io.BytesIO(block), sep=sep, header=None, names=COLUMNS if sep != " " else None,
                             engine="c", **kw)
            cols = {name: df.iloc[:, j].to_numpy() for j, name in enumerate(COLUMNS)}
            atoms += len(cols["id"])
    return atoms


def pass_loadtxt(path: Path, ranges) -> int:
    atoms = 0
    with open(path, "rb") as f:
        for start, length, n in ranges:
            f.seek(start)
            block = f.read(length)
            arr = np.loadtxt(io.BytesIO(block), ndmin=2)
            atoms += arr.shape[0]
    return atoms


def best_time(fn, repeat: int, warm: Path | None = None) -> tuple[float, float, int]:
    """Best wall and CPU (process) time of ``fn()`` over ``repeat`` runs.

    ``warm`` is re-read into the page cache before each run (this VM reclaims
    cold page-cache pages within seconds).  CPU time is the robust measure on a
    loaded machine for single-threaded passes; for a multi-threaded pass it is
    the sum over threads.
    """
    best, best_cpu, result = float("inf"), float("inf"), 0
    for _ in range(repeat):
        if warm is not None:
            _warm_cache(warm)
        c0 = time.process_time()
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return best, best_cpu, result


# ----------------------------------------------------------------------------- memory


def _reset_peak_rss() -> bool:
    """Reset the kernel's peak-RSS mark (Linux >= 4.0); False if unsupported."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_rss_kib() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def child_rss(path: str, threads: int) -> None:
    """Run in a subprocess: resident memory before and at the peak of one streaming pass."""
    from orchestrator.post import DumpReader

    list(iter(DumpReader(DATA / "_warmup.dump", threads=threads)))  # numba compile / cache load
    reset = _reset_peak_rss()
    base = _rss_kib() if reset else _peak_rss_kib()
    max_atoms = 0
    reader = DumpReader(path, threads=threads)
    for frame in reader:
        max_atoms = max(max_atoms, frame.n_atoms)
    peak = _peak_rss_kib()
    frame_bytes = max(e.size for e in reader.index)
    print(json.dumps({"base_kib": base, "peak_kib": peak, "max_atoms": max_atoms,
                      "frame_text_bytes": frame_bytes, "peak_reset": reset}))


def measure_rss(path: Path, threads: int) -> dict:
    _warm_cache(path)
    out = subprocess.run([sys.executable, __file__, "--child-rss", str(path), "--threads", str(threads)],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- main


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mb", type=float, default=200.0, help="size of each generated dump (MB)")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many runs per pass")
    ap.add_argument("--threads", type=int, default=None, help="threads for the parallel reader pass")
    ap.add_argument("--skip-loadtxt", action="store_true", help="leave out the (slow) numpy.loadtxt pass")
    ap.add_argument("--child-rss", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_rss:
        child_rss(args.child_rss, args.threads or 1)
        return

    from orchestrator.post import _fastparse

    threads = args.threads or _fastparse.default_threads()
    paths = ensure_data(args.mb)
    pass_reader(DATA / "_warmup.dump", 1)  # compile (or load the numba cache)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nmachine: {os.cpu_count()} CPUs, load average {load:.1f} at start; numpy {np.__version__}; "
          f"pandas {__import__('pandas').__version__}; best of {args.repeat}\n")
    rows = []
    for name, path in paths.items():
        size_mb = path.stat().st_size / 1e6
        ranges = atom_block_ranges(path)
        natoms = sum(n for _, _, n in ranges)
        results = {}
        results["DumpReader, 1 thread"] = best_time(lambda: pass_reader(path, 1), args.repeat, path)
        results[f"DumpReader, {threads} threads"] = best_time(lambda: pass_reader(path, threads), args.repeat, path)
        results["pandas C, sep=' '"] = best_time(lambda: pass_pandas(path, ranges, " "), args.repeat, path)
        results["pandas C, sep='\\s+'"] = best_time(lambda: pass_pandas(path, ranges, r"\s+"), args.repeat, path)
        if not args.skip_loadtxt:
            results["numpy.loadtxt"] = best_time(lambda: pass_loadtxt(path, ranges), 1, path)
        for label, (_, _, atoms) in results.items():
            assert atoms == natoms, (label, atoms, natoms)
        pandas_wall = min(results["pandas C, sep=' '"][0], results["pandas C, sep='\\s+'"][0])
        pandas_cpu = min(results["pandas C, sep=' '"][1], results["pandas C, sep='\\s+'"][1])
        for label, (t, c, _) in results.items():
            rows.append((f"{name} ({VARIANTS[name]})", f"{size_mb:.0f} MB, {len(ranges)} fr", label,
                         size_mb / t, pandas_wall / t, size_mb / c, pandas_cpu / c))
    print(f"{'file':<14} {'size':<16} {'pass':<24} {'MB/s':>7} {'x pandas':>9} {'CPU MB/s':>9} {'x pandas':>9}")
    print("-" * 94)
    for f, s_, label, mbs, ratio, cmbs, cratio in rows:
        print(f"{f:<14} {s_:<16} {label:<24} {mbs:7.0f} {ratio:9.2f} {cmbs:9.0f} {cratio:9.2f}")
    print("\nMB/s: file size / wall time; CPU MB/s: file size / process CPU time (all threads).")
    print("x pandas: time of the faster pandas configuration / time of the pass (wall, then CPU).\n")

    for name, path in paths.items():
        for th in sorted({1, threads}):
            rss = measure_rss(path, th)
            arrays_mb = rss["max_atoms"] * len(COLUMNS) * 8 / 1e6
            print(f"peak RSS, {name}, {th} thread(s): {rss['peak_kib'] / 1024:.0f} MiB total, "
                  f"+{(rss['peak_kib'] - rss['base_kib']) / 1024:.0f} MiB over the imported baseline "
                  f"(file {path.stat().st_size / 1e6:.0f} MB; one frame: {rss['frame_text_bytes'] / 1e6:.1f} MB "
                  f"of text, {arrays_mb:.1f} MB of arrays)")


if __name__ == "__main__":
    main()
