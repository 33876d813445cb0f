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

What is never done:

* Faces in shells wound against their normals (`mesh_checks.winding.flip_causes`: the winding or
  `orientation` is the likely fault) keep their normals; `plan_repair(...,
  flip_orientation=True)` flips the mesh's `orientation` instead when such shells are the
  whole mesh, and then repairs what is still wrong against the flipped winding.
* Slivers and zero-area faces are no reference: they take no part in the averages, and
  their own corners get the average of the judged faces around their points.
* No zero-length or non-finite normal is ever written. Where the judged faces around a point
  cancel out or there are none (a point only on zero-area faces or slivers, an unused
  point), its normal is the average of its neighbours' (points one edge away, repeated up
  to NEIGHBOUR_PASSES times), else the mesh's dominant direction (the area-weighted sum of
  its judged face normals), else its largest face's normal, else +Z in the mesh's space.
* No repair that lint would report more of: every candidate is checked again
  (`check_mesh`), and the first one that reports no GEO code more often than the source
  is taken: the interpolation as authored, then face-varying normals where each corner
  whose smooth normal makes more than 90° with its (judged) face gets the face's normal,
  then flat face-varying normals. When none converges the mesh is left alone, with why.

Normals recomputed whole (GEO303, GEO311: nothing authored to go by) follow each face's
winding, so a face wound against its neighbours (GEO309) keeps that fault in its normals.

Indexed normals are written expanded (one value per element, no indices): an index shared
by a good and a bad element would otherwise carry the repair to both.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from typing import Final

import numpy as np

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.geometry import (
    expand_to_corners,
    face_ids,
    face_normals,
    vertex_average_normals,
)
from usdlight.scene.mesh_checks import (
    MeshChecks,
    check_mesh,
    face_soundness,
    flipped_by_cause,
)
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    FLAT_SAME_DEG,
    FLAT_SHARE,
    NORMAL_FLIP_COS,
    NORMAL_UNIT_TOLERANCE,
    NORMAL_ZERO_LENGTH,
    REPAIR_UNDEFINED_REL,
)
from usdlight.vectors import unit_rows

_SAME_COS: Final = float(np.cos(np.radians(FLAT_SAME_DEG)))

NEIGHBOUR_PASSES: Final = 8
"""Rounds of "take the neighbours' average" for points with no judged face around them:
each round reaches one edge further, so a run of up to 8 zero-area faces or slivers in a row
is bridged by the surface around it; past that the mesh's dominant direction is used."""

CODES: Final = ("GEO301", "GEO302", "GEO303", "GEO304", "GEO307", "GEO311", "GEO315")
"""The GEO codes a change of normals or `orientation` can change (the others depend on the
topology and the points alone), checked before and after every repair."""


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


@dataclass(frozen=True, slots=True)
class RepairPlan:
    """What `usdlight fix` authors over one mesh: normals, `orientation`, or nothing."""

    normals: NormalsRepair | None = None
    orientation: str | None = None
    """The `orientation` to author (`--flip-orientation`), or None."""
    actions: tuple[str, ...] = ()
    codes: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    """What was deliberately left alone, and why (e.g. a winding fault)."""

    @property
    def changes(self) -> bool:
        return self.normals is not None or self.orientation is not None


def finding_counts(checks: MeshChecks) -> dict[str, int]:
    """How much of each of CODES lint reports on the mesh: the counts its findings carry
    (GEO303 and GEO311 count 1). Mirrors the conditions of the GEO rules."""
    mesh, n = checks.mesh, checks.mesh.normals
    polygonal = mesh.subdivision_scheme == "none"
    shaded = n is not None and n.type_error is None and polygonal
    out = {
        "GEO301": checks.normals_not_unit.count if shaded else 0,
        "GEO302": checks.normals_zero.count + checks.normals_nonfinite.count if shaded else 0,
        "GEO303": int(checks.normals_count_error is not None and polygonal),
        "GEO304": checks.flipped_faces.count if shaded else 0,
        "GEO307": checks.smoothing_outliers.count if shaded else 0,
        "GEO311": int(checks.normals_type_error is not None),
        "GEO315": checks.folded_slivers.count,
    }
    return {code: out[code] for code in CODES if out[code]}


def grows(before: dict[str, int], after: dict[str, int]) -> list[str]:
    """The codes `after` reports more of than `before` (new codes included)."""
    return sorted(code for code, count in after.items() if count > before.get(code, 0))


