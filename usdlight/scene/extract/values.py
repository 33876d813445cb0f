"""USD values -> plain Python and numpy: `py_value` for any attribute value (see
`scene.model.Value`), and the array readers the extractors share.

Arrays are converted with `numpy.asarray` on the Vt arrays (a buffer copy, no per-element
Python loop).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pxr import Gf, Sdf, UsdShade

from usdlight.scene.model import AssetValue, Value

_GF_VECTORS = (
    Gf.Vec2f, Gf.Vec2d, Gf.Vec2h, Gf.Vec2i,
    Gf.Vec3f, Gf.Vec3d, Gf.Vec3h, Gf.Vec3i,
    Gf.Vec4f, Gf.Vec4d, Gf.Vec4h, Gf.Vec4i,
)  # fmt: skip
_GF_MATRICES = (Gf.Matrix2d, Gf.Matrix3d, Gf.Matrix4d, Gf.Matrix2f, Gf.Matrix3f, Gf.Matrix4f)
_GF_QUATS = (Gf.Quatf, Gf.Quatd, Gf.Quath)


def py_value(value: Any, anchor: Sdf.Layer | None = None) -> Value:
    """A USD attribute value as plain Python / numpy (see `scene.model.Value`).

    `anchor` is the layer that authors an asset value: a `<UDIM>` pattern's tiles are found
    relative to it (USD leaves such a path unresolved)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, Sdf.AssetPath):
        if anchor is not None and UsdShade.UdimUtils.IsUdimIdentifier(value.path):
            found = UsdShade.UdimUtils.ResolveUdimTilePaths(value.path, anchor)
            tiles = tuple(sorted((int(tile), str(path)) for path, tile in found))
            pattern = UsdShade.UdimUtils.ResolveUdimPath(value.path, anchor) or None
            return AssetValue(authored=value.path, resolved=pattern if tiles else None,
                              tiles=tiles)  # fmt: skip
        return AssetValue(authored=value.path, resolved=value.resolvedPath or None)
    if isinstance(value, Sdf.Path):
        return str(value)
    if isinstance(value, _GF_VECTORS):
        return tuple(float(x) for x in value)
    if isinstance(value, _GF_MATRICES):
        return np.array(value, dtype=np.float64)
    if isinstance(value, _GF_QUATS):
        return (float(value.GetReal()), *(float(x) for x in value.GetImaginary()))
    if hasattr(value, "__len__") and not isinstance(value, dict):
        arr = np.asarray(value)
        if arr.dtype != object:
            return arr
        return tuple(py_value(v) for v in value)
    if isinstance(value, dict):
        return {str(k): py_value(v) for k, v in value.items()}
    return str(value)


def to_matrix(m: Gf.Matrix4d) -> np.ndarray[Any, Any]:
    return np.array(m, dtype=np.float64).reshape(4, 4)


_BOX_CORNERS = np.array([[(k >> j) & 1 for j in range(3)] for k in range(8)], dtype=bool)


def placed_box(
    extent: np.ndarray[Any, Any] | None, matrices: np.ndarray[Any, Any]
) -> np.ndarray[Any, Any] | None:
    """(2, 3) the world box (min, max) of the (2, 3) box `extent` placed by each (k, 4, 4)
    row-vector matrix of `matrices`: its 8 corners transformed, then their bounds. None
    without an extent, without a matrix, or when the result is not finite."""
    if extent is None or matrices.shape[0] == 0:
        return None
    if matrices.shape[0] == 1:
        return _placed_box_one(extent, matrices)
    lo, hi = np.asarray(extent, dtype=np.float64).reshape(2, 3)
    corners = np.where(_BOX_CORNERS, hi, lo)  # (8, 3)
    m = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    world = np.einsum("cj,kjl->kcl", corners, m[:, :3, :3]) + m[:, None, 3, :3]
    box = np.stack([world.min(axis=(0, 1)), world.max(axis=(0, 1))])
    return box if bool(np.isfinite(box).all()) else None


def _placed_box_one(
    extent: np.ndarray[Any, Any], matrix: np.ndarray[Any, Any]
) -> np.ndarray[Any, Any] | None:
    """`placed_box` for one matrix, in Python floats: the same float64 operations in the
    same order as its `einsum` (each coordinate `0 + ((x m0 + y m1) + z m2)`, then the
    translation), so the same bits, without numpy's per-call cost on 24 numbers (a stage
    of 10,000 small meshes makes 10,000 of these calls)."""
    lo, hi = np.asarray(extent, dtype=np.float64).reshape(2, 3).tolist()
    r0, r1, r2, r3 = np.asarray(matrix, dtype=np.float64).reshape(4, 4).tolist()
    box_lo: list[float] = []
    box_hi: list[float] = []
    for col in range(3):
        xs = (lo[0] * r0[col], hi[0] * r0[col])
        ys = (lo[1] * r1[col], hi[1] * r1[col])
        zs = (lo[2] * r2[col], hi[2] * r2[col])
        t = r3[col]
        values = [(0.0 + ((x + y) + z)) + t for z in zs for y in ys for x in xs]
        if not all(math.isfinite(v) for v in values):
            return None  # numpy's bounds of these are not finite either
        box_lo.append(min(values))
        box_hi.append(max(values))
    return np.array([box_lo, box_hi], dtype=np.float64)


def int_values(value: Any) -> np.ndarray[Any, Any]:
    """An int array attribute value as (n,) signed ints, int32 as USD holds it (no copy);
    anything else (None, wrong type) as empty."""
    arr = numeric_array(value, None)
    if arr is None or arr.dtype.kind not in "iu":
        return np.zeros((0,), dtype=np.int32)
    if arr.dtype.kind == "u" or arr.dtype.itemsize > 8:
        return arr.astype(np.int64)
    return arr


def numeric_array(value: Any, width: int | None) -> np.ndarray[Any, Any] | None:
    """`value` as an (n, width) (or (n,)) numeric array, or None when it has another shape."""
    if value is None or isinstance(value, str | bytes):
        return None
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        return None
    if arr.dtype.kind not in "fiu":
        return None
    if width is None:
        return arr.reshape(-1) if arr.ndim == 1 else None
    return arr if arr.ndim == 2 and arr.shape[1] == width else None
