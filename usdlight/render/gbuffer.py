"""An exact G-buffer: which triangle every pixel sees (VTK), and where, in float64 (numpy).

docs/rendering.md §4's recipe. VTK rasterizes triangle ids off-screen (`vtkValuePass`: float32
values, NaN background; no MSAA, no lights), so visibility and coverage are exactly VTK's
— the same rasterizer the previews use. Then the ray through each covered pixel's centre is
intersected with *its* triangle in float64 (Möller–Trumbore): exact position, barycentrics,
the interpolated and renormalized normal, the material and the mesh. Normals are flipped on
back-facing triangles (seen from behind), as VTK's shaders do whatever `TwoSidedLighting`
says.

VTK is imported inside the functions only (ruff TID253), after `usdlight.render.backend`
chose the EGL window.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from usdlight.render.backend import use_egl_window
from usdlight.render.camera import configure_vtk_camera, pixel_rays
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.shading.scene import Camera, RenderScene
from usdlight.tolerances import GRAZING_REL
from usdlight.vectors import unit_columns

__all__ = ["ID_BITS", "GBuffer", "gbuffer", "scene_triangles", "triangle_ids"]

ID_BITS: Final = 24
"""Triangle ids are rendered as float32 values, exact for integers below 2^24; a scene with
more triangles is rendered once per 24 bits of its ids (rasterization is deterministic, so
every pass sees the same triangle at each pixel)."""


@dataclass(frozen=True, slots=True)
class GBuffer:
    """Per-pixel surface data, (H, W, ...) arrays with row 0 at the top of the image.

    Uncovered pixels hold 0 (and -1 in the index arrays)."""

    width: int
    height: int
    covered: BoolArray
    """(H, W) the pixel sees a triangle."""
    triangle: IntArray
    """(H, W) index into the scene's triangles in mesh order (see `scene_triangles`), -1."""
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


