"""`check_meshes`: thousands of small meshes checked a batch at a time, each as `check_mesh` would.

A production stage is thousands of meshes of a few hundred faces. Checked one by one, each
costs `check_mesh`'s fixed overhead (some hundred numpy calls, milliseconds) for a few
hundred faces of arithmetic. Here the small meshes are stacked into batches
(`usdlight.scene.geometry.batches`: members share no point, so no edge joins two of them)
and one vectorised pass over a batch *screens* every member:

* the faces: every face fat enough, with a margin, that it is neither a sliver nor without
  area (`SCREEN_SLIVER_MARGIN`), and every point finite;
* the normals: every length unit within NORMAL_UNIT_TOLERANCE less a margin
  (`SCREEN_LENGTH_MARGIN`), every corner's normal within GEO307's angle of its face's normal
  with a margin (`SCREEN_COS_MARGIN`): no flip, no smoothing candidate;
* the edges (exact, integers): no non-manifold or inconsistently wound edge, no repeated
  vertex, no non-manifold or unused point (`topology`, the same functions `check_mesh` runs).

A member that passes has no GEO fact at all: its record is the clean one `check_mesh`
returns (counts of zero out of its own totals; its edge count from its half-edges). Any
other member (a defect, or a value inside a margin where float32 and float64 could decide
differently) is checked alone by `check_mesh`, so its findings are exactly the per-mesh
ones. The margins make the screen safe, not approximate: it only decides that a mesh is far
from every threshold.

Which meshes are batched: fewer than `BATCH_CORNERS` corners, points (n, 3) float32 or
float64, normals (if any) read as (n, 3) floats with the count their interpolation needs.
Batches hold one kind of member (point precision, normals interpolation, orientation), so
one pass treats them alike; a batch whose faces all have one size is checked as such. A
batch's `max_unit_error` (largest distance of a normal's length from 1) is the float32 one
of its lengths, as `check_mesh` reports it to float32 rounding; it reaches a finding only
through GEO301, whose meshes are checked alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Final

import numpy as np

from usdlight.progress import progress
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import newell
from usdlight.scene.geometry.batches import BATCH_CORNERS, MeshBatch, batch_meshes, batches
from usdlight.scene.mesh_checks import facts, topology
from usdlight.scene.mesh_checks.driver import check_mesh, uniform_size
from usdlight.scene.mesh_checks.records import ELEMENT_OF, EdgeSet, Elements, MeshChecks
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    NORMAL_UNIT_TOLERANCE,
    SCREEN_COS_MARGIN,
    SCREEN_LENGTH_MARGIN,
    SCREEN_SLIVER_MARGIN,
    SLIVER_REL,
)

_EDGE_CHUNK: Final = BATCH_CORNERS
"""Half-edges keyed, linked and walked at once in a batch: the whole batch (it is small)."""

_FAT_REL: Final = SLIVER_REL * (1.0 + SCREEN_SLIVER_MARGIN)
_COS_LOW: Final = facts.SMOOTHING_COS + SCREEN_COS_MARGIN
_LENGTH_ERROR: Final = NORMAL_UNIT_TOLERANCE - SCREEN_LENGTH_MARGIN

_Kind = tuple[str, str | None, str]
"""What a batch's members share: points dtype, normals interpolation (None: no normals),
orientation. Faces of one size (all triangles, all quads) are found on the stacked batch."""


def check_meshes(meshes: Sequence[MeshRecord]) -> tuple[MeshChecks, ...]:
    """`check_mesh` of every mesh, in the order given, the small ones checked in batches
    (see the module docstring). Each record equals `check_mesh`'s."""
    out: list[MeshChecks | None] = [None] * len(meshes)
    kinds: dict[_Kind, list[int]] = {}
    with progress("checking meshes", total=len(meshes)) as tick:
        for i, mesh in enumerate(meshes):
            kind = _kind(mesh)
            if kind is None:
                out[i] = check_mesh(mesh)
                tick()
            else:
                kinds.setdefault(kind, []).append(i)
        for kind, members in kinds.items():
            for run in batches([meshes[i] for i in members], BATCH_CORNERS):
                picked = [members[j] for j in run]
                screened = _screen([meshes[i] for i in picked], kind) if len(picked) > 1 else None
                for at, i in enumerate(picked):
                    clean = screened[at] if screened is not None else None
                    out[i] = clean if clean is not None else check_mesh(meshes[i])
                tick(len(picked))
    return tuple(c for c in out if c is not None)


