"""Peak resident memory of the preset ``dust-paper``'s whole path, phase by phase.

    python benchmarks/bench_dust_memory.py                       # 2 x 256,000 grains, 80 steps
    python benchmarks/bench_dust_memory.py --steps 160 --root /tmp/dust-mem
    python benchmarks/bench_dust_memory.py --set aggregates.sizes=[4000,4000]   # a quick look

The scene is ``dust-paper`` itself (two BPCA aggregates of 256,000 ice grains, same seed, same
set-up) run through ``orchestrator.api.run`` under a temporary run root, with the run cut to
``--steps`` steps (the case would take ~9 CPU-hours; 80 steps include a neighbour-list rebuild,
whose grid is a transient of every long run, and the two-thirds check of the resumed half;
12 steps missed the rebuild). Three fresh processes, started the way
the real run is (``MALLOC_MMAP_THRESHOLD_=1048576 NUMBA_NUM_THREADS=1``):

1. **baseline**: the interpreter with numpy, numba, the orchestrator and the
   compiled kernel loaded, nothing else (the fixed cost every sitting pays; the final
   analysis adds pandas and matplotlib, ~50 MiB);
2. **fresh**: generation (or the aggregate cache) and ``collision_setup``, ``initial.dump``,
   the ``Simulation`` (Morton order, overlap check, initial bonds), the first sample, half the
   steps, one checkpoint write; the process then ends itself with ``os._exit`` (a ``kill -9``
   right after the checkpoint);
3. **resume**: the same case run again: its set-up, the restore from the checkpoint, the other
   half of the steps, the final analysis and outputs (remnant analysis, ``remnant.csv``, the
   final and OVITO dumps, ``remnant.png``, ``energy.png``, ``result.json``).

Each phase's peak is the process's VmHWM over that phase (``/proc/self/clear_refs`` ``5``
resets it at the phase's start; tracemalloc would not see numba's or the C libraries'
allocations); nested phases are indented and fold into their parents. The table gives MiB and
bytes per grain of the collision; the process peak over its whole life is the last row of each
process. Linux only.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterator

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: The environment of the real run (one thread; large blocks straight from mmap so that freed
#: arrays go back to the system).
RUN_ENV = {"MALLOC_MMAP_THRESHOLD_": "1048576", "NUMBA_NUM_THREADS": "1"}


# ---------------------------------------------------------------------------- measuring
def _status_kib(key: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"/proc/self/status has no {key}")


def _reset_peak() -> None:
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")


class PhaseTracker:
    """Peak RSS per (possibly nested) phase of this process, from VmHWM."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self._open: list[dict[str, Any]] = []
        self.life_peak = _status_kib("VmHWM")

    def _fold(self) -> None:
        """Fold the peak since the last reset into every open phase, then reset it."""
        hwm = _status_kib("VmHWM")
        self.life_peak = max(self.life_peak, hwm)
        for row in self._open:
            row["peak_kib"] = max(row["peak_kib"], hwm)
        _reset_peak()

    @contextlib.contextmanager
    def phase(self, name: str) -> Iterator[None]:
        self._fold()
        rss = _status_kib("VmRSS")
        row = {"phase": name, "depth": len(self._open), "start_kib": rss, "peak_kib": rss,
               "t0": time.perf_counter()}
        self.rows.append(row)
        self._open.append(row)
        try:
            yield
        finally:
            self._fold()
            row["end_kib"] = _status_kib("VmRSS")
            row["seconds"] = time.perf_counter() - row.pop("t0")
            self._open.pop()

    def wrap(self, owner: Any, attr: str, name: str) -> None:
        """Measure every call of ``owner.attr`` as the phase ``name``."""
        inner: Callable = getattr(owner, attr)
        tracker = self

        @functools.wraps(inner)
        def measured(*args: Any, **kwargs: Any) -> Any:
            with tracker.phase(name):
                return inner(*args, **kwargs)

        setattr(owner, attr, measured)

    def report(self) -> dict[str, Any]:
        """The rows so far; phases still open (a process ending itself inside them) are
        closed here."""
        self._fold()
        for row in self._open:
            row["end_kib"] = _status_kib("VmRSS")
            row["seconds"] = time.perf_counter() - row.pop("t0")
            row["phase"] += " (open at the end)"
        return {"rows": self.rows, "life_peak_kib": self.life_peak}


