"""Outcome classes of a collision of two dust aggregates, and their convergence in time.

The remnants are the connected components (fragments) of the contact graph.  With ``N_a``,
``N_b`` the grains of the two original aggregates and ``N_big = max(N_a, N_b)``, every case
reports the largest and second remnants over ``N_big`` and the number of fragments, and one
class, tested in this order (thresholds are the module constants below):

``missed``
    the aggregates never touched: neither changed its momentum (relative change at most
    :data:`TOUCH_MOMENTUM`; internal forces cancel exactly, any contact between the two
    transfers momentum).
``hit_and_stick``
    merged (the largest remnant holds all but at most :data:`MERGED_LOSS` of *each* original
    aggregate's grains) and neither aggregate restructured: the radius of gyration of each
    aggregate's grains changed by at most :data:`RESTRUCTURE_TOL` (relative).
``sticking_with_restructuring``
    merged, with an aggregate's radius of gyration changed by more than
    :data:`RESTRUCTURE_TOL` (compression or stretching).
``bouncing``
    the two largest remnants are nearly the two originals: each holds at least
    :data:`BOUNCE_WHOLE` of one aggregate's grains (a different one each), and at least
    :data:`BOUNCE_WHOLE` of its own grains come from that aggregate.
``fragmentation_with_growth``
    otherwise, when the largest remnant is larger than the larger original aggregate
    (largest / N_big > 1): erosion or fragmentation with net growth, the criterion of the
    critical growth speed u_crit (Wada et al. 2013, A&A 559, A62).
``fragmentation_without_growth``
    otherwise (largest / N_big <= 1).

Convergence in time: the largest remnant is sampled during the run; the sample at two thirds
of the run and the final one are reported, and a case whose largest remnant (over ``N_big``)
changed between them by more than :data:`CONVERGENCE_TOL`, or whose class changed, gets a
warning.  Grains that leave their aggregate before the two first touch (relaxing initial
bonds, not the collision) are counted and warned about.  The class names follow the review's
sequence (sticking without deformation, compression, bouncing, fragmentation) and Güttler et
al. (2010, A&A 513, A56); the thresholds and their reasons are in docs/physics.md, section 4.
"""
from __future__ import annotations

import enum
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

#: Merged: the largest remnant may miss at most this fraction of each aggregate's grains.
MERGED_LOSS = 0.01
#: Hit-and-stick: largest relative change of an aggregate's radius of gyration.
RESTRUCTURE_TOL = 0.02
#: Bouncing: a remnant is "nearly" an original when it holds this fraction of the aggregate's
#: grains and this fraction of its own grains come from that aggregate.
BOUNCE_WHOLE = 0.9
#: Never touched: largest relative change of an aggregate's momentum.
TOUCH_MOMENTUM = 1e-6
#: Converged: largest allowed change of largest remnant / N_big between 2/3 and the end.
CONVERGENCE_TOL = 0.02
#: Where, as a fraction of the run, the earlier convergence sample is taken.
CHECK_AT = 2.0 / 3.0


class Outcome(str, enum.Enum):
    """The outcome classes (module docstring); the value is what ``result.json`` holds."""

    MISSED = "missed"
    HIT_AND_STICK = "hit_and_stick"
    STICKING_RESTRUCTURED = "sticking_with_restructuring"
    BOUNCING = "bouncing"
    FRAGMENTATION_GROWTH = "fragmentation_with_growth"
    FRAGMENTATION = "fragmentation_without_growth"



@dataclass(frozen=True)
class Remnants:
    """The two largest fragments and the fragment count.

    Attributes
    ----------
    largest, second : float
        Grains of the largest / second fragment over the larger original aggregate's grains
        (dimensionless; ``second`` is 0 when there is one fragment).
    fragments : int
        Number of fragments (single grains included).
    largest_grains, second_grains : int
        Grains in the two largest fragments.
    """

    largest: float
    second: float
    fragments: int
    largest_grains: int
    second_grains: int


