"""Many small meshes as one: concatenated arrays, so that a vectorised pass runs once over all.

A stage of thousands of 200-triangle meshes spends its time in numpy's per-call overhead,
not in arithmetic, when each mesh is handled alone. `batches` groups the meshes into runs of
bounded size (big meshes alone); `batch_meshes` stacks a run into one `MeshBatch` whose face
indices point into the stacked points, so that every function of `usdlight.scene.geometry`
(Newell normals, corner topology, per-point sums) works on it unchanged; `MeshBatch` maps
the results back to the members (`per_member_sum`, `member_of_face`, `span`).

Typical use::

    for run in batches(meshes):
        batch = batch_meshes([meshes[i] for i in run])
        normals, areas, _ = newell.face_normals(
            newell.point_columns(batch.points), batch.face_counts, batch.face_indices)
        zero_area_faces = batch.per_member_sum(areas == 0.0)      # (M,) one per member

Pure numpy; a member is anything with ``points``, ``face_vertex_counts`` and
``face_vertex_indices`` (a `usdlight.scene.model.MeshRecord`, or `MeshArrays`), and an
optional ``normals`` primvar (``values``, ``interpolation``, ``indices``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Final, Literal, Protocol

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray

BATCH_CORNERS: Final = 1 << 16
"""Corners a batch of small meshes holds at most (`batches`): about a hundred 200-triangle
meshes, so that each numpy call of a vectorised pass works on tens of thousands of elements
(its fixed cost, microseconds, is then negligible) while a batch's few (corners, 3) float64
temporaries (1.5 MiB each) stay in the processor's cache. A mesh of at least this many
corners is a batch of its own: it is big enough to be vectorised alone."""

Level = Literal["point", "face", "corner"]
"""Which elements a per-element array is over."""


class PrimvarLike(Protocol):
    """What `batch_meshes` reads of a normals primvar (`usdlight.scene.model.PrimvarData`)."""

    @property
    def values(self) -> np.ndarray[Any, Any]: ...
    @property
    def interpolation(self) -> str: ...
    @property
    def indices(self) -> IntArray | None: ...


class MeshLike(Protocol):
    """What `batches` and `batch_meshes` read of a mesh (`usdlight.scene.model.MeshRecord`)."""

    @property
    def points(self) -> FloatArray: ...
    @property
    def face_vertex_counts(self) -> IntArray: ...
    @property
    def face_vertex_indices(self) -> IntArray: ...


@dataclass(frozen=True)
class MeshArrays:
    """A plain mesh (for callers and tests without a `MeshRecord`)."""

    points: FloatArray
    face_vertex_counts: IntArray
    face_vertex_indices: IntArray
    normals: PrimvarLike | None = None


@dataclass(frozen=True)
class MeshBatch:
    """M meshes stacked into one mesh (see the module docstring).

    Member ``m`` owns points ``point_offsets[m]:point_offsets[m+1]``, faces
    ``face_offsets[m]:face_offsets[m+1]`` and corners ``corner_offsets[m]:corner_offsets[m+1]``
    of the stacked arrays; its face indices are shifted by ``point_offsets[m]``.
    """

    points: FloatArray
    """(P, 3) the members' points, stacked in their common dtype (float32 stays float32)."""
    face_counts: IntArray
    """(F,) int64 the members' face vertex counts, stacked."""
    face_indices: IntArray
    """(C,) int64 the members' face vertex indices, each shifted by its member's point offset."""
    point_offsets: IntArray
    """(M+1,) int64"""
    face_offsets: IntArray
    """(M+1,) int64"""
    corner_offsets: IntArray
    """(M+1,) int64"""
    normals: FloatArray | None = None
    """The members' normals stacked (indexed ones expanded through their indices) when every
    member has normals of one interpolation, each with the count it requires; else None.
    Rows are per member (constant: one row per member), face (uniform), point (vertex,
    varying) or corner (faceVarying)."""
    normals_interpolation: str | None = None
    """The members' common normals interpolation when `normals` is set, else None."""

    @property
    def n_members(self) -> int:
        return int(self.point_offsets.shape[0] - 1)

    def offsets(self, level: Level) -> IntArray:
        """The (M+1,) offsets of `level` ("point", "face" or "corner")."""
        return {
            "point": self.point_offsets,
            "face": self.face_offsets,
            "corner": self.corner_offsets,
        }[level]

    def per_member_sum(self, values: npt.ArrayLike, level: Level = "face") -> np.ndarray[Any, Any]:
        """Sum of per-element `values` ((n,) or (n, k), n the batch's elements of `level`)
        over each member's elements: (M,) or (M, k); 0 for a member with no element.
        Booleans are counted (int64)."""
        vals = np.asarray(values)
        if vals.dtype == np.bool_:
            vals = vals.astype(np.int64)
        offsets = self.offsets(level)
        if vals.shape[0] != int(offsets[-1]):
            raise ValueError(f"{vals.shape[0]} values for {int(offsets[-1])} {level}s")
        out = np.zeros((self.n_members, *vals.shape[1:]), dtype=vals.dtype)
        # np.add.reduceat gives a zero-length segment the element at its start, not 0: sum
        # from the non-empty members' starts only (each then runs to the next one's start)
        nonempty = offsets[1:] > offsets[:-1]
        if bool(np.any(nonempty)):
            out[nonempty] = np.add.reduceat(vals, offsets[:-1][nonempty], axis=0)
        return out

    def member_of(self, ids: npt.ArrayLike, level: Level = "face") -> IntArray:
        """The member each element of `level` in `ids` (batch indices) belongs to."""
        at = np.asarray(ids, dtype=np.int64)
        member: IntArray = np.searchsorted(self.offsets(level), at, side="right") - 1
        return member

    def member_of_face(self, face_ids: npt.ArrayLike) -> IntArray:
        """The member each of the batch's faces `face_ids` belongs to."""
        return self.member_of(face_ids, "face")

    def member_of_corner(self, corner_ids: npt.ArrayLike) -> IntArray:
        """The member each of the batch's corners `corner_ids` belongs to."""
        return self.member_of(corner_ids, "corner")

    def members(self, level: Level = "face") -> IntArray:
        """(n,) the member of every element of `level`, in order (np.repeat; no search)."""
        offsets = self.offsets(level)
        out: IntArray = np.repeat(np.arange(self.n_members, dtype=np.int64), np.diff(offsets))
        return out

    def span(self, member: int, level: Level = "face") -> slice:
        """Member `member`'s elements of `level` in the batch's arrays."""
        offsets = self.offsets(level)
        return slice(int(offsets[member]), int(offsets[member + 1]))

    def face_slice(self, member: int) -> slice:
        return self.span(member, "face")

    def corner_slice(self, member: int) -> slice:
        return self.span(member, "corner")

    def point_slice(self, member: int) -> slice:
        return self.span(member, "point")


