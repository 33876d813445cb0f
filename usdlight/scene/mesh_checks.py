"""Every fact the GEO rules need about one mesh, computed once, vectorized and counted.

Pure numpy on a `MeshRecord`: topology (faces with fewer than 3 corners, out-of-range
indices, zero-area faces, non-manifold edges and vertices, inconsistent winding, unused
points) and normals (count, non-finite, zero-length, not unit, flipped per face, smoothing far
from anything the topology implies). Nothing loops over elements in Python. Work is done in
runs small enough that their temporaries stay in the processor's cache (the `_*_CHUNK`
sizes), so a 4M-triangle mesh holds few corner-sized arrays: on the 2-core VM this is
measured on, every MiB of freshly touched memory costs about 0.25 ms of page faults. Meshes
whose faces all have the same number of corners (all triangles, all quads) take a faster path:
their face normals are computed block by block and the authored normals judged against each
block at once, and a half-edge's face and corner come back from its key without a division.

`check_mesh` uses two threads (numpy releases the GIL): one packs and sorts the half-edge keys
while the other does the faces and the normals; then both link the sorted half-edges
(`_LinkJob`), and the fans are walked on both.

Comparisons are made in the mesh's local space: a mirroring (negative-determinant) world
transform flips both the winding's normal and the transformed normals, and renderers flip
the front face with it, so local agreement is world agreement.

Edges are found by sorting one packed int64 key per half-edge (see `_sort_half_edges`), and
non-manifold vertices by walking the fans of faces around every point (`_count_fans`):
exact, including two closed shells touching at a point (the tests check the counts against
pymeshlab). Points on a non-manifold or inconsistently wound edge, or on a face with a
repeated vertex, are those defects' findings and are not also counted as non-manifold points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any, Final

import numpy as np

from usdlight.findings import Location
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import (
    _normalize_rows,
    expected_count,
    face_chunks,
    face_normals_with_edges,
)
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    MAX_SAMPLE_INDICES,
    NORMAL_FLIP_COS,
    NORMAL_UNIT_TOLERANCE,
    NORMAL_ZERO_LENGTH,
    SLIVER_REL,
    SMOOTHING_MAX_ANGLE_DEG,
)

ELEMENT_OF: Final = {
    "constant": "mesh",
    "uniform": "face",
    "varying": "point",
    "vertex": "point",
    "faceVarying": "face-vertex",
}
"""What one authored normal stands for, by interpolation."""

_DEGENERATE_REL: Final = 1e-12
"""A face has no area when its Newell vector is shorter than this times the sum of its
squared edge lengths (the same scale-free test as `geometry.face_normals`)."""

_DEGENERATE_REL32: Final = 1e-6
"""The same test for float32 points computed in float32: 16 float32 epsilons (6e-8 each) of
the squared size, below which a float32 cross product is rounding noise, not a direction."""

_CHUNK: Final = 1 << 20
"""Corners handled at once on the general path: (2^20, 3) float64 blocks are 24 MiB."""
_NORMALS_CHUNK: Final = 1 << 16
"""Corners checked at once on the direct normals path (faceVarying, not indexed, equal-sized
faces): 768 KiB of normals, read twice while still in the processor's cache (measured: 20 %
faster than runs of 2^20)."""
_FACE_CHUNK: Final = 1 << 16
"""Faces handled at once on the uniform path: a dozen 512 KiB float64 columns, which stay
in the processor's cache (measured: 64K faces a run is faster than 256K or 1M)."""


@dataclass(frozen=True, slots=True)
class Elements:
    """A counted set of bad elements: how many, out of how many, and the first few."""

    count: int = 0
    total: int = 0
    first: tuple[int, ...] = ()

    @staticmethod
    def of(mask: BoolArray) -> Elements:
        count = int(np.count_nonzero(mask))
        if count == 0:
            return Elements(0, int(mask.shape[0]))
        first = np.flatnonzero(mask[: _first_window(mask, MAX_SAMPLE_INDICES)])
        picked = tuple(int(i) for i in first[:MAX_SAMPLE_INDICES])
        return Elements(count, int(mask.shape[0]), picked)

    def __bool__(self) -> bool:
        return self.count > 0

    def to_data(self, element: str) -> dict[str, Any]:
        return {
            "count": self.count,
            "total": self.total,
            "element": element,
            "first_indices": list(self.first),
        }


def _first_window(mask: BoolArray, want: int) -> int:
    """A prefix length of `mask` holding its first `want` True values (or all of them)."""
    size = 1 << 12
    while size < mask.shape[0] and int(np.count_nonzero(mask[:size])) < want:
        size <<= 2
    return size


@dataclass(frozen=True, slots=True)
class EdgeSet:
    """Counted edges, each named by its two point indices."""

    count: int = 0
    total: int = 0
    first: tuple[tuple[int, int], ...] = ()

    def __bool__(self) -> bool:
        return self.count > 0


@dataclass(frozen=True, slots=True)
class MeshChecks:
    """The topology and normals facts of one mesh (see the module docstring)."""

    mesh: MeshRecord
    counts_mismatch: str | None = None
    """Set when faceVertexCounts do not add up to faceVertexIndices (nothing else is checked)."""
    small_faces: Elements = field(default_factory=Elements)
    """Faces with fewer than 3 corners (negative counts included)."""
    bad_indices: Elements = field(default_factory=Elements)
    """Corners whose point index is outside [0, n_points)."""
    zero_area: Elements = field(default_factory=Elements)
    """Faces with 3 or more valid corners, finite points and no area (collinear points)."""
    repeated_vertex: Elements = field(default_factory=Elements)
    """Faces that visit the same point twice in a row (an edge from a point to itself)."""
    bad_index_faces: Elements = field(default_factory=Elements)
    """Faces with at least one out-of-range point index."""
    nonfinite_points: Elements = field(default_factory=Elements)
    """Points with a NaN or infinite coordinate (their faces are drawn by no renderer)."""
    nonmanifold_edges: EdgeSet = field(default_factory=EdgeSet)
    nonmanifold_vertices: Elements = field(default_factory=Elements)
    winding_flips: EdgeSet = field(default_factory=EdgeSet)
    """Edges whose two faces traverse them in the same direction."""
    unused_points: Elements = field(default_factory=Elements)
    normals_type_error: str | None = None
    normals_count_error: str | None = None
    """Why the normals cannot be matched to the topology (count, indices, interpolation)."""
    normals_nonfinite: Elements = field(default_factory=Elements)
    normals_zero: Elements = field(default_factory=Elements)
    normals_not_unit: Elements = field(default_factory=Elements)
    max_unit_error: float = 0.0
    flipped_faces: Elements = field(default_factory=Elements)
    flip_causes: FlipCauses | None = None
    """Why the flipped faces are flipped (set when there are some)."""
    folded_slivers: Elements = field(default_factory=Elements)
    """Slivers folded back over the judged faces around them (GEO315)."""
    smoothing_outliers: Elements = field(default_factory=Elements)
    """The normals' elements (`smoothing_element`: points, faces or face-vertices, as the
    interpolation names them) with a face-vertex whose normal is far from its face's normal
    and from every standard average of the normals of the faces around its point."""
    smoothing_element: str = "face-vertex"
    """What `smoothing_outliers` counts (ELEMENT_OF the normals' interpolation)."""
    max_smoothing_deg: float = 0.0

    @property
    def path(self) -> str:
        return self.mesh.path

    @property
    def normals_element(self) -> str:
        n = self.mesh.normals
        if n is None:
            return "normal"
        if n.indices is not None:
            return "value"
        return ELEMENT_OF.get(n.interpolation, "normal")

    @property
    def topology_ok(self) -> bool:
        return self.counts_mismatch is None and not self.bad_indices and not self.small_faces

    def location(self, prop: str | None = None) -> Location:
        return self.mesh.location(prop)


# --- faces -------------------------------------------------------------------------------


