"""Benchmark of the numba JKR kernel: head-on collision of two BPCA aggregates.

    python benchmarks/bench_jkr.py                  # 2 x 4000 ice grains, 1 and 2 threads, LAMMPS
    python benchmarks/bench_jkr.py --scaling        # + cost vs N (1e4, 1e5) and bytes per grain
    python benchmarks/bench_jkr.py --scaling --large   # + N = 1e6
    python benchmarks/bench_jkr.py --n-agg 1000 --steps 300 --no-lammps
    python benchmarks/bench_jkr.py --n-agg 256000 --setup-only   # generation and set-up only
    python benchmarks/bench_jkr.py --unordered --bandwidth --pin 0   # + reorder=False, triad
    python benchmarks/bench_jkr.py --n-agg 32000 --handover 0.05 --steps 200 --pin 0

The timed window starts while the aggregates are in contact: the kernel first advances the
set-up by ``--handover`` (default 0.25) of the crossing time (the two half extents along x
over v), the state is cached under benchmarks/_data, and both codes start from it (positions,
velocities, spins; pairs closer than 2 r bonded in the kernel, overlapping pairs in LAMMPS, so
neither gets the other's contact history). Rates are given per wall-clock second and per
CPU-second of the process (the per-core cost with the machine's load taken out).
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


def crossing_steps(c: A.CollisionSetup, v: float, dt: float) -> int:
    """Steps the aggregates' centres take to meet from the set-up at the initial speed: the sum
    of the two half extents along x over v (the crossing time), in steps of dt."""
    half = [0.5 * np.ptp(c.positions[c.labels == k, 0]) for k in (0, 1)]
    return int(round((half[0] + half[1]) / v / dt))


def handover_state(c: A.CollisionSetup, n_agg: int, v: float, seed: int, m: Material,
                   dt: float, dt_frac: float, frac: float, threads: int = 1
                   ) -> tuple[dict, dict]:
    """The collision advanced by ``frac`` of its crossing time (the kernel, 1+ threads), so the
    timed window starts with the aggregates in contact: positions, velocities and spins (in
    the set-up's grain order) and a summary (``threads`` numba threads; the kernel's result
    does not depend on them). Cached under benchmarks/_data (git ignores it) by
    (N, v, seed, dt/t_c, frac). Both codes start from this state as from a fresh set-up:
    pairs closer than 2 r (1 + 1e-9) start in contact (LAMMPS: overlapping pairs), so neither
    gets the other's contact history."""
    steps = int(round(frac * crossing_steps(c, v, dt)))
    key = f"handover_n{n_agg}_v{v:g}_seed{seed}_dt{dt_frac:g}_f{frac:g}_s{steps}.npz"
    path = DATA / key
    if path.exists():
        z = np.load(path)
        info = json.loads(str(z["info"]))
        return {k: z[k] for k in ("positions", "velocities", "omegas")}, info
    if steps == 0:
        st = {"positions": c.positions, "velocities": c.velocities, "omegas": c.omegas}
        return st, {"steps": 0, "counters": {}, "seconds": 0.0}
    t0 = time.perf_counter()
    numba.set_num_threads(threads)
    sim = Simulation(c.positions, c.velocities, None, m, Effects(), dt=dt,
                     energy_check_every=min(steps, 5000))
    sim.run(steps)
    s = sim.state()
    e = sim.energies()
    info = {"steps": steps, "counters": sim.counters, "seconds": time.perf_counter() - t0,
            "kinetic_fraction": (e["kinetic_translational"] / sim.history[0]["kinetic_translational"]
                                 if "kinetic_translational" in e else None)}
    st = {k: s[k] for k in ("positions", "velocities", "omegas")}
    DATA.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, info=json.dumps(info), **st)
    os.replace(tmp, path)
    return st, info


