"""Writer for LAMMPS/LIGGGHTS ``dump custom`` text.

Floats are written with ``%.17g`` by default, enough digits for every double
to read back bit for bit (:class:`~orchestrator.post.dump_text.DumpReader`
parses exactly); integer columns with ``%d``.  A path ending in ``.gz`` is
gzip-compressed.  Output is what LAMMPS writes, without its trailing blanks::

    ITEM: TIMESTEP
    100
    ITEM: NUMBER OF ATOMS
    2
    ITEM: BOX BOUNDS pp pp ff
    0 0.10000000000000001
    ...
    ITEM: ATOMS id type x y z
    1 1 0.01 0.02 0.029999999999999999

Rows are formatted in blocks of 65 536 with one C-level ``%`` per row (the
cost is Python's float formatting, about 0.3 s per 100 000 atoms x 9 columns).

Examples
--------
>>> with DumpWriter("out/dump.kernel.gz") as w:
...     w.write_frame(0, box, {"id": ids, "type": types, "x": x, "y": y, "z": z})
>>> write_dump("copy.dump", DumpReader("run/dump.liggghts"))
"""

from __future__ import annotations

import gzip
import io
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO

import numpy as np

from .frame import Box, Frame, check_columns

__all__ = ["DumpWriter", "as_box", "format_rows", "write_dump"]

ROWS_PER_BLOCK = 65536


def as_box(box, boundary: tuple[str, str, str] | None = None) -> Box:
    """Coerce ``box`` to a :class:`Box`.

    Accepts a :class:`Box`; a (3, 2) array of ``[lo, hi]`` rows; a pair
    ``(lo, hi)`` of 3-vectors; or a mapping with ``lo``, ``hi`` and optional
    ``tilt``, ``boundary``.  ``boundary`` fills in missing flags.
    """
    if isinstance(box, Box):
        if box.boundary is None and boundary is not None:
            return Box(box.lo, box.hi, box.tilt, boundary, printed_bounds=box.printed_bounds)
        return box
    if isinstance(box, Mapping):
        return Box(box["lo"], box["hi"], box.get("tilt"), box.get("boundary", boundary))
    arr = np.asarray(box, dtype=np.float64)
    if arr.shape == (3, 2):
        return Box(arr[:, 0], arr[:, 1], None, boundary)
    if arr.shape == (2, 3):
        return Box(arr[0], arr[1], None, boundary)
    raise ValueError(f"cannot make a box from {box!r}: give a Box, a (3, 2) [lo, hi] array, "
                     f"(lo, hi) or a mapping with 'lo' and 'hi'")


def _column_format(col: np.ndarray, float_format: str) -> str:
    kind = col.dtype.kind
    if kind in "iub":
        return "%d"
    if kind == "f":
        return float_format
    return "%s"


def format_rows(columns: list[np.ndarray], float_format: str = "%.17g", sep: str = " ",
                prefix: str = "") -> Iterable[str]:
    """Yield text blocks of formatted rows (each ending in a newline).

    Parameters
    ----------
    columns : list of ndarray, shape (N,)
        Per-row values; integer dtypes use ``%d``, floats ``float_format``.
    float_format : str
        printf-style format for floats.
    sep : str
        Field separator.
    prefix : str
        Text put before every row (e.g. ``"1000,"`` for the CSV timestep).
    """
    if not columns:
        return
    n = len(columns[0])
    line = prefix.replace("%", "%%") + sep.join(_column_format(c, float_format) for c in columns) + "\n"
    fmt = line.__mod__
    for a in range(0, n, ROWS_PER_BLOCK):
        b = min(n, a + ROWS_PER_BLOCK)
        rows = zip(*[c[a:b].tolist() for c in columns])
        yield "".join(map(fmt, rows))


def _fmt(v: float, float_format: str) -> str:
    return float_format % float(v)