def _kind(mesh: MeshRecord) -> _Kind | None:
    """What a batch of this mesh shares with its other members, or None when the mesh is
    checked alone (big, empty, odd arrays, normals GEO311 reports). Attributes only: the
    counts (GEO303) are checked on the stacked batch (`batch_meshes` stacks no normals
    when a member's count is off, and the batch is then checked member by member)."""
    pts = mesh.points
    n_corners = mesh.face_vertex_indices.shape[0]
    if not 0 < n_corners < BATCH_CORNERS or mesh.face_vertex_counts.shape[0] == 0:
        return None
    if pts.ndim != 2 or pts.shape[0] == 0 or pts.shape[1] != 3:
        return None
    if pts.dtype != np.float32 and pts.dtype != np.float64:
        return None
    n = mesh.normals
    if n is None:
        return pts.dtype.str, None, mesh.orientation
    v = n.values
    if n.type_error is not None or v.ndim != 2 or v.shape[1] != 3 or v.dtype.kind != "f":
        return None
    if n.interpolation not in ELEMENT_OF:
        return None  # GEO303: an unknown interpolation
    return pts.dtype.str, n.interpolation, mesh.orientation


def _screen(members: Sequence[MeshRecord], kind: _Kind) -> list[MeshChecks | None]:
    """The clean record of every member that passes the batch's screen, None for the
    others (and for all when the batch cannot be stacked: a member's topology is bad)."""
    try:
        batch = batch_meshes(members)
    except ValueError:
        return [None] * len(members)
    _, interpolation, orientation = kind
    if interpolation is not None and batch.normals is None:
        return [None] * len(members)  # a member's normals are not its count (GEO303)
    k = uniform_size(batch.face_counts)
    suspect, unit_normals = _screen_faces(batch, k)
    n_edges = _screen_edges(batch, k, suspect)
    worst: FloatArray = np.zeros(batch.n_members)
    if interpolation is not None:
        worst = _screen_normals(batch, members, k, interpolation, unit_normals,
                                orientation == "leftHanded", suspect)  # fmt: skip
    return [
        None if bad else _clean(mesh, int(edges), float(w), interpolation is not None)
        for mesh, bad, edges, w in zip(members, suspect, n_edges, worst, strict=True)
    ]


def _screen_faces(batch: MeshBatch, k: int | None) -> tuple[BoolArray, list[FloatArray]]:
    """(members with a face that may be a sliver, without area or on a non-finite point;
    the x, y and z of every face's unit normal, right-handed, in the points' precision:
    the margins are far above float32's rounding)."""
    cols = newell.point_columns(batch.points, batch.points.dtype)
    counts, fvi = batch.face_counts, batch.face_indices
    if k is not None:
        columns = fvi.reshape(-1, k).T
        nx, ny, nz, edge_sq = newell.newell_sums(cols, [columns[i] for i in range(k)])
    else:
        vec, edge_sq = newell.newell_vectors(cols, counts, fvi)
        nx, ny, nz = vec[:, 0], vec[:, 1], vec[:, 2]
    with np.errstate(all="ignore"):
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        fat = np.isfinite(length) & (length >= _FAT_REL * edge_sq) & (counts >= 3)
        inv = 1.0 / np.where(fat, length, 1.0)
    suspect: BoolArray = batch.per_member_sum(~fat) > 0
    bad_points = facts.nonfinite_points(batch.points)
    if bad_points is not None:
        suspect |= batch.per_member_sum(bad_points, "point") > 0
    return suspect, [nx * inv, ny * inv, nz * inv]


def _screen_edges(batch: MeshBatch, k: int | None, suspect: BoolArray) -> IntArray:
    """Mark the members with a non-manifold or inconsistently wound edge, a repeated vertex,
    a non-manifold or an unused point (`topology`, exact) in `suspect`; return every
    member's edge count (right for the members left unmarked)."""
    n_points = int(batch.points.shape[0])
    counts = batch.face_counts
    fvi = batch.face_indices.astype(_index_type(n_points))  # half the traffic of int64
    face_ok = counts >= 3
    links = topology.linked_half_edges(fvi, counts, face_ok, k, n_points, _EDGE_CHUNK,
                                       _EDGE_CHUNK, _EDGE_CHUNK)  # fmt: skip
    last_corner = topology.last_corners(fvi, None, n_points, _EDGE_CHUNK)
    bad_point = facts.unused_points(last_corner)  # before fan_facts reuses last_corner
    _, _, nm_points = topology.fan_facts(links, fvi, counts, k, n_points, None, last_corner,
                                         _EDGE_CHUNK)  # fmt: skip
    bad_point |= nm_points
    bad_point |= links.cut  # the points of every non-manifold and same-direction edge
    suspect |= batch.per_member_sum(bad_point, "point") > 0
    suspect |= batch.per_member_sum(~links.ok_face) > 0
    # A clean member's edges are its boundary half-edges (unpaired, where `starts` are)
    # and its paired ones two by two.
    boundary = np.zeros(batch.n_members, dtype=np.int64)
    if links.starts is not None and links.starts.size:
        boundary = np.bincount(batch.member_of_corner(links.starts), minlength=batch.n_members)
    corners = np.diff(batch.corner_offsets)
    n_edges: IntArray = (corners + boundary) // 2
    return n_edges