# ---------------------------------------------------------------------------- the child runs
def _instrument(tracker: PhaseTracker, steps: int) -> None:
    """Wrap the dust-paper path's stages; cut the run to ``steps`` steps (half sampled,
    checkpointed at the half)."""
    import jkr_kernel.aggregate_cache as cache
    import jkr_kernel.aggregates as agg
    import jkr_kernel.simulation as simulation
    import orchestrator.api as api
    import orchestrator.engines.kernel as engine
    import orchestrator.kinds.aggregate as kind
    import orchestrator.post.dust as dust

    Kind, Sim = kind.AggregateKind, simulation.Simulation
    real_state = Kind.kernel_state

    def short_state(self: Any, plan: Any) -> dict[str, Any]:
        st = real_state(self, plan)
        st.update(steps=steps, callback_every=max(1, steps // 2))
        return st

    Kind.kernel_state = short_state
    for owner, attr, name in [
            (engine, "initial_state", "set-up (aggregates, collision_setup)"),
            (cache, "cached_aggregate", "aggregate (generated or cached)"),
            (agg, "bonded_at_equilibrium", "bonded_at_equilibrium"),
            (agg, "collision_setup", "collision_setup"),
            (engine.KernelEngine, "prepare", "kernel.json + initial.dump"),
            (engine, "make_simulation", "Simulation construction"),
            (Sim, "_spatially_ordered", "Morton order"),
            (Sim, "_check_overlaps", "overlap check"),
            (Sim, "_initial_pairs", "initial bonds"),
            (Sim, "_allocate", "kernel arrays"),
            (Sim, "_start", "first forces"),
            (engine._Session, "__init__", "session (recorder, first sample / restore)"),
            (engine.CaseCheckpoint, "load", "checkpoint headers + extra"),
            (Sim, "restore_checkpoint", "restore_checkpoint"),
            (engine._Session, "run", "stepping"),
            (engine._Recorder, "sample", "sample"),
            (engine._Session, "save", "checkpoint write"),
            (engine._Recorder, "metrics", "final analysis and outputs"),
            (engine, "_write_dump", "dump frame (initial or final)"),
            (dust, "_history_metrics", "remnant history, remnant.csv"),
            (dust, "write_remnant_dump", "remnant.dump (OVITO)"),
            (dust, "draw_remnant", "remnant.png"),
            (dust, "_plot_energy", "energy.png"),
            (kind, "_compression", "compression metrics"),
            (api, "atomic_write_json", "result.json"),
    ]:
        tracker.wrap(owner, attr, name)


def _skip_fractal_dimensions() -> None:
    """Replace the correlation dimension (four of them at the end of a dust case: minutes
    each at 256,000 grains on a loaded core) by None; its two k-d trees are ~100 B/grain."""
    import orchestrator.post.aggregate_structure as structure
    import orchestrator.post.dust_compression as compression

    def none(*_args: Any, **_kwargs: Any) -> None:
        return None

    structure.correlation_dimension = none
    compression.correlation_dimension = none


def child(mode: str, root: Path, steps: int, overrides: list[str], out: Path,
          skip_dimensions: bool = False) -> None:
    """One measured process: ``baseline``, ``fresh`` (ends itself after the checkpoint) or
    ``resume``."""
    tracker = PhaseTracker()
    with tracker.phase("imports + compiled kernel"):
        import numba  # noqa: F401
        import numpy  # noqa: F401

        import orchestrator.api as api
        from jkr_kernel.codegen import kernel_for
        from jkr_kernel.model import ContactModel
        from orchestrator.engines.kernel import CaseCheckpoint
        from orchestrator.engines.kernel_setup import grain_material, kernel_effects

        _, plan, _ = api._prepare("dust-paper", overrides, None)
        kernel_for(ContactModel.build(grain_material(plan), kernel_effects(plan),
                                      None).kernel_spec(None))
    if mode != "baseline":
        _instrument(tracker, steps)
        if skip_dimensions:
            _skip_fractal_dimensions()
        real_save = CaseCheckpoint.save

        def save_then_die(self: Any, *args: Any, **kwargs: Any) -> None:
            real_save(self, *args, **kwargs)
            if mode == "fresh":   # a kill -9 right after the checkpoint is on disk
                out.write_text(json.dumps(tracker.report()))
                os._exit(0)

        CaseCheckpoint.save = save_then_die
        with tracker.phase("orchestrator.api.run"):
            api.run("dust-paper", root, overrides=overrides, checkpoint_every=None,
                    checkpoint_every_steps=max(1, steps // 2))
    out.write_text(json.dumps(tracker.report()))


# ---------------------------------------------------------------------------- the parent
def _grains(overrides: list[str]) -> int:
    from orchestrator.scene.loader import load_scene

    return int(sum(load_scene("dust-paper", overrides).aggregates.sizes))


def _run_child(mode: str, args: argparse.Namespace, out: Path) -> dict[str, Any]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", mode, "--root",
           str(args.root), "--steps", str(args.steps), "--json", str(out)]
    for o in args.set:
        cmd += ["--set", o]
    if args.skip_fractal_dimensions:
        cmd.append("--skip-fractal-dimensions")
    env = {**os.environ, **RUN_ENV, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=str(ROOT))
    res = json.loads(out.read_text())
    res["seconds"] = time.perf_counter() - t0
    return res


def _table(mode: str, res: dict[str, Any], n: int, base_kib: int) -> list[str]:
    lines = [f"\n## {mode} process ({res['seconds']:.0f} s)",
             "| phase | s | RSS at start MiB | peak MiB | peak B/grain | peak above baseline "
             "B/grain | RSS at end MiB |", "|---|---|---|---|---|---|---|"]
    for row in res["rows"]:
        pk = row["peak_kib"] * 1024
        lines.append(f"| {'&nbsp;&nbsp;' * row['depth']}{row['phase']} | {row['seconds']:.1f} "
                     f"| {row['start_kib'] / 1024:.0f} | {pk / 2**20:.0f} | {pk / n:.0f} "
                     f"| {(pk - base_kib * 1024) / n:.0f} | {row['end_kib'] / 1024:.0f} |")
    life = res["life_peak_kib"] * 1024
    lines.append(f"| **process peak** | | | **{life / 2**20:.0f}** | **{life / n:.0f}** "
                 f"| {(life - base_kib * 1024) / n:.0f} | |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=80,
                    help="steps of the cut run (>= 2; 80 include a list rebuild)")
    ap.add_argument("--root", type=Path, default=None,
                    help="run root (default: a temporary folder, removed afterwards)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="scene override (e.g. aggregates.sizes=[4000,4000])")
    ap.add_argument("--skip-fractal-dimensions", action="store_true",
                    help="leave out the four correlation dimensions of the final analysis "
                         "(~1.5 min each at 128,000 grains on an idle core, N^1.6)")
    ap.add_argument("--child", choices=("baseline", "fresh", "resume"), help=argparse.SUPPRESS)
    ap.add_argument("--json", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.root, args.steps, args.set, args.json,
              args.skip_fractal_dimensions)
        return
    with contextlib.ExitStack() as stack:
        if args.root is None:
            args.root = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="dustmem")))
        args.root.mkdir(parents=True, exist_ok=True)
        n = _grains(args.set)
        print(f"# dust-paper memory: {n} grains, {args.steps} steps, overrides {args.set}, "
              f"env {RUN_ENV}, fractal dimensions "
              f"{'skipped' if args.skip_fractal_dimensions else 'computed'}, "
              f"load average {os.getloadavg()}", flush=True)
        res = {m: _run_child(m, args, args.root / f"_{m}.json")
               for m in ("baseline", "fresh", "resume")}
    base = res["baseline"]["life_peak_kib"]
    lines = [f"interpreter baseline (numpy, numba, orchestrator, compiled kernel): "
             f"{base / 1024:.0f} MiB = {base * 1024 / n:.0f} B/grain"]
    for mode in ("fresh", "resume"):
        lines += _table(mode, res[mode], n, base)
    worst = max(res[m]["life_peak_kib"] for m in ("fresh", "resume")) * 1024
    lines.append(f"\nwhole life (worst process): {worst / 2**20:.0f} MiB = {worst / n:.0f} "
                 f"B/grain (target 1024 B/grain); load average {os.getloadavg()}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
