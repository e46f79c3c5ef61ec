"""The registry that routes a plan to its engine (and the engine interface, re-exported)."""
from __future__ import annotations

from typing import Any

from .execution import Engine, Execution, ProgressCallback

__all__ = ["Engine", "Execution", "ProgressCallback", "get_engine"]


def get_engine(name: str, np_ranks: int = 1, **options: Any) -> Engine:
    """The engine called ``name``: ``'liggghts'`` (np = MPI ranks) or ``'jkr'`` (the kernel)."""
    if name == "liggghts":
        from .liggghts.engine import LiggghtsEngine
        from .liggghts.profile import LiggghtsProfile
        return LiggghtsEngine(LiggghtsProfile(np=np_ranks, **options))
    if name == "jkr":
        from .kernel import KernelEngine
        return KernelEngine(**options)
    raise ValueError(f"unknown engine {name!r}; known: 'liggghts', 'jkr'")
