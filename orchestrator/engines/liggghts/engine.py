"""The LIGGGHTS engine: render the deck, run it through the profile, read what it wrote."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable

from ...errors import InputRejectedError, OutputUnreadableError, RunFailedError
from ...plan import Plan
from ...scene.kind import kind_of
from ..execution import Execution, ProgressCallback
from . import deck_guard, logparse
from .deck import FINAL_FILE, TRAJECTORY_FILE, DeckContext
from .profile import LiggghtsProfile, ProcessOutcome, signal_name
from .render import guard, render_deck

DECK_FILE = "in.deck"
_DONE = re.compile(r"ORCHESTRATOR_DONE step=(\d+)")


def _tail(text: str, n: int = 25) -> str:
    return "\n".join(text.splitlines()[-n:])


def first_nonfinite(directory: Path, final_only: bool = False) -> str | None:
    """'NaN/inf at step S in grains [ids]' for the first dump frame with a non-finite value
    (the final state, then the trajectory), or None."""
    import numpy as np

    from ...post.dump_text import DumpReader

    files = [directory / FINAL_FILE] + ([] if final_only else [directory / TRAJECTORY_FILE])
    for path in files:
        if not path.exists():
            continue
        try:
            with DumpReader(path) as reader:
                for fr in reader:
                    if fr.n_atoms == 0:
                        continue
                    bad = np.zeros(fr.n_atoms, bool)
                    for name, col in fr.columns.items():
                        if col.dtype.kind == "f":
                            bad |= ~np.isfinite(col)
                    if bad.any():
                        ids = fr["id"][bad].tolist() if "id" in fr else np.flatnonzero(bad).tolist()
                        return (f"NaN/inf at step {fr.timestep} in grains {ids[:20]}"
                                f"{' ...' if len(ids) > 20 else ''} ({path.name})")
        except (ValueError, OSError):
            continue
    return None


def run_deck(profile: LiggghtsProfile, directory: Path, deck_name: str, deck_text: str, *,
             timeout: float | None = None, on_output: Callable[[str], None] | None = None
             ) -> tuple[ProcessOutcome, str, str]:
    """Run ``deck_name`` in ``directory`` and raise the engine errors on any failure.

    Returns
    -------
    (outcome, screen, log)
        The profile's process outcome and the texts of the screen and ``log.lammps``.
    """
    deck_guard.check_deck(deck_text)  # every deck LIGGGHTS runs passes the allow-list
    outcome = profile.run(directory, deck_name, timeout=timeout, on_output=on_output)
    screen = outcome.screen.read_text(errors="replace")
    log = outcome.log.read_text(errors="replace") if outcome.log.exists() else ""
    LiggghtsEngine._raise_on_failure(outcome.returncode, outcome.crashed, screen, log,
                                     outcome.stderr.read_text(errors="replace"), deck_text)
    return outcome, screen, log


class LiggghtsEngine:
    """Runs scenes on the real LIGGGHTS through a :class:`LiggghtsProfile`."""

    name = "liggghts"

    def __init__(self, profile: LiggghtsProfile | None = None):
        self.profile = profile or LiggghtsProfile()
        self._deck_text = ""
        self._max_steps = 0
        self._context: DeckContext | None = None
        self._rendered: tuple[int, str, Any] | None = None  # (id(plan), case id, Deck)

    def version(self) -> str:
        """LIGGGHTS' version, e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``."""
        return self.profile.version()

    def check(self, plan: Plan) -> None:
        """Refuse impossible plans (the deck guard) without rendering anything."""
        guard(plan, self.profile.np)

    def render(self, plan: Plan, case_id: str) -> str:
        """The deck text of a plan (guarded)."""
        return self._render(plan, case_id).text

    def input_files(self, plan: Plan, case_id: str) -> dict[str, str]:
        """Every input file of a plan: the deck and what it reads, name -> text."""
        deck = self._render(plan, case_id)
        return {DECK_FILE: deck.text, **deck.files}

    def _render(self, plan: Plan, case_id: str):
        """Render once per plan and case: the guard before the case directory exists and
        :meth:`prepare` share the deck (an impact's reads the bed's final dump)."""
        if self._rendered is not None and self._rendered[:2] == (id(plan), case_id):
            return self._rendered[2]
        deck = render_deck(plan, case_id, self.profile.np)
        self._rendered = (id(plan), case_id, deck)
        self._max_steps = int(deck.context.max_steps)
        self._context = deck.context
        return deck

    def prepare(self, plan: Plan, directory: Path, case_id: str) -> None:
        """Render the deck into ``directory/in.deck`` (and the files it reads)."""
        self.profile.resolve_binary()
        deck = self._render(plan, case_id)
        self._deck_text = deck.text
        (directory / DECK_FILE).write_text(deck.text)
        for name, text in deck.files.items():
            (directory / name).write_text(text)

    def execute(self, plan: Plan, directory: Path, *, timeout: float | None = None,
                progress: ProgressCallback | None = None) -> Execution:
        """Run the deck and collect metrics; raise the engine errors on any failure."""
        deck_text = self._deck_text or (directory / DECK_FILE).read_text()
        total = self._max_steps

        def on_output(chunk: str) -> None:
            step = logparse.last_step(chunk)
            if progress is not None and step is not None:
                progress(step, total)

        try:
            outcome, screen, _ = run_deck(self.profile, directory, DECK_FILE, deck_text,
                                          timeout=timeout, on_output=on_output)
        except RunFailedError as err:
            bad = first_nonfinite(directory)
            if bad is None:
                raise
            raise RunFailedError(f"{bad}; {err}", returncode=err.returncode,
                                 error_line=err.error_line, log_tail=err.log_tail) from err
        bad = first_nonfinite(directory, final_only=True)
        if bad is not None:
            raise RunFailedError(bad)
        warnings = logparse.warnings_from(screen)
        lost = logparse.lost_atoms(screen)
        done = _DONE.search(screen)
        steps = int(done.group(1)) if done else 0
        metrics, more_warnings, info = self._collect(plan, directory, screen, self._context)
        if lost:
            more_warnings.append(f"{lost} atoms lost during the run")
        info["lost_atoms"] = lost
        info["argv"] = outcome.argv
        info["peak_rss_bytes"] = outcome.peak_rss_bytes
        return Execution(wall_time_s=outcome.wall_time_s, steps=steps, metrics=metrics,
                         warnings=warnings + more_warnings, info=info)

    def reanalyse(self, plan: Plan, directory: Path, case_id: str) -> tuple[dict[str, Any], list[str]]:
        """Metrics and warnings recomputed from a finished case's files."""
        deck = self._render(plan, case_id)
        screen = (directory / "screen.txt").read_text(errors="replace")
        metrics, warnings, _ = self._collect(plan, directory, screen, deck.context)
        return metrics, warnings

    @staticmethod
    def _raise_on_failure(returncode: int, crashed: bool, screen: str, log: str, stderr: str,
                          deck_text: str) -> None:
        text = screen if screen.strip() else log
        err = logparse.first_error(text) or logparse.first_error(log)
        if err is not None:
            deck_line, lineno = logparse.deck_line_before_error(log or screen, deck_text)
            started = "Setting up run" in "\n".join(text.splitlines()[: err[0]])
            where = f"\n  deck line {lineno}: {deck_line}" if deck_line else ""
            if not started:
                raise InputRejectedError(f"LIGGGHTS refused the deck: {err[1]}{where}",
                                         error_line=err[1], deck_line=deck_line, deck_lineno=lineno)
            raise RunFailedError(f"LIGGGHTS stopped with an error during the run: {err[1]}{where}",
                                 returncode=returncode, error_line=err[1], log_tail=_tail(text))
        if crashed:
            raise RunFailedError(
                f"LIGGGHTS crashed ({signal_name(returncode)}, exit {returncode}); last output:\n"
                f"{_tail(text, 12)}\n{_tail(stderr, 5)}", returncode=returncode, log_tail=_tail(text))
        if returncode != 0:
            raise RunFailedError(f"LIGGGHTS exited with code {returncode}:\n{_tail(stderr or text, 12)}",
                                 returncode=returncode, log_tail=_tail(text))
        if not _DONE.search(screen):
            raise RunFailedError("LIGGGHTS exited before the end of the deck:\n" + _tail(text, 12),
                                 returncode=returncode, log_tail=_tail(text))

    @staticmethod
    def _collect(plan: Plan, directory: Path, screen: str,
                 context: DeckContext) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        """The kind's analysis of a finished run (its final dump must exist)."""
        final = directory / FINAL_FILE
        if not final.exists():
            raise OutputUnreadableError(f"LIGGGHTS finished but wrote no {final}")
        return kind_of(plan.scene).collect(plan, directory, screen, context)
