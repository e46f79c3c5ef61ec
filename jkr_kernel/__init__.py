"""Standalone numba kernel for JKR dust-aggregate collisions (Wada et al. 2007 model).

Public API: :class:`Material`, :class:`Effects`, :class:`Simulation`, the time-step helpers
(:func:`jkr_time`, :func:`max_dt`, :func:`recommended_dt`, :func:`hertz_contact_time`), the
plane walls (:class:`Walls` of :class:`PlaneWall`, :func:`box_walls`), the
aggregate generators and diagnostics in :mod:`jkr_kernel.aggregates`, and the errors.
This package never imports the orchestrator.
"""
from .effects import Effects, KernelSpec
from .errors import (CapacityError, JKRKernelError, NumericalInstabilityError, OverlapError,
                     TimeStepError)
from .material import Material
from .simulation import Simulation
from .timestep import hertz_contact_time, jkr_time, max_dt, recommended_dt
from .walls import PlaneWall, Walls, box_walls

__all__ = ["Material", "Effects", "KernelSpec", "Simulation", "jkr_time", "max_dt",
           "recommended_dt", "hertz_contact_time", "PlaneWall", "Walls", "box_walls",
           "JKRKernelError", "TimeStepError", "OverlapError", "NumericalInstabilityError",
           "CapacityError"]
