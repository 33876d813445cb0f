"""How authored normals relate to a mesh's geometry: `normals_kind` (flat, averaged, mixed...).

What `usdlight normalize` reports per mesh (docs/model.md): pure numpy on the UsdGeomMesh
layout of `usdlight.scene.geometry.mesh`. One implementation classifies a *batch* of meshes
at once, every decision kept per member:

* a big mesh is a batch of one, read run by run of faces so that a million-face mesh holds
  no corner-sized temporary: per point it keeps only the sums the averages need (a per-point
  pass, no sort), and vertex-interpolated normals are never expanded to corners;
* small meshes are stacked (`batches`) so that each numpy call runs once over a hundred of
  them instead of once per mesh (`normals_kinds`).

The standard averages are tried one weighting at a time (area, unweighted, angle), each only
while some point is not yet matched: normals authored as one of them cost one pass, and the
corner angles (the dearest weighting) are computed only when needed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.scene.geometry.batches import MeshBatch, batch_meshes, batches, checked_batch
from usdlight.scene.geometry.mesh import (
    _ROWS,
    WEIGHTINGS,
    _average_of,
    _corner_angles,
    _corner_topology,
    _corner_weights,
    _group_average,
    _rowdot,
    _segment_sum,
    expected_count,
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

_TRY_ORDER: Final = ("area", "unweighted", "angle")
"""The order the standard averages are tried in: area-weighted first (what most tools
author), the angle-weighted last (its corner angles are the dearest to compute). The answer
does not depend on the order: a point matches when any weighting does."""


class NormalsInput(NamedTuple):
    """One mesh and its authored normals, as `normals_kind` takes them."""

    points: FloatArray
    face_vertex_counts: IntArray
    face_vertex_indices: IntArray
    normals: npt.NDArray[np.generic]
    interpolation: str
    indices: IntArray | None
    left_handed: bool = False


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
    item = NormalsInput(
        points, face_vertex_counts, face_vertex_indices, normals, interpolation, indices,
        left_handed,
    )  # fmt: skip
    return normals_kinds([item], angle_tol_deg)[0]


def normals_kinds(
    items: Sequence[NormalsInput],
    angle_tol_deg: float = 1.0,
    tick: Callable[[int], None] | None = None,
) -> list[str]:
    """`normals_kind` of every mesh of `items`, in order: the same answers, with small
    meshes classified together in batches (`usdlight.scene.geometry.batches`). `tick(k)`,
    when given, is called as each batch of k meshes is done (`usdlight.progress`)."""
    cos_tol = float(np.cos(np.radians(max(float(angle_tol_deg), 0.0)))) - NORMALS_KIND_COS_SLACK
    out = ["invalid"] * len(items)
    ready: dict[str, list[tuple[int, _Member]]] = {}
    for i, item in enumerate(items):
        member = _member(item)
        if member is not None:
            ready.setdefault(_MODE[member.interpolation], []).append((i, member))
    for mode, members in ready.items():  # one interpolation per batch: one normals layout
        for run in batches([m for _, m in members]):
            group = [members[k] for k in run]
            if len(group) == 1:
                (_, one), stacked = group[0], None
                good = [_topology_ok(one)]
            else:
                stacked, ok = checked_batch([m for _, m in group], with_normals=False)
                good = [bool(g) for g in ok]
            valid = [g for g, keep in zip(group, good, strict=True) if keep]
            if valid:
                kinds = _classify_batch([m for _, m in valid], mode, cos_tol, stacked)
                for (i, _), kind in zip(valid, kinds, strict=True):
                    out[i] = kind
            if tick is not None:
                tick(len(group))
    return out


_MODE: Final = {
    "constant": "member",
    "uniform": "face",
    "varying": "point",
    "vertex": "point",
    "faceVarying": "corner",
}
"""What one authored normal (after its indices) belongs to, per interpolation."""


@dataclass(frozen=True)
class _Member:
    """A mesh whose normals' layout passed `_member`'s checks (its topology and the
    normals' values are checked with its batch's: finite, non-zero)."""

    points: FloatArray
    face_vertex_counts: IntArray
    face_vertex_indices: IntArray
    normals: FloatArray
    """(n, 3) float, as authored (before the indices)."""
    interpolation: str
    indices: IntArray | None
    left_handed: bool


def _member(item: NormalsInput) -> _Member | None:
    """`item` ready to classify, or None when its answer is ``invalid`` whatever the normals'
    values (shapes, counts, indices out of range). The topology is checked with the batch's
    (`_topology_ok`, `checked_batch`): in one vectorised pass for many small meshes."""
    pts = np.asarray(item.points)
    if pts.ndim != 2 or pts.shape[1] != 3:
        return None
    if pts.dtype.kind not in "fiu":
        pts = pts.astype(np.float64)
    counts = np.asarray(item.face_vertex_counts).reshape(-1)
    fvi = np.asarray(item.face_vertex_indices).reshape(-1)
    if counts.dtype.kind not in "iu" or fvi.dtype.kind not in "iu":
        counts, fvi = counts.astype(np.int64), fvi.astype(np.int64)
    n_points = pts.shape[0]
    authored = np.asarray(item.normals)
    if authored.dtype.kind != "f":
        authored = authored.astype(np.float64)
    if authored.ndim == 1 and authored.shape[0] == 3:
        authored = authored.reshape(1, 3)
    if authored.ndim != 2 or authored.shape[1] != 3:
        return None
    if item.interpolation not in _MODE:
        return None
    idx = None
    n_values = authored.shape[0]
    if item.indices is not None:
        idx = np.asarray(item.indices).reshape(-1)
        if idx.dtype.kind not in "iu":
            idx = idx.astype(np.int64)
        if idx.size and (int(idx.min()) < 0 or int(idx.max()) >= authored.shape[0]):
            return None
        n_values = idx.shape[0]
    required = expected_count(item.interpolation, n_points, counts.shape[0], fvi.shape[0])
    if n_values != required:
        return None
    return _Member(pts, counts, fvi, authored, item.interpolation, idx, bool(item.left_handed))


def _topology_ok(member: _Member) -> bool:
    """Whether a member's counts and indices describe a mesh over its points."""
    counts, fvi = member.face_vertex_counts, member.face_vertex_indices
    if counts.size and int(counts.min()) < 0:
        return False
    if int(counts.sum(dtype=np.int64)) != fvi.shape[0]:
        return False
    return not (fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= member.points.shape[0]))


