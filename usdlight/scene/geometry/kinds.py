"""How authored normals relate to a mesh's geometry: `normals_kind` (flat, averaged, mixed...).

What `usdlight normalize` reports per mesh (docs/model.md): pure numpy on the UsdGeomMesh
layout of `usdlight.scene.geometry.mesh`, run by run of faces so that a million-face mesh
holds no dozen corner-sized temporaries.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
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
    unit_rows_in_runs,
)
from usdlight.tolerances import (
    NORMALS_EXACTLY_SHARED_COS,
    NORMALS_GROUP_QUANTUM,
    NORMALS_KIND_COS_SLACK,
)
from usdlight.vectors import unit_rows

NORMALS_KINDS: Final = ("invalid", "flat", "averaged", "mixed", "custom")
"""What `normals_kind` can answer."""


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
