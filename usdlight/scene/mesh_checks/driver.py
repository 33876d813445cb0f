"""`check_mesh`: every GEO fact of one mesh in one pass, vectorized; the tuning lives here.

The facts themselves are `facts`, `topology`, `winding` and `usdlight.scene.geometry.newell`;
this module decides how much of a mesh each of them sees at once, on which thread, and
which it fuses, and nothing else:

* **Runs** (the `_*_CHUNK` sizes below): work is done in runs small enough that their
  temporaries stay in the processor's cache, so a 4M-triangle mesh holds few corner-sized
  arrays (freshly touched memory costs page faults, more than the arithmetic done on it).
* **Threads**: a mesh of at least `_THREAD_MIN_CORNERS` corners uses two (numpy releases the
  GIL): one packs, sorts and links the half-edge keys (`topology.linked_half_edges`, range
  of points by range, `_SORT_BUCKET`) while the other does the faces and the normals; then
  the fans are walked on both. A smaller mesh is checked on the calling thread: a thread
  hand-off costs more than its whole check.
* **The fused pass**: meshes whose faces all have the same number of corners (all
  triangles, all quads) have their face normals computed block by block and the authored
  normals judged against each block at once, while it is in the cache; a half-edge's face
  and corner then come back from its key without a division.

Comparisons are made in the mesh's local space: a mirroring (negative-determinant) world
transform flips both the winding's normal and the transformed normals, and renderers flip
the front face with it, so local agreement is world agreement.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Final

import numpy as np

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import face_chunks, face_normals_with_edges, newell
from usdlight.scene.mesh_checks import facts, topology
from usdlight.scene.mesh_checks.records import (
    ELEMENT_OF,
    Elements,
    FlipCauses,
    MeshChecks,
)
from usdlight.scene.mesh_checks.winding import flip_causes
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    FACE_AREA_REL,
    FACE_AREA_REL32,
    MAX_SAMPLE_INDICES,
    NORMAL_UNIT_TOLERANCE,
)

_CHUNK: Final = 1 << 20
"""Corners handled at once on the general path: (2^20, 3) float64 blocks are 24 MiB."""
_NORMALS_CHUNK: Final = 1 << 16
"""Corners checked at once on the direct normals path (faceVarying, not indexed, equal-sized
faces): 768 KiB of normals, read twice while still in the processor's cache (faster than
runs of 2^20)."""
_FACE_CHUNK: Final = 1 << 16
"""Faces handled at once on the uniform path: a dozen 512 KiB float64 columns, which stay
in the processor's cache (64K faces a run is faster than 256K or 1M)."""
_LINK_CHUNK: Final = 1 << 18
"""Sorted half-edges linked at once: a chunk's temporaries stay in the processor's cache
(no slower than runs of 2^16 or 2^20)."""
_WALK_CHUNK: Final = 1 << 16
"""Fans walked at once: many runs share out evenly between the two threads, and each walk
step's arrays stay in the processor's cache (no slower than two halves)."""
_KEY_CHUNK: Final = 1 << 18
"""Corners keyed at once: the chunk's few int32 and int64 temporaries (1-2 MiB each) stay in
the processor's cache (no slower than runs of 2^20)."""
_SORT_BUCKET: Final = 1 << 21
"""Half-edges sorted and linked at once (`topology.linked_half_edges`): 2^21 int64 keys are
16 MiB, where a 4M-triangle mesh's 12M keys at once were 96 MiB (its traced peak 2^21:
166 MB, 2^22: 197 MB, all at once: 256 MB). A well-ordered mesh reads each run of corners
for about one range of points only; the ranges cost a few tenths of a second of CPU more
than one sort of everything on the 4M grid, for the memory (lint's, within 2x the floor)."""
_THREAD_MIN_CORNERS: Final = 1 << 16
"""Meshes with fewer corners are checked on the calling thread: starting, feeding and
joining a worker costs more than the edge work it would take over (on a mesh of a few
hundred faces, several times the whole check)."""

_ONES32: Final = np.ones(3, dtype=np.float32)
_UNIT_SQ_LOW: Final = (1.0 - NORMAL_UNIT_TOLERANCE) ** 2
_UNIT_SQ_HIGH: Final = (1.0 + NORMAL_UNIT_TOLERANCE) ** 2
"""GEO301's band, squared: a chunk of squared lengths inside it holds no GEO301/302 fact."""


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


