"""How to run LIGGGHTS (the profile, after ASE): binary, MPI prefix, version, process handling.

The profile knows nothing about scenes; it runs a deck that is already on disk, in its own
working directory, with the screen captured to a file (never ``-screen none``: the Debian
3.8.0 build segfaults with it while a ``fix insert/*`` runs).
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Callable

from ...errors import ProgramNotFoundError, RunFailedError
from .logparse import parse_version

INSTALL_HINT = "sudo apt-get install -y --no-install-recommends liggghts"
MPI_INSTALL_HINT = "sudo apt-get install -y --no-install-recommends openmpi-bin"
SCREEN_FILE = "screen.txt"
STDERR_FILE = "stderr.txt"
LOG_FILE = "log.lammps"


@dataclass(frozen=True)
class ProcessOutcome:
    """What a finished process left: exit code, wall time (s), and the paths of its outputs."""

    returncode: int
    wall_time_s: float
    screen: Path
    stderr: Path
    log: Path
    argv: list[str] = field(default_factory=list)
    peak_rss_bytes: int = 0

    @property
    def crashed(self) -> bool:
        """Killed by a signal (negative code, or a shell-style 128 + signal number)."""
        return self.returncode < 0 or self.returncode >= 128


def signal_name(returncode: int) -> str:
    """Human name of the signal behind a crash exit code (139 -> 'SIGSEGV')."""
    num = -returncode if returncode < 0 else returncode - 128
    try:
        return signal.Signals(num).name
    except ValueError:
        return f"signal {num}"


@lru_cache(maxsize=8)
def _version_of(binary: str) -> str:
    proc = subprocess.run([binary, "-log", "none"], input=b"", capture_output=True, timeout=60)
    text = proc.stdout.decode(errors="replace") + proc.stderr.decode(errors="replace")
    return parse_version(text) or "unknown"


@dataclass(frozen=True)
class LiggghtsProfile:
    """How to launch LIGGGHTS.

    Parameters
    ----------
    binary
        The LIGGGHTS executable (name on PATH or a path).
    np
        MPI ranks; 1 runs serially without ``mpirun``.
    mpirun
        The MPI launcher.
    mpi_args
        Extra launcher arguments (``--allow-run-as-root`` is added for root automatically).
    """

    binary: str = "liggghts"
    np: int = 1
    mpirun: str = "mpirun"
    mpi_args: tuple[str, ...] = ()

    def resolve_binary(self) -> str:
        """Absolute path of the binary, or :class:`ProgramNotFoundError` with the install command."""
        path = shutil.which(self.binary)
        if path is None:
            raise ProgramNotFoundError(
                f"LIGGGHTS ('{self.binary}') is not on PATH. Install it with:\n    {INSTALL_HINT}")
        return path

    def prefix(self) -> list[str]:
        """The MPI prefix, empty for serial runs."""
        if self.np <= 1:
            return []
        launcher = shutil.which(self.mpirun)
        if launcher is None:
            raise ProgramNotFoundError(
                f"MPI launcher '{self.mpirun}' is not on PATH (needed for np = {self.np}). "
                f"Install it with:\n    {MPI_INSTALL_HINT}")
        extra = list(self.mpi_args)
        if hasattr(os, "geteuid") and os.geteuid() == 0 and "--allow-run-as-root" not in extra:
            extra.append("--allow-run-as-root")
        return [launcher, "-np", str(self.np), *extra]

    def argv(self, deck_name: str) -> list[str]:
        """The full command line for a deck in the working directory.

        LIGGGHTS writes its screen through C stdio, block-buffered into a file, and an
        ``ERROR on proc N`` ends in ``MPI_Abort`` without flushing: the error line would be
        lost.  ``stdbuf -oL`` (coreutils) makes the screen line-buffered when available.
        """
        unbuffer = [shutil.which("stdbuf"), "-oL"] if shutil.which("stdbuf") else []
        return [*self.prefix(), *unbuffer, self.resolve_binary(), "-in", deck_name, "-log", LOG_FILE]

    def version(self) -> str:
        """LIGGGHTS' version string, e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``."""
        return _version_of(self.resolve_binary())

    def run(self, workdir: Path, deck_name: str, *, timeout: float | None = None,
            on_output: Callable[[str], None] | None = None, poll_s: float = 0.5) -> ProcessOutcome:
        """Run a deck in ``workdir``; stdout to ``screen.txt``, stderr to ``stderr.txt``.

        ``on_output`` receives each new chunk of the log while the process runs (progress; the
        log is flushed at every thermo line by ``thermo_modify flush yes``, the screen file is
        block-buffered by the C library).
        A timeout or Ctrl-C kills the whole process group; a timeout raises RunFailedError.
        """
        argv = self.argv(deck_name)
        screen, stderr, log = workdir / SCREEN_FILE, workdir / STDERR_FILE, workdir / LOG_FILE
        t0 = time.perf_counter()
        with open(screen, "wb") as out, open(stderr, "wb") as err:
            proc = subprocess.Popen(argv, cwd=workdir, stdout=out, stderr=err,
                                    stdin=subprocess.DEVNULL, start_new_session=True,
                                    preexec_fn=_die_with_parent)
            try:
                peak = self._wait(proc, log, timeout, on_output, poll_s, t0)
            except BaseException:
                _kill_group(proc)
                raise
        return ProcessOutcome(proc.returncode, time.perf_counter() - t0, screen, stderr, log, argv,
                              peak)

    @staticmethod
    def _wait(proc: subprocess.Popen, watched: Path, timeout: float | None,
              on_output: Callable[[str], None] | None, poll_s: float, t0: float) -> int:
        """Wait for the process; returns its peak resident memory (sum over the process and
        its children, e.g. MPI ranks), sampled every ``poll_s``, in bytes."""
        offset = 0
        peak = 0
        while True:
            peak = max(peak, _tree_rss(proc.pid))
            try:
                proc.wait(timeout=poll_s)
                done = True
            except subprocess.TimeoutExpired:
                done = False
            if on_output is not None and watched.exists():
                with open(watched, "rb") as fh:
                    fh.seek(offset)
                    chunk = fh.read()
                offset += len(chunk)
                if chunk:
                    on_output(chunk.decode(errors="replace"))
            if done:
                return peak
            if timeout is not None and time.perf_counter() - t0 > timeout:
                raise RunFailedError(f"LIGGGHTS ran past the timeout of {timeout:g} s and was killed",
                                     returncode=None)


def _die_with_parent() -> None:
    """In the child, before exec: ask Linux to SIGKILL it when the orchestrator dies (even by
    kill -9), so no orphaned LIGGGHTS keeps writing into a case being re-run."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _tree_rss(pid: int) -> int:
    """Resident memory of a process and its descendants, bytes (0 if it is gone)."""
    try:
        import psutil

        root = psutil.Process(pid)
        procs = [root, *root.children(recursive=True)]
        return sum(p.memory_info().rss for p in procs if p.is_running())
    except Exception:  # the process ended between samples, or psutil is missing
        return 0


def _kill_group(proc: subprocess.Popen) -> None:
    """Terminate the process group of ``proc`` (mpirun and its ranks), then kill it."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