def run_kernel(x, v, w, m, dt, steps, threads, warm=20, reorder=None, memory=None):
    """Atom-steps per second of ``steps`` steps after ``warm`` untimed ones, the simulation,
    the elapsed seconds and what happened in the window; ``memory`` (a dict) receives the
    process peak RSS while the simulation is built and run (bytes) and the build time (s)."""
    numba.set_num_threads(threads)
    with PeakRSS() as peak:
        tb = time.perf_counter()
        sim = Simulation(x, v, w, m, Effects(), dt=dt, energy_check_every=max(steps, 1),
                         max_initial_overlap=0.25 * m.radius, reorder=reorder)
        t_build = time.perf_counter() - tb
        sim.run(warm)
        c0 = sim.counters
        t0 = time.perf_counter()
        p0 = time.process_time()
        sim.run(steps)
        el = time.perf_counter() - t0
        cpu = time.process_time() - p0
    if memory is not None:
        memory.update(peak_rss=peak.peak, build_s=t_build)
    c1 = sim.counters
    window = {"formed": c1["formed"] - c0["formed"], "broken": c1["broken"] - c0["broken"],
              "rebuilds": c1["rebuilds"] - c0["rebuilds"], "contacts": c1["contacts"]}
    window["cpu_rate"] = x.shape[0] * steps / cpu
    return x.shape[0] * steps / el, sim, el, window


def lammps_available() -> bool:
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    try:
        if lib.exists():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
        import lammps  # noqa: F401
        return True
    except (ImportError, OSError):
        return False


def run_lammps(x, v, w, m, dt, steps, warm=10):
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
    if w is not None:
        lmp.scatter_atoms("omega", 1, 3, (ctypes.c_double * (3 * n))(*np.ravel(w).tolist()))
    lmp.command(f"run {warm}")
    t0 = time.perf_counter()
    p0 = time.process_time()
    lmp.command(f"run {steps}")
    el = time.perf_counter() - t0
    cpu = time.process_time() - p0
    lmp.close()
    return n * steps / el, el, n * steps / cpu


def rss() -> int:
    import psutil

    return psutil.Process().memory_info().rss


def kernel_bytes(sim: Simulation) -> int:
    arrs = [sim._x, sim._v, sim._w, sim._f, sim._t, sim._xref, sim._slots, sim._nslot, sim._nbr,
            sim._nnbr, sim._contact_pairs, sim._contact_state]
    return sum(a.nbytes for a in arrs)


def bytes_per_atom_step(sim: Simulation) -> float:
    """Bytes one time step reads and writes per grain, counted from the arrays each pass of
    the step streams through (a model, not a hardware counter): the grain passes read and
    write x, v, omega, write F, T and read x_ref, the slot lists and, per slot, the contact's
    first grain and its row of the step's compact force table (force and two torques); the
    contact pass reads both grains' x, v, omega and the pair indices, reads and writes the
    contact row (all its columns) and writes the compact row; the detection reads, for each
    candidate (an unmarked neighbour-list entry), its (grain, position), the entry and both
    positions."""
    n = sim._x.shape[0]
    npair = sim.n_contacts
    row = sim._contact_state.shape[1] * sim._contact_state.itemsize
    f8 = 8
    i4 = sim._contact_pairs.itemsize
    compact = 9 * f8
    grain = (3 * 2 * 3 + 3 + 3 + 3) * f8 + sim._nslot.itemsize
    grain += float(np.sum(sim._nslot)) / n * (sim._slots.itemsize + i4 + compact)
    pair = npair / n * (2 * 9 * f8 + 3 * i4 + 2 * row + compact)
    unmarked = max(float(np.sum(sim._nnbr[:n])) - npair, 0.0)
    detect = unmarked * (2 * i4 + sim._nbr.itemsize + 2 * 3 * f8) / n
    return grain + pair + detect


