"""GEO3xx: mesh normals and topology, one counted finding per prim and defect."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from usdlight import wording
from usdlight.findings import Finding, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.mesh_checks import EdgeSet, Elements, MeshChecks
from usdlight.scene.model import MeshRecord, Scene
from usdlight.tolerances import (
    EXTENT_TOLERANCE,
    NORMAL_UNIT_TOLERANCE,
    NORMAL_ZERO_LENGTH,
    SMOOTHING_MAX_ANGLE_DEG,
    WINDING_SHARE,
)

_FIX = "Run `usdlight fix STAGE --output FIX.usda` for an override layer with the repair."

MeshRule = Callable[[MeshChecks, RuleContext], Iterator[Finding]]


def _instanced(fn: MeshRule) -> MeshRule:
    """A mesh rule whose findings on an instanced mesh (a PointInstancer's prototype, or the
    instance proxies of one prototype grouped into one record) say how many instances share
    the defect: `data.instances` and `data.instance_source`, and the message."""

    @functools.wraps(fn)
    def counted(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
        mesh = m.mesh
        for f in fn(m, ctx):
            if mesh.instance_source is None:
                yield f
                continue
            k = mesh.instances
            via = "native instances" if mesh.instance_source == "native" else "a PointInstancer"
            yield dataclasses.replace(
                f,
                message=f"{f.message}; checked once for its {k} instance{'s' * (k != 1)} ({via})",
                data={**f.data, "instances": k, "instance_source": mesh.instance_source},
            )

    return counted


def _normals_prop(m: MeshChecks) -> str | None:
    return m.mesh.normals.name if m.mesh.normals is not None else None


def _shaded_normals(m: MeshChecks) -> bool:
    """Normals a renderer uses: authored, readable, on a polygonal (not subdivided) mesh."""
    n = m.mesh.normals
    return n is not None and n.type_error is None and m.mesh.subdivision_scheme == "none"


_FOLDED = ("is a sliver folded back over its", "are slivers folded back over their")


def _of(e: Elements, element: str, verb: tuple[str, str] = ("", "")) -> str:
    """`1 of 4 faces has ...`: the count, the noun (by the total) and the verb (by the count)
    as `wording` forms them."""
    head = wording.count_of(e.count, e.total, element)
    words = wording.agree(e.count, *verb)
    return f"{head} {words}" if words else head


def _edge_data(e: EdgeSet) -> dict[str, Any]:
    return {"count": e.count, "total": e.total, "first_edges": [list(p) for p in e.first]}


@rule(code="GEO301", name="mesh-normals-not-unit", target=MeshChecks, severity="warning",
      fixable=True)  # fmt: skip
@_instanced
def mesh_normals_not_unit(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals whose length differs from 1 beyond tolerance.

    ## What it does
    Counts the authored normals (points, faces or face-vertices, as the interpolation says;
    values for an indexed primvar) whose length differs from 1 by more than 0.1 %, and
    reports the largest deviation. Zero-length and non-finite normals are GEO302's.

    ## Why it matters
    Shaders that do not renormalize (many real-time ones, and Gouraud shading everywhere)
    scale N·L by the length: a normal of length 2 shades the vertex twice as bright.

    ## Example
    ```usda
    normal3f[] primvars:normals = [(0, 0, 2), (0, 0, 2), (0, 0, 2)]
    ```

    ## Fix
    Renormalize the normals; `usdlight fix` writes them renormalized into an override layer.
    """
    e = m.normals_not_unit
    if not e or not _shaded_normals(m):
        return
    yield ctx.finding(
        m.location(_normals_prop(m)),
        f"{_of(e, m.normals_element, ('has a normal', 'have normals'))} not of unit length "
        f"(off by up to "
        f"{m.max_unit_error:.3g}; tolerance {NORMAL_UNIT_TOLERANCE:g})",
        data={**e.to_data(m.normals_element), "max_error": m.max_unit_error},
        fix=_FIX,
    )


@rule(code="GEO302", name="mesh-normals-degenerate", target=MeshChecks, severity="error",
      fixable=True)  # fmt: skip
