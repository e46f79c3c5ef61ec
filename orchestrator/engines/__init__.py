"""Engines: one module per engine behind one small interface (prepare -> execute -> collect)."""
from .base import Engine, Execution, get_engine

__all__ = ["Engine", "Execution", "get_engine"]
