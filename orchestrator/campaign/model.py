"""The campaign's data: the file schema (pydantic) and the loaded steps and campaign.

Everything here is plain data with no checks beyond the schema's; :mod:`.spec` loads and checks
a definition into a :class:`~.spec.Campaign` (a :class:`CampaignDefinition` that can expand
itself), and :mod:`.expand` turns the steps into cases.  Keeping the data below both lets the
expansion use it without importing the loader.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..scene.safe import (PlainData, PlainTable, SafeFieldPath, SafeName, SafeRelPath,
                          SafeText)

from .placeholders import step_references


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Distribution(_Strict):
    """One randomly sampled field: exactly one of ``uniform``, ``loguniform``, ``choice``."""

    uniform: list[float] | None = Field(default=None, min_length=2, max_length=2)
    loguniform: list[float] | None = Field(default=None, min_length=2, max_length=2)
    choice: list[PlainData] | None = Field(default=None, min_length=1)

    @model_validator(mode="after")
    def _exactly_one(self) -> "Distribution":
        given = [k for k in ("uniform", "loguniform", "choice") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of uniform = [lo, hi], loguniform = [lo, hi], "
                             f"choice = [...] (got {given or 'none'})")
        for kind in ("uniform", "loguniform"):
            bounds = getattr(self, kind)
            if bounds is not None and not bounds[0] < bounds[1]:
                raise ValueError(f"{kind} bounds must satisfy lo < hi, got {bounds}")
        if self.loguniform is not None and self.loguniform[0] <= 0:
            raise ValueError(f"loguniform bounds must be positive, got {self.loguniform}")
        return self


class RandomSpec(_Strict):
    """Seeded random samples: ``samples`` draws of every field in ``fields``."""

    samples: int = Field(gt=0, le=100_000, description="draws (a campaign runs every one)")
    seed: int = Field(ge=0)
    fields: dict[SafeFieldPath, Distribution] = Field(min_length=1)


class Variations(_Strict):
    """The fields a single-step campaign and each step share: base scene, engine and variations."""

    scene: SafeRelPath | PlainTable | None = None
    engine: SafeName | None = None
    timeout: float | None = Field(default=None, gt=0, description="wall-clock limit per case, s")
    set: dict[SafeFieldPath, PlainData] = Field(default_factory=dict)
    grid: dict[SafeFieldPath, list[PlainData]] = Field(default_factory=dict)
    zip: list[dict[SafeFieldPath, list[PlainData]]] = Field(default_factory=list)
    random: RandomSpec | None = None

    @field_validator("grid")
    @classmethod
    def _nonempty_grid(cls, v: dict[str, list[Any]]) -> dict[str, list[Any]]:
        empty = [k for k, vals in v.items() if not vals]
        if empty:
            raise ValueError(f"grid lists must not be empty: {empty}")
        return v

    @field_validator("zip")
    @classmethod
    def _equal_lengths(cls, v: list[dict[str, list[Any]]]) -> list[dict[str, list[Any]]]:
        for i, group in enumerate(v):
            lengths = {k: len(vals) for k, vals in group.items()}
            if len(set(lengths.values())) > 1:
                raise ValueError(f"zip group {i}: lists must have the same length, got {lengths}")
            if any(n == 0 for n in lengths.values()) or not group:
                raise ValueError(f"zip group {i}: lists must not be empty")
        return v


class StepSpec(Variations):
    """One step of a multi-step campaign."""

    name: SafeName
    scene: SafeRelPath | PlainTable  # type: ignore[assignment]


class ReportSpec(_Strict):
    """Figures drawn by ``campaign report``: names (or ``{name = ..., option = ...}`` tables)."""

    figures: list[SafeName | PlainTable] = Field(default_factory=lambda: ["metric_vs_param",
                                                                         "case_table"])


class CampaignSpec(Variations):
    """The whole file: a single-step campaign (``scene`` and variations) or ``[[steps]]``."""

    name: SafeName
    description: SafeText = ""
    steps: list[StepSpec] | None = None
    report: ReportSpec = Field(default_factory=ReportSpec)


@dataclass
class Step:
    """One step: a base scene (raw data) and the variations over its fields.

    Attributes
    ----------
    scene : dict
        The base scene as plain data (not yet validated: it may hold placeholders).
    set : dict
        Fixed overrides, ``dotted field -> value``, applied to every case.
    grid, zips, random
        The variations: Cartesian product of ``grid`` lists, each ``zips`` group varied
        together, and ``random.samples`` seeded draws; the step's cases are the product of
        the three blocks.
    """

    name: str
    scene: dict[str, Any]
    scene_source: str
    set: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    zips: list[dict[str, list[Any]]] = field(default_factory=list)
    random: RandomSpec | None = None
    engine: SafeName | None = None
    timeout: float | None = None
    #: Where relative paths written in the base scene resolve from (its file's folder; the
    #: campaign file's for an inline scene, the presets' for a preset).
    scene_dir: Path | None = None
    #: Where relative paths the campaign itself sets (``set``, variations) resolve from.
    campaign_dir: Path | None = None

    @property
    def depends_on(self) -> list[str]:
        """Names of the earlier steps this step's placeholders refer to."""
        return sorted(step_references([self.scene, self.set, self.grid, self.zips]))

    @property
    def varied(self) -> list[str]:
        """The varied fields (grid, zip, random), in definition order."""
        out = list(self.grid)
        for group in self.zips:
            out += list(group)
        if self.random is not None:
            out += list(self.random.fields)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the base scene inline), loadable again with :func:`load_campaign`."""
        d: dict[str, Any] = {"name": self.name, "scene": copy.deepcopy(self.scene),
                             "set": copy.deepcopy(self.set), "grid": copy.deepcopy(self.grid),
                             "zip": copy.deepcopy(self.zips)}
        if self.random is not None:
            d["random"] = self.random.model_dump()
            d["random"]["fields"] = {k: v.model_dump(exclude_none=True)
                                     for k, v in self.random.fields.items()}
        if self.engine is not None:
            d["engine"] = self.engine
        if self.timeout is not None:
            d["timeout"] = self.timeout
        return d


@dataclass
class CampaignDefinition:
    """A campaign's name, steps in run order and report figures (see :class:`.spec.Campaign`)."""

    name: str
    steps: list[Step]
    description: SafeText = ""
    figures: list[str | dict[str, Any]] = field(default_factory=list)
    source: str = "<dict>"

    def step(self, name: str) -> Step:
        """The step called ``name``."""
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(f"campaign '{self.name}' has no step '{name}' "
                       f"(steps: {', '.join(s.name for s in self.steps)})")

    def to_dict(self) -> dict[str, Any]:
        """Plain data with every base scene inline (what ``campaign.json`` holds)."""
        return {"name": self.name, "description": self.description,
                "steps": [s.to_dict() for s in self.steps],
                "report": {"figures": copy.deepcopy(self.figures)}, "source": self.source}