@_instanced
def mesh_normals_degenerate(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Zero-length or non-finite (NaN, infinite) normals.

    ## What it does
    Counts the authored normals that are NaN or infinite, and those shorter than 1e-6 (a
    zero vector, or a cancelled average), separately.

    ## Why it matters
    A zero or NaN normal has no direction: renderers produce black or NaN pixels, and a
    single NaN can poison a denoiser or a whole mip chain.

    ## Example
    ```usda
    normal3f[] normals = [(0, 0, 0), (nan, 0, 1), (0, 0, 1)]
    ```

    ## Fix
    Recompute the affected normals from the faces around them; `usdlight fix` does, flat or
    smooth as the rest of the mesh is.
    """
    zero, bad = m.normals_zero, m.normals_nonfinite
    if not (zero or bad) or not _shaded_normals(m):
        return
    parts = []
    if bad:
        parts.append(f"{bad.count} non-finite")
    if zero:
        parts.append(f"{zero.count} zero-length (< {NORMAL_ZERO_LENGTH:g})")
    total = zero.total or bad.total
    first = sorted(set(zero.first) | set(bad.first))[: max(len(zero.first), len(bad.first))]
    yield ctx.finding(
        m.location(_normals_prop(m)),
        f"{' and '.join(parts)} {wording.agree(zero.count + bad.count, 'normal', 'normals')} "
        f"of {wording.count(total, m.normals_element)}",
        data={
            "count": zero.count + bad.count,
            "total": total,
            "element": m.normals_element,
            "first_indices": first,
            "nonfinite": bad.count,
            "zero_length": zero.count,
        },
        fix=_FIX,
    )


@rule(code="GEO303", name="mesh-normals-count-mismatch", target=MeshChecks, severity="error",
      fixable=True)  # fmt: skip
@_instanced
def mesh_normals_count_mismatch(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals whose count does not match their interpolation, or indices out of range.

    ## What it does
    Checks the number of normals (after indexing) against what the interpolation needs:
    1 for constant, one per face for uniform, one per point for vertex and varying, one per
    face-vertex for faceVarying; and that every index of an indexed primvar is in range.

    ## Why it matters
    Renderers reject such normals or read past the array: the mesh renders faceted,
    garbled, or not at all, differently in every tool.

    ## Example
    ```usda
    normal3f[] normals = [(0, 0, 1)] (interpolation = "vertex")   # 4 points
    ```

    ## Fix
    Re-export the normals with the interpolation they were computed for, or let `usdlight
    fix` recompute them.
    """
    if m.normals_count_error is None or m.mesh.subdivision_scheme != "none":
        return
    yield ctx.finding(
        m.location(_normals_prop(m)),
        m.normals_count_error,
        data={"reason": m.normals_count_error},
        fix=_FIX,
    )


@rule(code="GEO304", name="mesh-normals-flipped", target=MeshChecks, severity="error",
      fixable=True)  # fmt: skip
@_instanced
def mesh_normals_flipped(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals opposing the geometric normal given by the winding and `orientation`.

    ## What it does
    For every face, compares the sum of its corners' normals with the normal its winding
    gives (right-hand rule, negated for `orientation = "leftHanded"`) and counts the faces
    where they point more than 90° apart. Faces are judged one by one, so a mesh with one
    flipped face among a million is caught with the count 1. A mirroring transform is
    correct (renderers flip the front face with it) and does not fire.

    The finding says which is likely wrong, shell by shell (a shell: faces joined across
    consistently wound edges). A few faces against their neighbours are the normals' fault
    (`data.likely_cause = "normals"`). A shell whose normals oppose its winding on at least
    80 % of its faces is consistently reversed, and its winding (or the mesh's
    `orientation`) is the likely fault (`"winding"`; `"mixed"` when both occur). A closed
    shell's signed volume decides instead: wound inwards with most normals outwards, the
    winding is at fault; wound outwards, the normals (they point inwards). `data` carries
    `winding_faces` (flipped faces in such shells), `flipped_share` (of the judged faces),
    `shells`, `reversed_shells` and `whole_mesh` (flipping `orientation` would repair it).

    ## Why it matters
    Flipped faces are lit from behind and culled as back faces: dark patches, holes with
    backface culling, and wrong refraction. Rewriting the normals of a mesh whose winding is
    what is wrong turns a correct look upside down.

    ## Example
    A cube exported with the normals of one side pointing inwards; or a grid tagged
    `orientation = "leftHanded"` whose faces are wound counter-clockwise seen from its
    upward normals (every face flipped: the tag is wrong, not the normals).

    ## Fix
    Recompute the normals of those faces (`usdlight fix`). When the winding is the likely
    fault, `usdlight fix` leaves the normals alone; `usdlight fix --flip-orientation` flips
    the mesh's `orientation` instead (or reverse the faces' winding in the DCC).
    """
    # The decision, per face: usdlight.scene.mesh_checks.facts.flipped; the likely cause:
    # usdlight.scene.mesh_checks.winding.flip_causes (both computed once by check_mesh).
    e = m.flipped_faces
    if not e or not _shaded_normals(m):
        return
    causes = m.flip_causes
    side = "orientation leftHanded" if m.mesh.orientation == "leftHanded" else "rightHanded"
    verb = ("has normals opposing its", "have normals opposing their")
    message = f"{_of(e, 'face', verb)} winding ({side})"
    data: dict[str, Any] = dict(e.to_data("face"))
    fix = _FIX
    if causes is not None:
        cause = causes.likely_cause
        data.update(
            likely_cause=cause,
            winding_faces=causes.winding,
            flipped_share=round(causes.flipped / max(causes.judged, 1), 6),
            shells=causes.shells,
            reversed_shells=causes.reversed_shells,
            whole_mesh=causes.whole_mesh,
        )
        if causes.whole_mesh:
            message += (": the whole mesh is consistently against its normals, so its winding "
                        "or `orientation` is the likely fault, not the normals")  # fmt: skip
            fix = ("Flip the mesh's orientation (`usdlight fix STAGE --output FIX.usda "
                   "--flip-orientation`) or reverse its winding in the DCC.")  # fmt: skip
        elif cause == "normals" and causes.flipped >= WINDING_SHARE * causes.judged:
            message += (": the winding encloses a positive volume, so the normals, not the "
                        "winding, point the wrong way (inwards)")  # fmt: skip
        elif cause != "normals":
            message += (f": {causes.winding} of them in {causes.reversed_shells} shell(s) "
                        "wound against their normals (the winding is likely wrong)")  # fmt: skip
            fix = ("Reverse the winding of the reversed shells in the DCC; `usdlight fix` "
                   "repairs the normals of the other flipped faces.")  # fmt: skip
    yield ctx.finding(m.location(_normals_prop(m)), message, data=data, fix=fix)


@rule(code="GEO305", name="mesh-normals-ignored-on-subdiv", target=MeshChecks,
      severity="warning")  # fmt: skip
@_instanced
def mesh_normals_ignored_on_subdiv(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals authored on a subdivision surface, which renderers ignore.

    ## What it does
    Reports a mesh whose `subdivisionScheme` is not `none` (the fallback is `catmullClark`)
    and that authors `normals` or `primvars:normals`.

    ## Why it matters
    Subdivision surfaces get their normals from the limit surface; the authored ones are
    dropped, so a look that depends on them (hard edges, custom normals) silently
    disappears. Usually the exporter forgot `subdivisionScheme = "none"` on a polygon mesh.

    ## Example
    ```usda
    def Mesh "Body" {   # no subdivisionScheme: catmullClark
        normal3f[] normals = [...]
    }
    ```

    ## Fix
    Author `uniform token subdivisionScheme = "none"` for a polygonal mesh, or remove the
    normals from a subdivision surface.
    """
    n = m.mesh.normals
    if n is None or n.type_error is not None or m.mesh.subdivision_scheme == "none":
        return  # wrongly typed normals are GEO311's
    yield ctx.finding(
        m.location(_normals_prop(m)),
        f"normals are authored but subdivisionScheme is {m.mesh.subdivision_scheme!r}: "
        "renderers ignore them",
        data={"subdivision_scheme": m.mesh.subdivision_scheme},
        fix='Author subdivisionScheme = "none" for a polygonal mesh, or drop the normals.',
    )


@rule(code="GEO306", name="mesh-normals-missing", target=MeshChecks, severity="info")
@_instanced
def mesh_normals_missing(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """A polygonal mesh (`subdivisionScheme = "none"`) without normals.

    ## What it does
    Reports polygonal meshes with faces and neither `primvars:normals` nor `normals`.

    ## Why it matters
    Renderers compute normals themselves, each its own way (flat in some, smooth in
    others): the asset's look then depends on the tool. Info, because it is often intended.

    ## Example
    ```usda
    def Mesh "Floor" { uniform token subdivisionScheme = "none" }   # no normals
    ```

    ## Fix
    Export normals (flat or smooth as intended) with the mesh.
    """
    if m.mesh.normals is not None or m.mesh.subdivision_scheme != "none" or not m.mesh.n_faces:
        return
    yield ctx.finding(
        m.location(),
        "polygonal mesh without normals: each renderer computes its own",
        data={"faces": m.mesh.n_faces},
        fix="Export normals with the mesh.",
    )


@rule(code="GEO307", name="mesh-normals-inconsistent-smoothing", target=MeshChecks,
      severity="warning")  # fmt: skip
@_instanced
def mesh_normals_inconsistent_smoothing(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals neither flat nor averaged where the topology says they should be.

    ## What it does
    Finds the face-vertices whose normal is more than 45° from its face's normal and from
    every standard average (unweighted, area- and angle-weighted) of the normals of the
    faces around its point: no smoothing, hard-edged or not, produces them. `data.count`
    counts the elements the normals' interpolation names: points for vertex normals, faces
    for uniform ones, face-vertices for faceVarying ones.

    ## Why it matters
    These corners shade as if the surface were turned: dark or bright streaks that follow
    the tessellation, visible in Gouraud and Phong shading alike. Typical causes are normals
    left over from before a deformation or a topology change.

    ## Example
    A plane whose vertex normals all point along +X.

    ## Fix
    Recompute the normals (smooth, with hard edges where wanted).
    """
    e = m.smoothing_outliers
    if not e or not _shaded_normals(m):
        return
    yield ctx.finding(
        m.location(_normals_prop(m)),
        f"{_of(e, m.smoothing_element, ('has a normal', 'have normals'))} more than "
        f"{SMOOTHING_MAX_ANGLE_DEG:g}° from "
        f"the faces and from every average around the point (up to "
        f"{m.max_smoothing_deg:.0f}°)",
        data={**e.to_data(m.smoothing_element), "max_angle_deg": m.max_smoothing_deg},
        fix="Recompute the normals from the faces.",
    )


@rule(code="GEO308", name="mesh-degenerate-faces", target=MeshChecks, severity="warning")
@_instanced
def mesh_degenerate_faces(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Zero-area faces, faces with fewer than 3 vertices, out-of-range indices.

    ## What it does
    Counts faces with fewer than 3 corners, corners whose point index is outside the
    points array, and faces of 3 or more corners with no area (collinear or repeated
    points), in one finding per mesh. Counts that do not add up to the indices, fewer than
    3 corners and bad indices are errors; zero-area faces alone are a warning.

    ## Why it matters
    Out-of-range indices crash some importers and read garbage in others; zero-area faces
    have no normal, break smoothing, UV unwrapping and physics.

    ## Example
    ```usda
    int[] faceVertexCounts = [3, 2]
    int[] faceVertexIndices = [0, 1, 7, 1, 2]   # 7 is past the last point
    ```

    ## Fix
    Clean up the mesh in the DCC (merge by distance, delete degenerate geometry).
    """
    if m.counts_mismatch is not None:
        yield ctx.finding(
            m.location("faceVertexCounts"),
            m.counts_mismatch,
            data={"reason": m.counts_mismatch},
            severity=Severity.ERROR,
            fix="Re-export the mesh: its topology arrays do not agree.",
        )
        return
    parts, data = [], {}
    for e, what, key in (
        (m.small_faces, "with fewer than 3 vertices", "small_faces"),
        (m.bad_index_faces, "with an out-of-range point index", "bad_index_faces"),
        (m.repeated_vertex, "with a repeated vertex", "repeated_vertex_faces"),
        (m.zero_area, "", "zero_area_faces"),
    ):
        if e:
            noun = "face" if what else "zero-area face"
            parts.append(f"{wording.count(e.count, noun)} {what}".rstrip())
            data[key] = e.to_data("face")
    if not parts:
        return
    if m.bad_indices:
        data["bad_indices"] = m.bad_indices.to_data("face-vertex")
    hard = bool(m.small_faces or m.bad_indices)
    faces = sorted({i for e in (m.small_faces, m.bad_index_faces, m.repeated_vertex,
                                m.zero_area) for i in e.first})  # fmt: skip
    count = m.small_faces.count + m.bad_index_faces.count + m.repeated_vertex.count
    yield ctx.finding(
        m.location("faceVertexIndices"),
        f"{'; '.join(parts)} (of {wording.count(m.mesh.n_faces, 'face')})",
        data={
            "count": count + m.zero_area.count,
            "total": m.mesh.n_faces,
            "element": "face",
            "first_indices": faces[:8],
            **data,
        },
        severity=Severity.ERROR if hard else None,
        fix="Delete degenerate faces and fix the indices in the DCC.",
    )


@rule(code="GEO309", name="mesh-non-manifold", target=MeshChecks, severity="warning")
@_instanced
def mesh_non_manifold(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Non-manifold edges or vertices, or inconsistent winding between neighbours.

    ## What it does
    Counts edges shared by more than two faces, points where separate fans of faces meet
    (a bow-tie, two closed shells touching at a point), and edges whose two faces traverse
    them in the same direction (the neighbours' winding disagrees).

    ## Why it matters
    Smoothing, subdivision, booleans, remeshing and simulation assume a manifold surface;
    inconsistent winding flips the front face of half the neighbours, so backface culling
    and normals computed by the renderer disagree across the edge.

    ## Example
    Three quads sharing one edge (a T-junction fin), or a face whose winding was reversed.

    ## Fix
    Split the non-manifold geometry in the DCC; "conform normals" / "unify winding" fixes
    the winding.
    """
    e, v, w = m.nonmanifold_edges, m.nonmanifold_vertices, m.winding_flips
    if not (e or v or w):
        return
    parts = []
    if e:
        parts.append(f"{e.count} non-manifold edges (shared by 3+ faces)")
    if v:
        parts.append(f"{v.count} non-manifold vertices")
    if w:
        parts.append(f"{w.count} edges with inconsistent winding")
    yield ctx.finding(
        m.location("faceVertexIndices"),
        f"{'; '.join(parts)} (of {max(e.total, w.total)} edges, {v.total} points)",
        data={
            "count": e.count + v.count + w.count,
            "total": max(e.total, w.total),
            "nonmanifold_edges": _edge_data(e),
            "nonmanifold_vertices": v.to_data("point"),
            "inconsistent_winding": _edge_data(w),
        },
        fix="Split the non-manifold geometry and unify the winding in the DCC.",
    )


@rule(code="GEO310", name="mesh-unused-points", target=MeshChecks, severity="info")
@_instanced
def mesh_unused_points(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Points no face uses.

    ## What it does
    Counts the points that no face-vertex index refers to.

    ## Why it matters
    They inflate the file, the bounds (`extent`) and vertex-interpolated primvars, and
    often betray geometry deleted without cleaning up.

    ## Example
    A mesh with 8 points whose only face uses 3 of them.

    ## Fix
    Delete loose vertices in the DCC before exporting.
    """
    e = m.unused_points
    if not e or not m.topology_ok or not m.mesh.n_faces:
        return
    yield ctx.finding(
        m.location("points"),
        f"{_of(e, 'point', ('is', 'are'))} used by no face",
        data=e.to_data("point"),
        fix="Delete loose vertices before exporting.",
    )


@rule(code="GEO311", name="mesh-normals-wrong-type", target=MeshChecks, severity="error",
      fixable=True)  # fmt: skip
@_instanced
def mesh_normals_wrong_type(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Normals authored with a type that cannot hold normals (e.g. `int[]`).

    ## What it does
    Reports `normals` or `primvars:normals` whose value is not an array of 3-component
    numbers (an `int[]`, a `float[]`, a `float2[]`, ...).

    ## Why it matters
    USD reads them as no normals at all (renderers compute their own), or an importer
    rejects the mesh; the author clearly meant something else.

    ## Example
    ```usda
    int[] normals = [0, 0, 1]
    ```

    ## Fix
    Author the normals as `normal3f[]`.
    """
    if m.normals_type_error is None:
        return
    yield ctx.finding(
        m.location(_normals_prop(m)),
        f"normals are {m.normals_type_error}",
        data={"type": m.mesh.normals.type_name if m.mesh.normals else None},
        fix="Author the normals as normal3f[].",
    )


@rule(code="GEO312", name="mesh-points-non-finite", target=MeshChecks, severity="error")
@_instanced
def mesh_points_non_finite(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Points with a NaN or infinite coordinate.

    ## What it does
    Counts the mesh's points whose position is not finite.

    ## Why it matters
    Renderers drop or garble every face that uses such a point; bounds (`extent`), framing
    and physics break, and a single NaN can make a whole BVH build fail.

    ## Example
    ```usda
    point3f[] points = [(0, 0, 0), (nan, 0, 0), (0, 1, 0)]
    ```

    ## Fix
    Re-export the mesh; the NaN usually comes from a division by zero in a deformer.
    """
    e = m.nonfinite_points
    if not e:
        return
    yield ctx.finding(
        m.location("points"),
        f"{_of(e, 'point', ('has', 'have'))} a NaN or infinite coordinate",
        data=e.to_data("point"),
        fix="Re-export the mesh with finite point positions.",
    )


@rule(code="GEO315", name="mesh-folded-slivers", target=MeshChecks, severity="warning")
@_instanced
def mesh_folded_slivers(m: MeshChecks, ctx: RuleContext) -> Iterator[Finding]:
    """Sliver faces folded back over their neighbours.

    ## What it does
    Among the slivers (faces thinner than about 500:1, which GEO304 and GEO307 do not
    judge), counts those whose winding's normal makes more than 90° with the summed normals
    of the judged faces around their corners: the sliver lies folded back over its
    neighbour. The test uses the geometry only (not the authored normals).

    ## Why it matters
    A folded sliver's normal points into the surface: a renderer that computes normals (or
    a repair that averages face normals) gets a dark streak or a dent along it, and
    backface culling shows a crack. Its normal is no reference, so `usdlight fix` never
    derives a normal from it: it uses the faces around it.

    ## Example
    A quad split into four triangles around a point nudged 0.0001 units across the
    diagonal: the thin triangle along the diagonal faces down while its neighbours face up.

    ## Fix
    Collapse the sliver in the DCC (merge by distance, or dissolve the degenerate edge).
    """
    e = m.folded_slivers
    if not e:
        return
    yield ctx.finding(
        m.location("faceVertexIndices"),
        f"{_of(e, 'face', _FOLDED)} neighbours ("
        f"{wording.agree(e.count, 'its normal points', 'their normals point')} into the "
        f"surface; {wording.agree(e.count, 'it is', 'they are')} no reference for smoothing "
        "or repairs)",
        data=e.to_data("face"),
        fix="Collapse the slivers in the DCC (merge by distance, dissolve degenerate edges).",
    )


@rule(code="GEO313", name="geometry-not-drawn", target=Scene, severity="info")
def geometry_not_drawn(scene: Scene, ctx: RuleContext) -> Iterator[Finding]:
    """A geometry prim that usdlight neither checks nor draws.

    ## What it does
    Reports, one finding per prim with its type in `data.type`, every geometry prim lint and
    render leave out: curves (`BasisCurves`, `NurbsCurves`, `HermiteCurves`), `Points`,
    `NurbsPatch`, `TetMesh` and Gprim types usdlight does not know (info), and drawable prims
    whose data is broken (warning, `data.reason` says what): a PointInstancer whose
    `protoIndices` name a prototype it does not have, whose `positions`, `orientations` or
    `scales` do not match `protoIndices` in length, whose prototype is not a prim, or which
    is nested too deep; a gprim with a negative, zero or NaN size.

    ## Why it matters
    What is not drawn is not checked either: a preview without the hair or the scattered
    rocks looks complete, and a clean lint says nothing about geometry it never read. A
    broken instancer draws nothing (or garbage) in every renderer.

    ## Example
    ```usda
    def PointInstancer "Rocks" {
        rel prototypes = [</Rocks/Protos/Rock>]
        int[] protoIndices = [0, 1]   # there is no prototype 1
        point3f[] positions = [(0, 0, 0), (1, 0, 0)]
    }
    ```

    ## Fix
    Curves and points need no fix (check them in a renderer that draws them); repair a
    broken instancer's arrays or prototypes in the DCC that scattered it.
    """
    for u in scene.undrawn:
        invalid = u.kind == "invalid"
        what = f"{u.type_name} is not drawn or checked by usdlight"
        yield ctx.finding(
            u.location(),
            f"{what}: {u.reason}" if invalid else f"{what} ({u.reason})",
            data={"type": u.type_name, "reason": u.reason, "kind": u.kind},
            severity=Severity.WARNING if invalid else None,
            fix="Repair the prim's data in the DCC that wrote it." if invalid else None,
        )


def _box(b: Any) -> list[list[float | None]]:
    """A (2, 3) box as JSON rows (non-finite numbers as null)."""
    return [[float(x) if np.isfinite(x) else None for x in row] for row in np.asarray(b)]


@rule(code="GEO314", name="gprim-extent-mismatch", target=MeshRecord, severity="warning")
def gprim_extent_mismatch(mesh: MeshRecord, ctx: RuleContext) -> Iterator[Finding]:
    """A gprim whose authored `extent` is not the box its own parameters give.

    ## What it does
    For a Sphere, Cube, Cylinder, Cone, Capsule, Plane, Cylinder_1 or Capsule_1 that
    authors `extent`, compares it with the extent UsdGeom's schema computes from `radius`,
    `size`, `height`, `width`, `length`, `radiusTop`, `radiusBottom` and `axis`, and reports
    a difference larger than 0.1 % of the schema box's largest coordinate, with both boxes
    (`data.authored`, `data.schema`).

    ## Why it matters
    Renderers and USD's bounding-box cache trust the authored extent: a sphere grown from
    radius 1 to 2 without its extent is culled while still on screen, framed wrongly, and
    clipped by bounds-based selection and physics.

    ## Example
    ```usda
    def Sphere "Ball" {
        float3[] extent = [(-1, -1, -1), (1, 1, 1)]
        double radius = 2
    }
    ```

    ## Fix
    Recompute the extent (`UsdGeom.Boundable.ComputeExtentFromPlugins`) after changing the
    gprim's parameters, or delete it.
    """
    authored, schema = mesh.authored_extent, mesh.schema_extent
    if authored is None or schema is None:
        return
    scale = float(np.max(np.abs(schema)))
    with np.errstate(invalid="ignore"):
        off = float(np.max(np.abs(np.asarray(authored, dtype=np.float64) - schema)))
    if np.isfinite(off) and off <= EXTENT_TOLERANCE * scale:
        return
    shown = f"{off:.3g}" if np.isfinite(off) else "a non-finite amount"
    yield ctx.finding(
        mesh.location("extent"),
        f"the authored extent differs from the {mesh.source_type}'s own by {shown} "
        f"(tolerance {EXTENT_TOLERANCE:g} of its size)",
        data={
            "type": mesh.source_type,
            "authored": _box(authored),
            "schema": _box(schema),
            "max_difference": off if np.isfinite(off) else None,
        },
        fix="Recompute the extent from the gprim's parameters, or delete it.",
    )
