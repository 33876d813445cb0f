"""The GEO facts about one mesh: one small, pure function per fact, readable on its own.

Each takes plain arrays (or the mesh record) and returns a mask, a count or a reason; the
driver (`usdlight.scene.mesh_checks.driver`) decides how much of a mesh each call sees, and
on which thread. The thresholds are in `usdlight.tolerances`, each with its reason.

Per authored normal, from its length (`normal_lengths`): `normal_faults` (GEO301 not unit,
GEO302 zero or non-finite) and `usable_normals` (the ones with a direction to judge).
Per mesh: `normals_shape_error` (GEO303). Per face: `flipped` (GEO304), `small_faces` and
`zero_area` (GEO308), `folded_slivers` (GEO315). Per corner: `far_from_face` and
`smoothing_outliers` (GEO307). Per point: `nonfinite_points` (GEO312), `unused_points`
(GEO310). Face normals and areas are `usdlight.scene.geometry.newell`'s; the edge and fan
facts (GEO309) are `topology`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final, NamedTuple

import numpy as np

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import expected_count
from usdlight.scene.mesh_checks.records import ELEMENT_OF
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    FOLDED_SLIVER_COS,
    NORMAL_FLIP_COS,
    NORMAL_UNIT_TOLERANCE,
    NORMAL_ZERO_LENGTH,
    SMOOTHING_MAX_ANGLE_DEG,
)
from usdlight.vectors import unit_rows

SMOOTHING_COS: Final = math.cos(math.radians(SMOOTHING_MAX_ANGLE_DEG))
"""GEO307's angle as a cosine: a corner whose normal's cosine with a direction is below it is
more than SMOOTHING_MAX_ANGLE_DEG away."""

_ONES32: Final = np.ones(3, dtype=np.float32)


# --- GEO301, GEO302: each authored normal, from its length -------------------------------


def normal_lengths(v: FloatArray) -> FloatArray:
    """float32 row lengths of (m, 3) values (NaN where a component is not finite).

    float32 carries the length to 6e-8 relative, far inside NORMAL_UNIT_TOLERANCE; rows whose
    float32 square overflows (components beyond 1.8e19) are redone in float64. Rows shorter
    than 1.1e-19 square to float32 subnormals and keep fewer bits: all of them are far below
    NORMAL_ZERO_LENGTH, which is the one decision made on such lengths."""
    with np.errstate(all="ignore"):
        v32 = np.asarray(v, dtype=np.float32)
        out = np.sqrt((v32 * v32) @ _ONES32)
        bad = np.flatnonzero(~np.isfinite(out))
        if bad.size:
            rows = np.asarray(v[bad], dtype=np.float64)
            finite = np.all(np.isfinite(rows), axis=1)
            _, length, _ = unit_rows(np.where(finite[:, None], rows, 0.0))
            out[bad] = np.where(finite, np.minimum(length, np.finfo(np.float32).max), np.nan)
    return out


class NormalFaults(NamedTuple):
    """Per normal (from `normal_lengths`): which are non-finite (GEO302), zero-length
    (GEO302), not unit (GEO301), and every length's distance from 1 (float32)."""

    nonfinite: BoolArray
    zero: BoolArray
    not_unit: BoolArray
    error: FloatArray


def normal_faults(length: FloatArray) -> NormalFaults:
    """GEO301 and GEO302 for normals of these lengths ((m,) float32 from `normal_lengths`):
    non-finite (NaN), zero (no longer than NORMAL_ZERO_LENGTH), and, among the others, not
    unit (more than NORMAL_UNIT_TOLERANCE from 1)."""
    nonfinite = np.isnan(length)
    zero = length <= NORMAL_ZERO_LENGTH
    error = np.abs(length - np.float32(1.0))
    not_unit = ~nonfinite & ~zero & (error > NORMAL_UNIT_TOLERANCE)
    return NormalFaults(nonfinite, zero, not_unit, error)


def usable_normals(length: FloatArray) -> BoolArray:
    """Normals with a direction (finite, longer than NORMAL_ZERO_LENGTH): the ones GEO304 and
    GEO307 judge."""
    out: BoolArray = np.isfinite(length) & (length > NORMAL_ZERO_LENGTH)
    return out


# --- GEO303: the normals against the topology --------------------------------------------


def normals_shape_error(mesh: MeshRecord, n_corners: int) -> str | None:
    """GEO303: why the normals cannot be expanded to the corners (count, interpolation,
    indices out of range), or None. For a mesh with normals."""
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