def _runs(counts: IntArray) -> list[tuple[int, int, int, int]]:
    """`face_chunks(counts, _RUN_CORNERS)`; for faces of one size (a triangle mesh) the
    same runs by arithmetic, without its corner-offset arrays (two of the mesh's size)."""
    n_faces = counts.shape[0]
    k = int(counts[0]) if n_faces else 0
    if k <= 0 or k > _RUN_CORNERS or int(counts.min()) != k or int(counts.max()) != k:
        return face_chunks(counts, _RUN_CORNERS)
    step = _RUN_CORNERS // k
    return [(f0, min(f0 + step, n_faces), f0 * k, min(f0 + step, n_faces) * k)
            for f0 in range(0, n_faces, step)]  # fmt: skip


def _all_have_direction(values: FloatArray) -> bool:
    """Whether every row is finite and not zero: where `usdlight.vectors.unit_rows` says ok
    (its rows without a direction are exactly those), checked in the values' own dtype."""
    for r0 in range(0, values.shape[0], _ROWS):
        part = values[r0 : r0 + _ROWS]
        if not bool(np.isfinite(part).all()):
            return False
        if bool(np.any((part[:, 0] == 0) & (part[:, 1] == 0) & (part[:, 2] == 0))):
            return False  # (column by column: an any over each row's 3 values is slow)
    return True


def _rows(a: FloatArray, at: IntArray) -> FloatArray:
    """The rows `at` of `a`: np.take along the rows, the same values as `a[at]` several
    times faster for (n, 3) rows (fancy indexing takes a slow path for row copies)."""
    out: FloatArray = np.take(a, at, axis=0)
    return out