def stream_triad_gbs(n_doubles: int, repeat: int = 5) -> float:
    """Memory bandwidth [GB/s] of a one-thread numba stream triad a = b + s c over arrays of
    ``n_doubles`` float64 (24 bytes per element moved: two reads, one write; best of
    ``repeat``)."""
    from numba import njit

    @njit(cache=False)
    def triad(a, b, c, s):
        for k in range(a.shape[0]):
            a[k] = b[k] + s * c[k]

    a = np.zeros(n_doubles)
    b = np.ones(n_doubles)
    c = np.full(n_doubles, 2.0)
    triad(a, b, c, 3.0)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n_doubles / best / 1e9


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-agg", type=int, default=4000, help="grains per aggregate (4000)")
    ap.add_argument("--steps", type=int, default=1000, help="timed kernel steps (1000)")
    ap.add_argument("--lammps-steps", type=int, default=None, help="timed LAMMPS steps (= --steps)")
    ap.add_argument("--v", type=float, default=20.0, help="relative impact speed [m/s] (20)")
    ap.add_argument("--dt-frac", type=float, default=0.02, help="dt / t_c (0.02)")
    ap.add_argument("--threads", default="1,2", help="thread counts to time (1,2)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--handover", type=float, default=0.25,
                    help="fraction of the crossing time the collision is advanced (by the "
                         "kernel) before the timed window, so both codes are timed with the "
                         "aggregates in contact (0.25; 0 = the set-up, the approach)")
    ap.add_argument("--unordered", action="store_true",
                    help="also time the kernel on one thread with reorder=False (the grains in "
                         "the set-up's order)")
    ap.add_argument("--bandwidth", action="store_true",
                    help="measure the memory bandwidth (numba stream triad, one thread) and "
                         "report the share the kernel's modelled traffic reaches")
    ap.add_argument("--pin", default=None,
                    help="CPU list for the timed runs (os.sched_setaffinity, e.g. '0'); "
                         "default: as started")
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
    st, info = handover_state(c, args.n_agg, args.v, args.seed, m, dt, args.dt_frac,
                              args.handover)
    x, v, w = st["positions"], st["velocities"], st["omegas"]
    n = x.shape[0]
    res["handover"] = {"fraction": args.handover, "crossing_steps": crossing_steps(c, args.v, dt),
                       **info}
    print(f"\n# hand-over: the kernel advanced the set-up {info['steps']} steps ("
          f"{args.handover:g} of the crossing time, {crossing_steps(c, args.v, dt)} steps); "
          f"counters then {info['counters']}; both codes start from that state "
          "(positions, velocities, spins; touching pairs bonded)")
    every_cpu = os.sched_getaffinity(0)
    pinned = {int(q) for q in args.pin.split(",")} if args.pin else every_cpu
    # numba's worker threads take the affinity of the thread that starts them: start them
    # unpinned (a short run at the most threads), then pin only the main thread, which runs
    # the one-thread kernel and LAMMPS (os.sched_setaffinity(0) applies to the calling thread)
    run_kernel(x, v, w, m, dt, 2, max(threads), warm=1)
    if args.pin:
        print(f"# one-thread kernel and LAMMPS runs pinned to CPUs {sorted(pinned)}")

    def pin(th: int) -> None:
        os.sched_setaffinity(0, pinned if th == 1 else every_cpu)
    use_lammps = False
    if not args.no_lammps:
        use_lammps = lammps_available()
        if not use_lammps:
            print("  LAMMPS: python module 'lammps' not importable (pip install lammps mpich)")
    layer = None
    rates: dict[str, list[float]] = {}
    peaks: dict[str, int] = {}  # process peak RSS (bytes) per kernel row
    peaks: dict[str, int] = {}
    # repetitions interleave the codes, so that a change of machine load hits all of them
    variants = [(th, None) for th in threads] + ([(1, False)] if args.unordered else [])
    for rep in range(args.repeat):
        for th, reorder in variants:
            pin(th)
            mem: dict = {}
            rate, sim, el, window = run_kernel(x, v, w, m, dt, args.steps, th, reorder=reorder,
                                               memory=mem)
            layer = numba.threading_layer()
            key = f"k{th}" if reorder is None else f"k{th}u"
            peaks[key] = max(peaks.get(key, 0), mem["peak_rss"])
            rates.setdefault(key, []).append(rate)
            rates.setdefault(key + "_cpu", []).append(window.pop("cpu_rate"))
            if reorder is None:
                res.setdefault("bytes_per_atom_step", bytes_per_atom_step(sim))
            tag = "" if reorder is None else ", caller's grain order"
            print(f"  [{rep}] kernel {th} thread(s){tag}: {rate / 1e6:.3f} M atom-steps/s "
                  f"= {rate / n:.3g} steps/s ({el:.2f} s; Simulation built in "
                  f"{mem['build_s']:.1f} s; process peak RSS {mem['peak_rss'] / n:.0f} B/grain; "
                  f"in the window {window}; load {load()[0]:.2f})", flush=True)
        if use_lammps:
            pin(1)
            lam, el, lam_cpu = run_lammps(x, v, w, m, dt, args.lammps_steps or args.steps)
            rates.setdefault("lammps", []).append(lam)
            rates.setdefault("lammps_cpu", []).append(lam_cpu)
            print(f"  [{rep}] LAMMPS 1 core: {lam / 1e6:.3f} M atom-steps/s ({el:.2f} s; "
                  f"{lam_cpu / 1e6:.3f} per CPU-second; load {load()[0]:.2f})", flush=True)
    pin(2)
    keys = [f"k{th}" for th in threads] + (["k1u"] if args.unordered else [])
    rows = [{"code": f"jkr_kernel ({layer})" + (", reorder=False" if k.endswith("u") else ""),
             "threads": int(k[1:].rstrip("u")), "key": k} for k in keys]
    if use_lammps:
        rows.append({"code": "LAMMPS GRANULAR (serial)", "threads": 1, "key": "lammps"})
    for rrow in rows:
        rrow["rates"] = rates[rrow["key"]]
        rrow["cpu_rates"] = rates[rrow["key"] + "_cpu"]
        rrow["median"] = float(np.median(rrow["rates"]))
        rrow["cpu_median"] = float(np.median(rrow["cpu_rates"]))
    base = rows[0]
    lam = rows[-1] if use_lammps else None
    print(f"\nmedians of {args.repeat} interleaved repetitions (wall clock; per CPU-second = "
          "atom-steps / process CPU time, the per-core cost with the machine's load taken out)")
    print("| code | threads | M atom-steps/s (wall) | vs 1 thread (wall) | M atom-steps per "
          "CPU-s | per core vs LAMMPS (CPU time) | per core vs LAMMPS (wall) "
          "| process peak RSS B/grain |")
    print("|---|---|---|---|---|---|---|---|")
    for rrow in rows:
        th = rrow["threads"]
        is_lammps = rrow["key"] == "lammps"
        sp = "-" if is_lammps else f"{rrow['median'] / base['median']:.2f}x"
        vs_cpu = f"{rrow['cpu_median'] / lam['cpu_median']:.2f}x" if lam else "-"
        vs_wall = f"{rrow['median'] / th / lam['median']:.2f}x" if lam else "-"
        mem = peaks.get(rrow["key"])
        print(f"| {rrow['code']} | {th} | {rrow['median'] / 1e6:.3f} | {sp} "
              f"| {rrow['cpu_median'] / 1e6:.3f} | {vs_cpu} | {vs_wall} "
              f"| {'-' if mem is None else f'{mem / n:.0f}'} |")
    res["collision"] = {"n": n, "rows": rows}
    bpa = res.get("bytes_per_atom_step")
    if bpa:
        k1 = rows[0]
        print(f"\nmodelled traffic: {bpa:.0f} bytes per atom-step -> "
              f"{bpa * k1['cpu_median'] / 1e9:.2f} GB/s at the median one-thread rate per "
              "CPU-second")
    if args.bandwidth and bpa:
        pin(1)
        bw = {"dram_gbs": stream_triad_gbs(2**25), "cache_gbs": stream_triad_gbs(2**19)}
        pin(2)
        res["bandwidth"] = bw
        for key, label in (("dram_gbs", "3 x 256 MiB arrays"), ("cache_gbs", "3 x 4 MiB arrays")):
            print(f"stream triad, one thread, {label}: {bw[key]:.2f} GB/s; the kernel's one-thread "
                  f"traffic is {bpa * rows[0]['cpu_median'] / 1e9 / bw[key]:.1%} of it")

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
            rate, sim, el, _ = run_kernel(xt, vt, None, m, dt, steps, th, warm=5)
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