def _corners(mesh: MeshLike) -> int:
    return int(np.asarray(mesh.face_vertex_indices).reshape(-1).shape[0])


def batches(meshes: Sequence[MeshLike], max_corners: int = BATCH_CORNERS) -> Iterator[list[int]]:
    """Group the meshes, in order, into batches of consecutive indices of at most
    `max_corners` corners in all; a mesh of `max_corners` corners or more is a batch alone.
    Every index appears in exactly one batch (meshes without corners join a batch too)."""
    run: list[int] = []
    size = 0
    for i, mesh in enumerate(meshes):
        corners = _corners(mesh)
        if corners >= max_corners:
            if run:
                yield run
                run, size = [], 0
            yield [i]
            continue
        if run and size + corners > max_corners:
            yield run
            run, size = [], 0
        run.append(i)
        size += corners
    if run:
        yield run


def batch_meshes(meshes: Sequence[MeshLike], *, with_normals: bool = True) -> MeshBatch:
    """Stack `meshes` into one `MeshBatch` (see its docstring); `with_normals=False` leaves
    its `normals` None (for a caller that lays the normals out itself).

    Raises
    ------
    ValueError
      No mesh, or a member's topology is inconsistent (points not (n, 3), a negative count,
      counts not adding up to its indices, an index outside its own points): stacking it
      would let its faces reach another member's points. Check such meshes alone, or use
      `checked_batch`.
    """
    if not meshes:
        raise ValueError("batch_meshes needs at least one mesh")
    batch, bad = _stack(meshes, with_normals)
    if batch is None:
        raise ValueError(f"member {int(np.flatnonzero(bad)[0])}: inconsistent topology")
    return batch


def checked_batch(
    meshes: Sequence[MeshLike], *, with_normals: bool = True
) -> tuple[MeshBatch | None, BoolArray]:
    """`batch_meshes` of the members whose topology is consistent, and which those are:
    (batch of the good members in order, or None if there is none; (M,) good mask). One
    vectorised check for all; the good ones are stacked again only when some are bad."""
    if not meshes:
        return None, np.zeros(0, dtype=np.bool_)
    batch, bad = _stack(meshes, with_normals)
    if batch is None:
        good = [m for m, b in zip(meshes, bad, strict=True) if not b]
        batch = _stack(good, with_normals)[0] if good else None
    return batch, ~bad


