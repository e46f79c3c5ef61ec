"""Entry points for the ``post`` command-line verb: open, summarize, convert.

>>> s = summarize("runs/bed-quick/dump.liggghts", dt=1e-5)
>>> print(format_summary(s))
>>> convert("runs/bed-quick/dump.liggghts", "bed.h5")
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .csv_export import write_csv
from .dump_text import DumpReader, FrameHeader, expand_sources
from .errors import UnsupportedFormatError
from .hdf5 import HDF5Reader, write_hdf5
from .vtk import VTK_SUFFIXES, VTKSeriesReader

__all__ = ["EXPORT_SUFFIXES", "convert", "format_summary", "open_frames", "summarize"]

#: Export suffix -> format name understood by :func:`convert`.
EXPORT_SUFFIXES = {".h5": "hdf5", ".hdf5": "hdf5", ".csv": "csv"}

Reader = DumpReader | VTKSeriesReader | HDF5Reader


def _kind_of(source) -> str:
    paths = expand_sources(source)
    suffixes = {p.suffix.lower() for p in paths}
    if suffixes <= {".h5", ".hdf5"}:
        if len(paths) != 1:
            raise ValueError("give one HDF5 export at a time")
        return "hdf5"
    if suffixes <= set(VTK_SUFFIXES):
        return "vtk"
    return "dump"


def open_frames(source, **kwargs) -> Reader:
    """A reader for ``source``, chosen from what it names.

    Parameters
    ----------
    source : str, PathLike or iterable
        A ``dump custom`` text file (``.gz`` too) or a glob/list of them; a glob
        or list of ``dump custom/vtk`` files (``.vtk``/``.vtu``); or an HDF5 export
        (``.h5``/``.hdf5``) written by :func:`convert`.
    **kwargs
        Passed to the reader (``sort_by_id``, ``columns`` ...; not for HDF5).

    Returns
    -------
    DumpReader, VTKSeriesReader or HDF5Reader
        All iterate :class:`~orchestrator.post.frame.Frame` objects and support
        ``len``, ``[i]``, ``frame_at(timestep)`` and ``timesteps``.
    """
    kind = _kind_of(source)
    if kind == "hdf5":
        return HDF5Reader(expand_sources(source)[0])
    if kind == "vtk":
        return VTKSeriesReader(source, **kwargs)
    return DumpReader(source, **kwargs)


def _headers(reader: Reader) -> list[FrameHeader]:
    if isinstance(reader, HDF5Reader):
        h = reader._h
        natoms = h["natoms"][:]
        time = h["time"][:]
        return [FrameHeader(int(t), int(n), None, tuple(reader.names), None if np.isnan(tt) else float(tt),
                            None, 0, 0) for t, n, tt in zip(reader.timesteps, natoms, time)]
    return list(reader.iter_headers())


def _describe(reader: Reader, source) -> str:
    if hasattr(reader, "describe"):
        return reader.describe()
    return os.fspath(source) if isinstance(source, (str, os.PathLike)) else str(source)


def summarize(source, dt: float | None = None) -> dict[str, Any]:
    """What a dump holds, from its frame headers only (atom lines are not parsed).

    Parameters
    ----------
    source : str, PathLike or iterable
        Anything :func:`open_frames` accepts.
    dt : float, optional
        Time step (s); adds a ``time`` entry (timestep x dt).  Without it,
        ``ITEM: TIME`` values are used when the dump has them.

    Returns
    -------
    dict
        ``source``, ``format`` (dump, vtk, hdf5), ``files``, ``frames``,
        ``columns``, ``atoms`` {first, min, max, last}, ``timestep`` {first,
        last, span, interval (the most common spacing)}, ``time`` {first, last,
        span, dt} or None, ``box`` {lo, hi, tilt, boundary} of the last frame or None.
        JSON-serialisable.
    """
    kind = _kind_of(source)
    reader = open_frames(source)
    try:
        headers = _headers(reader)
        files = len(getattr(reader, "paths", [None]))
        out: dict[str, Any] = {"source": _describe(reader, source), "format": kind, "files": files,
                               "frames": len(headers), "columns": [], "atoms": None, "timestep": None,
                               "time": None, "box": None}
        if not headers:
            return out
        ts = np.array([h.timestep for h in headers], dtype=np.int64)
        natoms = np.array([h.natoms for h in headers], dtype=np.int64)
        out["columns"] = list(headers[-1].columns)
        out["atoms"] = {"first": int(natoms[0]), "min": int(natoms.min()), "max": int(natoms.max()),
                        "last": int(natoms[-1])}
        steps = np.diff(ts)
        interval = None
        if steps.size:
            vals, counts = np.unique(steps, return_counts=True)
            interval = int(vals[np.argmax(counts)])
        out["timestep"] = {"first": int(ts[0]), "last": int(ts[-1]), "span": int(ts[-1] - ts[0]),
                           "interval": interval}
        if dt is not None:
            out["time"] = {"first": float(ts[0] * dt), "last": float(ts[-1] * dt),
                           "span": float((ts[-1] - ts[0]) * dt), "dt": float(dt)}
        elif headers[0].time is not None and headers[-1].time is not None:
            out["time"] = {"first": headers[0].time, "last": headers[-1].time,
                           "span": headers[-1].time - headers[0].time, "dt": None}
        box = headers[-1].box
        if box is not None:
            out["box"] = {"lo": box.lo.tolist(), "hi": box.hi.tolist(),
                          "tilt": None if box.tilt is None else box.tilt.tolist(),
                          "boundary": None if box.boundary is None else list(box.boundary)}
        return out
    finally:
        reader.close()


def format_summary(summary: dict[str, Any]) -> str:
    """Human-readable text of a :func:`summarize` result (a few aligned lines)."""
    lines = [f"source    {summary['source']}", f"format    {summary['format']}"
             + (f" ({summary['files']} files)" if summary.get("files", 1) > 1 else ""),
             f"frames    {summary['frames']}"]
    if not summary["frames"]:
        return "\n".join(lines + ["(no complete frames)"])
    a, t = summary["atoms"], summary["timestep"]
    lines.append(f"atoms     first {a['first']}, min {a['min']}, max {a['max']}, last {a['last']}")
    every = f", every {t['interval']}" if t.get("interval") else ""
    lines.append(f"timesteps {t['first']} .. {t['last']} (span {t['span']}{every})")
    tm = summary.get("time")
    if tm:
        dt = f", dt = {tm['dt']:g} s" if tm.get("dt") else ""
        lines.append(f"time      {tm['first']:g} .. {tm['last']:g} s (span {tm['span']:g} s{dt})")
    lines.append(f"columns   {' '.join(summary['columns'])}")
    box = summary.get("box")
    if box:
        lo = ", ".join(f"{v:g}" for v in box["lo"])
        hi = ", ".join(f"{v:g}" for v in box["hi"])
        flags = f"  [{' '.join(box['boundary'])}]" if box.get("boundary") else ""
        tilt = f"  tilt ({', '.join(f'{v:g}' for v in box['tilt'])})" if box.get("tilt") else ""
        lines.append(f"box       ({lo}) .. ({hi}){tilt}{flags}")
    return "\n".join(lines)


def convert(source, to: str | os.PathLike, *, compression: str | None = None,
            sort_by_id: bool = False) -> Path:
    """Export every frame of ``source`` to HDF5 or CSV, chosen by the suffix of ``to``.

    Parameters
    ----------
    source : str, PathLike or iterable
        Anything :func:`open_frames` accepts (not an HDF5 export to itself).
    to : str or PathLike
        ``.h5``/``.hdf5`` (layout in :mod:`orchestrator.post.hdf5`) or ``.csv``.
    compression : {None, "gzip", "lzf"}
        HDF5 column compression.
    sort_by_id : bool
        Order atoms by id in every frame.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    UnsupportedFormatError
        For any other suffix.
    """
    to = Path(to)
    fmt = EXPORT_SUFFIXES.get(to.suffix.lower())
    if fmt is None:
        known = ", ".join(sorted(EXPORT_SUFFIXES))
        raise UnsupportedFormatError(f"cannot convert to {to.name!r}: unknown suffix {to.suffix or '(none)'!r}; "
                                     f"use one of {known}")
    kind = _kind_of(source)
    reader = open_frames(source) if kind == "hdf5" else open_frames(source, sort_by_id=sort_by_id)
    try:
        if fmt == "hdf5":
            return write_hdf5(to, reader, compression=compression, source=_describe(reader, source))
        return write_csv(to, reader)
    finally:
        reader.close()