def scene_triangles(rs: RenderScene) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """Every triangle of the scene, meshes one after another.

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
    """Which triangle VTK draws at every pixel.

    Parameters
    ----------
    positions : (T, 3, 3) float, world-space corners.

    Returns
    -------
    ids : (H, W) int64
        Triangle index, -1 for background; row 0 at the top.
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3, 3)
    n_tri = pos.shape[0]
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
    poly = vtkPolyData()
    points = vtkPoints()
    points.SetData(ns.numpy_to_vtk(np.ascontiguousarray(pos.reshape(-1, 3)), deep=True))
    poly.SetPoints(points)
    cells = vtkCellArray()
    offsets = np.arange(0, 3 * n_tri + 1, 3, dtype=np.int64)
    connectivity = np.arange(3 * n_tri, dtype=np.int64)
    cells.SetData(
        ns.numpy_to_vtkIdTypeArray(offsets, deep=True),
        ns.numpy_to_vtkIdTypeArray(connectivity, deep=True),
    )
    poly.SetPolys(cells)
    ids = np.arange(n_tri, dtype=np.int64)
    n_pass = max(1, -(-int(n_tri - 1).bit_length() // ID_BITS))
    names = []
    for k in range(n_pass):
        part = ((ids >> (ID_BITS * k)) & ((1 << ID_BITS) - 1)).astype(np.float32)
        arr: Any = ns.numpy_to_vtk(part, deep=True)
        name = f"usdlight_id{k}"
        arr.SetName(name)
        poly.GetCellData().AddArray(arr)
        names.append(name)

    mapper = vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().LightingOff()
    renderer = vtkRenderer()
    renderer.AutomaticLightCreationOff()
    renderer.AddActor(actor)
    vcam = vtkCamera()
    configure_vtk_camera(camera, vcam)
    renderer.SetActiveCamera(vcam)
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetMultiSamples(0)
    window.AddRenderer(renderer)
    window.SetSize(int(width), int(height))
    out = np.zeros((height, width), dtype=np.int64)
    background = np.zeros((height, width), dtype=np.bool_)
    try:
        # A plain frame first: the value pass needs an initialized context (without it,
        # VTK 9.7 on EGL crashes in the first value-pass render).
        window.Render()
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
            values = ns.vtk_to_numpy(value_pass.GetFloatImageDataArray(renderer))
            img = np.asarray(values, dtype=np.float64).reshape(height, width)[::-1]
            nan = np.isnan(img)
            background |= nan
            out |= np.where(nan, 0, np.rint(img)).astype(np.int64) << (ID_BITS * k)
        renderer.SetPass(None)  # type: ignore[arg-type]
    finally:
        window.Finalize()
    out[background | (out >= n_tri)] = -1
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


CHUNK: Final = 1 << 18
"""Pixels intersected at once (planar (3, 2^18) float64 temporaries are 6 MiB)."""


def gbuffer(rs: RenderScene, camera: Camera | None = None) -> GBuffer:
    """The exact G-buffer of `rs` seen by `camera` (default `rs.camera`), rs.width x rs.height."""
    cam = rs.camera if camera is None else camera
    w, h = int(rs.width), int(rs.height)
    pos, nrm, mat, mesh_of = scene_triangles(rs)
    ids = triangle_ids(pos, cam, w, h)
    origins, directions = pixel_rays(cam, w, h)
    # Planar copies: corner c, axis j, triangle t -> [c, j, t].
    pos_t = np.ascontiguousarray(pos.transpose(1, 2, 0))
    nrm_t = np.ascontiguousarray(nrm.transpose(1, 2, 0))
    flat_ids = ids.reshape(-1)
    o_all = origins.reshape(-1, 3)
    d_all = directions.reshape(-1, 3)
    n_pix = h * w
    covered = np.zeros(n_pix, dtype=np.bool_)
    position = np.zeros((n_pix, 3))
    normal = np.zeros((n_pix, 3))
    barycentric = np.zeros((n_pix, 3))
    back_facing = np.zeros(n_pix, dtype=np.bool_)
    distance = np.zeros(n_pix)
    dropped = 0
    # Blocks of whole rows: contiguous reads and writes; background pixels are computed
    # with triangle 0 and masked out (cheaper than gathering and scattering index lists).
    rows = max(1, CHUNK // max(w, 1))
    for r0 in range(0, h if pos.shape[0] else 0, rows):
        sl = slice(r0 * w, min(h, r0 + rows) * w)
        ids_block = flat_ids[sl]
        seen = ids_block >= 0
        if not seen.any():
            continue
        tri = np.where(seen, ids_block, 0)
        o = np.ascontiguousarray(o_all[sl].T)
        d = np.ascontiguousarray(d_all[sl].T)
        p0, p1, p2 = pos_t[0][:, tri], pos_t[1][:, tri], pos_t[2][:, tri]
        with np.errstate(all="ignore"):
            # Möller–Trumbore in float64.
            e1 = p1 - p0
            e2 = p2 - p0
            pvec = _cross(d, e2)
            det = _dot(e1, pvec)
            scale = np.sqrt(_dot(e1, e1) * _dot(e2, e2))
            ok = seen & np.isfinite(det) & (np.abs(det) > GRAZING_REL * scale)
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            tvec = o - p0
            u = _dot(tvec, pvec) * inv
            qvec = _cross(tvec, e1)
            v = _dot(d, qvec) * inv
            t = _dot(e2, qvec) * inv
            b0 = np.where(ok, 1.0 - u - v, 0.0)
            hit = np.where(ok, p0 + u * e1 + v * e2, 0.0)
            n = b0 * nrm_t[0][:, tri] + u * nrm_t[1][:, tri] + v * nrm_t[2][:, tri]
            unit_n, _, has_n = unit_columns(n)
            has_n &= ok
            back = ok & (_dot(_cross(e1, e2), d) > 0.0)
            # Unit, and flipped towards the viewer on back faces (as VTK's shaders do).
            n = np.where(has_n, unit_n * np.where(back, -1.0, 1.0), 0.0)
        dropped += int(np.count_nonzero(seen & ~ok))
        covered[sl] = ok
        position[sl] = hit.T
        normal[sl] = n.T
        barycentric[sl] = np.stack([b0, u, v], axis=1)
        back_facing[sl] = back
        distance[sl] = t
    triangle = np.where(covered, flat_ids, -1)
    tri_img = triangle.reshape(h, w)
    safe = np.where(tri_img >= 0, tri_img, 0)
    mesh_img = np.where(tri_img >= 0, mesh_of[safe] if mesh_of.size else -1, -1)
    mat_img = np.where(tri_img >= 0, mat[safe] if mat.size else -1, -1)
    return GBuffer(
        width=w,
        height=h,
        covered=covered.reshape(h, w),
        triangle=tri_img,
        mesh=mesh_img.astype(np.int64),
        material=mat_img.astype(np.int64),
        position=position.reshape(h, w, 3),
        normal=normal.reshape(h, w, 3),
        barycentric=barycentric.reshape(h, w, 3),
        back_facing=back_facing.reshape(h, w),
        distance=distance.reshape(h, w),
        ray_origin=origins,
        ray_direction=directions,
        dropped=dropped,
    )
