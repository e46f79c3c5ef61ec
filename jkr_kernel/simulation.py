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

from . import checkpoint as _ckpt
from . import params as P
from .codegen import kernel_for
from .effects import Effects, KernelSpec
from .energy import energy_dict
from .errors import NumericalInstabilityError, OverlapError, TimeStepError
from .material import Material
from .model import ContactModel
from .neighbors import build_half_list, pairs_within
from .ordering import morton_order
from .state import GrainState
from .timestep import max_dt as _max_dt
from .timestep import recommended_dt as _recommended_dt
from .walls import Walls

Callback = Callable[["Simulation"], Any]


#: The arrays of the spatial (Morton) order: a checkpoint without them was written by a build
#: that kept the caller's grain order, and restores with the identity permutation.
_SPATIAL_ORDER = frozenset({"order", "_ids"})
#: Arrays of earlier checkpoint layouts that this build derives instead of keeping: the ids in
#: the caller's order (``ids``, now ``_ids`` scattered back through ``order``) and the inverse
#: permutation (``_rank``): 16 B per grain. A checkpoint that holds them still restores.
_DERIVED = frozenset({"ids", "_rank"})
#: Per-grain tables that widen during a run (a grain's contact slots, its neighbours): in a
#: checkpoint their rows are the grains and their width is whatever the run had grown to.
_WIDENING_TABLES = {"_slots": 1, "_nbr": 1}
#: The count array of each widening table: how many of a grain's columns are in use.
_WIDENING_COUNTS = {"_slots": "_nslot", "_nbr": "_nnbr"}


