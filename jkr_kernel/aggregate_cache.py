"""On-disk cache of generated dust aggregates, so that campaigns do not regenerate them.

A BPCA or BCCA aggregate is fully determined by (structure, N, monomer radius, seed, generator
version), a BAM aggregate (:mod:`jkr_kernel.migration`) also by its options (migrations,
launch disk), which its key names; so it is stored once as ``<root>/cache/aggregates/<key>.npz`` and read back on the
next request. ``root`` is the run root (the folder that holds the runs); when it is not given,
the environment variable ``JKR_AGGREGATE_CACHE_ROOT`` names it, and without either the
aggregate is generated and nothing is written. Files are written to a temporary name in the
same folder and renamed into place, so a reader never sees a partial file and two processes
writing the same key leave one complete file. A file whose stored key does not match (or that
cannot be read) is regenerated and replaced.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from . import aggregates, migration

ROOT_ENV = "JKR_AGGREGATE_CACHE_ROOT"
SUBDIR = Path("cache") / "aggregates"


def _seed_parts(seed: int | Sequence[int]) -> tuple[int, ...]:
    if isinstance(seed, (int, np.integer)):
        parts: tuple = (seed,)
    elif isinstance(seed, (tuple, list)):
        parts = tuple(seed)
    else:
        parts = ()
    if not parts or any(isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 0
                        for p in parts):
        raise ValueError(f"seed = {seed!r}: a cache key needs an int >= 0 or a non-empty "
                         "sequence of them (a Generator's state cannot name a file)")
    return tuple(int(p) for p in parts)


def _versions() -> dict[str, int]:
    """Generator version of every structure (read when asked, so that a bumped version is
    seen at once; BAM: :data:`jkr_kernel.migration.BAM_VERSION`)."""
    return {**aggregates.GENERATOR_VERSION, "BAM": migration.BAM_VERSION}


def _structure(structure: str) -> str:
    s = str(structure).upper()
    if s not in _versions():
        raise ValueError(f"structure = {structure!r}: one of {sorted(_versions())}")
    return s


def _options(structure: str, options: dict[str, float] | None) -> dict[str, float]:
    """The generator options of a structure: BAM's (migrations, launch_disk, shots), checked; none
    for BPCA and BCCA."""
    if structure != "BAM":
        if options:
            raise ValueError(f"options = {options!r}: {structure} takes none")
        return {}
    o = {"migrations": 1.0, "launch_disk": 1.0, "shots": 1, **(options or {})}
    if set(o) != {"migrations", "launch_disk", "shots"}:
        raise ValueError(f"options = {options!r}: BAM takes migrations, launch_disk, shots")
    m, f = migration._check_options(o["migrations"], o["launch_disk"])
    shots = migration._check_shots(o["shots"])
    # shots = 1 is left out of the key (the aggregates of before the option)
    return {"migrations": m, "launch_disk": f, **({"shots": shots} if shots != 1 else {})}


def cache_key(structure: str, n: int, radius: float, seed: int | Sequence[int],
              version: int | None = None, options: dict[str, float] | None = None) -> str:
    """File stem naming (structure, N, radius [m], seed, generator version) and, for BAM,
    its options."""
    s = _structure(structure)
    v = _versions()[s] if version is None else int(version)
    r = aggregates._check_radius(radius)
    seeds = "-".join(str(p) for p in _seed_parts(seed))
    opts = "".join(f"_{k}{val!r}" for k, val in sorted(_options(s, options).items()))
    return f"{s.lower()}_n{aggregates._check_count(n)}_r{r!r}_seed{seeds}{opts}_v{v}"


def cache_path(root: str | Path, structure: str, n: int, radius: float,
               seed: int | Sequence[int], version: int | None = None,
               options: dict[str, float] | None = None) -> Path:
    """Where the aggregate of this key lives under the run root ``root``."""
    key = cache_key(structure, n, radius, seed, version, options)
    return Path(root) / SUBDIR / f"{key}.npz"


def _generate(structure: str, n: int, radius: float, seed: tuple[int, ...],
              options: dict[str, float]) -> np.ndarray:
    rng = np.random.default_rng(seed[0] if len(seed) == 1 else list(seed))
    if structure == "BAM":
        return np.asarray(migration.bam(n, radius, rng, **options))
    build = aggregates.bpca if structure == "BPCA" else aggregates.bcca
    return np.asarray(build(n, radius, rng))


def _read(path: Path, key: str, n: int) -> np.ndarray | None:
    try:
        with np.load(path, allow_pickle=False) as f:
            if str(f["key"]) != key:
                return None
            x = np.array(f["positions"], dtype=float)
    except (OSError, KeyError, ValueError):
        return None
    return x if x.shape == (n, 3) and np.isfinite(x).all() else None


def _write_atomic(path: Path, key: str, x: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, positions=x, key=np.array(key))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cached_aggregate(structure: str, n: int, radius: float, seed: int | Sequence[int],
                     root: str | Path | None = None,
                     options: dict[str, float] | None = None) -> np.ndarray:
    """A BPCA/BCCA/BAM aggregate of ``n`` grains of radius ``radius`` [m] from ``seed`` (an int
    or a sequence of ints, as :func:`numpy.random.default_rng` takes them; BAM with its
    ``options``, :func:`jkr_kernel.migration.bam`), read from the cache under the run root
    ``root`` (default: ``$JKR_AGGREGATE_CACHE_ROOT``; no cache if neither is set) or generated
    and stored there. Returns (n, 3) grain centres [m], centre of mass at 0."""
    s = _structure(structure)
    seeds = _seed_parts(seed)
    opts = _options(s, options)
    key = cache_key(s, n, radius, seeds, options=opts)
    if root is None:
        root = os.environ.get(ROOT_ENV) or None
    if root is None:
        return _generate(s, int(n), float(radius), seeds, opts)
    path = cache_path(root, s, n, radius, seeds, options=opts)
    x = _read(path, key, int(n)) if path.exists() else None
    if x is None:
        x = _generate(s, int(n), float(radius), seeds, opts)
        _write_atomic(path, key, x)
    return x
