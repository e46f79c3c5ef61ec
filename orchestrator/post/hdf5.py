"""HDF5 export of frames: ragged columns with an offsets array (h5py).

Layout (``format = "orchestrator.post.frames"``, ``version = 1``); F frames,
M = sum of atoms over all frames::

    /                      attrs: format, version, columns (names, file order),
                                  n_frames, source (what was converted, if given)
    /timestep      (F,)    int64
    /time          (F,)    float64   simulation time, NaN where the source has none
    /natoms        (F,)    int64
    /offsets       (F+1,)  int64     rows of frame k are offsets[k] : offsets[k+1]
    /box/lo        (F, 3)  float64   box corners (length units: m in SI)
    /box/hi        (F, 3)  float64
    /box/tilt      (F, 3)  float64   xy xz yz (0 for an orthogonal box)
    /box/triclinic (F,)    bool
    /box/boundary  (F, 3)  |S2      LAMMPS flags 'pp', 'ff', 'fm', ... ('' = unknown)
    /columns/<name> (M,)   int64 for id/type/mol/... and integer data, float64
                           otherwise, UTF-8 strings for text columns

A frame without a box (VTK without its bounding-box file) has NaN ``lo``/``hi``.
Every frame with atoms must have the same columns (the first such frame fixes
them; frames without atoms may differ, e.g. an empty VTK frame has only x y z).

The file is written frame by frame into resizable, chunked datasets, so memory
stays at one frame whatever the length of the dump; optional compression
(``"gzip"``, ``"lzf"``) applies to the columns.

Reading one frame back::

    with h5py.File(path) as h:
        a, b = h["offsets"][k : k + 2]
        x = h["columns/x"][a:b]

or :class:`HDF5Reader` / :func:`read_hdf5`, which return :class:`Frame` objects.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from .errors import DumpFormatError, TimestepNotFoundError
from .frame import Box, Frame

__all__ = ["FORMAT", "HDF5Reader", "HDF5Writer", "VERSION", "read_hdf5", "write_hdf5"]

FORMAT = "orchestrator.post.frames"
VERSION = 1
_COLUMN_CHUNK = 1 << 16
_FRAME_CHUNK = 256


def _kind(col: np.ndarray) -> str:
    k = col.dtype.kind
    if k in "iub":
        return "int"
    if k == "f":
        return "float"
    return "str"


class HDF5Writer:
    """Append frames to an HDF5 file in the layout of this module.

    Parameters
    ----------
    path : str or PathLike
        Output file (replaced).
    compression : {None, "gzip", "lzf"}
        Compression of the column datasets.
    source : str, optional
        Recorded in the root attribute ``source``.
    """

    def __init__(self, path: str | os.PathLike, *, compression: str | None = None, source: str | None = None):
        import h5py

        self.path = Path(path)
        self._h = h5py.File(self.path, "w")
        self._h.attrs["format"] = FORMAT
        self._h.attrs["version"] = VERSION
        if source is not None:
            self._h.attrs["source"] = str(source)
        self.compression = compression
        self._names: list[str] | None = None
        self._kinds: dict[str, str] = {}
        self.n_frames = 0
        self.n_rows = 0
        h = self._h
        self._per_frame = {
            "timestep": h.create_dataset("timestep", (0,), np.int64, maxshape=(None,), chunks=(_FRAME_CHUNK,)),
            "time": h.create_dataset("time", (0,), np.float64, maxshape=(None,), chunks=(_FRAME_CHUNK,)),
            "natoms": h.create_dataset("natoms", (0,), np.int64, maxshape=(None,), chunks=(_FRAME_CHUNK,)),
            "box/lo": h.create_dataset("box/lo", (0, 3), np.float64, maxshape=(None, 3), chunks=(_FRAME_CHUNK, 3)),
            "box/hi": h.create_dataset("box/hi", (0, 3), np.float64, maxshape=(None, 3), chunks=(_FRAME_CHUNK, 3)),
            "box/tilt": h.create_dataset("box/tilt", (0, 3), np.float64, maxshape=(None, 3), chunks=(_FRAME_CHUNK, 3)),
            "box/triclinic": h.create_dataset("box/triclinic", (0,), bool, maxshape=(None,), chunks=(_FRAME_CHUNK,)),
            "box/boundary": h.create_dataset("box/boundary", (0, 3), "S2", maxshape=(None, 3), chunks=(_FRAME_CHUNK, 3)),
        }
        self._offsets = h.create_dataset("offsets", (1,), np.int64, maxshape=(None,), chunks=(_FRAME_CHUNK,))
        self._offsets[0] = 0
        self._cols: dict = {}
        self._first_names: list[str] | None = None

    def _create_columns(self, frame: Frame) -> None:
        import h5py

        self._names = frame.names
        self._h.attrs["columns"] = np.array(self._names, dtype=h5py.string_dtype())
        for name in self._names:
            col = np.asarray(frame.columns[name])
            kind = _kind(col)
            self._kinds[name] = kind
            dtype = {"int": np.int64, "float": np.float64, "str": h5py.string_dtype()}[kind]
            self._cols[name] = self._h.create_dataset(
                f"columns/{name}", (0,), dtype, maxshape=(None,), chunks=(_COLUMN_CHUNK,),
                compression=self.compression)

    def write(self, frame: Frame) -> None:
        """Append one frame.

        Columns are fixed by the first frame with atoms; frames without atoms may
        list other columns (a VTK frame with no particles has only x y z).
        """
        k, n = self.n_frames, frame.n_atoms
        if self._first_names is None:
            self._first_names = frame.names
        if self._names is None and n:
            self._create_columns(frame)
        if n and frame.names != self._names:
            raise ValueError(f"frame at timestep {frame.timestep} has columns {frame.names}; "
                             f"the file was started with {self._names} (all frames must match)")
        for ds in self._per_frame.values():
            ds.resize(k + 1, axis=0)
        p = self._per_frame
        p["timestep"][k] = frame.timestep
        p["time"][k] = np.nan if frame.time is None else frame.time
        p["natoms"][k] = n
        box = frame.box
        if box is None:
            p["box/lo"][k] = np.nan
            p["box/hi"][k] = np.nan
            p["box/tilt"][k] = 0.0
            p["box/triclinic"][k] = False
            p["box/boundary"][k] = [b"", b"", b""]
        else:
            p["box/lo"][k] = box.lo
            p["box/hi"][k] = box.hi
            p["box/tilt"][k] = box.tilt if box.tilt is not None else 0.0
            p["box/triclinic"][k] = box.tilt is not None
            p["box/boundary"][k] = [b.encode() for b in box.boundary] if box.boundary else [b"", b"", b""]
        a, b = self.n_rows, self.n_rows + n
        if n:
            for name, ds in self._cols.items():
                col = np.asarray(frame.columns[name])
                if _kind(col) != self._kinds[name] and not (self._kinds[name] == "float" and _kind(col) == "int"):
                    raise ValueError(f"column {name!r} changed type at timestep {frame.timestep}")
                ds.resize(b, axis=0)
                ds[a:b] = col.astype(str).astype(object) if self._kinds[name] == "str" else col
        self._offsets.resize(k + 2, axis=0)
        self._offsets[k + 1] = b
        self.n_rows = b
        self.n_frames = k + 1

    def close(self) -> None:
        """Write the root attributes and close the file."""
        if self._h:
            if self._names is None:  # no frame had atoms: columns of the first frame, empty
                self._names = list(self._first_names or [])
                import h5py

                self._h.attrs["columns"] = np.array(self._names, dtype=h5py.string_dtype())
                for name in self._names:
                    self._h.create_dataset(f"columns/{name}", (0,), np.float64, maxshape=(None,))
            self._h.attrs["n_frames"] = self.n_frames
            self._h.close()
            self._h = None

    def __enter__(self) -> HDF5Writer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_hdf5(path: str | os.PathLike, frames: Iterable[Frame], *, compression: str | None = None,
               source: str | None = None) -> Path:
    """Export frames (streamed, one in memory at a time) to ``path``; returns the path."""
    with HDF5Writer(path, compression=compression, source=source) as w:
        for frame in frames:
            w.write(frame)
    return Path(path)


class HDF5Reader:
    """Frames of a file written by :class:`HDF5Writer` (random access, streaming iteration)."""

    def __init__(self, path: str | os.PathLike):
        import h5py

        self.path = Path(path)
        self._h = h5py.File(self.path, "r")
        if self._h.attrs.get("format") != FORMAT:
            self._h.close()
            raise DumpFormatError(self.path, f"not an {FORMAT} HDF5 export (root attribute 'format' missing)")
        self.names = [n.decode() if isinstance(n, bytes) else str(n) for n in self._h.attrs["columns"]]
        self._ts = self._h["timestep"][:]
        self._off = self._h["offsets"][:]

    def __len__(self) -> int:
        return int(self._ts.size)

    @property
    def timesteps(self) -> np.ndarray:
        return self._ts.copy()

    def __getitem__(self, k: int) -> Frame:
        n = len(self)
        if not -n <= k < n:
            raise IndexError(f"frame {k} out of range: the file has {n} frames")
        k %= n
        h = self._h
        a, b = int(self._off[k]), int(self._off[k + 1])
        cols = {}
        for name in self.names:
            ds = h[f"columns/{name}"]
            col = ds[a:b]
            if ds.dtype.kind == "O":
                col = np.array([c.decode() if isinstance(c, bytes) else c for c in col], dtype=str)
            cols[name] = col
        lo, hi = h["box/lo"][k], h["box/hi"][k]
        box = None
        if np.all(np.isfinite(lo)):
            flags = tuple(f.decode() for f in h["box/boundary"][k])
            box = Box(lo, hi, h["box/tilt"][k] if bool(h["box/triclinic"][k]) else None,
                      flags if all(flags) else None)
        t = float(h["time"][k])
        return Frame(int(self._ts[k]), box, cols, None if np.isnan(t) else t, f"{self.path}#{k}")

    def __iter__(self) -> Iterator[Frame]:
        for k in range(len(self)):
            yield self[k]

    def frame_at(self, timestep: int) -> Frame:
        hits = np.flatnonzero(self._ts == int(timestep))
        if not hits.size:
            raise TimestepNotFoundError(f"timestep {timestep} is not in {self.path}")
        return self[int(hits[0])]

    def close(self) -> None:
        self._h.close()

    def __enter__(self) -> HDF5Reader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_hdf5(path: str | os.PathLike) -> list[Frame]:
    """All frames of an HDF5 export."""
    with HDF5Reader(path) as r:
        return list(r)