class Simulation:
    """A JKR (or Hertz) discrete-element simulation of identical spherical grains.

    Built from validated parts: the grains' :class:`~jkr_kernel.state.GrainState`, the
    :class:`~jkr_kernel.model.ContactModel` (material, effects, gravity) and the optional
    :class:`~jkr_kernel.walls.Walls`.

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
    walls : Walls or None
        Hertz mode only: axis-aligned plane walls (``Walls(box_walls(lo, hi), material=...,
        restitution=..., friction=...)``), each a flat body of infinite radius and mass with
        the contact law of walls.py (LIGGGHTS' ``fix wall/gran model hertz tangential history
        primitive``). Their elastic energy is booked in ``stored_normal``, their dashpots'
        work in ``dissipated_damping``, their tangential spring energy in ``stored_sliding``,
        the Coulomb cut-backs in ``dissipated_sliding``, the spring energy left at separation
        in ``dissipated_breaking``. None (default) compiles no wall code.
    allow_large_dt : bool
    skin : float [m], default 0.2 r. Verlet-list skin; the list is rebuilt when a grain moved
        more than skin/2.
    energy_check_every : int
        Steps between energy checks (and entries of :attr:`history`).
    energy_tolerance : float
        An energy-total change between two checks above ``energy_tolerance * scale`` (scale =
        sum of the absolute values of all energy terms) raises NumericalInstabilityError.
    max_initial_overlap : float [m] or None
        Largest accepted initial compression 2 r - d (also against a wall); default delta_0
        (JKR) or 1e-3 r (Hertz).
    contact_tolerance : float
        Initial pairs with d <= 2 r (1 + contact_tolerance) start in contact (JKR), so touching
        aggregates built to round-off are bonded.
    v_ref : float [m/s] or None
        Hertz mode: relative speed for the contact-time bound; default 2 max|v|.
    max_overlap : float [m] or None
        Compression at which grains count as interpenetrated (NumericalInstabilityError);
        default 0.5 r.
    reorder : bool or None
        Store the grains internally in Morton order of cells of edge 2 r (ordering.py), so
        that a contact's grains are close in memory (faster for large N); None (default):
        when N >= :data:`REORDER_MIN`. Every output (:meth:`state`, :meth:`contacts`, error
        messages) is in the caller's grain order and ids; only the summation order of the
        forces and energies changes (results agree to round-off, and a given input still
        gives bit-identical results). The permutation is ``self.order`` (internal row k
        holds the caller's grain ``order[k]``).
    """

    #: grains from which ``reorder=None`` sorts them spatially
    REORDER_MIN = 4096

    def __init__(self, positions: Any, velocities: Any = None, omegas: Any = None,
                 material: Material | None = None, effects: Effects | None = None,
                 dt: float | None = None, *, ids: Any = None, gravity: Any = None,
                 walls: Walls | None = None, allow_large_dt: bool = False,
                 skin: float | None = None, energy_check_every: int = 1000,
                 energy_tolerance: float = 1e-2, max_initial_overlap: float | None = None,
                 contact_tolerance: float = 1e-9, v_ref: float | None = None,
                 max_overlap: float | None = None, reorder: bool | None = None) -> None:
        self._build([GrainState.from_arrays(positions, velocities, omegas, ids)], material,
                    effects, dt, gravity=gravity, walls=walls, allow_large_dt=allow_large_dt,
                    skin=skin, energy_check_every=energy_check_every,
                    energy_tolerance=energy_tolerance, max_initial_overlap=max_initial_overlap,
                    contact_tolerance=contact_tolerance, v_ref=v_ref, max_overlap=max_overlap,
                    reorder=reorder)

    @classmethod
    def taking_grains(cls, grains: dict[str, Any], material: Material | None = None,
                      effects: Effects | None = None, dt: float | None = None,
                      **options: Any) -> "Simulation":
        """The constructor for a caller that hands its grains over: ``positions``,
        ``velocities`` and ``omegas`` are popped from the dict ``grains``, so that, unless the
        caller holds them elsewhere, they are freed as soon as their validated copies exist
        (a 512,000-grain set-up is then never held twice beside the kernel's arrays).
        ``options`` are the constructor's keywords."""
        self = cls.__new__(cls)
        box = [GrainState.from_arrays(grains.pop("positions"), grains.pop("velocities", None),
                                      grains.pop("omegas", None), options.pop("ids", None))]
        self._build(box, material, effects, dt, **options)
        return self

    def _build(self, box: list[GrainState], material: Material | None,
               effects: Effects | None, dt: float | None, *, gravity: Any = None,
               walls: Walls | None = None, allow_large_dt: bool = False,
               skin: float | None = None, energy_check_every: int = 1000,
               energy_tolerance: float = 1e-2, max_initial_overlap: float | None = None,
               contact_tolerance: float = 1e-9, v_ref: float | None = None,
               max_overlap: float | None = None, reorder: bool | None = None) -> None:
        """The constructor's work; the grains come in a one-item list that is emptied, so
        that the validated copies die once the Morton-ordered ones exist."""
        model = ContactModel.build(material, effects, gravity)
        grains = self._spatially_ordered(box.pop(), model, reorder)
        self.model = model
        self.material = model.material
        self.effects = model.effects
        self.hertz = model.hertz
        self.gravity = model.gravity
        self._ids = grains.ids                  # ids of the internal rows
        self.walls = self._resolve_walls(walls)
        self.spec: KernelSpec = model.kernel_spec(self.walls)
        self.v_ref = self._reference_speed(grains, v_ref)
        self.dt = self._time_step(dt, allow_large_dt)
        self._set_tolerances(skin, energy_check_every, energy_tolerance, max_overlap)
        r = self.material.radius
        if max_initial_overlap is None:
            max_initial_overlap = 1e-3 * r if self.hertz else self.material.delta_0
        self._check_overlaps(grains.positions, float(max_initial_overlap))
        self._check_wall_overlaps(grains.positions, float(max_initial_overlap))
        self._params = model.kernel_params(self.dt, self.skin, self.max_overlap)
        self._allocate(grains)
        self.kernel = kernel_for(self.spec)
        self._start(self._initial_pairs(grains.positions, contact_tolerance))

    # ------------------------------------------------------------------ setup helpers
    def _spatially_ordered(self, grains: GrainState, model: ContactModel,
                           reorder: bool | None) -> GrainState:
        """``grains`` permuted into Morton order (see ``reorder``); sets ``self.order``
        (internal row k holds the caller's grain ``order[k]``)."""
        n = grains.n
        if reorder is None:
            reorder = n >= self.REORDER_MIN
        if not reorder:
            self.order = np.arange(n, dtype=np.int64)
            return grains
        order = morton_order(grains.positions, 2.0 * model.material.radius)
        self.order = order
        return GrainState(np.ascontiguousarray(grains.positions[order]),
                          np.ascontiguousarray(grains.velocities[order]),
                          np.ascontiguousarray(grains.omegas[order]), grains.ids[order])

    def _caller_order(self, a: np.ndarray) -> np.ndarray:
        """A per-grain array (internal rows) in the caller's grain order (a copy): row k goes
        to the caller's grain ``order[k]``."""
        out = np.empty_like(a)
        out[self.order] = a
        return out

    @property
    def ids(self) -> np.ndarray:
        """Grain ids in the caller's grain order (a copy, made when asked: not kept beside the
        internal rows' ``_ids``)."""
        return self._caller_order(self._ids)

    def _resolve_walls(self, walls: Any) -> Walls | None:
        if walls is None:
            return None
        if not isinstance(walls, Walls):
            raise ValueError(f"walls = {walls!r}: a jkr_kernel.Walls is required "
                             "(Walls(planes, material=None, restitution=None, friction=0.0))")
        if not self.hertz:
            raise ValueError("walls: plane walls are offered in Hertz mode only (JKR walls "
                             "are not implemented)")
        return walls.resolved(self.material, self.effects.restitution)

    def _reference_speed(self, grains: GrainState, v_ref: float | None) -> float | None:
        """Hertz mode: the speed of the contact-time bound (default 2 max|v|, at least 1 mm/s)."""
        if self.hertz:
            return float(v_ref) if v_ref else max(2.0 * grains.max_speed(), 1e-3)
        return float(v_ref) if v_ref else None

    def _time_step(self, dt: float | None, allow_large_dt: bool) -> float:
        """The validated time step [s]; None picks the recommended one."""
        material, effects = self.material, self.effects
        bound = self.max_dt()
        if dt is None:
            dt = _recommended_dt(material, effects, self.v_ref)
            if self.walls is not None:
                dt = min(dt, self.wall_contact_time(self.v_ref) / 50.0)
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}: the time step must be a finite value > 0 s")
        if dt > bound and not allow_large_dt:
            unit = (f"{dt / material.jkr_time:.4g} t_c, t_c = {material.jkr_time:.4e} s"
                    if not self.hertz else f"v_ref = {self.v_ref:.3g} m/s")
            raise TimeStepError(f"dt = {dt:.4e} s exceeds max_dt = {bound:.4e} s ({unit}); "
                                "pass allow_large_dt=True to run anyway")
        return dt

    def _set_tolerances(self, skin: float | None, energy_check_every: int,
                        energy_tolerance: float, max_overlap: float | None) -> None:
        r = self.material.radius
        skin = 0.2 * r if skin is None else float(skin)
        if not (math.isfinite(skin) and skin > 0):
            raise ValueError(f"skin = {skin!r}: must be > 0 m")
        if not self.hertz and skin <= self.material.delta_c:
            raise ValueError(f"skin = {skin!r}: must exceed delta_c = "
                             f"{self.material.delta_c:.3e} m")
        self.skin = skin
        if int(energy_check_every) < 1:
            raise ValueError(f"energy_check_every = {energy_check_every!r}: must be >= 1")
        self.energy_check_every = int(energy_check_every)
        if not (energy_tolerance > 0):
            raise ValueError(f"energy_tolerance = {energy_tolerance!r}: must be > 0")
        self.energy_tolerance = float(energy_tolerance)
        self.max_overlap = 0.5 * r if max_overlap is None else float(max_overlap)

    def _check_wall_overlaps(self, x: np.ndarray, tol: float) -> None:
        if self.walls is None:
            return
        for wall in self.walls.planes:
            ovl = wall.overlap(x, self.material.radius)
            bad = np.flatnonzero(ovl > tol)
            if bad.size:
                k = int(bad[np.argmax(ovl[bad])])
                raise OverlapError(f"{bad.size} grains overlap the wall {wall.name} by more "
                                   f"than {tol:.3e} m; largest {ovl[k]:.3e} m (grain "
                                   f"{self._ids[k]})", [(int(self._ids[k]), -1, float(ovl[k]))])

    def _allocate(self, grains: GrainState) -> None:
        """The kernel's state arrays; tables of disabled effects get no columns."""
        spec = self.spec
        n = grains.n
        self._x, self._v, self._w = grains.positions, grains.velocities, grains.omegas
        self._f = np.zeros((n, 3))
        self._t = np.zeros((n, 3)) if spec.torques else np.zeros((0, 3))
        self._xref = self._x.copy()
        self._nslot = np.zeros(n, np.int32)
        self._slots = np.zeros((n, 8), np.int32)
        self._nnbr = np.zeros(n, np.int32)
        self._nbr = np.zeros((n, 16), np.int32)
        self._cnt = np.zeros(P.NCOUNT, np.int64)
        self._dtot = np.zeros(P.NCHAN)
        self._status = np.zeros(P.NSTATUS, np.int64)
        # per grain and wall: one block of spec.wall_layout()["WC"] columns (see effects.py)
        wc = spec.wall_layout()["WC"]
        n_walls = len(self.walls.planes) if self.walls is not None else 0
        self._wall_state = np.zeros((n, wc * n_walls)) if spec.wall else np.zeros((0, wc))
        self._wall_table = (self.walls.table(self.material) if self.walls is not None
                            else np.zeros((0, P.NWPARAM)))
        self.layout = spec.layout()
        self._eout = np.zeros(13)

    def _start(self, pairs: np.ndarray) -> None:
        """Make the initial contacts ``pairs``, evaluate the forces, record the energies."""
        cap = max(1024, int(1.5 * len(pairs)) + self._x.shape[0] // 4)
        self._contact_pairs = np.zeros((cap, 3), np.int32)
        self._contact_state = np.zeros((cap, self.layout["NC"]))
        self._sync_threads()
        self._nbr = build_half_list(self._x, self._params[P.P_CUTOFF], self._nbr, self._nnbr,
                                    self._params[P.P_PAR] > 0.0)
        self._call(self.kernel.MODE_INIT, 0, pairs)
        self._cnt[P.K_FORMED] = 0   # count only contacts made during the run
        if self._status[P.S_CODE] != P.ST_OK:
            self._raise_nan(int(self._status[P.S_INDEX]), 0)
        self.step = 0
        self.history: list[dict[str, float]] = []
        self._last = self.energies()
        self._ke_last = self._grain_ke()
        self._record(self._last)

    def _check_overlaps(self, x: np.ndarray, tol: float) -> None:
        if x.shape[0] < 2:
            return
        two_r = 2.0 * self.material.radius
        reach = two_r - tol
        if reach <= 0:
            return
        pairs = pairs_within(x, reach)
        if len(pairs) == 0:
            return
        d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
        keep = d < reach
        pairs, d = pairs[keep], d[keep]
        if len(pairs) == 0:
            return
        order = np.argsort(d, kind="stable")
        worst = [(int(self._ids[pairs[k, 0]]), int(self._ids[pairs[k, 1]]), float(two_r - d[k]))
                 for k in order[:10]]
        unit = "" if self.hertz else f" = {worst[0][2] / self.material.delta_0:.3g} delta_0"
        listing = ", ".join(f"({a}, {b}): {o:.3e} m" for a, b, o in worst)
        raise OverlapError(f"{len(pairs)} initial grain pairs overlap by more than {tol:.3e} m; "
                           f"largest {worst[0][2]:.3e} m{unit}; pairs (ids): {listing}", worst)

    def _initial_pairs(self, x: np.ndarray, tol: float) -> np.ndarray:
        if x.shape[0] < 2:
            return np.zeros((0, 2), np.int64)
        two_r = 2.0 * self.material.radius
        reach = two_r * (1.0 + tol) if not self.hertz else two_r
        pairs = pairs_within(x, reach)   # (i < j, sorted; d <= reach)
        if self.hertz and len(pairs):
            d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
            pairs = pairs[d < two_r]
        return np.ascontiguousarray(pairs)

    # ------------------------------------------------------------------ time step helpers
    def jkr_time(self) -> float:
        """t_c = sqrt(m delta_c / F_c) [s] (JKR mode)."""
        return self.material.jkr_time

    def max_dt(self) -> float:
        """Largest accepted dt for this scene [s] (see timestep.py; with a wall also
        tau_wall/20)."""
        bound = _max_dt(self.material, self.effects, self.v_ref)
        if self.walls is not None:
            bound = min(bound, self.wall_contact_time(self.v_ref) / 20.0)
        return bound

    def wall_contact_time(self, v: float) -> float:
        """Hertz grain-wall contact duration at impact speed v [s]: eq. 1 with R = r, M = m,
        tau = 2.87 (m^2 / (r E*^2 v))^(1/5), E* the grain-wall modulus."""
        if self.walls is None:
            raise ValueError("wall_contact_time: this simulation has no wall")
        return self.walls.contact_time(self.material, v)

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
        self._params[P.P_PAR] = 1.0 if numba.get_num_threads() > 1 else 0.0

    _NO_PAIRS = np.zeros((0, 2), np.int64)

    def _call(self, mode: int, nsteps: int = 0, pairs: np.ndarray | None = None) -> None:
        self._require_state()
        self._sync_threads()
        self._slots, self._nbr, self._contact_pairs, self._contact_state = self.kernel.call(
            mode, nsteps, self._x, self._v, self._w, self._f, self._t, self._xref, self._slots,
            self._nslot, self._nbr, self._nnbr, self._contact_pairs, self._contact_state,
            self._cnt, self._dtot, self._params, self._status,
            self._NO_PAIRS if pairs is None else pairs, self._eout, self._wall_state,
            self._wall_table)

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
                f"step {self.step}: grains {self._ids[i]} and {self._ids[j]} interpenetrate "
                f"(compression {2 * self.material.radius - d:.3e} m > max_overlap "
                f"{self.max_overlap:.3e} m); reduce dt or the impact speed",
                self.step, [self._ids[i], self._ids[j]], "overlap")

    def _partners(self, i: int) -> list[int]:
        out = []
        for k in range(int(self._nslot[i])):
            p = int(self._slots[i, k])
            a, b = int(self._contact_pairs[p, 0]), int(self._contact_pairs[p, 1])
            out.append(b if a == i else a)
        return out

    def _raise_nan(self, i: int, step: int) -> None:
        ids = [int(self._ids[i])] + [int(self._ids[j]) for j in self._partners(i)]
        raise NumericalInstabilityError(
            f"step {step}: non-finite state at grain {self._ids[i]} (x={self._x[i].tolist()}, "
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
            ids = [int(self._ids[i]) for i in worst]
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

    def contact_ids(self) -> np.ndarray:
        """Grain ids (P, 2) of the live contacts (``state()["contacts"]`` without copying the
        grains)."""
        return self._ids[self._contact_pairs[:self.n_contacts, :2]]

    def contact_index(self) -> np.ndarray:
        """Indices (P, 2) int64 into the caller's grain arrays of the live contacts (the first
        grain is the pointer n1's): ``contacts()["index"]`` without the contact state."""
        return self.order[self._contact_pairs[:self.n_contacts, :2]]

    def contacts(self) -> dict[str, np.ndarray]:
        """Live contacts: grain ids (P, 2), indices (P, 2) into the caller's grain arrays
        (the first grain is the pointer n1's), and the contact-state columns."""
        npair = self.n_contacts
        idx = self._contact_pairs[:npair, :2].astype(np.int64)
        out = {"ids": self._ids[idx], "index": self.order[idx]}
        lay = self.layout
        for name, key in (("n1", "N1"), ("n2", "N2"), ("shear_history", "XI")):
            if key in lay:
                out[name] = self._contact_state[:npair, lay[key]:lay[key] + 3].copy()
        if "PHI" in lay:
            out["twist"] = self._contact_state[:npair, lay["PHI"]].copy()
        return out

    def state(self, forces: bool = True, spins: bool = True, ids: bool = True,
              contacts: bool = True) -> dict[str, np.ndarray]:
        """Copies of positions [m], velocities [m/s], omegas [rad/s] (left out with
        ``spins=False``), forces [N], torques [N m] (left out with ``forces=False``: samples
        of a large run need not copy them), ids and contacts (P, 2 ids; each left out with
        ``False``: 8 and 16 B per grain of a bonded aggregate)."""
        self._require_state()
        n = self._x.shape[0]
        back = self._caller_order
        out = {"positions": back(self._x), "velocities": back(self._v),
               "step": np.int64(self.step), "time": np.float64(self.time)}
        if ids:
            out["ids"] = self.ids
        if contacts:
            out["contacts"] = self.contact_ids()
        if spins:
            out["omegas"] = back(self._w)
        if forces:
            out["forces"] = back(self._f)
            out["torques"] = back(self._t) if self._t.shape[0] == n else np.zeros((n, 3))
        return out

    def release(self) -> None:
        """Free the per-grain and contact arrays at the end of a run, before its analysis
        (which then needs only the :meth:`state` copied out): each is replaced by an empty
        array of its dtype (:meth:`release_state` copies the state out on the way). ``step``,
        :attr:`counters`, :attr:`history` stay; running, :meth:`energies`, :meth:`state` and
        checkpoints raise RuntimeError afterwards."""
        n = self._x.shape[0]
        for name, arr in self._arrays().items():
            if (arr.ndim and arr.shape[0] == n) or name.startswith("_contact"):
                setattr(self, name, np.empty((0,) + arr.shape[1:], arr.dtype))
        self._released = True

    def release_state(self) -> dict[str, np.ndarray]:
        """:meth:`state` without forces and :meth:`release` in one, freeing as it copies: the
        contact tables go once the contacts' ids are out, so the grains' copies never sit
        beside the whole kernel state (512,000 grains: ~40 MB less at the end of a run)."""
        self._require_state()
        out = {"contacts": self.contact_ids(), "step": np.int64(self.step),
               "time": np.float64(self.time)}
        for name in ("_contact_state", "_contact_pairs"):
            shape, dtype = getattr(self, name).shape, getattr(self, name).dtype
            setattr(self, name, np.empty((0,) + shape[1:], dtype))
        back = self._caller_order
        out.update(positions=back(self._x), velocities=back(self._v), omegas=back(self._w),
                   ids=self.ids)
        self.release()
        return out

    def _require_state(self) -> None:
        if getattr(self, "_released", False):
            raise RuntimeError("this simulation's arrays were freed (release()); it can no "
                               "longer run, report its state or write a checkpoint")

    def coordination_number(self) -> float:
        """Mean number of contacts per grain, 2 P / N."""
        return 2.0 * self.n_contacts / self._x.shape[0]

    # ------------------------------------------------------------------ checkpoints
    def _arrays(self) -> dict[str, np.ndarray]:
        """Every array this simulation holds, by attribute name (the kernel's whole state)."""
        return {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}

    def _python_state(self) -> dict[str, Any]:
        return {"step": int(self.step), "history": self.history, "last": self._last,
                "kernel": self.kernel.__name__, "layout": dict(self.layout),
                "dt": self.dt, "n": int(self._x.shape[0])}

    def save_checkpoint(self, path: str | Any, extra: dict[str, np.ndarray] | None = None,
                        extra_meta: dict[str, Any] | None = None) -> None:
        """Write the complete state to ``path`` (``.npz``, atomically: temporary file + rename).

        Every array attribute is saved (see :mod:`jkr_kernel.checkpoint`), so
        :meth:`restore_checkpoint` continues bit for bit. ``extra`` arrays and the JSON-able
        ``extra_meta`` of the caller travel with it. Call it between :meth:`run` calls or from
        a run callback (the state is then synchronised).
        """
        self._require_state()
        meta = self._python_state()
        meta["extra_meta"] = extra_meta or {}
        _ckpt.save(path, self._arrays(), meta, extra)

    def restore_checkpoint(self, source: str | Any) -> "_ckpt.Checkpoint":
        """Replace this simulation's state by a checkpoint's (a path or a loaded
        :class:`~jkr_kernel.checkpoint.Checkpoint`) and return the checkpoint (for its
        ``extra`` arrays and ``extra_meta``).

        The simulation must have been built for the same scene (material, effects, time step,
        grains): its parameter vector, array set and layouts are checked, and a checkpoint that
        does not fit raises :class:`~jkr_kernel.checkpoint.CheckpointError`. A checkpoint of
        another kernel build (same layout) restores; its ``meta["kernel"]`` says which build
        wrote it, and the run is then not bit-identical to an uninterrupted one.
        """
        ck = source if isinstance(source, _ckpt.Checkpoint) else _ckpt.load(source, False)
        stored = {k: v for k, v in ck.headers.items() if k not in _DERIVED}
        unordered = _SPATIAL_ORDER - set(stored)
        current = self._arrays()
        if unordered == _SPATIAL_ORDER:
            # written by a build without the spatial order: its rows are the caller's order
            current = {k: a for k, a in current.items() if k not in _SPATIAL_ORDER}
        _ckpt.check_compatible(current, stored, _WIDENING_TABLES)
        fresh_width = {name: current[name].shape[1] for name in _WIDENING_TABLES}
        del current   # it holds every old array: none could be freed below while it lives
        if ck.headers["_x"][0] != self._x.shape:
            raise _ckpt.CheckpointError(f"the checkpoint has {ck.headers['_x'][0][0]} grains, "
                                        f"this simulation {self._x.shape[0]}")
        small = dict(_ckpt.read_arrays(ck, ("_params", "_wall_table")))
        mine, theirs = self._params.copy(), small["_params"].copy()
        mine[P.P_PAR] = theirs[P.P_PAR] = 0.0   # the thread count may differ between sittings
        if (not np.array_equal(mine, theirs) or ck.meta.get("layout") != dict(self.layout)
                or not np.array_equal(small["_wall_table"], self._wall_table)):
            raise _ckpt.CheckpointError("the checkpoint belongs to another scene (parameter "
                                        "vector, walls or contact-table layout differs)")
        # one array at a time, each freed before its replacement is read (the peak is the
        # state plus nothing, not two states); a failure past this point leaves the
        # simulation unusable, which the caller learns from the CheckpointError
        for name in sorted(stored):
            setattr(self, name, None)
            (_, arr), = _ckpt.read_arrays(ck, (name,))
            setattr(self, name, np.ascontiguousarray(arr))
        self._narrow_widened_tables(fresh_width)
        if unordered == _SPATIAL_ORDER:
            self.order = np.arange(self._x.shape[0], dtype=np.int64)
            (_, ids), = _ckpt.read_arrays(ck, ("ids",))   # the rows are the caller's order
            self._ids = np.ascontiguousarray(ids)
        self.step = int(ck.meta["step"])
        self.history = list(ck.meta["history"])
        self._last = dict(ck.meta["last"])
        return ck

    def _narrow_widened_tables(self, fresh_width: dict[str, int]) -> None:
        """Cut each widening table back to the columns in use (at least a fresh simulation's
        width): a grain that once had 16 neighbours made the whole table 16 wide, and it stays
        so, 64 B per grain, until the run ends. The kernel widens it again where a grain needs
        more (``build_half_list``, ``_grow_slots``), filling it in the same order, so the run
        stays bit-identical to an uninterrupted one."""
        for name, count in _WIDENING_COUNTS.items():
            table = getattr(self, name)
            used = int(getattr(self, count).max(initial=0))
            width = max(fresh_width[name], used)
            if width < table.shape[1]:
                setattr(self, name, np.ascontiguousarray(table[:, :width]))

    def evaluate_forces(self) -> None:
        """Recompute forces/torques of the current state without moving (for tests)."""
        self._call(self.kernel.MODE_EVALUATE)
