"""Checkpoints of a :class:`~jkr_kernel.simulation.Simulation`: every array it holds, written
atomically to one ``.npz`` file, and read back so that continuing is bit-identical.

What is saved is not a chosen list of fields but **every** ``numpy.ndarray`` attribute of the
simulation (positions, velocities, spins, forces, torques, the Verlet reference positions, the
neighbour list, the contact table with its pointer / spring / twist columns and slot lists,
counters, dissipation totals, parameters, wall state, ids, ...), whatever their order: a kernel
that permutes grains or contacts (spatial reordering at list rebuilds) still resumes exactly,
since the permuted arrays and the ids are what is stored. The Python-side scalars (step, the
energy-check history and the last check) go in as JSON (floats are written with ``repr``, which
reads back exactly).

File layout (``numpy.savez``, no pickles): ``sim/<attribute>`` arrays, ``extra/<name>`` arrays
of the caller (e.g. the orchestrator's recorder), ``meta`` (a JSON string: format version,
kernel module, contact-table layout, step, history, the caller's ``extra_meta``).
"""
from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Bump when the meaning of a checkpoint file changes.
FORMAT_VERSION = 1
SIM_PREFIX = "sim/"
EXTRA_PREFIX = "extra/"


class CheckpointError(ValueError):
    """A checkpoint that cannot be restored into this simulation (another scene, another
    contact-table layout, a damaged file)."""


@dataclass
class Checkpoint:
    """The contents of a checkpoint file.

    Attributes
    ----------
    arrays : dict of str to ndarray
        The simulation's arrays by attribute name.
    extra : dict of str to ndarray
        The caller's arrays.
    meta : dict
        Format version, kernel module name, layout, step, history, last check, ``extra_meta``.
    """

    arrays: dict[str, np.ndarray]
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    #: (shape, dtype) of every simulation array in the file, read from the headers only.
    headers: dict[str, tuple[tuple[int, ...], np.dtype]] = field(default_factory=dict)
    #: The file it was read from (arrays not loaded yet are read from it one at a time).
    path: Path | None = None

    @property
    def step(self) -> int:
        """The step the checkpoint was taken at."""
        return int(self.meta["step"])

    @property
    def extra_meta(self) -> dict[str, Any]:
        """The caller's JSON metadata."""
        return self.meta.get("extra_meta", {})


