"""An exact G-buffer: which triangle every pixel sees (VTK), and where, in float64 (numpy).

docs/rendering.md §4's recipe. VTK rasterizes triangle ids off-screen (`vtkValuePass`: float32
values, NaN background; no MSAA, no lights), so visibility and coverage are exactly VTK's
— the same rasterizer the previews use. Then the ray through each covered pixel's centre is
intersected with *its* triangle in float64 (Möller–Trumbore): exact position, barycentrics,
the interpolated and renormalized normal, the material and the mesh. Normals are flipped on
back-facing triangles (seen from behind), as VTK's shaders do whatever `TwoSidedLighting`
says.

What it costs grows with the pixels, not the triangles: VTK draws the meshes' indexed
triangles as they are (`mesh_triangle_ids`: their vertex arrays shared, never unrolled into
corner soups), and only the triangles some pixel sees are then read, in float64, band by
band (`gbuffer_bands`: `BAND_PIXELS` pixels of whole rows at a time), so neither a
per-triangle float64 array nor a full-image one is ever built beyond the (H, W) triangle ids
(`gbuffer` joins the bands for callers that want the whole image). Every value is computed
per pixel, so a band holds exactly the numbers of the same rows of the whole image.

VTK is imported inside the functions only (ruff TID253), after `usdlight.render.backend`
chose the EGL window.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from usdlight.render.backend import use_egl_window
from usdlight.render.camera import configure_vtk_camera, pixel_rays
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.shading.scene import Camera, RenderMesh, RenderScene
from usdlight.tolerances import GRAZING_REL
from usdlight.vectors import unit_columns

__all__ = [
    "BAND_PIXELS",
    "ID_BITS",
    "GBuffer",
    "gbuffer",
    "gbuffer_bands",
    "mesh_triangle_ids",
    "scene_triangles",
    "triangle_ids",
    "triangle_starts",
]

ID_BITS: Final = 24
"""Triangle ids are rendered as float32 values, exact for integers below 2^24; a scene with
more triangles is rendered once per 24 bits of its ids (rasterization is deterministic, so
every pass sees the same triangle at each pixel)."""

# Tuning:
BAND_PIXELS: Final = 1 << 16
"""Pixels of one band (whole rows) intersected and shaded at once. A band's float64
temporaries (the seen triangles' corners and normals, edges, cross products, the hit: ~0.5
KB a pixel) are then ~32 MiB whatever the image size, so a 4096x4096 reference holds little
beyond its output; bands much smaller would pay numpy's per-call overhead (and, on a stage
of thousands of meshes, the per-mesh gather) more often for no saving that matters."""


@dataclass(frozen=True, slots=True)
class GBuffer:
    """Per-pixel surface data, (H, W, ...) arrays with row 0 at the top of the image (or of
    the band: image row `row0`).

    Uncovered pixels hold 0 (and -1 in the index arrays)."""

    width: int
    height: int
    covered: BoolArray
    """(H, W) the pixel sees a triangle."""
    triangle: IntArray
    """(H, W) index into the scene's triangles in mesh order (see `triangle_starts`), -1."""
    mesh: IntArray
    """(H, W) index into RenderScene.meshes, -1."""
    material: IntArray
    """(H, W) index into RenderScene.materials, -1."""
    position: FloatArray
    """(H, W, 3) the ray's hit on the triangle's plane, world space."""
    normal: FloatArray
    """(H, W, 3) interpolated corner normals, renormalized, flipped on back faces; zero where
    the interpolation has no direction (zero or cancelling corner normals)."""
    barycentric: FloatArray
    """(H, W, 3) weights of the triangle's corners 0, 1, 2 (sum 1; a hair outside [0, 1]
    where VTK's fixed-point rasterizer covers a pixel whose centre is on an edge)."""
    back_facing: BoolArray
    """(H, W) the triangle is seen from behind (its winding is clockwise on screen)."""
    distance: FloatArray
    """(H, W) ray parameter of the hit (distance along the unit ray)."""
    ray_origin: FloatArray
    """(H, W, 3) the ray origins (camera position, or the pixel's point for orthographic)."""
    ray_direction: FloatArray
    """(H, W, 3) unit ray directions."""
    dropped: int = 0
    """Pixels VTK covered whose ray is parallel to the triangle (left uncovered)."""
    row0: int = 0
    """The image row of this buffer's row 0 (a band of `gbuffer_bands`; 0 for `gbuffer`)."""
    local_triangle: IntArray | None = None
    """(H, W) each covered pixel's triangle within its mesh, -1 elsewhere."""


