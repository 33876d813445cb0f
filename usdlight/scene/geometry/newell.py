"""Newell face normals: the one place usdlight computes a face's normal and decides its area.

A face's Newell vector is the sum of the cross products of consecutive corners, taken
relative to the face's first corner (so that small faces far from the origin keep their
precision): twice the face's vector area, the best-fit plane's normal of a non-planar
polygon, right-handed (counter-clockwise corners seen from the tip). Beside it comes the
sum of the face's squared edge lengths, the scale every decision here is relative to:

* `has_area`: the face has a normal (GEO308's zero-area fact is its negation);
* `judged`: the face is not a sliver, so authored normals may be judged against it
  (GEO304, GEO307) and it may serve as a reference (`SLIVER_REL`).

`newell_sums` is the arithmetic, for faces given corner position by corner position; every
other function here lays faces out for it. Faces of more than 8 corners are summed padded
to a power of two with their last corner repeated: a repeated corner adds exactly zero to
both sums, so the result is the face's own sum, in order.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.tolerances import FACE_AREA_REL, SLIVER_REL
from usdlight.vectors import unit_rows

_EXACT_SIZES: Final = 8
"""Faces of up to this many corners are summed in classes of one size each (no padding)."""


def point_columns(points: npt.ArrayLike, dtype: npt.DTypeLike = np.float64) -> list[FloatArray]:
    """The x, y and z columns of (n, 3) points, contiguous, in `dtype`: gathers from
    contiguous columns are several times faster than row fancy-indexing."""
    pts = np.asarray(points).reshape(-1, 3)
    return [np.ascontiguousarray(pts[:, j], dtype=dtype) for j in range(3)]


def newell_sums(
    cols: Sequence[FloatArray], corners: Sequence[IntArray]
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Newell vector and sum of squared edge lengths of faces of k >= 3 corners.

    Parameters
    ----------
    cols : 3 arrays (n_points,), one dtype
      The points' x, y and z (`point_columns`); the sums are made in their dtype.
    corners : k arrays (m,) int
      `corners[i][f]` is the point at corner i of face f.

    Returns
    -------
    nx, ny, nz : (m,)
      The Newell vector: twice the vector area of each face.
    edge_sq : (m,)
      The sum of the squared lengths of each face's k edges.
    """
    with np.errstate(all="ignore"):
        origin = [np.take(c, corners[0]) for c in cols]
        p = [np.take(c, corners[1]) - o for c, o in zip(cols, origin, strict=True)]
        m = corners[0].shape[0]
        nx = np.zeros(m, dtype=cols[0].dtype)
        ny = np.zeros(m, dtype=cols[0].dtype)
        nz = np.zeros(m, dtype=cols[0].dtype)
        edge_sq = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
        for idx in corners[2:]:
            q = [np.take(c, idx) - o for c, o in zip(cols, origin, strict=True)]
            nx += p[1] * q[2] - p[2] * q[1]
            ny += p[2] * q[0] - p[0] * q[2]
            nz += p[0] * q[1] - p[1] * q[0]
            d = [b - a for a, b in zip(p, q, strict=True)]
            edge_sq += d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
            p = q
        edge_sq += p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    return nx, ny, nz, edge_sq


def has_area(length: FloatArray, edge_sq: FloatArray, rel: float = FACE_AREA_REL) -> BoolArray:
    """Faces with a normal: a finite Newell vector of `length` longer than `rel` (the
    points' precision: `FACE_AREA_REL`, or `FACE_AREA_REL32` for float32 sums) times the
    face's finite sum of squared edge lengths `edge_sq`. (m,) each."""
    with np.errstate(all="ignore"):
        out: BoolArray = (length > rel * edge_sq) & np.isfinite(length) & np.isfinite(edge_sq)
    return out


def judged(length: FloatArray, edge_sq: FloatArray) -> BoolArray:
    """Faces with an area that are fat enough to judge normals against (not slivers): Newell
    length (twice the area) at least `SLIVER_REL` times the sum of squared edge lengths.
    Meaningful where `has_area`."""
    with np.errstate(all="ignore"):
        out: BoolArray = length >= SLIVER_REL * edge_sq
    return out


