"""Pure, vectorized polygon-mesh geometry: face normals, primvar expansion, vertex normals.

Everything here works on plain numpy arrays laid out the way UsdGeomMesh authors them:

* ``points`` ``(n_points, 3)``,
* ``face_vertex_counts`` ``(n_faces,)``, the number of corners of each face,
* ``face_vertex_indices`` ``(n_corners,)``, ``n_corners = sum(face_vertex_counts)``, the point
  index of each corner, faces one after another.

A *corner* is one entry of ``face_vertex_indices`` (a face-vertex). No function loops over
faces, points or corners in Python; computations are float64 whatever the input dtype, never
emit numpy floating-point warnings, and never return NaN.
"""

from __future__ import annotations

import itertools
from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray

INTERPOLATIONS: Final = ("constant", "uniform", "varying", "vertex", "faceVarying")
"""The USD primvar interpolations a polygonal mesh understands."""

WEIGHTINGS: Final = ("unweighted", "area", "angle")
"""The standard ways of averaging face normals into a vertex normal."""

NORMALS_KINDS: Final = ("invalid", "flat", "averaged", "mixed", "custom")
"""What `normals_kind` can answer."""

_DEGENERATE_REL: Final = 1e-12
"""A face is degenerate when its Newell vector is shorter than this times the sum of its
squared edge lengths (scale-free; float64 rounding in the cross products is ~1e-16 of it)."""

_CANCEL_REL: Final = 1e-10
"""A weighted sum of unit normals shorter than this times the total weight has no direction
(the normals cancel out): the average is undefined and reported as the zero vector."""

_QUANTUM: Final = 1e4
"""Unit normals are rounded to 1/_QUANTUM per component to group corners sharing a normal."""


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