def triangle_starts(meshes: Sequence[RenderMesh]) -> IntArray:
    """(M + 1,) the scene-wide id of each mesh's first triangle (and the total): the ids
    `GBuffer.triangle` holds number the meshes' triangles one mesh after another."""
    starts = np.zeros(len(meshes) + 1, dtype=np.int64)
    starts[1:] = np.cumsum([m.n_triangles for m in meshes])
    return starts


def scene_triangles(rs: RenderScene) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """Every triangle of the scene, meshes one after another, unrolled (a copy of every
    corner: for small scenes and tests; the G-buffer itself never builds these).

    Returns
    -------
    positions : (T, 3, 3) float64
    normals : (T, 3, 3) float64
    material : (T,) int64
    mesh : (T,) int64, the index of each triangle's mesh in `rs.meshes`
    """
    meshes = [m for m in rs.meshes if m.n_triangles]
    if not meshes:
        return (
            np.zeros((0, 3, 3)),
            np.zeros((0, 3, 3)),
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
        )
    index = {id(m): k for k, m in enumerate(rs.meshes)}
    pos = np.concatenate([np.asarray(m.positions, dtype=np.float64) for m in meshes])
    nrm = np.concatenate([np.asarray(m.normals, dtype=np.float64) for m in meshes])
    mat = np.concatenate([np.asarray(m.material, dtype=np.int64) for m in meshes])
    mesh = np.concatenate([np.full(m.n_triangles, index[id(m)], dtype=np.int64) for m in meshes])
    return pos, nrm, mat, mesh


