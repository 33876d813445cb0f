"""Plain shading values: numbers and tuples of floats, adapted the way MaterialX adapts them.

Every evaluated input is a `Vec` (a tuple of one to four floats); these helpers read,
resize, clamp and print them. No network knowledge lives here.
"""

from __future__ import annotations

from typing import Any

from usdlight.scene.texture_map import RGBA

RGB = tuple[float, float, float]
Vec = tuple[float, ...]


def as_vec(value: Any) -> Vec | None:
    """A numeric value (scalar, tuple, bool) as a tuple of floats; None for anything else."""
    if isinstance(value, bool):
        return (1.0 if value else 0.0,)
    if isinstance(value, int | float):
        return (float(value),)
    if (
        isinstance(value, tuple)
        and value
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        return tuple(float(v) for v in value)
    return None


def fit(vec: Vec, width: int) -> Vec:
    """`vec` adapted to `width` as MaterialX's convert does: a scalar is repeated, longer
    vectors are cut, a colour3 -> colour4 gets alpha 1."""
    if len(vec) == width:
        return vec
    if len(vec) == 1:
        return vec * width
    if len(vec) > width:
        return vec[:width]
    return vec + (1.0,) * (width - len(vec))


def as_pair(vec: Vec) -> tuple[float, float]:
    """`vec` fitted to two components (a vector2)."""
    v = fit(vec, 2)
    return (v[0], v[1])


def as_rgba(vec: Vec) -> RGBA:
    """`vec` fitted to four components (a colour4)."""
    v = fit(vec, 4)
    return (v[0], v[1], v[2], v[3])


def vec_mean(vec: Vec) -> float:
    """The mean of the components (a colour read as one number)."""
    return sum(vec) / len(vec)


def vec_text(vec: Vec) -> str:
    """`vec` as a finding writes it: `0.5` or `(1, 0.5, 0)`."""
    if len(vec) == 1:
        return f"{vec[0]:g}"
    return "(" + ", ".join(f"{v:g}" for v in vec) + ")"


def clamp(x: float, lo: float, hi: float) -> float:
    """`x` limited to [lo, hi]."""
    return min(max(x, lo), hi)
