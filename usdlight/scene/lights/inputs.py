"""A light's inputs as the model reads them: the UsdLux schema fallbacks, each numeric
input's meaningful range, and `LightInputs`, which reads `inputs:X` (or the pre-21.02 `X`)
and replaces non-finite and out-of-range values, recording each (docs/model.md §2, "Input
names" and "Input ranges").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from usdlight.scene.lights.records import RGB, OutOfRange
from usdlight.scene.model import AssetValue, RawLight

EXPOSURE_LIMIT = 50.0
"""docs/model.md §2: exposure is clamped to [-50, 50] (2^50 ~ 1e15 keeps every product
finite). A limit of the model, not a tolerance: it defines which exposures the model
accepts (LUX104 reports the others), and no measurement or rounding error is behind it."""

FALLBACKS: Mapping[str, Any] = {
    "intensity": 1.0,
    "exposure": 0.0,
    "color": (1.0, 1.0, 1.0),
    "normalize": False,
    "diffuse": 1.0,
    "specular": 1.0,
    "enableColorTemperature": False,
    "colorTemperature": 6500.0,
    "angle": 0.53,
    "radius": 0.5,
    "width": 1.0,
    "height": 1.0,
    "length": 1.0,
    "shaping:cone:angle": 90.0,
    "shaping:cone:softness": 0.0,
    "shaping:focus": 0.0,
    "shaping:focusTint": (0.0, 0.0, 0.0),
    "texture:file": None,
    "shaping:ies:file": None,
}
"""UsdLux schema fallbacks (pxr/usd/usdLux/schema.usda), used when a prim has no schema
fallback of its own (unknown types, ShapingAPI not applied)."""

RANGES: Mapping[str, tuple[float | None, float | None]] = {
    "intensity": (0.0, None),
    "exposure": (-EXPOSURE_LIMIT, EXPOSURE_LIMIT),
    "diffuse": (0.0, None),
    "specular": (0.0, None),
    "colorTemperature": (0.0, None),
    "angle": (0.0, 360.0),
    "radius": (0.0, None),
    "width": (0.0, None),
    "height": (0.0, None),
    "length": (0.0, None),
    "shaping:cone:angle": (0.0, 180.0),
    "shaping:cone:softness": (0.0, 1.0),
    "shaping:focus": (0.0, None),
}
"""The meaningful range of every numeric light input (None: unbounded on that side)."""


class LightInputs:
    """Reads `inputs:X` (or the legacy `X`), sanitizing non-finite and out-of-range values."""

    def __init__(self, raw: RawLight) -> None:
        self.raw = raw
        self.legacy: list[str] = []
        self.out_of_range: list[OutOfRange] = []

    def check_authored(self) -> None:
        """Range-check every authored numeric and colour input, used by the light or not."""
        for name in RANGES:
            if f"inputs:{name}" in self.raw.authored or name in self.raw.authored:
                self.number(name)
        for name in ("color", "shaping:focusTint"):
            if f"inputs:{name}" in self.raw.authored or name in self.raw.authored:
                self.color(name)

    def _report(self, entry: OutOfRange) -> None:
        if all(o.attribute != entry.attribute for o in self.out_of_range):
            self.out_of_range.append(entry)

    def lookup(self, name: str) -> tuple[Any, str]:
        raw = self.raw
        full = f"inputs:{name}"
        if full in raw.authored:
            return raw.authored[full], full
        if name in raw.authored and raw.authored[name] is not None:
            if name not in self.legacy:
                self.legacy.append(name)
            return raw.authored[name], name
        if full in raw.fallbacks:
            return raw.fallbacks[full], full
        return FALLBACKS.get(name), full

    def number(self, name: str) -> float:
        """The input's value, clamped to its RANGES entry (a non-number: the fallback)."""
        low, high = RANGES.get(name, (None, None))
        value, attr = self.lookup(name)
        default = float(FALLBACKS[name])
        try:
            x = float(value)
        except (TypeError, ValueError):
            self._report(OutOfRange(attr, repr(value), "not a number", default))
            return default
        if not math.isfinite(x):
            self._report(OutOfRange(attr, str(x), "not finite", default))
            return default
        clamped = x
        if low is not None:
            clamped = max(clamped, low)
        if high is not None:
            clamped = min(clamped, high)
        if clamped != x:
            if low == 0.0 and high is None:
                why = "negative"
            elif high is None:
                why = f"below {low:g}"
            elif low is None:
                why = f"above {high:g}"
            else:
                why = f"outside [{low:g}, {high:g}]"
            self._report(OutOfRange(attr, x, why, clamped))
        return clamped

    def color(self, name: str) -> RGB:
        value, attr = self.lookup(name)
        fb = FALLBACKS[name]
        default: RGB = (float(fb[0]), float(fb[1]), float(fb[2]))
        try:
            rgb = tuple(float(c) for c in value)
        except (TypeError, ValueError):
            self._report(OutOfRange(attr, repr(value), "not a colour", list(default)))
            return default
        if len(rgb) != 3 or not all(math.isfinite(c) for c in rgb):
            self._report(OutOfRange(attr, [str(c) for c in rgb], "not finite", list(default)))
            return default
        if any(c < 0 for c in rgb):
            used = (max(rgb[0], 0.0), max(rgb[1], 0.0), max(rgb[2], 0.0))
            self._report(OutOfRange(attr, list(rgb), "negative", list(used)))
            return used
        return (rgb[0], rgb[1], rgb[2])

    def flag(self, name: str) -> bool:
        value, _ = self.lookup(name)
        return bool(value) if isinstance(value, bool | int | float) else False

    def asset(self, name: str) -> AssetValue | None:
        value, _ = self.lookup(name)
        if isinstance(value, AssetValue) and value.authored:
            return value
        return None