# --- the geometry a repair needs ---------------------------------------------------------


@dataclass(frozen=True)
class _Geometry:
    fn: FloatArray
    """(n_faces, 3) float64 unit face normals, oriented (negated for leftHanded)."""
    areas: FloatArray
    sound: BoolArray
    """Faces with an area that are not slivers: the judged ones, the only references."""
    counts: IntArray
    fvi: IntArray
    fid: IntArray
    smooth: FloatArray
    """(n_points, 3) angle-weighted averages of the judged faces, never zero (fallbacks)."""
    dominant: FloatArray
    """(3,) the mesh's dominant direction (see the module docstring)."""


def _sum_rows(ids: IntArray, rows: FloatArray, n: int) -> FloatArray:
    """(n, 3) sums of `rows` grouped by `ids`."""
    return np.asarray(np.stack([np.bincount(ids, weights=rows[:, j], minlength=n)
                                for j in range(3)], axis=1), dtype=np.float64)  # fmt: skip


def _unit(v: FloatArray, count: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Unit sums of unit normals, where they have a direction: longer than
    REPAIR_UNDEFINED_REL times the number (or weight) `count` of their terms."""
    unit, _, ok = unit_rows(v, REPAIR_UNDEFINED_REL * np.maximum(count, 1e-300))
    return unit, ok


def _dominant(fn: FloatArray, areas: FloatArray, sound: BoolArray) -> FloatArray:
    for use in (sound, areas > 0):
        w = np.where(use, areas, 0.0)
        total = float(w.sum())
        if total > 0:
            v, ok = _unit((fn * w[:, None]).sum(axis=0)[None, :], np.array([total]))
            if bool(ok[0]):
                return np.asarray(v[0], dtype=np.float64)
    if areas.size and float(areas.max()) > 0:
        return np.asarray(fn[int(np.argmax(areas))], dtype=np.float64)
    return np.array([0.0, 0.0, 1.0])


def _geometry(mesh: MeshRecord, against: BoolArray | None = None) -> _Geometry:
    """The geometry of `mesh`, with the face normals of the `against` faces negated (shells
    wound against their normals: the authored normals' side is the one to follow)."""
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
    fn, areas = face_normals(mesh.points, counts, fvi)
    if mesh.orientation == "leftHanded":
        fn = -fn
    if against is not None:
        fn[against] *= -1.0
    _, sound = face_soundness(mesh)
    judged = fn * sound[:, None]
    smooth = vertex_average_normals(judged, areas, counts, fvi, mesh.points, mesh.n_points,
                                    "angle")  # fmt: skip
    dominant = _dominant(fn, areas, sound)
    fid = face_ids(counts)
    smooth = _filled(smooth, counts, fvi, fid, mesh.n_points, dominant)
    return _Geometry(fn, areas, sound, counts, fvi, fid, smooth, dominant)


def _filled(smooth: FloatArray, counts: IntArray, fvi: IntArray, fid: IntArray,
            n_points: int, dominant: FloatArray) -> FloatArray:  # fmt: skip
    """`smooth` with every zero row replaced (neighbours' average, else `dominant`)."""
    out = np.array(smooth, dtype=np.float64)
    defined = np.einsum("ij,ij->i", out, out) > 0.5
    if fvi.size and not bool(np.all(defined[fvi])):
        starts = np.zeros(counts.shape[0], dtype=np.int64)
        starts[1:] = np.cumsum(counts)[:-1]
        local = np.arange(fvi.shape[0], dtype=np.int64) - starts[fid]
        size = counts[fid]
        nxt = starts[fid] + (local + 1) % size
        prv = starts[fid] + (local - 1) % size
        for _ in range(NEIGHBOUR_PASSES):
            if bool(np.all(defined[fvi])):
                break
            around = out[fvi[nxt]] + out[fvi[prv]]
            weight = defined[fvi[nxt]].astype(np.float64) + defined[fvi[prv]]
            summed = _sum_rows(fvi, around, n_points)
            total = np.asarray(np.bincount(fvi, weights=weight, minlength=n_points), np.float64)
            unit, ok = _unit(summed, total)
            new = ~defined & ok & (total > 0)
            if not bool(np.any(new)):
                break
            out[new] = unit[new]
            defined = defined | new
    out[~defined] = dominant
    return out


def _face_values(g: _Geometry) -> FloatArray:
    """One normal per face: its own where it is judged, else the average of its points'."""
    out = g.fn.copy()
    bad = ~g.sound
    if bool(np.any(bad)):
        summed = _sum_rows(g.fid, g.smooth[g.fvi], g.counts.shape[0])
        unit, ok = _unit(summed, g.counts.astype(np.float64))
        out[bad] = np.where(ok[bad, None], unit[bad], g.dominant)
    return out


def _corner_values(g: _Geometry, flat: bool) -> FloatArray:
    """One normal per corner, flat or smooth, each within 90° of its judged face."""
    faces = _face_values(g)
    if flat:
        return faces[g.fid]
    corners = g.smooth[g.fvi]
    away = g.sound[g.fid] & (np.einsum("ij,ij->i", corners, g.fn[g.fid]) <= NORMAL_FLIP_COS)
    corners[away] = faces[g.fid[away]]
    return corners


# --- candidates --------------------------------------------------------------------------


def _recomputed(mesh: MeshRecord, g: _Geometry, style: str) -> tuple[FloatArray, str, str]:
    """Whole new normals: (values, interpolation, description) for a style."""
    if style == "vertex":
        return g.smooth, "vertex", "angle-weighted vertex normals"
    if style == "guarded":
        return _corner_values(g, False), "faceVarying", "angle-weighted face-varying normals"
    return _corner_values(g, True), "faceVarying", "face normals"


def recompute(mesh: MeshRecord) -> NormalsRepair:
    """Angle-weighted vertex normals for the whole mesh (no convergence check)."""
    values, interpolation, what = _recomputed(mesh, _geometry(mesh), "vertex")
    return NormalsRepair(
        values=values.astype(np.float32),
        interpolation=interpolation,
        actions=(f"recomputed all normals ({what})",),
        codes=(),
        replaces_indices=mesh.normals is not None and mesh.normals.indices is not None,
    )


def _with_normals(mesh: MeshRecord, values: FloatArray, interpolation: str) -> MeshRecord:
    n = mesh.normals
    assert n is not None
    return replace(mesh, normals=replace(
        n, values=np.asarray(values, dtype=np.float32), interpolation=interpolation,
        indices=None, type_error=None, type_name="normal3f[]"))  # fmt: skip


def _elements_of_faces(
    interpolation: str, faces: BoolArray, counts: IntArray, fvi: IntArray, n_points: int
) -> BoolArray:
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
    values: FloatArray, valid: BoolArray, interpolation: str, counts: IntArray,
    fvi: IntArray, fn: FloatArray, n_points: int, sound: BoolArray,
) -> bool:  # fmt: skip
    """Whether most valid normals on judged faces (slivers and zero-area faces are no
    reference) equal their face's normal: FLAT_SHARE."""
    corners = expand_to_corners(np.where(valid[:, None], values, 0.0), interpolation, None,
                                counts, fvi, n_points)  # fmt: skip
    if corners is None:
        return False
    fid = face_ids(counts)
    with np.errstate(all="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", corners, corners))
        ok = (length > NORMAL_ZERO_LENGTH) & (np.einsum("ij,ij->i", fn[fid], fn[fid]) > 0.5)
        ok &= sound[fid]
        cos = np.einsum("ij,ij->i", corners, fn[fid]) / np.where(ok, length, 1.0)
    if not bool(np.any(ok)):
        return interpolation == "uniform"
    return float(np.mean(cos[ok] >= _SAME_COS)) >= FLAT_SHARE


