"""Physics shared by both engines: contact times, the time-step rule, effect resolution."""
from .contact_time import (effective_modulus, hertz_contact_time, rayleigh_time, reduced,
                           wall_hertz_contact_time)
from .timestep import TimeStepChoice, choose_time_step

__all__ = ["TimeStepChoice", "choose_time_step", "effective_modulus", "hertz_contact_time",
           "rayleigh_time", "reduced", "wall_hertz_contact_time"]