def format_header(timestep: int, box: Box, names: list[str], n: int, time: float | None = None,
                  float_format: str = "%.17g") -> str:
    """The header of one frame, up to and including the ``ITEM: ATOMS`` line."""
    parts = []
    if time is not None:
        parts.append(f"ITEM: TIME\n{_fmt(time, float_format)}\n")
    flags = " ".join(box.boundary) if box.boundary is not None else "pp pp pp"
    bounds = box.bounds
    parts.append(f"ITEM: TIMESTEP\n{int(timestep)}\nITEM: NUMBER OF ATOMS\n{int(n)}\n")
    if box.tilt is not None:
        parts.append(f"ITEM: BOX BOUNDS xy xz yz {flags}\n")
        for k in range(3):
            parts.append(f"{_fmt(bounds[k, 0], float_format)} {_fmt(bounds[k, 1], float_format)} "
                         f"{_fmt(box.tilt[k], float_format)}\n")
    else:
        parts.append(f"ITEM: BOX BOUNDS {flags}\n")
        for k in range(3):
            parts.append(f"{_fmt(bounds[k, 0], float_format)} {_fmt(bounds[k, 1], float_format)}\n")
    parts.append("ITEM: ATOMS " + " ".join(names) + "\n")
    return "".join(parts)


class DumpWriter:
    """Write frames to a ``dump custom`` text file, one at a time.

    Parameters
    ----------
    target : str, PathLike or file object
        A path (``.gz`` -> gzip) or an open text or binary file (not closed by us).
    float_format : str
        printf-style float format; the default ``%.17g`` round-trips exactly.
    boundary : tuple of 3 str
        Flags written when a box carries none.
    append : bool
        Append to an existing file instead of replacing it.
    compresslevel : int
        gzip level for ``.gz`` paths.
    """

    def __init__(self, target: str | os.PathLike | IO, *, float_format: str = "%.17g",
                 boundary: tuple[str, str, str] = ("pp", "pp", "pp"), append: bool = False,
                 compresslevel: int = 6):
        self.float_format = float_format
        self.boundary = tuple(boundary)
        self.frames_written = 0
        self._own = False
        if isinstance(target, (str, os.PathLike)):
            self.path: Path | None = Path(target)
            mode = "ab" if append else "wb"
            if self.path.suffix == ".gz":
                self._f: IO = gzip.open(self.path, mode, compresslevel=compresslevel)
            else:
                self._f = open(self.path, mode)
            self._own = True
            self._text = False
        else:
            self.path = None
            self._f = target
            self._text = isinstance(target, io.TextIOBase)

    def _emit(self, text: str) -> None:
        self._f.write(text if self._text else text.encode("ascii"))

    def write_frame(self, timestep: int, box, columns: Mapping[str, np.ndarray], *,
                    time: float | None = None) -> None:
        """Append one frame.

        Parameters
        ----------
        timestep : int
            Simulation step.
        box : Box or array_like
            See :func:`as_box`.
        columns : mapping of str to ndarray, shape (N,)
            Per-atom columns, written in mapping order.  Integer arrays are
            written with ``%d``, floats with ``float_format``.
        time : float, optional
            Written as ``ITEM: TIME`` (as LAMMPS ``dump_modify time yes``).
        """
        cols = {k: np.asarray(v) for k, v in columns.items()}
        if not cols:
            raise ValueError("a frame needs at least one column")
        n = check_columns(cols)
        b = as_box(box, self.boundary)
        self._emit(format_header(timestep, b, list(cols), n, time, self.float_format))
        for text in format_rows(list(cols.values()), self.float_format):
            self._emit(text)
        self.frames_written += 1

    def flush(self) -> None:
        """Push what was written to the operating system (e.g. before noting the file's length
        in a checkpoint)."""
        self._f.flush()

    def write(self, frame: Frame) -> None:
        """Append a :class:`Frame` (its box is required)."""
        if frame.box is None:
            raise ValueError(f"frame at timestep {frame.timestep} has no box; a dump needs one")
        self.write_frame(frame.timestep, frame.box, frame.columns, time=frame.time)

    def flush(self) -> None:
        """Push written frames to the file (e.g. so that a reader can see them)."""
        self._f.flush()

    def close(self) -> None:
        """Flush and close (a file object passed in is only flushed)."""
        if self._own:
            self._f.close()
        else:
            self._f.flush()

    def __enter__(self) -> DumpWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_dump(target, frames: Iterable[Frame] | Frame, **kwargs) -> int:
    """Write frames (an iterable, e.g. a reader, or a single frame) to ``target``.

    Keyword arguments go to :class:`DumpWriter`.  Returns the number of frames written.
    """
    if isinstance(frames, Frame):
        frames = [frames]
    with DumpWriter(target, **kwargs) as w:
        for frame in frames:
            w.write(frame)
        return w.frames_written
