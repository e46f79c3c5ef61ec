"""Checkpoints and progress of long kernel runs (aggregate scenes; pair and drop runs take
seconds and sample their whole trajectory, and write none).

A kernel run writes ``checkpoint.npz`` into its case directory every
:attr:`CheckpointPolicy.every_s` seconds of wall time (or every ``every_steps`` steps, for
tests), atomically (temporary file + rename): the simulation's complete state
(:meth:`jkr_kernel.Simulation.save_checkpoint`: every array it holds, the contact table with
its springs, the neighbour list, the energy books) and the recorder's samples (energy rows,
remnant history, the length of ``trajectory.dump`` at that step). Running the same case again
after the process was killed continues from the last checkpoint, and the continued run is
bit-identical to an uninterrupted one. SIGTERM during the run loop writes a checkpoint at the
next consistent point and ends the process with 143 (the case is ``interrupted``). The
checkpoint is removed when the case finishes.

Progress goes to ``progress.log`` in the case directory (step, rate, ETA, memory), one line
at every checkpoint and at least every :data:`LOG_EVERY_S` seconds; never into result files.
"""
from __future__ import annotations

import datetime as _dt
import math
import resource
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CHECKPOINT_FILE = "checkpoint.npz"
PROGRESS_FILE = "progress.log"
#: Default wall time between checkpoints, s.
DEFAULT_EVERY_S = 300.0
#: Most seconds between two progress lines.
LOG_EVERY_S = 60.0
#: Work between two looks at the clock: about this many grain-steps (~1 s of kernel time).
POLL_GRAIN_STEPS = 4_000_000


@dataclass(frozen=True)
class CheckpointPolicy:
    """When a run writes a checkpoint.

    Attributes
    ----------
    every_s : float or None
        Wall time between checkpoints, s (None: not by time).
    every_steps : int or None
        Steps between checkpoints (None: not by steps; for tests).
    """

    every_s: float | None = DEFAULT_EVERY_S
    every_steps: int | None = None

    def __post_init__(self) -> None:
        if self.every_s is not None and not self.every_s > 0:
            raise ValueError(f"checkpoint every_s = {self.every_s!r}: must be > 0 s or None")
        if self.every_steps is not None and self.every_steps < 1:
            raise ValueError(f"checkpoint every_steps = {self.every_steps!r}: must be >= 1")

    @property
    def enabled(self) -> bool:
        """Whether checkpoints are written at all."""
        return self.every_s is not None or self.every_steps is not None

    def due(self, steps_since: int, seconds_since: float) -> bool:
        """Whether a checkpoint is due ``steps_since`` steps and ``seconds_since`` s after
        the last one."""
        by_steps = self.every_steps is not None and steps_since >= self.every_steps
        by_time = self.every_s is not None and seconds_since >= self.every_s
        return steps_since > 0 and (by_steps or by_time)


def poll_interval(sample_every: int, n_grains: int, every_steps: int | None = None) -> int:
    """Steps between two callbacks of a run: the largest divisor of ``sample_every`` (so the
    samples stay where they were) that is at most ~:data:`POLL_GRAIN_STEPS` / N steps of work
    (and at most ``every_steps``)."""
    target = max(1, POLL_GRAIN_STEPS // max(1, n_grains))
    if every_steps is not None:
        target = min(target, every_steps)
    if sample_every <= target:
        return sample_every
    best = 1
    for k in range(1, math.isqrt(sample_every) + 1):
        if sample_every % k == 0:
            for d in (k, sample_every // k):
                if best < d <= target:
                    best = d
    return best


def peak_rss_bytes() -> int:
    """Peak resident memory of this process, bytes (Linux ``ru_maxrss`` is in KiB)."""
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def current_rss_bytes() -> int:
    """Resident memory of this process now, bytes (``VmRSS`` of ``/proc/self/status``; 0
    where that file does not exist)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _hms(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class ProgressLog:
    """Appends progress lines (step, rate of this sitting, ETA, peak memory) to
    ``progress.log``.

    Parameters
    ----------
    path : Path
        The log file (appended to; a resumed run continues it).
    total : int
        Steps of the whole run.
    start_step : int
        Step this sitting starts from (0, or the checkpoint's).
    n_grains : int
        Grains (for the memory per grain).
    """

    def __init__(self, path: Path, total: int, start_step: int, n_grains: int):
        self.path, self.total, self.n = path, int(total), int(n_grains)
        self.start_step = int(start_step)
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def line(self, step: int, note: str = "") -> str:
        """The progress line at ``step``."""
        elapsed = time.perf_counter() - self.t0
        done = step - self.start_step
        rate = done / elapsed if elapsed > 0 and done > 0 else float("nan")
        eta = (self.total - step) / rate if rate > 0 else float("nan")
        now = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        rss, now_rss = peak_rss_bytes(), current_rss_bytes()
        speed = (f"{rate:.3g} steps/s ({rate * self.n / 1e6:.3g} M grain-steps/s) this sitting"
                 if math.isfinite(rate) else "rate not yet known this sitting")
        return (f"{now} step {step}/{self.total} ({100.0 * step / max(1, self.total):.2f} %) "
                f"{speed}, ETA {_hms(eta)}, RSS {now_rss / 2**20:.0f} MiB "
                f"({now_rss / self.n:.0f} B/grain), peak of the sitting {rss / 2**20:.0f} MiB "
                f"({rss / self.n:.0f} B/grain)" + (f", {note}" if note else ""))

    def write(self, step: int, note: str = "", force: bool = False) -> None:
        """Append a line when ``force`` or :data:`LOG_EVERY_S` passed since the last one."""
        now = time.perf_counter()
        if not force and now - self.last < LOG_EVERY_S:
            return
        self.last = now
        with open(self.path, "a") as fh:
            fh.write(self.line(step, note) + "\n")


class CaseCheckpoint:
    """The checkpoint file of one case directory and when to write it.

    Parameters
    ----------
    directory : Path
        The case directory.
    policy : CheckpointPolicy
        When to write.
    """

    def __init__(self, directory: Path, policy: CheckpointPolicy):
        self.path = directory / CHECKPOINT_FILE
        self.policy = policy
        self.last_step = 0
        self.last_time = time.perf_counter()
        self.written = 0

    def load(self) -> Any:
        """The case's checkpoint (a :class:`jkr_kernel.checkpoint.Checkpoint`) or None."""
        from jkr_kernel.checkpoint import load

        return load(self.path, with_arrays=False) if self.path.exists() else None

    def start_at(self, step: int) -> None:
        """Count the next interval from ``step`` (the step the run starts or resumes at)."""
        self.last_step = int(step)
        self.last_time = time.perf_counter()

    def due(self, step: int) -> bool:
        """Whether a checkpoint is due at ``step``."""
        return self.policy.enabled and self.policy.due(step - self.last_step,
                                                       time.perf_counter() - self.last_time)

    def save(self, sim: Any, extra: dict[str, Any], extra_meta: dict[str, Any]) -> None:
        """Write the checkpoint of ``sim`` with the recorder's ``extra`` arrays and data."""
        sim.save_checkpoint(self.path, extra=extra, extra_meta=extra_meta)
        self.written += 1
        self.start_at(sim.step)

    def remove(self) -> None:
        """Delete the checkpoint (the case finished)."""
        self.path.unlink(missing_ok=True)
