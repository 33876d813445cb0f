"""Pure, vectorized polygon-mesh geometry: face normals, primvar expansion, vertex normals.

Everything here works on plain numpy arrays laid out the way UsdGeomMesh authors them:

* ``points`` ``(n_points, 3)``,
* ``face_vertex_counts`` ``(n_faces,)``, the number of corners of each face,
* ``face_vertex_indices`` ``(n_corners,)``, ``n_corners = sum(face_vertex_counts)``, the point
  index of each corner, faces one after another.

A *corner* is one entry of ``face_vertex_indices`` (a face-vertex). No function loops over
faces, points or corners in Python; computations are float64 whatever the input dtype, never
emit numpy floating-point warnings, and never return NaN. Rows of (n, 3) arrays are gathered
with ``np.take(a, at, axis=0)``: the same values as ``a[at]``, several times faster (numpy's
fancy indexing takes a slow path for copying rows).
"""

from __future__ import annotations

import itertools
from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.tolerances import NORMALS_CANCEL_REL
from usdlight.vectors import unit_rows

INTERPOLATIONS: Final = ("constant", "uniform", "varying", "vertex", "faceVarying")
"""The USD primvar interpolations a polygonal mesh understands."""

WEIGHTINGS: Final = ("unweighted", "area", "angle")
"""The standard ways of averaging face normals into a vertex normal."""

# --------------------------------------------------------------------------------------------
# private helpers


def _as_counts(face_vertex_counts: npt.ArrayLike) -> IntArray:
    return np.asarray(face_vertex_counts, dtype=np.int64).reshape(-1)


def _as_indices(face_vertex_indices: npt.ArrayLike) -> IntArray:
    return np.asarray(face_vertex_indices, dtype=np.int64).reshape(-1)


def _as_points(points: npt.ArrayLike) -> FloatArray:
    return np.asarray(points, dtype=np.float64).reshape(-1, 3)


def _topology_ok(counts: IntArray, fvi: IntArray, n_points: int) -> bool:
    """Whether counts and indices describe a mesh over `n_points` points."""
    if counts.size and int(counts.min()) < 0:
        return False
    if int(counts.sum()) != fvi.shape[0]:
        return False
    return not (fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points))