def uniform_size(counts: IntArray) -> int | None:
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
    """Unit Newell normals (float32) and whether each face has area, for k-gons, block by
    block of _FACE_CHUNK faces (`newell.newell_sums`).

    The sums are made in the points' own precision: float32 points are subtracted exactly
    when near each other (Sterbenz), and their cross products resolve a face down to an area
    of FACE_AREA_REL32 of its squared size, the most float32 can tell from zero. With
    `then`, the normals are not kept: `then(f0, f1, rows, alive, sound)` gets each block's
    normals (`rows`, faces f0:f1) while they are still in the processor's cache, and None is
    returned in their place."""
    keep = then is None
    normals = np.zeros((n_faces if keep else min(n_faces, _FACE_CHUNK), 3), dtype=np.float32)
    alive = np.zeros(n_faces, dtype=np.bool_)
    sound = np.zeros(n_faces, dtype=np.bool_)
    single = pts.dtype == np.float32
    rel = FACE_AREA_REL32 if single else FACE_AREA_REL
    cols = newell.point_columns(pts, np.float32 if single else np.float64)
    for f0 in range(0, n_faces, _FACE_CHUNK):
        f1 = min(f0 + _FACE_CHUNK, n_faces)
        nx, ny, nz, edge_sq = newell.newell_sums(cols, [columns[i, f0:f1] for i in range(k)])
        rows = normals[f0:f1] if keep else normals[: f1 - f0]
        alive[f0:f1], sound[f0:f1] = newell.unit_block(nx, ny, nz, edge_sq, rel, rows)
        if then is not None:
            with np.errstate(all="ignore"):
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
        sound = alive & newell.judged(2.0 * areas, edge_sq)
    return normals.astype(np.float32), alive, sound


# --- normals -----------------------------------------------------------------------------


_FACTS: Final = ("nonfinite", "zero", "not_unit")


@dataclass
class _Facts:
    """Counts and first indices of the per-value normal facts (`facts.normal_faults`),
    accumulated chunk by chunk."""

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
        # The chunk's extremes hold no fault: neither does any length between them.
        extremes = facts.normal_faults(np.array([low, high], dtype=np.float32))
        if not bool(np.any(extremes.nonfinite | extremes.zero | extremes.not_unit)):
            self.worst = max(self.worst, abs(low - 1.0), abs(high - 1.0))
            return True
        self._add_slow(length, offset)
        return False

    def _add_slow(self, length: FloatArray, offset: int) -> None:
        faults = facts.normal_faults(length)
        good = ~faults.nonfinite & ~faults.zero
        if bool(np.any(good)):
            self.worst = max(self.worst, float(np.max(faults.error, where=good, initial=0.0)))
        for name, mask in (
            ("nonfinite", faults.nonfinite),
            ("zero", faults.zero),
            ("not_unit", faults.not_unit),
        ):
            hits = np.flatnonzero(mask)
            self.counted[name] += int(hits.shape[0])
            if len(self.found[name]) < MAX_SAMPLE_INDICES:
                self.found[name].extend(int(h) + offset for h in hits[:MAX_SAMPLE_INDICES])

    def elements(self, name: str) -> Elements:
        return Elements(
            self.counted[name], self.total, tuple(self.found[name][:MAX_SAMPLE_INDICES])
        )


