"""Schemas of the optional effects a scene can name (wire format v1, ``scene.effects``).

Only the effects named in a scene are assembled; an empty ``effects`` adds nothing.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

#: numbers are strict on the wire (ints are fine, strings and Booleans are not)
Num = Annotated[float, Field(strict=True)]
XY = Annotated[list[Num], Field(min_length=2, max_length=2)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Gravity(_Model):
    """Self-weight from each ply's density, in real units (the scene's ``units``)."""

    g: Num = Field(default=9.81, ge=0, description="acceleration in m/s^2")
    direction: Annotated[list[Num], Field(min_length=3, max_length=3)] = [0.0, 0.0, -1.0]

    @field_validator("direction")
    @classmethod
    def _unit(cls, v):
        n = math.sqrt(sum(c * c for c in v))
        if not n > 0:
            raise ValueError("direction must be a non-zero vector")
        return [c / n for c in v]


class Support(_Model):
    """Points or one segment of the flat panel held in place.

    ``pin`` holds the mid-surface positions; ``clamp`` also holds the surface normal
    there (every ply's sheet, so the rotation too).
    """

    points: list[XY] | None = None
    segment: Annotated[list[XY], Field(min_length=2, max_length=2)] | None = None
    fix: Literal["pin", "clamp"] = "pin"

    @model_validator(mode="after")
    def _one_kind(self):
        if (self.points is None) == (self.segment is None):
            raise ValueError("give either 'points' or 'segment'")
        if self.points is not None and not self.points:
            raise ValueError("points must not be empty")
        return self


class Thermal(_Model):
    """A uniform temperature change; each ply strains by alpha1 / alpha2 times delta_T."""

    delta_T: Num = Field(description="kelvin; negative = cooling")


class Ground(_Model):
    """A horizontal plane the panel cannot pass (a smooth one-sided barrier).

    ``z`` defaults to just below the panel's start shape.
    """

    z: Num | None = None


class Effects(_Model):
    """The effects to simulate; each is off unless named."""

    gravity: Gravity | None = None
    supports: list[Support] | None = None
    thermal: Thermal | None = None
    ground: Ground | None = None

    def names(self) -> list[str]:
        return [k for k in ("gravity", "supports", "thermal", "ground") if getattr(self, k) is not None]