def _normalize_rows(v: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Unit rows without overflow, underflow, warnings or NaN.

    Parameters
    ----------
    v : (n, k) float
      Vectors, possibly non-finite or zero (computed in float64 whatever their type).

    Returns
    -------
    unit : (n, k) float64
      ``v / |v|``; zero rows where ``v`` is zero or non-finite.
    length : (n,) float64
      ``|v|`` computed as ``max|v_i| * |v / max|v_i||``; zero where ``v`` is non-finite.
    ok : (n,) bool
      Rows that are finite and non-zero.
    """
    n = v.shape[0]
    unit = np.zeros(v.shape, dtype=np.float64)
    length = np.zeros(n, dtype=np.float64)
    ok = np.zeros(n, dtype=np.bool_)
    with np.errstate(all="ignore"):
        for r0 in range(0, n, _ROWS):  # cache-sized runs: the temporaries stay in cache
            b = np.asarray(v[r0 : r0 + _ROWS], dtype=np.float64)
            # column by column: numpy's reductions over a short last axis are slow
            finite = np.ones(b.shape[0], dtype=np.bool_)
            big = np.zeros(b.shape[0], dtype=np.float64)
            for j in range(b.shape[1]):
                finite &= np.isfinite(b[:, j])
                np.maximum(big, np.abs(b[:, j]), out=big)
            good = finite & (big > 0.0)
            safe_big = np.where(good, big, 1.0)
            scaled = np.where(good[:, None], b / safe_big[:, None], 0.0)
            norm = np.sqrt(np.einsum("ij,ij->i", scaled, scaled))  # in [1, sqrt(k)] where ok
            unit[r0 : r0 + _ROWS] = np.where(
                good[:, None], scaled / np.where(good, norm, 1.0)[:, None], 0.0
            )
            length[r0 : r0 + _ROWS] = np.where(good, norm * big, 0.0)
            ok[r0 : r0 + _ROWS] = good
    return unit, length, ok


_ROWS: Final = 1 << 15
"""Rows (or corners) handled at once by the helpers below: a few (2^15, 3) float64
temporaries, 768 KiB each, stay in the processor's cache; whole-array temporaries of a
million-face mesh cost more in page faults and memory traffic than in arithmetic (measured:
`normals_kind` of a 1M-triangle mesh took 3.3 s and 1.2 GB before)."""


def _segment_sum(ids: IntArray, values: FloatArray, n_groups: int) -> FloatArray:
    """Sum the rows of `values` (n, k) into `n_groups` groups by `ids` (n,) -> (n_groups, k)."""
    columns = [
        np.bincount(ids, weights=values[:, j], minlength=n_groups) for j in range(values.shape[1])
    ]
    if not columns:
        return np.zeros((n_groups, 0), dtype=np.float64)
    return np.stack(columns, axis=1).astype(np.float64, copy=False)


def _newell(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    starts: IntArray,
    fid: IntArray,
    nxt: IntArray,
    cols: list[FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Newell vector and sum of squared edge lengths of every face.

    Corner positions are taken relative to the face's first vertex, so that the cross products
    only ever see small numbers, however far the mesh is from the origin.

    Returns
    -------
    newell : (n_faces, 3) float64
      Twice the vector area of each face (zero for faces without corners).
    edge_sq : (n_faces,) float64
      Sum of the squared lengths of each face's edges.
    """
    n_faces = counts.shape[0]
    newell = np.zeros((n_faces, 3), dtype=np.float64)
    edge_sq = np.zeros(n_faces, dtype=np.float64)
    if fvi.size == 0:
        return newell, edge_sq
    cols = cols if cols is not None else _columns(pts)
    every = bool(np.all(counts > 0))
    with np.errstate(all="ignore"):
        for f0, f1, c0, c1 in face_chunks(counts, _ROWS):
            nonempty = counts[f0:f1] > 0
            if not bool(np.any(nonempty)):
                continue
            # column by column: gathers from contiguous columns beat row gathers
            idx = fvi[c0:c1]
            first = starts[fid[c0:c1]] - c0
            following = nxt[c0:c1] - c0
            rel = []
            for col in cols:
                corner = np.take(col, idx)
                rel.append(corner - corner[first])
            rel_next = [r[following] for r in rel]
            seg = starts[f0:f1][nonempty] - c0
            rows = newell[f0:f1]
            for j, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
                cross = rel[a] * rel_next[b] - rel[b] * rel_next[a]
                if every:
                    rows[:, j] = np.add.reduceat(cross, seg)
                else:
                    rows[nonempty, j] = np.add.reduceat(cross, seg)
            edge = [n - r for n, r in zip(rel_next, rel, strict=True)]
            sq = edge[0] * edge[0] + edge[1] * edge[1] + edge[2] * edge[2]
            edge_sq[f0:f1][nonempty] = np.add.reduceat(sq, seg)
    return newell, edge_sq


def _columns(pts: FloatArray) -> list[FloatArray]:
    """The x, y and z columns of (n, 3) points, contiguous float64."""
    return [np.ascontiguousarray(pts[:, j], dtype=np.float64) for j in range(3)]


def _face_normals_from(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    starts: IntArray,
    fid: IntArray,
    nxt: IntArray,
    cols: list[FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit normals, areas and sums of squared edge lengths (see `face_normals`)."""
    newell, edge_sq = _newell(pts, counts, fvi, starts, fid, nxt, cols)
    unit, length, ok = _normalize_rows(newell)
    with np.errstate(all="ignore"):
        good = ok & (counts >= 3) & np.isfinite(edge_sq) & (length > _DEGENERATE_REL * edge_sq)
    normals = np.where(good[:, None], unit, 0.0)
    areas = np.where(good, 0.5 * length, 0.0)
    return normals, areas, edge_sq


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
            corner = pts[fvi[c0:c1]]
            to_next = corner[nxt[c0:c1] - c0] - corner
            to_prev = corner[prv[c0:c1] - c0] - corner
            sine = _rowdot(_cross(to_next, to_prev), geometric[fid[c0:c1]])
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
    the sum is shorter than _CANCEL_REL times the total weight (the normals cancel out)."""
    unit, length, ok = _normalize_rows(summed)
    ok = ok & (length > _CANCEL_REL * total)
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
    cols = _columns(pts)
    for f0, f1, c0, c1 in face_chunks(counts):
        fid, starts, nxt, _ = _corner_topology(counts[f0:f1])
        normals[f0:f1], areas[f0:f1], edge_sq[f0:f1] = _face_normals_from(
            pts, counts[f0:f1], fvi[c0:c1], starts, fid, nxt, cols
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
        vals = vals[idx]
    n_corners = fvi.shape[0]
    required = expected_count(interpolation, n_points, counts.shape[0], n_corners)
    if required is None or vals.shape[0] != required:
        return None
    if interpolation == "constant":
        return np.repeat(vals, n_corners, axis=0)
    if interpolation == "uniform":
        return vals[face_ids(counts)]
    if interpolation in ("vertex", "varying"):
        return vals[fvi]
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
    fid, starts, nxt, prv = _corner_topology(counts)
    if weighting == "angle":
        pts = _as_points(points)
        geometric, _, _ = _face_normals_from(pts, counts, fvi, starts, fid, nxt)
        angles = _corner_angles(pts, counts, fvi, fid, nxt, prv, geometric)
    else:
        angles = np.zeros(fid.shape[0], dtype=np.float64)
    weights = _corner_weights(weighting, ar, fid, angles)
    average, _ = _group_average(fvi, n_points, weights, fn[fid])
    return average


_EXACTLY_SHARED_COS = 1.0 - 1e-9
"""Corners of one point whose normals agree to ~4e-5 degrees carry one shared normal: what
an exporter writes for vertex-interpolated or welded faceVarying normals (float32 noise only)."""


def normals_kind(
    points: FloatArray,
    face_vertex_counts: IntArray,
    face_vertex_indices: IntArray,
    normals: FloatArray,
    interpolation: str,
    indices: IntArray | None,
    angle_tol_deg: float = 1.0,
    left_handed: bool = False,
) -> str:
    """Classify authored normals by how they relate to the mesh's geometry.

    Normals are compared after normalizing, two directions being equal when they are within
    ``angle_tol_deg`` of each other. Degenerate (zero-area) faces and their corners are
    ignored in every comparison. The answer is the first that applies of:

    * ``invalid``: the normals cannot be expanded to corners (wrong count, index out of
      range, unknown interpolation, inconsistent topology, not 3 components), or any
      authored normal is non-finite or zero-length;
    * ``flat``: every corner has its face's normal (a constant normal on a planar mesh, a
      uniform normal matching the face normals, or face normals copied to faceVarying);
    * ``averaged``: every point has one normal shared by all its corners, equal to one of the
      standard averages (`vertex_average_normals`: unweighted, area- or angle-weighted, the
      weighting may differ from point to point) of the normals of all faces around it;
    * ``mixed``: smooth with hard edges: the corners of each point fall into groups sharing
      a normal, each group's normal is a standard average of the normals of the group's
      faces, at least one point has several groups and at least one group spans several
      faces;
    * ``custom``: valid normals that are none of the above, and valid normals on a mesh with
      no non-degenerate face.

    For ``mixed``, corners are grouped by their normal rounded to 1e-4 per component: corners
    whose normals differ by less than that but straddle a rounding step land in two groups.
    Normals written by one tool for one group are identical, which this relies on.

    Parameters
    ----------
    points : (n_points, 3) float
      Vertex positions.
    face_vertex_counts : (n_faces,) int
      Corner count of each face.
    face_vertex_indices : (n_corners,) int
      Point index of each corner (need not be validated: bad topology gives ``invalid``).
    normals : (n, 3) float
      The authored normals.
    interpolation : str
      The normals' interpolation (see `expand_to_corners`).
    indices : (m,) int or None
      The normals' indices when the primvar is indexed.
    angle_tol_deg : float
      Angular tolerance in degrees.
    left_handed : bool
      The mesh's ``orientation`` is ``leftHanded``: its geometric normals are the negated
      Newell normals.

    Returns
    -------
    kind : str
      ``invalid``, ``flat``, ``averaged``, ``mixed`` or ``custom``.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        return "invalid"
    n_points = pts.shape[0]
    counts = _as_counts(face_vertex_counts)
    fvi = _as_indices(face_vertex_indices)
    if not _topology_ok(counts, fvi, n_points):
        return "invalid"
    authored = np.asarray(normals)  # float64 run by run in _normalize_rows
    if authored.dtype.kind != "f":
        authored = authored.astype(np.float64)
    if authored.ndim == 1 and authored.shape[0] == 3:
        authored = authored.reshape(1, 3)
    if authored.ndim != 2 or authored.shape[1] != 3:
        return "invalid"
    unit, _, ok = _normalize_rows(authored)
    if not bool(np.all(ok)):
        return "invalid"
    corner_all = expand_to_corners(unit, interpolation, indices, counts, fvi, n_points, copy=False)
    if corner_all is None:
        return "invalid"

    cos_tol = float(np.cos(np.radians(max(float(angle_tol_deg), 0.0)))) - 1e-12
    found = _flat_or_averaged(pts, counts, fvi, corner_all, cos_tol, left_handed)
    if found is not None:
        return found
    return _mixed_or_custom(pts, counts, fvi, corner_all, cos_tol, left_handed)


_RUN_CORNERS: Final = 1 << 18
"""Corners `_flat_or_averaged` takes at once (measured at 1M triangles: the time of runs of
2^20, with a fifth less memory)."""


_WINDOW_SLACK: Final = 4
"""A run adds into the window of points it touches when the window is at most this many times
the run's corners (a point-ordered mesh), else into its distinct points (found by a sort)."""


class _PointSums:
    """Per-point sums accumulated run by run. A run adds into the window of points it
    touches; when that window is much wider than the run (points in no useful order), into
    the run's distinct points only, so that no run costs more than its own size."""

    def __init__(self, points: IntArray) -> None:
        lo, hi = int(points.min()), int(points.max()) + 1
        self.where: slice | IntArray
        if hi - lo <= _WINDOW_SLACK * points.shape[0]:
            self.at, self.size, self.where = points - lo, hi - lo, slice(lo, hi)
        else:
            distinct, inverse = np.unique(points, return_inverse=True)
            self.at, self.size, self.where = inverse.reshape(-1), distinct.shape[0], distinct

    def add(self, total: FloatArray, values: FloatArray) -> None:
        """total[point] += the sum of `values` (rows, or scalars) over the run's corners."""
        if values.ndim == 1:
            total[self.where] += np.bincount(self.at, weights=values, minlength=self.size)
        else:
            total[self.where] += _segment_sum(self.at, values, self.size)

    def mark(self, used: BoolArray) -> None:
        """used[point] = True for the run's points."""
        if isinstance(self.where, slice):
            used[self.where] |= np.bincount(self.at, minlength=self.size) > 0
        else:
            used[self.where] = True


def _flat_or_averaged(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    corner_all: FloatArray,
    cos_tol: float,
    left_handed: bool,
) -> str | None:
    """`normals_kind`'s answer when it is ``flat``, ``averaged`` or ``custom`` for a mesh
    without a live face; None when it is ``mixed`` or ``custom`` (see `_mixed_or_custom`).

    Run by run of faces (`face_chunks`), keeping per point only the sums the averages need,
    and per face whether it is live: no corner-sized array is made besides `corner_all`."""
    n_points = pts.shape[0]
    cols = _columns(pts)
    chunks = face_chunks(counts, _RUN_CORNERS)
    alive_all = np.zeros(counts.shape[0], dtype=np.bool_)
    normal_sum = np.zeros((n_points, 3), dtype=np.float64)  # of the corners' normals
    average_sum = {w: np.zeros((n_points, 3), dtype=np.float64) for w in WEIGHTINGS}
    weight_sum = {w: np.zeros(n_points, dtype=np.float64) for w in WEIGHTINGS}
    used = np.zeros(n_points, dtype=np.bool_)
    flat = planar = True
    first_live: FloatArray | None = None

    for f0, f1, c0, c1 in chunks:
        fid, starts, nxt, prv = _corner_topology(counts[f0:f1])
        geometric, areas, _ = _face_normals_from(
            pts, counts[f0:f1], fvi[c0:c1], starts, fid, nxt, cols
        )
        alive = alive_all[f0:f1]
        alive[...] = areas > 0.0
        if not bool(np.any(alive)):
            continue
        keep = alive[fid]
        oriented = -geometric if left_handed else geometric
        c_normal, c_face, c_vertex = corner_all[c0:c1][keep], fid[keep], fvi[c0:c1][keep]
        c_face_normal = oriented[c_face]
        # flat: every corner carries its face's normal
        flat = flat and bool(np.all(_rowdot(c_normal, c_face_normal) >= cos_tol))
        live = oriented[alive]
        if first_live is None:
            first_live = live[0].copy()
        planar = planar and bool(
            np.all(_rowdot(live, np.broadcast_to(first_live, live.shape)) >= cos_tol)
        )
        angles = _corner_angles(pts, counts[f0:f1], fvi[c0:c1], fid, nxt, prv, geometric)[keep]
        sums = _PointSums(c_vertex)
        sums.mark(used)
        sums.add(normal_sum, c_normal)
        for w in WEIGHTINGS:
            weights = _corner_weights(w, areas, c_face, angles)
            sums.add(average_sum[w], c_face_normal * weights[:, None])
            sums.add(weight_sum[w], np.abs(weights))
    if first_live is None:
        return "custom"  # no live face

    # averaged: one normal per point, a standard average of all its faces' normals
    v_normal, _, v_ok = _normalize_rows(normal_sum)
    shared = exactly_shared = bool(np.all(v_ok[used]))
    for f0, f1, c0, c1 in chunks:
        if not shared:
            break
        keep = np.repeat(alive_all[f0:f1], counts[f0:f1])
        agreement = _rowdot(corner_all[c0:c1][keep], v_normal[fvi[c0:c1][keep]])
        shared = bool(np.all(agreement >= cos_tol))
        exactly_shared = exactly_shared and bool(np.all(agreement >= _EXACTLY_SHARED_COS))
    # Normals authored one per point (all corners of a point identical) are smooth normals
    # even when a fine tessellation also puts them within tolerance of each face's normal;
    # on a planar mesh the two cannot be told apart and it is called flat.
    exactly_shared = exactly_shared and shared
    if flat and (planar or not exactly_shared):
        return "flat"
    if shared:
        hit = np.zeros(n_points, dtype=np.bool_)
        for w in WEIGHTINGS:
            average, defined = _average_of(average_sum[w], weight_sum[w])
            hit |= defined & (_rowdot(v_normal, average) >= cos_tol)
        if bool(np.all(hit[used])):
            return "averaged"
    if flat:
        return "flat"
    return None


def _mixed_or_custom(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    corner_all: FloatArray,
    cos_tol: float,
    left_handed: bool,
) -> str:
    """`normals_kind`'s answer for normals that are neither flat nor averaged: ``mixed``
    (smooth with hard edges) or ``custom``. On whole arrays (a sort groups the corners)."""
    fid_all, starts, nxt, prv = _corner_topology(counts)
    geometric, areas, _ = _face_normals_from(pts, counts, fvi, starts, fid_all, nxt)
    oriented = -geometric if left_handed else geometric
    alive = areas > 0.0
    if not bool(np.any(alive)):
        return "custom"

    keep = alive[fid_all]
    if bool(np.all(alive)):  # every corner counts: no compacted copies
        c_normal, c_face, c_vertex = corner_all, fid_all, fvi
    else:
        c_normal, c_face, c_vertex = corner_all[keep], fid_all[keep], fvi[keep]
    c_face_normal = oriented[c_face]

    angles = _corner_angles(pts, counts, fvi, fid_all, nxt, prv, geometric)[keep]
    weights = [_corner_weights(w, areas, c_face, angles) for w in WEIGHTINGS]

    def matches_average(ids: IntArray, n_groups: int, reference: FloatArray) -> BoolArray:
        """Groups whose reference normal equals one of the standard averages of their faces."""
        hit = np.zeros(n_groups, dtype=np.bool_)
        for w in weights:
            average, defined = _group_average(ids, n_groups, w, c_face_normal)
            hit |= defined & (_rowdot(reference, average) >= cos_tol)
        return hit

    # mixed: groups of corners of a point sharing a normal, each a standard average.
    quantized = np.round(c_normal * _QUANTUM).astype(np.int64)
    key = np.zeros(
        c_vertex.shape[0],
        dtype=[("v", np.int64), ("x", np.int64), ("y", np.int64), ("z", np.int64)],
    )
    key["v"] = c_vertex
    key["x"] = quantized[:, 0]
    key["y"] = quantized[:, 1]
    key["z"] = quantized[:, 2]
    group_keys, group = np.unique(key, return_inverse=True)
    group = group.reshape(-1).astype(np.int64)
    n_groups = group_keys.shape[0]
    g_normal, _, g_ok = _normalize_rows(_segment_sum(group, c_normal, n_groups))
    if not bool(np.all(g_ok)) or not bool(np.all(_rowdot(c_normal, g_normal[group]) >= cos_tol)):
        return "custom"
    if not bool(np.all(matches_average(group, n_groups, g_normal))):
        return "custom"
    groups_per_vertex = np.bincount(np.unique(group_keys["v"], return_inverse=True)[1].reshape(-1))
    face_pairs = np.unique(np.stack([group, c_face], axis=1), axis=0)
    faces_per_group = np.bincount(face_pairs[:, 0], minlength=n_groups)
    if bool(np.any(groups_per_vertex > 1)) and bool(np.any(faces_per_group > 1)):
        return "mixed"
    return "custom"
