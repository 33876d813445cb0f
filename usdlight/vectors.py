"""Unit vectors: the one place usdlight turns a vector into a direction.

Every caller (face and vertex normals, the mesh checks, the shading model, the camera, the
light directions) goes through `unit_rows`, `unit_columns` or `unit_vector`. A vector has a
direction when it is finite and longer than `min_length` (0 by default: any finite, non-zero
vector has one, however short or long); a caller passes a larger `min_length` only where a
documented fact needs it (GEO302's `NORMAL_ZERO_LENGTH`, the shading model's
`NORMAL_MIN_LENGTH`). Vectors without a direction come back as zero vectors, flagged.

The length never overflows or underflows: rows whose squared length leaves float64's
comfortable range (below 1e-290 or above 1e290) are scaled by their largest component
first, so 1e-200 and 1e200 keep their direction. The rest take the direct path,
`v / sqrt(v·v)`, which is what keeps this cheap on a 4M-corner mesh.
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray

_SAFE_LOW: Final = 1e-290
"""Squared lengths at or above this lost no precision to underflow (float64's smallest
normal number is 2.2e-308; a component of 1e-154 squares to 1e-308)."""
_SAFE_HIGH: Final = 1e290
"""Squared lengths below this did not overflow (float64's largest is 1.8e308)."""


class UnitVectors(NamedTuple):
    """`unit` (float64, zero where `ok` is False), `length` (float64, 0 where not finite)
    and `ok` (finite and longer than the caller's `min_length`)."""

    unit: FloatArray
    length: FloatArray
    ok: BoolArray


def _unit(v: FloatArray, axis: int, min_length: float | FloatArray) -> UnitVectors:
    """`v` (2-D float64) made unit along `axis` (1: rows, 0: columns)."""
    spec = "ij,ij->i" if axis == 1 else "ij,ij->j"
    rows = (slice(None), None) if axis == 1 else (None, slice(None))
    with np.errstate(all="ignore"):
        d2 = np.einsum(spec, v, v)
        direct = (d2 >= _SAFE_LOW) & (d2 < _SAFE_HIGH)
        length = np.sqrt(np.where(direct, d2, 0.0))
        ok = (length > min_length) & direct
        # a division, not a product with 1/|v|: v / |v| is what every caller computed before
        # the helper existed, to the last bit (the product differs in the last place)
        unit: FloatArray = np.where(ok[rows], v / np.where(ok, length, 1.0)[rows], 0.0)
        if not bool(direct.all()):
            slow = np.flatnonzero(~direct)
            part = v[slow] if axis == 1 else v[:, slow]
            finite: BoolArray = np.asarray(np.isfinite(part).all(axis=axis))
            big = np.where(finite, np.abs(np.where(finite[rows], part, 0.0)).max(axis=axis), 0.0)
            nonzero = big > 0.0
            scaled = part / np.where(nonzero, big, 1.0)[rows]  # not times 1/big: 1/1e-310 overflows
            norm = np.sqrt(np.einsum(spec, scaled, scaled))  # in [1, sqrt(k)] where nonzero
            length[slow] = np.where(nonzero, norm * big, 0.0)
            floor = np.broadcast_to(np.asarray(min_length, dtype=np.float64), length.shape)
            good = nonzero & (length[slow] > floor[slow])
            ok[slow] = good
            fixed = np.where(good[rows], scaled / np.where(good, norm, 1.0)[rows], 0.0)
            if axis == 1:
                unit[slow] = fixed
            else:
                unit[:, slow] = fixed
    return UnitVectors(unit, length, ok)


def unit_rows(v: npt.ArrayLike, min_length: float | FloatArray = 0.0) -> UnitVectors:
    """The rows of `v` ((n, k), any float dtype; computed in float64) made unit.

    `min_length` may be one number or one per row (a threshold relative to each row's
    own scale)."""
    a = np.asarray(v, dtype=np.float64)
    if a.ndim != 2:
        a = a.reshape(-1, a.shape[-1] if a.ndim else 1)
    return _unit(a, 1, min_length)


def unit_columns(vt: npt.ArrayLike, min_length: float | FloatArray = 0.0) -> UnitVectors:
    """`unit_rows` for planar (k, n) arrays: the layout the shading model keeps its vectors
    in (one contiguous array per component)."""
    return _unit(np.asarray(vt, dtype=np.float64), 0, min_length)


def unit_vector(v: npt.ArrayLike, min_length: float = 0.0) -> FloatArray | None:
    """One vector made unit, or None when it has no direction."""
    a = np.asarray(v, dtype=np.float64).reshape(1, -1)
    unit, _, ok = _unit(a, 1, min_length)
    if not bool(ok[0]):
        return None
    out: FloatArray = unit[0]
    return out