def _index_type(n: int) -> type[np.signedinteger[Any]]:
    """int32 when it numbers n elements (a batch's points always), else int64."""
    return np.int32 if n < (1 << 31) else np.int64


def _screen_normals(
    batch: MeshBatch,
    members: Sequence[MeshRecord],
    k: int | None,
    interpolation: str,
    unit: list[FloatArray],
    left: bool,
    suspect: BoolArray,
) -> FloatArray:
    """Mark the members with a normal that may be non-unit, zero or non-finite, or a corner
    whose normal may be GEO307's candidate (or flip its face) in `suspect`; return every
    member's largest distance of a normal's length from 1."""
    values = [m.normals.values for m in members if m.normals is not None]
    raw = np.concatenate(values, axis=0)  # every authored value, referenced or not
    error = np.abs(facts.normal_lengths(raw) - np.float32(1.0))
    value_offsets = np.zeros(len(values) + 1, dtype=np.int64)
    np.cumsum([v.shape[0] for v in values], out=value_offsets[1:])
    starts = value_offsets[:-1]
    with np.errstate(invalid="ignore"):
        off = ~(error <= _LENGTH_ERROR)  # NaN included
    suspect |= np.add.reduceat(off.astype(np.int64), starts) > 0
    worst: FloatArray = np.maximum.reduceat(error, starts).astype(np.float64)
    stacked = batch.normals
    assert stacked is not None  # members of one kind with their counts (see `_screen`)
    if left:
        unit = [-u for u in unit]
    n_faces = batch.face_counts.shape[0]
    if interpolation == "uniform":
        cos = _dots(stacked, unit)
        low = batch.per_member_sum(~(cos >= _COS_LOW))
    else:
        if interpolation == "faceVarying":
            at_corner = stacked
        elif interpolation == "constant":
            at_corner = stacked[batch.members("corner")]
        else:  # vertex, varying
            at_corner = stacked[batch.face_indices]
        if k is not None:  # corner i of every face at once: rows i::k
            far = np.zeros(n_faces, dtype=np.bool_)
            for i in range(k):
                far |= ~(_dots(at_corner[i::k], unit) >= _COS_LOW)
            low = batch.per_member_sum(far)
        else:
            faces = np.repeat(np.arange(n_faces), batch.face_counts)
            cos = _dots(at_corner, [u[faces] for u in unit])
            low = batch.per_member_sum(~(cos >= _COS_LOW), "corner")
    suspect |= low > 0
    return worst


def _dots(rows: FloatArray, columns: list[FloatArray]) -> FloatArray:
    """Row-wise dot products of (m, 3) `rows` with the vectors given as 3 columns (m,)."""
    with np.errstate(all="ignore"):
        out: FloatArray = rows[:, 0] * columns[0] + rows[:, 1] * columns[1]
        out += rows[:, 2] * columns[2]
    return out


def _clean(mesh: MeshRecord, n_edges: int, worst: float, has_normals: bool) -> MeshChecks:
    """The record `check_mesh` returns for a mesh with no GEO fact."""
    faces = Elements(0, mesh.n_faces)
    points = Elements(0, mesh.n_points)
    edges = EdgeSet(0, n_edges)
    n = mesh.normals
    values = Elements(0, int(n.values.shape[0])) if has_normals and n is not None else Elements()
    return MeshChecks(
        mesh=mesh,
        small_faces=faces,
        bad_indices=Elements(0, int(mesh.face_vertex_indices.shape[0])),
        zero_area=faces,
        repeated_vertex=faces,
        bad_index_faces=faces,
        nonfinite_points=points,
        nonmanifold_edges=edges,
        nonmanifold_vertices=points,
        winding_flips=edges,
        unused_points=points,
        normals_nonfinite=values,
        normals_zero=values,
        normals_not_unit=values,
        max_unit_error=worst if has_normals else 0.0,
        flipped_faces=faces if has_normals else Elements(),
    )
