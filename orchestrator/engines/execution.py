"""The engine interface: what an engine reports (:class:`Execution`) and the protocol it follows.

The lowest layer of the engines: every engine module imports it; it imports no engine.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Protocol

if TYPE_CHECKING:
    from ..plan import Plan

ProgressCallback = Callable[[int, int], None]
"""Called with ``(steps done, steps expected)`` while an engine runs."""


@dataclass
class Execution:
    """What an engine reports after running a case."""

    wall_time_s: float
    steps: int
    metrics: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)


class Engine(Protocol):
    """An engine turns a plan into files in a case directory and results."""

    name: str

    def version(self) -> str:
        """The engine's version string."""

    def check(self, plan: "Plan") -> None:
        """Refuse a plan the engine cannot run (before anything is written)."""

    def input_files(self, plan: "Plan", case_id: str) -> dict[str, str]:
        """Every input file of the plan, name -> text (what ``render`` writes)."""

    def prepare(self, plan: "Plan", directory: Path, case_id: str) -> None:
        """Write the engine's input into ``directory`` (refuses impossible plans)."""

    def execute(self, plan: "Plan", directory: Path, *, timeout: float | None = None,
                progress: ProgressCallback | None = None) -> Execution:
        """Run the prepared case and collect its metrics and warnings."""
