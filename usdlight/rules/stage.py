"""STG0xx: the stage as a whole: readable, composed, with its metadata."""

from __future__ import annotations

import math
import re
from collections import defaultdict
from collections.abc import Iterator, Sequence
from pathlib import PurePath
from typing import Final

import numpy as np

from usdlight.findings import Finding, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.geometry import face_normals
from usdlight.scene.geometry.batches import BATCH_CORNERS, MeshArrays, batch_meshes, batches
from usdlight.scene.model import Diagnostic, MeshRecord, Scene, StageFailure, StageRecord
from usdlight.scene.mtlx import MTLX_UNREADABLE
from usdlight.tolerances import (
    UP_AXIS_DOMINANCE,
    UP_AXIS_FLAT_DEG,
    UP_AXIS_LOW_BAND,
    UP_AXIS_MAX_RISE,
    UP_AXIS_MIN_GROUND_SHARE,
    UP_AXIS_MIN_RISE,
)

_ASSET = re.compile(r"Could not open asset @([^@]+)@")
_UNSUPPORTED_FORMAT = "Cannot determine file format"
"""How Sdf words a reference to a file whose format plugin is not in this USD build."""


def _unsupported_format(diag: Diagnostic) -> bool:
    return diag.kind == "composition" and _UNSUPPORTED_FORMAT in diag.message


def _stage_prim(prim: str | None) -> str | None:
    return None if prim in (None, "", "/") else prim


@rule(code="STG001", name="stage-unreadable", target=StageFailure, severity="error")
def stage_unreadable(failure: StageFailure, ctx: RuleContext) -> Iterator[Finding]:
    """A file named as a USD stage cannot be opened.

    ## What it does
    Reports a `.usd/.usda/.usdc/.usdz` file that USD refuses to open: empty, truncated,
    not USD at all, or unreadable for the current user. Linting goes on with the next file.

    ## Why it matters
    Every consumer of the asset (DCCs, renderers, the farm) fails on it. A truncated
    `.usdc` usually means an interrupted copy or publish.

    ## Example
    A zero-byte `asset.usda`, or a text file of notes renamed `asset.usda`.

    ## Fix
    Re-export or re-publish the file; check the copy that produced it finished.
    """
    yield ctx.finding(
        failure.location(),
        f"cannot be opened as a USD stage: {failure.reason}",
        data={"reason": failure.reason},
        fix="Re-export or re-publish the file; check that the copy that produced it finished.",
    )