_RUN_CORNERS: Final = 1 << 18
"""Corners a batch of one big mesh is read in at once: no slower than runs of 2^20 on a big
mesh, with less memory."""


_WINDOW_SLACK: Final = 4
"""A run adds into the window of points it touches when the window is at most this many times
the run's corners (a point-ordered mesh), else into its distinct points (found by a sort)."""


class _PointSums:
    """Per-point sums accumulated run by run. A run adds into the window of points it
    touches; when that window is much wider than the run (points in no useful order), into
    the run's distinct points only, so that no run costs more than its own size."""

    def __init__(self, points: IntArray, n_points: int | None = None) -> None:
        self.where: slice | IntArray
        if n_points is not None:  # a whole batch of small meshes: every point is in range
            self.at, self.size, self.where = points, n_points, slice(0, n_points)
            return
        lo, hi = int(points.min()), int(points.max()) + 1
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

    def add_columns(
        self, total: FloatArray, per_face: Sequence[FloatArray], face: IntArray
    ) -> None:
        """total[point, j] += per_face[j][face] summed over the run's corners (`per_face`:
        one contiguous column per component, `face`: the face of each corner): the sums
        `add` makes of the gathered rows, without gathering rows."""
        for j, column in enumerate(per_face):
            weights = np.take(column, face)
            total[self.where, j] += np.bincount(self.at, weights=weights, minlength=self.size)


