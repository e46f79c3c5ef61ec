"""Benchmark of the numba JKR kernel: head-on collision of two BPCA aggregates.

    python benchmarks/bench_jkr.py                  # 2 x 4000 ice grains, 1 and 2 threads, LAMMPS
    python benchmarks/bench_jkr.py --scaling        # + cost vs N (1e4, 1e5) and bytes per grain
    python benchmarks/bench_jkr.py --scaling --large   # + N = 1e6
    python benchmarks/bench_jkr.py --n-agg 1000 --steps 300 --no-lammps
    python benchmarks/bench_jkr.py --n-agg 256000 --setup-only   # generation and set-up only
    python benchmarks/bench_jkr.py --n-agg 256000 --steps 100 --repeat 1 --lammps-steps 50
                                  # the 2 x 256,000 point (dust-paper's size): set-up, steps/s,
                                  # process peak RSS per grain, LAMMPS on the same grains

Measured in one run: the kernel on 1 and 2 threads (numba.set_num_threads) and, when the
``lammps`` module imports (pip ``lammps`` + ``mpich``; libmpi.so.12 is preloaded from the venv's
lib folder), LAMMPS' GRANULAR package on the same configuration (atom_style sphere,
pair_style granular with jkr + damping viscoelastic + tangential mindlin + rolling sds +
twisting marshall, fix nve/sphere, same dt, skin and neighbour checks every step), serial.
The models differ in detail (LAMMPS' tangential/rolling/twisting laws are not Wada's pointer
springs), so the comparison is one of cost per atom-step for a comparable contact model, not of
results. Before the timings the set-up is measured: generating the two aggregates (fresh, not
from the cache), placing them (``collision_setup``), and the peak resident memory of each stage
(sampled every 5 ms) per grain of the collision. The machine load (os.getloadavg) is printed before and after: other jobs on the same
cores distort the numbers, most of all the 2-thread ones.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numba  # noqa: E402

from jkr_kernel import Effects, Material, Simulation  # noqa: E402
from jkr_kernel import aggregates as A  # noqa: E402
from jkr_kernel.aggregate_cache import cached_aggregate  # noqa: E402

DATA = Path(__file__).resolve().parent / "_data"


def load() -> tuple[float, float, float]:
    return os.getloadavg()


def aggregates(n: int, radius: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two BPCA aggregates (seeds ``seed``, ``seed + 1``), from the aggregate cache under
    benchmarks/_data (which git ignores)."""
    return (cached_aggregate("BPCA", n, radius, seed=seed, root=DATA),
            cached_aggregate("BPCA", n, radius, seed=seed + 1, root=DATA))


def scene(n_agg: int, v: float, seed: int, m: Material) -> A.CollisionSetup:
    a, b = aggregates(n_agg, m.radius, seed)
    return A.collision_setup(a, b, m.radius, v, seed=seed + 2, gap=0.05 * m.radius)


class PeakRSS:
    """Peak resident set size [bytes] of this process while the ``with`` block runs (a thread
    samples it every ``every`` s; the process-wide ru_maxrss cannot be reset between stages)."""

    def __init__(self, every: float = 0.005):
        self.every = every
        self.start = self.peak = rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)

    def _sample(self) -> None:
        while not self._stop.wait(self.every):
            self.peak = max(self.peak, rss())

    def __enter__(self) -> "PeakRSS":
        self.start = self.peak = rss()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, rss())


def setup_point(n_agg: int, v: float, seed: int, m: Material) -> tuple[dict, A.CollisionSetup]:
    """Time and peak memory of generating two BPCA aggregates (fresh) and placing them."""
    A.collision_setup(A.bpca(50, m.radius, 0), A.bpca(50, m.radius, 1), m.radius, v)  # compile
    with PeakRSS() as gen:
        t0 = time.perf_counter()
        a = A.bpca(n_agg, m.radius, seed=seed)
        b = A.bpca(n_agg, m.radius, seed=seed + 1)
        t_gen = time.perf_counter() - t0
    with PeakRSS() as put:
        t0 = time.perf_counter()
        c = A.collision_setup(a, b, m.radius, v, seed=seed + 2, gap=0.05 * m.radius)
        t_put = time.perf_counter() - t0
    n = 2 * n_agg
    row = {"n": n, "generation_s": t_gen, "setup_s": t_put,
           "generation_peak_bytes_per_grain": (gen.peak - gen.start) / n,
           "setup_peak_bytes_per_grain": (put.peak - put.start) / n,
           "process_peak_rss_mib": max(gen.peak, put.peak) / 2**20}
    return row, c


def print_setup(row: dict) -> None:
    print("| N | generation s (2 x bpca) | collision_setup s | generation peak B/grain "
          "| set-up peak B/grain | process peak RSS MiB |")
    print("|---|---|---|---|---|---|")
    print(f"| {row['n']} | {row['generation_s']:.2f} | {row['setup_s']:.2f} "
          f"| {row['generation_peak_bytes_per_grain']:.0f} | {row['setup_peak_bytes_per_grain']:.0f} "
          f"| {row['process_peak_rss_mib']:.0f} |", flush=True)


