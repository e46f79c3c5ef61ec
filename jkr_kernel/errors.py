"""Exceptions raised by the JKR kernel.

Every error carries the information needed to find the culprit: the field and value for
input errors, the step and the grain ids for numerical failures.
"""
from __future__ import annotations

from typing import Sequence


class JKRKernelError(Exception):
    """Base class of all kernel errors."""


class TimeStepError(JKRKernelError, ValueError):
    """The requested time step exceeds the stability/accuracy bound (see :func:`max_dt`)."""


class OverlapError(JKRKernelError, ValueError):
    """Initial grains overlap by more than the allowed tolerance.

    Attributes
    ----------
    pairs : list of (int, int, float)
        Offending pairs as (id_i, id_j, overlap in m).
    """

    def __init__(self, message: str, pairs: Sequence[tuple[int, int, float]]):
        super().__init__(message)
        self.pairs = list(pairs)


class NumericalInstabilityError(JKRKernelError, RuntimeError):
    """A NaN/inf appeared, grains interpenetrated, or the energy total jumped.

    Attributes
    ----------
    step : int
        Step (counted from the start of the simulation) at which the problem was detected.
    grain_ids : list of int
        User ids of the grains involved.
    reason : str
        Short machine-readable reason ("nan", "overlap", "energy_jump").
    """

    def __init__(self, message: str, step: int, grain_ids: Sequence[int], reason: str):
        super().__init__(message)
        self.step = int(step)
        self.grain_ids = [int(g) for g in grain_ids]
        self.reason = reason


class CapacityError(JKRKernelError, RuntimeError):
    """An internal table could not grow (should not happen in practice)."""
