"""Scene -> RenderScene: the world-space triangles, materials, lights and camera to draw.

Render preparation: the one step between a stage's analysis (`usdlight.analysis.Analysis`:
its scene, normalized lights and materials, rendering space) and the renderers. Every
renderer (the exact reference, the VTK previews) draws what this builds, so all images of a
stage start from the same numbers:

* meshes: visible ones only, in path order, as world-space indexed triangles (fans for
  convex polygons, ear clipping for concave ones, degenerate polygons skipped): the vertices
  are the mesh's points where each point has one normal, else its face-vertex corners
  (`RenderMesh`), so a grid's point is held once rather than once per triangle corner. The winding
  is counter-clockwise seen from the front: `orientation = "leftHanded"` and a mirroring
  world transform (negative determinant) each reverse it, and together cancel;
* normals: the authored ones (`primvars:normals` wins over `normals`; any interpolation,
  indexed or not) times the inverse transpose of the world matrix, normalized. Meshes with
  none, and subdivision surfaces (whose authored normals renderers ignore, GEO305), get
  angle-weighted vertex normals of the world-space mesh, oriented to its front. Authored
  normals that cannot be expanded to the corners (wrong count, bad indices) are replaced by
  computed ones the same way;
* materials: the analysis' normalized materials per face: a `materialBind` GeomSubset's
  usable material for its faces, else the mesh's usable material, else the mesh's
  displayColor / default fallback entry (named by the mesh's path);
* lights: every normalized light (`Analysis.lights`) whose form is not `none`; ambient: the
  dome lights' `scene_ambient`;
* excluded: meshes left out, as `"<path>: <reason>"` (invisible, non-finite points, invalid
  topology, a singular or non-finite transform, no faces, no non-degenerate face).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Sequence
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from usdlight.analysis import Analysis
from usdlight.progress import progress
from usdlight.render.camera import auto_camera, camera_from_record
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.geometry import expand_to_corners, face_normals, vertex_average_normals
from usdlight.scene.geometry.batches import MeshArrays, MeshBatch, batch_meshes, batches
from usdlight.scene.lights import NormalizedLight, scene_ambient
from usdlight.scene.materials import (
    DEFAULT_DIFFUSE,
    MeshShading,
    NormalizedMaterial,
    fallback_material,
)
from usdlight.scene.model import MAX_DRAWN_INSTANCE_TRIANGLES, READ_SCENE, MeshRecord, Scene
from usdlight.scene.triangulate import triangulate
from usdlight.shading.scene import (
    Camera,
    MeshTexcoords,
    RenderMesh,
    RenderScene,
    ShadingMaterial,
)
from usdlight.tolerances import SIMILARITY_TOLERANCE, SINGULAR_DET
from usdlight.vectors import unit_rows

__all__ = ["RENDER_READS", "MeshExcluded", "render_mesh", "render_scene", "shading_material"]

RENDER_READS = READ_SCENE
"""What a render reads of a stage: everything but OpenUSD's own validators (they change no
pixel)."""


class MeshExcluded(ValueError):
    """A mesh that cannot be drawn; the message is the reason (one line)."""


def shading_material(m: NormalizedMaterial) -> ShadingMaterial:
    """The renderer's copy of a normalized material (name = the material's path)."""
    return ShadingMaterial(
        name=m.path,
        ka=m.ka,
        kd=m.kd,
        ks=m.ks,
        p=m.p,
        p_blinn=m.p_blinn,
        emission=m.emission,
        opacity=m.opacity,
        textures=tuple(m.term_textures),
    )


def render_mesh(
    mesh: MeshRecord,
    face_material: Sequence[int] | IntArray,
    texcoords: Collection[str] | None = None,
    *,
    faces: bool = True,
) -> RenderMesh:
    """One mesh as world-space triangles (see the module docs).

    Parameters
    ----------
    mesh : the mesh record.
    face_material : (n_faces,) int, the RenderScene material index of every face.
    texcoords : the texture-coordinate primvars to carry (expanded to the triangle corners,
        any interpolation, indexed or not); None carries every one the mesh has.
    faces : compute the source polygons' normals and centroids (what flat shading reads);
        False leaves `face_normals` and `face_centroids` read-only zeros that hold no memory
        (at 4M triangles, 192 MB and the Newell pass a mesh with authored normals skips).

    Raises
    ------
    MeshExcluded
        The mesh cannot be drawn; the message says why.
    """
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64).reshape(-1)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64).reshape(-1)
    pts = np.asarray(mesh.points, dtype=np.float64).reshape(-1, 3)
    n_points = pts.shape[0]
    if counts.size == 0:
        raise MeshExcluded("no faces")
    if int(counts.min()) < 0 or int(counts.sum()) != fvi.size:
        raise MeshExcluded("invalid topology (face vertex counts do not match the indices)")
    if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points):
        raise MeshExcluded("invalid topology (a face vertex index is out of range)")
    bad_points = int(np.count_nonzero(~np.all(np.isfinite(pts), axis=1)))
    if bad_points:
        raise MeshExcluded(f"non-finite points ({bad_points} of {n_points})")
    m = np.asarray(mesh.world_matrix, dtype=np.float64).reshape(4, 4)
    if not np.all(np.isfinite(m)):
        raise MeshExcluded("non-finite world transform")
    m3 = m[:3, :3]
    det = float(np.linalg.det(m3))
    if not (math.isfinite(det) and abs(det) > SINGULAR_DET):
        raise MeshExcluded("singular world transform (an axis is scaled to zero)")
    world = _placed(pts, m3, m[3, :3])
    fm = np.asarray(face_material, dtype=np.int64).reshape(-1)
    if fm.shape[0] != counts.shape[0]:
        raise ValueError(f"{fm.shape[0]} face materials for {counts.shape[0]} faces")

    tri, face = triangulate(world, counts, fvi)
    if tri.shape[0] == 0:
        raise MeshExcluded("no non-degenerate face")
    flip = (mesh.orientation == "leftHanded") != (det < 0.0)
    if flip:
        tri = tri[:, [0, 2, 1]]
    # Vertices: the mesh's points when each point has one normal (vertex-interpolated or
    # computed normals), else its face-vertex corners (faceVarying, uniform, constant).
    normals, per_point = _authored_normals(mesh, counts, fvi, n_points, m3)
    front: FloatArray | None = None
    if faces or normals is None:
        fn, areas = face_normals(world, counts, fvi)
        front = -fn if flip else fn
    if normals is None:
        assert front is not None
        normals = vertex_average_normals(front, areas, counts, fvi, world, n_points, "angle")
        per_point = True

    starts = np.zeros(counts.shape[0], dtype=np.int64)
    if counts.shape[0] > 1:
        starts[1:] = np.cumsum(counts)[:-1]
    centroids: FloatArray | None = None
    if faces:
        nonempty = counts > 0
        sums = np.zeros((counts.shape[0], 3))
        sums[nonempty] = np.add.reduceat(world[fvi], starts[nonempty], axis=0)
        centroids = sums / np.maximum(counts, 1)[:, None]
    uv, uv_problems = _texcoords(mesh, texcoords, counts, fvi, n_points, tri, face, starts)
    # one triangle per face (an all-triangle mesh): `face` is 0, 1, 2, ... (triangulate
    # keeps the faces' order), so the per-face arrays are the per-triangle ones as they are
    own = face.shape[0] == counts.shape[0] and bool(
        np.array_equal(face, np.arange(counts.shape[0]))
    )

    def per_triangle(values: npt.NDArray[Any] | None) -> npt.NDArray[Any]:
        if values is None:  # not asked for: zeros that hold no memory (read-only)
            return np.broadcast_to(np.zeros(3), (face.shape[0], 3))
        return values if own else np.ascontiguousarray(values[face])

    return RenderMesh(
        mesh.path,
        vertices=world if per_point else np.ascontiguousarray(world[fvi]),
        vertex_normals=normals,
        triangles=np.ascontiguousarray(fvi[tri] if per_point else tri),
        face_normals=per_triangle(front),
        face_centroids=per_triangle(centroids),
        material=per_triangle(fm),
        face=face,
        texcoords=uv,
        texcoord_problems=uv_problems,
    )


SMALL_MESH_CORNERS: Final = 1 << 12
"""Meshes of fewer corners than this are prepared a batch at a time (`_small_meshes`): each
numpy call costs microseconds whatever its size, and render_mesh makes some fifty, so a
200-triangle prop spends most of its time in call overhead; bigger meshes pay for their
own calls."""


def _batchable(mesh: MeshRecord) -> bool:
    """A mesh `_small_meshes` prepares: small, drawn once, authored per-point normals (not
    indexed), no texture coordinates, a polygon mesh (not a subdivision surface)."""
    data = mesh.normals
    return bool(
        mesh.visible
        and mesh.purpose != "guide"
        and not mesh.texcoords
        and mesh.subdivision_scheme in ("none", "")
        and data is not None
        and data.type_error is None
        and data.indices is None
        and data.interpolation in ("vertex", "varying")
        and np.asarray(mesh.face_vertex_indices).size < SMALL_MESH_CORNERS
        and mesh.placements.shape[0] == 1
    )


def _small_meshes(meshes: Sequence[MeshRecord]) -> dict[str, RenderMesh]:
    """`render_mesh` of many small meshes at once, by path, their materials left at 0 (the
    caller sets them): one triangulation, one Newell pass and one normalization per batch
    (`scene.geometry.batches`), every value computed per face, corner or point exactly as
    `render_mesh` computes it for the mesh alone. A mesh that any of render_mesh's checks
    would exclude is left out (render_mesh then says why)."""
    members = [m for m in map(_member, meshes) if m is not None]
    world = [MeshArrays(r[3], r[1], r[2]) for r in members]
    out: dict[str, RenderMesh] = {}
    for run in batches(world):
        out.update(_batch([members[i] for i in run], batch_meshes([world[i] for i in run])))
    return out


def _member(
    mesh: MeshRecord,
) -> tuple[MeshRecord, IntArray, IntArray, FloatArray, FloatArray, bool] | None:
    """A batchable mesh's counts, indices, world points, world unit normals and whether
    its winding flips; None where render_mesh would exclude it or computes its normals."""
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64).reshape(-1)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64).reshape(-1)
    pts = np.asarray(mesh.points, dtype=np.float64).reshape(-1, 3)
    values = np.asarray(mesh.normals.values if mesh.normals is not None else [], np.float64)
    n_points = pts.shape[0]
    if counts.size == 0 or int(counts.min()) < 1 or int(counts.sum()) != fvi.size:
        return None  # (a face without corners: render_mesh's way of skipping it)
    if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points):
        return None
    if values.shape != (n_points, 3) or not bool(np.isfinite(pts).all()):
        return None
    m = np.asarray(mesh.placements[0], dtype=np.float64).reshape(4, 4)
    if not np.all(np.isfinite(m)):
        return None
    m3 = m[:3, :3]
    det = float(np.linalg.det(m3))
    if not (math.isfinite(det) and abs(det) > SINGULAR_DET):
        return None
    world = _placed(pts, m3, m[3, :3])
    with np.errstate(all="ignore"):
        normals = values if _is_identity(m3) else values @ np.linalg.inv(m3).T
    flip = (mesh.orientation == "leftHanded") != (det < 0.0)
    return mesh, counts, fvi, world, normals, flip


def _batch(
    run: Sequence[tuple[MeshRecord, IntArray, IntArray, FloatArray, FloatArray, bool]],
    stacked: MeshBatch,
) -> dict[str, RenderMesh]:
    """`_small_meshes` of one batch: the members' world meshes `stacked`, prepared once,
    split again."""
    point_at, face_at = stacked.point_offsets, stacked.face_offsets
    counts, fvi, world = stacked.face_counts, stacked.face_indices, stacked.points
    normals = unit_rows(np.concatenate([r[4] for r in run])).unit
    tri, face = triangulate(world, counts, fvi)
    fn, _ = face_normals(world, counts, fvi)
    starts = np.zeros(counts.shape[0], dtype=np.int64)
    starts[1:] = np.cumsum(counts)[:-1]
    sums = np.add.reduceat(world[fvi], starts, axis=0)  # every face has a corner (`_member`)
    centroids = sums / counts[:, None]
    tri_at = np.searchsorted(face, face_at)  # each member's first triangle
    out: dict[str, RenderMesh] = {}
    for k, (mesh, *_, flip) in enumerate(run):
        t0, t1 = int(tri_at[k]), int(tri_at[k + 1])
        if t0 == t1:
            continue  # no non-degenerate face: render_mesh says so
        f0, p0, p1 = int(face_at[k]), int(point_at[k]), int(point_at[k + 1])
        points = fvi[tri[t0:t1]] - p0
        own = face[t0:t1] - f0
        front = fn[f0 : int(face_at[k + 1])]
        out[mesh.path] = RenderMesh(
            mesh.path,
            vertices=world[p0:p1],
            vertex_normals=normals[p0:p1],
            triangles=np.ascontiguousarray(points[:, [0, 2, 1]] if flip else points),
            face_normals=np.ascontiguousarray((-front if flip else front)[own]),
            face_centroids=np.ascontiguousarray(centroids[f0 : int(face_at[k + 1])][own]),
            material=np.zeros(t1 - t0, dtype=np.int64),
            face=own,
        )
    return out


def _is_identity(m3: FloatArray) -> bool:
    return bool(np.array_equal(m3, np.eye(3)))


def _placed(points: FloatArray, m3: FloatArray, shift: FloatArray) -> FloatArray:
    """Row points times `m3`, plus `shift`: the world-space points. The identity is skipped
    (``p @ I`` is p exactly, but a matrix product of millions of rows costs more than the
    rest of the placement on a loaded machine)."""
    if _is_identity(m3):
        out: FloatArray = points + shift
        return out
    placed: FloatArray = points @ m3 + shift
    return placed


def _texcoords(
    mesh: MeshRecord,
    names: Collection[str] | None,
    counts: IntArray,
    fvi: IntArray,
    n_points: int,
    tri: IntArray,
    face: IntArray,
    starts: IntArray,
) -> tuple[dict[str, MeshTexcoords], dict[str, str]]:
    """The mesh's texture coordinates at its triangles' corners and polygon centroids."""
    out: dict[str, MeshTexcoords] = {}
    problems: dict[str, str] = {}
    nonempty = counts > 0
    for name in sorted(mesh.texcoords if names is None else set(names) & set(mesh.texcoords)):
        data = mesh.texcoords[name]
        values = np.asarray(data.values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != 2:
            problems[name] = f"values of shape {values.shape}, not (n, 2)"
            continue
        corners = expand_to_corners(values, data.interpolation, data.indices, counts, fvi, n_points)
        if corners is None:
            problems[name] = (
                f"{values.shape[0]} {data.interpolation} values"
                f"{' (indexed)' if data.indices is not None else ''} do not match the mesh"
            )
            continue
        sums = np.zeros((counts.shape[0], 2))
        sums[nonempty] = np.add.reduceat(corners, starts[nonempty], axis=0)
        polygon = sums / np.maximum(counts, 1)[:, None]
        out[name] = MeshTexcoords(
            corners=np.ascontiguousarray(corners[tri]),
            centroids=np.ascontiguousarray(polygon[face]),
        )
    return out, problems


def _authored_normals(
    mesh: MeshRecord, counts: IntArray, fvi: IntArray, n_points: int, m3: FloatArray
) -> tuple[FloatArray | None, bool]:
    """World-space unit normals as authored, per point (True: vertex or varying) or per
    corner (False: any other interpolation, expanded), or None to compute them."""
    data = mesh.normals
    if data is None or data.type_error is not None:
        return None, False
    if mesh.subdivision_scheme not in ("none", ""):
        return None, False  # renderers compute the limit surface's normals (GEO305)
    values = np.asarray(data.values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 3:
        return None, False
    per_point = data.interpolation in ("vertex", "varying")
    if per_point:
        # the rows expand_to_corners would look up through the face-vertex indices, once
        # each (the topology was checked by render_mesh)
        if data.indices is not None:
            idx = np.asarray(data.indices, dtype=np.int64).reshape(-1)
            if idx.size and (int(idx.min()) < 0 or int(idx.max()) >= values.shape[0]):
                return None, False
            values = values[idx]
        if values.shape[0] != n_points:
            return None, False
        rows: FloatArray | None = values
    else:
        rows = expand_to_corners(values, data.interpolation, data.indices, counts, fvi, n_points)
    if rows is None:
        return None, False
    # Row vectors: a normal n maps to n · (M⁻¹)ᵀ (the inverse transpose).
    with np.errstate(all="ignore"):
        world = rows if _is_identity(m3) else rows @ np.linalg.inv(m3).T
    return unit_rows(world).unit, per_point


def _face_materials(
    mesh: MeshRecord,
    shading: MeshShading | None,
    usable: set[str],
    index_of: dict[str, int],
    add: list[ShadingMaterial],
    materials_by_path: dict[str, NormalizedMaterial],
) -> IntArray:
    def index(m: NormalizedMaterial) -> int:
        if m.path not in index_of:
            index_of[m.path] = len(add)
            add.append(shading_material(m))
        return index_of[m.path]

    n_faces = mesh.n_faces
    fm = np.full(n_faces, -1, dtype=np.int64)
    if shading is not None:
        for record, sub in zip(mesh.subsets, shading.subsets, strict=False):
            if not sub.counts or sub.material is None or sub.material not in usable:
                continue
            faces = np.asarray(record.indices, dtype=np.int64).reshape(-1)
            faces = faces[(faces >= 0) & (faces < n_faces)]
            faces = faces[fm[faces] < 0]  # a face in two subsets keeps the first
            fm[faces] = index(materials_by_path[sub.material])
    rest = fm < 0
    if rest.any():
        if shading is not None and shading.material is not None:
            fm[rest] = index(materials_by_path[shading.material])
        elif shading is not None and shading.fallback is not None:
            fm[rest] = index(shading.fallback)
        else:
            grey = (DEFAULT_DIFFUSE, DEFAULT_DIFFUSE, DEFAULT_DIFFUSE)
            fm[rest] = index(fallback_material(mesh.path, "fallback", grey, 1.0))
    return fm


def render_scene(
    analysis: Analysis | Scene,
    width: int,
    height: int,
    camera_path: str | None = None,
    *,
    faces: bool = True,
) -> RenderScene:
    """Everything a renderer draws of a stage in a `width` x `height` image.

    Parameters
    ----------
    analysis : the stage's analysis (its normalized lights and materials are read from it,
        computed there once); a bare `Scene` is analysed here.
    width, height : image size in pixels (both >= 1).
    camera_path : a UsdGeomCamera's prim path; None frames the drawn meshes' bounds with
        `render.camera.auto_camera` (looking from the stage's front, `upAxis` up).
    faces : `render_mesh`'s: False when no flat preview is drawn (the other renderers read
        neither the face normals nor the centroids).

    Raises
    ------
    ValueError
        The size is not positive, or `camera_path` names no camera of the scene.
    """
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, not {width} x {height}")
    analysis = Analysis.of(analysis)
    scene = analysis.scene
    normalized = analysis.lights
    lights: tuple[NormalizedLight, ...] = tuple(
        light for n in normalized for light in n.lights if light.form != "none"
    )
    ambient = scene_ambient(normalized)
    scene_materials = analysis.materials
    materials_by_path = {p: n.material for p, n in scene_materials.materials.items()}
    usable = {p for p, n in scene_materials.materials.items() if n.usable}
    shading_of = {s.path: s for s in scene_materials.meshes}

    materials: list[ShadingMaterial] = []
    index_of: dict[str, int] = {}
    meshes: list[RenderMesh] = []
    excluded: list[str] = []
    instanced_triangles = 0  # drawn for instances past each record's first
    ordered = sorted(scene.meshes, key=lambda m: m.path)
    small = _small_meshes([m for m in ordered if _batchable(m)])
    with progress("preparing meshes", total=len(scene.meshes)) as tick:
        for mesh in ordered:
            tick()
            if not mesh.visible:
                excluded.append(f"{mesh.path}: invisible")
                continue
            if mesh.purpose == "guide":
                excluded.append(f"{mesh.path}: guide purpose (drawn by renderers only on request)")
                continue
            placements = mesh.placements  # one world matrix per instance (one if not instanced)
            if placements.shape[0] == 0:
                excluded.append(f"{mesh.path}: no visible instance ({mesh.instance_source})")
                continue
            try:
                n_before = len(materials)
                fm = _face_materials(
                    mesh, shading_of.get(mesh.path), usable, index_of, materials, materials_by_path
                )
                ready = small.get(mesh.path)
                if ready is not None:  # prepared in a batch: only its materials are set
                    first = dataclasses.replace(ready, material=fm[ready.face])
                else:
                    placed = dataclasses.replace(mesh, world_matrix=placements[0])
                    first = render_mesh(placed, fm, faces=faces)
            except MeshExcluded as exc:
                # Materials only this mesh would have used are dropped again.
                for m in materials[n_before:]:
                    del index_of[m.name]
                del materials[n_before:]
                excluded.append(f"{mesh.path}: {exc}")
                continue
            meshes.append(first)
            failed: dict[str, int] = {}
            for k in range(1, placements.shape[0]):
                if instanced_triangles + first.n_triangles > MAX_DRAWN_INSTANCE_TRIANGLES:
                    excluded.append(
                        f"{mesh.path}: {placements.shape[0] - k} of its {placements.shape[0]} "
                        f"instances not drawn (instances past {MAX_DRAWN_INSTANCE_TRIANGLES:,} "
                        "triangles are left out)"
                    )
                    break
                try:
                    moved = _moved(first, placements[0], placements[k])
                    if moved is None:  # not a similarity: the mesh is rebuilt in place
                        rebuilt = dataclasses.replace(mesh, world_matrix=placements[k])
                        moved = render_mesh(rebuilt, fm, faces=faces)
                    meshes.append(moved)
                    instanced_triangles += first.n_triangles
                except MeshExcluded as exc:
                    failed[str(exc)] = failed.get(str(exc), 0) + 1
            for why, count in sorted(failed.items()):
                excluded.append(
                    f"{mesh.path}: {count} of its {placements.shape[0]} instances: {why}"
                )

    camera: Camera
    if camera_path is not None:
        records = [c for c in scene.cameras if c.path == camera_path]
        if not records:
            known = ", ".join(sorted(c.path for c in scene.cameras)) or "none"
            raise ValueError(f"no camera {camera_path} in the stage (cameras: {known})")
        camera = camera_from_record(records[0], width, height)
    else:
        lo, hi = _bounds(meshes)
        camera = auto_camera(lo, hi, scene.stage.meta.up_axis, width, height)
    return RenderScene(
        stage=scene.stage.path,
        meshes=tuple(meshes),
        materials=tuple(materials),
        lights=lights,
        ambient=ambient,
        camera=camera,
        width=int(width),
        height=int(height),
        excluded=tuple(excluded),
        rendering_space=analysis.rendering_space,
    )


def _moved(first: RenderMesh, m0: FloatArray, mk: FloatArray) -> RenderMesh | None:
    """`first` (drawn with world matrix m0) drawn with world matrix mk instead, or None when
    the relative transform is not a proper similarity (then rebuild the mesh)."""
    with np.errstate(all="ignore"):
        # row vectors: p @ mk = (p @ m0) @ rel, rel = m0⁻¹ mk
        rel = np.linalg.solve(np.asarray(m0, dtype=np.float64), np.asarray(mk, dtype=np.float64))
    r3 = rel[:3, :3]
    gram = r3 @ r3.T
    s2 = float(np.trace(gram)) / 3.0
    if not (np.all(np.isfinite(rel)) and s2 > 0.0 and float(np.linalg.det(r3)) > 0.0):
        return None
    if float(np.max(np.abs(gram - s2 * np.eye(3)))) > SIMILARITY_TOLERANCE * s2:
        return None
    turn = r3 / math.sqrt(s2)  # normals turn by the rotation alone

    def rows(a: FloatArray, m3: FloatArray, shift: FloatArray | None = None) -> FloatArray:
        flat = a.reshape(-1, 3) @ m3  # one (n, 3) product, not a stack of small ones
        if shift is not None:
            flat += shift
        out: FloatArray = flat.reshape(a.shape)
        return out

    return dataclasses.replace(
        first,
        vertices=rows(first.vertices, r3, rel[3, :3]),
        vertex_normals=rows(first.vertex_normals, turn),
        face_normals=rows(first.face_normals, turn),
        face_centroids=rows(first.face_centroids, r3, rel[3, :3]),
    )


def _bounds(meshes: Sequence[RenderMesh]) -> tuple[FloatArray, FloatArray]:
    drawn = [m.drawn_vertices() for m in meshes if m.n_triangles]
    if not drawn:
        return np.zeros(3), np.zeros(3)
    lo = np.min([d.min(axis=0) for d in drawn], axis=0)
    hi = np.max([d.max(axis=0) for d in drawn], axis=0)
    return lo, hi