def tiled(c: A.CollisionSetup, copies: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``copies`` non-interacting copies of a collision on a cubic grid."""
    ext = c.positions.max(axis=0) - c.positions.min(axis=0) + 10 * radius
    k = int(np.ceil(copies ** (1 / 3)))
    xs, vs = [], []
    for q in range(copies):
        off = np.array([q % k, (q // k) % k, q // (k * k)]) * ext
        xs.append(c.positions + off)
        vs.append(c.velocities)
    return np.vstack(xs), np.vstack(vs)


def run_kernel(x, v, m, dt, steps, threads, warm=20, memory=None):
    """Atom-steps per second of ``steps`` steps after ``warm`` untimed ones; ``memory`` (a
    dict) receives the peak RSS while the simulation is built and run, and the build time."""
    numba.set_num_threads(threads)
    with PeakRSS() as peak:
        t0 = time.perf_counter()
        sim = Simulation(x, v, None, m, Effects(), dt=dt, energy_check_every=max(steps, 1))
        t_build = time.perf_counter() - t0
        sim.run(warm)
        t0 = time.perf_counter()
        sim.run(steps)
        el = time.perf_counter() - t0
    if memory is not None:
        memory.update(peak_rss=peak.peak, build_s=t_build)
    return x.shape[0] * steps / el, sim, el


def lammps_available() -> bool:
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    try:
        if lib.exists():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
        import lammps  # noqa: F401
        return True
    except (ImportError, OSError):
        return False


def run_lammps(x, v, m, dt, steps, warm=10):
    import lammps

    r = m.radius
    lo = x.min(axis=0) - 50 * r
    hi = x.max(axis=0) + 50 * r
    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.commands_string(f"""
units si
atom_style sphere
atom_modify map array
boundary f f f
newton off
comm_modify vel yes
region box block {lo[0]} {hi[0]} {lo[1]} {hi[1]} {lo[2]} {hi[2]} units box
create_box 1 box
""")
    n = x.shape[0]
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x.ravel().tolist(), v.ravel().tolist())
    lmp.commands_string(f"""
set type 1 diameter {2 * r}
set type 1 density {m.density}
pair_style granular
pair_coeff * * jkr {m.youngs_modulus} 0.0 {m.poisson} {m.surface_energy} damping viscoelastic tangential mindlin NULL 0.0 0.5 rolling sds {m.k_roll} 0.0 0.1 twisting marshall
neighbor {0.2 * r} bin
neigh_modify delay 0 every 1 check yes
fix 1 all nve/sphere
timestep {dt}
thermo {steps + warm}
""")
    lmp.command(f"run {warm}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps}")
    el = time.perf_counter() - t0
    lmp.close()
    return n * steps / el, el


def rss() -> int:
    import psutil

    return psutil.Process().memory_info().rss


def kernel_bytes(sim: Simulation) -> int:
    arrs = [sim._x, sim._v, sim._w, sim._f, sim._t, sim._xref, sim._slots, sim._nslot, sim._nbr,
            sim._nnbr, sim._contact_pairs, sim._contact_state]
    return sum(a.nbytes for a in arrs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-agg", type=int, default=4000, help="grains per aggregate (4000)")
    ap.add_argument("--steps", type=int, default=1000, help="timed kernel steps (1000)")
    ap.add_argument("--lammps-steps", type=int, default=None, help="timed LAMMPS steps (= --steps)")
    ap.add_argument("--v", type=float, default=20.0, help="relative impact speed [m/s] (20)")
    ap.add_argument("--dt-frac", type=float, default=0.02, help="dt / t_c (0.02)")
    ap.add_argument("--threads", default="1,2", help="thread counts to time (1,2)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repetitions (3)")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--scaling", action="store_true", help="cost vs N (1e4, 1e5) and memory")
    ap.add_argument("--large", action="store_true", help="with --scaling: also N = 1e6")
    ap.add_argument("--scaling-threads", type=int, default=1, help="threads for --scaling (1)")
    ap.add_argument("--setup-only", action="store_true",
                    help="measure aggregate generation and collision set-up only, then stop")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)

    m = Material.ice()
    dt = args.dt_frac * m.jkr_time
    threads = [int(t) for t in args.threads.split(",")]
    res: dict = {"load_start": load(), "cpus": os.cpu_count(),
                 "numba_threads": numba.config.NUMBA_NUM_THREADS, "rss_start": rss()}
    print(f"# jkr_kernel benchmark: 2 x {args.n_agg} BPCA ice grains (r = 0.1 um), v = {args.v} "
          f"m/s, dt = {args.dt_frac} t_c = {dt:.3e} s")
    print(f"# cpus {os.cpu_count()}, numba threads {numba.config.NUMBA_NUM_THREADS}, "
          f"load average {res['load_start']}, RSS after the imports "
          f"{res['rss_start'] / 2**20:.0f} MiB")
    print(f"\n# set-up: two BPCA aggregates of {args.n_agg} (generated fresh), placed with "
          "collision_setup")
    res["setup"], _ = setup_point(args.n_agg, args.v, args.seed, m)
    print_setup(res["setup"])
    if args.setup_only:
        res["load_end"] = load()
        print(f"\n# load average at the end {res['load_end']}")
        if args.json:
            args.json.write_text(json.dumps(res, indent=2, default=float))
        return 0
    c = scene(args.n_agg, args.v, args.seed, m)
    x, v = c.positions, c.velocities
    n = x.shape[0]
    use_lammps = False
    if not args.no_lammps:
        use_lammps = lammps_available()
        if not use_lammps:
            print("  LAMMPS: python module 'lammps' not importable (pip install lammps mpich)")
    layer = None
    rates: dict[str, list[float]] = {}
    peaks: dict[str, int] = {}
    # repetitions interleave the codes, so that a change of machine load hits all of them
    for rep in range(args.repeat):
        for th in threads:
            mem: dict = {}
            rate, sim, el = run_kernel(x, v, m, dt, args.steps, th, memory=mem)
            layer = numba.threading_layer()
            rates.setdefault(f"k{th}", []).append(rate)
            peaks[f"k{th}"] = max(peaks.get(f"k{th}", 0), mem["peak_rss"])
            print(f"  [{rep}] kernel {th} thread(s): {rate / 1e6:.3f} M atom-steps/s = "
                  f"{rate / n:.3g} steps/s ({el:.2f} s; Simulation built in {mem['build_s']:.1f} s; "
                  f"process peak RSS {mem['peak_rss'] / n:.0f} B/grain; {sim.counters}; "
                  f"load {load()[0]:.2f})", flush=True)
            del sim
        if use_lammps:
            lam, el = run_lammps(x, v, m, dt, args.lammps_steps or args.steps)
            rates.setdefault("lammps", []).append(lam)
            print(f"  [{rep}] LAMMPS 1 core: {lam / 1e6:.3f} M atom-steps/s ({el:.2f} s; "
                  f"load {load()[0]:.2f})", flush=True)
    rows = [{"code": f"jkr_kernel ({layer})", "threads": th, "rates": rates[f"k{th}"],
             "peak_rss_bytes_per_grain": peaks[f"k{th}"] / n} for th in threads]
    if use_lammps:
        rows.append({"code": "LAMMPS GRANULAR (serial)", "threads": 1, "rates": rates["lammps"]})
    for rrow in rows:
        rrow["best"] = max(rrow["rates"])
        rrow["median"] = float(np.median(rrow["rates"]))
    base = rows[0]["best"]
    lam = rows[-1]["best"] if use_lammps else None
    lam_med = rows[-1]["median"] if use_lammps else None
    print(f"\nbest (median) of {args.repeat} interleaved repetitions:")
    print("| code | threads | M atom-steps/s | steps/s | vs 1 thread | per core vs LAMMPS "
          "| process peak RSS B/grain |")
    print("|---|---|---|---|---|---|---|")
    for rrow in rows:
        th = rrow["threads"]
        vs_l = (f"{rrow['best'] / th / lam:.2f}x ({rrow['median'] / th / lam_med:.2f}x)"
                if lam else "-")
        sp = "-" if rrow["code"].startswith("LAMMPS") else f"{rrow['best'] / base:.2f}x"
        mem = rrow.get("peak_rss_bytes_per_grain")
        print(f"| {rrow['code']} | {th} | {rrow['best'] / 1e6:.3f} ({rrow['median'] / 1e6:.3f}) "
              f"| {rrow['best'] / n:.3g} | {sp} | {vs_l} | {'-' if mem is None else f'{mem:.0f}'} |")
    res["collision"] = {"n": n, "rows": rows}

    if args.scaling:
        targets = [10_000, 100_000] + ([1_000_000] if args.large else [])
        th = args.scaling_threads
        numba.set_num_threads(th)
        print(f"\n# cost vs N ({th} thread(s)); tiles of the 2 x {args.n_agg} collision")
        print("| N | steps | M atom-steps/s | ns per atom-step | RSS bytes/grain | array bytes/grain |")
        print("|---|---|---|---|---|---|")
        scal = []
        for target in targets:
            copies = max(1, int(round(target / n)))
            r0 = rss()
            xt, vt = tiled(c, copies, m.radius)
            steps = max(20, int(args.steps * 8000 / xt.shape[0]))
            rate, sim, el = run_kernel(xt, vt, m, dt, steps, th, warm=5)
            r1 = rss()
            row = {"n": xt.shape[0], "steps": steps, "rate": rate,
                   "ns_per_atom_step": 1e9 / rate * th,
                   "rss_bytes_per_grain": (r1 - r0) / xt.shape[0],
                   "array_bytes_per_grain": kernel_bytes(sim) / xt.shape[0]}
            scal.append(row)
            print(f"| {row['n']} | {steps} | {rate / 1e6:.3f} | {row['ns_per_atom_step']:.0f} "
                  f"| {row['rss_bytes_per_grain']:.0f} | {row['array_bytes_per_grain']:.0f} |",
                  flush=True)
            del sim, xt, vt
        res["scaling"] = scal
    res["load_end"] = load()
    print(f"\n# load average at the end {res['load_end']}")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
