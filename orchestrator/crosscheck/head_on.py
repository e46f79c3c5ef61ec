"""Head-on collisions of two equal JKR grains on both codes, step by step: the JKR kernel
(``jkr_kernel.Simulation``, load-controlled breaking) and LAMMPS' GRANULAR package
(``pair_style granular`` with the ``jkr`` normal model), from the same initial state and with
the same time step; one :class:`HeadOn` record per run.

Both codes use velocity Verlet, make a contact at the first force evaluation with the grains
overlapping and drop it at the first one beyond the pull-off stretch delta_p = 4^(-2/3) delta_0
(the kernel with ``Effects(breaking="load")``; LAMMPS' ``jkr`` keeps a touching pair until its
centres are delta_p beyond contact, the distance at which its tensile force is largest,
3 pi gamma R).  LAMMPS' ``cohesion`` is the surface energy gamma, its E* = E/(2(1 - nu^2)) for
two equal grains (both as the kernel's); its damping model is ``viscoelastic`` with the normal
damping coefficient eta_n0 = 0, which applies no damping force (this LAMMPS requires a damping
model and has no ``none``; the kernel runs without ``normal_damping``), and its tangential model
has zero stiffness and friction (head-on: no tangential motion either way).  LAMMPS GRANULAR manual:
https://docs.lammps.org/pair_granular.html.

Where ``lammps`` is not importable, :func:`lammps_problem` says why and nothing here runs it.
"""
from __future__ import annotations

import ctypes
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Steps between two outcome checks of a LAMMPS run (each check reads the state back).
CHECK_EVERY = 1


@dataclass(frozen=True)
class HeadOn:
    """One head-on run.

    Attributes
    ----------
    speed : float
        Approach speed (relative), m/s.
    stuck : bool
        The contact survived its first outward swing (without damping it never breaks later).
    v_out : float
        Relative normal speed when the run stopped, m/s (the rebound speed of a bounced pair).
    contact_time_s : float
        Bounced pairs: from touching (delta = 0, approaching) to the break (delta = -delta_p,
        separating), both crossings interpolated linearly between steps, s; NaN if stuck.
    steps : int
        Time steps run.
    """

    speed: float
    stuck: bool
    v_out: float
    contact_time_s: float
    steps: int


def aligned_start(radius: float, gap: float, speed: float, dt: float) -> float:
    """Centre distance, m, at which grain 2 starts so that the grains touch half a step before
    a force evaluation (as the kernel's sticking search does, ``engines.sticking.align_touching``):
    surface gap (k - 1/2) v dt with k >= 1 the first whole number of steps covering
    ``gap * 2 r``."""
    step = speed * dt
    k = max(1, math.ceil(gap * 2.0 * radius / step))
    return 2.0 * radius + (k - 0.5) * step


class _Track:
    """The outcome of a head-on run from the centre distance and relative normal speed at
    each force evaluation (step k at time k dt)."""

    def __init__(self, radius: float, delta_break: float, dt: float) -> None:
        self.r, self.db, self.dt = radius, delta_break, dt
        self.prev: tuple[int, float] | None = None
        self.t_in = math.nan
        self.t_out = math.nan
        self.in_contact = False
        self.separating = False
        self.stuck: bool | None = None
        self.v_n = math.nan

    @staticmethod
    def _cross(k0: int, d0: float, k1: int, d1: float, level: float, dt: float) -> float:
        return dt * (k0 + (k1 - k0) * (level - d0) / (d1 - d0))

    def update(self, k: int, dist: float, v_n: float, contact: bool) -> bool:
        """Feed step k (distance m, v_n m/s, whether the code holds the contact); False once
        the outcome is known."""
        delta = 2.0 * self.r - dist
        self.v_n = v_n
        if contact and not self.in_contact and self.prev is not None and math.isnan(self.t_in):
            k0, d0 = self.prev
            self.t_in = self._cross(k0, d0, k, delta, 0.0, self.dt)
        if self.in_contact and not contact:
            k0, d0 = self.prev
            self.t_out = self._cross(k0, d0, k, delta, -self.db, self.dt)
            self.stuck = False
        elif contact and v_n > 0.0:
            self.separating = True
        elif contact and self.separating:
            self.stuck = True
        self.in_contact = contact
        self.prev = (k, delta)
        return self.stuck is None

    def result(self, speed: float, steps: int) -> HeadOn:
        if self.stuck is None:
            raise RuntimeError(f"head-on run at {speed!r} m/s undecided after {steps} steps")
        t = math.nan if self.stuck else self.t_out - self.t_in
        return HeadOn(speed, self.stuck, self.v_n, t, steps)


def _initial(material: Any, speed: float, dt: float, gap: float) -> tuple[np.ndarray, np.ndarray]:
    x = np.array([[0.0, 0.0, 0.0], [aligned_start(material.radius, gap, speed, dt), 0.0, 0.0]])
    v = np.array([[0.0, 0.0, 0.0], [-speed, 0.0, 0.0]])
    return x, v


