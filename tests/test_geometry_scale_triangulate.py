"""`triangulate` (triangles kept whole, convexity tested only on polygons of 4 or more
corners, runs of faces) against the implementation before issue 17, kept here verbatim as
the reference, on random meshes: the same triangles in the same order."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.scene.triangulate import triangulate
from usdlight.tolerances import EAR_CLIP_REL, POLYGON_CONVEX_REL
from usdlight.vectors import unit_rows

# --------------------------------------------------------------------------------------------
# the reference: usdlight/scene/triangulate.py at c6aed13


def _ref_cross(a: FloatArray, b: FloatArray) -> FloatArray:
    out = np.zeros(np.broadcast_shapes(a.shape, b.shape), dtype=np.float64)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _ref_polygon_frames(
    pts: FloatArray, counts: IntArray, fvi: IntArray, starts: IntArray
) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray]:
    """Newell normal, its unit direction, validity and convexity of every polygon.

    Returns
    -------
    newell : (n_faces, 3) float64, twice the vector area (`geometry.newell`).
    unit : (n_faces, 3) float64, its direction (zero where it has none).
    valid : (n_faces,) bool, at least 3 corners and an area (`newell.has_area`).
    convex : (n_faces,) bool, no reflex corner (meaningful where valid).
    """
    n_faces = counts.shape[0]
    newell_vec, edge_sq = newell.newell_vectors(newell.point_columns(pts), counts, fvi)
    unit, length, _ = unit_rows(newell_vec)
    valid = (counts >= 3) & newell.has_area(length, edge_sq)
    convex = np.ones(n_faces, dtype=np.bool_)
    if fvi.size == 0:
        return newell_vec, unit, valid, convex
    fid = np.repeat(np.arange(n_faces, dtype=np.int64), counts)
    local = np.arange(fvi.size, dtype=np.int64) - starts[fid]
    size = counts[fid]
    nxt = starts[fid] + np.mod(local + 1, size)
    prv = starts[fid] + np.mod(local - 1, size)
    with np.errstate(all="ignore"):
        corner = pts[fvi]
        rel = corner - corner[starts[fid]]
        e_in = rel - rel[prv]
        e_out = rel[nxt] - rel
        turn = np.einsum("ij,ij->i", _ref_cross(e_in, e_out), newell_vec[fid])
        scale = (
            np.sqrt(np.einsum("ij,ij->i", e_in, e_in) * np.einsum("ij,ij->i", e_out, e_out))
            * length[fid]
        )
        reflex = turn < -POLYGON_CONVEX_REL * scale
    bad = np.zeros(n_faces, dtype=np.bool_)
    np.logical_or.at(bad, fid[reflex], True)
    convex = ~bad
    return newell_vec, unit, valid, convex


def _ref_fan(starts: IntArray, counts: IntArray) -> tuple[IntArray, IntArray]:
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


def _ref_ear_clip(p2: FloatArray) -> list[tuple[int, int, int]]:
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


def _ref_concave_quads(starts: IntArray, reflex_local: IntArray) -> tuple[IntArray, IntArray]:
    """Split quads along the diagonal through their reflex corner `r`: (r, r+1, r+2) and
    (r, r+2, r+3), corners mod 4."""
    r = reflex_local
    c = [starts + np.mod(r + j, 4) for j in range(4)]
    t0 = np.stack([c[0], c[1], c[2]], axis=1)
    t1 = np.stack([c[0], c[2], c[3]], axis=1)
    tri = np.stack([t0, t1], axis=1).reshape(-1, 3)
    owner = np.repeat(np.arange(starts.shape[0], dtype=np.int64), 2)
    return tri, owner


def reference_triangulate(
    points: npt.ArrayLike, face_vertex_counts: npt.ArrayLike, face_vertex_indices: npt.ArrayLike
) -> tuple[IntArray, IntArray]:
    """`usdlight.scene.triangulate.triangulate` before issue 17, verbatim."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(face_vertex_counts, dtype=np.int64).reshape(-1)
    fvi = np.asarray(face_vertex_indices, dtype=np.int64).reshape(-1)
    if counts.size and int(counts.min()) < 0:
        raise ValueError("a face vertex count is negative")
    if int(counts.sum()) != fvi.size:
        raise ValueError(
            f"face_vertex_counts add up to {int(counts.sum())} corners "
            f"but there are {fvi.size} face_vertex_indices"
        )
    if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= pts.shape[0]):
        raise ValueError("a face vertex index is out of range")
    n_faces = counts.shape[0]
    empty = (np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64))
    if n_faces == 0:
        return empty
    starts = np.zeros(n_faces, dtype=np.int64)
    if n_faces > 1:
        starts[1:] = np.cumsum(counts)[:-1]
    newell_vec, unit, valid, convex = _ref_polygon_frames(pts, counts, fvi, starts)

    pieces: list[tuple[IntArray, IntArray]] = []
    fan_faces = np.flatnonzero(valid & (convex | (counts == 3)))
    if fan_faces.size:
        tri, owner = _ref_fan(starts[fan_faces], counts[fan_faces])
        pieces.append((tri, fan_faces[owner]))

    quads = np.flatnonzero(valid & ~convex & (counts == 4))
    if quads.size:
        corner = starts[quads][:, None] + np.arange(4)[None, :]
        q = pts[fvi[corner]]  # (nq, 4, 3)
        e_in = q - np.roll(q, 1, axis=1)
        e_out = np.roll(q, -1, axis=1) - q
        with np.errstate(all="ignore"):
            turn = np.einsum("qkj,qj->qk", _ref_cross(e_in, e_out), newell_vec[quads])
        tri, owner = _ref_concave_quads(starts[quads], np.argmin(turn, axis=1).astype(np.int64))
        pieces.append((tri, quads[owner]))

    for f in np.flatnonzero(valid & ~convex & (counts > 4)):
        s, k = int(starts[f]), int(counts[f])
        poly = pts[fvi[s : s + k]]
        nrm = unit[f]
        # An orthonormal (u, v) with u × v = n: the polygon is counter-clockwise in (u, v).
        helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = unit_rows(np.cross(helper, nrm)[None, :]).unit[0]
        v = np.cross(nrm, u)
        rel = poly - poly[0]
        p2 = np.stack([rel @ u, rel @ v], axis=1)
        local = np.array(_ref_ear_clip(p2), dtype=np.int64).reshape(-1, 3)
        pieces.append((local + s, np.full(local.shape[0], f, dtype=np.int64)))

    if not pieces:
        return empty
    tri = np.concatenate([p[0] for p in pieces]).astype(np.int64)
    face = np.concatenate([p[1] for p in pieces]).astype(np.int64)
    order = np.argsort(face, kind="stable")
    return tri[order], face[order]