def element_of_corners(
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


# --- GEO304: flipped faces ---------------------------------------------------------------


def flipped(score: FloatArray, judged: BoolArray) -> BoolArray:
    """GEO304's decision, per face: a judged face (with an area, not a sliver) is flipped
    when `score`, the sum over its corners of the cosines between each corner's normal and
    the face's oriented normal (right-hand rule, negated for `leftHanded`), is below
    NORMAL_FLIP_COS: the normals' mean points more than 90° from the winding's normal.
    A corner with an unusable normal (`usable_normals`) counts 0. (n_faces,) each."""
    out: BoolArray = judged & (score < NORMAL_FLIP_COS)
    return out


# --- GEO307: smoothing far from anything the topology implies ----------------------------


def far_from_face(cos: FloatArray, judged: BoolArray) -> BoolArray:
    """GEO307's candidates: corners of judged faces whose normal's cosine `cos` with the
    face's normal is below SMOOTHING_COS (same shapes; `smoothing_outliers` then compares
    them with the averages around their point)."""
    out: BoolArray = judged & (cos < SMOOTHING_COS)
    return out


def smoothing_outliers(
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
    elem = element_of_corners(n.interpolation, n.indices, near, face, fvi[near])
    unit = unit_rows(values[elem], NORMAL_ZERO_LENGTH).unit
    best = np.einsum("ij,ij->i", unit, g)
    for w in weights:
        summed: FloatArray = np.stack(
            [np.bincount(point, weights=w * g[:, j], minlength=n_points) for j in range(3)], axis=1
        ).astype(np.float64)
        average, _, _ = unit_rows(summed)
        best = np.maximum(best, np.einsum("ij,ij->i", unit, average[point]))
    is_candidate = candidate[near]
    outlier = np.zeros(fvi.shape[0], dtype=np.bool_)
    outlier[near[is_candidate & (best < SMOOTHING_COS)]] = True
    worst = best[is_candidate]
    worst_deg = float(np.degrees(np.arccos(np.clip(worst.min(), -1.0, 1.0)))) if worst.size else 0.0
    return outlier, worst_deg


# --- the whole mesh ----------------------------------------------------------------------


def corners_to_elements(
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


# --- GEO308, GEO310, GEO312: faces and points --------------------------------------------


def small_faces(counts: IntArray) -> BoolArray:
    """GEO308: faces with fewer than 3 corners (negative counts included)."""
    out: BoolArray = counts < 3
    return out


def zero_area(
    face_ok: BoolArray, alive: BoolArray, no_repeat: BoolArray, nonfinite: BoolArray | None
) -> BoolArray:
    """GEO308's zero-area faces: faces with 3 or more valid corners (`face_ok`), no
    repeated vertex (`no_repeat`, which is its own count) and finite points (`nonfinite`,
    per face, None when every point is finite: GEO312's) whose Newell vector shows no
    area (not `alive`: `newell.has_area`)."""
    out: BoolArray = face_ok & ~alive & no_repeat
    return out if nonfinite is None else out & ~nonfinite


def nonfinite_points(pts: FloatArray) -> BoolArray | None:
    """GEO312: points with a NaN or infinite coordinate, or None when every point is finite.
    A finite float64 sum proves every coordinate finite (one pass); only a NaN, an infinity
    or an overflowing sum needs the exact per-point test."""
    if pts.dtype.kind != "f":
        return None
    with np.errstate(over="ignore"):
        if math.isfinite(float(pts.sum(dtype=np.float64))):
            return None
    return np.asarray(~np.isfinite(pts).all(axis=1), dtype=np.bool_)


def unused_points(last_corner: IntArray) -> BoolArray:
    """GEO310: points no corner uses (`topology.last_corners` gives them -1)."""
    out: BoolArray = last_corner < 0
    return out


# --- GEO315: folded slivers --------------------------------------------------------------


def folded_slivers(
    mesh: MeshRecord,
    counts: IntArray,
    fvi: IntArray,
    face_normal: Callable[[IntArray], FloatArray],
    alive: BoolArray,
    sound: BoolArray,
) -> BoolArray:
    """GEO315: the slivers (alive, not sound) folded back over the judged faces around them.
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
    direction, _, defined = unit_rows(summed)
    cos = np.einsum("ij,ij->i", direction, own)
    out[thin[defined & (cos < FOLDED_SLIVER_COS)]] = True
    return out
