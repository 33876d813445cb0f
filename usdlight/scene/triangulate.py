"""Polygons -> triangles: fans for convex polygons, ear clipping for concave ones. Pure numpy.

The mesh layout is UsdGeomMesh's (see `usdlight.scene.geometry`). Triangles are returned as
*corner* indices (positions in ``face_vertex_indices``), so any per-corner data (faceVarying
normals, UVs) follows them without a second lookup.

* Triangles and quads are handled fully vectorized: a triangle is kept as it is (it needs
  no convexity test: an all-triangle mesh costs one Newell pass, for its degenerate faces),
  a convex quad is split along the diagonal from its first corner (a fan), a concave quad
  along the diagonal through its one reflex corner (the only split whose two triangles both
  lie inside it).
* Larger polygons are tested for convexity vectorized; convex ones are fanned from their
  first corner. Only the non-convex ones go through a Python loop: each is projected onto
  its Newell plane (`usdlight.scene.geometry.newell`) and ear-clipped (Meisters' two-ears
  theorem; O(k²) per k-gon).
* Degenerate polygons (fewer than 3 corners, zero or non-finite area) give no triangle.

Every triangle keeps its polygon's winding: its right-hand normal points the way of the
polygon's Newell normal.

A big mesh is read in runs of faces (`_RUN_CORNERS`), which bounds its temporaries and
shows progress (`usdlight.progress`).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.progress import progress
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.scene.geometry.mesh import face_chunks
from usdlight.tolerances import EAR_CLIP_REL, POLYGON_CONVEX_REL
from usdlight.vectors import unit_rows

__all__ = ["triangulate"]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    out = np.zeros(np.broadcast_shapes(a.shape, b.shape), dtype=np.float64)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


_RUN_CORNERS: Final = 1 << 20
"""Corners whose faces are tested at once: (2^20, 3) float64 temporaries are 24 MiB, so a
4M-triangle mesh never holds a dozen corner-sized arrays, and progress ticks per run."""


def _corner_rows(cols: list[FloatArray], at: IntArray) -> FloatArray:
    """(n, 3) float64 positions of the points `at`, gathered column by column."""
    return np.stack([np.take(c, at) for c in cols], axis=-1)


def _convex(
    cols: list[FloatArray],
    fvi: IntArray,
    starts: IntArray,
    counts: IntArray,
    newell_vec: FloatArray,
    length: FloatArray,
) -> BoolArray:
    """Whether each of the given polygons (first corner `starts`, `counts` >= 3 corners,
    Newell vector and its length) has no reflex corner."""
    n = counts.shape[0]
    k = int(counts[0])
    fid = np.repeat(np.arange(n, dtype=np.int64), counts)
    rel: FloatArray
    e_in: FloatArray
    e_out: FloatArray
    with np.errstate(all="ignore"):
        if int(counts.min()) == k and int(counts.max()) == k:  # one size (a quad mesh)
            corner = _corner_rows(cols, fvi[starts[:, None] + np.arange(k)]).reshape(n, k, 3)
            rel = corner - corner[:, :1]
            e_in = (rel - np.roll(rel, 1, axis=1)).reshape(-1, 3)
            e_out = (np.roll(rel, -1, axis=1) - rel).reshape(-1, 3)
        else:
            first = np.zeros(n, dtype=np.int64)
            if n > 1:
                first[1:] = np.cumsum(counts)[:-1]
            local = np.arange(fid.shape[0], dtype=np.int64) - first[fid]
            size = counts[fid]
            nxt = first[fid] + np.mod(local + 1, size)
            prv = first[fid] + np.mod(local - 1, size)
            corner = _corner_rows(cols, fvi[starts[fid] + local])
            rel = corner - np.take(corner, first[fid], axis=0)
            e_in = rel - np.take(rel, prv, axis=0)
            e_out = np.take(rel, nxt, axis=0) - rel
        turn = np.einsum("ij,ij->i", _cross(e_in, e_out), np.take(newell_vec, fid, axis=0))
        scale = (
            np.sqrt(np.einsum("ij,ij->i", e_in, e_in) * np.einsum("ij,ij->i", e_out, e_out))
            * length[fid]
        )
        reflex = turn < -POLYGON_CONVEX_REL * scale
    out: BoolArray = np.bincount(fid[reflex], minlength=n) == 0
    return out


def _polygon_frames(
    cols: list[FloatArray], counts: IntArray, fvi: IntArray, starts: IntArray
) -> tuple[BoolArray, BoolArray, IntArray, FloatArray]:
    """Validity and convexity of every polygon, and the Newell vectors of the concave ones.

    Triangles are not tested for convexity (they are kept whole whatever the answer), nor
    are faces without an area.

    Returns
    -------
    valid : (n_faces,) bool, at least 3 corners and an area (`newell.has_area`).
    convex : (n_faces,) bool, no reflex corner (meaningful where valid, True for triangles).
    concave : (k,) int64, the valid polygons of 4 or more corners that are not convex.
    concave_newell : (k, 3) float64, their Newell vectors (twice the vector area).
    """
    n_faces = counts.shape[0]
    valid = np.zeros(n_faces, dtype=np.bool_)
    convex = np.ones(n_faces, dtype=np.bool_)
    concave: list[IntArray] = []
    concave_newell: list[FloatArray] = []
    with progress("triangulating", total=n_faces) as tick:
        for f0, f1, c0, c1 in face_chunks(counts, _RUN_CORNERS):
            cnt = counts[f0:f1]
            newell_vec, edge_sq = newell.newell_vectors(cols, cnt, fvi[c0:c1])
            _, length, _ = unit_rows(newell_vec)
            ok = (cnt >= 3) & newell.has_area(length, edge_sq)
            valid[f0:f1] = ok
            tested = np.flatnonzero(ok & (cnt >= 4))
            if tested.size:
                is_convex = _convex(
                    cols, fvi, starts[f0 + tested], cnt[tested], newell_vec[tested], length[tested]
                )
                convex[f0 + tested] = is_convex
                concave.append(f0 + tested[~is_convex])
                concave_newell.append(newell_vec[tested[~is_convex]])
            tick(f1 - f0)
    if not concave:
        return valid, convex, np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
    return valid, convex, np.concatenate(concave), np.concatenate(concave_newell, axis=0)


def _fan(starts: IntArray, counts: IntArray) -> tuple[IntArray, IntArray]:
    """Fan triangles (first corner, i, i+1) of polygons `starts`, `counts` (all >= 3).

    Returns corner-index triangles (m, 3) and the position of each one's polygon in the
    given arrays (m,)."""
    n_tri = counts - 2
    owner = np.repeat(np.arange(counts.shape[0], dtype=np.int64), n_tri)
    first = np.zeros(counts.shape[0], dtype=np.int64)
    if counts.shape[0] > 1:
        first[1:] = np.cumsum(n_tri)[:-1]
    k = np.arange(owner.shape[0], dtype=np.int64) - first[owner]
    base = starts[owner]
    tri = np.stack([base, base + k + 1, base + k + 2], axis=1)
    return tri, owner


def _ear_clip(p2: FloatArray) -> list[tuple[int, int, int]]:
    """Ear clipping of one simple polygon given counter-clockwise in 2D, (k, 2).

    Returns k - 2 triangles of local corner indices. A self-intersecting or otherwise
    non-simple polygon may run out of ears; the rest is then fanned, so the count stays
    k - 2 and every corner is used.
    """
    remaining = list(range(p2.shape[0]))
    out: list[tuple[int, int, int]] = []
    span = float(np.max(np.ptp(p2, axis=0))) if p2.size else 0.0
    eps = EAR_CLIP_REL * span * span

    def cross(o: int, a: int, b: int) -> float:
        return float(
            (p2[a, 0] - p2[o, 0]) * (p2[b, 1] - p2[o, 1])
            - (p2[a, 1] - p2[o, 1]) * (p2[b, 0] - p2[o, 0])
        )

    def inside(q: int, a: int, b: int, c: int) -> bool:
        # Closed triangle test: a vertex on an ear's edge blocks it (keeps the result simple).
        return cross(a, b, q) >= -eps and cross(b, c, q) >= -eps and cross(c, a, q) >= -eps

    while len(remaining) > 3:
        k = len(remaining)
        for i in range(k):
            a, b, c = remaining[i - 1], remaining[i], remaining[(i + 1) % k]
            if cross(a, b, c) <= eps:
                continue  # reflex or collinear corner: not an ear
            corners = (p2[a], p2[b], p2[c])
            blocked = any(
                inside(q, a, b, c) and not any(bool(np.array_equal(p2[q], s)) for s in corners)
                for q in remaining
                if q not in (a, b, c)
            )
            if not blocked:
                out.append((a, b, c))
                del remaining[i]
                break
        else:
            break  # no ear: the polygon is not simple
    # Three corners left (done) or no ear found (not simple): fan what remains.
    out.extend((remaining[0], remaining[j], remaining[j + 1]) for j in range(1, len(remaining) - 1))
    return out


def _concave_quads(starts: IntArray, reflex_local: IntArray) -> tuple[IntArray, IntArray]:
    """Split quads along the diagonal through their reflex corner `r`: (r, r+1, r+2) and
    (r, r+2, r+3), corners mod 4."""
    r = reflex_local
    c = [starts + np.mod(r + j, 4) for j in range(4)]
    t0 = np.stack([c[0], c[1], c[2]], axis=1)
    t1 = np.stack([c[0], c[2], c[3]], axis=1)
    tri = np.stack([t0, t1], axis=1).reshape(-1, 3)
    owner = np.repeat(np.arange(starts.shape[0], dtype=np.int64), 2)
    return tri, owner


def triangulate(
    points: npt.ArrayLike, face_vertex_counts: npt.ArrayLike, face_vertex_indices: npt.ArrayLike
) -> tuple[IntArray, IntArray]:
    """Triangulate a polygon mesh.

    Parameters
    ----------
    points : (n_points, 3) float
    face_vertex_counts : (n_faces,) int
    face_vertex_indices : (n_corners,) int
        The topology must be consistent: counts non-negative and adding up to the indices,
        every index in ``[0, n_points)``.

    Returns
    -------
    tri : (m, 3) int64
        Corner indices (into ``face_vertex_indices``) of each triangle, wound like its
        polygon; ``face_vertex_indices[tri]`` gives point indices.
    face : (m,) int64
        The polygon each triangle comes from, in increasing order (a polygon's triangles
        are contiguous).

    Raises
    ------
    ValueError
        The topology is inconsistent.
    """
    pts = np.asarray(points).reshape(-1, 3)  # float32 stays: gathered into float64 columns
    counts = _as_ints(face_vertex_counts)
    fvi = _as_ints(face_vertex_indices)  # int32 as USD stores them: no int64 copy
    if counts.size and int(counts.min()) < 0:
        raise ValueError("a face vertex count is negative")
    total = int(counts.sum(dtype=np.int64))
    if total != fvi.size:
        raise ValueError(
            f"face_vertex_counts add up to {total} corners "
            f"but there are {fvi.size} face_vertex_indices"
        )
    if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= pts.shape[0]):
        raise ValueError("a face vertex index is out of range")
    n_faces = counts.shape[0]
    empty = (np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64))
    if n_faces == 0:
        return empty
    cols = newell.point_columns(pts)
    starts = np.zeros(n_faces, dtype=np.int64)
    if n_faces > 1:
        np.cumsum(counts[:-1], out=starts[1:])
    valid, convex, concave, concave_newell = _polygon_frames(cols, counts, fvi, starts)
    all_triangles = int(counts.min()) == 3 and int(counts.max()) == 3
    if all_triangles and bool(np.all(valid)):  # the mesh's own triangles, in order
        return (
            np.arange(fvi.size, dtype=np.int64).reshape(-1, 3),
            np.arange(n_faces, dtype=np.int64),
        )

    pieces: list[tuple[IntArray, IntArray]] = []
    fan_faces = np.flatnonzero(valid & (convex | (counts == 3)))
    if fan_faces.size:
        tri, owner = _fan(starts[fan_faces], counts[fan_faces].astype(np.int64))
        pieces.append((tri, fan_faces[owner]))
    if concave.size == 0:  # fans only: already in polygon order
        return pieces[0] if pieces else empty

    is_quad = counts[concave] == 4
    quads, quad_newell = concave[is_quad], concave_newell[is_quad]
    if quads.size:
        corner = starts[quads][:, None] + np.arange(4)[None, :]
        q = _corner_rows(cols, fvi[corner])  # (nq, 4, 3)
        e_in = q - np.roll(q, 1, axis=1)
        e_out = np.roll(q, -1, axis=1) - q
        with np.errstate(all="ignore"):
            turn = np.einsum("qkj,qj->qk", _cross(e_in, e_out), quad_newell)
        tri, owner = _concave_quads(starts[quads], np.argmin(turn, axis=1).astype(np.int64))
        pieces.append((tri, quads[owner]))

    big, big_newell = concave[~is_quad], concave_newell[~is_quad]
    big_unit = unit_rows(big_newell).unit
    for f, nrm in zip(big.tolist(), big_unit, strict=True):
        s, k = int(starts[f]), int(counts[f])
        poly = _corner_rows(cols, fvi[s : s + k])
        # An orthonormal (u, v) with u × v = n: the polygon is counter-clockwise in (u, v).
        helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = unit_rows(np.cross(helper, nrm)[None, :]).unit[0]
        v = np.cross(nrm, u)
        rel = poly - poly[0]
        p2 = np.stack([rel @ u, rel @ v], axis=1)
        local = np.array(_ear_clip(p2), dtype=np.int64).reshape(-1, 3)
        pieces.append((local + s, np.full(local.shape[0], f, dtype=np.int64)))

    tri = np.concatenate([p[0] for p in pieces]).astype(np.int64)
    face = np.concatenate([p[1] for p in pieces]).astype(np.int64)
    order = np.argsort(face, kind="stable")
    return tri[order], face[order]


def _as_ints(values: npt.ArrayLike) -> IntArray:
    """A flat integer array, int32 kept as is (other dtypes as int64)."""
    a = np.asarray(values).reshape(-1)
    if a.dtype.kind not in "iu" or a.dtype.itemsize > 8:
        return a.astype(np.int64)
    return a