def _size_classes(counts: IntArray) -> Iterator[tuple[int, int]]:
    """(smallest, largest) corner counts of each class of faces summed together: 3 to 8 one
    by one, then 9-16, 17-32, ... up to the largest face."""
    top = int(counts.max(initial=0))
    for k in range(3, min(top, _EXACT_SIZES) + 1):
        yield k, k
    lo = _EXACT_SIZES + 1
    while lo <= top:
        yield lo, 2 * lo - 2
        lo = 2 * lo - 1


def newell_vectors(
    cols: Sequence[FloatArray], counts: IntArray, fvi: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Newell vector and sum of squared edge lengths of every face, any face sizes.

    Parameters
    ----------
    cols : 3 arrays (n_points,), from `point_columns`
    counts : (n_faces,) int, non-negative, adding up to the indices
    fvi : (n_corners,) int, valid point indices

    Returns
    -------
    newell : (n_faces, 3), in the columns' dtype (zero for faces of fewer than 3 corners)
    edge_sq : (n_faces,) (zero for faces of fewer than 3 corners)
    """
    n_faces = counts.shape[0]
    newell = np.zeros((n_faces, 3), dtype=cols[0].dtype)
    edge_sq = np.zeros(n_faces, dtype=cols[0].dtype)
    if n_faces == 0 or fvi.size == 0:
        return newell, edge_sq
    k = int(counts[0])
    if k >= 3 and bool(np.all(counts == k)):  # one size: corner i of every face is fvi[i::k]
        nx, ny, nz, edge_sq = newell_sums(cols, [fvi[i::k] for i in range(k)])
        newell[:, 0], newell[:, 1], newell[:, 2] = nx, ny, nz
        return newell, edge_sq
    starts = np.cumsum(counts) - counts
    for lo, hi in _size_classes(counts):
        faces = np.flatnonzero((counts >= lo) & (counts <= hi))
        if faces.size == 0:
            continue
        first, last = starts[faces], counts[faces] - 1
        size = int(counts[faces].max())
        corners = [fvi[first + np.minimum(i, last)] for i in range(size)]
        nx, ny, nz, edge_sq[faces] = newell_sums(cols, corners)
        newell[faces, 0], newell[faces, 1], newell[faces, 2] = nx, ny, nz
    return newell, edge_sq


def face_normals(
    cols: Sequence[FloatArray], counts: IntArray, fvi: IntArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit normals, areas and sums of squared edge lengths of every face, in float64.

    `cols` are float64 (`point_columns`); see `newell_vectors` for the layout. Faces
    without an area (`has_area`, or fewer than 3 corners) get a zero normal and area 0.

    Returns
    -------
    normals : (n_faces, 3) float64, unit or zero
    areas : (n_faces,) float64, half the Newell vector's length, or 0
    edge_sq : (n_faces,) float64
    """
    newell, edge_sq = newell_vectors(cols, counts, fvi)
    unit, length, _ = unit_rows(newell)
    good = (counts >= 3) & has_area(length, edge_sq)
    normals = np.where(good[:, None], unit, 0.0)
    areas = np.where(good, 0.5 * length, 0.0)
    return normals, areas, edge_sq


def unit_block(
    nx: FloatArray, ny: FloatArray, nz: FloatArray, edge_sq: FloatArray, rel: float,
    rows: FloatArray,
) -> tuple[BoolArray, BoolArray]:  # fmt: skip
    """Write the unit normals of a block of faces (from `newell_sums`) into `rows` ((m, 3),
    zero where a face has no area) and return (`has_area`, `judged` and has an area).

    The normalization is done in the sums' own precision (float32 for float32 points):
    this is the mesh checks' hot path, where `usdlight.vectors.unit_rows` (float64) would
    double the memory traffic; the checks' tolerances are far above float32 rounding."""
    with np.errstate(all="ignore"):
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        alive = has_area(length, edge_sq, rel)
        inv = np.where(alive, 1.0 / np.where(alive, length, 1.0), 0.0)
        rows[:, 0] = nx * inv
        rows[:, 1] = ny * inv
        rows[:, 2] = nz * inv
    return alive, alive & judged(length, edge_sq)