# --------------------------------------------------------------------------------------------
# random meshes: triangles, convex and concave quads and polygons, degenerate faces


def _polygon(rng: np.random.Generator, k: int, concave: bool) -> FloatArray:
    """A k-gon around the origin in a random plane; star-shaped (concave) when asked."""
    angle = np.sort(rng.uniform(0.0, 2.0 * np.pi, size=k))
    radius = np.where(np.arange(k) % 2 == 1, 0.3, 1.0) if concave else np.ones(k)
    flat = np.stack([radius * np.cos(angle), radius * np.sin(angle), np.zeros(k)], axis=1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return flat @ q.T + rng.normal(size=3) * 10.0


def _random_mesh(
    rng: np.random.Generator, n_faces: int, sizes: tuple[int, ...]
) -> tuple[FloatArray, IntArray, IntArray]:
    points: list[FloatArray] = []
    counts: list[int] = []
    fvi: list[int] = []
    for _ in range(n_faces):
        k = int(rng.choice(sizes))
        poly = _polygon(rng, k, concave=bool(rng.random() < 0.3))
        if rng.random() < 0.05:  # degenerate: every corner at one place
            poly[:] = poly[0]
        if rng.random() < 0.05:  # fewer than 3 corners
            poly = poly[: int(rng.integers(0, 3))]
        base = sum(p.shape[0] for p in points)
        order = np.arange(poly.shape[0])
        if rng.random() < 0.3:
            order = order[::-1]  # the other winding
        points.append(poly)
        counts.append(poly.shape[0])
        fvi += list(base + order)
    pts = np.concatenate(points) if points else np.zeros((0, 3))
    dtype = rng.choice([np.float32, np.float64])
    return pts.astype(dtype), np.array(counts, np.int32), np.array(fvi, np.int32)


def _same(args: tuple[FloatArray, IntArray, IntArray]) -> None:
    tri, face = triangulate(*args)
    ref_tri, ref_face = reference_triangulate(*args)
    assert tri.dtype == np.int64
    assert face.dtype == np.int64
    assert np.array_equal(tri, ref_tri)
    assert np.array_equal(face, ref_face)


@pytest.mark.parametrize(
    "sizes", [(3,), (4,), (3, 4), (5, 6, 7), (3, 4, 5, 8, 12)], ids=lambda s: "-".join(map(str, s))
)
@pytest.mark.parametrize("seed", range(4))
def test_triangulate_is_the_reference(sizes: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    _same(_random_mesh(rng, int(rng.integers(1, 120)), sizes))


def test_triangulate_in_runs_is_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """Runs of a few corners (a big mesh's) give the same triangles."""
    import usdlight.scene.triangulate as module

    monkeypatch.setattr(module, "_RUN_CORNERS", 10)
    rng = np.random.default_rng(9)
    for sizes in [(3,), (3, 4), (3, 4, 5, 9)]:
        _same(_random_mesh(rng, 200, sizes))


def test_an_all_triangle_mesh_is_its_own_triangles() -> None:
    """Checked by hand: every triangle kept, in order, as its three corners."""
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(30, 3))
    fvi = rng.permutation(np.tile(np.arange(30), 2))[:30].astype(np.int32)
    fvi = np.concatenate([fvi[:27], [0, 1, 2]]).astype(np.int32)
    counts = np.full(10, 3, np.int32)
    tri, face = triangulate(pts, counts, fvi)
    valid = [i for i in range(10) if len({*fvi[3 * i : 3 * i + 3]}) == 3]
    assert face.tolist() == valid
    assert tri.tolist() == [[3 * i, 3 * i + 1, 3 * i + 2] for i in valid]
    _same((pts, counts, fvi))


def test_bad_topology_is_refused() -> None:
    pts = np.zeros((3, 3))
    with pytest.raises(ValueError, match="add up"):
        triangulate(pts, [3], [0, 1])
    with pytest.raises(ValueError, match="out of range"):
        triangulate(pts, [3], [0, 1, 3])
    with pytest.raises(ValueError, match="negative"):
        triangulate(pts, [-1], [])