def triangle_ids(positions: FloatArray, camera: Camera, width: int, height: int) -> IntArray:
    """Which triangle VTK draws at every pixel, for unrolled triangles.

    Parameters
    ----------
    positions : (T, 3, 3) float, world-space corners.

    Returns
    -------
    ids : (H, W) int
        Triangle index, -1 for background; row 0 at the top.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3, 3)
    n_tri = pos.shape[0]
    connectivity = np.arange(3 * n_tri, dtype=np.int64)
    return _rasterize(pos.reshape(-1, 3), connectivity, camera, width, height)


def mesh_triangle_ids(
    meshes: Sequence[RenderMesh], camera: Camera, width: int, height: int
) -> IntArray:
    """Which triangle VTK draws at every pixel: `triangle_ids` of the meshes' triangles, one
    mesh after another (ids as `triangle_starts` numbers them), drawn indexed.

    The same pixels as the unrolled triangles: VTK rasterizes each triangle from its three
    points whatever shares them, and its float32 vertex buffer shifts and scales the points
    by their range (`vtkOpenGLVertexBufferObject`'s automatic shift-scale), so only the
    points some triangle uses are given to it (a mesh's unused points would widen the range).
    """
    points: list[FloatArray] = []
    corners: list[IntArray] = []
    base = 0
    for mesh in meshes:
        if not mesh.n_triangles:
            continue
        vertices = np.asarray(mesh.vertices)
        tri = np.asarray(mesh.triangles).reshape(-1)
        used = np.zeros(vertices.shape[0], dtype=np.bool_)
        used[tri] = True
        if not used.all():
            renumber = np.cumsum(used) - 1
            vertices, tri = vertices[used], renumber[tri]
        points.append(vertices)
        corners.append(tri + base if base else tri)
        base += vertices.shape[0]
    if not points:
        return _rasterize(np.zeros((0, 3)), np.zeros(0, np.int64), camera, width, height)
    if len(points) == 1:
        return _rasterize(points[0], corners[0], camera, width, height)
    return _rasterize(np.concatenate(points), np.concatenate(corners), camera, width, height)


def _rasterize(
    points: FloatArray, connectivity: IntArray, camera: Camera, width: int, height: int
) -> IntArray:
    """(H, W) the index of the triangle (`connectivity`: 3 point indices each) VTK draws at
    each pixel, -1 for background; row 0 at the top. int32 below 2^31 triangles."""
    n_tri = connectivity.shape[0] // 3
    if n_tri == 0 or width <= 0 or height <= 0:
        return np.full((max(height, 0), max(width, 0)), -1, dtype=np.int64)
    use_egl_window()
    import vtkmodules.util.numpy_support as numpy_support
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkRenderingCore import (
        vtkActor,
        vtkCamera,
        vtkPolyDataMapper,
        vtkRenderer,
        vtkRenderWindow,
    )
    from vtkmodules.vtkRenderingOpenGL2 import (
        vtkCameraPass,
        vtkRenderPassCollection,
        vtkSequencePass,
        vtkValuePass,
    )

    ns: Any = numpy_support  # untyped module
    cell_field_data = 4  # VTK_SCALAR_MODE_USE_CELL_FIELD_DATA
    # Shared with VTK, not copied (deep=False): the arrays live until the window is gone.
    xyz = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    conn = np.ascontiguousarray(connectivity, dtype=np.int64).reshape(-1)
    offsets = np.arange(0, 3 * n_tri + 1, 3, dtype=np.int64)
    poly = vtkPolyData()
    vtk_points = vtkPoints()
    vtk_points.SetData(ns.numpy_to_vtk(xyz, deep=False))
    poly.SetPoints(vtk_points)
    cells = vtkCellArray()
    cells.SetData(
        ns.numpy_to_vtkIdTypeArray(offsets, deep=False),
        ns.numpy_to_vtkIdTypeArray(conn, deep=False),
    )
    poly.SetPolys(cells)
    n_pass = max(1, -(-int(n_tri - 1).bit_length() // ID_BITS))
    names, parts = [], []
    for k in range(n_pass):
        ids = np.arange(n_tri, dtype=np.int64) >> (ID_BITS * k)
        part = (ids & ((1 << ID_BITS) - 1)).astype(np.float32)
        arr: Any = ns.numpy_to_vtk(part, deep=False)
        name = f"usdlight_id{k}"
        arr.SetName(name)
        poly.GetCellData().AddArray(arr)
        names.append(name)
        parts.append(part)

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().LightingOff()
    renderer = vtkRenderer()
    renderer.AutomaticLightCreationOff()
    vcam = vtkCamera()
    configure_vtk_camera(camera, vcam)
    renderer.SetActiveCamera(vcam)
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)
    window.AddRenderer(renderer)
    window.SetSize(1, 1)  # the plain first frame's (below)
    dtype = np.int32 if n_tri < 2**31 else np.int64
    out = np.zeros((height, width), dtype=dtype)
    try:
        # A plain frame first: the value pass needs an initialized context and mapper
        # (without it, VTK 9.7 on EGL crashes in the first value-pass render, even after an
        # empty frame, one with the actor hidden or one of another polydata). It is drawn in
        # a 1x1 window: the mapper is set up as well, and llvmpipe rasterizes nothing.
        renderer.AddActor(actor)
        window.Render()
        window.SetSize(int(width), int(height))
        value_pass = vtkValuePass()
        value_pass.SetInputComponentToProcess(0)
        passes = vtkRenderPassCollection()
        passes.AddItem(value_pass)
        sequence = vtkSequencePass()
        sequence.SetPasses(passes)
        camera_pass = vtkCameraPass()
        camera_pass.SetDelegatePass(sequence)
        renderer.SetPass(camera_pass)
        for k, name in enumerate(names):
            value_pass.SetInputArrayToProcess(cell_field_data, name)
            window.Render()
            # Read back as float32 and converted in place, so a 4096x4096 image holds few
            # full-size temporaries (64 MiB each): the values are integers below 2^24, exact
            # in float32; the background (NaN) becomes -1 and stays -1 in every pass.
            img = ns.vtk_to_numpy(value_pass.GetFloatImageDataArray(renderer))
            img = img.reshape(height, width)[::-1]
            img[np.isnan(img)] = -1.0
            if k == 0:
                out[...] = img
            else:
                part = img.astype(dtype)
                part <<= ID_BITS * k
                out[out >= 0] |= part[out >= 0]
                del part
            del img
        renderer.SetPass(None)  # type: ignore[arg-type]
    finally:
        window.Finalize()
    out[(out < 0) | (out >= n_tri)] = -1
    return out


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of planar (3, k) arrays."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Dot product of planar (3, k) arrays."""
    out: FloatArray = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return out


def _by_mesh(mesh_of: IntArray, n_meshes: int) -> Iterator[tuple[int, IntArray | slice]]:
    """(mesh, which entries of `mesh_of` are that mesh's) for every mesh present."""
    if n_meshes == 1:
        yield 0, slice(None)
        return
    order = np.argsort(mesh_of, kind="stable")
    bounds = np.searchsorted(mesh_of[order], np.arange(n_meshes + 1))
    for m in np.flatnonzero(bounds[1:] > bounds[:-1]):
        yield int(m), order[bounds[m] : bounds[m + 1]]


def _seen_corners(
    meshes: Sequence[RenderMesh], mesh_of: IntArray, local: IntArray
) -> tuple[FloatArray, FloatArray, IntArray]:
    """The seen triangles' corners and corner normals, planar (corner, axis, pixel) float64,
    and their materials: read from the meshes' indexed arrays for these pixels only."""
    n = local.shape[0]
    pos = np.zeros((3, 3, n))
    nrm = np.zeros((3, 3, n))
    material = np.zeros(n, dtype=np.int64)
    for m, sel in _by_mesh(mesh_of, len(meshes)):
        mesh = meshes[m]
        tri = np.asarray(mesh.triangles)[local[sel]]
        vertices, normals = np.asarray(mesh.vertices), np.asarray(mesh.vertex_normals)
        for c in range(3):
            pos[c][:, sel] = vertices[tri[:, c]].T
            nrm[c][:, sel] = normals[tri[:, c]].T
        material[sel] = np.asarray(mesh.material)[local[sel]]
    return pos, nrm, material


def _band(
    meshes: Sequence[RenderMesh],
    starts: IntArray,
    ids: IntArray,
    camera: Camera,
    width: int,
    height: int,
    row0: int,
) -> GBuffer:
    """The G-buffer of image rows `row0 .. row0 + len(ids)` (`ids`: their triangle ids)."""
    rows = ids.shape[0]
    origins, directions = pixel_rays(camera, width, height, (row0, row0 + rows))
    n_pix = rows * width
    flat_ids = ids.reshape(-1)
    seen_at = np.flatnonzero(flat_ids >= 0)
    covered = np.zeros(n_pix, dtype=np.bool_)
    triangle = np.full(n_pix, -1, dtype=np.int64)
    local_img = np.full(n_pix, -1, dtype=np.int64)
    mesh_img = np.full(n_pix, -1, dtype=np.int64)
    mat_img = np.full(n_pix, -1, dtype=np.int64)
    position = np.zeros((n_pix, 3))
    normal = np.zeros((n_pix, 3))
    barycentric = np.zeros((n_pix, 3))
    back_facing = np.zeros(n_pix, dtype=np.bool_)
    distance = np.zeros(n_pix)
    dropped = 0
    if seen_at.size:
        tri_id = flat_ids[seen_at].astype(np.int64)
        mesh_of = np.searchsorted(starts, tri_id, side="right") - 1
        local = tri_id - starts[mesh_of]
        (p0, p1, p2), (n0, n1, n2), material = _seen_corners(meshes, mesh_of, local)
        o = np.ascontiguousarray(origins.reshape(-1, 3)[seen_at].T)
        d = np.ascontiguousarray(directions.reshape(-1, 3)[seen_at].T)
        with np.errstate(all="ignore"):
            # Möller–Trumbore in float64.
            e1 = p1 - p0
            e2 = p2 - p0
            pvec = _cross(d, e2)
            det = _dot(e1, pvec)
            scale = np.sqrt(_dot(e1, e1) * _dot(e2, e2))
            ok = np.isfinite(det) & (np.abs(det) > GRAZING_REL * scale)
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            tvec = o - p0
            u = _dot(tvec, pvec) * inv
            del pvec
            qvec = _cross(tvec, e1)
            del tvec
            v = _dot(d, qvec) * inv
            t = _dot(e2, qvec) * inv
            del qvec
            b0 = np.where(ok, 1.0 - u - v, 0.0)
            hit = np.where(ok, p0 + u * e1 + v * e2, 0.0)
            # Column-major (3, n), as the corners once were gathered: `unit_columns` sums a
            # contiguous column's squares in another order than strided ones (numpy's
            # einsum), which moves the last bit of some normals.
            n = np.asfortranarray(b0 * n0 + u * n1 + v * n2)
            unit_n, _, has_n = unit_columns(n)
            has_n &= ok
            back = ok & (_dot(_cross(e1, e2), d) > 0.0)
            # Unit, and flipped towards the viewer on back faces (as VTK's shaders do).
            n = np.where(has_n, unit_n * np.where(back, -1.0, 1.0), 0.0)
        dropped = int(np.count_nonzero(~ok))
        hit_at = seen_at[ok]
        covered[seen_at] = ok
        triangle[hit_at] = tri_id[ok]
        local_img[hit_at] = local[ok]
        mesh_img[hit_at] = mesh_of[ok]
        mat_img[hit_at] = material[ok]
        position[seen_at] = hit.T
        normal[seen_at] = n.T
        barycentric[seen_at] = np.stack([b0, u, v], axis=1)
        back_facing[seen_at] = back
        distance[seen_at] = t
    return GBuffer(
        width=width,
        height=rows,
        covered=covered.reshape(rows, width),
        triangle=triangle.reshape(rows, width),
        mesh=mesh_img.reshape(rows, width),
        material=mat_img.reshape(rows, width),
        position=position.reshape(rows, width, 3),
        normal=normal.reshape(rows, width, 3),
        barycentric=barycentric.reshape(rows, width, 3),
        back_facing=back_facing.reshape(rows, width),
        distance=distance.reshape(rows, width),
        ray_origin=origins,
        ray_direction=directions,
        dropped=dropped,
        row0=row0,
        local_triangle=local_img.reshape(rows, width),
    )


def gbuffer_bands(
    rs: RenderScene, camera: Camera | None = None, band_pixels: int = BAND_PIXELS
) -> Iterator[GBuffer]:
    """The exact G-buffer of `rs` seen by `camera` (default `rs.camera`), rs.width x
    rs.height, as bands of whole rows from the top (`GBuffer.row0`), each of about
    `band_pixels` pixels (at least one row). VTK draws the triangle ids once, before the
    first band; a band's arrays are its own (nothing is kept from one band to the next)."""
    cam = rs.camera if camera is None else camera
    w, h = int(rs.width), int(rs.height)
    ids = mesh_triangle_ids(rs.meshes, cam, w, h)
    starts = triangle_starts(rs.meshes)
    rows = max(1, band_pixels // max(w, 1))
    for r0 in range(0, max(h, 1), rows):  # one empty band for an image of no rows
        yield _band(rs.meshes, starts, ids[r0 : r0 + rows], cam, w, h, r0)


def gbuffer(rs: RenderScene, camera: Camera | None = None) -> GBuffer:
    """The exact G-buffer of `rs` seen by `camera` (default `rs.camera`), rs.width x
    rs.height: `gbuffer_bands` joined into whole-image arrays."""
    bands = list(gbuffer_bands(rs, camera))

    def join(name: str) -> Any:
        return np.concatenate([getattr(b, name) for b in bands])

    return GBuffer(
        width=int(rs.width),
        height=int(rs.height),
        covered=join("covered"),
        triangle=join("triangle"),
        mesh=join("mesh"),
        material=join("material"),
        position=join("position"),
        normal=join("normal"),
        barycentric=join("barycentric"),
        back_facing=join("back_facing"),
        distance=join("distance"),
        ray_origin=join("ray_origin"),
        ray_direction=join("ray_direction"),
        dropped=sum(b.dropped for b in bands),
        local_triangle=join("local_triangle"),
    )
