"""Per-phase profile of the JKR kernel's time step on the bench_jkr collision (in contact).

    python benchmarks/profile_jkr.py --n-agg 32000 --handover 0.05 --steps 600 --threads 1,2

The step of ``advance`` is replayed phase by phase from Python, each phase a call of the
compiled kernel function it is made of (the same functions, in the same order, on the same
arrays, so the trajectory is the kernel's): kick + drift, neighbour-list rebuild (split into
the serial grid sort and the list fill, plus the serial copy of x_ref and the serial re-marking
of contacts), new-contact detection, the contact loop, the removal of broken contacts and the
grain sums + closing kick. For each phase the wall-clock seconds and the process CPU seconds
are summed over the window; the share of the serial passes in the one-thread time bounds the
two-thread speed-up (Amdahl: S <= 1 / (s + (1 - s) / 2)). Python's call overhead (a few us
per call) is part of each phase. The machine load is printed before and after.

With ``--templates A,B`` the kernels generated from two template files are profiled in turn
(interleaved repetitions) and the final states compared bit for bit. Run it twice and trust
the comparison of the second run: a kernel compiled in a process that had already loaded
another kernel variant gave results that differed in the last bits from the same kernel
loaded from the disk cache (seen this session; both loaded from the cache, the comparison
was exact). The process may hang at exit after printing (TBB's finalize, numba issue 10556).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numba  # noqa: E402

import bench_jkr as B  # noqa: E402
from jkr_kernel import Effects, Material, Simulation  # noqa: E402
from jkr_kernel import codegen  # noqa: E402
from jkr_kernel import params as P  # noqa: E402
from jkr_kernel.neighbors import build_grid, build_half_list  # noqa: E402

PHASES = ("kick_drift", "rebuild_grid", "rebuild_fill", "rebuild_xref", "rebuild_mark",
          "detect_new", "pair_forces", "remove_broken", "reduce_kick")
DEFAULT_TEMPLATE = codegen._TEMPLATE
#: passes that run on one thread (rebuild_mark includes the serial listing of the candidates
#: for new contacts, remove_broken the listing after contacts broke)
SERIAL = ("rebuild_grid", "rebuild_xref", "rebuild_mark", "remove_broken")


class Clock:
    """Sums of wall and process-CPU seconds per phase."""

    def __init__(self) -> None:
        self.wall = dict.fromkeys(PHASES, 0.0)
        self.cpu = dict.fromkeys(PHASES, 0.0)
        self._t = self._c = 0.0

    def start(self) -> None:
        self._t = time.perf_counter()
        self._c = time.process_time()

    def stop(self, phase: str) -> None:
        self.wall[phase] += time.perf_counter() - self._t
        self.cpu[phase] += time.process_time() - self._c


def replay(sim: Simulation, steps: int, clock: Clock) -> dict[str, int]:
    """``steps`` steps of ``advance``, phase by phase; returns the window's counters."""
    k = sim.kernel
    s = sim
    s._sync_threads()
    x, v, w, f, t, xref = s._x, s._v, s._w, s._f, s._t, s._xref
    n = x.shape[0]
    ngb = (n + P.BLOCK - 1) // P.BLOCK
    blkmax, blkbad = np.zeros(ngb), np.zeros(ngb, np.int64)
    grain_status, counts = np.zeros(ngb, np.int64), np.zeros(ngb, np.int64)
    prm = s._params
    k.mark_contacts(s._nbr, s._nnbr, s._contact_pairs, s._cnt[P.K_NPAIR])
    listed = hasattr(k, "list_candidates")   # the kernel scans a list of candidates
    if listed:
        cand, ncand = k.list_candidates(s._nbr, s._nnbr, np.empty((0, 2), np.int32))
    compact = hasattr(k, "PF_COLS")        # the grain sums read a compact force table
    pf = np.empty((s._contact_pairs.shape[0], getattr(k, "PF_COLS", 0)))
    rebuilds = 0
    for _ in range(steps):
        clock.start()
        most, bad = k.kick_drift(x, v, w, f, t, xref, blkmax, blkbad, prm)
        clock.stop("kick_drift")
        assert bad < 0
        if most > prm[P.P_HALF_SKIN2]:
            rebuilds += 1
            clock.start()
            build_grid(x, prm[P.P_CUTOFF], max(64, 4 * n))
            clock.stop("rebuild_grid")
            clock.start()
            s._nbr = build_half_list(x, prm[P.P_CUTOFF], s._nbr, s._nnbr, prm[P.P_PAR] > 0.0)
            clock.stop("rebuild_fill")
            clock.start()
            xref[:] = x
            clock.stop("rebuild_xref")
            s._cnt[P.K_REBUILDS] += 1
            clock.start()
            k.mark_contacts(s._nbr, s._nnbr, s._contact_pairs, s._cnt[P.K_NPAIR])
            if listed:
                cand, ncand = k.list_candidates(s._nbr, s._nnbr, cand)
            clock.stop("rebuild_mark")
        clock.start()
        if listed:
            if counts.shape[0] < k._nblocks(cand.shape[0]) + 1:
                counts = np.zeros(k._nblocks(cand.shape[0]) + 1, np.int64)
            s._contact_pairs, s._contact_state, s._slots = k.detect_new(
                x, s._nbr, cand, ncand, s._slots, s._nslot, s._contact_pairs, s._contact_state,
                s._cnt, s._dtot, prm, counts)
        else:
            s._contact_pairs, s._contact_state, s._slots = k.detect_new(
                x, s._nbr, s._nnbr, s._slots, s._nslot, s._contact_pairs, s._contact_state,
                s._cnt, s._dtot, prm, counts)
        clock.stop("detect_new")
        pair_status = np.zeros((k._nblocks(s._contact_pairs.shape[0]) + 1, 2), np.int64)
        if pf.shape[0] < s._contact_pairs.shape[0]:
            pf = np.empty((s._contact_pairs.shape[0], pf.shape[1]))
        tables = (s._contact_pairs, s._contact_state) + ((pf,) if compact else ())
        clock.start()
        nbroken, ovl = k.pair_forces(s._cnt[P.K_NPAIR], x, v, w, f, t, *tables, prm, True,
                                     pair_status)
        clock.stop("pair_forces")
        clock.start()
        if nbroken > 0:
            k.remove_broken(*tables, s._slots, s._nslot, s._cnt, s._dtot, pair_status, s._nbr,
                            s._nnbr)
            if listed:
                cand, ncand = k.list_candidates(s._nbr, s._nnbr, cand)
        clock.stop("remove_broken")
        clock.start()
        bad = k.reduce_kick(x, v, w, f, t, s._slots, s._nslot, *tables, prm, True,
                            grain_status, s._wall_state, s._wall_table)
        clock.stop("reduce_kick")
        assert bad < 0 and ovl < 0
        s._cnt[P.K_STEP] += 1
    s.step += steps
    return {"rebuilds": rebuilds}