def _replacement(interpolation: str, g: _Geometry, flat: bool) -> FloatArray:
    """New values for every element of the interpolation (the caller picks the ones)."""
    if interpolation == "uniform":
        return _face_values(g)
    if interpolation in ("vertex", "varying"):
        return g.smooth  # flat normals cannot be vertex-interpolated: the average is best
    if interpolation == "faceVarying":
        return _corner_values(g, flat)
    return g.dominant[None, :]  # constant: the mesh's dominant direction


@dataclass(frozen=True)
class _Partial:
    values: FloatArray
    """(n_elements, 3) float64: the authored normals expanded from indices, renormalized."""
    broken: BoolArray
    stretched: BoolArray
    faces_flipped: BoolArray
    """Flipped faces whose normals are the fault (repaired)."""
    against: BoolArray
    """The faces of winding-fault shells (their flipped faces are left alone)."""
    broken_faces: BoolArray
    """Faces with a broken (zero or non-finite) normal."""


def _partial(mesh: MeshRecord, checks: MeshChecks) -> _Partial:
    n = mesh.normals
    assert n is not None
    values = np.asarray(n.values, dtype=np.float64).reshape(-1, 3)
    if n.indices is not None:
        values = values[np.asarray(n.indices, dtype=np.int64)]
    values = values.copy()
    with np.errstate(all="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", values, values))
    broken = ~np.isfinite(length) | (length <= NORMAL_ZERO_LENGTH)
    stretched = ~broken & (np.abs(length - 1.0) > NORMAL_UNIT_TOLERANCE)
    values[stretched] = unit_rows(values[stretched]).unit
    none = np.zeros(mesh.n_faces, dtype=np.bool_)
    flipped, against = flipped_by_cause(mesh)[:2] if checks.flipped_faces else (none, none)
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
    at_corners = expand_to_corners(broken[:, None].astype(np.float64), n.interpolation, None,
                                   counts, fvi, mesh.n_points)  # fmt: skip
    broken_faces = none.copy()
    if at_corners is not None:
        broken_faces[face_ids(counts)[at_corners[:, 0] > 0.5]] = True
    return _Partial(values, broken, stretched, flipped & ~against, against, broken_faces)


