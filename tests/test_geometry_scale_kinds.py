"""`normals_kind` / `normals_kinds` (batched, per-point) against the implementation before
issue 17, kept here verbatim as the reference, on random meshes of every kind."""

from __future__ import annotations

from typing import Final

import numpy as np
import pytest

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.scene.geometry.kinds import NormalsInput, normals_kind, normals_kinds
from usdlight.scene.geometry.mesh import (
    WEIGHTINGS,
    _as_counts,
    _as_indices,
    _average_of,
    _corner_angles,
    _corner_topology,
    _corner_weights,
    _group_average,
    _rowdot,
    _segment_sum,
    _topology_ok,
    expand_to_corners,
    face_chunks,
    face_normals,
    unit_rows_in_runs,
    vertex_average_normals,
)
from usdlight.tolerances import (
    NORMALS_EXACTLY_SHARED_COS,
    NORMALS_GROUP_QUANTUM,
    NORMALS_KIND_COS_SLACK,
)
from usdlight.vectors import unit_rows

# --------------------------------------------------------------------------------------------
# the reference: usdlight/scene/geometry/kinds.py at c6aed13


def reference_normals_kind(
    points: FloatArray,
    face_vertex_counts: IntArray,
    face_vertex_indices: IntArray,
    normals: FloatArray,
    interpolation: str,
    indices: IntArray | None,
    angle_tol_deg: float = 1.0,
    left_handed: bool = False,
) -> str:
    """The implementation before issue 17, verbatim (one mesh at a time)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        return "invalid"
    n_points = pts.shape[0]
    counts = _as_counts(face_vertex_counts)
    fvi = _as_indices(face_vertex_indices)
    if not _topology_ok(counts, fvi, n_points):
        return "invalid"
    authored = np.asarray(normals)  # float64 run by run in unit_rows_in_runs
    if authored.dtype.kind != "f":
        authored = authored.astype(np.float64)
    if authored.ndim == 1 and authored.shape[0] == 3:
        authored = authored.reshape(1, 3)
    if authored.ndim != 2 or authored.shape[1] != 3:
        return "invalid"
    unit, _, ok = unit_rows_in_runs(authored)
    if not bool(np.all(ok)):
        return "invalid"
    corner_all = expand_to_corners(unit, interpolation, indices, counts, fvi, n_points, copy=False)
    if corner_all is None:
        return "invalid"

    cos_tol = float(np.cos(np.radians(max(float(angle_tol_deg), 0.0)))) - NORMALS_KIND_COS_SLACK
    found = _flat_or_averaged(pts, counts, fvi, corner_all, cos_tol, left_handed)
    if found is not None:
        return found
    return _mixed_or_custom(pts, counts, fvi, corner_all, cos_tol, left_handed)


_RUN_CORNERS: Final = 1 << 18
"""Corners `_flat_or_averaged` takes at once: no slower than runs of 2^20 on a big mesh, with
less memory."""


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
    cols = newell.point_columns(pts)
    chunks = face_chunks(counts, _RUN_CORNERS)
    alive_all = np.zeros(counts.shape[0], dtype=np.bool_)
    normal_sum = np.zeros((n_points, 3), dtype=np.float64)  # of the corners' normals
    average_sum = {w: np.zeros((n_points, 3), dtype=np.float64) for w in WEIGHTINGS}
    weight_sum = {w: np.zeros(n_points, dtype=np.float64) for w in WEIGHTINGS}
    used = np.zeros(n_points, dtype=np.bool_)
    flat = planar = True
    first_live: FloatArray | None = None

    for f0, f1, c0, c1 in chunks:
        fid, _, nxt, prv = _corner_topology(counts[f0:f1])
        geometric, areas, _ = newell.face_normals(cols, counts[f0:f1], fvi[c0:c1])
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
    v_normal, _, v_ok = unit_rows(normal_sum)
    shared = exactly_shared = bool(np.all(v_ok[used]))
    for f0, f1, c0, c1 in chunks:
        if not shared:
            break
        keep = np.repeat(alive_all[f0:f1], counts[f0:f1])
        agreement = _rowdot(corner_all[c0:c1][keep], v_normal[fvi[c0:c1][keep]])
        shared = bool(np.all(agreement >= cos_tol))
        exactly_shared = exactly_shared and bool(np.all(agreement >= NORMALS_EXACTLY_SHARED_COS))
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
    fid_all, _, nxt, prv = _corner_topology(counts)
    geometric, areas, _ = newell.face_normals(newell.point_columns(pts), counts, fvi)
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
    quantized = np.round(c_normal * NORMALS_GROUP_QUANTUM).astype(np.int64)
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
    g_normal, _, g_ok = unit_rows(_segment_sum(group, c_normal, n_groups))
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


# --------------------------------------------------------------------------------------------
# random meshes with normals of every kind


def _surface(rng: np.random.Generator) -> tuple[FloatArray, IntArray, IntArray]:
    """A random height field of quads, some split into triangles, some faces degenerate."""
    nx, ny = int(rng.integers(1, 6)), int(rng.integers(1, 6))
    x, y = np.meshgrid(np.arange(nx + 1, dtype=np.float64), np.arange(ny + 1, dtype=np.float64))
    bumpy = float(rng.choice([0.0, 0.0, 0.3, 1.0]))  # 0: planar
    z = bumpy * rng.normal(size=x.shape)
    points = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    row = nx + 1
    counts: list[int] = []
    fvi: list[int] = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = j * row + i, j * row + i + 1, (j + 1) * row + i + 1, (j + 1) * row + i
            if rng.random() < 0.5:
                counts.append(4)
                fvi += [a, b, c, d]
            else:
                counts += [3, 3]
                fvi += [a, b, c, a, c, d]
    if rng.random() < 0.2:  # a degenerate face (a repeated point)
        counts.append(3)
        fvi += [0, 0, 1]
    if rng.random() < 0.5:  # points in no useful order
        order = rng.permutation(points.shape[0])
        points, fvi = points[order], list(np.argsort(order)[fvi])
    dtype = rng.choice([np.float32, np.float64])
    return points.astype(dtype), np.array(counts, np.int32), np.array(fvi, np.int32)


def _normals(
    rng: np.random.Generator, pts: FloatArray, counts: IntArray, fvi: IntArray, left: bool
) -> tuple[np.ndarray, str, IntArray | None]:
    n_points = pts.shape[0]
    fn, areas = face_normals(pts, counts, fvi)
    if left:
        fn = -fn
    fid = np.repeat(np.arange(counts.shape[0]), counts)
    choice = rng.integers(0, 12)
    if choice == 0:  # faceted, face normals to every corner
        return fn[fid], "faceVarying", None
    if choice == 1:  # uniform
        return fn, "uniform", None
    if choice == 2:
        return np.array([[0.0, 0.0, -1.0 if left else 1.0]]), "constant", None
    if choice in (3, 4, 5):  # smooth, one of the standard averages
        w = WEIGHTINGS[choice - 3]
        v = vertex_average_normals(fn, areas, counts, fvi, pts, n_points, w)
        v[np.all(v == 0.0, axis=1)] = [0.0, 0.0, 1.0]  # unused points still need a normal
        if rng.random() < 0.5:
            return v[fvi], "faceVarying", None
        return v, "vertex", None
    if choice == 6:  # hard edge: two smooth halves
        centre = pts[fvi].astype(np.float64)[:, 0]
        side = np.bincount(fid, weights=centre) / np.maximum(counts, 1) < np.median(centre)
        out = np.zeros((fvi.shape[0], 3))
        for s in (False, True):
            faces = side == s
            if not faces.any():
                continue
            sub_c = counts[faces]
            sub_f = fvi[np.repeat(faces, counts)]
            v = vertex_average_normals(fn[faces], areas[faces], sub_c, sub_f, pts, n_points, "area")
            out[np.repeat(faces, counts)] = v[sub_f]
        out[np.all(out == 0.0, axis=1)] = [0.0, 0.0, 1.0]
        return out, "faceVarying", None
    if choice == 7:  # indexed faceVarying: face normals through indices
        return fn, "faceVarying", fid
    if choice == 8:  # random directions
        return rng.normal(size=(n_points, 3)), "vertex", None
    if choice == 9:  # an invalid normal
        v = rng.normal(size=(fvi.shape[0], 3))
        v[int(rng.integers(0, v.shape[0]))] = rng.choice([0.0, np.nan])
        return v, "faceVarying", None
    if choice == 10:  # a wrong count or index
        if rng.random() < 0.5:
            return rng.normal(size=(n_points + 1, 3)), "vertex", None
        return fn, "uniform", np.full(counts.shape[0], counts.shape[0] + 2)
    # smooth, slightly perturbed: within or beyond the tolerance
    v = vertex_average_normals(fn, areas, counts, fvi, pts, n_points, "area")
    v[np.all(v == 0.0, axis=1)] = [0.0, 0.0, 1.0]
    return v + rng.normal(scale=float(rng.choice([1e-4, 0.05])), size=v.shape), "vertex", None


def _random_items(seed: int, n: int) -> list[NormalsInput]:
    rng = np.random.default_rng(seed)
    items = []
    for _ in range(n):
        pts, counts, fvi = _surface(rng)
        left = bool(rng.random() < 0.25)
        values, interpolation, indices = _normals(rng, pts, counts, fvi, left)
        values = values.astype(rng.choice([np.float32, np.float64]))
        items.append(NormalsInput(pts, counts, fvi, values, interpolation, indices, left))
    return items


def _reference(item: NormalsInput, angle_tol_deg: float = 1.0) -> str:
    return reference_normals_kind(
        item.points, item.face_vertex_counts, item.face_vertex_indices, item.normals,
        item.interpolation, item.indices, angle_tol_deg, item.left_handed,
    )  # fmt: skip


@pytest.mark.parametrize("seed", range(6))
def test_batched_kinds_are_the_reference_kinds(seed: int) -> None:
    items = _random_items(seed, 120)
    expected = [_reference(item) for item in items]
    assert set(expected) >= {"flat", "averaged", "mixed", "custom", "invalid"}
    assert normals_kinds(items) == expected
    for item, kind in zip(items[:40], expected, strict=False):  # one mesh at a time
        assert normals_kind(*item[:6], left_handed=item.left_handed) == kind


def test_batched_kinds_at_zero_and_wide_tolerance() -> None:
    items = _random_items(11, 60)
    for tol in (0.0, 10.0):
        assert normals_kinds(items, tol) == [_reference(item, tol) for item in items]


def test_big_mesh_in_runs_is_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """A mesh read in runs of a few corners (the per-point pass of a big mesh) answers as
    the reference does, for each kind."""
    import usdlight.scene.geometry.kinds as kinds

    items = _random_items(7, 80)
    expected = [_reference(item) for item in items]
    monkeypatch.setattr(kinds, "_RUN_CORNERS", 7)
    for item, kind in zip(items, expected, strict=True):
        assert normals_kind(*item[:6], left_handed=item.left_handed) == kind


def test_faceted_fine_curve_is_flat_not_averaged() -> None:
    """Face normals copied to the corners of a finely bent strip (0.5 degrees between
    neighbours, 20 in all): within tolerance of each point's average too, but not one
    normal per point, so ``flat`` (checked by hand), alone and in a batch."""
    n = 40
    angle = np.radians(0.5) * np.arange(n + 1)
    x, z = np.cumsum(np.cos(angle)), np.cumsum(np.sin(angle))
    points = np.array([[xi, y, zi] for xi, zi in zip(x, z, strict=True) for y in (0.0, 1.0)])
    fvi = np.array([[2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1] for i in range(n)]).reshape(-1)
    counts = np.full(n, 4)
    fn, _ = face_normals(points, counts, fvi)
    item = NormalsInput(points, counts, fvi, np.repeat(fn, 4, axis=0), "faceVarying", None)
    assert _reference(item) == "flat"
    assert normals_kind(*item[:6]) == "flat"
    assert normals_kinds([item, *_random_items(3, 5), item])[::6] == ["flat", "flat"]


def test_bad_topology_in_a_batch_is_invalid_alone() -> None:
    """Meshes whose indices leave their points, or whose counts do not add up, answer
    ``invalid`` (as the reference does) without changing their batch-mates' answers."""
    items = _random_items(21, 12)
    good = items[0]
    outside = good._replace(face_vertex_indices=good.face_vertex_indices + good.points.shape[0])
    short = good._replace(face_vertex_counts=good.face_vertex_counts[:-1])
    negative = good._replace(face_vertex_counts=-good.face_vertex_counts)
    batch = [*items[:4], outside, *items[4:8], short, negative, *items[8:]]
    expected = [_reference(item) for item in batch]
    assert expected[4] == expected[9] == expected[10] == "invalid"
    assert normals_kinds(batch) == expected
