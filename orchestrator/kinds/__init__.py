"""The scene kinds: one registered :class:`~orchestrator.scene.kind.SceneKind` per ``kind``.

The top layer of the package: each kind module uses the scene model, the physics, the deck and
kernel set-up helpers and the analyses, and registers its kind in
:mod:`orchestrator.scene.kind`, which everything else asks.  ``import orchestrator`` imports
this package, so the kinds are registered before any scene is validated.
"""
from ..scene.kind import Problem, SceneKind, kind_named, kind_of, register, registered_kinds
from . import bed, pair, impact, penetration, horn, aggregate, drop, pile  # noqa: F401  (register)

__all__ = ["Problem", "SceneKind", "kind_named", "kind_of", "register", "registered_kinds"]