@dataclass(frozen=True)
class Classification:
    """A collision's class with the quantities it was decided on.

    Attributes
    ----------
    outcome : Outcome
        The class.
    remnants : Remnants
        Largest and second remnants over the larger original aggregate, fragment count.
    restructuring : float or None
        Largest relative change of an original aggregate's radius of gyration (its grains in
        the largest remnant against the same grains at the start); None unless merged.
    touched : bool
        Whether the aggregates exchanged momentum (ever touched).
    """

    outcome: Outcome
    remnants: Remnants
    restructuring: float | None
    touched: bool

    def to_json(self) -> dict[str, Any]:
        """JSON-able form (floats round-trip exactly): for a run's checkpoint."""
        return {"outcome": self.outcome.value, "remnants": asdict(self.remnants),
                "restructuring": self.restructuring, "touched": self.touched}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> "Classification":
        """The inverse of :meth:`to_json`."""
        return cls(Outcome(data["outcome"]), Remnants(**data["remnants"]),
                   data["restructuring"], bool(data["touched"]))


@njit(cache=True, nogil=True)
def _component_labels(n: int, idx: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Union-find over the pairs ``idx`` (P, 2); every root is its component's smallest
    grain, so numbering the roots in grain order labels the components in the order of
    their first grain (scipy's ``connected_components`` order)."""
    parent = np.arange(n).astype(np.int32)
    for q in range(idx.shape[0]):
        a, b = idx[q, 0], idx[q, 1]
        while parent[a] != a:                 # find with path halving
            parent[a] = parent[parent[a]]
            a = parent[a]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a < b:
            parent[b] = a
        elif b < a:
            parent[a] = b
    label = np.empty(n, np.int32)
    count = 0
    for i in range(n):
        root = i
        while parent[root] != root:
            root = parent[root]
        if root == i:
            label[i] = count
            count += 1
        else:
            label[i] = label[root]
    return label


def fragments(n: int, contact_index: np.ndarray) -> np.ndarray:
    """Fragment label (int32) of each of ``n`` grains from the contact pairs (P, 2), 0-based
    indices: the connected components of the contact graph, numbered in the order of their
    first grain (what ``scipy.sparse.csgraph.connected_components`` gives), found by
    union-find in O(N) memory (the sparse-graph route builds ~50 bytes per contact)."""
    idx = np.asarray(contact_index).reshape(-1, 2)
    if len(idx) == 0:
        return np.arange(n, dtype=np.int32)
    if idx.min() < 0 or idx.max() >= n:
        raise ValueError(f"contact indices outside 0..{n - 1}")
    return _component_labels(int(n), idx)


def _order(frag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sizes = np.bincount(frag)
    return sizes, np.argsort(-sizes, kind="stable")


def remnants(frag: np.ndarray, labels: np.ndarray) -> Remnants:
    """Largest and second fragments over the larger original aggregate, and the count.

    Parameters
    ----------
    frag : ndarray of int, shape (N,)
        Fragment label of each grain (:func:`fragments`).
    labels : ndarray of int, shape (N,)
        Original aggregate of each grain (0 or 1).
    """
    sizes, order = _order(frag)
    n_big = int(max((labels == 0).sum(), (labels == 1).sum()))
    first = int(sizes[order[0]])
    second = int(sizes[order[1]]) if len(order) > 1 else 0
    return Remnants(first / n_big, second / n_big, int(len(sizes)), first, second)


def velocity_sums(labels: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The summed velocity of aggregate 0 (row 0) and of aggregate 1 (row 1), shape (2, 3),
    m/s: all that the outcome and the compression analysis need of a start state's
    velocities (its means are these over the grain counts, bit for bit as ``mean``)."""
    a = np.asarray(labels) == 0
    v = np.asarray(v)
    return np.stack([v[a].sum(axis=0), v[~a].sum(axis=0)])


def touched(labels: np.ndarray, v0: np.ndarray, v: np.ndarray) -> bool:
    """Whether aggregate 0 exchanged momentum with aggregate 1 (equal-mass grains), i.e.
    whether its summed velocity changed by more than :data:`TOUCH_MOMENTUM` of its start
    value (or of the relative one, when it starts at rest)."""
    return _touched(velocity_sums(labels, v0), velocity_sums(labels, v))


def _touched(sums0: np.ndarray, sums: np.ndarray) -> bool:
    p0, p = sums0[0], sums[0]
    scale = max(float(np.linalg.norm(p0)), float(np.linalg.norm(sums0[1])), 1e-300)
    return bool(np.linalg.norm(p - p0) > TOUCH_MOMENTUM * scale)


def _rg(x: np.ndarray) -> float:
    return float(np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean())) if len(x) > 1 else 0.0


def restructuring(labels: np.ndarray, keep: np.ndarray, x0: np.ndarray, x: np.ndarray) -> float:
    """Largest relative change of an aggregate's radius of gyration, over its grains in
    ``keep`` (boolean mask), final positions ``x`` against start ``x0`` (m); 0 for
    aggregates of one grain (nothing to restructure)."""
    worst = 0.0
    for lab in (0, 1):
        sel = keep & (labels == lab)
        before = _rg(x0[sel])
        if before > 0:
            worst = max(worst, abs(_rg(x[sel]) / before - 1.0))
    return worst


def _merged(labels: np.ndarray, big: np.ndarray) -> bool:
    return all((big & (labels == lab)).sum() >= (1.0 - MERGED_LOSS) * (labels == lab).sum()
               for lab in (0, 1))


def _nearly(labels: np.ndarray, sel: np.ndarray, lab: int) -> bool:
    own = int((sel & (labels == lab)).sum())
    return own >= BOUNCE_WHOLE * (labels == lab).sum() and own >= BOUNCE_WHOLE * sel.sum()


def _bounced(labels: np.ndarray, frag: np.ndarray, order: np.ndarray) -> bool:
    if len(order) < 2:
        return False
    one, two = frag == order[0], frag == order[1]
    return any(_nearly(labels, one, a) and _nearly(labels, two, 1 - a) for a in (0, 1))


def classify(labels: np.ndarray, frag: np.ndarray, x0: np.ndarray, x: np.ndarray,
             v0: np.ndarray, v: np.ndarray) -> Classification:
    """The class of a collision (module docstring) from its start and end states.

    Parameters
    ----------
    labels : ndarray of int, shape (N,)
        Original aggregate of each grain (0 or 1).
    frag : ndarray of int, shape (N,)
        Fragment label of each grain at the end (:func:`fragments`).
    x0, x : ndarray, shape (N, 3)
        Positions at the start and at the end, m.
    v0, v : ndarray, shape (N, 3)
        Velocities at the start and at the end, m/s (identical grains).
    """
    labels = _checked_labels(labels, frag)
    return _classify(labels, frag, x0, x, velocity_sums(labels, v0), v)


def _checked_labels(labels: np.ndarray, frag: np.ndarray) -> np.ndarray:
    labels = np.asarray(labels)
    if set(np.unique(labels).tolist()) - {0, 1} or len(labels) != len(frag):
        raise ValueError(f"labels = {np.unique(labels).tolist()} for {len(labels)} grains and "
                         f"{len(frag)} fragment labels: need 0/1 labels, one per grain")
    return labels


def _classify(labels: np.ndarray, frag: np.ndarray, x0: np.ndarray, x: np.ndarray,
              sums0: np.ndarray, v: np.ndarray) -> Classification:
    """:func:`classify` with checked labels and the start velocities as
    :func:`velocity_sums`."""
    rem = remnants(frag, labels)
    contact = _touched(sums0, velocity_sums(labels, v))
    sizes, order = _order(frag)
    big = frag == order[0]
    if not contact:
        return Classification(Outcome.MISSED, rem, None, False)
    if _merged(labels, big):
        change = restructuring(labels, big, x0, x)
        cls = Outcome.HIT_AND_STICK if change <= RESTRUCTURE_TOL else Outcome.STICKING_RESTRUCTURED
        return Classification(cls, rem, change, True)
    if _bounced(labels, frag, order):
        return Classification(Outcome.BOUNCING, rem, None, True)
    cls = Outcome.FRAGMENTATION_GROWTH if rem.largest > 1.0 else Outcome.FRAGMENTATION
    return Classification(cls, rem, None, True)


def contact_indices(state: dict[str, Any]) -> np.ndarray:
    """Contact pairs (P, 2) as 0-based indices from a kernel state (ids 1..N in order)."""
    return (np.asarray(state["contacts"], dtype=np.int64) - 1).reshape(-1, 2)


class SpilledArray:
    """An array kept in a ``.npy`` file instead of memory; ``np.asarray`` reads it back (bit
    for bit). A large run's reference positions (the start state, the two-thirds check) are
    needed only at the check and at the end: spilled, they cost no memory in between (24 B
    per grain each)."""

    def __init__(self, path: str | Path, array: np.ndarray):
        self.path = Path(path)
        np.save(self.path, np.asarray(array))
        self.shape, self.dtype = array.shape, array.dtype

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = np.load(self.path)
        return out if dtype is None else out.astype(dtype)


class RemnantHistory:
    """Samples the largest remnant during a run; keeps the start state (``start``: positions
    and :func:`velocity_sums`) and, from the first
    sample at :data:`CHECK_AT` of the run, that sample's positions and class for the
    convergence check (``check``: ``positions``, ``step``, ``classification``; classified when
    taken, so that its velocities and fragment labels, 28 B per grain, need not be kept).

    Parameters
    ----------
    labels : ndarray of int, shape (N,)
        Original aggregate of each grain.
    total_steps : int
        Steps of the whole run.
    dt : float
        Time step, s.
    spill_dir : path, optional
        Where the start and check positions are kept as ``.npy`` files
        (:class:`SpilledArray`) instead of in memory; None: in memory.
    """

    #: The files of the spilled positions, in ``spill_dir``.
    SPILL_FILES = {"start": "remnant_start_positions.npy", "check": "remnant_check_positions.npy"}

    def __init__(self, labels: np.ndarray, total_steps: int, dt: float,
                 spill_dir: str | Path | None = None):
        self.labels = np.asarray(labels)
        self.total_steps = int(total_steps)
        self.dt = float(dt)
        self.spill_dir = None if spill_dir is None else Path(spill_dir)
        self.rows: list[dict[str, float]] = []
        self.start: dict[str, np.ndarray] | None = None
        self.check: dict[str, Any] | None = None
        #: Step of the first sample with a contact between the two aggregates (None: none yet).
        self.first_contact_step: int | None = None
        #: Most grains found outside their own aggregate's largest fragment before that sample.
        self.detached_before_contact = 0

    def wants_positions(self, step: int) -> bool:
        """Whether the sample at ``step`` keeps positions and velocities (the start state, the
        check state); the other samples need the contacts and the step only."""
        return self.start is None or (self.check is None and step >= CHECK_AT * self.total_steps)

    def sample(self, state: dict[str, Any]) -> None:
        """Record one state (``contact_index``, (P, 2) 0-based grain indices, or ``contacts``
        as ids 1..N; ``step``; ``positions`` and ``velocities`` where :meth:`wants_positions`
        says so)."""
        step = int(state["step"])
        idx = state["contact_index"] if "contact_index" in state else contact_indices(state)
        frag = fragments(len(self.labels), idx)
        rem = remnants(frag, self.labels)
        self.rows.append({"step": step, "time_s": step * self.dt, "largest": rem.largest,
                          "second": rem.second, "fragments": rem.fragments})
        if self.start is None:
            self.start = {"positions": self.keep("start", state["positions"]),
                          "velocity_sums": velocity_sums(self.labels, state["velocities"])}
        if self.first_contact_step is None:
            if (self.labels[idx[:, 0]] != self.labels[idx[:, 1]]).any():
                self.first_contact_step = step
            else:
                self.detached_before_contact = max(self.detached_before_contact,
                                                   _detached(frag, self.labels))
        if self.check is None and step >= CHECK_AT * self.total_steps:
            cls = classify_state(self.labels, self.start, state["positions"],
                                 state["velocities"], frag)
            self.check = {"positions": self.keep("check", state["positions"]), "step": step,
                          "classification": cls}

    def keep(self, which: str, positions: Any) -> Any:
        """``positions`` as this history keeps them: spilled to ``spill_dir`` or as given."""
        if self.spill_dir is None:
            return positions
        return SpilledArray(self.spill_dir / self.SPILL_FILES[which], positions)

    def drop_spilled(self) -> None:
        """Delete the spilled files (after the final analysis: they are not outputs)."""
        if self.spill_dir is not None:
            for name in self.SPILL_FILES.values():
                (self.spill_dir / name).unlink(missing_ok=True)


def _detached(frag: np.ndarray, labels: np.ndarray) -> int:
    """Grains outside their own aggregate's largest fragment (aggregates apart)."""
    out = 0
    for lab in (0, 1):
        own = frag[labels == lab]
        out += len(own) - int(np.bincount(own).max()) if len(own) else 0
    return out


def detachment_warning(history: RemnantHistory) -> list[str]:
    """A warning when grains left an aggregate before the two touched (the set-up, not the
    collision, broke them off), empty otherwise."""
    n = history.detached_before_contact
    if n == 0:
        return []
    return [f"dust outcome: {n} grains ({n / len(history.labels):.1%} of all) left their "
            f"aggregate before the aggregates touched (the initial bonds relaxing, not the "
            f"collision); the remnants include that loss"]


def classify_state(labels: np.ndarray, start: dict[str, np.ndarray], x: np.ndarray,
                   v: np.ndarray, frag: np.ndarray) -> Classification:
    """:func:`classify` with the start state as a dict (``positions``, ``velocity_sums``: the
    :func:`velocity_sums` of the start velocities)."""
    labels = _checked_labels(labels, frag)
    return _classify(labels, frag, np.asarray(start["positions"]), x, start["velocity_sums"], v)


def convergence(final: Classification, check: Classification | None, check_step: int | None,
                total_steps: int) -> tuple[dict[str, Any], list[str]]:
    """The convergence report (remnant at :data:`CHECK_AT` of the run and at the end) and
    its warnings (none when converged within :data:`CONVERGENCE_TOL`)."""
    if check is None:
        return {"checked": False}, [
            "dust outcome: no state sampled at two thirds of the run; convergence in time "
            "not checked"]
    change = final.remnants.largest - check.remnants.largest
    out = {"checked": True, "check_fraction_of_run": check_step / total_steps,
           "largest_remnant_at_check": check.remnants.largest,
           "largest_remnant_at_end": final.remnants.largest,
           "outcome_at_check": check.outcome.value, "change": change,
           "tolerance": CONVERGENCE_TOL,
           "converged": abs(change) <= CONVERGENCE_TOL and check.outcome == final.outcome}
    warnings = []
    when = f"{out['check_fraction_of_run']:.2f} of the run"
    if abs(change) > CONVERGENCE_TOL:
        warnings.append(f"dust outcome not converged in time: largest remnant / larger "
                        f"aggregate {check.remnants.largest:.4g} at {when}, "
                        f"{final.remnants.largest:.4g} at the end (change {change:+.3g}, "
                        f"tolerance {CONVERGENCE_TOL}); run longer "
                        f"(aggregates.duration_crossings)")
    if check.outcome != final.outcome:
        warnings.append(f"dust outcome changed late in the run: {check.outcome.value} at "
                        f"{when}, {final.outcome.value} at the end; run longer "
                        f"(aggregates.duration_crossings)")
    return out, warnings


def history_to_checkpoint(history: RemnantHistory) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """A :class:`RemnantHistory` as arrays and JSON-able data (for a run's checkpoint)."""
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {"rows": history.rows, "first_contact_step": history.first_contact_step,
                            "detached_before_contact": history.detached_before_contact,
                            "check_step": None}
    if history.start is not None:
        # a spilled array is read back only while np.savez writes it, one at a time
        arrays["start_positions"] = history.start["positions"]
        arrays["start_velocity_sums"] = history.start["velocity_sums"]
    if history.check is not None:
        arrays["check_positions"] = history.check["positions"]
        meta["check_step"] = int(history.check["step"])
        meta["check_classification"] = history.check["classification"].to_json()
    return arrays, meta


def history_from_checkpoint(history: RemnantHistory, arrays: dict[str, np.ndarray],
                            meta: dict[str, Any]) -> None:
    """Put the samples of :func:`history_to_checkpoint` back into ``history``."""
    history.rows = list(meta["rows"])
    history.first_contact_step = meta["first_contact_step"]
    history.detached_before_contact = int(meta["detached_before_contact"])
    if "start_positions" in arrays:
        sums = (arrays["start_velocity_sums"] if "start_velocity_sums" in arrays
                else velocity_sums(history.labels, arrays["start_velocities"]))  # older layout
        history.start = {"positions": history.keep("start", arrays["start_positions"]),
                         "velocity_sums": sums}
    if meta["check_step"] is not None:
        x = arrays["check_positions"]
        if "check_classification" in meta:
            cls = Classification.from_json(meta["check_classification"])
        else:   # a checkpoint written before the check was classified when taken
            cls = classify_state(history.labels, history.start, x, arrays["check_velocities"],
                                 arrays["check_frag"])
        history.check = {"positions": history.keep("check", x), "step": int(meta["check_step"]),
                         "classification": cls}
