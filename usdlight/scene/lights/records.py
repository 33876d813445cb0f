"""What normalizing a light produces: the lights of the lecture's model, a dome's ambient
term, and the record of everything the conversion lost or corrected (docs/model.md §3).

Plain frozen dataclasses: the LUX rules, the serializer and the renderers read them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from usdlight.findings import Location
from usdlight.scene.model import RawLight

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Falloff:
    """f(d²) = max(d² + d2_offset, d2_min)."""

    d2_offset: float
    d2_min: float

    def to_dict(self) -> dict[str, float]:
        return {"d2_offset": self.d2_offset, "d2_min": self.d2_min}


@dataclass(frozen=True, slots=True)
class NormalizedLight:
    """One light of the lecture's model (a UsdLux prim may become two: focusTint)."""

    path: str
    part: int
    source_type: str
    form: str
    """`directional`, `point`, `spot`, or `none` (dropped; the reason is in approximations)."""
    color: RGB
    diffuse_scale: float = 1.0
    specular_scale: float = 1.0
    position: Vec3 | None = None
    direction: Vec3 | None = None
    cone_angle_deg: float | None = None
    falloff_exponent: float | None = None
    falloff: Falloff | None = None
    approximations: tuple[str, ...] = ()
    light_link: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "path": self.path,
            "part": self.part,
            "source_type": self.source_type,
            "form": self.form,
            "color": list(self.color),
            "diffuse_scale": self.diffuse_scale,
            "specular_scale": self.specular_scale,
        }
        if self.position is not None:
            out["position"] = list(self.position)
        if self.direction is not None:
            out["direction"] = list(self.direction)
        if self.cone_angle_deg is not None:
            out["cone_angle_deg"] = self.cone_angle_deg
        if self.falloff_exponent is not None:
            out["falloff_exponent"] = self.falloff_exponent
        if self.falloff is not None:
            out["falloff"] = self.falloff.to_dict()
        out["approximations"] = list(self.approximations)
        if self.light_link is not None:
            out["light_link"] = dict(self.light_link)
        return out


@dataclass(frozen=True, slots=True)
class AmbientSource:
    """A dome light's contribution to the scene ambient `c_a`."""

    path: str
    source_type: str
    color: RGB
    approximations: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "source_type": self.source_type,
            "color": list(self.color),
            "approximations": list(self.approximations),
        }


@dataclass(frozen=True, slots=True)
class Loss:
    """Something a conversion dropped, with its measured relative error where known."""

    text: str
    error: float | None = None
    """Relative error of the irradiance (0.21 = 21 %) where it can be computed."""
    significant: bool = False
    """A loss worth a finding although it has no single error figure (texture, mesh shape)."""


@dataclass(frozen=True, slots=True)
class OutOfRange:
    """An input outside its meaningful range (or non-finite), and what was used instead."""

    attribute: str
    value: Any
    reason: str
    used: Any


@dataclass(frozen=True, slots=True)
class LightNormalization:
    """Everything normalizing one light prim produced: the record the LUX rules read."""

    raw: RawLight
    lights: tuple[NormalizedLight, ...]
    ambient: AmbientSource | None
    legacy: tuple[str, ...] = ()
    """Attributes read under their pre-21.02 names (`intensity` for `inputs:intensity`)."""
    out_of_range: tuple[OutOfRange, ...] = ()
    dropped: str | None = None
    """Why the light contributes nothing, when it does not (invisible, portal, filter...)."""
    not_modeled: tuple[str, ...] = ()
    """Features the local model ignores on a light it still models (IES, filters...)."""
    losses: tuple[Loss, ...] = ()
    notes: tuple[str, ...] = ()
    """Facts about the transform or inputs a TD should know (shear, ShapingAPI ignored)."""
    singular: bool = False
    determinant: float = 1.0
    """Of the world matrix's 3x3 part (0 for a non-finite matrix)."""
    shaping_ignored: bool = False
    distant_half_angle_deg: float | None = None
    distant_tilt_leak: float | None = None
    """For a distant light: fraction of the facing irradiance that a surface tilted 90 deg
    away still receives from the light's cone (the directional model gives it 0)."""

    def location(self, prop: str | None = None) -> Location:
        return self.raw.location(prop)