class _NormalsPass:
    """Per-value facts of the normals; with `orient`, also the flipped faces (GEO304) and the
    smoothing candidates (GEO307: corners far from their own face's normal), face chunk by
    face chunk (`faces`).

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
                self.lengths[i : i + _CHUNK] = facts.normal_lengths(values[i : i + _CHUNK])
                self.facts.add(self.lengths[i : i + _CHUNK], i)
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
        flipped, candidate, found = self.flipped, self.candidate, self.facts
        assert flipped is not None
        assert candidate is not None
        k, values = self.k, self.values
        if self.direct and k is not None:
            v = values[c0:c1]
            if found.add_unit_chunk(v):
                # Every normal of the chunk is unit within NORMAL_UNIT_TOLERANCE: its dot
                # products are its cosines (to 0.1 %, what a renderer that does not
                # renormalize uses), so no lengths, masks or divisions are needed.
                cos = np.einsum("fkj,fj->fk", v.reshape(-1, k, 3), geometric)
                if cos.size and float(cos.min()) >= facts.SMOOTHING_COS:
                    return  # every corner within the angle: no flip, no candidate
                live = alive[f0:f1]
                score = cos[:, 0] + cos[:, 1]
                for i in range(2, k):
                    score += cos[:, i]
                flipped[f0:f1] = facts.flipped(score, live)
                candidate[c0:c1] = facts.far_from_face(cos, live[:, None]).reshape(-1)
                return
        counts, n = self.counts, self.normals
        local = topology.corner_faces(counts, f0, f1, k)
        if self.direct:
            v = values[c0:c1]
            length = facts.normal_lengths(v)
            found.add(length, c0)
        else:
            assert self.lengths is not None
            corners = np.arange(c0, c1, dtype=np.int64)
            elem = facts.element_of_corners(n.interpolation, n.indices, corners, local + f0,
                                            self.fvi[c0:c1])  # fmt: skip
            v, length = np.take(values, elem, axis=0), np.take(self.lengths, elem)
        if k is not None:
            dots = np.einsum("fkj,fj->fk", v.reshape(-1, k, 3), geometric).reshape(-1)
        else:
            dots = np.einsum("ij,ij->i", v, geometric[local])
        ok = facts.usable_normals(length)
        cos = np.where(ok, dots / np.where(ok, length, np.float32(1.0)), np.float32(0.0))
        if k is not None:
            score = cos.reshape(-1, k).sum(axis=1)
        else:
            score = np.bincount(local, weights=cos, minlength=f1 - f0)
        flipped[f0:f1] = facts.flipped(score, alive[f0:f1])
        candidate[c0:c1] = facts.far_from_face(cos, ok & alive[f0:f1][local])

    def every_face(self, geometric: FloatArray, alive: BoolArray) -> None:
        """`faces` over the whole mesh, run by run (geometric: every face's normal)."""
        with np.errstate(all="ignore"):
            size = _NORMALS_CHUNK if self.direct else _CHUNK
            for f0, f1, c0, c1 in _chunks(self.counts, self.k, size):
                self.faces(f0, f1, c0, c1, geometric, alive)

    def result(self) -> tuple[_Facts, BoolArray | None, BoolArray | None]:
        return self.facts, self.flipped, self.candidate


# --- edges -------------------------------------------------------------------------------


def _links(
    fvi: IntArray, counts: IntArray, face_ok: BoolArray, k: int | None, n_points: int
) -> topology.Links:
    """The half-edges sorted and linked, range by range (`topology.linked_half_edges`)."""
    return topology.linked_half_edges(fvi, counts, face_ok, k, n_points, _KEY_CHUNK,
                                      _LINK_CHUNK, _SORT_BUCKET)  # fmt: skip


def _edge_job(
    fvi: IntArray,
    counts: IntArray,
    face_ok: BoolArray,
    k: int | None,
    n_points: int,
    bad_corner: BoolArray | None,
) -> tuple[topology.Links, IntArray]:
    """On the worker: sort and link the half-edges, then find every point's last corner."""
    links = _links(fvi, counts, face_ok, k, n_points)
    return links, topology.last_corners(fvi, bad_corner, n_points, _CHUNK)


# --- the whole mesh ----------------------------------------------------------------------


def check_mesh(mesh: MeshRecord) -> MeshChecks:
    """Every GEO fact of `mesh` (see `MeshChecks`)."""
    counts = mesh.face_vertex_counts
    fvi = mesh.face_vertex_indices
    n_points, n_faces, n_corners = mesh.n_points, mesh.n_faces, int(fvi.shape[0])
    n = mesh.normals
    type_error = n.type_error if n is not None else None
    small = facts.small_faces(counts)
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
    k = uniform_size(counts)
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
    shape_error = (
        facts.normals_shape_error(mesh, n_corners) if n is not None and type_error is None
        else None
    )  # fmt: skip
    orient = n is not None and type_error is None and shape_error is None and not any_bad
    orient = orient and not any_small
    # A big mesh's edge analysis (a sort) runs beside its face and normals work: numpy
    # releases the GIL in both, and together they are most of the time on a big mesh.
    pool = ThreadPoolExecutor(max_workers=2) if n_corners >= _THREAD_MIN_CORNERS else None
    try:
        edges = None
        if pool is not None:
            # sort and link on the worker while this thread does the faces and the normals
            edges = pool.submit(_edge_job, safe_fvi, counts, face_ok, k, n_points,
                                bad_corner if any_bad else None)  # fmt: skip
        judged = (
            _NormalsPass(mesh, counts, safe_fvi, k, orient)
            if n is not None and type_error is None
            else None
        )
        left = mesh.orientation == "leftHanded"
        # Judging the normals of each block of faces right after its face normals, while
        # they are in the cache, is what this mesh layout allows (a few per cent of the
        # checks of a big grid, and its face normals are never allocated).
        fused = judged is not None and orient and columns is not None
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
        bad_points = facts.nonfinite_points(pts)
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
        if edges is not None:
            links, last_corner = edges.result()
        else:
            links, last_corner = _edge_job(safe_fvi, counts, face_ok, k, n_points,
                                           bad_corner if any_bad else None)  # fmt: skip
        unused = facts.unused_points(last_corner)  # before the fan count reuses last_corner
        nonmanifold, flips, nm_points = topology.fan_facts(
            links, safe_fvi, counts, k, n_points, pool, last_corner, _WALK_CHUNK
        )
    finally:
        if pool is not None:
            pool.shutdown()
    checks = MeshChecks(
        mesh=mesh,
        small_faces=Elements.of(small),
        bad_indices=Elements.of(bad_corner) if any_bad else Elements(0, n_corners),
        zero_area=Elements.of(facts.zero_area(face_ok, alive, links.ok_face, face_nonfinite)),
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
            facts.folded_slivers(mesh, counts, safe_fvi, face_normal, alive, sound)))  # fmt: skip
    if normals is None:
        return checks
    found, flipped, candidate = normals
    checks = replace(
        checks,
        normals_count_error=shape_error,
        normals_nonfinite=found.elements("nonfinite"),
        normals_zero=found.elements("zero"),
        normals_not_unit=found.elements("not_unit"),
        max_unit_error=found.worst,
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

    outliers, worst = facts.smoothing_outliers(
        mesh, counts, safe_fvi, pts, face_normal, sound, candidate, n.values.reshape(-1, 3)
    )
    by_element = facts.corners_to_elements(n.interpolation, outliers, counts, safe_fvi, n_points)
    return replace(
        checks,
        smoothing_outliers=Elements.of(by_element),
        smoothing_element=ELEMENT_OF.get(n.interpolation, "face-vertex"),
        max_smoothing_deg=worst,
    )


# --- masks for `usdlight fix` ------------------------------------------------------------


def _valid_for_normals(mesh: MeshRecord) -> bool:
    """A mesh whose topology is valid and whose normals match it (GEO304 judges it)."""
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    n = mesh.normals
    if n is None or n.type_error is not None:
        return False
    if facts.normals_shape_error(mesh, int(fvi.shape[0])):
        return False
    if bool(np.any(counts < 3)):
        return False
    return not (fvi.size and (fvi.min() < 0 or fvi.max() >= mesh.n_points))


def _soundness(mesh: MeshRecord) -> tuple[FloatArray, BoolArray, BoolArray, int | None]:
    """(face normals, alive, sound, k) as `check_mesh` computes them (topology valid)."""
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    k = uniform_size(counts)
    columns = fvi.reshape(mesh.n_faces, k).T if k is not None else None
    pts = np.asarray(mesh.points).reshape(-1, 3)
    if pts.shape[0] == 0:
        pts = np.zeros((1, 3), dtype=np.float64)
    geometric, alive, sound = _face_normals(pts, counts, fvi, k, columns)
    return geometric, alive, sound, k


def flipped_faces(mesh: MeshRecord) -> BoolArray:
    """Every face GEO304 counts as flipped, as a mask (`check_mesh` keeps only the count and
    the first few). For a mesh with valid topology and normals; else no face."""
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    none = np.zeros(mesh.n_faces, dtype=np.bool_)
    if not _valid_for_normals(mesh):
        return none
    geometric, _, sound, k = _soundness(mesh)
    if mesh.orientation == "leftHanded":
        np.negative(geometric, out=geometric)
    judged = _NormalsPass(mesh, counts, fvi, k, True)
    judged.every_face(geometric, sound)
    _, flipped, _ = judged.result()
    return flipped if flipped is not None else none


def flipped_by_cause(mesh: MeshRecord) -> tuple[BoolArray, BoolArray, FlipCauses]:
    """(every face GEO304 counts as flipped, the faces of the shells whose winding is the
    likely fault, the causes), as `check_mesh` judges them (see `winding.flip_causes`)."""
    flipped = flipped_faces(mesh)
    if not bool(np.any(flipped)):
        return flipped, flipped.copy(), FlipCauses()
    _, _, sound, _ = _soundness(mesh)
    causes, winding = flip_causes(mesh, flipped, sound)
    return flipped, winding, causes


def face_soundness(mesh: MeshRecord) -> tuple[BoolArray, BoolArray]:
    """(faces with an area, faces judged: with an area and not slivers), as `check_mesh`
    tells them, for a mesh with valid topology."""
    _, alive, sound, _ = _soundness(mesh)
    return alive, sound
