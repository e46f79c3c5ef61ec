"""The array-in / array-out driver around the compiled kernel.

>>> from jkr_kernel import Material, Effects, Simulation
>>> sim = Simulation(positions, velocities, omegas, Material.ice(), Effects(), dt=None)
>>> sim.run(10_000, callback_every=1000, callback=lambda s: print(s.step, s.energies()["total"]))
>>> state = sim.state()

All inputs are validated here, before any compiled code sees them.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numba
import numpy as np

from . import params as P
from .codegen import kernel_for
from .contact_jkr import jkr_equilibrium_stiffness
from .effects import Effects, KernelSpec
from .energy import energy_dict
from .errors import NumericalInstabilityError, OverlapError, TimeStepError
from .material import Material
from .neighbors import build_half_list
from .timestep import max_dt as _max_dt
from .timestep import recommended_dt as _recommended_dt
from .walls import PlaneWall, wall_e_star, wall_table

Callback = Callable[["Simulation"], Any]


def _vectors(name: str, arr: Any, n: int | None) -> np.ndarray:
    try:
        a = np.array(arr, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError):
        raise ValueError(f"{name}: cannot be converted to a float64 array") from None
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ValueError(f"{name}: shape {a.shape}, expected {want}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{name}: row {k} is not finite ({a[k].tolist()})")
    return a


class Simulation:
    """A JKR (or Hertz) discrete-element simulation of identical spherical grains.

    Parameters
    ----------
    positions : (N, 3) array [m]
    velocities : (N, 3) array [m/s], default zeros
    omegas : (N, 3) array [rad/s], default zeros
    material : Material
    effects : Effects, default ``Effects()`` (rolling, sliding, twisting, no damping)
    dt : float [s] or None
        Time step; None picks :func:`recommended_dt`. A dt above :meth:`max_dt` raises
        TimeStepError unless ``allow_large_dt``.
    ids : (N,) int array, default 0..N-1; used in every message and in :meth:`state`.
    gravity : (3,) array [m/s^2] or None
    allow_large_dt : bool
    skin : float [m], default 0.2 r. Verlet-list skin; the list is rebuilt when a grain moved
        more than skin/2.
    energy_check_every : int
        Steps between energy checks (and entries of :attr:`history`).
    energy_tolerance : float
        An energy-total change between two checks above ``energy_tolerance * scale`` (scale =
        sum of the absolute values of all energy terms) raises NumericalInstabilityError.
    max_initial_overlap : float [m] or None
        Largest accepted initial compression 2 r - d; default delta_0 (JKR) or 1e-3 r (Hertz).
    contact_tolerance : float
        Initial pairs with d <= 2 r (1 + contact_tolerance) start in contact (JKR), so touching
        aggregates built to round-off are bonded.
    v_ref : float [m/s] or None
        Hertz mode: relative speed for the contact-time bound; default 2 max|v|.
    max_overlap : float [m] or None
        Compression at which grains count as interpenetrated (NumericalInstabilityError);
        default 0.5 r.
    wall_z : float [m] or None
        Hertz mode only: one frictionless plane wall z = wall_z with normal +z (grains live
        above it), a flat body of infinite radius and mass: F = (4/3) E* sqrt(r) delta^(3/2),
        delta = wall_z + r - z, 1/E* = (1 - nu^2)/E + (1 - nu_w^2)/E_w, damped with
        ``Effects.restitution`` in LIGGGHTS' form (m* = m, S_n = 2 E* sqrt(r delta)); as
        LIGGGHTS' ``fix wall/gran model hertz tangential no_history primitive zplane``.
        Its elastic energy is booked in ``stored_normal``, its damping work in
        ``dissipated_damping``. None (default) compiles no wall code. Shorthand for
        ``walls=[PlaneWall("z", wall_z, +1)]``.
    walls : sequence of PlaneWall or None
        Hertz mode only: axis-aligned plane walls (a box: ``walls.box_walls(lo, hi)``), each a
        flat body of infinite radius and mass with the contact law of walls.py (LIGGGHTS'
        ``fix wall/gran model hertz tangential history primitive``). Not with ``wall_z``.
    wall_material : Material or None
        Elastic constants (E_w, nu_w) of the walls; default the grain material.
    wall_restitution : float or None
        Grain-wall coefficient of restitution e_w in (0, 1] (LIGGGHTS' damping form, PHYSICS.md
        s1; it also damps the wall's tangential spring); default ``effects.restitution``.
    wall_friction : float or None
        Grain-wall Coulomb coefficient mu_w >= 0 (eq. 3). None or 0: frictionless walls, and
        the kernel compiles no wall-friction code. Its tangential spring energy is booked in
        ``stored_sliding``, the Coulomb cut-backs in ``dissipated_sliding``, the spring energy
        left at separation in ``dissipated_breaking``.
    """

    def __init__(self, positions: Any, velocities: Any = None, omegas: Any = None,
                 material: Material | None = None, effects: Effects | None = None,
                 dt: float | None = None, *, ids: Any = None, gravity: Any = None,
                 allow_large_dt: bool = False, skin: float | None = None,
                 energy_check_every: int = 1000, energy_tolerance: float = 1e-2,
                 max_initial_overlap: float | None = None, contact_tolerance: float = 1e-9,
                 v_ref: float | None = None, max_overlap: float | None = None,
                 wall_z: float | None = None, wall_material: Material | None = None,
                 walls: Any = None, wall_restitution: float | None = None,
                 wall_friction: float | None = None) -> None:
        if not isinstance(material, Material):
            raise ValueError(f"material = {material!r}: a jkr_kernel.Material is required")
        effects = Effects() if effects is None else effects
        if not isinstance(effects, Effects):
            raise ValueError(f"effects = {effects!r}: a jkr_kernel.Effects is required")
        self.material = material
        self.effects = effects
        x = _vectors("positions", positions, None)
        n = x.shape[0]
        if n < 1:
            raise ValueError("positions: at least one grain is required")
        v = np.zeros((n, 3)) if velocities is None else _vectors("velocities", velocities, n)
        w = np.zeros((n, 3)) if omegas is None else _vectors("omegas", omegas, n)
        if ids is None:
            self.ids = np.arange(n, dtype=np.int64)
        else:
            self.ids = np.array(ids, dtype=np.int64).reshape(-1)
            if self.ids.shape[0] != n:
                raise ValueError(f"ids: {self.ids.shape[0]} ids for {n} grains")
            if np.unique(self.ids).size != n:
                raise ValueError("ids: ids must be unique")
        g = None
        if gravity is not None:
            g = np.array(gravity, dtype=np.float64).reshape(-1)
            if g.shape != (3,) or not np.isfinite(g).all():
                raise ValueError(f"gravity = {gravity!r}: a finite 3-vector [m/s^2] is required")
            if not g.any():
                g = None
        self.gravity = g
        self.hertz = effects.resolve_hertz(material)
        self.walls = self._walls(wall_z, walls)
        self.wall_z = float(wall_z) if wall_z is not None else None
        has_wall = bool(self.walls)
        if has_wall and not self.hertz:
            raise ValueError("wall_z/walls: plane walls are offered in Hertz mode only (JKR walls "
                             "are not implemented)")
        if wall_material is not None and not isinstance(wall_material, Material):
            raise ValueError(f"wall_material = {wall_material!r}: a jkr_kernel.Material is required")
        for name, value in (("wall_material", wall_material), ("wall_restitution", wall_restitution),
                            ("wall_friction", wall_friction)):
            if value is not None and not has_wall:
                raise ValueError(f"{name} given without wall_z or walls")
        self.wall_material = (wall_material or material) if has_wall else None
        self.wall_restitution = self._wall_restitution(wall_restitution) if has_wall else None
        self.wall_friction = self._wall_friction(wall_friction) if has_wall else 0.0
        self.wall_e_star = wall_e_star(material, self.wall_material) if has_wall else 0.0
        self._wp = (wall_table(self.walls, material, self.wall_material, self.wall_restitution,
                               self.wall_friction) if has_wall else np.zeros((0, P.NWPARAM)))
        wall_damping = self.wall_restitution is not None and self.wall_restitution < 1.0
        self.spec: KernelSpec = effects.kernel_key(material, gravity=g is not None,
                                                   wall=has_wall,
                                                   wall_friction=self.wall_friction > 0.0,
                                                   wall_damping=wall_damping)
        r = material.radius

        # ---- time step
        if self.hertz:
            vmax = float(np.sqrt((v * v).sum(axis=1)).max()) if n else 0.0
            self.v_ref = float(v_ref) if v_ref else max(2.0 * vmax, 1e-3)
        else:
            self.v_ref = float(v_ref) if v_ref else None
        bound = _max_dt(material, effects, self.v_ref)
        tau_wall = None
        if self.walls:
            # grain-wall contact time, eq. 1 with R = r, M = m, at the grain speed v_ref
            tau_wall = self.wall_contact_time(self.v_ref)
            bound = min(bound, tau_wall / 20.0)
        if dt is None:
            dt = _recommended_dt(material, effects, self.v_ref)
            if tau_wall is not None:
                dt = min(dt, tau_wall / 50.0)
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}: the time step must be a finite value > 0 s")
        if dt > bound and not allow_large_dt:
            unit = (f"{dt / material.jkr_time:.4g} t_c, t_c = {material.jkr_time:.4e} s"
                    if not self.hertz else f"v_ref = {self.v_ref:.3g} m/s")
            raise TimeStepError(f"dt = {dt:.4e} s exceeds max_dt = {bound:.4e} s ({unit}); "
                                "pass allow_large_dt=True to run anyway")
        self.dt = dt

        # ---- skin, tolerances
        skin = 0.2 * r if skin is None else float(skin)
        if not (math.isfinite(skin) and skin > 0):
            raise ValueError(f"skin = {skin!r}: must be > 0 m")
        if not self.hertz and skin <= material.delta_c:
            raise ValueError(f"skin = {skin!r}: must exceed delta_c = {material.delta_c:.3e} m")
        self.skin = skin
        if int(energy_check_every) < 1:
            raise ValueError(f"energy_check_every = {energy_check_every!r}: must be >= 1")
        self.energy_check_every = int(energy_check_every)
        if not (energy_tolerance > 0):
            raise ValueError(f"energy_tolerance = {energy_tolerance!r}: must be > 0")
        self.energy_tolerance = float(energy_tolerance)
        if max_initial_overlap is None:
            max_initial_overlap = 1e-3 * r if self.hertz else material.delta_0
        self.max_overlap = 0.5 * r if max_overlap is None else float(max_overlap)

        self._check_overlaps(x, float(max_initial_overlap))
        for wall in self.walls:
            ovl = wall.overlap(x, r)
            bad = np.flatnonzero(ovl > float(max_initial_overlap))
            if bad.size:
                k = int(bad[np.argmax(ovl[bad])])
                where = (f"z = {wall.position}" if self.wall_z is not None
                         else f"{wall.name}")
                raise OverlapError(f"{bad.size} grains overlap the wall {where} by more "
                                   f"than {float(max_initial_overlap):.3e} m; largest "
                                   f"{ovl[k]:.3e} m (grain {self.ids[k]})",
                                   [(int(self.ids[k]), -1, float(ovl[k]))])

        # ---- parameter vector
        self._prm = self._params(dt, skin, g)

        # ---- state arrays (tables for disabled effects are not allocated)
        spec = self.spec
        self._x, self._v, self._w = x, v, w
        self._f = np.zeros((n, 3))
        self._t = np.zeros((n, 3)) if spec.torques else np.zeros((0, 3))
        self._xref = x.copy()
        self._nslot = np.zeros(n, np.int32)
        self._slots = np.zeros((n, 8), np.int32)
        self._nnbr = np.zeros(n, np.int32)
        self._nbr = np.zeros((n, 16), np.int32)
        self._cnt = np.zeros(P.NCOUNT, np.int64)
        self._dtot = np.zeros(P.NCHAN)
        self._status = np.zeros(P.NSTATUS, np.int64)
        # per-grain wall state: damping force of the last evaluation, booked damping work
        # (one block of spec.wall_layout()["WC"] columns per wall, see effects.py)
        wc = spec.wall_layout()["WC"]
        self._wst = np.zeros((n, wc * len(self.walls))) if spec.wall else np.zeros((0, wc))
        self.layout = spec.layout()
        pairs = self._initial_pairs(x, contact_tolerance)
        cap = max(1024, int(1.5 * len(pairs)) + n // 4)
        self._pint = np.zeros((cap, 3), np.int32)
        self._pf = np.zeros((cap, self.layout["NC"]))

        self.kernel = kernel_for(spec)
        self._eout = np.zeros(13)
        self._sync_threads()
        self._nbr = build_half_list(self._x, self._prm[P.P_CUTOFF], self._nbr, self._nnbr,
                                    self._prm[P.P_PAR] > 0.0)
        self._call(self.kernel.MODE_INIT, 0, pairs)
        self._cnt[P.K_FORMED] = 0   # count only contacts made during the run
        if self._status[P.S_CODE] != P.ST_OK:
            self._raise_nan(int(self._status[P.S_INDEX]), 0)
        self.step = 0
        self.history: list[dict[str, float]] = []
        self._last = self.energies()
        self._ke_last = self._grain_ke()
        self._record(self._last)

    # ------------------------------------------------------------------ setup helpers
    def _params(self, dt: float, skin: float, g: np.ndarray | None) -> np.ndarray:
        m = self.material
        prm = np.zeros(P.NPARAM)
        prm[P.P_RADIUS] = m.radius
        prm[P.P_MASS] = m.mass
        prm[P.P_INERTIA] = m.moment_of_inertia
        prm[P.P_DT] = dt
        prm[P.P_RED_R] = m.reduced_radius
        prm[P.P_RED_M] = m.reduced_mass
        prm[P.P_ESTAR] = m.e_star
        prm[P.P_GSTAR] = m.g_star
        prm[P.P_MU] = self.effects.friction
        if not self.hertz:
            prm[P.P_FC] = m.f_c
            prm[P.P_DELTA0] = m.delta_0
            prm[P.P_DELTAC] = m.delta_c
            prm[P.P_KR] = m.k_roll
            prm[P.P_KS] = m.k_slide
            prm[P.P_KT] = m.k_twist
            prm[P.P_XIR2] = m.xi_crit**2
            prm[P.P_XIS2] = m.xi_slide_crit**2
            prm[P.P_PHIC] = m.phi_twist_crit
            if self.effects.normal_damping:
                k_n0 = jkr_equilibrium_stiffness(m.f_c, m.delta_0)
                prm[P.P_ETA] = 2.0 * self.effects.normal_damping * math.sqrt(m.reduced_mass * k_n0)
        elif self.effects.restitution is not None and self.effects.restitution < 1.0:
            le = math.log(self.effects.restitution)
            prm[P.P_BETA] = le / math.sqrt(le * le + math.pi**2)
        if g is not None:
            prm[P.P_GX], prm[P.P_GY], prm[P.P_GZ] = g
        prm[P.P_HALF_SKIN2] = (0.5 * skin) ** 2
        prm[P.P_CUTOFF] = 2.0 * m.radius + skin
        prm[P.P_FORM] = 2.0 * m.radius
        prm[P.P_MAX_OVERLAP] = self.max_overlap
        return prm

    @staticmethod
    def _walls(wall_z: Any, walls: Any) -> tuple[PlaneWall, ...]:
        if wall_z is not None and walls is not None:
            raise ValueError("wall_z and walls: give one of them (wall_z is the floor "
                             "walls=[PlaneWall('z', wall_z, +1)])")
        if wall_z is not None:
            try:
                wz = float(wall_z)
            except (TypeError, ValueError):
                raise ValueError(f"wall_z = {wall_z!r}: a finite height [m] is required") from None
            if not math.isfinite(wz):
                raise ValueError(f"wall_z = {wall_z!r}: a finite height [m] is required")
            return (PlaneWall("z", wz, 1),)
        if walls is None:
            return ()
        out = tuple(walls)
        for k, wl in enumerate(out):
            if not isinstance(wl, PlaneWall):
                raise ValueError(f"walls[{k}] = {wl!r}: a jkr_kernel.walls.PlaneWall is required")
        if not out:
            raise ValueError("walls = []: give at least one wall, or None for no walls")
        return out

    def _wall_restitution(self, e: Any) -> float | None:
        if e is None:
            return self.effects.restitution
        try:
            ev = float(e)
        except (TypeError, ValueError):
            raise ValueError(f"wall_restitution = {e!r}: a number in (0, 1] is required") from None
        if not (math.isfinite(ev) and 0.0 < ev <= 1.0):
            raise ValueError(f"wall_restitution = {e!r}: must lie in (0, 1]")
        return ev

    @staticmethod
    def _wall_friction(mu: Any) -> float:
        if mu is None:
            return 0.0
        try:
            mv = float(mu)
        except (TypeError, ValueError):
            raise ValueError(f"wall_friction = {mu!r}: a number >= 0 is required") from None
        if not (math.isfinite(mv) and mv >= 0.0):
            raise ValueError(f"wall_friction = {mu!r}: must be a finite value >= 0")
        return mv

    def _check_overlaps(self, x: np.ndarray, tol: float) -> None:
        from scipy.spatial import cKDTree

        if x.shape[0] < 2:
            return
        two_r = 2.0 * self.material.radius
        reach = two_r - tol
        if reach <= 0:
            return
        pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
        if len(pairs) == 0:
            return
        d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
        keep = d < reach
        pairs, d = pairs[keep], d[keep]
        if len(pairs) == 0:
            return
        order = np.argsort(d, kind="stable")
        worst = [(int(self.ids[pairs[k, 0]]), int(self.ids[pairs[k, 1]]), float(two_r - d[k]))
                 for k in order[:10]]
        unit = "" if self.hertz else f" = {worst[0][2] / self.material.delta_0:.3g} delta_0"
        listing = ", ".join(f"({a}, {b}): {o:.3e} m" for a, b, o in worst)
        raise OverlapError(f"{len(pairs)} initial grain pairs overlap by more than {tol:.3e} m; "
                           f"largest {worst[0][2]:.3e} m{unit}; pairs (ids): {listing}", worst)

    def _initial_pairs(self, x: np.ndarray, tol: float) -> np.ndarray:
        from scipy.spatial import cKDTree

        if x.shape[0] < 2:
            return np.zeros((0, 2), np.int64)
        two_r = 2.0 * self.material.radius
        reach = two_r * (1.0 + tol) if not self.hertz else two_r
        pairs = cKDTree(x).query_pairs(reach, output_type="ndarray").astype(np.int64)
        if len(pairs) == 0:
            return np.zeros((0, 2), np.int64)
        d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
        pairs = pairs[d < two_r] if self.hertz else pairs[d <= reach]
        pairs = np.sort(pairs, axis=1)
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        return np.ascontiguousarray(pairs[order])

    # ------------------------------------------------------------------ time step helpers
    def jkr_time(self) -> float:
        """t_c = sqrt(m delta_c / F_c) [s] (JKR mode)."""
        return self.material.jkr_time

    def max_dt(self) -> float:
        """Largest accepted dt for this scene [s] (see timestep.py; with a wall also
        tau_wall/20)."""
        bound = _max_dt(self.material, self.effects, self.v_ref)
        if self.walls:
            bound = min(bound, self.wall_contact_time(self.v_ref) / 20.0)
        return bound

    def wall_contact_time(self, v: float) -> float:
        """Hertz grain-wall contact duration at impact speed v [s]: eq. 1 with R = r, M = m,
        tau = 2.87 (m^2 / (r E*^2 v))^(1/5), E* the grain-wall modulus."""
        if not self.walls:
            raise ValueError("wall_contact_time: this simulation has no wall")
        if not (v > 0):
            raise ValueError(f"v = {v!r}: the contact time needs an impact speed > 0 m/s")
        m = self.material
        return 2.87 * (m.mass**2 / (m.radius * self.wall_e_star**2 * v)) ** 0.2

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.step * self.dt

    @property
    def n_contacts(self) -> int:
        """Number of live contacts."""
        return int(self._cnt[P.K_NPAIR])

    @property
    def counters(self) -> dict[str, int]:
        """Cumulative counters: contacts made/broken, neighbour-list rebuilds."""
        return {"formed": int(self._cnt[P.K_FORMED]), "broken": int(self._cnt[P.K_BROKEN]),
                "rebuilds": int(self._cnt[P.K_REBUILDS]), "contacts": self.n_contacts}

    # ------------------------------------------------------------------ running
    def run(self, n_steps: int, callback_every: int | None = None,
            callback: Callback | None = None) -> "Simulation":
        """Advance ``n_steps`` steps.

        ``callback(sim)`` is called every ``callback_every`` steps (and after the last one);
        returning ``False`` stops the run early. Energies are checked every
        ``energy_check_every`` steps; a NaN/inf or interpenetration is caught at the step it
        happens. Both raise :class:`NumericalInstabilityError`.
        """
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps = {n_steps}: must be >= 0")
        if callback is not None and callback_every is None:
            callback_every = n_steps or 1
        if callback_every is not None and int(callback_every) < 1:
            raise ValueError(f"callback_every = {callback_every!r}: must be >= 1")
        done = 0
        since_cb = 0
        since_check = self.step % self.energy_check_every
        while done < n_steps:
            chunk = min(n_steps - done, self.energy_check_every - since_check)
            if callback is not None:
                chunk = min(chunk, int(callback_every) - since_cb)
            self._advance(chunk)
            done += chunk
            since_check += chunk
            since_cb += chunk
            if since_check >= self.energy_check_every:
                since_check = 0
                self._check_energy()
            if callback is not None and (since_cb >= int(callback_every) or done == n_steps):
                since_cb = 0
                if callback(self) is False:
                    break
        return self

    def _sync_threads(self) -> None:
        self._prm[P.P_PAR] = 1.0 if numba.get_num_threads() > 1 else 0.0

    _NO_PAIRS = np.zeros((0, 2), np.int64)

    def _call(self, mode: int, nsteps: int = 0, pairs: np.ndarray | None = None) -> None:
        self._sync_threads()
        self._slots, self._nbr, self._pint, self._pf = self.kernel.call(
            mode, nsteps, self._x, self._v, self._w, self._f, self._t, self._xref, self._slots,
            self._nslot, self._nbr, self._nnbr, self._pint, self._pf, self._cnt, self._dtot,
            self._prm, self._status, self._NO_PAIRS if pairs is None else pairs, self._eout,
            self._wst, self._wp)

    def _advance(self, nsteps: int) -> None:
        st = self._status
        self._call(self.kernel.MODE_RUN, nsteps)
        self.step += int(st[P.S_DONE])
        code = int(st[P.S_CODE])
        if code == P.ST_NAN:
            self._raise_nan(int(st[P.S_INDEX]), self.step)
        if code == P.ST_OVERLAP:
            i, j = int(st[P.S_INDEX]), int(st[P.S_INDEX2])
            d = float(np.linalg.norm(self._x[j] - self._x[i]))
            raise NumericalInstabilityError(
                f"step {self.step}: grains {self.ids[i]} and {self.ids[j]} interpenetrate "
                f"(compression {2 * self.material.radius - d:.3e} m > max_overlap "
                f"{self.max_overlap:.3e} m); reduce dt or the impact speed",
                self.step, [self.ids[i], self.ids[j]], "overlap")

    def _partners(self, i: int) -> list[int]:
        out = []
        for k in range(int(self._nslot[i])):
            p = int(self._slots[i, k])
            a, b = int(self._pint[p, 0]), int(self._pint[p, 1])
            out.append(b if a == i else a)
        return out

    def _raise_nan(self, i: int, step: int) -> None:
        ids = [int(self.ids[i])] + [int(self.ids[j]) for j in self._partners(i)]
        raise NumericalInstabilityError(
            f"step {step}: non-finite state at grain {self.ids[i]} (x={self._x[i].tolist()}, "
            f"v={self._v[i].tolist()}); grains involved (with contact partners): {ids}",
            step, ids, "nan")

    def _grain_ke(self) -> np.ndarray:
        m, inertia = self.material.mass, self.material.moment_of_inertia
        return 0.5 * m * (self._v**2).sum(axis=1) + 0.5 * inertia * (self._w**2).sum(axis=1)

    def _record(self, e: dict[str, float]) -> None:
        row = dict(e)
        row["step"] = self.step
        row["time"] = self.time
        self.history.append(row)

    def _check_energy(self) -> None:
        e = self.energies()
        ke = self._grain_ke()
        bad_value = not math.isfinite(e["total"])
        jump = abs(e["total"] - self._last["total"])
        scale = max(e["scale"], self._last["scale"], 1e-300)
        if bad_value or jump > self.energy_tolerance * scale:
            dke = np.abs(ke - self._ke_last)
            dke[~np.isfinite(dke)] = np.inf
            worst = np.argsort(-dke, kind="stable")[:5]
            ids = [int(self.ids[i]) for i in worst]
            first = self._last["step"] if "step" in self._last else self.step
            raise NumericalInstabilityError(
                f"energy total jumped by {jump:.3e} J ({jump / scale:.3e} of the energy scale "
                f"{scale:.3e} J) between steps {first} and {self.step}; grains with the largest "
                f"kinetic-energy change: {ids}", self.step, ids, "energy_jump")
        e["step"] = self.step
        self._last = e
        self._ke_last = ke
        self._record(e)

    # ------------------------------------------------------------------ outputs
    def energies(self) -> dict[str, float]:
        """Energy bookkeeping of the current (synchronised) state [J]; see energy.py."""
        self._call(self.kernel.MODE_ENERGIES)
        return energy_dict(self._eout)

    def energy_history(self) -> dict[str, np.ndarray]:
        """Energies at every check (and at t = 0) as arrays, keyed like :meth:`energies`."""
        keys = self.history[0].keys()
        return {k: np.array([h[k] for h in self.history]) for k in keys}

    def contacts(self) -> dict[str, np.ndarray]:
        """Live contacts: grain ids (P, 2), indices (P, 2), and the contact-state columns."""
        npair = self.n_contacts
        idx = self._pint[:npair, :2].astype(np.int64)
        out = {"ids": self.ids[idx], "index": idx}
        lay = self.layout
        for name, key in (("n1", "N1"), ("n2", "N2"), ("shear_history", "XI")):
            if key in lay:
                out[name] = self._pf[:npair, lay[key]:lay[key] + 3].copy()
        if "PHI" in lay:
            out["twist"] = self._pf[:npair, lay["PHI"]].copy()
        return out

    def state(self) -> dict[str, np.ndarray]:
        """Copies of positions [m], velocities [m/s], omegas [rad/s], forces [N], torques
        [N m], ids and contacts (P, 2 ids)."""
        n = self._x.shape[0]
        return {"positions": self._x.copy(), "velocities": self._v.copy(),
                "omegas": self._w.copy(), "forces": self._f.copy(),
                "torques": self._t.copy() if self._t.shape[0] == n else np.zeros((n, 3)),
                "ids": self.ids.copy(), "contacts": self.contacts()["ids"],
                "step": np.int64(self.step), "time": np.float64(self.time)}

    def coordination_number(self) -> float:
        """Mean number of contacts per grain, 2 P / N."""
        return 2.0 * self.n_contacts / self._x.shape[0]

    def evaluate_forces(self) -> None:
        """Recompute forces/torques of the current state without moving (for tests)."""
        self._call(self.kernel.MODE_EVALUATE)