def _chunks(counts: IntArray, k: int | None, size: int = _CHUNK) -> list[tuple[int, int, int, int]]:
    """`geometry.face_chunks`, computed directly when every face has k corners."""
    if k is None:
        return face_chunks(counts, size)
    n_faces = counts.shape[0]
    step = max(1, size // k)
    return [(f0, min(f0 + step, n_faces), f0 * k, min(f0 + step, n_faces) * k)
            for f0 in range(0, n_faces, step)]  # fmt: skip


_FaceBlock = Callable[[int, int, FloatArray, BoolArray, BoolArray], None]
"""Called with (f0, f1, the normals of faces f0:f1, alive, sound) once they are computed."""


def _uniform_size(counts: IntArray) -> int | None:
    """The common corner count when every face has the same one (>= 3), else None."""
    if counts.shape[0] == 0:
        return None
    k = int(counts[0])
    if k < 3 or not bool(np.all(counts == k)):
        return None
    return k


def _uniform_face_normals(
    pts: FloatArray,
    columns: IntArray,
    k: int,
    n_faces: int,
    then: _FaceBlock | None = None,
) -> tuple[FloatArray | None, BoolArray, BoolArray]:
    """Unit Newell normals (float32) and whether each face has area, for k-gons, chunked.

    Corners are taken relative to each face's first corner, in float64, so small faces far
    from the origin keep their precision. Columns are gathered one coordinate at a time
    (`np.take` on contiguous columns is several times faster than row fancy-indexing).
    With `then`, the normals are not kept: `then(f0, f1, rows, alive, sound)` gets each
    block's normals (`rows`, faces f0:f1) while they are still in the processor's cache, and
    None is returned in their place."""
    keep = then is None
    normals = np.zeros((n_faces if keep else min(n_faces, _FACE_CHUNK), 3), dtype=np.float32)
    alive = np.zeros(n_faces, dtype=np.bool_)
    sound = np.zeros(n_faces, dtype=np.bool_)
    # Work in the points' own precision: float32 points are subtracted exactly when near
    # each other (Sterbenz), and their cross products resolve a face down to an area of
    # _DEGENERATE_REL32 of its squared size, the most float32 can tell from zero.
    single = pts.dtype == np.float32
    rel = _DEGENERATE_REL32 if single else _DEGENERATE_REL
    cols = [np.ascontiguousarray(pts[:, j], dtype=np.float32 if single else np.float64)
            for j in range(3)]  # fmt: skip
    with np.errstate(all="ignore"):
        for f0 in range(0, n_faces, _FACE_CHUNK):
            f1 = min(f0 + _FACE_CHUNK, n_faces)
            idx = [columns[i, f0:f1] for i in range(k)]
            origin = [np.take(c, idx[0]) for c in cols]
            p = [np.take(c, idx[1]) - o for c, o in zip(cols, origin, strict=True)]
            nx = np.zeros(f1 - f0, dtype=cols[0].dtype)
            ny = np.zeros(f1 - f0, dtype=cols[0].dtype)
            nz = np.zeros(f1 - f0, dtype=cols[0].dtype)
            edge_sq = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
            for i in range(2, k):
                q = [np.take(c, idx[i]) - o for c, o in zip(cols, origin, strict=True)]
                nx += p[1] * q[2] - p[2] * q[1]
                ny += p[2] * q[0] - p[0] * q[2]
                nz += p[0] * q[1] - p[1] * q[0]
                d = [b - a for a, b in zip(p, q, strict=True)]
                edge_sq += d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
                p = q
            edge_sq += p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
            length = np.sqrt(nx * nx + ny * ny + nz * nz)
            ok = (length > rel * edge_sq) & np.isfinite(length) & np.isfinite(edge_sq)
            inv = np.where(ok, 1.0 / np.where(ok, length, 1.0), 0.0)
            rows = normals[f0:f1] if keep else normals[: f1 - f0]
            rows[:, 0] = nx * inv
            rows[:, 1] = ny * inv
            rows[:, 2] = nz * inv
            alive[f0:f1] = ok
            sound[f0:f1] = ok & (length >= SLIVER_REL * edge_sq)
            if then is not None:
                then(f0, f1, rows, alive, sound)
    return (normals if keep else None), alive, sound


def _face_normals(
    pts: FloatArray,
    counts: IntArray,
    fvi: IntArray,
    k: int | None,
    columns: IntArray | None,
) -> tuple[FloatArray, BoolArray, BoolArray]:
    """Unit face normals (float32), faces with an area, and faces that are not slivers."""
    if k is not None and columns is not None:
        normals, alive, sound = _uniform_face_normals(pts, columns, k, counts.shape[0])
        assert normals is not None
        return normals, alive, sound
    c = np.maximum(counts, 0)
    normals, areas, edge_sq = face_normals_with_edges(pts, c, fvi)
    with np.errstate(all="ignore"):
        alive = areas > 0.0
        sound = alive & (2.0 * areas >= SLIVER_REL * edge_sq)
    return normals.astype(np.float32), alive, sound


def _corner_faces(counts: IntArray, f0: int, f1: int, k: int | None) -> IntArray:
    """Face index (local to f0) of each corner of faces f0:f1."""
    m = f1 - f0
    if k is not None:
        return np.repeat(np.arange(m, dtype=np.int64), k)
    return np.repeat(np.arange(m, dtype=np.int64), np.maximum(counts[f0:f1], 0))


# --- edges -------------------------------------------------------------------------------


def _index_type(n_corners: int) -> type[np.signedinteger[Any]]:
    """The smallest integer type that numbers `n_corners` corners (int32 below 2^31)."""
    return np.int32 if n_corners < (1 << 31) else np.int64


def _next_corners(counts: IntArray, dtype: type[np.signedinteger[Any]]) -> IntArray:
    """The next corner of the same face, for every corner (a table: no search per corner)."""
    c = np.maximum(counts, 0)
    ends = np.cumsum(c, dtype=np.int64)
    out: IntArray = np.arange(1, int(ends[-1]) + 1 if ends.size else 1, dtype=dtype)
    has = c > 0
    out[ends[has] - 1] = (ends - c)[has]
    return out


def _next_corner(k: int, corners: IntArray) -> IntArray:
    """The next corner of the same face, for the given corners of faces of k corners (faces
    of several sizes use the `_next_corners` table)."""
    last = corners % k == k - 1
    following = corners + 1
    following[last] -= k
    return following


_LINK_CHUNK: Final = 1 << 18
"""Sorted half-edges linked at once: a chunk's temporaries stay in the processor's cache
(measured: no slower than runs of 2^16 or 2^20)."""
_KEY_BITS: Final = 63
"""Bits of a packed half-edge key (an int64's, less its sign): a mesh whose (edge, direction,
corner) needs more is sorted with an argsort instead."""
_WALK_CHUNK: Final = 1 << 16
"""Fans walked at once: many runs share out evenly between the two threads, and each walk
step's arrays stay in the processor's cache (measured: no slower than two halves)."""
_KEY_CHUNK: Final = 1 << 18
"""Corners keyed at once: the chunk's few int32 and int64 temporaries (1-2 MiB each) stay in
the processor's cache (measured: no slower than runs of 2^20)."""


def _edge_chunks(
    fvi: IntArray, counts: IntArray, k: int | None
) -> Iterator[tuple[int, int, int, int, IntArray, IntArray]]:
    """(c0, c1, f0, f1, from points, to points) of the half-edges of corners c0:c1, which
    are the corners of faces f0:f1; the half-edge from corner c runs to the next corner of
    its face."""
    if k is not None:
        n_faces = counts.shape[0]
        step = max(1, _KEY_CHUNK // k)
        for f0 in range(0, n_faces, step):
            f1 = min(f0 + step, n_faces)
            a = fvi[f0 * k : f1 * k]
            b = np.zeros_like(a)
            b[:-1] = a[1:]  # the next corner, then the last of each face wraps to its first
            b[k - 1 :: k] = a[::k]
            yield f0 * k, f1 * k, f0, f1, a, b
        return
    for f0, f1, c0, c1 in face_chunks(counts, _KEY_CHUNK):
        a = fvi[c0:c1]
        yield c0, c1, f0, f1, a, a[_next_corners(counts[f0:f1], np.int64)]


def _faces_at(local: IntArray, counts: IntArray, k: int | None, f0: int, f1: int) -> IntArray:
    """The faces of corners given by their index local to the chunk of faces f0:f1."""
    if k is not None:
        return local // k + f0
    return _corner_faces(counts, f0, f1, None)[local] + f0


@dataclass
class _SortedEdges:
    key: IntArray
    order: IntArray | None
    shift: int
    corner_bits: int
    span: np.int64
    ok_face: BoolArray
    slot_bits: int | None
    """Set when the key's corner field is a slot `face << slot_bits | i` (faces of equal
    size, corner i of its face), None when it is the corner index itself."""


def _sort_half_edges(
    fvi: IntArray, counts: IntArray, face_ok: BoolArray, k: int | None, n_points: int
) -> _SortedEdges:
    """Non-manifold edges, inconsistently wound edges, and non-manifold points (exact).

    One int64 per half-edge packs `(edge, direction, from-corner)`, the edge as
    `lo * D + (hi - lo)` with D one more than the mesh's largest index gap (a well-ordered
    mesh needs few bits); one in-place sort then puts the two half-edges of every edge side
    by side. Runs of three or more are non-manifold edges; runs of two whose direction bits
    agree are wound the same way by both faces. Each corner is then linked to the corner at
    the same point across its next edge, and one walk per point (`_count_fans`) finds the
    points whose faces form more than one fan. Points on a non-manifold or inconsistently
    wound edge are those edges' findings and not counted. When the packed key would not fit
    63 bits, the same is done with an argsort. Everything after the sort runs in chunks, so
    the only corner-sized arrays are the keys, a bool per half-edge and the links: on this
    kind of machine every MiB of peak memory costs about 0.25 ms of page faults (with
    `usdlight.allocator`'s settings; 1.5 ms without).

    With faces of equal size k the from-corner is packed as the slot `face << s | i`
    (s = bits of k - 1), so its face position, and the next corner, come back without a
    division."""
    n_corners = fvi.shape[0]
    ok_face = face_ok.copy()
    gap = 0
    for _, _, f0, f1, aa, bb in _edge_chunks(fvi, counts, k):
        d = np.subtract(bb, aa)  # valid indices: the difference fits their type
        if int(np.count_nonzero(d)) != d.shape[0]:  # a face repeating a vertex
            ok_face[_faces_at(np.flatnonzero(d == 0), counts, k, f0, f1)] = False
        gap = max(gap, int(d.max(initial=0)), -int(d.min(initial=0)))
    span = np.int64(gap + 1)
    edge_bits = max(1, (max(n_points, 1) * (gap + 1) - 1).bit_length())
    slot_bits = max(1, (k - 1).bit_length()) if k is not None else None
    if slot_bits is not None:
        n_faces = counts.shape[0]
        corner_bits = max(1, ((max(n_faces - 1, 0) << slot_bits) | (k or 1) - 1).bit_length())
    else:
        corner_bits = max(1, max(n_corners - 1, 1).bit_length())
    packed = edge_bits + 1 + corner_bits <= _KEY_BITS
    shift = corner_bits + 1 if packed else 1
    double_span = np.int64(2 * (gap + 1))
    key = np.zeros(n_corners, dtype=np.int64)
    slots = None
    if packed and slot_bits is not None and k is not None:  # f << s | i of a chunk's faces
        per_chunk = max(1, _KEY_CHUNK // k)
        slots = (np.arange(per_chunk, dtype=np.int64)[:, None] << slot_bits) + np.arange(k)
        slots = slots.reshape(-1)
    for c0, c1, f0, f1, aa, bb in _edge_chunks(fvi, counts, k):
        seg = key[c0:c1]
        # (lo * D + |d|) * 2 + (a > b), with d = b - a: 2|d| + (d < 0) is 2|d| - (d >> 31)
        np.multiply(np.minimum(aa, bb), double_span, out=seg)
        d = np.subtract(bb, aa)
        z = np.abs(d)
        z <<= 1
        z -= d >> (8 * d.dtype.itemsize - 1)
        seg += z
        del d, z
        if packed:
            seg <<= corner_bits
            if slots is not None and slot_bits is not None:  # slots f << s | i
                seg += slots[: c1 - c0]
                seg += np.int64(f0 << slot_bits)
            else:
                seg += np.arange(c0, c1, dtype=np.int64)
        if k is not None:
            bad = ~ok_face[f0:f1]
            if bool(np.any(bad)):
                seg.reshape(-1, k)[bad] = -1
        else:
            bad = ~ok_face[_corner_faces(counts, f0, f1, None) + f0]
            if bool(np.any(bad)):
                seg[bad] = -1
    order = None
    if packed:
        key.sort()
    else:
        order = np.argsort(key, kind="stable")
        key = key[order]
    start = int(np.searchsorted(key, 0))
    key = key[start:]
    if order is not None:
        order = order[start:]
    return _SortedEdges(
        key, order, shift, corner_bits, span, ok_face, slot_bits if packed else None
    )


def _slot_corners(
    field: IntArray, k: int, slot_bits: int, dtype: type[np.signedinteger[Any]]
) -> tuple[IntArray, IntArray]:
    """(corner, next corner of its face) of slot fields `face << slot_bits | i`: the corner
    is face * k + i, the slot less (2^slot_bits - k) per face before it."""
    x = field.astype(dtype)
    waste = (1 << slot_bits) - k
    corner = x if waste == 0 else x - (x >> dtype(slot_bits)) * dtype(waste)
    following = corner + dtype(1)
    following[(x & dtype((1 << slot_bits) - 1)) == k - 1] -= dtype(k)
    return corner, following


@dataclass
class _Links:
    nonmanifold: EdgeSet
    flips: EdgeSet
    step: IntArray | None
    starts: IntArray | None
    """The corners with no partner across their previous edge (where open fans start)."""
    cut: BoolArray
    ok_face: BoolArray


def _fan_facts(
    links: _Links,
    fvi: IntArray,
    counts: IntArray,
    k: int | None,
    n_points: int,
    pool: ThreadPoolExecutor | None,
    last_corner: IntArray,
) -> tuple[EdgeSet, EdgeSet, BoolArray]:
    """Non-manifold edges, same-direction edges, and non-manifold points.

    `last_corner` is the last corner of every point over all corners (-1 for an unused
    point, see `_last_corners`); it is modified."""
    if links.step is None or links.starts is None:
        return links.nonmanifold, links.flips, np.zeros(n_points, dtype=np.bool_)
    ok_face = links.ok_face
    every = bool(np.all(ok_face))
    corner_ok = None
    if not every:
        corner_ok = (
            np.repeat(ok_face, k) if k is not None else np.repeat(ok_face, np.maximum(counts, 0))
        )
    rep = last_corner if every else None
    fans = _count_fans(fvi, links.step, links.starts, corner_ok, n_points, pool, rep)
    cut = links.cut
    if corner_ok is not None:  # points of faces left out of the fans: not judged
        cut = cut.copy()
        cut[fvi[~corner_ok]] = True
    return links.nonmanifold, links.flips, (fans >= 2) & ~cut


class _LinkJob:
    """Non-manifold and same-direction edges, and every corner's partner across its next
    edge, from the sorted half-edges, chunk by chunk. Any number of threads may call `work`
    at once: each takes the next chunk until none is left (a chunk writes only the links of
    its own pairs, and every corner is in one pair)."""

    def __init__(
        self,
        prepared: _SortedEdges,
        fvi: IntArray,
        counts: IntArray,
        k: int | None,
        n_points: int,
    ) -> None:
        self.key, self.order, self.shift = prepared.key, prepared.order, prepared.shift
        self.span, self.slot_bits = prepared.span, prepared.slot_bits
        self.ok_face = prepared.ok_face
        self.k = k
        self.mask = np.int64((1 << prepared.corner_bits) - 1)
        n_corners = fvi.shape[0]
        self.m = m = self.key.shape[0]
        self.index_type = _index_type(n_corners)
        self.cut = np.zeros(n_points, dtype=np.bool_)
        self.step: IntArray | None = None
        self.following: IntArray | None = None  # faces of several sizes: every next corner
        self.found: list[tuple[int, int, IntArray, int, IntArray, IntArray]] = []
        self.n_edges = 0
        self._todo = iter(range(0, m, _LINK_CHUNK))
        if m == 0:
            return
        key = self.key
        eq = np.zeros(m + 2, dtype=np.bool_)  # eq[i]: half-edge i continues i-1's edge
        below = np.int64(1 << self.shift)  # same edge: the keys differ only below `shift`
        for i in range(0, m - 1, _LINK_CHUNK):
            j = min(i + _LINK_CHUNK, m - 1)
            np.less(key[i + 1 : j + 1] ^ key[i:j], below, out=eq[i + 1 : j + 1])
        self.eq = eq
        self.n_edges = m - int(np.count_nonzero(eq))
        self.step = np.arange(n_corners, dtype=self.index_type)
        if k is None:
            self.following = _next_corners(counts, self.index_type)

    def ends(self, e: IntArray) -> tuple[IntArray, IntArray]:
        lo = e // self.span
        return lo, lo + e % self.span

    def _corners(self, keys: IntArray, at: IntArray | None) -> tuple[IntArray, IntArray]:
        """(from corner, its next corner) of half-edges with these keys (at these sorted
        positions, used when the key holds no corner)."""
        k = self.k
        if at is not None and self.order is not None:  # the half-edges are in corner order
            c = self.order[at].astype(self.index_type)
        elif self.slot_bits is not None and k is not None:
            return _slot_corners(keys & self.mask, k, self.slot_bits, self.index_type)
        else:
            c = (keys & self.mask).astype(self.index_type)
        if k is not None:
            return c, _next_corner(k, c)
        assert self.following is not None
        return c, self.following[c]

    def work(self) -> None:
        """Link chunks until none is left (safe to run on several threads at once)."""
        if self.step is None:
            return
        key, eq, m, shift, cut, step = self.key, self.eq, self.m, self.shift, self.cut, self.step
        direction = np.int64(1 << (shift - 1))
        ordered = self.order is not None
        for i in self._todo:  # a C iterator: taking the next chunk is atomic
            j = min(i + _LINK_CHUNK, m)
            first, then, third = ~eq[i:j], eq[i + 1 : j + 1], eq[i + 2 : j + 2]
            shared = first & then  # the first of two or more half-edges
            runs = np.flatnonzero(shared & third) + i  # the first of 3+ half-edges
            # Half-edges left unlinked: alone (boundary), in runs of 3+, or paired the same
            # way; the next corner of each starts an open fan at its point.
            unlinked = [np.flatnonzero(first & ~then) + i]
            nm = key[runs] >> shift
            if runs.size:
                lo, hi = self.ends(nm)
                cut[lo] = True
                cut[hi] = True
                member = runs
                while member.size:  # each run, one half-edge further at a time
                    unlinked.append(member)
                    member = member + 1
                    member = member[eq[member]]
            pairs = np.flatnonzero(shared & ~third) + i  # the first of exactly two
            k1, k2 = key[pairs], key[pairs + 1]
            same = ((k1 ^ k2) & direction) == 0
            if bool(np.any(same)):
                flipped = k1[same] >> shift
                lo, hi = self.ends(flipped)
                cut[lo] = True
                cut[hi] = True
                unlinked += [pairs[same], pairs[same] + 1]
                other = ~same
                k1, k2, pairs = k1[other], k2[other], pairs[other]
            else:
                flipped = k1[:0]
            # c1 runs v -> w in its face, c2 runs w -> v: at v, c1's partner across the edge
            # to its next corner is next(c2), and at w c2's is next(c1).
            c1, n1 = self._corners(k1, pairs if ordered else None)
            c2, n2 = self._corners(k2, pairs + 1 if ordered else None)
            step[c1], step[c2] = n2, n1
            alone = np.concatenate(unlinked)
            _, opens = self._corners(key[alone], alone if ordered else None)
            self.found.append((i, int(nm.shape[0]), nm[:MAX_SAMPLE_INDICES],
                               int(flipped.shape[0]), flipped[:MAX_SAMPLE_INDICES],
                               opens))  # fmt: skip

    def result(self) -> _Links:
        """The links, once every `work` call has returned."""
        found = sorted(self.found, key=lambda f: f[0])

        def named(parts: list[IntArray]) -> tuple[tuple[int, int], ...]:
            picked = np.concatenate(parts)[:MAX_SAMPLE_INDICES] if parts else np.zeros(0, np.int64)
            lo, hi = self.ends(picked)
            return tuple((int(x), int(y)) for x, y in zip(lo, hi, strict=True))

        nonmanifold = EdgeSet(sum(f[1] for f in found), self.n_edges,
                              named([f[2] for f in found if f[1]]))  # fmt: skip
        flips = EdgeSet(sum(f[3] for f in found), self.n_edges,
                        named([f[4] for f in found if f[3]]))  # fmt: skip
        starts = np.concatenate([f[5] for f in found]) if found else None
        return _Links(nonmanifold, flips, self.step, starts, self.cut, self.ok_face)


def _last_corners(fvi: IntArray, bad_corner: BoolArray | None, n_points: int) -> IntArray:
    """The last corner of every point (-1 for a point no corner uses), over the corners that
    are not `bad_corner` (out of range)."""
    index_type = _index_type(fvi.shape[0])
    last: IntArray = np.full(n_points, -1, dtype=index_type)
    if bad_corner is not None:
        good = np.flatnonzero(~bad_corner).astype(index_type)
        last[fvi[good]] = good
    else:  # in runs, so that the corner numbers are never a corner-sized array
        for c0 in range(0, fvi.shape[0], _CHUNK):
            c1 = min(c0 + _CHUNK, fvi.shape[0])
            last[fvi[c0:c1]] = np.arange(c0, c1, dtype=index_type)
    return last


def _edge_job(
    fvi: IntArray,
    counts: IntArray,
    face_ok: BoolArray,
    k: int | None,
    n_points: int,
    bad_corner: BoolArray | None,
    ready: Future[_LinkJob],
) -> tuple[_LinkJob, IntArray]:
    """Sort the half-edges and hand the link job to `ready`; then find every point's last
    corner, and link beside the thread that took the job. Returns the job and the corners."""
    try:
        job = _LinkJob(_sort_half_edges(fvi, counts, face_ok, k, n_points), fvi, counts, k,
                       n_points)  # fmt: skip
    except BaseException as exc:  # the waiting thread must not wait forever
        ready.set_exception(exc)
        raise
    ready.set_result(job)
    last_corner = _last_corners(fvi, bad_corner, n_points)
    job.work()
    return job, last_corner


def _count_fans(
    fvi: IntArray,
    step: IntArray,
    starts: IntArray,
    corner_ok: BoolArray | None,
    n_points: int,
    pool: ThreadPoolExecutor | None,
    rep: IntArray | None,
) -> IntArray:
    """1 for every point whose corners form one fan, 2 where they form more (0 if unused).

    `starts` are the corners with no partner across their previous edge (where open fans
    start). `corner_ok` None means every corner is in a face the fans are made of, and `rep`
    is then any corner of each point (-1 where unused; it is modified); otherwise `rep` is
    found here among the ok corners. Walks one fan per point, all points at once: from a
    start where the point has one, else from its `rep` corner (a closed fan is a cycle). A
    corner of an ok face the walks never reach belongs to another fan of its point."""
    n_corners = fvi.shape[0]
    starts = starts.astype(step.dtype, copy=False)
    if corner_ok is None:
        assert rep is not None
    else:
        rep = np.full(n_points, -1, dtype=step.dtype)
        ok_corners = np.flatnonzero(corner_ok).astype(step.dtype)
        rep[fvi[ok_corners]] = ok_corners
        del ok_corners
    rep[fvi[starts]] = starts
    del starts
    used = rep >= 0
    first = rep[used]
    run = pool.map if pool is not None else map
    parts = [first[i : i + _WALK_CHUNK] for i in range(0, first.shape[0], _WALK_CHUNK)]

    def reached(part: IntArray) -> int:
        """How many corners the walks from `part` reach. A corner has at most one partner
        on each side, so a walk ends at its open fan's end or back at its first corner."""
        cur, origin = part, part
        total = int(part.shape[0])
        while cur.size:
            nxt = step[cur]
            going = (nxt != cur) & (nxt != origin)
            n = int(np.count_nonzero(going))
            total += n
            if n == cur.shape[0]:
                cur = nxt
            else:
                cur, origin = nxt[going], origin[going]
        return total

    ok_count = n_corners if corner_ok is None else int(np.count_nonzero(corner_ok))
    if sum(run(reached, parts)) == ok_count:  # every corner reached: one fan per point
        return used.astype(np.int8)
    visited = np.zeros(n_corners, dtype=np.bool_)  # else: which corners the walks miss
    visited[first] = True

    def walk(part: IntArray) -> None:  # walks of distinct points visit distinct corners
        cur, origin = part, part
        while cur.size:
            nxt = step[cur]
            going = (nxt != cur) & (nxt != origin) & ~visited[nxt]
            cur, origin = nxt[going], origin[going]
            visited[cur] = True

    list(run(walk, parts))
    fans = used.astype(np.int8)  # the points of the walks' first corners
    others = np.flatnonzero(~visited if corner_ok is None else corner_ok & ~visited)
    fans[fvi[others]] = 2
    return fans


# --- normals -----------------------------------------------------------------------------


_FACTS: Final = ("nonfinite", "zero", "not_unit")


@dataclass
class _Facts:
    """Counts and first indices of the per-value normal facts, accumulated chunk by chunk."""

    total: int
    counted: dict[str, int] = field(default_factory=lambda: dict.fromkeys(_FACTS, 0))
    found: dict[str, list[int]] = field(default_factory=lambda: {f: [] for f in _FACTS})
    worst: float = 0.0

    def add_unit_chunk(self, v: FloatArray) -> bool:
        """True (and the chunk recorded) when every row of `v` is a unit vector within
        NORMAL_UNIT_TOLERANCE; False, recording nothing, otherwise."""
        with np.errstate(all="ignore"):
            v32 = np.asarray(v, dtype=np.float32)
            sq = (v32 * v32) @ _ONES32
        if sq.size == 0:
            return True
        low, high = float(sq.min()), float(sq.max())  # NaN propagates into both
        if not (low >= _UNIT_SQ_LOW and high <= _UNIT_SQ_HIGH):
            return False
        self.worst = max(self.worst, abs(math.sqrt(low) - 1.0), abs(math.sqrt(high) - 1.0))
        return True

    def add(self, length: FloatArray, offset: int) -> bool:
        """Record the chunk; True when every length in it is a clean unit length."""
        if length.size == 0:
            return True
        low, high = float(length.min()), float(length.max())  # NaN propagates into both
        if (
            low > NORMAL_ZERO_LENGTH
            and abs(low - 1.0) <= NORMAL_UNIT_TOLERANCE
            and abs(high - 1.0) <= NORMAL_UNIT_TOLERANCE
        ):
            self.worst = max(self.worst, abs(low - 1.0), abs(high - 1.0))
            return True
        self._add_slow(length, offset)
        return False

    def _add_slow(self, length: FloatArray, offset: int) -> None:
        nonfinite = np.isnan(length)
        zero = length <= NORMAL_ZERO_LENGTH
        error = np.abs(length - np.float32(1.0))
        good = ~nonfinite & ~zero
        if bool(np.any(good)):
            self.worst = max(self.worst, float(np.max(error, where=good, initial=0.0)))
        for name, mask in (
            ("nonfinite", nonfinite),
            ("zero", zero),
            ("not_unit", good & (error > NORMAL_UNIT_TOLERANCE)),
        ):
            hits = np.flatnonzero(mask)
            self.counted[name] += int(hits.shape[0])
            if len(self.found[name]) < MAX_SAMPLE_INDICES:
                self.found[name].extend(int(h) + offset for h in hits[:MAX_SAMPLE_INDICES])

    def elements(self, name: str) -> Elements:
        return Elements(
            self.counted[name], self.total, tuple(self.found[name][:MAX_SAMPLE_INDICES])
        )


_ONES32: Final = np.ones(3, dtype=np.float32)
_UNIT_SQ_LOW: Final = (1.0 - NORMAL_UNIT_TOLERANCE) ** 2
_UNIT_SQ_HIGH: Final = (1.0 + NORMAL_UNIT_TOLERANCE) ** 2


def _lengths_of(v: FloatArray) -> FloatArray:
    """float32 row lengths of (m, 3) values (NaN where a component is not finite).

    float32 carries the length to 6e-8 relative, far inside NORMAL_UNIT_TOLERANCE; rows whose
    float32 square overflows (components beyond 1.8e19) are redone in float64."""
    with np.errstate(all="ignore"):
        v32 = np.asarray(v, dtype=np.float32)
        out = np.sqrt((v32 * v32) @ _ONES32)
        bad = np.flatnonzero(~np.isfinite(out))
        if bad.size:
            rows = np.asarray(v[bad], dtype=np.float64)
            finite = np.all(np.isfinite(rows), axis=1)
            _, length, _ = _normalize_rows(np.where(finite[:, None], rows, 0.0))
            out[bad] = np.where(finite, np.minimum(length, np.finfo(np.float32).max), np.nan)
    return out


def _shape_error(mesh: MeshRecord, n_corners: int) -> str | None:
    """Why the normals cannot be expanded to the corners, or None."""
    n = mesh.normals
    assert n is not None
    required = expected_count(n.interpolation, mesh.n_points, mesh.n_faces, n_corners)
    if required is None:
        return f"unknown interpolation {n.interpolation!r}"
    if n.indices is not None:
        idx = n.indices
        out = (idx < 0) | (idx >= n.values.shape[0])
        if bool(np.any(out)):
            return (
                f"{int(np.count_nonzero(out))} of {idx.shape[0]} normal indices are outside "
                f"[0, {n.values.shape[0]})"
            )
    have = n.element_count
    if have != required:
        element = ELEMENT_OF[n.interpolation]
        return (
            f"{have} normals for {n.interpolation} interpolation, which needs {required} "
            f"(one per {element})"
        )
    return None


def _element_of_corners(
    interpolation: str,
    indices: IntArray | None,
    corners: IntArray,
    faces: IntArray,
    points: IntArray,
) -> IntArray:
    """Index into the normals' values of the given corners (with their faces and points)."""
    if interpolation == "constant":
        idx: IntArray = np.zeros(corners.shape[0], dtype=np.int64)
    elif interpolation == "uniform":
        idx = faces
    elif interpolation in ("vertex", "varying"):
        idx = points
    else:
        idx = corners
    return indices[idx] if indices is not None else idx


def _unit_rows(v: FloatArray) -> FloatArray:
    """float64 unit rows; zero rows where not finite or shorter than NORMAL_ZERO_LENGTH."""
    with np.errstate(all="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", v, v))
        ok = np.isfinite(length) & (length > NORMAL_ZERO_LENGTH)
        return np.where(ok[:, None], v / np.where(ok, length, 1.0)[:, None], 0.0)


class _NormalsPass:
    """Per-value facts of the normals; with `orient`, also the flipped faces and the
    smoothing candidates (corners more than SMOOTHING_MAX_ANGLE_DEG from their own face's
    normal), face chunk by face chunk (`faces`).

    FaceVarying, non-indexed normals on a mesh of equal-sized faces (`direct`) are read once,
    chunk by chunk, for everything; other layouts compute the values' lengths first and
    gather them per corner."""

    def __init__(
        self, mesh: MeshRecord, counts: IntArray, fvi: IntArray, k: int | None, orient: bool
    ) -> None:
        n = mesh.normals
        assert n is not None
        self.normals, self.counts, self.fvi, self.k, self.orient = n, counts, fvi, k, orient
        self.values = values = n.values.reshape(-1, 3)
        self.facts = _Facts(values.shape[0])
        self.direct = k is not None and n.interpolation == "faceVarying" and n.indices is None
        self.lengths = None
        if not (self.direct and orient):
            self.lengths = np.zeros(values.shape[0], dtype=np.float32)
            for i in range(0, values.shape[0], _CHUNK):
                self.lengths[i : i + _CHUNK] = _lengths_of(values[i : i + _CHUNK])
                self.facts.add(self.lengths[i : i + _CHUNK], i)
        self.limit = math.cos(math.radians(SMOOTHING_MAX_ANGLE_DEG))
        self.flipped = np.zeros(counts.shape[0], dtype=np.bool_) if orient else None
        self.candidate = np.zeros(fvi.shape[0], dtype=np.bool_) if orient else None

    def faces(
        self,
        f0: int,
        f1: int,
        c0: int,
        c1: int,
        geometric: FloatArray,
        alive: BoolArray,
        base: int = 0,
    ) -> None:
        """Judge the normals of faces f0:f1 (corners c0:c1) against their face normals, face
        f's at `geometric[f - base]` (`alive`: the faces that are judged). Under
        np.errstate(all="ignore")."""
        geometric = geometric[f0 - base : f1 - base]
        flipped, candidate, facts = self.flipped, self.candidate, self.facts
        assert flipped is not None
        assert candidate is not None
        k, limit, values = self.k, self.limit, self.values
        if self.direct and k is not None:
            v = values[c0:c1]
            if facts.add_unit_chunk(v):
                # Every normal of the chunk is unit within NORMAL_UNIT_TOLERANCE: its dot
                # products are its cosines (to 0.1 %, what a renderer that does not
                # renormalize uses), so no lengths, masks or divisions are needed.
                cos = np.einsum("fkj,fj->fk", v.reshape(-1, k, 3), geometric)
                if cos.size and float(cos.min()) >= limit:
                    return  # every corner within the angle: no flip, no candidate
                live = alive[f0:f1]
                score = cos[:, 0] + cos[:, 1]
                for i in range(2, k):
                    score += cos[:, i]
                flipped[f0:f1] = live & (score < NORMAL_FLIP_COS)
                candidate[c0:c1] = ((cos < limit) & live[:, None]).reshape(-1)
                return
        counts, n = self.counts, self.normals
        local = _corner_faces(counts, f0, f1, k)
        if self.direct:
            v = values[c0:c1]
            length = _lengths_of(v)
            facts.add(length, c0)
        else:
            assert self.lengths is not None
            corners = np.arange(c0, c1, dtype=np.int64)
            elem = _element_of_corners(n.interpolation, n.indices, corners, local + f0,
                                       self.fvi[c0:c1])  # fmt: skip
            v, length = np.take(values, elem, axis=0), np.take(self.lengths, elem)
        if k is not None:
            dots = np.einsum("fkj,fj->fk", v.reshape(-1, k, 3), geometric).reshape(-1)
        else:
            dots = np.einsum("ij,ij->i", v, geometric[local])
        ok = np.isfinite(length) & (length > NORMAL_ZERO_LENGTH)
        cos = np.where(ok, dots / np.where(ok, length, np.float32(1.0)), np.float32(0.0))
        if k is not None:
            score = cos.reshape(-1, k).sum(axis=1)
        else:
            score = np.bincount(local, weights=cos, minlength=f1 - f0)
        flipped[f0:f1] = alive[f0:f1] & (score < NORMAL_FLIP_COS)
        candidate[c0:c1] = ok & alive[f0:f1][local] & (cos < limit)

    def every_face(self, geometric: FloatArray, alive: BoolArray) -> None:
        """`faces` over the whole mesh, run by run (geometric: every face's normal)."""
        with np.errstate(all="ignore"):
            size = _NORMALS_CHUNK if self.direct else _CHUNK
            for f0, f1, c0, c1 in _chunks(self.counts, self.k, size):
                self.faces(f0, f1, c0, c1, geometric, alive)

    def result(self) -> tuple[_Facts, BoolArray | None, BoolArray | None]:
        return self.facts, self.flipped, self.candidate


def _normals_pass(
    mesh: MeshRecord,
    counts: IntArray,
    fvi: IntArray,
    k: int | None,
    geometric: FloatArray,
    alive: BoolArray,
    orient: bool,
) -> tuple[_Facts, BoolArray | None, BoolArray | None]:
    """`_NormalsPass` over every face."""
    judged = _NormalsPass(mesh, counts, fvi, k, orient)
    if orient:
        judged.every_face(geometric, alive)
    return judged.result()


def _smoothing_outliers(
    mesh: MeshRecord,
    counts: IntArray,
    fvi: IntArray,
    pts: FloatArray,
    face_normal: Callable[[IntArray], FloatArray],
    alive: BoolArray,
    candidate: BoolArray,
    values: FloatArray,
) -> tuple[BoolArray, float]:
    """Among the candidate corners, those also far from every standard average (unweighted,
    area- and angle-weighted) of the face normals around their point; and the worst angle.
    `face_normal(faces)` gives the unit normals of the given faces, oriented.

    Only the corners of the candidate points are read, so a mesh with a handful of odd
    normals costs a handful of corners here."""
    n = mesh.normals
    assert n is not None
    n_points = pts.shape[0]
    at_candidate = np.zeros(n_points, dtype=np.bool_)
    at_candidate[fvi[candidate]] = True
    near = np.flatnonzero(at_candidate[fvi])
    starts = np.zeros(counts.shape[0], dtype=np.int64)
    if counts.shape[0] > 1:
        starts[1:] = np.cumsum(np.maximum(counts, 0))[:-1]
    face = np.searchsorted(starts, near, side="right") - 1
    size = np.maximum(counts[face], 1)
    first = starts[face]
    nxt = first + np.mod(near - first + 1, size)
    prv = first + np.mod(near - first - 1, size)
    g = face_normal(face).astype(np.float64)  # oriented as the judged normals were
    winding = -g if mesh.orientation == "leftHanded" else g  # the angle's sign follows it
    here = pts[fvi[near]]
    with np.errstate(all="ignore"):
        to_next, to_prev = pts[fvi[nxt]] - here, pts[fvi[prv]] - here
        cross = np.cross(to_next, to_prev)
        angle = np.arctan2(
            np.einsum("ij,ij->i", cross, winding), np.einsum("ij,ij->i", to_next, to_prev)
        )
        area = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    live = alive[face]
    weights = (
        live.astype(np.float64),
        np.where(live & np.isfinite(area), area, 0.0),
        np.where(live & np.isfinite(angle), np.mod(angle, 2.0 * np.pi), 0.0),
    )
    point = fvi[near].astype(np.int64)
    elem = _element_of_corners(n.interpolation, n.indices, near, face, fvi[near])
    unit = _unit_rows(np.asarray(values[elem], dtype=np.float64))
    best = np.einsum("ij,ij->i", unit, g)
    for w in weights:
        summed: FloatArray = np.stack(
            [np.bincount(point, weights=w * g[:, j], minlength=n_points) for j in range(3)], axis=1
        ).astype(np.float64)
        average, _, _ = _normalize_rows(summed)
        best = np.maximum(best, np.einsum("ij,ij->i", unit, average[point]))
    limit = math.cos(math.radians(SMOOTHING_MAX_ANGLE_DEG))
    is_candidate = candidate[near]
    outlier = np.zeros(fvi.shape[0], dtype=np.bool_)
    outlier[near[is_candidate & (best < limit)]] = True
    worst = best[is_candidate]
    worst_deg = float(np.degrees(np.arccos(np.clip(worst.min(), -1.0, 1.0)))) if worst.size else 0.0
    return outlier, worst_deg


# --- the whole mesh ----------------------------------------------------------------------


def check_mesh(mesh: MeshRecord) -> MeshChecks:
    """Every GEO fact of `mesh` (see `MeshChecks`)."""
    counts = mesh.face_vertex_counts
    fvi = mesh.face_vertex_indices
    n_points, n_faces, n_corners = mesh.n_points, mesh.n_faces, int(fvi.shape[0])
    n = mesh.normals
    type_error = n.type_error if n is not None else None
    small = counts < 3
    any_small = bool(np.any(small))
    if not n_faces:
        total = 0
    elif any_small:
        total = int(np.maximum(counts, 0).sum(dtype=np.int64))
    else:
        total = int(counts.sum(dtype=np.int64))
    if total != n_corners:
        return MeshChecks(
            mesh=mesh,
            counts_mismatch=(
                f"faceVertexCounts add up to {total} corners but there are {n_corners} "
                "faceVertexIndices"
            ),
            small_faces=Elements.of(small),
            normals_type_error=type_error,
        )
    k = _uniform_size(counts)
    any_bad = bool(fvi.size) and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points)
    bad_corner = (fvi < 0) | (fvi >= n_points) if any_bad else np.zeros(0, dtype=np.bool_)
    face_bad = np.zeros(n_faces, dtype=np.bool_)
    safe_fvi = fvi
    if any_bad:
        corner_face = np.repeat(np.arange(n_faces), np.maximum(counts, 0))
        face_bad[corner_face[bad_corner]] = True
        del corner_face
        safe_fvi = np.where(bad_corner, 0, fvi)
    face_ok = ~small & ~face_bad if any_small or any_bad else np.ones(n_faces, dtype=np.bool_)
    columns = safe_fvi.reshape(n_faces, k).T if k is not None else None  # (k, n_faces) view
    pts = np.asarray(mesh.points).reshape(-1, 3)
    if pts.shape[0] == 0:
        pts = np.zeros((1, 3), dtype=np.float64)
    shape_error = _shape_error(mesh, n_corners) if n is not None and type_error is None else None
    orient = n is not None and type_error is None and shape_error is None and not any_bad
    orient = orient and not any_small
    # The edge analysis (a sort) runs beside the face and normals work: numpy releases the
    # GIL in both, and together they are most of the time on a big mesh.
    with ThreadPoolExecutor(max_workers=2) as pool:
        # sort and link on the worker while this thread does the faces and the normals,
        # then links beside it
        ready: Future[_LinkJob] = Future()
        edges = pool.submit(_edge_job, safe_fvi, counts, face_ok, k, n_points,
                            bad_corner if any_bad else None, ready)  # fmt: skip
        judged = (
            _NormalsPass(mesh, counts, safe_fvi, k, orient)
            if n is not None and type_error is None
            else None
        )
        left = mesh.orientation == "leftHanded"
        # Judging the normals of each block of faces right after its face normals, while
        # they are in the cache, is what this mesh layout allows (measured: about 5 % of the
        # checks of the 4M-triangle grid, and 48 MiB of face normals never allocated).
        fused = judged is not None and orient and judged.direct and columns is not None
        per_run = max(1, _NORMALS_CHUNK // (k or 1))

        def judge(f0: int, f1: int, rows: FloatArray, _: BoolArray, sound: BoolArray) -> None:
            """The normals of faces f0:f1, whose face normals are `rows` (every face is ok
            when the normals are judged)."""
            assert judged is not None
            assert k is not None
            if left:
                np.negative(rows, out=rows)
            for a in range(f0, f1, per_run):
                b = min(a + per_run, f1)
                judged.faces(a, b, a * k, b * k, rows, sound, base=f0)

        geometric: FloatArray | None
        if fused:  # the face normals are not kept: they are judged block by block
            assert k is not None
            assert columns is not None
            geometric, alive, sound = _uniform_face_normals(pts, columns, k, n_faces, judge)
        else:
            geometric, alive, sound = _face_normals(pts, counts, safe_fvi, k, columns)
        bad_points: BoolArray | None = None
        if pts.dtype.kind == "f" and not math.isfinite(float(pts.sum(dtype=np.float64))):
            # A finite float64 sum proves every coordinate finite (one pass); only a NaN, an
            # infinity or an overflowing float64 sum needs the exact per-point test.
            bad_points = np.asarray(~np.isfinite(pts).all(axis=1), dtype=np.bool_)
        face_nonfinite = None
        if bad_points is not None and bool(np.any(bad_points)):
            touched = bad_points[safe_fvi].astype(np.float64)
            face_nonfinite = np.bincount(np.repeat(np.arange(n_faces), np.maximum(counts, 0)),
                                         weights=touched, minlength=n_faces) > 0  # fmt: skip
        if left and geometric is not None:
            np.negative(geometric, out=geometric)
        alive &= face_ok
        sound &= face_ok
        normals = None
        if judged is not None:
            if orient and geometric is not None:
                judged.every_face(geometric, sound)
            normals = judged.result()
        ready.result().work()
        job, last_corner = edges.result()
        links = job.result()
        unused = last_corner < 0  # before the fan count reuses last_corner
        nonmanifold, flips, nm_points = _fan_facts(
            links, safe_fvi, counts, k, n_points, pool, last_corner
        )
    checks = MeshChecks(
        mesh=mesh,
        small_faces=Elements.of(small),
        bad_indices=Elements.of(bad_corner) if any_bad else Elements(0, n_corners),
        zero_area=Elements.of(
            face_ok & ~alive & links.ok_face
            if face_nonfinite is None
            else face_ok & ~alive & links.ok_face & ~face_nonfinite
        ),
        repeated_vertex=Elements.of(face_ok & ~links.ok_face),
        bad_index_faces=Elements.of(face_bad) if any_bad else Elements(0, n_faces),
        nonfinite_points=(
            Elements.of(bad_points) if bad_points is not None else Elements(0, n_points)
        ),
        nonmanifold_edges=nonmanifold,
        nonmanifold_vertices=Elements.of(nm_points),
        winding_flips=flips,
        unused_points=Elements.of(unused),
        normals_type_error=type_error,
    )

    def face_normal(faces: IntArray) -> FloatArray:
        if geometric is not None:
            return geometric[faces]
        assert k is not None
        assert columns is not None  # a fused pass: the same arithmetic on just these faces
        some, _, _ = _uniform_face_normals(pts, columns[:, faces], k, faces.shape[0])
        assert some is not None
        return -some if left else some

    # sound is a subset of alive: equal counts (no temporaries) mean there is no sliver
    if int(np.count_nonzero(alive)) != int(np.count_nonzero(sound)):
        checks = replace(checks, folded_slivers=Elements.of(
            _folded_slivers(mesh, counts, safe_fvi, face_normal, alive, sound)))  # fmt: skip
    if normals is None:
        return checks
    facts, flipped, candidate = normals
    checks = replace(
        checks,
        normals_count_error=shape_error,
        normals_nonfinite=facts.elements("nonfinite"),
        normals_zero=facts.elements("zero"),
        normals_not_unit=facts.elements("not_unit"),
        max_unit_error=facts.worst,
    )
    if flipped is None or candidate is None:
        return checks
    checks = replace(checks, flipped_faces=Elements.of(flipped))
    if checks.flipped_faces:  # a flipped face's corners are GEO304's, not GEO307's too
        causes, _ = flip_causes(mesh, flipped, sound)
        checks = replace(checks, flip_causes=causes)
        candidate &= ~np.repeat(flipped, np.maximum(counts, 0))
    if not bool(np.any(candidate)):
        return checks
    assert n is not None

    outliers, worst = _smoothing_outliers(
        mesh, counts, safe_fvi, pts, face_normal, sound, candidate, n.values.reshape(-1, 3)
    )
    by_element = _corners_to_elements(n.interpolation, outliers, counts, safe_fvi, n_points)
    return replace(
        checks,
        smoothing_outliers=Elements.of(by_element),
        smoothing_element=ELEMENT_OF.get(n.interpolation, "face-vertex"),
        max_smoothing_deg=worst,
    )


def _corners_to_elements(
    interpolation: str, corners: BoolArray, counts: IntArray, fvi: IntArray, n_points: int
) -> BoolArray:
    """A mask over the elements the interpolation names (points for vertex and varying,
    faces for uniform, the one value for constant) true where any of `corners` is."""
    if interpolation == "faceVarying":
        return corners
    picked = np.flatnonzero(corners)  # the outliers only: a handful on a real mesh
    if interpolation in ("vertex", "varying"):
        mask = np.zeros(n_points, dtype=np.bool_)
        mask[fvi[picked]] = True
        return mask
    if interpolation == "uniform":
        ends = np.cumsum(np.maximum(counts, 0))
        mask = np.zeros(counts.shape[0], dtype=np.bool_)
        mask[np.searchsorted(ends, picked, side="right")] = True
        return mask
    return np.array([picked.size > 0], dtype=np.bool_)  # constant: one value


def flipped_faces(mesh: MeshRecord) -> BoolArray:
    """Every face GEO304 counts as flipped, as a mask (`check_mesh` keeps only the count and
    the first few). For a mesh with valid topology and normals; else no face."""
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    none = np.zeros(mesh.n_faces, dtype=np.bool_)
    n = mesh.normals
    if n is None or n.type_error is not None or _shape_error(mesh, int(fvi.shape[0])):
        return none
    if bool(np.any(counts < 3)) or (fvi.size and (fvi.min() < 0 or fvi.max() >= mesh.n_points)):
        return none
    k = _uniform_size(counts)
    columns = fvi.reshape(mesh.n_faces, k).T if k is not None else None
    pts = np.asarray(mesh.points).reshape(-1, 3)
    geometric, _, sound = _face_normals(pts, counts, fvi, k, columns)
    if mesh.orientation == "leftHanded":
        np.negative(geometric, out=geometric)
    _, flipped, _ = _normals_pass(mesh, counts, fvi, k, geometric, sound, True)
    return flipped if flipped is not None else none


def flipped_by_cause(mesh: MeshRecord) -> tuple[BoolArray, BoolArray, FlipCauses]:
    """(every face GEO304 counts as flipped, the faces of the shells whose winding is the
    likely fault, the causes), as `check_mesh` judges them (see `flip_causes`)."""
    flipped = flipped_faces(mesh)
    if not bool(np.any(flipped)):
        return flipped, flipped.copy(), FlipCauses()
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    k = _uniform_size(counts)
    columns = fvi.reshape(mesh.n_faces, k).T if k is not None else None
    _, _, sound = _face_normals(np.asarray(mesh.points).reshape(-1, 3), counts, fvi, k, columns)
    causes, winding = flip_causes(mesh, flipped, sound)
    return flipped, winding, causes


# --- flipped faces: the normals' fault or the winding's ---------------------------------


WINDING_SHARE: Final = 0.8
"""A shell (faces joined by consistently wound edges) whose normals oppose its winding on at
least this share of its judged faces is consistently reversed: faces are judged one by one,
so normals broken face by face (hand edits, a bad merge) almost never reach it, while a
reversed winding or a wrong `orientation` gives 100 % less the faces whose normals are
broken too. The same share of the whole mesh's judged faces in such shells makes
`orientation` the likely fault (flipping it fixes at least this share)."""

WINDING_MIN_SHELL_FACES: Final = 2
"""An open shell separated from the rest of the mesh only by boundaries needs at least this
many judged faces for its reversal to count as a winding fault: one face whose normal
opposes its winding shows no consistency (in a triangle soup every face is a shell)."""

WINDING_MAJORITY: Final = 0.5
"""A closed shell wound inwards (negative signed volume) is wound against its normals when
more than this share of its judged faces are flipped, i.e. when most of its normals point
outwards; below it, the shell is an inside-out one on purpose (a room seen from inside) and
its few flipped faces are the normals' fault."""

CLOSED_VOLUME_REL: Final = 1e-6
"""A closed shell's signed volume decides which side is outside only when |volume| is at
least this times area^1.5 (a sphere's ratio is 0.094): below it the shell is flat (a
doubled sheet) and has no inside; it is then judged as an open shell."""


@dataclass(frozen=True, slots=True)
class FlipCauses:
    """Why a mesh's flipped faces (GEO304) are flipped, shell by shell."""

    flipped: int = 0
    """Flipped faces (GEO304's count)."""
    judged: int = 0
    """Faces judged (with an area, not slivers)."""
    winding: int = 0
    """Flipped faces in shells whose winding, not whose normals, is the likely fault."""
    shells: int = 0
    """Shells of the mesh (faces joined across consistently wound manifold edges)."""
    reversed_shells: int = 0
    """Shells consistently against their normals because of their winding."""
    whole_mesh: bool = False
    """The winding-fault shells hold at least WINDING_SHARE of the judged faces: flipping
    `orientation` is the repair."""

    @property
    def likely_cause(self) -> str:
        """`normals`, `winding` (every flipped face) or `mixed`."""
        if self.winding == 0:
            return "normals"
        return "winding" if self.winding == self.flipped else "mixed"


def _face_links(
    counts: IntArray, fvi: IntArray, n_points: int
) -> tuple[IntArray, IntArray, BoolArray, BoolArray]:
    """(face a, face b) of every manifold edge both faces wind consistently; faces with an
    edge that is not such a pair (open, non-manifold, or same-direction); faces with a
    same-direction edge (a winding seam). For a mesh with valid topology."""
    n_faces = counts.shape[0]
    fid = np.repeat(np.arange(n_faces, dtype=np.int64), counts)
    a = fvi.astype(np.int64)
    b = a[_next_corners(counts, np.int64)]
    key = np.minimum(a, b) * np.int64(max(n_points, 1)) + np.maximum(a, b)
    m = key.shape[0]
    bits = max(1, (m - 1).bit_length())
    room = _KEY_BITS - bits
    if room > 0 and max(n_points, 1) ** 2 < (1 << room):  # the half-edge in the low bits
        packed = (key << np.int64(bits)) | np.arange(m, dtype=np.int64)
        packed.sort()
        order = packed & np.int64((1 << bits) - 1)
        ks = packed >> np.int64(bits)
        del packed
    else:
        order = np.argsort(key, kind="stable")
        ks = key[order]
    start = np.ones(m, dtype=np.bool_)
    start[1:] = ks[1:] != ks[:-1]
    run = np.cumsum(start) - 1
    length = np.bincount(run)[run] if m else np.zeros(0, dtype=np.int64)
    first = np.flatnonzero(start & (length == 2))
    h1, h2 = order[first], order[first + 1]
    real = a[h1] != b[h1]
    forward = a < b
    consistent = real & (forward[h1] != forward[h2])
    paired = np.zeros(m, dtype=np.bool_)
    paired[h1[consistent]] = True
    paired[h2[consistent]] = True
    open_face = np.zeros(n_faces, dtype=np.bool_)
    open_face[fid[~paired]] = True
    seam = real & ~consistent
    seam_face = np.zeros(n_faces, dtype=np.bool_)
    seam_face[fid[h1[seam]]] = True
    seam_face[fid[h2[seam]]] = True
    return fid[h1[consistent]], fid[h2[consistent]], open_face, seam_face


def shells_of(n_faces: int, fa: IntArray, fb: IntArray) -> IntArray:
    """A shell label per face (0..n-1, in order of each shell's first face) for the graph of
    faces joined by the pairs (fa, fb): hooking and pointer jumping, vectorized."""
    parent = np.arange(n_faces, dtype=np.int64)
    while fa.size:
        pa, pb = parent[fa], parent[fb]
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        differ = lo != hi
        if not bool(np.any(differ)):
            break
        np.minimum.at(parent, hi[differ], lo[differ])
        while True:
            jumped = parent[parent]
            if bool(np.array_equal(jumped, parent)):
                break
            parent = jumped
    _, labels = np.unique(parent, return_inverse=True)
    return np.asarray(labels, dtype=np.int64).reshape(-1)


def _shell_volumes(
    pts: FloatArray, counts: IntArray, fvi: IntArray, shell: IntArray, n_shells: int
) -> tuple[FloatArray, FloatArray]:
    """Signed volume (right-handed winding) and area of every shell, by fans of triangles
    from each face's first corner, relative to each shell's mean point (precision)."""
    fid = np.repeat(np.arange(counts.shape[0], dtype=np.int64), counts)
    p = np.asarray(pts, dtype=np.float64)[fvi]
    corner_shell = shell[fid]
    weight = np.bincount(corner_shell, minlength=n_shells).astype(np.float64)
    centre = np.stack([np.bincount(corner_shell, weights=p[:, j], minlength=n_shells)
                       for j in range(3)], axis=1) / np.maximum(weight, 1.0)[:, None]  # fmt: skip
    p -= centre[corner_shell]
    starts = np.zeros(counts.shape[0], dtype=np.int64)
    starts[1:] = np.cumsum(counts)[:-1]
    nxt = _next_corners(counts, np.int64)
    origin = p[starts[fid]]
    cross = np.cross(p - origin, p[nxt] - origin)
    volume = np.einsum("ij,ij->i", origin, cross) / 6.0
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    volumes = np.bincount(corner_shell, weights=volume, minlength=n_shells)
    areas = np.bincount(corner_shell, weights=area, minlength=n_shells)
    return np.asarray(volumes, dtype=np.float64), np.asarray(areas, dtype=np.float64)


def flip_causes(
    mesh: MeshRecord, flipped: BoolArray, judged: BoolArray
) -> tuple[FlipCauses, BoolArray]:
    """The causes of the `flipped` faces (among the `judged` ones) and the mask of the faces
    of winding-fault shells (flipped or not). A shell is consistently reversed when at least
    WINDING_SHARE of its judged faces are flipped; its winding (not its normals) is the
    likely fault when:

    * it is closed and solid: its signed volume with `orientation` is negative (the winding
      points inwards) and more than WINDING_MAJORITY of its judged faces are flipped (most
      normals point outwards), whatever WINDING_SHARE says; a positive volume puts every
      flipped face on the normals, or
    * it is open (or flat) and meets the rest of the mesh at same-direction edges, or has at
      least WINDING_MIN_SHELL_FACES judged faces, or the whole mesh is reversed.

    For a mesh with valid topology; only computed when some face is flipped."""
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
    n_faces = counts.shape[0]
    none = np.zeros(n_faces, dtype=np.bool_)
    n_flipped, n_judged = int(np.count_nonzero(flipped)), int(np.count_nonzero(judged))
    if n_flipped == 0:
        return FlipCauses(0, n_judged), none
    fa, fb, open_face, seam_face = _face_links(counts, fvi, mesh.n_points)
    shell = shells_of(n_faces, fa, fb)
    n_shells = int(shell.max()) + 1 if n_faces else 0
    judged_in = np.bincount(shell, weights=judged, minlength=n_shells)
    flipped_in = np.bincount(shell, weights=flipped & judged, minlength=n_shells)
    reversed_ = (judged_in > 0) & (flipped_in >= WINDING_SHARE * judged_in)
    whole = n_flipped >= WINDING_SHARE * max(n_judged, 1)
    is_open = np.bincount(shell, weights=open_face, minlength=n_shells) > 0
    seamed = np.bincount(shell, weights=seam_face, minlength=n_shells) > 0
    winding = reversed_ & (seamed | (judged_in >= WINDING_MIN_SHELL_FACES) | whole)
    closed = (flipped_in > 0) & ~is_open
    if bool(np.any(closed)):
        with np.errstate(all="ignore"):
            volume, area = _shell_volumes(mesh.points, counts, fvi, shell, n_shells)
        if mesh.orientation == "leftHanded":
            volume = -volume
        solid = closed & (np.abs(volume) >= CLOSED_VOLUME_REL * area**1.5) & (area > 0)
        # a solid's inside is known: wound inwards with most normals outwards, the winding
        # is at fault; wound outwards, the flipped faces' normals are
        majority = flipped_in > WINDING_MAJORITY * judged_in
        winding = np.where(solid, (volume < 0) & majority, winding)
    mask = winding[shell]
    in_winding = int(np.count_nonzero(judged & mask))
    causes = FlipCauses(
        flipped=n_flipped,
        judged=n_judged,
        winding=int(np.count_nonzero(flipped & mask)),
        shells=n_shells,
        reversed_shells=int(np.count_nonzero(winding)),
        whole_mesh=in_winding >= WINDING_SHARE * max(n_judged, 1) and in_winding > 0,
    )
    return causes, mask


# --- folded slivers ----------------------------------------------------------------------


FOLDED_SLIVER_COS: Final = 0.0
"""GEO315: a sliver (a face thinner than SLIVER_REL) is folded when its winding's normal
makes more than 90° with the sum of the normals of the judged faces around its corners: it
lies back over its neighbours, and its normal (anything a renderer or a repair derives from
it) points into the surface."""


def _folded_slivers(
    mesh: MeshRecord,
    counts: IntArray,
    fvi: IntArray,
    face_normal: Callable[[IntArray], FloatArray],
    alive: BoolArray,
    sound: BoolArray,
) -> BoolArray:
    """The slivers (alive, not sound) folded back over the judged faces around them.
    `face_normal(faces)` gives oriented unit normals. Reads only the corners at the
    slivers' points."""
    thin = np.flatnonzero(alive & ~sound)
    out = np.zeros(counts.shape[0], dtype=np.bool_)
    if thin.size == 0:
        return out
    c = np.maximum(counts, 0)
    starts = np.zeros(counts.shape[0], dtype=np.int64)
    if counts.shape[0] > 1:
        starts[1:] = np.cumsum(c)[:-1]
    sizes = c[thin]
    owner = np.repeat(np.arange(thin.shape[0], dtype=np.int64), sizes)
    offset = np.arange(owner.shape[0], dtype=np.int64) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    thin_corners = starts[thin][owner] + offset
    n_points = mesh.n_points
    at = np.zeros(max(n_points, 1), dtype=np.bool_)
    at[fvi[thin_corners]] = True
    near = np.flatnonzero(at[fvi])
    face = np.searchsorted(starts, near, side="right") - 1
    keep = sound[face]
    near, face = near[keep], face[keep]
    g = face_normal(face).astype(np.float64) if face.size else np.zeros((0, 3))
    point = fvi[near].astype(np.int64)
    around = np.stack([np.bincount(point, weights=g[:, j], minlength=n_points)
                       for j in range(3)], axis=1)  # fmt: skip
    summed = np.zeros((thin.shape[0], 3), dtype=np.float64)
    np.add.at(summed, owner, around[fvi[thin_corners]])
    own = face_normal(thin).astype(np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", summed, summed))
    with np.errstate(all="ignore"):
        cos = np.einsum("ij,ij->i", summed, own) / np.where(length > 0, length, 1.0)
    out[thin[(length > 0) & (cos < FOLDED_SLIVER_COS)]] = True
    return out


def face_soundness(mesh: MeshRecord) -> tuple[BoolArray, BoolArray]:
    """(faces with an area, faces judged: with an area and not slivers), as `check_mesh`
    tells them, for a mesh with valid topology."""
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    k = _uniform_size(counts)
    columns = fvi.reshape(mesh.n_faces, k).T if k is not None else None
    pts = np.asarray(mesh.points).reshape(-1, 3)
    if pts.shape[0] == 0:
        pts = np.zeros((1, 3), dtype=np.float64)
    _, alive, sound = _face_normals(pts, counts, fvi, k, columns)
    return alive, sound
