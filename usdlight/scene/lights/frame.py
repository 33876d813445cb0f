"""A light's world transform as the model reads it (docs/model.md §2, "Light frame").

USD matrices act on row vectors: the emission axis is the normalized negated third row,
the position the translation row, and the rows of the 3x3 part say how the transform
scales the light's sizes (§3, "World-space sizes").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usdlight.scene.arrays import FloatArray
from usdlight.scene.lights.records import Vec3
from usdlight.tolerances import LIGHT_SHEAR_COS, LIGHT_SINGULAR_REL
from usdlight.vectors import unit_rows, unit_vector


@dataclass(frozen=True, slots=True)
class LightFrame:
    """Position, emission axis and the world 3x3's rows (`x`, `y`, `z`) of one light."""

    position: Vec3
    direction: Vec3 | None
    """`normalize(-z)`; None when the third row is zero or not finite."""
    x: FloatArray
    y: FloatArray
    z: FloatArray
    singular: bool
    """An axis collapsed: |det| at most `LIGHT_SINGULAR_REL` times the product of the row
    lengths (scale-free: a light scaled by 1e-9 on every axis is not singular), a zero or
    non-finite row, or no direction."""
    sheared: bool
    determinant: float
    """Of the 3x3 part; 0 for a non-finite matrix."""

    def area_scale(self) -> float:
        """|X × Y|: how the transform scales areas of the light's local XY plane (infinite
        when that overflows float64; the conversion then drops the light)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return float(np.linalg.norm(np.cross(self.x, self.y)))


def light_frame(matrix: FloatArray) -> LightFrame:
    """The frame of a light whose local-to-world matrix is `matrix` ((4, 4), row vectors)."""
    m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
    x, y, z = m[0, :3], m[1, :3], m[2, :3]
    finite = bool(np.isfinite(m).all())
    det = float(np.linalg.det(m[:3, :3])) if finite else 0.0
    axis = unit_vector(-z)
    # The determinant of the rows made unit: |det| over the product of the row lengths, free
    # of the light's scale (and of the under- or overflow of det itself at 1e±200 per axis);
    # a zero or non-finite row has no unit row and is singular.
    rows = unit_rows(m[:3, :3])
    units = rows.unit
    singular = not (finite and bool(rows.ok.all()) and axis is not None)
    singular = singular or abs(float(np.linalg.det(units))) <= LIGHT_SINGULAR_REL
    direction = None if axis is None else vec3(axis)
    sheared = False
    if not singular:
        sheared = any(
            abs(float(np.dot(units[i], units[j]))) > LIGHT_SHEAR_COS
            for i, j in ((0, 1), (0, 2), (1, 2))
        )
    position = vec3(m[3, :3]) if np.isfinite(m[3, :3]).all() else (0.0, 0.0, 0.0)
    return LightFrame(position, direction, x, y, z, singular, sheared, det)


def vec3(v: Sequence[float] | FloatArray) -> Vec3:
    """The first three components of `v` as a tuple of Python floats."""
    return (float(v[0]), float(v[1]), float(v[2]))