_NO_POINTS: Final = np.zeros((0, 3), dtype=np.float32)
_NO_INDICES: Final = np.zeros(0, dtype=np.int32)


def _stack(meshes: Sequence[MeshLike], with_normals: bool) -> tuple[MeshBatch | None, BoolArray]:
    """The members stacked and shifted, or None when any is bad; and the (M,) bad mask."""
    n_members = len(meshes)
    pts = [np.asarray(m.points) for m in meshes]
    shape_bad = np.array([p.ndim != 2 or p.shape[1] != 3 for p in pts], dtype=np.bool_)
    counts = [np.asarray(m.face_vertex_counts).reshape(-1) for m in meshes]
    fvi = [np.asarray(m.face_vertex_indices).reshape(-1) for m in meshes]
    for k in np.flatnonzero(shape_bad):  # stacked as empty, reported bad
        pts[k], counts[k], fvi[k] = _NO_POINTS, _NO_INDICES, _NO_INDICES
    point_offsets = _offsets([p.shape[0] for p in pts])
    face_offsets = _offsets([c.shape[0] for c in counts])
    corner_offsets = _offsets([f.shape[0] for f in fvi])
    face_counts = np.concatenate(counts).astype(np.int64, copy=False)
    local = np.concatenate(fvi).astype(np.int64, copy=False)
    batch = MeshBatch(
        points=np.concatenate(pts, axis=0),
        face_counts=face_counts,
        face_indices=local,  # shifted below, once checked
        point_offsets=point_offsets,
        face_offsets=face_offsets,
        corner_offsets=corner_offsets,
    )
    # one vectorised check of every member's topology
    corner_member = batch.members("corner")
    n_points = np.diff(point_offsets)
    bad = shape_bad | (batch.per_member_sum(face_counts < 0) > 0)
    bad |= batch.per_member_sum(face_counts) != np.diff(corner_offsets)
    outside = (local < 0) | (local >= n_points[corner_member])
    if bool(np.any(outside)):
        bad |= np.bincount(corner_member[outside], minlength=n_members) > 0
    if bool(np.any(bad)):
        return None, bad
    shifted = local + point_offsets[:-1][corner_member]
    normals, interpolation = _stacked_normals(meshes, batch) if with_normals else (None, None)
    stacked = MeshBatch(
        points=batch.points,
        face_counts=face_counts,
        face_indices=shifted,
        point_offsets=point_offsets,
        face_offsets=face_offsets,
        corner_offsets=corner_offsets,
        normals=normals,
        normals_interpolation=interpolation,
    )
    return stacked, bad


def _offsets(sizes: Sequence[int]) -> IntArray:
    out = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=out[1:])
    return out


_LEVEL_OF: Final[dict[str, Level | None]] = {
    "constant": None,
    "uniform": "face",
    "varying": "point",
    "vertex": "point",
    "faceVarying": "corner",
}
"""The elements one normal is authored per, for each interpolation (constant: the member)."""


def _stacked_normals(
    meshes: Sequence[MeshLike], batch: MeshBatch
) -> tuple[FloatArray | None, str | None]:
    """The members' normals stacked, and their interpolation; (None, None) unless every
    member has normals of one known interpolation with the count it requires."""
    primvars = [getattr(m, "normals", None) for m in meshes]
    if any(p is None for p in primvars):
        return None, None
    interpolations = {p.interpolation for p in primvars if p is not None}
    if len(interpolations) != 1:
        return None, None
    interpolation = interpolations.pop()
    if interpolation not in _LEVEL_OF:
        return None, None
    level = _LEVEL_OF[interpolation]
    sizes = (
        np.ones(batch.n_members, dtype=np.int64) if level is None else np.diff(batch.offsets(level))
    )
    stacked: list[np.ndarray[Any, Any]] = []
    for p, size in zip(primvars, sizes, strict=True):
        assert p is not None
        values = np.asarray(p.values)
        if values.ndim != 2 or values.shape[1] != 3 or values.dtype.kind != "f":
            return None, None
        if p.indices is not None:
            idx = np.asarray(p.indices).reshape(-1)
            if idx.size and (int(idx.min()) < 0 or int(idx.max()) >= values.shape[0]):
                return None, None
            values = values[idx]
        if values.shape[0] != int(size):
            return None, None
        stacked.append(values)
    return np.concatenate(stacked, axis=0), interpolation
