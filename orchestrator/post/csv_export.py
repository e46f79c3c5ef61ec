"""CSV export: one row per atom per frame, with a leading ``timestep`` column.

::

    timestep,id,type,x,y,z
    100,1,1,0.035402800000000001,0.0345648,0.102822
    ...

Floats use ``%.17g`` (exact round trip with any correctly rounding reader,
e.g. ``pandas.read_csv``), integers ``%d``.  The box is not exported (use HDF5
for that).  Frames are streamed: one frame in memory at a time.  Every frame
with atoms must have the same columns (frames without atoms add no rows).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from .dump_writer import format_rows
from .frame import Frame

__all__ = ["write_csv"]


def write_csv(path: str | os.PathLike, frames: Iterable[Frame], *, float_format: str = "%.17g") -> Path:
    """Export frames to a CSV file; returns the path.

    Parameters
    ----------
    path : str or PathLike
        Output file (replaced).
    frames : iterable of Frame
        E.g. a :class:`~orchestrator.post.dump_text.DumpReader`.
    float_format : str
        printf-style format for float columns.

    Raises
    ------
    ValueError
        If a frame's columns differ from the first frame's.
    """
    path = Path(path)
    names: list[str] | None = None
    first: list[str] | None = None
    with open(path, "w", newline="") as f:
        for frame in frames:
            if first is None:
                first = frame.names
            if not frame.n_atoms:
                continue  # no rows; its column list may differ (empty VTK frames)
            if names is None:
                names = frame.names
                if "timestep" in names:
                    raise ValueError("a column is already called 'timestep'")
                f.write(",".join(["timestep", *names]) + "\n")
            elif frame.names != names:
                raise ValueError(f"frame at timestep {frame.timestep} has columns {frame.names}, "
                                 f"expected {names} (all frames must match)")
            for text in format_rows([frame.columns[n] for n in names], float_format, sep=",",
                                    prefix=f"{int(frame.timestep)},"):
                f.write(text)
        if names is None:
            f.write(",".join(["timestep", *(first or [])]) + "\n")
    return path
