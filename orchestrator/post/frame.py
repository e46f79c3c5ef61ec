"""Frames: one snapshot of per-atom columns, with its timestep and box.

Every reader of :mod:`orchestrator.post` (text dumps, VTK, HDF5 exports) returns
:class:`Frame` objects, and every writer takes them, so analysis code never
depends on where a snapshot came from.

Units are whatever the producer used; the product's scenes run in SI units
(m, s, kg), which the metrics module assumes.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["INTEGER_COLUMNS", "Box", "Frame"]

#: Columns that LAMMPS/LIGGGHTS write as integers; readers return them as int64.
INTEGER_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz", "id_multisphere"})

_POSITION_SETS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))


def _vec3(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {np.shape(value)}")
    return arr


@dataclass(frozen=True, eq=False)
class Box:
    """Simulation box, as LAMMPS defines it.

    Parameters
    ----------
    lo, hi : array_like, shape (3,)
        Box corners (length units, m in SI).  For a triclinic box these are the
        box parameters ``xlo..zhi`` (not the bounding box printed in dumps).
    tilt : array_like, shape (3,), optional
        Tilt factors ``(xy, xz, yz)`` (length units); ``None`` for an orthogonal box.
    boundary : tuple of 3 str, optional
        LAMMPS boundary flags per axis, e.g. ``("pp", "ff", "fm")``; ``None`` if
        unknown (VTK output does not record them).

    Notes
    -----
    A box read from a dump keeps the bounds exactly as printed, and
    :attr:`bounds` returns them, so a triclinic box is written back
    bit-for-bit (``lo = xlo_bound - min(0, xy, xz, xy + xz)`` is not exactly
    invertible in floating point).
    """

    lo: np.ndarray
    hi: np.ndarray
    tilt: np.ndarray | None = None
    boundary: tuple[str, str, str] | None = None
    printed_bounds: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo", _vec3(self.lo, "lo"))
        object.__setattr__(self, "hi", _vec3(self.hi, "hi"))
        if self.tilt is not None:
            object.__setattr__(self, "tilt", _vec3(self.tilt, "tilt"))
        if self.boundary is not None:
            flags = tuple(str(b) for b in self.boundary)
            if len(flags) != 3:
                raise ValueError(f"boundary needs 3 flags, got {self.boundary!r}")
            object.__setattr__(self, "boundary", flags)

    # -- derived quantities ------------------------------------------------------
    @property
    def is_triclinic(self) -> bool:
        """True when tilt factors are present (even if they are zero)."""
        return self.tilt is not None

    @property
    def lengths(self) -> np.ndarray:
        """Edge lengths ``hi - lo``, shape (3,)."""
        return self.hi - self.lo

    @property
    def volume(self) -> float:
        """Box volume (length**3; m**3 in SI).  Tilt does not change it."""
        return float(np.prod(self.lengths))

    @property
    def periodic(self) -> tuple[bool, bool, bool]:
        """Per axis: True when the boundary flag is ``pp``."""
        if self.boundary is None:
            return (False, False, False)
        return tuple(b == "pp" for b in self.boundary)  # type: ignore[return-value]

    @property
    def bounds(self) -> np.ndarray:
        """The (3, 2) bounds LAMMPS prints in a dump (the bounding box if triclinic)."""
        if self.printed_bounds is not None:
            return self.printed_bounds.copy()
        lo = self.lo.copy()
        hi = self.hi.copy()
        if self.tilt is not None:
            xy, xz, yz = self.tilt
            lo[0] += min(0.0, xy, xz, xy + xz)
            hi[0] += max(0.0, xy, xz, xy + xz)
            lo[1] += min(0.0, yz)
            hi[1] += max(0.0, yz)
        return np.stack([lo, hi], axis=1)

    @classmethod
    def from_bounds(cls, bounds, tilt=None, boundary=None) -> Box:
        """Box from the (3, 2) bounds printed in a dump (inverse of :attr:`bounds`)."""
        b = np.asarray(bounds, dtype=np.float64).reshape(3, 2)
        lo = b[:, 0].copy()
        hi = b[:, 1].copy()
        if tilt is not None:
            xy, xz, yz = (float(t) for t in np.asarray(tilt, dtype=np.float64).reshape(3))
            lo[0] -= min(0.0, xy, xz, xy + xz)
            hi[0] -= max(0.0, xy, xz, xy + xz)
            lo[1] -= min(0.0, yz)
            hi[1] -= max(0.0, yz)
        return cls(lo, hi, tilt, boundary, printed_bounds=b.copy())

    def h_matrix(self) -> np.ndarray:
        """Upper-triangular cell matrix (columns = edge vectors a, b, c), shape (3, 3)."""
        lx, ly, lz = self.lengths
        xy, xz, yz = self.tilt if self.tilt is not None else (0.0, 0.0, 0.0)
        return np.array([[lx, xy, xz], [0.0, ly, yz], [0.0, 0.0, lz]])

    def unscale(self, scaled: np.ndarray) -> np.ndarray:
        """Positions from fractional coordinates, ``lo + H @ s``; (N, 3) -> (N, 3)."""
        s = np.asarray(scaled, dtype=np.float64)
        return self.lo + s @ self.h_matrix().T

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Box):
            return NotImplemented
        same_tilt = (self.tilt is None and other.tilt is None) or (
            self.tilt is not None and other.tilt is not None and np.array_equal(self.tilt, other.tilt)
        )
        return (
            np.array_equal(self.lo, other.lo)
            and np.array_equal(self.hi, other.hi)
            and same_tilt
            and self.boundary == other.boundary
        )

    def __repr__(self) -> str:
        tilt = "" if self.tilt is None else f", tilt={self.tilt.tolist()}"
        return f"Box(lo={self.lo.tolist()}, hi={self.hi.tolist()}{tilt}, boundary={self.boundary})"


@dataclass(eq=False)
class Frame:
    """One snapshot: timestep, box and per-atom columns.

    Parameters
    ----------
    timestep : int
        The simulation step.
    box : Box or None
        Simulation box (``None`` when the source has none, e.g. a VTK file
        without its bounding-box companion).
    columns : dict of str to ndarray, shape (N,)
        Per-atom values in file order.  ``id``, ``type``, ``mol``... are int64,
        the rest float64 (a non-numeric column, e.g. LAMMPS ``element``, is str).
    time : float, optional
        Simulation time if the file records it (LAMMPS ``dump_modify time yes``).
    source : str, optional
        Where the frame came from (``path`` or ``path@offset``), for messages.

    Examples
    --------
    >>> frame["x"], frame.positions.shape, frame.n_atoms
    """

    timestep: int
    box: Box | None
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    time: float | None = None
    source: str | None = None

    # -- mapping-like access -------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r} in frame at timestep {self.timestep}; "
                           f"columns are {self.names}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return self.n_atoms

    @property
    def names(self) -> list[str]:
        """Column names in file order."""
        return list(self.columns)

    @property
    def n_atoms(self) -> int:
        """Number of atoms N."""
        for col in self.columns.values():
            return int(col.shape[0])
        return 0

    # -- physical views --------------------------------------------------------------
    def _stack(self, names: tuple[str, str, str]) -> np.ndarray:
        return np.column_stack([np.asarray(self.columns[n], dtype=np.float64) for n in names])

    def has_positions(self) -> bool:
        """True when one of the coordinate triples (x/xu/xs/xsu) is present."""
        return any(all(n in self.columns for n in names) for names in _POSITION_SETS)

    @property
    def positions(self) -> np.ndarray:
        """Atom positions, shape (N, 3) (length units).

        Taken from ``x y z`` if present, else ``xu yu zu`` (unwrapped), else the
        scaled ``xs ys zs`` / ``xsu ysu zsu`` converted with the box
        (triclinic boxes included).
        """
        for names in _POSITION_SETS:
            if all(n in self.columns for n in names):
                pos = self._stack(names)
                if names[0].startswith("xs"):
                    if self.box is None:
                        raise ValueError("scaled coordinates need a box to convert")
                    pos = self.box.unscale(pos)
                return pos
        raise KeyError(f"frame at timestep {self.timestep} has no coordinates "
                       f"(x y z, xu yu zu, xs ys zs or xsu ysu zsu); columns are {self.names}")

    def vector(self, prefix: str) -> np.ndarray:
        """Stack ``<prefix>x <prefix>y <prefix>z`` as (N, 3), e.g. ``vector("v")``, ``vector("omega")``."""
        names = (f"{prefix}x", f"{prefix}y", f"{prefix}z")
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise KeyError(f"frame at timestep {self.timestep} lacks {missing}; columns are {self.names}")
        return self._stack(names)

    @property
    def velocities(self) -> np.ndarray:
        """``vx vy vz`` as (N, 3) (velocity units, m/s in SI)."""
        return self.vector("v")

    @property
    def ids(self) -> np.ndarray:
        """The ``id`` column (int64)."""
        return self["id"]

    # -- transformations -------------------------------------------------------------
    def select(self, mask_or_index) -> Frame:
        """A new frame with the rows chosen by a boolean mask or an index array."""
        cols = {k: v[mask_or_index] for k, v in self.columns.items()}
        return Frame(self.timestep, self.box, cols, self.time, self.source)

    def sorted_by_id(self) -> Frame:
        """A new frame with rows ordered by ``id`` (stable); self if already sorted."""
        ids = self["id"]
        if ids.size < 2 or bool(np.all(ids[1:] >= ids[:-1])):
            return self
        return self.select(np.argsort(ids, kind="stable"))

    def with_columns(self, names) -> Frame:
        """A new frame keeping only ``names`` (in that order)."""
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise KeyError(f"frame at timestep {self.timestep} lacks {missing}; columns are {self.names}")
        return Frame(self.timestep, self.box, {n: self.columns[n] for n in names}, self.time, self.source)

    def to_dataframe(self, timestep_column: bool = False):
        """The columns as a :class:`pandas.DataFrame` (optionally with a ``timestep`` column)."""
        import pandas as pd

        data: dict[str, np.ndarray] = {}
        if timestep_column:
            data["timestep"] = np.full(self.n_atoms, self.timestep, dtype=np.int64)
        data.update(self.columns)
        return pd.DataFrame(data, copy=False)

    def equals(self, other: Frame) -> bool:
        """Bit-for-bit equality of timestep, box, column names/order and values."""
        if not isinstance(other, Frame):
            return False
        if self.timestep != other.timestep or self.names != other.names:
            return False
        if (self.box is None) != (other.box is None) or (self.box is not None and self.box != other.box):
            return False
        return all(
            a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
            for a, b in zip(self.columns.values(), other.columns.values())
        )

    def __repr__(self) -> str:
        return f"Frame(timestep={self.timestep}, n_atoms={self.n_atoms}, columns={self.names}, box={self.box!r})"


def check_columns(columns: Mapping[str, np.ndarray]) -> int:
    """Validate per-atom columns (1-D, equal length) and return N."""
    n = None
    for name, col in columns.items():
        arr = np.asarray(col)
        if arr.ndim != 1:
            raise ValueError(f"column {name!r} must be 1-D, got shape {arr.shape}")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise ValueError(f"column {name!r} has {arr.shape[0]} rows, expected {n}")
        if not name or any(ch.isspace() for ch in name):
            raise ValueError(f"column name {name!r} must be non-empty without blanks")
    return n or 0
