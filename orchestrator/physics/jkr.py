"""The JKR regime seen from the orchestrator: scene materials as kernel materials, and the
kernel's time-step rule (JKR time t_c = sqrt(m delta_c / F_c), docs/physics.md §3)."""
from __future__ import annotations

from typing import Any

from ..errors import TimeStepError
from .contact_time import hertz_contact_time, rayleigh_time
from .timestep import TimeStepChoice


def kernel_material(material: Any, radius: float, youngs_modulus: float, adhesive: bool):
    """A :class:`jkr_kernel.Material` for grains of a scene material (E already softened)."""
    import jkr_kernel

    return jkr_kernel.Material(radius=radius, density=material.density,
                               youngs_modulus=youngs_modulus, poisson=material.poisson_ratio,
                               surface_energy=material.surface_energy if adhesive else 0.0,
                               xi_crit=material.xi_crit)


def jkr_time_step(scene: Any, atom_type: Any, speed: float, radius: float) -> TimeStepChoice:
    """dt of a JKR scene whose grains have ``radius`` (m) and are of ``atom_type``, at the
    expected ``speed`` (m/s): the user's (checked against the kernel's bound) or the kernel's
    recommended 0.02 t_c; the Hertz and Rayleigh times are recorded for comparison."""
    import jkr_kernel

    r = radius
    mat = kernel_material(atom_type.material, r, atom_type.youngs_modulus, adhesive=True)
    t_c = jkr_kernel.jkr_time(mat)
    bound = jkr_kernel.max_dt(mat)
    t = scene.time
    if t.dt is not None and t.dt > bound and not t.allow_large_dt:
        raise TimeStepError([("time.dt", t.dt, f"above the JKR kernel's bound {bound:.4g} s "
                              f"(= min(0.1 t_c, Seizinger's sliding guard), t_c = {t_c:.4g} s); "
                              "lower it, or set time.allow_large_dt = true")])
    dt = t.dt if t.dt is not None else jkr_kernel.recommended_dt(mat)
    m = atom_type.material
    tau_h = hertz_contact_time(r, m.density, atom_type.youngs_modulus, m.poisson_ratio,
                               r, m.density, atom_type.youngs_modulus, m.poisson_ratio, speed)
    t_r = rayleigh_time(r, m.density, atom_type.youngs_modulus, m.poisson_ratio)
    return TimeStepChoice(dt=dt, tau_hertz=tau_h, t_rayleigh=t_r, speed=speed,
                          hertz_fraction=t.hertz_fraction, rayleigh_fraction=t.rayleigh_fraction,
                          user_dt=t.dt is not None, tau_kind="jkr", tau_jkr=t_c)


__all__ = ["jkr_time_step", "kernel_material"]
