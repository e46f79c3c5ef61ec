"""The scene-kind interface and its registry (the kinds themselves: :mod:`orchestrator.kinds`).

A :class:`SceneKind` is everything the orchestrator knows about one ``kind`` of scene: its
pydantic model (in :mod:`orchestrator.scene.model`), the checks that need the whole scene, the
plan facts (atom types, bodies, largest radius, expected speed, grain count, the scenes it
starts from), its LIGGGHTS deck (template and typed context), its JKR-kernel set-up where the
kernel runs it, and the analysis of a finished run.  Validation, planning, rendering, the
engines and the accuracy knobs ask ``kind_of(scene)`` instead of testing classes.

This module is a low layer (it imports the physics' time-step bodies and nothing above the
scene); the kinds in :mod:`orchestrator.kinds` sit on top of everything they use and register
themselves here when the package ``orchestrator`` is imported.  Adding a kind: subclass
:class:`SceneKind` in a new module of :mod:`orchestrator.kinds`, decorate it with
:func:`register`, import the module in ``orchestrator/kinds/__init__.py``; add its model to the
scene union, its template and a preset (docs/architecture.md).
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from ..physics.timestep import Body

if TYPE_CHECKING:
    from ..engines.liggghts.deck import DeckContext
    from ..plan import AtomType, Plan

#: A problem with a scene: ``(field, value, reason)``.
Problem = tuple[str, object, str]


def named_materials(*refs: tuple[str, str | None]) -> list[tuple[str, str]]:
    """The ``(field, material name)`` pairs of :meth:`SceneKind.material_refs` whose material is
    set: an optional material left at None (for example a wall made of the grains' material)
    drops out."""
    return [(f, m) for f, m in refs if m is not None]


def body(t: "AtomType", radius: float) -> Body:
    """The time-step body of an atom type with a radius (m; ``math.inf`` for a wall)."""
    return Body(radius, t.material.density, t.youngs_modulus, t.material.poisson_ratio)


class SceneKind:
    """One kind of scene.  Subclasses set the class attributes and override what applies.

    Attributes
    ----------
    name : str
        The scene's ``kind`` tag.
    model : type
        Its pydantic model class.
    template : str or None
        Its LIGGGHTS deck template (None: LIGGGHTS does not run it).
    kernel : bool
        Whether the JKR kernel runs it.
    kernel_only : bool
        Whether it is routed to the kernel even without the effect ``adhesion``.
    splits_xy : bool
        Whether MPI ranks split x and y only (``processors * * 1``: grains settled at the bottom).
    """

    name: ClassVar[str]
    model: ClassVar[type]
    template: ClassVar[str | None] = None
    kernel: ClassVar[bool] = False
    kernel_only: ClassVar[bool] = False
    splits_xy: ClassVar[bool] = False

    # --- validation -------------------------------------------------------------------------
    def material_refs(self, scene: Any) -> list[tuple[str, str]]:
        """``(field, material name)`` of every material the scene's own sections name."""
        return []

    def dependency_sources(self, scene: Any) -> dict[str, tuple[str, list[str]]]:
        """The scenes this one starts from: name -> (preset name or TOML path, overrides)."""
        return {}

    def checks(self, scene: Any, deps: dict[str, Any]) -> list[Problem]:
        """Whole-scene checks of this kind (``deps``: the validated scenes it starts from)."""
        return []

    def id_extras(self, scene: Any) -> dict[str, Any]:
        """What else decides this kind's results besides the scene's fields (a version of how
        its initial state is built): hashed into the case id, so a changed set-up re-runs the
        cases it changes and no others.  Empty by default."""
        return {}

    def support_problems(self, scene: Any, deps: dict[str, Any]) -> list[Problem]:
        """Why the scene is not expected to give its headline metric (a bed too shallow for its
        porosity window, a crater box too small): warned about before the run, refused under
        ``run --strict`` (:mod:`orchestrator.scene.support`)."""
        return []

    # --- plan facts --------------------------------------------------------------------------
    def materials(self, scene: Any, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        """``(scene that defines it, material name)`` per atom type, in type order (repeats
        are dropped by the planner)."""
        raise NotImplementedError

    def softening_of(self, scene: Any, material: str) -> float:
        """E_sim / E_real of the atom type made of ``material``."""
        return scene.contact.softening

    def max_radius(self, scene: Any, deps: dict[str, Any]) -> float:
        """Largest grain (or projectile) radius, m."""
        raise NotImplementedError

    def expected_speed(self, scene: Any) -> float:
        """Largest expected relative speed when the scene gives none, m/s."""
        raise NotImplementedError

    def bodies(self, scene: Any, types: list["AtomType"], deps: dict[str, Any]) -> list[Body]:
        """The bodies whose contacts set the time step (walls with infinite radius)."""
        raise NotImplementedError

    def grain_count(self, scene: Any, deps: dict[str, Any]) -> int:
        """Grains in the run."""
        raise NotImplementedError

    def notes(self, scene: Any) -> list[str]:
        """Kind-specific notes of the plan."""
        return []

    def seed_scene(self, scene: Any, deps: dict[str, Any]) -> Any:
        """The scene whose seed shapes the result (a bed's, for a projectile into it)."""
        return scene

    # --- LIGGGHTS ----------------------------------------------------------------------------
    def deck_problems(self, plan: "Plan") -> list[Problem]:
        """What makes the plan impossible for LIGGGHTS beyond the effects (the deck guard)."""
        return []

    def deck(self, plan: "Plan", case_id: str, common: dict[str, Any]
             ) -> tuple["DeckContext", dict[str, str]]:
        """The deck context (``common``: :func:`~orchestrator.engines.liggghts.deck.common_fields`)
        and the other input files the deck reads, name -> text."""
        raise NotImplementedError(f"no LIGGGHTS deck for scene kind {self.name!r}")

    def collect(self, plan: "Plan", directory: Path, screen: str, context: "DeckContext"
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        """Metrics, warnings and info of a finished LIGGGHTS run in ``directory``."""
        raise NotImplementedError(f"no LIGGGHTS analysis for scene kind {self.name!r}")

    # --- JKR kernel ---------------------------------------------------------------------------
    def kernel_radius(self, scene: Any) -> float:
        """The (single) grain radius of a kernel run, m."""
        raise NotImplementedError(f"the JKR kernel does not run scene kind {self.name!r}")

    def kernel_problems(self, plan: "Plan") -> list[Problem]:
        """What the kernel cannot run in this plan (beyond the effects)."""
        return []

    def kernel_state(self, plan: "Plan") -> dict[str, Any]:
        """Initial positions (m), velocities (m/s), omegas (rad/s), labels, run length (steps)."""
        raise NotImplementedError(f"the JKR kernel does not run scene kind {self.name!r}")

    def kernel_walls(self, plan: "Plan") -> dict[str, Any]:
        """Wall keyword arguments of :class:`jkr_kernel.Simulation` (none by default)."""
        return {}

    def kernel_options(self, plan: "Plan") -> dict[str, Any]:
        """Other keyword arguments of :class:`jkr_kernel.Simulation` (neighbour skin, m;
        ``v_ref``, m/s; ``energy_check_every``, steps); none by default (the kernel's own)."""
        return {}

    #: Whether the kernel run keeps every sample for a two-body analysis.
    kernel_samples_trajectory: ClassVar[bool] = False
    #: Whether the kernel run follows the largest remnant in time (aggregate collisions).
    kernel_tracks_remnants: ClassVar[bool] = False

    def kernel_metrics(self, plan: "Plan", record: Any, sim: Any) -> dict[str, Any]:
        """Metrics of a finished kernel run from its recorder and simulation."""
        raise NotImplementedError(f"the JKR kernel does not run scene kind {self.name!r}")

    def kernel_setup_extra(self, plan: "Plan") -> dict[str, Any]:
        """Extra entries of the kernel's ``kernel.json``."""
        return {}

    def kernel_warm_up_scene(self, scene: Any) -> dict[str, Any] | None:
        """Scene data of a small copy of ``scene`` that calls every kernel function a run of
        ``scene`` calls (same physics, a few dozen grains, a short time), for compiling them
        in a child process first (:mod:`orchestrator.engines.kernel_warmup`); None: the run
        compiles for itself (the default; the kinds whose runs are large override it)."""
        return None


_REGISTRY: dict[str, SceneKind] = {}


def register(cls: type[SceneKind]) -> type[SceneKind]:
    """Class decorator: register one instance of a kind under its ``name``."""
    if cls.name in _REGISTRY:
        raise ValueError(f"scene kind {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls()
    return cls


def kind_named(name: str) -> SceneKind:
    """The registered kind called ``name`` (KeyError lists the known ones)."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no scene kind {name!r}; known: {', '.join(_REGISTRY)}") from None


def kind_of(scene: Any) -> SceneKind:
    """The kind of a validated scene."""
    return kind_named(scene.kind)


def registered_kinds() -> dict[str, SceneKind]:
    """Every registered kind, name -> kind, in registration order."""
    return dict(_REGISTRY)


def fill_count(grains: Any, container: Any) -> int:
    """Grains to pour: ``grains.count``, or enough to fill ``grains.fill_height`` at the guessed
    packing fraction."""
    if grains.count is not None:
        return grains.count
    lx, ly, _ = container.size
    return max(1, round(grains.fill_height * lx * ly * grains.packing_guess / grains.mean_volume))


__all__ = ["Problem", "SceneKind", "body", "fill_count", "kind_named", "kind_of",
           "register", "registered_kinds"]