def _corner_topology(counts: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """Face of each corner, first corner of each face, and each corner's next/previous corner.

    Parameters
    ----------
    counts : (n_faces,) int64
      Non-negative corner count of each face.

    Returns
    -------
    fid : (n_corners,) int64
      Face index of each corner.
    starts : (n_faces,) int64
      Index of each face's first corner (faces with no corner get the next face's start).
    nxt : (n_corners,) int64
      Corner index of the next corner of the same face (cyclically).
    prv : (n_corners,) int64
      Corner index of the previous corner of the same face (cyclically).
    """
    n_faces = counts.shape[0]
    starts = np.zeros(n_faces, dtype=np.int64)
    if n_faces > 1:
        starts[1:] = np.cumsum(counts)[:-1]
    k = int(counts[0]) if n_faces else 0
    if k > 0 and bool(np.all(counts == k)):  # faces of one size: no division needed
        fid = np.repeat(np.arange(n_faces, dtype=np.int64), k)
        grid = np.arange(n_faces * k, dtype=np.int64).reshape(n_faces, k)
        nxt = np.concatenate([grid[:, 1:], grid[:, :1]], axis=1).reshape(-1)
        prv = np.concatenate([grid[:, -1:], grid[:, :-1]], axis=1).reshape(-1)
        return fid, starts, nxt, prv
    fid = np.repeat(np.arange(n_faces, dtype=np.int64), counts)
    first = starts[fid]
    size = counts[fid]  # > 0 for every corner that exists
    local = np.arange(fid.shape[0], dtype=np.int64) - first
    nxt = first + np.mod(local + 1, size)
    prv = first + np.mod(local - 1, size)
    return fid, starts, nxt, prv


def _rowdot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product of two (n, 3) arrays."""
    out: FloatArray = np.einsum("ij,ij->i", a, b)
    return out


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of two (n, 3) arrays (column arithmetic; faster than np.cross)."""
    out = np.zeros(a.shape, dtype=np.float64)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


_ROWS: Final = 1 << 15
"""Rows (or corners) handled at once by the helpers below: a few (2^15, 3) float64
temporaries, 768 KiB each, stay in the processor's cache; whole-array temporaries of a
million-face mesh cost more in page faults and memory traffic than in arithmetic."""


def unit_rows_in_runs(v: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """`usdlight.vectors.unit_rows` of (n, k) rows (any float dtype), run by run of _ROWS
    rows: (unit float64, length float64, ok) without corner-sized float64 temporaries."""
    n = v.shape[0]
    unit = np.zeros((n, v.shape[1] if v.ndim == 2 else 3), dtype=np.float64)
    length = np.zeros(n, dtype=np.float64)
    ok = np.zeros(n, dtype=np.bool_)
    for r0 in range(0, n, _ROWS):
        unit[r0 : r0 + _ROWS], length[r0 : r0 + _ROWS], ok[r0 : r0 + _ROWS] = unit_rows(
            v[r0 : r0 + _ROWS]
        )
    return unit, length, ok


def _segment_sum(ids: IntArray, values: FloatArray, n_groups: int) -> FloatArray:
    """Sum the rows of `values` (n, k) into `n_groups` groups by `ids` (n,) -> (n_groups, k)."""
    columns = [
        np.bincount(ids, weights=values[:, j], minlength=n_groups) for j in range(values.shape[1])
    ]
    if not columns:
        return np.zeros((n_groups, 0), dtype=np.float64)
    return np.stack(columns, axis=1).astype(np.float64, copy=False)


def _corner_angles(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    fid: IntArray,
    nxt: IntArray,
    prv: IntArray,
    geometric: FloatArray,
) -> FloatArray:
    """Interior angle of the polygon at each corner, in [0, 2*pi).

    Parameters
    ----------
    pts : (n_points, 3) float64
    counts : (n_faces,) int64
      Corners of each face (non-negative, adding up to n_corners).
    fvi : (n_corners,) int64
    fid, nxt, prv : (n_corners,) int64
      From `_corner_topology`.
    geometric : (n_faces, 3) float64
      Newell unit normals (not flipped for handedness): they tell a convex corner (angle below
      pi) from a reflex one (angle above pi) of a concave polygon.

    Returns
    -------
    angles : (n_corners,) float64
      Angle between the edges to the previous and the next corner; zero where undefined
      (repeated vertex, non-finite point). Degenerate faces get 0 or pi, which is harmless
      as their normal is zero.
    """
    out = np.zeros(fvi.shape[0], dtype=np.float64)
    if fvi.size == 0:
        return out
    with np.errstate(all="ignore"):
        for _, _, c0, c1 in face_chunks(counts, _ROWS):  # runs of whole faces
            corner = np.take(pts, fvi[c0:c1], axis=0)
            to_next = np.take(corner, nxt[c0:c1] - c0, axis=0) - corner
            to_prev = np.take(corner, prv[c0:c1] - c0, axis=0) - corner
            sine = _rowdot(_cross(to_next, to_prev), np.take(geometric, fid[c0:c1], axis=0))
            cosine = _rowdot(to_next, to_prev)
            angle = np.arctan2(sine, cosine)
            angle = np.where(angle < 0.0, angle + 2.0 * np.pi, angle)
            out[c0:c1] = np.where(np.isfinite(angle), angle, 0.0)
    return out


def _corner_weights(
    weighting: str, areas: FloatArray, fid: IntArray, angles: FloatArray
) -> FloatArray:
    if weighting == "unweighted":
        return np.ones(fid.shape[0], dtype=np.float64)
    if weighting == "area":
        return areas[fid]
    if weighting == "angle":
        return angles
    raise ValueError(f"unknown weighting {weighting!r}; expected one of {WEIGHTINGS}")


def _group_average(
    ids: IntArray, n_groups: int, weights: FloatArray, corner_normals: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """Normalized weighted sum of per-corner face normals per group.

    Returns
    -------
    average : (n_groups, 3) float64
      Unit average; zero where no weight reaches the group or the normals cancel out.
    ok : (n_groups,) bool
      Groups whose average is defined.
    """
    summed = _segment_sum(ids, corner_normals * weights[:, None], n_groups)
    total = np.bincount(ids, weights=np.abs(weights), minlength=n_groups).astype(np.float64)
    return _average_of(summed, total)


def _average_of(summed: FloatArray, total: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The unit average of weighted sums of unit normals, and where it is defined: not where
    the sum is shorter than NORMALS_CANCEL_REL times the total weight (the normals cancel out)."""
    unit, length, ok = unit_rows(summed)
    ok = ok & (length > NORMALS_CANCEL_REL * total)
    return np.where(ok[:, None], unit, 0.0), ok


# --------------------------------------------------------------------------------------------
# public API


def face_ids(face_vertex_counts: IntArray) -> IntArray:
    """Face index of every corner.

    Parameters
    ----------
    face_vertex_counts : (n_faces,) int
      Non-negative corner count of each face.

    Returns
    -------
    ids : (n_corners,) int64
      ``ids[c]`` is the face corner ``c`` belongs to; ``n_corners = sum(face_vertex_counts)``.

    Raises
    ------
    ValueError
      A count is negative.
    """
    counts = _as_counts(face_vertex_counts)
    return np.repeat(np.arange(counts.shape[0], dtype=np.int64), counts)


def face_normals(
    points: FloatArray, face_vertex_counts: IntArray, face_vertex_indices: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Unit normal and area of every polygon, by Newell's method in float64.

    Works for any simple polygon, convex or not, and gives the best-fit plane's normal of a
    non-planar one. Each corner is paired with the next corner of its face; positions are
    taken relative to the face's first vertex before the cross products, so small faces far
    from the origin (1e6 units away) keep full precision. The normal follows the right-hand
    rule (counter-clockwise corners seen from the tip); negate it for
    ``orientation = "leftHanded"``.

    The topology is assumed validated: counts non-negative, ``sum(counts) ==
    len(face_vertex_indices)`` and every index in ``[0, n_points)``.

    Parameters
    ----------
    points : (n_points, 3) float
      Vertex positions (float32 is promoted to float64).
    face_vertex_counts : (n_faces,) int
      Corner count of each face.
    face_vertex_indices : (n_corners,) int
      Point index of each corner.

    Returns
    -------
    normals : (n_faces, 3) float64
      Unit normals; the zero vector for degenerate faces (fewer than 3 corners, zero area
      relative to the face's size, or non-finite points).
    areas : (n_faces,) float64
      Half the length of the Newell vector (the area of a planar polygon); 0 for degenerate
      faces.

    Raises
    ------
    ValueError
      The counts do not add up to the number of indices, or a count is negative.
    """
    normals, areas, _ = face_normals_with_edges(points, face_vertex_counts, face_vertex_indices)
    return normals, areas


def face_normals_with_edges(
    points: FloatArray, face_vertex_counts: IntArray, face_vertex_indices: IntArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """`face_normals`, and the sum of the squared lengths of every face's edges (float64;
    what a face's area is measured against to tell a sliver)."""
    pts = _as_points(points)
    counts = _as_counts(face_vertex_counts)
    fvi = _as_indices(face_vertex_indices)
    if (counts.size and int(counts.min()) < 0) or int(counts.sum()) != fvi.shape[0]:
        raise ValueError(
            f"face_vertex_counts add up to {int(counts.sum())} corners "
            f"but there are {fvi.shape[0]} face_vertex_indices"
        )
    normals = np.zeros((counts.shape[0], 3), dtype=np.float64)
    areas = np.zeros(counts.shape[0], dtype=np.float64)
    edge_sq = np.zeros(counts.shape[0], dtype=np.float64)
    cols = newell.point_columns(pts)
    for f0, f1, c0, c1 in face_chunks(counts):
        normals[f0:f1], areas[f0:f1], edge_sq[f0:f1] = newell.face_normals(
            cols, counts[f0:f1], fvi[c0:c1]
        )
    return normals, areas, edge_sq


CHUNK_CORNERS: Final = 1 << 20
"""Corners processed at once by the chunked functions: (2^20, 3) float64 temporaries are
24 MiB, so a 4M-triangle mesh never holds a dozen 288 MiB corner arrays at the same time."""


def face_chunks(
    face_vertex_counts: IntArray, max_corners: int = CHUNK_CORNERS
) -> list[tuple[int, int, int, int]]:
    """Split the faces into runs of about `max_corners` corners (whole faces only).

    Returns
    -------
    chunks : list of (f0, f1, c0, c1)
      Faces ``f0:f1`` own corners ``c0:c1``; the runs cover every face in order. A face with
      more corners than `max_corners` is a run of its own.
    """
    counts = _as_counts(face_vertex_counts)
    n_faces = counts.shape[0]
    if n_faces == 0:
        return []
    ends = np.cumsum(np.maximum(counts, 0))  # corner index after each face
    total = int(ends[-1])
    cuts = [0]
    target = max_corners
    while cuts[-1] < n_faces:
        f = int(np.searchsorted(ends, target, side="right"))
        f = max(f, cuts[-1] + 1)  # at least one face per run
        f = min(f, n_faces)
        cuts.append(f)
        target = int(ends[f - 1]) + max_corners
        if int(ends[f - 1]) >= total:
            cuts[-1] = n_faces
    starts = np.concatenate([[0], ends]).astype(np.int64)
    return [(a, b, int(starts[a]), int(starts[b])) for a, b in itertools.pairwise(cuts)]


def expected_count(interpolation: str, n_points: int, n_faces: int, n_corners: int) -> int | None:
    """How many elements a primvar of this interpolation must hold on a mesh.

    Parameters
    ----------
    interpolation : str
      ``constant``, ``uniform``, ``varying``, ``vertex`` or ``faceVarying``.
    n_points, n_faces, n_corners : int
      The mesh's sizes (``n_corners = len(face_vertex_indices)``).

    Returns
    -------
    count : int or None
      1, ``n_faces``, ``n_points``, ``n_points`` or ``n_corners``; None for an unknown
      interpolation.
    """
    return {
        "constant": 1,
        "uniform": n_faces,
        "varying": n_points,
        "vertex": n_points,
        "faceVarying": n_corners,
    }.get(interpolation)


def expand_to_corners(
    values: FloatArray,
    interpolation: str,
    indices: IntArray | None,
    face_vertex_counts: IntArray,
    face_vertex_indices: IntArray,
    n_points: int,
    *,
    copy: bool = True,
) -> FloatArray | None:
    """Per-corner values of a primvar, whatever its interpolation.

    Always a new array, except with ``copy=False`` for faceVarying values without indices,
    which are then returned as given (as float64).

    Parameters
    ----------
    values : (n,) or (n, k) float
      The authored values (an (n,) array is read as (n, 1)); copied as they are (non-finite
      values stay non-finite).
    interpolation : str
      ``constant`` (1 element), ``uniform`` (one per face), ``varying`` / ``vertex`` (one per
      point, looked up through ``face_vertex_indices``) or ``faceVarying`` (one per corner).
    indices : (m,) int or None
      For an indexed primvar, the element indices: the values are first expanded to
      ``values[indices]``, which must then hold the count the interpolation requires.
    face_vertex_counts : (n_faces,) int
      Corner count of each face.
    face_vertex_indices : (n_corners,) int
      Point index of each corner.
    n_points : int
      Number of points of the mesh.

    Returns
    -------
    corners : (n_corners, k) float64 or None
      Value of every corner; None when the interpolation is unknown, the (expanded) element
      count is not the one it requires, any index (primvar or face-vertex) is out of range,
      or the topology is inconsistent (negative counts, counts not adding up to the indices).
    """
    counts = _as_counts(face_vertex_counts)
    fvi = _as_indices(face_vertex_indices)
    vals = np.asarray(values, dtype=np.float64)
    if vals.ndim == 0:
        vals = vals.reshape(1, 1)
    elif vals.ndim == 1:
        vals = vals.reshape(-1, 1)
    elif vals.ndim != 2:
        return None
    if not _topology_ok(counts, fvi, n_points):
        return None
    if indices is not None:
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (int(idx.min()) < 0 or int(idx.max()) >= vals.shape[0]):
            return None
        vals = np.take(vals, idx, axis=0)
    n_corners = fvi.shape[0]
    required = expected_count(interpolation, n_points, counts.shape[0], n_corners)
    if required is None or vals.shape[0] != required:
        return None
    if interpolation == "constant":
        return np.repeat(vals, n_corners, axis=0)
    if interpolation == "uniform":
        return np.take(vals, face_ids(counts), axis=0)
    if interpolation in ("vertex", "varying"):
        return np.take(vals, fvi, axis=0)
    return vals.copy() if copy else vals


def vertex_average_normals(
    face_normals: FloatArray,
    areas: FloatArray,
    face_vertex_counts: IntArray,
    face_vertex_indices: IntArray,
    points: FloatArray,
    n_points: int,
    weighting: str,
) -> FloatArray:
    """Smooth vertex normals: the weighted average of the normals of the faces around a point.

    Every corner of a point contributes its face's normal times a weight:

    * ``unweighted``: 1 (each face counts once per corner),
    * ``area``: the face's area,
    * ``angle``: the polygon's interior angle at that corner, from the corner's previous and
      next vertices (above pi at the reflex corner of a concave polygon).

    Degenerate faces (zero normal) contribute nothing. The topology is assumed validated (see
    `face_normals`).

    Parameters
    ----------
    face_normals : (n_faces, 3) float
      Unit face normals, e.g. from `face_normals` (negated for a left-handed mesh).
    areas : (n_faces,) float
      Face areas, e.g. from `face_normals`.
    face_vertex_counts : (n_faces,) int
      Corner count of each face.
    face_vertex_indices : (n_corners,) int
      Point index of each corner.
    points : (n_points, 3) float
      Vertex positions (used by ``angle``).
    n_points : int
      Number of points of the mesh.
    weighting : str
      ``unweighted``, ``area`` or ``angle``.

    Returns
    -------
    normals : (n_points, 3) float64
      Unit vertex normals; the zero vector at points no face uses and where the face normals
      cancel out.

    Raises
    ------
    ValueError
      Unknown weighting, or counts not adding up to the indices.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"unknown weighting {weighting!r}; expected one of {WEIGHTINGS}")
    fn = np.asarray(face_normals, dtype=np.float64).reshape(-1, 3)
    ar = np.asarray(areas, dtype=np.float64).reshape(-1)
    counts = _as_counts(face_vertex_counts)
    fvi = _as_indices(face_vertex_indices)
    if (counts.size and int(counts.min()) < 0) or int(counts.sum()) != fvi.shape[0]:
        raise ValueError("face_vertex_counts do not add up to the number of face_vertex_indices")
    fid, _, nxt, prv = _corner_topology(counts)
    if weighting == "angle":
        pts = _as_points(points)
        geometric, _, _ = newell.face_normals(newell.point_columns(pts), counts, fvi)
        angles = _corner_angles(pts, counts, fvi, fid, nxt, prv, geometric)
    else:
        angles = np.zeros(fid.shape[0], dtype=np.float64)
    weights = _corner_weights(weighting, ar, fid, angles)
    average, _ = _group_average(fvi, n_points, weights, np.take(fn, fid, axis=0))
    return average
