"""Repaired normals for `usdlight fix`: pure numpy on a mesh and its `MeshChecks`.

Only what GEO301–GEO304 and GEO311 report is changed, and the rest of the authored normals
is kept bit for bit:

* normals that are not unit length are renormalized (GEO301);
* zero-length and non-finite normals (GEO302) and the normals of flipped faces (GEO304) are
  recomputed from the geometry, flat or smooth as the mesh's own normals are: a face's
  normal where most authored normals equal their face's normal, else the angle-weighted
  average of the faces around the point (the smooth normal most DCCs compute);
* normals that cannot be matched to the topology (GEO303) or are not normals at all (GEO311)
  are recomputed whole: angle-weighted vertex normals.

Indexed normals are written expanded (one value per element, no indices): an index shared
by a good and a bad element would otherwise carry the repair to both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.geometry import (
    expand_to_corners,
    face_ids,
    face_normals,
    vertex_average_normals,
)
from usdlight.scene.mesh_checks import MeshChecks, flipped_faces
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import NORMAL_UNIT_TOLERANCE, NORMAL_ZERO_LENGTH

FLAT_SHARE = 0.9
"""A mesh counts as flat-shaded when at least this share of its valid face-vertex normals
equal their face's normal (within 1°): exporters write flat normals exactly, and a smooth
mesh has almost none (only the corners of planar regions)."""
_SAME_COS = float(np.cos(np.radians(1.0)))


@dataclass(frozen=True, slots=True)
class NormalsRepair:
    """Normals to author over a mesh's, and what was done."""

    values: FloatArray
    """(n, 3) float32 unit normals."""
    interpolation: str
    actions: tuple[str, ...]
    """One line per repair, e.g. "renormalized 12 normals"."""
    codes: tuple[str, ...]
    """The GEO codes the repair answers."""
    replaces_indices: bool
    """The original normals were indexed: the override must block their indices."""


def _geometry(mesh: MeshRecord) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
    fn, areas = face_normals(mesh.points, counts, fvi)
    if mesh.orientation == "leftHanded":
        fn = -fn
    return fn, areas, counts, fvi


def _smooth(mesh: MeshRecord, fn: FloatArray, areas: FloatArray, counts: IntArray,
            fvi: IntArray) -> FloatArray:  # fmt: skip
    return vertex_average_normals(fn, areas, counts, fvi, mesh.points, mesh.n_points, "angle")


def recompute(mesh: MeshRecord) -> NormalsRepair:
    """Angle-weighted vertex normals for the whole mesh."""
    fn, areas, counts, fvi = _geometry(mesh)
    values = _smooth(mesh, fn, areas, counts, fvi)
    return NormalsRepair(
        values=values.astype(np.float32),
        interpolation="vertex",
        actions=("recomputed all normals (angle-weighted vertex normals)",),
        codes=(),
        replaces_indices=mesh.normals is not None and mesh.normals.indices is not None,
    )