def kernel_head_on(material: Any, speed: float, dt: float, max_steps: int,
                   gap: float = 0.05) -> HeadOn:
    """The kernel's run (normal JKR force only, load-controlled breaking, no damping).

    Parameters
    ----------
    material : jkr_kernel.Material
    speed : float
        Approach speed, m/s.
    dt : float
        Time step, s.
    max_steps : int
        Steps at most before the run counts as undecided (RuntimeError).
    gap : float
        Initial surface gap over 2 r before the alignment.
    """
    import jkr_kernel

    x, v = _initial(material, speed, dt, gap)
    eff = jkr_kernel.Effects(rolling=False, sliding=False, twisting=False, breaking="load")
    sim = jkr_kernel.Simulation(x, v, None, material, eff, dt=dt, energy_check_every=max_steps)
    track = _Track(material.radius, material.delta_pull, dt)

    def watch(s: Any) -> bool:
        st = s.state()
        d = st["positions"][1] - st["positions"][0]
        dist = float(np.linalg.norm(d))
        v_n = float(np.dot(st["velocities"][1] - st["velocities"][0], d) / dist)
        return track.update(int(s.step), dist, v_n, s.n_contacts > 0)

    sim.run(max_steps, callback_every=1, callback=watch)
    return track.result(speed, int(sim.step))


# --- LAMMPS -----------------------------------------------------------------------------------
def _lammps() -> Any:
    """The ``lammps`` module.  The pip wheel needs the MPICH library of the ``mpich`` wheel,
    which is preloaded from the environment's lib folder when it is there."""
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    import lammps

    return lammps


def lammps_problem() -> str | None:
    """None where the ``lammps`` Python module (with its GRANULAR package) can be used; else
    why not."""
    try:
        lammps = _lammps()
    except (ImportError, OSError) as err:
        return (f"the Python module 'lammps' cannot be imported ({err}); install it with "
                "pip install lammps mpich (the 'test' or 'bench' extra)")
    try:
        lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        ok = lmp.has_package("GRANULAR") if hasattr(lmp, "has_package") else \
            "GRANULAR" in lmp.installed_packages
        lmp.close()
    except Exception as err:     # the library itself failed to start
        return f"LAMMPS does not start ({type(err).__name__}: {err})"
    return None if ok else "this LAMMPS build has no GRANULAR package"


def _lammps_deck(material: Any, x: np.ndarray, dt: float) -> str:
    """The LAMMPS input of the two grains (SI units; numbers as Python's exact repr)."""
    r = float(material.radius)
    x = [[float(c) for c in row] for row in x]
    lo, hi = -40.0 * r, 40.0 * r
    return f"""
units si
atom_style sphere
atom_modify map array sort 0 0.0
boundary f f f
newton off
comm_modify vel yes
region box block {lo!r} {hi!r} {lo!r} {hi!r} {lo!r} {hi!r} units box
create_box 1 box
create_atoms 1 single {x[0][0]!r} {x[0][1]!r} {x[0][2]!r} units box
create_atoms 1 single {x[1][0]!r} {x[1][1]!r} {x[1][2]!r} units box
set type 1 diameter {2.0 * r!r}
set type 1 density {float(material.density)!r}
pair_style granular
pair_coeff * * jkr {float(material.youngs_modulus)!r} 0.0 {float(material.poisson)!r} &
    {float(material.surface_energy)!r} damping viscoelastic tangential linear_nohistory 0.0 0.0
neighbor {0.2 * r!r} bin
neigh_modify delay 0 every 1 check yes
fix 1 all nve/sphere
timestep {dt!r}
thermo_style custom step
thermo 1000000000
"""


def lammps_head_on(material: Any, speed: float, dt: float, max_steps: int,
                   gap: float = 0.05) -> HeadOn:
    """LAMMPS' run of the same collision (see the module docstring for the settings).

    Parameters as :func:`kernel_head_on`.  The contact is read back from the force on the
    grains: the ``jkr`` model applies none once it has dropped the contact.
    """
    x, v = _initial(material, speed, dt, gap)
    lmp = _lammps().lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.commands_string(_lammps_deck(material, x, dt))
        lmp.command("group mover id 2")
        lmp.command(f"velocity mover set {float(v[1, 0])!r} 0.0 0.0 units box")
        lmp.command("run 0")
        track = _Track(material.radius, material.delta_pull, dt)
        steps = 0
        going = True
        while going and steps < max_steps:
            lmp.command(f"run {CHECK_EVERY} pre no post no")
            steps += CHECK_EVERY
            going = track.update(steps, *_lammps_state(lmp))
        return track.result(speed, steps)
    finally:
        lmp.close()


def _lammps_state(lmp: Any) -> tuple[float, float, bool]:
    """(centre distance m, relative normal speed m/s, contact held) of the two grains."""
    ids = np.array(lmp.numpy.extract_atom("id"))[:2]
    order = np.argsort(ids)
    x = np.array(lmp.numpy.extract_atom("x"))[:2][order]
    v = np.array(lmp.numpy.extract_atom("v"))[:2][order]
    f = np.array(lmp.numpy.extract_atom("f"))[:2][order]
    d = x[1] - x[0]
    dist = float(np.linalg.norm(d))
    return dist, float(np.dot(v[1] - v[0], d) / dist), bool(np.any(f != 0.0))