def use_template(path: Path | None) -> None:
    """Generate the kernels from the template file ``path`` (None: the package's own), so
    that two versions of a change are profiled in one process, the same sitting."""
    codegen._TEMPLATE = DEFAULT_TEMPLATE if path is None else Path(path).resolve()
    codegen._MODULES.clear()


def profile(x, v, w, m, dt, steps, threads, warm=20) -> tuple[Clock, dict]:
    numba.set_num_threads(threads)
    sim = Simulation(x, v, w, m, Effects(), dt=dt, energy_check_every=10**9,
                     max_initial_overlap=0.25 * m.radius)
    sim.run(warm)
    replay(sim, 2, Clock())      # compile the phase entry points outside the window
    clock = Clock()
    c0 = sim.counters
    info = replay(sim, steps, clock)
    c1 = sim.counters
    info.update(formed=c1["formed"] - c0["formed"], broken=c1["broken"] - c0["broken"],
                contacts=c1["contacts"])
    info["final"] = sim.state()
    return clock, info


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-agg", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--handover", type=float, default=0.25)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--v", type=float, default=20.0)
    ap.add_argument("--dt-frac", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--templates", default=None,
                    help="comma-separated kernel template files to compare (A/B of a change, "
                         "interleaved; the first is the reference of the bit-identity check); "
                         "default: the package's template")
    args = ap.parse_args(argv)
    m = Material.ice()
    dt = args.dt_frac * m.jkr_time
    c = B.scene(args.n_agg, args.v, args.seed, m)
    st, _ = B.handover_state(c, args.n_agg, args.v, args.seed, m, dt, args.dt_frac, args.handover)
    x, v, w = st["positions"], st["velocities"], st["omegas"]
    n = x.shape[0]
    print(f"# 2 x {args.n_agg}, handover {args.handover}, {args.steps} steps; load "
          f"{os.getloadavg()}")
    templates = args.templates.split(",") if args.templates else [None]
    reference: dict = {}
    for rep in range(args.repeat):
        for th, tpl in [(int(q), tpl) for q in args.threads.split(",") for tpl in templates]:
            use_template(tpl)
            clock, info = profile(x, v, w, m, dt, args.steps, th)
            final = info.pop("final")
            reference.setdefault(th, final)
            same = all(np.array_equal(final[q], reference[th][q]) for q in final)
            if not same:
                print("differ:", [q for q in final
                                  if not np.array_equal(final[q], reference[th][q])])
            tw, tc = sum(clock.wall.values()), sum(clock.cpu.values())
            ser = sum(clock.cpu[q] for q in SERIAL) / tc
            print(f"\n[{rep}] {tpl or 'package template'}; final state bit-identical to the "
                  f"first's: {same}")
            print(f"[{rep}] {th} thread(s): {n * args.steps / tw / 1e6:.3f} M atom-steps/s wall, "
                  f"{n * args.steps / tc / 1e6:.3f} per CPU-s; window {info}; serial share of "
                  f"CPU {ser:.1%}; load {os.getloadavg()[0]:.2f}")
            print("| phase | wall s | share of wall | CPU s | CPU/wall | us/step |")
            print("|---|---|---|---|---|---|")
            for q in PHASES:
                print(f"| {q} | {clock.wall[q]:.3f} | {clock.wall[q] / tw:.1%} | "
                      f"{clock.cpu[q]:.3f} | {clock.cpu[q] / max(clock.wall[q], 1e-12):.2f} | "
                      f"{1e6 * clock.wall[q] / args.steps:.0f} |", flush=True)
    print(f"\n# load at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