def _candidates(mesh: MeshRecord, checks: MeshChecks) -> Iterator[NormalsRepair]:
    """Repairs to try, best first (see the module docstring), made one at a time (each is
    a few corner-sized arrays; the first usually converges)."""
    n = mesh.normals
    assert n is not None
    indexed = n.indices is not None
    if n.type_error is not None or checks.normals_count_error is not None:
        g = _geometry(mesh)
        code = "GEO311" if n.type_error is not None else "GEO303"
        for style in ("vertex", "guarded", "flat"):
            values, interpolation, what = _recomputed(mesh, g, style)
            actions = (f"recomputed all normals ({what})",)
            yield NormalsRepair(values.astype(np.float32), interpolation, actions,
                                (code,), indexed)  # fmt: skip
        return
    p = _partial(mesh, checks)
    if not (bool(np.any(p.stretched)) or bool(np.any(p.broken)) or bool(np.any(p.faces_flipped))):
        return  # nothing the normals are at fault for (a winding fault is left alone)
    g = _geometry(mesh)
    # shells wound against their normals count with the authored side (in their own broken
    # normals and in their neighbours' averages) first; the winding's side is the fallback
    sides = [_geometry(mesh, p.against), g] if bool(np.any(p.against)) else [g]
    flipped = np.zeros(p.values.shape[0], dtype=np.bool_)
    if bool(np.any(p.faces_flipped)):
        flipped = _elements_of_faces(n.interpolation, p.faces_flipped, g.counts, g.fvi,
                                     mesh.n_points) & ~p.broken  # fmt: skip
    redo = p.broken | flipped
    flat = bool(np.any(redo)) and _is_flat(p.values, ~redo, n.interpolation, g.counts, g.fvi,
                                           sides[0].fn, mesh.n_points, g.sound)  # fmt: skip
    if n.interpolation in ("vertex", "varying", "constant"):
        style = "averaged from the judged faces around them"
    else:
        style = "face normals" if flat else "angle-weighted vertex normals"
    base_actions: list[str] = []
    codes: list[str] = []
    if bool(np.any(p.stretched)):
        base_actions.append(f"renormalized {int(np.count_nonzero(p.stretched))} normals")
        codes.append("GEO301")
    if bool(np.any(p.broken)):
        base_actions.append(f"recomputed {int(np.count_nonzero(p.broken))} zero or "
                            f"non-finite normals ({style})")  # fmt: skip
        codes.append("GEO302")
    if bool(np.any(flipped)):
        n_faces = int(np.count_nonzero(p.faces_flipped))
        base_actions.append(f"recomputed the {int(np.count_nonzero(flipped))} normals of "
                            f"{n_faces} flipped faces ({style})")  # fmt: skip
        codes.append("GEO304")
    if not codes:
        return
    for geo in sides:
        values = p.values.copy()
        if bool(np.any(redo)):
            values[redo] = _replacement(n.interpolation, geo, flat)[redo]
        yield NormalsRepair(values.astype(np.float32), n.interpolation,
                            tuple(base_actions), tuple(codes), indexed)  # fmt: skip
    if n.interpolation != "faceVarying" or not flat:
        # face-varying, each repaired corner guarded against its face (then flat)
        corners = expand_to_corners(p.values, n.interpolation, None, g.counts, g.fvi,
                                    mesh.n_points)  # fmt: skip
        redo_corners = expand_to_corners(redo[:, None].astype(np.float64), n.interpolation,
                                         None, g.counts, g.fvi, mesh.n_points)  # fmt: skip
        if corners is not None and redo_corners is not None:
            mask = redo_corners[:, 0] > 0.5
            for use_flat, geo in itertools.product((False, True), sides):
                c = np.array(corners, dtype=np.float64)
                c[mask] = _corner_values(geo, use_flat)[mask]
                what = "face normals" if use_flat else "each within 90° of its face"
                yield NormalsRepair(
                    c.astype(np.float32), "faceVarying",
                    (*base_actions, f"wrote face-varying normals ({what}) so that lint converges"),
                    tuple(codes), indexed)  # fmt: skip