class _Batch:
    """The members of one batch stacked, their unit normals, and per-member bookkeeping.

    With one member, `face_member` and the other per-element member arrays are None: a big
    mesh pays nothing for being a batch."""

    def __init__(self, members: Sequence[_Member], mode: str, stacked: MeshBatch | None) -> None:
        self.m = len(members)
        self.mode = mode
        if self.m == 1:
            (one,) = members
            self.points = one.points
            self.counts = one.face_vertex_counts  # as authored, like the indices
            self.fvi = one.face_vertex_indices  # as authored: int32 is gathered as is
            self.point_offsets = np.array([0, one.points.shape[0]], dtype=np.int64)
            self.face_offsets = np.array([0, self.counts.shape[0]], dtype=np.int64)
            self.corner_offsets = np.array([0, self.fvi.shape[0]], dtype=np.int64)
            authored = [one.normals]
        else:
            if stacked is None:
                stacked = batch_meshes(members, with_normals=False)
            self.points = stacked.points
            self.counts = stacked.face_counts
            self.fvi = stacked.face_indices
            self.point_offsets = stacked.point_offsets
            self.face_offsets = stacked.face_offsets
            self.corner_offsets = stacked.corner_offsets
            authored = [m.normals for m in members]
        self.cols = newell.point_columns(self.points)
        self.n_points = int(self.point_offsets[-1])
        # any authored normal non-finite or zero-length (used or not): invalid
        self.table: FloatArray | None
        if self.m == 1:
            # a big mesh's unit normals are made run by run where needed (`rows_of`,
            # `span_of`), never held whole: a float64 copy of 4M corners' normals is 288 MB
            self.authored, self.indices = members[0].normals, members[0].indices
            self.invalid = np.array([not _all_have_direction(self.authored)])
            self.table = None
        else:
            sizes = [a.shape[0] for a in authored]
            unit, _, ok = unit_rows_in_runs(np.concatenate(authored, axis=0))
            self.invalid = self._count_by(ok.shape[0], ~ok, sizes) > 0
            self.table = self._indexed(unit, sizes, members)
        self.sign = None
        if any(m.left_handed for m in members):
            self.sign = np.array([-1.0 if m.left_handed else 1.0 for m in members])
        if self.m == 1:
            self.face_member = self.point_member = None
        else:
            self.face_member = np.repeat(
                np.arange(self.m, dtype=np.int64), [m.face_vertex_counts.shape[0] for m in members]
            )
            self.point_member = np.repeat(
                np.arange(self.m, dtype=np.int64), np.diff(self.point_offsets)
            )

    def _count_by(self, n: int, mask: BoolArray, sizes: Sequence[int]) -> IntArray:
        """Per member, how many of `mask` (over elements stacked member by member, `sizes`
        each) are True."""
        if self.m == 1:
            return np.array([int(np.count_nonzero(mask))], dtype=np.int64)
        owner = np.repeat(np.arange(self.m, dtype=np.int64), sizes)
        return np.bincount(owner[mask], minlength=self.m)

    def _indexed(
        self, unit: FloatArray, sizes: Sequence[int], members: Sequence[_Member]
    ) -> FloatArray:
        """The unit normals after each member's indices, stacked: one row per element of the
        mode (point, face, corner, or member)."""
        if all(m.indices is None for m in members):
            return unit
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        parts = [
            unit[starts[k] : starts[k + 1]] if m.indices is None
            else _rows(unit[starts[k] : starts[k + 1]], m.indices)
            for k, m in enumerate(members)
        ]  # fmt: skip
        return parts[0] if self.m == 1 else np.concatenate(parts, axis=0)

    def count_in(self, mask: BoolArray, offsets: IntArray) -> IntArray:
        """Per member, how many of `mask` are True, `mask` being over all the batch's
        elements whose member offsets are `offsets` (faces, corners or points, uncompacted):
        a sum over each member's contiguous range, no member lookup."""
        if self.m == 1:
            return np.array([int(np.count_nonzero(mask))], dtype=np.int64)
        out = np.zeros(self.m, dtype=np.int64)
        nonempty = offsets[1:] > offsets[:-1]  # reduceat gives an empty range its start's value
        if mask.shape[0] and bool(np.any(nonempty)):
            out[nonempty] = np.add.reduceat(mask.astype(np.int64), offsets[:-1][nonempty])
        return out

    def count(self, mask: BoolArray, owner: IntArray | None) -> IntArray:
        """Per member, how many of `mask` are True, `owner` (None: the only member) giving
        the member of each element."""
        if owner is None:
            return np.array([int(np.count_nonzero(mask))], dtype=np.int64)
        return np.bincount(owner[mask], minlength=self.m)

    def rows_of(self, elements: IntArray) -> FloatArray:
        """The unit normals of `elements` (points, faces, corners or members, as the mode
        has them, after the normals' indices)."""
        if self.table is not None:
            return _rows(self.table, elements)
        at = elements if self.indices is None else np.take(self.indices, elements)
        return unit_rows(_rows(self.authored, at)).unit

    def span_of(self, e0: int, e1: int) -> FloatArray:
        """The unit normals of elements e0:e1 (see `rows_of`)."""
        if self.table is not None:
            return self.table[e0:e1]
        if self.indices is None:
            return unit_rows(self.authored[e0:e1]).unit
        return unit_rows(_rows(self.authored, self.indices[e0:e1])).unit

    def point_normals(self, sums: _PointSums, points: IntArray) -> FloatArray:
        """The unit normals of `points` (a run's corners' points, `sums` made from them),
        for normals one per point: each point of the run is made unit once."""
        if self.table is not None:
            return _rows(self.table, points)
        if isinstance(sums.where, slice):
            rows = self.span_of(int(sums.where.start), int(sums.where.stop))
        else:
            rows = self.rows_of(sums.where)
        return _rows(rows, sums.at)

    def corner_normals(self, f0: int, c0: int, c1: int, fid: IntArray, fvi: IntArray) -> FloatArray:
        """The unit normal of corners c0:c1 (faces from f0; `fid` local to the run)."""
        if self.mode == "point":
            return self.rows_of(fvi)
        if self.mode == "corner":
            return self.span_of(c0, c1)
        if self.mode == "face":
            return _rows(self.span_of(f0, f0 + int(fid[-1]) + 1 if fid.size else f0), fid)
        if self.face_member is None:  # constant, one member
            return np.broadcast_to(self.span_of(0, 1)[0], (c1 - c0, 3))
        return self.rows_of(self.face_member[fid + f0])

    def runs(self) -> list[tuple[int, int, int, int]]:
        """Runs of faces: a big mesh in runs of `_RUN_CORNERS`, a batch of small ones whole."""
        if self.m == 1:
            return _runs(self.counts)
        n_faces, n_corners = self.counts.shape[0], self.fvi.shape[0]
        return [(0, n_faces, 0, n_corners)] if n_faces else []

    def oriented(self, geometric: FloatArray, f0: int, f1: int) -> FloatArray:
        """The faces' geometric normals, negated for left-handed members."""
        if self.sign is None:
            return geometric
        owner = (
            np.zeros(f1 - f0, dtype=np.int64)
            if self.face_member is None
            else self.face_member[f0:f1]
        )
        flipped: FloatArray = geometric * self.sign[owner][:, None]
        return flipped


