"""The materials library: elastic constants with their sources.

Materials are looked up by name in ``materials.toml`` (shipped with the package).  A scene may
define its own materials inline (``[materials.NAME]``), which take precedence over the library.
"""
from __future__ import annotations

import tomllib
from functools import lru_cache
from importlib import resources
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from .safe import SafeText, check_magnitude


class Material(BaseModel):
    """Elastic and surface properties of one grain or wall material.

    Attributes
    ----------
    density : float
        Mass density, kg m^-3.
    youngs_modulus : float
        Young's modulus E, Pa.
    poisson_ratio : float
        Poisson's ratio nu, dimensionless, in (-1, 0.5).
    surface_energy : float
        Surface energy gamma for JKR adhesion, J m^-2 (0 for non-adhesive materials).
    source : str
        Where the constants come from.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _physical_magnitude(cls, v: object) -> object:
        return check_magnitude(v)

    density: float = Field(gt=0, description="mass density, kg/m^3")
    youngs_modulus: float = Field(gt=0, description="Young's modulus E, Pa")
    poisson_ratio: float = Field(gt=-1.0, lt=0.5, description="Poisson's ratio, in (-1, 0.5)")
    surface_energy: float = Field(default=0.0, ge=0, description="JKR surface energy, J/m^2")
    xi_crit: float = Field(default=8e-10, gt=0,
                           description="critical rolling displacement, m (Wada et al. 2007: 8 A)")
    description: SafeText = ""
    source: SafeText = Field(default="user-defined in the scene", min_length=1)

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)), Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@lru_cache(maxsize=1)
def library() -> dict[str, Material]:
    """Return the bundled materials library, keyed by name."""
    text = resources.files("orchestrator.scene").joinpath("materials.toml").read_text()
    raw = tomllib.loads(text)
    return {name: Material(**values) for name, values in raw.items()}


def library_names() -> list[str]:
    """Names of the bundled materials, sorted."""
    return sorted(library())


def resolve_material(scene: Any, name: str) -> Material:
    """Look a material up in the scene's own materials, then in the library."""
    if name in scene.materials:
        return scene.materials[name]
    return library()[name]


def material_known(scene: Any, name: str) -> bool:
    """Whether ``name`` is one of the scene's own materials or in the library."""
    return name in scene.materials or name in library()