def _first_converging(
    mesh: MeshRecord, before: dict[str, int], candidates: Iterable[NormalsRepair]
) -> tuple[NormalsRepair | None, str | None]:
    why = None
    for candidate in candidates:
        after = finding_counts(check_mesh(_with_normals(mesh, candidate.values,
                                                        candidate.interpolation)))  # fmt: skip
        more = grows(before, after)
        if not more:
            return candidate, None
        why = f"every repair tried would make lint report more {', '.join(more)}"
    return None, why


def plan_repair(mesh: MeshRecord, checks: MeshChecks, flip_orientation: bool = False) -> RepairPlan:
    """What to author over `mesh`: repaired normals, a flipped `orientation` (only with
    `flip_orientation`, and only when the winding-fault shells are the whole mesh), both, or
    nothing (with notes saying what was left alone)."""
    n = mesh.normals
    if n is None or mesh.subdivision_scheme != "none" or not checks.topology_ok:
        return RepairPlan()
    before = finding_counts(checks)
    causes = checks.flip_causes
    notes: list[str] = []
    if causes is not None and causes.winding:
        where = ("the whole mesh is wound against its normals" if causes.whole_mesh
                 else f"{causes.reversed_shells} shell(s) are wound against theirs")  # fmt: skip
        advice = ("--flip-orientation flips orientation instead" if causes.whole_mesh
                  else "reverse those shells' winding in the DCC")  # fmt: skip
        if not (flip_orientation and causes.whole_mesh):
            notes.append(f"left the normals of {causes.winding} flipped faces alone: {where} "
                         f"(the winding is the likely fault; {advice})")  # fmt: skip
    if flip_orientation and causes is not None and causes.whole_mesh:
        other = "rightHanded" if mesh.orientation == "leftHanded" else "leftHanded"
        flipped = replace(mesh, orientation=other)
        flipped_checks = check_mesh(flipped)
        after = finding_counts(flipped_checks)
        action = (f"flipped orientation to {other} ({causes.flipped} of {causes.judged} faces "
                  "were wound against their normals)")  # fmt: skip
        inner = _candidates(flipped, flipped_checks)
        first = next(inner, None)
        if first is None:
            if grows(before, after):
                return RepairPlan(notes=(*notes, "flipping orientation would make lint report "
                                         f"more {', '.join(grows(before, after))}"))  # fmt: skip
            return RepairPlan(orientation=other, actions=(action,), codes=("GEO304",))
        repair, why = _first_converging(flipped, before, itertools.chain([first], inner))
        if repair is None:
            return RepairPlan(notes=(*notes, f"flipping orientation: {why}"))
        codes = tuple(dict.fromkeys(("GEO304", *repair.codes)))
        return RepairPlan(repair, other, (action, *repair.actions), codes)
    candidates = _candidates(mesh, checks)
    best = next(candidates, None)
    if best is None:
        return RepairPlan(notes=tuple(notes))
    repair, why = _first_converging(mesh, before, itertools.chain([best], candidates))
    if repair is None:
        return RepairPlan(notes=(*notes, f"normals not repaired: {why}"))
    return RepairPlan(repair, None, repair.actions, repair.codes, tuple(notes))


def repair_normals(mesh: MeshRecord, checks: MeshChecks) -> NormalsRepair | None:
    """The normals repair for `mesh` (never flipping `orientation`), or None when its normals
    need none or cannot be repaired (no normals, a subdivision surface, broken topology, no
    candidate that lint would not report more of)."""
    return plan_repair(mesh, checks).normals