def _classify_batch(
    members: Sequence[_Member], mode: str, cos_tol: float, stacked: MeshBatch | None = None
) -> list[str]:
    """`normals_kind` of each member of a batch (members of one interpolation `mode`, of a
    consistent topology; `stacked`: their `batch_meshes`, when already made)."""
    b = _Batch(members, mode, stacked)
    kinds = np.array(["invalid" if bad else "" for bad in b.invalid], dtype=object)
    pending = ~b.invalid
    if bool(np.any(pending)):
        flat_or_averaged = _FlatOrAveraged(b, cos_tol)
        for k in np.flatnonzero(pending):
            kinds[k] = flat_or_averaged.kinds[k]
        rest = pending & (kinds == "")
        if bool(np.any(rest)):
            found = _mixed_or_custom(b, rest, cos_tol)
            kinds[rest] = found[rest]
    return [str(k) for k in kinds]


def _stacked_points(b: _Batch) -> FloatArray:
    """The batch's points as (n, 3) float64 (for the corner angles), from the columns."""
    return np.stack(b.cols, axis=1)


class _FlatOrAveraged:
    """Which members are ``flat``, ``averaged`` or ``custom`` for want of a live face
    (`kinds`, "" for the others: ``mixed`` or ``custom``, see `_mixed_or_custom`).

    Run by run of faces, keeping per point only the sums the averages need, and per face
    whether it is live: no corner-sized array is made."""

    def __init__(self, b: _Batch, cos_tol: float) -> None:
        self.b, self.cos_tol = b, cos_tol
        m, n_points = b.m, b.n_points
        self.alive = np.zeros(b.counts.shape[0], dtype=np.bool_)
        flat_fail = np.zeros(m, dtype=np.int64)
        planar_fail = np.zeros(m, dtype=np.int64)
        first = np.zeros((m, 3), dtype=np.float64)
        has_live = np.zeros(m, dtype=np.bool_)
        per_point = b.mode == "point"  # every corner of a point has the point's normal
        normal_sum = None if per_point else np.zeros((n_points, 3), dtype=np.float64)
        area_sum = np.zeros((n_points, 3), dtype=np.float64)
        area_total = np.zeros(n_points, dtype=np.float64)
        one = b.face_member is None
        # A big mesh with one normal per point that is not planar is flat only if it is not
        # averaged (the answer's order): once it is known not planar, its flat test waits
        # for the averages (`_flat_from`), which usually make it unnecessary.
        deferred: int | None = None
        runs = b.runs()
        for run, (f0, f1, c0, c1) in enumerate(runs):
            cnt, idx = b.counts[f0:f1], b.fvi[c0:c1]
            geometric, areas, _ = newell.face_normals(b.cols, cnt, idx)
            alive = self.alive[f0:f1]
            alive[...] = areas > 0.0
            n_live = int(np.count_nonzero(alive))
            if n_live == 0:
                continue
            fid = np.repeat(np.arange(f1 - f0, dtype=np.int64), cnt)
            oriented = b.oriented(geometric, f0, f1)
            # every face live, the whole batch in one run (the usual case): members' faces and
            # corners are the batch's own contiguous ranges, counted without member lookups
            whole = n_live == f1 - f0 and b.m > 1
            check_flat = not (one and flat_fail[0])
            if check_flat and one and per_point and planar_fail[0]:
                check_flat = False
                deferred = run if deferred is None else deferred
            c_normal: FloatArray | None = None
            if n_live == f1 - f0:
                c_face, c_vertex = fid, idx
            else:
                keep = alive[fid]
                c_face, c_vertex = fid[keep], idx[keep]
            sums = _PointSums(c_vertex, b.n_points if b.m > 1 else None)
            if check_flat or normal_sum is not None:
                if per_point:  # the run's points' normals, made unit once each
                    c_normal = b.point_normals(sums, c_vertex)
                elif n_live == f1 - f0:
                    c_normal = b.corner_normals(f0, c0, c1, fid, idx)
                else:
                    c_normal = b.corner_normals(f0, c0, c1, fid, idx)[keep]
            f_owner = None if b.face_member is None else b.face_member[f0:f1]
            # flat: every corner carries its face's normal
            if check_flat and c_normal is not None:
                off = _rowdot(c_normal, _rows(oriented, c_face)) < cos_tol
                if whole:
                    flat_fail += b.count_in(off, b.corner_offsets)
                else:
                    flat_fail += b.count(off, None if f_owner is None else f_owner[c_face])
            # planar: every live face's normal is its member's first live face's
            live = np.flatnonzero(alive)
            l_owner = None if f_owner is None else f_owner[live]
            live_normals = oriented if whole else _rows(oriented, live)
            if l_owner is None:
                if not has_live[0]:
                    first[0], has_live[0] = live_normals[0], True
                reference = np.broadcast_to(first[0], live_normals.shape)
            else:
                starts = np.flatnonzero(np.concatenate([[True], l_owner[1:] != l_owner[:-1]]))
                owners = l_owner[starts]
                new = ~has_live[owners]
                first[owners[new]] = live_normals[starts[new]]
                has_live[owners] = True
                reference = _rows(first, l_owner)
            if not (one and planar_fail[0]):
                off = _rowdot(live_normals, reference) < cos_tol
                if whole:
                    planar_fail += b.count_in(off, b.face_offsets)
                else:
                    planar_fail += b.count(off, l_owner)
            if normal_sum is not None and c_normal is not None:
                sums.add(normal_sum, c_normal)
            # the area-weighted sum: each corner adds its face's normal times the face's area
            # (the product made once per face: the same numbers as per corner)
            sums.add_columns(area_sum, [oriented[:, j] * areas for j in range(3)], c_face)
            sums.add(area_total, np.take(np.abs(areas), c_face))
        # a point is used (has a live corner) exactly when its total live area is positive:
        # a sum of positive areas is never 0
        self.used = area_total > 0.0
        flat, planar = flat_fail == 0, planar_fail == 0

        # averaged: one normal per point, a standard average of all its faces' normals
        self.p_owner = b.point_member
        if normal_sum is None:
            v_span: Callable[[int, int], FloatArray] = b.span_of  # a point's own normal
            shared = exactly_shared = np.ones(m, dtype=np.bool_)
        else:
            v_normal, _, v_ok = unit_rows(normal_sum)
            del normal_sum
            shared, exactly_shared = self._shared(v_normal, v_ok, has_live)
            v_span = _span(v_normal)
        # Normals authored one per point (all corners of a point identical) are smooth normals
        # even when a fine tessellation also puts them within tolerance of each face's normal;
        # on a planar mesh the two cannot be told apart and it is called flat.
        kinds = np.full(m, "", dtype=object)
        kinds[~has_live] = "custom"  # no live face
        kinds[has_live & flat & (planar | ~exactly_shared)] = "flat"
        trying = (kinds == "") & shared
        if bool(np.any(trying)):
            hit = np.zeros(n_points, dtype=np.bool_)
            first_sums: tuple[FloatArray, FloatArray] | None = (area_sum, area_total)
            del area_sum, area_total
            for weighting in _TRY_ORDER:  # "area" first: its sums were made above
                summed = first_sums if first_sums is not None else self._sums(weighting)
                first_sums = None
                _add_hits(hit, v_span, summed[0], summed[1], self.cos_tol)
                del summed
                averaged = trying & (b.count(self.used & ~hit, self.p_owner) == 0)
                kinds[averaged] = "averaged"
                trying &= ~averaged
                if not bool(np.any(trying)):
                    break
        if deferred is not None and kinds[0] == "" and flat[0]:
            flat[0] = self._flat_from(runs[deferred:])
        kinds[(kinds == "") & flat] = "flat"
        self.kinds = kinds

    def _flat_from(self, runs: Sequence[tuple[int, int, int, int]]) -> bool:
        """The flat test of a big mesh with one normal per point over `runs`: whether every
        live corner's normal is within tolerance of its face's."""
        b = self.b
        for f0, f1, c0, c1 in runs:
            alive = self.alive[f0:f1]
            if not bool(np.any(alive)):
                continue
            cnt, idx = b.counts[f0:f1], b.fvi[c0:c1]
            geometric, _, _ = newell.face_normals(b.cols, cnt, idx)
            fid = np.repeat(np.arange(f1 - f0, dtype=np.int64), cnt)
            keep = alive[fid]
            c_face, c_vertex = fid[keep], idx[keep]
            c_normal = b.point_normals(_PointSums(c_vertex), c_vertex)
            face_normal = _rows(b.oriented(geometric, f0, f1), c_face)
            if bool(np.any(_rowdot(c_normal, face_normal) < self.cos_tol)):
                return False
        return True

    def _shared(
        self, v_normal: FloatArray, v_ok: BoolArray, has_live: BoolArray
    ) -> tuple[BoolArray, BoolArray]:
        """Per member: whether every live corner's normal is within tolerance of its point's
        mean normal `v_normal` (shared), and within `NORMALS_EXACTLY_SHARED_COS` of it."""
        b = self.b
        shared = has_live & (b.count(self.used & ~v_ok, self.p_owner) == 0)
        exact_fail = np.zeros(b.m, dtype=np.int64)
        for f0, f1, c0, c1 in b.runs():
            if b.m == 1 and not shared[0]:
                break
            cnt, idx = b.counts[f0:f1], b.fvi[c0:c1]
            fid = np.repeat(np.arange(f1 - f0, dtype=np.int64), cnt)
            keep = self.alive[f0:f1][fid]
            c_owner = None if b.face_member is None else b.face_member[f0:f1][fid[keep]]
            c_normal = b.corner_normals(f0, c0, c1, fid, idx)[keep]
            agreement = _rowdot(c_normal, _rows(v_normal, idx[keep]))
            shared &= b.count(agreement < self.cos_tol, c_owner) == 0
            exact_fail += b.count(agreement < NORMALS_EXACTLY_SHARED_COS, c_owner)
        return shared, shared & (exact_fail == 0)

    def _sums(self, weighting: str) -> tuple[FloatArray, FloatArray]:
        """Per point, the `weighting`-weighted sum of its live faces' normals and the sum of
        the weights' magnitudes (a pass over the faces again)."""
        b = self.b
        summed = np.zeros((b.n_points, 3), dtype=np.float64)
        total = np.zeros(b.n_points, dtype=np.float64)
        pts = _stacked_points(b) if weighting == "angle" else None
        for f0, f1, c0, c1 in b.runs():
            alive = self.alive[f0:f1]
            if not bool(np.any(alive)):
                continue
            cnt, idx = b.counts[f0:f1], b.fvi[c0:c1]
            fid, _, nxt, prv = _corner_topology(cnt)
            geometric, areas, _ = newell.face_normals(b.cols, cnt, idx)
            keep = alive[fid]
            c_face = fid[keep]
            if pts is not None:
                angles = _corner_angles(pts, cnt, idx, fid, nxt, prv, geometric)[keep]
            else:
                angles = np.zeros(c_face.shape[0], dtype=np.float64)
            weights = _corner_weights(weighting, areas, c_face, angles)
            oriented = b.oriented(geometric, f0, f1)
            sums = _PointSums(idx[keep])
            sums.add(summed, _rows(oriented, c_face) * weights[:, None])
            sums.add(total, np.abs(weights))
        return summed, total