def write_npz(path: str | os.PathLike[str], arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` (``.npz``) atomically: a temporary file in the same folder,
    flushed to disk, then renamed over ``path``; a reader (or a process killed mid-write) sees
    the old file or the new one, never half of one."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], meta: dict[str, Any],
         extra: dict[str, np.ndarray] | None = None) -> None:
    """Write a checkpoint (see the module docstring for the layout)."""
    data: dict[str, np.ndarray] = {SIM_PREFIX + k: v for k, v in arrays.items()}
    for k, v in (extra or {}).items():
        # array-likes stay as they are: np.savez converts each only while writing it, so an
        # array read back from a file (orchestrator's SpilledArray) is in memory one at a time
        data[EXTRA_PREFIX + k] = v if hasattr(v, "__array__") else np.asarray(v)
    data["meta"] = np.array(json.dumps({"format": FORMAT_VERSION, **meta}))
    write_npz(path, data)


def _headers(path: str | os.PathLike[str]) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """(shape, dtype) of the simulation arrays of an ``.npz``, from the ``.npy`` headers."""
    out = {}
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            name = info.filename.removesuffix(".npy")
            if not name.startswith(SIM_PREFIX):
                continue
            with zf.open(info) as fh:
                major, _ = np.lib.format.read_magic(fh)
                read = (np.lib.format.read_array_header_1_0 if major == 1
                        else np.lib.format.read_array_header_2_0)
                shape, _, dtype = read(fh)
            out[name[len(SIM_PREFIX):]] = (tuple(shape), np.dtype(dtype))
    return out


def load(path: str | os.PathLike[str], with_arrays: bool = True) -> Checkpoint:
    """Read a checkpoint; a damaged or foreign file raises :class:`CheckpointError`.

    ``with_arrays=False`` reads the metadata, the caller's ``extra`` arrays and the headers of
    the simulation arrays only; :meth:`Simulation.restore_checkpoint` then reads the arrays one
    at a time (a resumed run never holds two copies of the kernel state)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = ({k[len(SIM_PREFIX):]: z[k] for k in z.files if k.startswith(SIM_PREFIX)}
                      if with_arrays else {})
            extra = {k[len(EXTRA_PREFIX):]: z[k] for k in z.files if k.startswith(EXTRA_PREFIX)}
        headers = _headers(path)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{path}: not a readable checkpoint ({err})") from err
    if meta.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('format')!r}, this code "
                              f"reads format {FORMAT_VERSION}")
    return Checkpoint(arrays, extra, meta, headers, Path(path))


#: Bytes read at a time by :func:`_read_sparse` (a multiple of the 4 KiB page).
READ_CHUNK = 1 << 20


def _read_sparse(fh: Any) -> np.ndarray:
    """The array of an open ``.npy`` stream, read into fresh zeroed memory chunk by chunk;
    chunks that are all zero bytes are not copied, so their pages are never touched and stay
    out of the resident set (a contact table's spare capacity: ~40 % of its rows). The result
    equals ``np.lib.format.read_array`` bit for bit."""
    version = np.lib.format.read_magic(fh)
    read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
            else np.lib.format.read_array_header_2_0)
    shape, fortran, dtype = read(fh)
    if fortran or dtype.hasobject:
        raise ValueError(f"array of dtype {dtype} (fortran order {fortran}): not a "
                         "checkpoint array")
    out = np.zeros(shape, dtype)
    flat = out.reshape(-1).view(np.uint8)
    scratch = np.empty(min(READ_CHUNK, flat.size), np.uint8)
    pos = 0
    while pos < flat.size:
        k = min(READ_CHUNK, flat.size - pos)
        view, got = memoryview(scratch[:k]), 0
        while got < k:
            more = fh.readinto(view[got:])
            if not more:
                raise EOFError(f"array data ends after {pos + got} of {flat.size} bytes")
            got += more
        if scratch[:k].any():
            flat[pos:pos + k] = scratch[:k]
        pos += k
    return out


def read_arrays(ck: Checkpoint, names: list[str] | tuple[str, ...]):
    """Yield ``(name, array)`` of the simulation arrays ``names``, one at a time (from memory
    when the checkpoint was loaded with its arrays, else from its file, the all-zero stretches
    of an array left untouched: see :func:`_read_sparse`)."""
    if ck.arrays:
        for name in names:
            yield name, ck.arrays[name]
        return
    try:
        with zipfile.ZipFile(ck.path) as zf:
            for name in names:
                with zf.open(SIM_PREFIX + name + ".npy") as fh:
                    arr = _read_sparse(fh)
                yield name, arr
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{ck.path}: not a readable checkpoint ({err})") from err


def check_compatible(current: dict[str, np.ndarray],
                     headers: dict[str, tuple[tuple[int, ...], np.dtype]],
                     grows_along: dict[str, int] | None = None) -> None:
    """Refuse a checkpoint whose arrays do not fit the simulation: another set of arrays,
    another dtype, number of dimensions or fixed dimensions.

    Tables grow during a run, so one axis of each array may differ in length: axis 0 by
    default (the contact tables gain rows), or the axis ``grows_along[name]`` names (per-grain
    tables such as the slot and neighbour lists gain columns while their rows stay the
    grains). Every other axis must match.
    """
    if set(current) != set(headers):
        raise CheckpointError(f"the checkpoint holds the arrays {sorted(headers)}, this "
                              f"simulation {sorted(current)} (written by another kernel version)")
    grows_along = grows_along or {}
    for name, now in current.items():
        shape, dtype = headers[name]
        axis = grows_along.get(name, 0)
        if (dtype != now.dtype or len(shape) != now.ndim
                or _without(shape, axis) != _without(now.shape, axis)):
            raise CheckpointError(f"array {name}: checkpoint {dtype}{shape}, this "
                                  f"simulation {now.dtype}{now.shape} (another contact-table "
                                  "layout or scene)")


def _without(shape: tuple[int, ...], axis: int) -> tuple[int, ...]:
    """``shape`` with its ``axis`` left out (the axis a table may have grown along)."""
    return tuple(shape[:axis]) + tuple(shape[axis + 1:])