def repair_normals(mesh: MeshRecord, checks: MeshChecks) -> NormalsRepair | None:
    """The repair for `mesh`, or None when its normals need none (or cannot be repaired:
    no normals, a subdivision surface, broken topology)."""
    n = mesh.normals
    if n is None or mesh.subdivision_scheme != "none" or not checks.topology_ok:
        return None
    if n.type_error is not None or checks.normals_count_error is not None:
        fixed = recompute(mesh)
        code = "GEO311" if n.type_error is not None else "GEO303"
        return NormalsRepair(fixed.values, fixed.interpolation, fixed.actions, (code,),
                             fixed.replaces_indices)  # fmt: skip
    bad_values = checks.normals_zero.count + checks.normals_nonfinite.count
    if not (checks.normals_not_unit or bad_values or checks.flipped_faces):
        return None
    fn, areas, counts, fvi = _geometry(mesh)
    values = np.asarray(n.values, dtype=np.float64).reshape(-1, 3)
    if n.indices is not None:
        values = values[np.asarray(n.indices, dtype=np.int64)]
    values = values.copy()
    actions: list[str] = []
    codes: list[str] = []
    with np.errstate(all="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", values, values))
    finite = np.isfinite(length)
    broken = ~finite | (length <= NORMAL_ZERO_LENGTH)
    stretched = ~broken & (np.abs(length - 1.0) > NORMAL_UNIT_TOLERANCE)
    if bool(np.any(stretched)):
        values[stretched] /= length[stretched, None]
        actions.append(f"renormalized {int(np.count_nonzero(stretched))} normals")
        codes.append("GEO301")
    # MeshChecks keeps only counts and the first few flipped faces: recompute the mask
    faces_flipped = flipped_faces(checks.mesh) if checks.flipped_faces else np.zeros(0, bool)
    flipped = np.zeros(values.shape[0], dtype=np.bool_)
    if bool(np.any(faces_flipped)):
        flipped = _elements_of_faces(n.interpolation, faces_flipped, counts, fvi, mesh.n_points)
        flipped &= ~broken
    redo = broken | flipped
    if bool(np.any(redo)):
        flat = _is_flat(values, ~redo, n.interpolation, counts, fvi, fn, mesh.n_points)
        smooth = None if flat else _smooth(mesh, fn, areas, counts, fvi)
        values[redo] = _replacement(n.interpolation, redo, fn, areas, smooth, counts, fvi, mesh)
        style = "face normals" if flat else "angle-weighted vertex normals"
        if bool(np.any(broken)):
            actions.append(f"recomputed {int(np.count_nonzero(broken))} zero or non-finite "
                           f"normals ({style})")  # fmt: skip
            codes.append("GEO302")
        if bool(np.any(flipped)):
            n_flipped = int(np.count_nonzero(faces_flipped))
            actions.append(f"recomputed the {int(np.count_nonzero(flipped))} normals of "
                           f"{n_flipped} flipped faces ({style})")  # fmt: skip
            codes.append("GEO304")
    return NormalsRepair(
        values=values.astype(np.float32),
        interpolation=n.interpolation,
        actions=tuple(actions),
        codes=tuple(codes),
        replaces_indices=n.indices is not None,
    )


def _elements_of_faces(
    interpolation: str, faces: np.ndarray, counts: IntArray, fvi: IntArray, n_points: int
) -> np.ndarray:
    """The normal elements that belong to the given faces."""
    fid = face_ids(counts)
    if interpolation == "uniform":
        return faces.copy()
    if interpolation == "faceVarying":
        return faces[fid]
    if interpolation in ("vertex", "varying"):
        out = np.zeros(n_points, dtype=np.bool_)
        out[fvi[faces[fid]]] = True
        return out
    return np.array([bool(np.any(faces))])  # constant


def _is_flat(
    values: FloatArray, valid: np.ndarray, interpolation: str, counts: IntArray,
    fvi: IntArray, fn: FloatArray, n_points: int,
) -> bool:  # fmt: skip
    corners = expand_to_corners(np.where(valid[:, None], values, 0.0), interpolation, None,
                                counts, fvi, n_points)  # fmt: skip
    if corners is None:
        return False
    fid = face_ids(counts)
    with np.errstate(all="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", corners, corners))
        ok = (length > NORMAL_ZERO_LENGTH) & (np.einsum("ij,ij->i", fn[fid], fn[fid]) > 0.5)
        cos = np.einsum("ij,ij->i", corners, fn[fid]) / np.where(ok, length, 1.0)
    if not bool(np.any(ok)):
        return interpolation == "uniform"
    return float(np.mean(cos[ok] >= _SAME_COS)) >= FLAT_SHARE


def _replacement(
    interpolation: str, redo: np.ndarray, fn: FloatArray, areas: FloatArray,
    smooth: FloatArray | None, counts: IntArray, fvi: IntArray, mesh: MeshRecord,
) -> FloatArray:  # fmt: skip
    """New values for the elements in `redo`."""
    idx = np.flatnonzero(redo)
    if interpolation == "uniform":
        return fn[idx]
    if interpolation in ("vertex", "varying"):
        if smooth is not None:
            return smooth[idx]
        # flat normals cannot be vertex-interpolated; the average is the best a point has
        average = vertex_average_normals(fn, areas, counts, fvi, mesh.points, mesh.n_points,
                                         "unweighted")  # fmt: skip
        return average[idx]
    if interpolation == "faceVarying":
        if smooth is None:
            return fn[face_ids(counts)[idx]]
        return smooth[fvi[idx]]
    summed = fn.sum(axis=0)  # constant: the mesh's mean direction
    norm = float(np.linalg.norm(summed))
    return np.array([summed / norm if norm > 0 else [0.0, 0.0, 1.0]])