def _span(rows: FloatArray) -> Callable[[int, int], FloatArray]:
    """rows[r0:r1] as a function of (r0, r1)."""

    def span(r0: int, r1: int) -> FloatArray:
        return rows[r0:r1]

    return span


def _add_hits(
    hit: BoolArray,
    v_span: Callable[[int, int], FloatArray],
    summed: FloatArray,
    total: FloatArray,
    cos_tol: float,
) -> None:
    """hit |= the points whose normal (`v_span(r0, r1)`: points r0:r1) is within tolerance
    of the average (`summed`, `total`), where the average is defined; run by run of points."""
    n = hit.shape[0]
    for r0 in range(0, n, _ROWS):
        r1 = min(r0 + _ROWS, n)
        average, defined = _average_of(summed[r0:r1], total[r0:r1])
        hit[r0:r1] |= defined & (_rowdot(v_span(r0, r1), average) >= cos_tol)


def _mixed_or_custom(b: _Batch, rest: BoolArray, cos_tol: float) -> npt.NDArray[np.object_]:
    """``mixed`` (smooth with hard edges) or ``custom`` for each member of `rest` (normals
    that are neither flat nor averaged); on whole arrays (a sort groups the corners)."""
    counts, fvi = b.counts, b.fvi
    fid_all, _, nxt, prv = _corner_topology(counts)
    geometric, areas, _ = newell.face_normals(b.cols, counts, fvi)
    oriented = b.oriented(geometric, 0, counts.shape[0])
    alive = areas > 0.0
    if b.face_member is not None:
        alive &= rest[b.face_member]
    keep = alive[fid_all]
    c_normal = b.corner_normals(0, 0, fvi.shape[0], fid_all, fvi)
    if bool(np.all(alive)):  # every corner counts: no compacted copies
        c_face, c_vertex = fid_all, fvi.astype(np.int64, copy=False)
    else:
        c_normal, c_face, c_vertex = c_normal[keep], fid_all[keep], fvi[keep].astype(np.int64)
    c_face_normal = _rows(oriented, c_face)
    c_owner = None if b.face_member is None else b.face_member[c_face]

    pts = _stacked_points(b)
    angles = _corner_angles(pts, counts, fvi, fid_all, nxt, prv, geometric)[keep]
    weights = [_corner_weights(w, areas, c_face, angles) for w in WEIGHTINGS]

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
    g_vertex = group_keys["v"]
    g_owner = None if b.point_member is None else b.point_member[g_vertex]
    g_normal, _, g_ok = unit_rows(_segment_sum(group, c_normal, n_groups))
    fail = b.count(~g_ok, g_owner)
    fail += b.count(_rowdot(c_normal, _rows(g_normal, group)) < cos_tol, c_owner)
    hit = np.zeros(n_groups, dtype=np.bool_)
    for w in weights:  # the group's normal is one of the standard averages of its faces
        average, defined = _group_average(group, n_groups, w, c_face_normal)
        hit |= defined & (_rowdot(g_normal, average) >= cos_tol)
    fail += b.count(~hit, g_owner)
    vertices, groups_per_vertex = np.unique(g_vertex, return_counts=True)
    v_owner = None if b.point_member is None else b.point_member[vertices]
    face_pairs = np.unique(np.stack([group, c_face], axis=1), axis=0)
    faces_per_group = np.bincount(face_pairs[:, 0], minlength=n_groups)
    several_groups = b.count(groups_per_vertex > 1, v_owner) > 0
    several_faces = b.count(faces_per_group > 1, g_owner) > 0
    mixed = (fail == 0) & several_groups & several_faces
    return np.where(mixed, "mixed", "custom").astype(object)