@rule(code="STG002", name="composition-error", target=StageRecord, severity="error")
def composition_error(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """The stage composes with errors: unresolved sublayers, references or payloads.

    ## What it does
    Reports each composition error USD found while opening the stage (`Pcp` errors such as
    `ErrorInvalidSublayerPath`, `ErrorInvalidAssetPath`, cycles, invalid prim paths),
    one finding per prim with every error on it listed in `data.errors`.

    ## Why it matters
    USD skips what it cannot compose and carries on silently, so the asset renders with
    missing parts: a payload that holds the geometry, a sublayer that holds the lighting.

    ## Example
    ```usda
    #usda 1.0
    (
        subLayers = [@./lighting.usda@]
    )
    ```
    with no `lighting.usda` beside it.

    ## Fix
    Publish the missing file, or correct the asset path (paths are relative to the layer
    that authors them).
    """
    by_prim: dict[str | None, list[Diagnostic]] = defaultdict(list)
    for diag in stage.diagnostics:
        if diag.kind == "composition" and not _unsupported_format(diag):
            by_prim[_stage_prim(diag.prim)].append(diag)
    for prim, diags in by_prim.items():
        first = diags[0].message
        extra = f" (and {len(diags) - 1} more)" if len(diags) > 1 else ""
        yield ctx.finding(
            stage.location(prim),
            f"{first}{extra}",
            data={
                "count": len(diags),
                "errors": [{"type": d.error_type, "message": d.message} for d in diags],
            },
            fix="Publish the missing file or correct the asset path (relative to its layer).",
        )


@rule(
    code="STG003",
    name="stage-metadata-missing",
    target=StageRecord,
    severity="warning",
    options={"required": ["upAxis", "metersPerUnit"]},
)
def stage_metadata_missing(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """The stage does not author `upAxis` or `metersPerUnit` (or authors an unusable value).

    ## What it does
    Checks the root layer for the stage metadata named in `required`, and reports a value
    USD cannot read (for example `metersPerUnit` authored as a float).

    ## Why it matters
    Without them every consumer guesses: USD falls back to Y-up and centimetres, Maya and
    Blender assume their own scene settings, and a Z-up metre asset arrives lying on its
    side at a hundredth of its size. Lights' falloff and sizes scale with the unit too.

    ## Example
    ```usda
    #usda 1.0
    (
        defaultPrim = "World"
    )
    ```

    ## Fix
    Author both on the root layer: `upAxis = "Y"` and `metersPerUnit = 1`.

    ## Options
    - `required` (list of str, default `["upAxis", "metersPerUnit"]`): the metadata keys
      that must be authored; `defaultPrim` may be added.
    """
    meta = stage.meta
    authored = {
        "upAxis": meta.up_axis_authored,
        "metersPerUnit": meta.meters_per_unit_authored,
        "defaultPrim": meta.default_prim is not None,
    }
    missing = [key for key in ctx.option("required") if not authored.get(key, False)]
    problems = list(meta.metadata_errors)
    if not missing and not problems:
        return
    fallbacks = {"upAxis": meta.up_axis, "metersPerUnit": meta.meters_per_unit}
    parts = []
    if missing:
        used = [f"{key} {fallbacks[key]}" for key in missing if key in fallbacks]
        also = f" (USD falls back to {', '.join(used)})" if used else ""
        parts.append(f"{' and '.join(missing)} not authored{also}")
    parts.extend(problems)
    yield ctx.finding(
        stage.location(),
        "; ".join(parts),
        data={"missing": missing, "errors": problems},
        fix='Author them on the root layer, e.g. upAxis = "Y" and metersPerUnit = 1.',
    )


@rule(code="STG004", name="file-format-unsupported", target=StageRecord, severity="warning")
def file_format_unsupported(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """A reference or payload names a file whose format this USD build cannot read.

    ## What it does
    Reports composition arcs to files with no file-format plugin in the running USD that
    usdlight cannot read by other means either. `.mtlx` documents (which need the usdMtlx
    plugin PyPI's usd-core lacks) are read with the MaterialX library instead, so they are
    reported only when MaterialX cannot read them (not XML, or a newer MaterialX version
    than the installed library); the message says why. Bindings to materials inside such
    an arc are not reported again as MAT208.

    ## Why it matters
    The asset may be fine, but this USD (and so this check) composes those parts as empty:
    the materials they hold are neither checked nor rendered here. A consumer with the same
    build sees the same hole.

    ## Example
    ```usda
    def Material "MaterialX" (
        references = [@./mtlx/standard_surface.mtlx@</MaterialX>]
    )
    {
    }
    ```

    ## Fix
    Nothing to fix in the asset if every consumer has the plugin. Otherwise convert the
    referenced document to USD (for example with `usdcat`) and reference that instead.
    """
    by_prim: dict[str | None, list[Diagnostic]] = defaultdict(list)
    for diag in stage.diagnostics:
        if _unsupported_format(diag):
            by_prim[_stage_prim(diag.prim)].append(diag)
    for prim, diags in by_prim.items():
        assets = sorted({m.group(1) for d in diags for m in [_ASSET.search(d.message)] if m})
        named = ", ".join(f"@{a}@" for a in assets) or diags[0].message
        suffixes = sorted({PurePath(a).suffix or a for a in assets})
        reasons = sorted(
            {d.message.partition(MTLX_UNREADABLE)[2] for d in diags if MTLX_UNREADABLE in d.message}
        )
        why = f" and MaterialX cannot read it either ({'; '.join(reasons)})" if reasons else ""
        yield ctx.finding(
            stage.location(prim),
            f"{named}: this USD build has no file format plugin for "
            f"{', '.join(suffixes) or 'the referenced file'}{why}; the arc composes as empty",
            data={"count": len(diags), "errors": [d.message for d in diags]},
            fix="Repair the document: MaterialX XML of a version the installed library reads."
            if reasons
            else "Convert the referenced file to USD, or use a USD build with its plugin.",
        )


_MISSING_BINDING_API = "Found material bindings on prim"
"""USD's warning about bindings without MaterialBindingAPI: MAT209 reports it per prim."""


@rule(code="STG005", name="usd-diagnostic", target=StageRecord, severity="warning")
def usd_diagnostic(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """USD itself raised a warning or an error while opening or reading the stage.

    ## What it does
    Collects USD's own diagnostics (normally printed to the terminal and lost in logs) that
    no other rule covers, for example a deprecated `.usdc` version or a schema USD cannot
    apply (bindings without `MaterialBindingAPI` are MAT209's). Errors are reported as
    errors, warnings as warnings, status messages as info; one finding lists them all in
    `data.diagnostics`.

    ## Why it matters
    USD's warnings predict tomorrow's breakage: deprecated crate versions will stop loading
    in a future USD.

    ## Example
    `Asset @suzanne.usdc@ has deprecated version 0.7.0. Future versions of USD will not be
    able to read it.`

    ## Fix
    Follow USD's message: re-save old crate files with a current `usdcat`.
    """
    diags = [
        d
        for d in stage.diagnostics
        if d.kind != "composition" and not d.message.startswith(_MISSING_BINDING_API)
    ]
    if not diags:
        return
    worst = (
        Severity.ERROR
        if any(d.kind == "error" for d in diags)
        else Severity.WARNING
        if any(d.kind == "warning" for d in diags)
        else Severity.INFO
    )
    extra = f" (and {len(diags) - 1} more)" if len(diags) > 1 else ""
    yield ctx.finding(
        stage.location(),
        f"USD reported: {diags[0].message}{extra}",
        data={
            "count": len(diags),
            "diagnostics": [{"kind": d.kind, "message": d.message} for d in diags],
        },
        severity=worst,
        fix="Follow USD's message (re-save deprecated files, apply the API schemas it names).",
    )


# --------------------------------------------------------------------------- STG006 up axis

UP_AXIS_FLAT_COS: Final = math.cos(math.radians(UP_AXIS_FLAT_DEG))
"""The cosine of `UP_AXIS_FLAT_DEG`: a face is up along an axis when its unit normal's
component along it is at least this."""
UP_AXIS_MAX_FACES: Final = 50_000
"""Faces examined per mesh, evenly strided beyond that (tuning, not a tolerance): a ground
is a large region, whose area share 50k evenly spread faces estimate to a fraction of a
percent, so the check's cost stops growing with the mesh (README, "Normals and mesh
checks")."""
_AXES: Final = ("X", "Y", "Z")


_Faces = tuple[FloatArray, FloatArray, FloatArray]
"""Per examined face: unit world normal (oriented), area (times the sampling stride) and
centroid; in the order of the meshes."""


def _ground_areas(
    meshes: Sequence[MeshRecord],
) -> tuple[FloatArray, float, FloatArray, FloatArray, int]:
    """Per axis (X, Y, Z): the area of faces facing +axis (within `UP_AXIS_FLAT_COS`) whose
    centroid lies in the lowest `UP_AXIS_LOW_BAND` of the world bounds along it; the total
    area; the world bounds; and the number of faces examined. Visible meshes with a valid
    topology and a finite, non-singular transform only (the others are other rules'
    findings); normals follow the winding, `orientation` and a mirroring transform.

    Small meshes are examined a batch at a time (`geometry.batches`: one pass over their
    stacked faces; the same per-face arithmetic, so the same values), big ones alone."""
    faces: list[_Faces] = []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    examined = 0
    drawn = [m for m in meshes if m.visible]
    if drawn:  # the meshes without a finite, non-singular transform are not examined
        mats = np.stack([np.asarray(m.world_matrix, dtype=np.float64).reshape(4, 4) for m in drawn])
        with np.errstate(all="ignore"):
            finite = np.all(np.isfinite(mats), axis=(1, 2))
            dets = np.linalg.det(np.where(finite[:, None, None], mats, 0.0)[:, :3, :3])
        keep = finite & np.isfinite(dets) & (dets != 0.0)
        drawn = [m for m, k in zip(drawn, keep, strict=True) if k]
    for run in batches(drawn, BATCH_CORNERS):
        members = [drawn[i] for i in run]
        together = _batch_faces(members) if len(members) > 1 else None
        found = [together] if together is not None else [_mesh_faces(m) for m in members]
        for got in found:
            if got is None:
                continue
            box, sampled, n_faces = got
            lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
            faces.append(sampled)
            examined += n_faces
    ground = np.zeros(3)
    if not faces:
        return ground, 0.0, np.zeros(3), np.zeros(3), 0
    normals = np.concatenate([f[0] for f in faces])
    areas = np.concatenate([f[1] for f in faces])
    centroids = np.concatenate([f[2] for f in faces])
    band = lo + UP_AXIS_LOW_BAND * (hi - lo)
    up = normals >= UP_AXIS_FLAT_COS
    low = centroids <= band[None, :]
    ground = ((up & low) * areas[:, None]).sum(axis=0)
    return ground, float(areas.sum()), lo, hi, examined


_Examined = tuple[tuple[FloatArray, FloatArray], _Faces, int]
"""One mesh's (or one batch's) world box, faces and how many faces were examined."""


def _valid_transform(m: FloatArray) -> float | None:
    """The determinant of a finite, non-singular transform's 3x3 part, else None."""
    if not np.all(np.isfinite(m)):
        return None
    det = float(np.linalg.det(m[:3, :3]))
    return det if math.isfinite(det) and det != 0.0 else None


def _mesh_faces(mesh: MeshRecord) -> _Examined | None:
    """One mesh's box and sampled faces (None when it is not examined: see `_ground_areas`)."""
    counts = np.asarray(mesh.face_vertex_counts).reshape(-1)
    fvi = np.asarray(mesh.face_vertex_indices).reshape(-1)
    pts = np.asarray(mesh.points).reshape(-1, 3)
    m = np.asarray(mesh.world_matrix, dtype=np.float64).reshape(4, 4)
    if counts.size == 0 or pts.shape[0] == 0:
        return None
    det = _valid_transform(m)
    if det is None:
        return None
    if int(counts.min()) < 0 or int(counts.sum(dtype=np.int64)) != fvi.size:
        return None
    box = _world_box(pts, m)
    if box is None:
        return None
    stride = max(1, -(-counts.size // UP_AXIS_MAX_FACES))
    sel_counts, sel_fvi = _sampled_faces(counts, fvi, stride)
    if sel_fvi.size and (int(sel_fvi.min()) < 0 or int(sel_fvi.max()) >= pts.shape[0]):
        return None
    corners = np.asarray(pts[sel_fvi], dtype=np.float64) @ m[:3, :3] + m[3, :3]
    flip = (mesh.orientation == "leftHanded") != (det < 0.0)
    normals, areas, centroids = _oriented_faces(corners, sel_counts, np.arange(corners.shape[0]),
                                                flip)  # fmt: skip
    return box, (normals, areas * stride, centroids), int(sel_counts.size)


def _oriented_faces(
    points: FloatArray, counts: IntArray, fvi: IntArray, flip: bool | FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit normals (negated where `flip`: per face, or for all), areas and centroids of
    faces given by their world points and indices, in order (the same values whether the
    points are the corners themselves, `fvi` then counting them, or shared by corners)."""
    normals, areas = face_normals(points, counts, fvi)
    if isinstance(flip, bool):
        if flip:
            normals = -normals
    else:
        normals = normals * flip[:, None]  # +-1 per face: exact
    k = int(counts[0]) if counts.size else 0
    if k > 0 and bool(np.all(counts == k)):  # the same sum, corner by corner in order
        centroids = points[fvi[0::k]]
        for i in range(1, k):
            centroids += points[fvi[i::k]]
    else:
        starts = np.zeros(counts.size, dtype=np.int64)
        starts[1:] = np.cumsum(counts)[:-1]
        nonempty = counts > 0
        centroids = np.zeros((counts.size, 3))
        centroids[nonempty] = np.add.reduceat(points[fvi], starts[nonempty], axis=0)
    centroids /= np.maximum(counts, 1)[:, None]
    return normals, areas, centroids


def _batch_faces(members: Sequence[MeshRecord]) -> _Examined | None:
    """`_mesh_faces` of all the members together (their boxes' union, their faces in
    order, how many), from one pass over their stacked faces; None when a member is to be
    examined alone (a bad topology, transform or point, which `_mesh_faces` leaves out)."""
    stacks = [MeshArrays(m.points, m.face_vertex_counts, m.face_vertex_indices) for m in members]
    try:
        batch = batch_meshes(stacks)
    except ValueError:
        return None
    mats = np.stack([np.asarray(m.world_matrix, dtype=np.float64).reshape(4, 4) for m in members])
    if not bool(np.all(np.isfinite(mats))):
        return None
    m3, shift = mats[:, :3, :3], mats[:, 3, :3]
    dets = np.linalg.det(m3)
    n_faces = np.diff(batch.face_offsets)
    if not bool(np.all(np.isfinite(dets) & (dets != 0.0))):
        return None
    if bool(np.any(np.diff(batch.point_offsets) == 0) | np.any(n_faces == 0)):
        return None
    if int(n_faces.max()) > UP_AXIS_MAX_FACES:  # sampled: alone
        return None
    pts = batch.points
    starts = batch.point_offsets[:-1]
    local_lo = np.stack([np.minimum.reduceat(pts[:, k], starts) for k in range(3)], axis=1)
    local_hi = np.stack([np.maximum.reduceat(pts[:, k], starts) for k in range(3)], axis=1)
    local_lo, local_hi = local_lo.astype(np.float64), local_hi.astype(np.float64)
    if not bool(np.all(np.isfinite(local_lo)) and np.all(np.isfinite(local_hi))):
        return None
    # `local @ m3 + t` (the boxes' corners, every face's corners): the diagonal transforms
    # (scale and translation) all at once, as `local * scale + t`, the same arithmetic
    # (the product's terms with the matrix's zeros are exact zeros); the others member by
    # member, as `_mesh_faces` does
    diagonal = np.all((m3 == 0.0) | np.eye(3, dtype=np.bool_)[None], axis=(1, 2))
    scale = np.diagonal(m3, axis1=1, axis2=2)
    box_corners = np.where(_BOX_CORNERS[None], local_hi[:, None, :], local_lo[:, None, :])
    world = (box_corners * scale[:, None, :] + shift[:, None, :])[diagonal].reshape(-1, 3)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    if world.size:
        lo, hi = world.min(axis=0), world.max(axis=0)
    point_member = batch.members("point")  # each point moved once
    moved = np.asarray(pts, dtype=np.float64) * scale[point_member] + shift[point_member]
    left = np.array([m.orientation == "leftHanded" for m in members])
    flip = np.where(left != (dets < 0.0), -1.0, 1.0)[batch.members("face")]
    if bool(np.all(diagonal)):  # the faces read the moved points through their indices
        sampled = _oriented_faces(moved, batch.face_counts, batch.face_indices, flip)
        return (lo, hi), sampled, int(n_faces.sum())
    corners = moved[batch.face_indices]
    for i in np.flatnonzero(~diagonal):
        span = batch.span(int(i), "corner")
        local = np.asarray(pts[batch.face_indices[span]], dtype=np.float64)
        corners[span] = local @ m3[i] + shift[i]
        box = _world_box(pts[batch.span(int(i), "point")], mats[i])
        assert box is not None  # its points are finite
        lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
    sampled = _oriented_faces(corners, batch.face_counts, np.arange(corners.shape[0]), flip)
    return (lo, hi), sampled, int(n_faces.sum())


_BOX_CORNERS: Final = np.array([[(k >> j) & 1 for j in range(3)] for k in range(8)], dtype=bool)
"""The 8 corners of a box, as which of (lo, hi) each coordinate takes."""


def _world_box(pts: FloatArray, m: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """World bounds of a mesh's points, or None when a point is not finite. A transform
    without rotation (scale and translation only) maps the local box exactly, so only its
    8 corners are transformed; any other transform maps every point."""
    # column by column: numpy's reduction along axis 0 of an (n, 3) array is much slower
    local_lo = np.array([pts[:, k].min() for k in range(3)], dtype=np.float64)
    local_hi = np.array([pts[:, k].max() for k in range(3)], dtype=np.float64)
    if not (np.all(np.isfinite(local_lo)) and np.all(np.isfinite(local_hi))):
        return None
    m3 = m[:3, :3]
    if np.count_nonzero(m3 - np.diag(np.diag(m3))) == 0:
        world = np.where(_BOX_CORNERS, local_hi, local_lo) @ m3 + m[3, :3]
    else:
        world = np.asarray(pts, dtype=np.float64) @ m3 + m[3, :3]
    lo = np.array([world[:, k].min() for k in range(3)])
    hi = np.array([world[:, k].max() for k in range(3)])
    return lo, hi


def _sampled_faces(counts: IntArray, fvi: IntArray, stride: int) -> tuple[IntArray, IntArray]:
    """Every `stride`-th face: its corner counts and its point indices, gathered without any
    corner-sized temporary when every face has the same size."""
    if stride == 1:
        return counts, fvi
    picked = np.arange(0, counts.size, stride, dtype=np.int64)
    k = int(counts[0])
    if int(counts.min()) == k == int(counts.max()):
        corner = (picked[:, None] * k + np.arange(k, dtype=np.int64)[None, :]).reshape(-1)
        return counts[picked], fvi[corner]
    starts = np.zeros(counts.size, dtype=np.int64)
    starts[1:] = np.cumsum(counts[:-1], dtype=np.int64)
    sel_counts = counts[picked].astype(np.int64)
    offsets = np.cumsum(sel_counts) - sel_counts
    corner = np.repeat(starts[picked] - offsets, sel_counts) + np.arange(int(sel_counts.sum()))
    return counts[picked], fvi[corner]


@rule(code="STG006", name="up-axis-suspect", target=Scene, severity="warning")
def up_axis_suspect(scene: Scene, ctx: RuleContext) -> Iterator[Finding]:
    """The geometry looks Y-up while the stage says Z-up, or the other way round.

    ## What it does
    A heuristic. It looks for the ground: faces facing up (within 10°) along an axis and
    lying in the lowest 10 % of the world bounds along it, as a share of all the visible
    surface area. It reports the stage when the other axis than `upAxis` has a large ground
    (at least 20 % of the area, and 4 times the tagged axis's share) with something standing
    on it (the bounds rise along it by at least 5 % of their largest extent), and the bounds
    are flat that way (they extend at most half as far along it as along the tagged axis,
    which then lies in the ground). A lone plane is never judged. `data` holds
    the evidence: the tagged and the suggested axis, the ground share of each axis, the
    bounds and their extent, the faces examined (large meshes are sampled evenly).

    ## Why it matters
    Every consumer orients the asset by `upAxis`: a Y-up city tagged Z-up arrives standing
    on its edge, a wall where the ground should be, in the layout, the render and the
    physics. Nothing else fails, so the mistake is found late.

    ## Example
    ```usda
    #usda 1.0
    (
        upAxis = "Z"
    )
    def Mesh "Water"   # a plane at y = 0 facing +Y, with buildings rising along +Y
    {
        point3f[] points = [(-20, 0, 20), (20, 0, 20), (20, 0, -20), (-20, 0, -20)]
        ...
    }
    ```

    ## Fix
    Author the axis the geometry was built in (`upAxis = "Y"`), or, when the pipeline
    needs Z-up, rotate the asset +90° about X (Y-up to Z-up; −90° the other way) at its
    root and keep `upAxis = "Z"`.
    """
    tagged = scene.stage.meta.up_axis.upper()
    if tagged not in ("Y", "Z"):
        return
    other = "Z" if tagged == "Y" else "Y"
    ground, total, lo, hi, examined = _ground_areas(scene.meshes)
    if not total > 0.0:
        return
    share = ground / total
    extent = hi - lo
    t, o = _AXES.index(tagged), _AXES.index(other)
    largest = float(extent.max())
    if not (share[o] >= UP_AXIS_MIN_GROUND_SHARE
            and share[o] >= UP_AXIS_DOMINANCE * share[t]
            and largest > 0.0 and extent[o] >= UP_AXIS_MIN_RISE * largest
            and extent[o] <= UP_AXIS_MAX_RISE * extent[t]):  # fmt: skip
        return
    yield ctx.finding(
        scene.stage.location(),
        f"upAxis is {tagged}, but the geometry looks {other}-up: {share[o]:.0%} of its surface "
        f"area is ground facing +{other} at the bottom of the bounds, {share[t]:.0%} faces "
        f"+{tagged} there; the bounds extend {extent[o]:.4g} along {other} and "
        f"{extent[t]:.4g} along {tagged}",
        data={
            "tagged_axis": tagged,
            "suggested_axis": other,
            "ground_share": {a: round(float(share[i]), 4) for i, a in enumerate(_AXES)},
            "bounds": {
                "lo": [round(float(v), 6) for v in lo],
                "hi": [round(float(v), 6) for v in hi],
            },
            "extent": [round(float(v), 6) for v in extent],
            "faces_examined": examined,
        },
        fix=f'Author upAxis = "{other}" on the root layer, or rotate the asset to '
        f"{tagged}-up at its root ({'+' if other == 'Y' else '-'}90° about X).",
    )
