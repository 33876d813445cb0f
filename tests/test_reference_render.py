"""The reference renderer and what it is built from: triangulation, RenderScene building,
cameras, the exact G-buffer, image files.

Expected values come from closed forms computed here, independently of the code under test:
rays through pixel centres are built by hand from the camera parameters, surfaces are
intersected analytically (ray/plane, ray/box, ray/sphere), and shading is written out from
the lecture's formulas. Tests that need off-screen VTK are marked `render`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from usdlight.render.camera import (
    auto_camera,
    camera_from_record,
    configure_vtk_camera,
    pixel_rays,
    project,
)
from usdlight.render.images import read_image, to_display, write_exr, write_png
from usdlight.render.prepare import render_scene
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.scene.model import CameraRecord, Scene
from usdlight.scene.triangulate import triangulate
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

REPO = Path(__file__).resolve().parent.parent
SHOWCASE = REPO / "sample_stages" / "clean" / "showcase.usda"

# --------------------------------------------------------------------------- helpers


def unit(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def look_at_rays(
    eye: Sequence[float],
    target: Sequence[float],
    up: Sequence[float],
    vfov_deg: float,
    width: int,
    height: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre rays of a pinhole camera, by hand: pixel (j, i) at NDC
    ((i + 0.5)/W·2 − 1, 1 − (j + 0.5)/H·2), tangent-plane offsets scaled by tan(fov/2)."""
    f = unit(np.subtract(target, eye))
    r = unit(np.cross(f, up))
    u = np.cross(r, f)
    t = math.tan(math.radians(vfov_deg) / 2.0)
    x = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * t * width / height
    y = (1.0 - (np.arange(height) + 0.5) / height * 2.0) * t
    d = f + x[None, :, None] * r + y[:, None, None] * u
    return np.broadcast_to(np.asarray(eye, float), d.shape), unit(d)


def render_mesh(
    path: str, positions: np.ndarray, normals: np.ndarray | None = None, material: int = 0
) -> RenderMesh:
    """A RenderMesh of unrolled triangles (one polygon per triangle)."""
    p = np.asarray(positions, dtype=float)
    ng = unit(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    n = np.repeat(ng[:, None, :], 3, axis=1) if normals is None else np.asarray(normals, float)
    m = p.shape[0]
    return RenderMesh(path, p, n, ng, p.mean(axis=1), np.full(m, material), np.arange(m))


def material(
    kd: Sequence[float] = (1, 1, 1),
    ks: Sequence[float] = (0, 0, 0),
    p: float = 0.0,
    name: str = "/M",
) -> ShadingMaterial:
    kd3 = (float(kd[0]), float(kd[1]), float(kd[2]))
    ks3 = (float(ks[0]), float(ks[1]), float(ks[2]))
    return ShadingMaterial(name, ka=kd3, kd=kd3, ks=ks3, p=p, p_blinn=4.0 * p)


def directional(toward: Sequence[float], color: Sequence[float], path: str = "/Sun") -> Any:
    d = -unit(toward)
    return NormalizedLight(
        path=path,
        part=0,
        source_type="DistantLight",
        form="directional",
        color=tuple(float(c) for c in color),  # type: ignore[arg-type]
        direction=(float(d[0]), float(d[1]), float(d[2])),
    )


def point_light(position: Sequence[float], color: Sequence[float], floor: float) -> Any:
    return NormalizedLight(
        path="/Bulb",
        part=0,
        source_type="SphereLight",
        form="point",
        color=tuple(float(c) for c in color),  # type: ignore[arg-type]
        position=tuple(float(c) for c in position),  # type: ignore[arg-type]
        falloff=Falloff(0.0, floor),
    )


def scene(
    meshes: Sequence[RenderMesh],
    materials: Sequence[ShadingMaterial],
    lights: Sequence[Any],
    camera: Camera,
    width: int,
    height: int,
    ambient: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> RenderScene:
    return RenderScene(
        "test", tuple(meshes), tuple(materials), tuple(lights), ambient, camera, width, height
    )


def pinhole(
    eye: Sequence[float],
    target: Sequence[float],
    up: Sequence[float],
    vfov: float,
    near: float,
    far: float,
) -> Camera:
    up_o = np.asarray(up, float)
    f = unit(np.subtract(target, eye))
    up_o = unit(up_o - (up_o @ f) * f)
    return Camera(
        position=tuple(map(float, eye)),
        focal_point=tuple(map(float, target)),  # type: ignore[arg-type]
        view_up=tuple(map(float, up_o)),
        view_angle_deg=vfov,
        near=near,
        far=far,
    )  # type: ignore[arg-type]


def uv_sphere(n_lat: int, n_lon: int) -> np.ndarray:
    """(T, 3, 3) triangles of the unit UV sphere, counter-clockwise seen from outside."""
    th = np.linspace(0.0, np.pi, n_lat + 1)
    ph = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)
    t, p = np.meshgrid(th, ph, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], axis=-1)
    a, b, c, d = v[:-1, :-1], v[1:, :-1], v[1:, 1:], v[:-1, 1:]
    upper = np.stack([a, b, d], axis=2)[1:].reshape(-1, 3, 3)  # no triangle at the pole row
    lower = np.stack([b, c, d], axis=2)[:-1].reshape(-1, 3, 3)
    return np.concatenate([upper, lower])


CUBE_FACES = [  # (axis, sign) in the order the triangles are made: 2 triangles per face
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (2, 1),
    (2, -1),
]


def cube_triangles(half: float = 0.5) -> np.ndarray:
    """(12, 3, 3) outward-wound triangles of the box [-half, half]³, faces in CUBE_FACES order."""
    tris = []
    for axis, sign in CUBE_FACES:
        n = np.zeros(3)
        n[axis] = sign
        u = np.zeros(3)
        u[(axis + 1) % 3] = 1.0
        v = np.cross(n, u)
        c = [half * (n + su * u + sv * v) for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        tris += [[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
    return np.array(tris)


@functools.cache
def _offscreen_error() -> str | None:
    from usdlight.render.gbuffer import triangle_ids

    try:
        tri = np.array([[[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
        cam = pinhole((0, 0, 3), (0, 0, 0), (0, 1, 0), 60.0, 0.1, 10.0)
        triangle_ids(tri, cam, 4, 4)
    except Exception as exc:  # no EGL / no OpenGL: the render tests are skipped
        return f"{type(exc).__name__}: {exc}"
    return None


@pytest.fixture
def offscreen() -> None:
    error = _offscreen_error()
    if error is not None:
        pytest.skip(f"off-screen VTK rendering unavailable ({error})")


# --------------------------------------------------------------------------- triangulate


def shoelace(p2: np.ndarray) -> float:
    x, y = p2[:, 0], p2[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_triangulate_fans_clips_and_skips() -> None:
    square = [(0, 0), (1, 0), (1, 1), (0, 1)]
    dart = [(0, 0), (2, 1), (0, 2), (0.5, 1)]  # reflex corner at (0.5, 1): area 1.5
    ell = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]  # L-shape: area 3
    sliver = [(0, 0), (1, 0), (2, 0)]  # collinear: zero area
    polys = [square, dart, ell, sliver, [(0, 0), (1, 1)]]
    pts, counts, fvi = [], [], []
    for poly in polys:
        counts.append(len(poly))
        for x, y in poly:
            fvi.append(len(pts))
            pts.append((x, y, 0.0))
    # Point indices differ from corner indices: reverse the point array.
    pts_arr = np.array(pts[::-1], dtype=float)
    fvi_arr = len(pts) - 1 - np.array(fvi)
    tri, face = triangulate(pts_arr, counts, fvi_arr)
    assert face.tolist() == [0, 0, 1, 1, 2, 2, 2, 2]
    corners = pts_arr[fvi_arr[tri]]
    z = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])[:, 2] / 2.0
    assert np.all(z > 0)  # every triangle keeps the polygon's (counter-clockwise) winding
    np.testing.assert_allclose(np.bincount(face, z), [1.0, 1.5, 3.0], rtol=1e-14)
    assert (tri[face == 0] == [[0, 1, 2], [0, 2, 3]]).all()  # a convex quad is a fan
    # The dart (corners 4-7) is split along the diagonal through its reflex corner 7.
    assert all(7 in t and 5 in t for t in tri[face == 1].tolist())


def test_triangulate_concave_polygon_in_a_tilted_plane() -> None:
    """A 10-corner star (concave everywhere) in the plane rotated 40° about x and 25°
    about z: the triangles tile it (areas add up, each one inside, same orientation)."""
    k = np.arange(10)
    radius = np.where(k % 2 == 0, 2.0, 0.7)
    ang = k * np.pi / 5
    p2 = np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    rx, rz = math.radians(40), math.radians(25)
    mx = np.array([[1, 0, 0], [0, math.cos(rx), math.sin(rx)], [0, -math.sin(rx), math.cos(rx)]])
    mz = np.array([[math.cos(rz), math.sin(rz), 0], [-math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
    pts3 = np.c_[p2, np.zeros(10)] @ mx @ mz + [5.0, -3.0, 2.0]
    normal = np.array([0.0, 0.0, 1.0]) @ mx @ mz
    tri, face = triangulate(pts3, [10], np.arange(10))
    assert tri.shape == (8, 3)
    assert (face == 0).all()
    c = pts3[tri]
    cross = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    assert np.all(cross @ normal > 0)
    np.testing.assert_allclose(np.sum(cross @ normal) / 2.0, shoelace(p2), rtol=1e-12)
    # Each triangle's centroid lies inside the star (ray casting in the polygon's 2D frame).
    cen = p2[tri].mean(axis=1)
    for x, y in cen:
        crossings = 0
        for a, b in zip(p2, np.roll(p2, -1, axis=0), strict=True):
            if (a[1] > y) != (b[1] > y) and x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
                crossings += 1
        assert crossings % 2 == 1


def test_triangulate_rejects_bad_topology() -> None:
    with pytest.raises(ValueError, match="add up"):
        triangulate(np.zeros((4, 3)), [4], [0, 1, 2])
    with pytest.raises(ValueError, match="out of range"):
        triangulate(np.zeros((3, 3)), [3], [0, 1, 7])
    tri, face = triangulate(np.zeros((0, 3)), [], [])
    assert tri.shape == (0, 3)
    assert face.shape == (0,)


# --------------------------------------------------------------------------- cameras


def test_pixel_rays_project_back_to_pixel_centres() -> None:
    w, h = 37, 23
    persp = Camera(
        (1.0, 2.0, 5.0),
        (0.0, 0.5, 0.0),
        (0.0, 1.0, 0.0),
        40.0,
        0.1,
        100.0,
        window_center=(0.3, -0.2),
    )
    ortho = Camera(
        (1.0, 2.0, 5.0),
        (0.0, 0.5, 0.0),
        (0.0, 1.0, 0.0),
        40.0,
        0.1,
        100.0,
        window_center=(-0.1, 0.25),
        orthographic=True,
        parallel_scale=2.5,
    )
    jj, ii = np.mgrid[0:h, 0:w]
    for cam in (persp, ortho):
        o, d = pixel_rays(cam, w, h)
        np.testing.assert_allclose(np.linalg.norm(d, axis=2), 1.0, rtol=1e-15)
        xyd = project(cam, w, h, (o + 3.0 * d).reshape(-1, 3))
        np.testing.assert_allclose(xyd[:, 0], (ii + 0.5).ravel(), atol=1e-9)
        np.testing.assert_allclose(xyd[:, 1], (jj + 0.5).ravel(), atol=1e-9)
    # Row 0 is the top: a ray of the first row points more "up" than one of the last.
    _, d = pixel_rays(persp, w, h)
    assert d[0, w // 2, 1] > d[-1, w // 2, 1]


@pytest.mark.parametrize(("up_axis", "size"), [("Y", (320, 200)), ("Z", (200, 320))])
def test_auto_camera_frames_the_bounds(up_axis: str, size: tuple[int, int]) -> None:
    lo, hi = np.array([-3.0, 10.0, -1.0]), np.array([5.0, 12.0, 0.5])
    cam = auto_camera(lo, hi, up_axis, *size)
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    xyd = project(cam, size[0], size[1], corners)
    assert np.all((xyd[:, 0] > 0) & (xyd[:, 0] < size[0]))
    assert np.all((xyd[:, 1] > 0) & (xyd[:, 1] < size[1]))
    assert np.all((xyd[:, 2] > cam.near) & (xyd[:, 2] < cam.far))
    up = np.array([0.0, 1.0, 0.0] if up_axis == "Y" else [0.0, 0.0, 1.0])
    assert float(np.dot(cam.view_up, up)) > 0.9  # the stage's up is up in the image
    empty = auto_camera(np.zeros(3), np.zeros(3), up_axis, 64, 64)  # an empty scene
    assert np.all(np.isfinite(empty.position))
    assert empty.far > empty.near > 0


USD_CAMERAS = """
def Xform "World"
{
    def Camera "Offset"
    {
        float2 clippingRange = (0.5, 200)
        float focalLength = 35
        float horizontalAperture = 36
        float verticalAperture = 24
        float horizontalApertureOffset = 3
        float verticalApertureOffset = -2
        double3 xformOp:translate = (1, 2, 9)
        float3 xformOp:rotateXYZ = (-10, 12, 5)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
    }
    def Camera "Ortho"
    {
        token projection = "orthographic"
        float2 clippingRange = (0.1, 100)
        float horizontalAperture = 60
        float verticalAperture = 40
        float verticalApertureOffset = 5
        double3 xformOp:translate = (0, 1, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}
"""


def _gf_pixels(prim: Any, width: int, height: int, pts: np.ndarray) -> np.ndarray:
    """USD's own projection: GfCamera -> GfFrustum, its window conformed to the image aspect
    the way CameraUtilConformWindow(CameraUtilFit) does (grow the short side about the
    window's centre; usd-core has no CameraUtil module), then view x projection."""
    from pxr import Gf, Usd, UsdGeom

    frustum = UsdGeom.Camera(prim).GetCamera(Usd.TimeCode.Default()).frustum
    win = frustum.GetWindow()
    lo, hi = win.GetMin(), win.GetMax()
    cx, cy = (lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0
    w2, h2 = (hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0
    aspect = width / height
    if w2 / h2 > aspect:
        h2 = w2 / aspect
    else:
        w2 = h2 * aspect
    frustum.SetWindow(Gf.Range2d(Gf.Vec2d(cx - w2, cy - h2), Gf.Vec2d(cx + w2, cy + h2)))
    m = frustum.ComputeViewMatrix() * frustum.ComputeProjectionMatrix()
    out = []
    for p in pts:
        ndc = m.Transform(Gf.Vec3d(*map(float, p)))
        out.append(((ndc[0] + 1.0) / 2.0 * width, (1.0 - ndc[1]) / 2.0 * height))
    return np.array(out)


@pytest.mark.parametrize("size", [(320, 240), (256, 256), (200, 400)])
def test_usd_cameras_match_gf_frustum(
    make_scene: Callable[..., Scene], size: tuple[int, int]
) -> None:
    from pxr import Usd

    from usdlight.stage import open_stage

    stage = Usd.Stage.Open(str(SHOWCASE))
    showcase = {c.path: c for c in _scene_of(open_stage(SHOWCASE)).cameras}
    inline_scene = make_scene(USD_CAMERAS)
    inline = {c.path: c for c in inline_scene.cameras}
    from pxr import Sdf

    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.ImportFromString("#usda 1.0\n" + USD_CAMERAS)
    inline_stage = Usd.Stage.Open(layer)
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    cases = [
        (stage, showcase["/World/Camera"], cube * 0.5),
        (inline_stage, inline["/World/Offset"], cube * 2.0),
        (inline_stage, inline["/World/Ortho"], cube * 2.0),
    ]
    for st, record, pts in cases:
        cam = camera_from_record(record, *size)
        ours = project(cam, size[0], size[1], pts)[:, :2]
        theirs = _gf_pixels(st.GetPrimAtPath(record.path), size[0], size[1], pts)
        np.testing.assert_allclose(ours, theirs, atol=0.1, err_msg=record.path)
        assert np.abs(ours - theirs).max() < 1e-6  # in fact to float64 rounding


def _scene_of(opened: Any, time: float | None = None) -> Scene:
    from usdlight.scene.extract import scene_from_stage

    return scene_from_stage(opened, time)


def test_camera_record_guards() -> None:
    rec = CameraRecord(
        "/C", None, np.eye(4), "perspective", -5.0, 0.0, float("nan"), 0.0, 0.0, (0.0, -1.0)
    )
    cam = camera_from_record(rec, 100, 100)
    assert cam.far > cam.near > 0
    # Fallback 50 mm lens, 20.955 x 15.2908 aperture (wider: width kept): tan = 10.4775/50.
    assert cam.view_angle_deg == pytest.approx(math.degrees(2 * math.atan(10.4775 / 50.0)))
    np.testing.assert_allclose(cam.position, [0, 0, 0])
    np.testing.assert_allclose(
        np.subtract(cam.focal_point, cam.position) / math.sqrt(cam.near * cam.far),
        [0, 0, -1],
        atol=1e-15,
    )


# --------------------------------------------------------------------------- build


MESHES = """
def Xform "World"
{
    def Mesh "Right"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        uniform token subdivisionScheme = "none"
    }
    def Mesh "Left"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        uniform token orientation = "leftHanded"
        uniform token subdivisionScheme = "none"
    }
    def Mesh "Mirrored"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        uniform token subdivisionScheme = "none"
        float3 xformOp:scale = (-1, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    def Mesh "MirroredLeft"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        uniform token orientation = "leftHanded"
        uniform token subdivisionScheme = "none"
        float3 xformOp:scale = (-1, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    def Mesh "Tilted"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (0, 1, 0), (1, 1, -1), (1, 0, -1)]
        normal3f[] primvars:normals = [(0.70710677, 0, 0.70710677), (0, 0, 5)] (
            interpolation = "faceVarying"
        )
        int[] primvars:normals:indices = [0, 0, 0, 0]
        uniform token subdivisionScheme = "none"
        float3 xformOp:scale = (2, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    def Mesh "Broken"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (nan, 1, 0)]
    }
    def Mesh "Hidden"
    {
        token visibility = "invisible"
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
    def Mesh "Empty"
    {
        int[] faceVertexCounts = []
        int[] faceVertexIndices = []
        point3f[] points = []
    }
}
"""


def test_build_winding_handedness_and_normals(make_scene: Callable[..., Scene]) -> None:
    rs = render_scene(make_scene(MESHES), 64, 64)
    by = {m.path: m for m in rs.meshes}
    expected_front = {
        "/World/Right": (0, 0, 1),  # counter-clockwise seen from +z
        "/World/Left": (0, 0, -1),  # left-handed: the other side is the front
        "/World/Mirrored": (0, 0, 1),  # a mirror reverses the winding, not the front
        "/World/MirroredLeft": (0, 0, -1),  # both: they cancel
    }
    for path, front in expected_front.items():
        m = by[path]
        p = m.positions
        geometric = unit(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
        np.testing.assert_allclose(geometric, np.tile(front, (2, 1)), atol=1e-15, err_msg=path)
        np.testing.assert_allclose(m.face_normals, np.tile(front, (2, 1)), atol=1e-15)
        np.testing.assert_allclose(m.normals.reshape(-1, 3), np.tile(front, (6, 1)), atol=1e-7)
    # Authored (indexed faceVarying) normal (1, 0, 1)/√2 under scale (2, 1, 1): the inverse
    # transpose gives (1/2, 0, 1) ∝ (1, 0, 2)/√5, perpendicular to the scaled quad.
    tilted = by["/World/Tilted"]
    np.testing.assert_allclose(
        tilted.normals.reshape(-1, 3),
        np.tile(np.array([1, 0, 2]) / math.sqrt(5), (6, 1)),
        atol=1e-7,
    )
    edge = tilted.positions[0, 2] - tilted.positions[0, 1]
    assert abs(float(edge @ tilted.normals[0, 0])) < 1e-7
    reasons = dict(e.split(": ", 1) for e in rs.excluded)
    assert reasons == {
        "/World/Broken": "non-finite points (1 of 3)",
        "/World/Hidden": "invisible",
        "/World/Empty": "no faces",
    }
    assert set(by) == set(expected_front) | {"/World/Tilted"}


CUBE_USDA = """
def Mesh "Cube" (
    prepend apiSchemas = ["MaterialBindingAPI"]
)
{
    int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]
    int[] faceVertexIndices = [
        4, 5, 6, 7, 1, 0, 3, 2, 5, 1, 2, 6, 0, 4, 7, 3, 7, 6, 2, 3, 0, 1, 5, 4
    ]
    point3f[] points = [
        (-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
        (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)
    ]
    uniform token subdivisionScheme = "SCHEME"
    NORMALS
    rel material:binding = </Looks/Grey>

    def GeomSubset "Top" (
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {
        uniform token elementType = "face"
        uniform token familyName = "materialBind"
        int[] indices = [4]
        rel material:binding = </Looks/Red>
    }
}
def Scope "Looks"
{
    def Material "Grey"
    {
        token outputs:surface.connect = </Looks/Grey/S.outputs:surface>
        def Shader "S"
        {
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor = (0.5, 0.5, 0.5)
            token outputs:surface
        }
    }
    def Material "Red"
    {
        token outputs:surface.connect = </Looks/Red/S.outputs:surface>
        def Shader "S"
        {
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor = (1, 0, 0)
            token outputs:surface
        }
    }
}
"""
_FACE_AXES = [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]
FLAT_NORMALS = (
    "normal3f[] primvars:normals = ["
    + ", ".join(f"({x}, {y}, {z})" for x, y, z in _FACE_AXES for _ in range(4))
    + """] (
        interpolation = "faceVarying"
    )"""
)


@pytest.mark.parametrize(
    ("scheme", "normals", "smooth"),
    [
        ("none", "", True),  # no normals: computed, angle-weighted: (±1, ±1, ±1)/√3
        ("none", FLAT_NORMALS, False),  # authored flat normals win
        ("catmullClark", FLAT_NORMALS, True),  # ignored on a subdivision surface (GEO305)
    ],
)
def test_build_normals_and_subset_materials(
    make_scene: Callable[..., Scene], scheme: str, normals: str, smooth: bool
) -> None:
    text = CUBE_USDA.replace("SCHEME", scheme).replace("NORMALS", normals)
    rs = render_scene(make_scene(text), 32, 32)
    (cube,) = rs.meshes
    assert cube.n_triangles == 12
    corners = cube.positions.reshape(-1, 3)
    nrm = cube.normals.reshape(-1, 3)
    if smooth:
        np.testing.assert_allclose(nrm, corners / math.sqrt(3.0), atol=1e-7)
    else:
        np.testing.assert_allclose(nrm, np.repeat(cube.face_normals, 3, axis=0), atol=1e-7)
    names = [rs.materials[k].name for k in cube.material]
    assert names == ["/Looks/Grey"] * 8 + ["/Looks/Red"] * 2 + ["/Looks/Grey"] * 2
    assert cube.face.tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    red = next(m for m in rs.materials if m.name == "/Looks/Red")
    assert red.kd[0] > 0.9
    assert red.kd[1] == 0.0
    np.testing.assert_allclose(cube.face_centroids[8], [0.0, 1.0, 0.0], atol=1e-15)


def test_build_showcase_and_camera_errors() -> None:
    from usdlight.stage import open_stage

    sc = _scene_of(open_stage(SHOWCASE))
    rs = render_scene(sc, 320, 240, "/World/Camera")
    # 6 rings x 12 segments: 2 x 12 pole triangles + 4 x 12 quads; 32 x 64: 2 x 64 + 30 x 64 x 2;
    # the floor: 24 x 24 quads
    assert [(m.path, m.n_triangles) for m in rs.meshes] == [
        ("/World/Geo/CoarseBall", 24 + 4 * 12 * 2),
        ("/World/Geo/FineBall", 2 * 64 + 30 * 64 * 2),
        ("/World/Geo/Ground", 24 * 24 * 2),
    ]
    assert [m.name for m in rs.materials] == [
        "/World/Looks/RedPlastic", "/World/Looks/BluePlastic", "/World/Looks/Floor",
    ]  # fmt: skip
    lights = {light.path: light for light in rs.lights}
    assert sorted((path, light.form) for path, light in lights.items()) == [
        ("/World/Lights/Fill", "point"),
        ("/World/Lights/Key", "spot"),
        ("/World/Lights/Sun", "directional"),
    ]
    # MODEL.md §3: a sphere light's c_src = L r² · colour; a normalized distant light's L/π
    np.testing.assert_allclose(lights["/World/Lights/Key"].color, [30.0, 28.8, 27.0], rtol=1e-6)
    np.testing.assert_allclose(lights["/World/Lights/Fill"].color, [4.0, 3.6, 3.2], rtol=1e-6)
    np.testing.assert_allclose(
        lights["/World/Lights/Sun"].color, np.array([0.85, 0.9, 1.0]) / np.pi, rtol=1e-6
    )
    # aimed by rotations rounded to 1e-3 degrees: the key from (2, 5, 4) at (0, 0.4, 0.2),
    # the sun from (-3, 4, 1) at the origin
    aims = {"/World/Lights/Key": (-2.0, -4.6, -3.8), "/World/Lights/Sun": (3.0, -4.0, -1.0)}
    for path, axis in aims.items():
        unit = np.array(axis) / np.linalg.norm(axis)
        np.testing.assert_allclose(lights[path].direction, unit, atol=1e-4)
    np.testing.assert_allclose(rs.ambient, [0.03, 0.035, 0.05], rtol=1e-6)  # 0.05 · (0.6, 0.7, 1)
    assert rs.camera.source == "/World/Camera"
    assert rs.camera.view_angle_deg == pytest.approx(2 * np.degrees(np.arctan(12 / 35)))
    assert render_scene(sc, 64, 64).camera.source == "auto"
    with pytest.raises(ValueError, match="no camera /Nope"):
        render_scene(sc, 64, 64, "/Nope")
    with pytest.raises(ValueError, match="positive"):
        render_scene(sc, 0, 64)


# --------------------------------------------------------------------------- images


def test_exr_and_png_round_trip_with_metadata(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    img = rng.random((13, 17, 3)) * 4.0
    meta = {"shading": "reference", "camera": "/World/Camera", "stage": "a.usda", "time": 12.5}
    write_exr(tmp_path / "h.exr", img, meta)
    write_exr(tmp_path / "f.exr", img, meta, half=False, alpha=np.ones((13, 17)))
    half, m_half = read_image(tmp_path / "h.exr")
    full, m_full = read_image(tmp_path / "f.exr")
    np.testing.assert_array_equal(half, img.astype(np.float16).astype(np.float32))
    np.testing.assert_array_equal(full[..., :3], img.astype(np.float32))
    np.testing.assert_array_equal(full[..., 3], 1.0)
    expected = {f"usdlight:{k}": str(v) for k, v in meta.items()}
    assert m_half == expected
    assert m_full == expected
    display = to_display(img)
    write_png(tmp_path / "a.png", display, meta)
    png, m_png = read_image(tmp_path / "a.png")
    np.testing.assert_array_equal(png, display)
    assert m_png == expected
    # Deterministic bytes, and no time stamp in the EXR header.
    write_exr(tmp_path / "h2.exr", img, meta)
    write_png(tmp_path / "b.png", display, meta)
    assert (tmp_path / "h.exr").read_bytes() == (tmp_path / "h2.exr").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert b"DateTime" not in (tmp_path / "h.exr").read_bytes()
    # Keys already carrying the prefix are not prefixed twice.
    write_png(tmp_path / "c.png", display, {"usdlight:mode": "flat", "camera": "auto"})
    assert read_image(tmp_path / "c.png")[1] == {"usdlight:mode": "flat", "usdlight:camera": "auto"}


def test_to_display_values() -> None:
    # sRGB by hand: 12.92·x below 0.0031308, else 1.055·x^(1/2.4) − 0.055.
    x = np.array([[[0.0, 0.0031308, 0.5], [1.0, 2.0, -1.0], [np.nan, np.inf, 0.18]]])
    srgb = [
        0,
        round(255 * 12.92 * 0.0031308),
        round(255 * (1.055 * 0.5 ** (1 / 2.4) - 0.055)),
        255,
        255,
        0,
        0,
        255,
        round(255 * (1.055 * 0.18 ** (1 / 2.4) - 0.055)),
    ]
    assert to_display(x).reshape(-1).tolist() == srgb  # [0, 10, 188, 255, 255, 0, 0, 255, 118]
    ramp = np.linspace(0.0, 8.0, 50)[None, :, None].repeat(3, axis=2)
    tone = to_display(ramp, "tone-mapped")[0, :, 0].astype(int)
    assert tone[0] == 0
    assert np.all(np.diff(tone) >= 0)
    assert tone[-1] < 255 or tone[25] < 255  # highlights are compressed, not clipped at 1
    assert to_display(ramp)[0, 7, 0] == 255  # 8/49·7 = 1.14 clips un-tone-mapped
    with pytest.raises(ValueError, match="view"):
        to_display(ramp, "filmic")  # type: ignore[arg-type]


# --------------------------------------------------------------------------- rendering


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_vtk_camera_projection_matches_ours() -> None:
    """Project the corners of a cube with our matrices and with vtkRenderer::WorldToDisplay
    (display y is up from the bottom: ours is down from the top)."""
    from vtkmodules.vtkRenderingCore import vtkCamera, vtkRenderer

    w, h = 320, 200
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    cams = [
        Camera(
            (3.0, 2.0, 5.0),
            (0.0, 0.0, 0.0),
            (0.0, 1.0, 0.0),
            35.0,
            0.5,
            20.0,
            window_center=(0.2, -0.1),
        ),
        Camera(
            (3.0, 2.0, 5.0),
            (0.0, 0.0, 0.0),
            (0.0, 1.0, 0.0),
            35.0,
            0.5,
            20.0,
            window_center=(-0.3, 0.1),
            orthographic=True,
            parallel_scale=1.3,
        ),
        auto_camera(-np.ones(3), np.ones(3), "Z", w, h),
    ]
    for cam in cams:
        renderer = vtkRenderer()
        vcam = vtkCamera()
        configure_vtk_camera(cam, vcam)
        renderer.SetActiveCamera(vcam)
        from vtkmodules.vtkRenderingCore import vtkRenderWindow

        window = vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.AddRenderer(renderer)
        window.SetSize(w, h)
        theirs = []
        for p in corners:
            renderer.SetWorldPoint(*p, 1.0)
            renderer.WorldToDisplay()
            x, y, _ = renderer.GetDisplayPoint()
            theirs.append((x, h - y))
        ours = project(cam, w, h, corners)[:, :2]
        np.testing.assert_allclose(ours, theirs, atol=0.1)
        assert np.abs(ours - np.array(theirs)).max() < 1e-6
        window.Finalize()


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_flat_quad_exact_at_pixel_centres() -> None:
    """A quad z = 0, |x|, |y| < 1, lit by a point light with a Phong highlight, seen from an
    oblique camera. Per pixel: ray/plane by hand, then the lecture's formulas by hand.

    Also checks VTK's coverage convention: a pixel is covered iff its centre's ray hits the
    quad, except for centres within 1/256 of a pixel of an edge (fixed-point rasterization).
    """
    from usdlight.render.reference import render_reference

    quad = np.array(
        [[[-1, -1, 0], [1, -1, 0], [1, 1, 0]], [[-1, -1, 0], [1, 1, 0], [-1, 1, 0]]], float
    )
    eye, target = (0.7, -1.1, 3.0), (0.1, 0.0, 0.0)
    w, h, fov = 96, 64, 50.0
    cam = pinhole(eye, target, (0, 1, 0), fov, 0.1, 50.0)
    kd, ks, p = np.array([0.6, 0.5, 0.4]), np.array([0.3, 0.3, 0.3]), 12.0
    light_pos, light_c, floor = np.array([0.4, 0.3, 1.5]), np.array([2.0, 1.5, 1.0]), 0.01
    rs = scene(
        [render_mesh("/Q", quad)],
        [material(kd, ks, p)],
        [point_light(light_pos, light_c, floor)],
        cam,
        w,
        h,
    )
    img, cov, report = render_reference(rs)

    o, d = look_at_rays(eye, target, (0, 1, 0), fov, w, h)
    t = -o[..., 2] / d[..., 2]
    x = o + t[..., None] * d
    inside = (np.abs(x[..., 0]) < 1) & (np.abs(x[..., 1]) < 1) & (t > 0)
    margin = np.minimum(1 - np.abs(x[..., 0]), 1 - np.abs(x[..., 1]))
    pixel_size = 2 * math.tan(math.radians(fov / 2)) * t / h  # world size of a pixel at x
    near_edge = np.abs(margin) < pixel_size / 256 * 2
    assert np.array_equal(cov[~near_edge], inside[~near_edge])
    assert cov.sum() > 0.2 * w * h

    n = np.array([0.0, 0.0, 1.0])
    to_l = light_pos - x
    d2 = np.sum(to_l**2, axis=-1)
    l_dir = to_l / np.sqrt(d2)[..., None]
    c = light_c / np.maximum(d2, floor)[..., None]
    ndl = l_dir @ n
    e = unit(np.asarray(eye) - x)
    r = 2 * ndl[..., None] * n - l_dir
    s = np.where(ndl > 0, np.maximum(np.sum(r * e, axis=-1), 0.0) ** p, 0.0)
    expected = c * (kd * np.maximum(ndl, 0.0)[..., None] + ks * (p + 2) / 2 * s[..., None])
    both = cov & inside
    np.testing.assert_allclose(img[both], expected[both], rtol=0, atol=1e-6)
    assert np.abs(img[both] - expected[both]).max() < 1e-12  # float64 rounding, in fact
    assert np.all(img[~cov] == 0.0)
    assert report["covered_pixels"] == int(cov.sum())
    assert report["back_facing_pixels"] == 0


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_cube_faces_exact_at_pixel_centres() -> None:
    """A unit cube with flat normals, three faces visible: each pixel's face by ray/box
    slabs, its value in closed form (directional + point light, Phong, ambient)."""
    from usdlight.render.gbuffer import gbuffer
    from usdlight.render.reference import render_reference

    tris = cube_triangles(0.5)
    eye, target, fov, w, h = (1.6, 1.2, 2.2), (0.0, 0.0, 0.0), 40.0, 80, 80
    cam = pinhole(eye, target, (0, 1, 0), fov, 0.1, 20.0)
    kd, ks, p = np.array([0.7, 0.6, 0.5]), np.array([0.2, 0.2, 0.2]), 30.0
    sun_l, sun_c = unit([0.3, 1.0, 0.5]), np.array([0.8, 0.8, 0.7])
    bulb, bulb_c = np.array([1.5, 0.2, 1.0]), np.array([1.0, 1.0, 2.0])
    ambient = (0.05, 0.06, 0.07)
    rs = scene(
        [render_mesh("/Cube", tris)],
        [material(kd, ks, p)],
        [directional(sun_l, sun_c), point_light(bulb, bulb_c, 0.0)],
        cam,
        w,
        h,
        ambient,
    )
    img, cov, _ = render_reference(rs)
    face_seen = gbuffer(rs).triangle // 2

    o, d = look_at_rays(eye, target, (0, 1, 0), fov, w, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-0.5 - o) / d, (0.5 - o) / d
    t_near = np.minimum(t1, t2).max(axis=-1)
    t_far = np.maximum(t1, t2).min(axis=-1)
    hit = t_near < t_far
    x = o + t_near[..., None] * d
    axis = np.argmax(np.abs(x), axis=-1)
    sign = np.sign(np.take_along_axis(x, axis[..., None], -1)[..., 0])
    face = np.array(
        [
            CUBE_FACES.index((int(a), int(s))) if ok else -1
            for a, s, ok in zip(axis.ravel(), sign.ravel(), hit.ravel(), strict=True)
        ]
    ).reshape(h, w)
    n = np.zeros(x.shape)
    np.put_along_axis(n, axis[..., None], sign[..., None], -1)
    e = unit(np.asarray(eye) - x)

    def phong(l_dir: np.ndarray, c: np.ndarray) -> np.ndarray:
        ndl = np.sum(n * l_dir, axis=-1)
        r = 2 * ndl[..., None] * n - l_dir
        s = np.where(ndl > 0, np.maximum(np.sum(r * e, axis=-1), 0.0) ** p, 0.0)
        return c * (kd * np.maximum(ndl, 0)[..., None] + ks * (p + 2) / 2 * s[..., None])

    to_b = bulb - x
    d2 = np.sum(to_b**2, axis=-1)
    expected = (
        np.asarray(ambient) * kd
        + phong(np.broadcast_to(sun_l, x.shape), sun_c)
        + phong(to_b / np.sqrt(d2)[..., None], bulb_c / d2[..., None])
    )
    agree = cov & hit & (face == face_seen)
    assert agree.sum() > 0.25 * w * h
    assert len(np.unique(face[agree])) == 3
    # Pixels whose face differs from the analytic one sit on an edge between two faces.
    disagree = cov & hit & (face != face_seen)
    assert disagree.sum() <= 0.01 * cov.sum()
    np.testing.assert_allclose(img[agree], expected[agree], rtol=0, atol=1e-6)
    assert np.array_equal(cov & ~hit, np.zeros_like(cov))


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_sphere_matches_the_analytic_sphere_within_the_tessellation_bound() -> None:
    """A UV sphere (96 x 192, vertex normals = the exact unit normals), kd = 1, ks = 0, one
    directional light: the reference vs c·max(0, n·l) on the analytic unit sphere.

    Tolerance, derived. The reference hits the *triangles*. With vertex normals equal to the
    vertex positions, the interpolated normal Σ b_i n_i = Σ b_i v_i is the hit point p_t
    itself, so its direction is the radial direction at p_t. p_t lies on the same ray as
    the sphere's hit p_s, further in: every point of a triangle is at least ρ = min over
    triangles of its plane's distance to the centre from it. On a ray entering the unit
    sphere at incidence γ (cos γ = −d·n_s), the point at parameter t past p_s has radius
    r(t)² = 1 − 2t cos γ + t² and angle φ(t) = atan2(t sin γ, 1 − t cos γ) from p_s, both
    monotonic until the closest approach t = cos γ. If sin γ < ρ the closest approach lies
    inside the inscribed ball, which is inside the tessellated sphere, so the ray enters it
    before then, at r(t) >= ρ, i.e. t <= t* = cos γ − sqrt(cos²γ − (1 − ρ²)), and
    φ <= φ(t*). The normals then differ by 2 sin(φ/2), and |Δ c·max(0, n·l)| <= c·2 sin(φ/2)
    (max(0, ·) is 1-Lipschitz, |l| = 1). ρ is lowered by 1e-5 for VTK's fixed-point
    rasterizer, which may hand a pixel whose centre is within 1/256 px (5e-5 units here) of
    an edge to the neighbouring triangle: its plane, 5e-5 beyond its edge, is at most
    5e-5 · sin(1.3°) ≈ 1e-6 nearer the centre. Rays with sin γ >= ρ (the silhouette ring)
    are not compared; their number is bounded instead. Flat (uninterpolated) normals would
    err by up to ~1° = 0.016 where the bound is ~0.
    """
    from usdlight.render.reference import render_reference

    tris = uv_sphere(96, 192)
    normals = unit(tris)
    w = h = 200
    eye, fov = (0.0, 0.0, 3.5), 40.0
    cam = pinhole(eye, (0, 0, 0), (0, 1, 0), fov, 0.5, 10.0)
    light_l, color = unit([-0.4, 0.5, 0.8]), np.array([1.0, 0.5, 0.25])
    rs = scene(
        [render_mesh("/Sphere", tris, normals)],
        [material((1, 1, 1))],
        [directional(light_l, color)],
        cam,
        w,
        h,
    )
    img, cov, _ = render_reference(rs)

    ng = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    rho = float(np.min(np.abs(np.sum(unit(ng) * tris[:, 0], axis=1)))) - 1e-5
    assert 0.999 < rho < 1.0

    o, d = look_at_rays(eye, (0, 0, 0), (0, 1, 0), fov, w, h)
    b = np.sum(o * d, axis=-1)
    closest = np.sqrt(np.maximum(np.sum(o * o, axis=-1) - b * b, 0.0))  # ray's distance to 0
    disc = b * b - (np.sum(o * o, axis=-1) - 1.0)
    hits = disc > 0
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    n_s = o + t[..., None] * d
    expected = color * np.maximum(n_s @ light_l, 0.0)[..., None]
    cos_g = np.clip(-np.sum(d * n_s, axis=-1), 0.0, 1.0)
    sin_g = np.sqrt(1.0 - cos_g**2)

    assert not np.any(cov & ~hits)  # the triangles are inside the sphere
    assert np.all(cov[closest < rho - 0.01])  # and cover everything well inside ρ
    inner = cov & (sin_g < rho)
    t_star = cos_g - np.sqrt(np.maximum(cos_g**2 - (1.0 - rho**2), 0.0))
    phi = np.arctan2(t_star * sin_g, 1.0 - t_star * cos_g)
    bound = color.max() * 2.0 * np.sin(phi / 2.0) + 1e-12
    err = np.abs(img - expected).max(axis=-1)
    assert np.all(err[inner] <= bound[inner])
    assert err[inner].max() > 0  # the tessellation is visible: the test can fail
    ring = cov & ~inner
    assert ring.sum() < 0.02 * cov.sum()
    assert np.median(bound[inner]) < 1e-3
    assert (err[inner] / bound[inner]).max() > 0.3  # and tight: within ~3x of the real error


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_reference_is_deterministic(tmp_path: Path) -> None:
    from usdlight.render.reference import render_reference
    from usdlight.stage import open_stage

    rs = render_scene(_scene_of(open_stage(SHOWCASE)), 96, 72, "/World/Camera")
    a, cov_a, _ = render_reference(rs)
    b, cov_b, _ = render_reference(rs)
    assert np.array_equal(a, b)
    assert np.array_equal(cov_a, cov_b)
    assert np.all(np.isfinite(a))
    assert cov_a.any()
    meta = {"shading": "reference", "camera": rs.camera.source, "stage": "showcase.usda"}
    for name, img in (("a", a), ("b", b)):
        write_exr(tmp_path / f"{name}.exr", img, meta)
        write_png(tmp_path / f"{name}.png", to_display(img), meta)
    assert (tmp_path / "a.exr").read_bytes() == (tmp_path / "b.exr").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


QUAD = np.array([[[-1, -1, 0], [1, -1, 0], [1, 1, 0]], [[-1, -1, 0], [1, 1, 0], [-1, 1, 0]]], float)


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_one_pixel_image_and_empty_scene() -> None:
    from usdlight.render.reference import render_reference

    cam = pinhole((0.2, 0.1, 2.0), (0.2, 0.1, 0.0), (0, 1, 0), 30.0, 0.1, 10.0)
    light = directional([0.0, 0.6, 0.8], [1.0, 1.0, 1.0])
    img, cov, _ = render_reference(
        scene([render_mesh("/Q", QUAD)], [material((0.5, 0.5, 0.5))], [light], cam, 1, 1)
    )
    assert cov.tolist() == [[True]]
    np.testing.assert_allclose(img[0, 0], [0.4, 0.4, 0.4], rtol=1e-14)  # 0.5 · n·l = 0.5 · 0.8
    empty = scene([], [], [light], cam, 8, 6)
    img, cov, report = render_reference(empty)
    assert img.shape == (6, 8, 3)
    assert not cov.any()
    assert np.all(img == 0)
    assert report["covered_pixels"] == 0
    assert report["triangles"] == 0


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_camera_and_light_inside_a_closed_box() -> None:
    """Inside an outward-facing box every pixel sees a back face; its normal is flipped
    towards the viewer, so a light inside the box lights it: on the far wall z = -1,
    n = +z and c = kd·C·(n·l)/d² in closed form."""
    from usdlight.render.gbuffer import gbuffer
    from usdlight.render.reference import render_reference

    tris = cube_triangles(1.0)
    eye, fov, w, h = (0.0, 0.0, 0.3), 60.0, 64, 48
    cam = pinhole(eye, (0.0, 0.0, -1.0), (0, 1, 0), fov, 0.01, 10.0)
    bulb, c = np.array([0.2, -0.1, 0.0]), np.array([1.0, 0.8, 0.6])
    rs = scene(
        [render_mesh("/Box", tris)],
        [material((0.5, 0.5, 0.5))],
        [point_light(bulb, c, 1e-4)],
        cam,
        w,
        h,
    )
    img, cov, report = render_reference(rs)
    g = gbuffer(rs)
    assert cov.all()
    assert g.back_facing.all()
    assert report["back_facing_pixels"] == w * h
    far_wall = g.triangle // 2 == CUBE_FACES.index((2, -1))
    assert far_wall.sum() > 0.2 * w * h
    o, d = look_at_rays(eye, (0.0, 0.0, -1.0), (0, 1, 0), fov, w, h)
    x = o + ((-1.0 - o[..., 2]) / d[..., 2])[..., None] * d
    to_l = bulb - x
    d2 = np.sum(to_l**2, axis=-1)
    expected = 0.5 * c * (to_l[..., 2] / np.sqrt(d2) / d2)[..., None]
    np.testing.assert_allclose(img[far_wall], expected[far_wall], rtol=0, atol=1e-9)


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_huge_exponent_and_64_lights() -> None:
    from usdlight.render.reference import render_reference

    tris = uv_sphere(24, 48)
    cam = pinhole((0.0, 0.0, 3.0), (0, 0, 0), (0, 1, 0), 45.0, 0.5, 10.0)
    mesh = render_mesh("/S", tris, unit(tris))
    sun = directional([0.2, 0.3, 1.0], [1.0, 1.0, 1.0])
    matte, _, _ = render_reference(scene([mesh], [material((0.5, 0.5, 0.5))], [sun], cam, 64, 64))
    glossy, _, _ = render_reference(
        scene([mesh], [material((0.5, 0.5, 0.5), (1, 1, 1), 1e6)], [sun], cam, 64, 64)
    )
    assert np.all(np.isfinite(glossy))
    assert np.all(glossy >= matte)
    # 64 lights of colour c/64 from one direction equal one light of colour c.
    many = [directional([0.2, 0.3, 1.0], [1 / 64, 1 / 64, 1 / 64], f"/L{k}") for k in range(64)]
    img64, _, report = render_reference(
        scene([mesh], [material((0.5, 0.5, 0.5), (0.5,) * 3, 20.0)], many, cam, 64, 64)
    )
    img1, _, _ = render_reference(
        scene([mesh], [material((0.5, 0.5, 0.5), (0.5,) * 3, 20.0)], [sun], cam, 64, 64)
    )
    np.testing.assert_allclose(img64, img1, rtol=1e-12, atol=1e-15)
    assert report["lights"] == 64


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
@pytest.mark.parametrize("s", [1e-4, 1e4])
def test_scene_scale_invariance(s: float) -> None:
    """Scaling the scene, the camera and a point light (colour ·s² with its floor ·s², so
    c/d² is unchanged) by s changes no pixel beyond rounding."""
    from usdlight.render.reference import render_reference

    tris = uv_sphere(32, 64)

    def at(scale: float) -> tuple[np.ndarray, np.ndarray]:
        cam = pinhole(
            (0.5 * scale, 0.8 * scale, 3.0 * scale),
            (0, 0, 0),
            (0, 1, 0),
            40.0,
            0.5 * scale,
            10.0 * scale,
        )
        lights = [
            directional([0.3, 0.5, 1.0], [0.5, 0.5, 0.5]),
            point_light(
                np.array([1.0, 2.0, 2.0]) * scale,
                np.array([2.0, 2.0, 1.0]) * scale**2,
                0.01 * scale**2,
            ),
        ]
        rs = scene(
            [render_mesh("/S", tris * scale, unit(tris))],
            [material((0.6, 0.5, 0.4), (0.3, 0.3, 0.3), 25.0)],
            lights,
            cam,
            96,
            96,
        )
        img, cov, _ = render_reference(rs)
        return img, cov

    ref_img, ref_cov = at(1.0)
    img, cov = at(s)
    both = ref_cov & cov
    assert (ref_cov != cov).sum() <= 0.002 * ref_cov.sum()
    np.testing.assert_allclose(img[both], ref_img[both], rtol=1e-6, atol=1e-9)


@pytest.mark.render
@pytest.mark.usefixtures("offscreen")
def test_mesh_with_nan_points_is_excluded_and_the_rest_renders(
    make_scene: Callable[..., Scene],
) -> None:
    from usdlight.render.reference import render_reference

    text = (
        MESHES
        + """
def DistantLight "Sun"
{
    float inputs:intensity = 3.14159265
}
"""
    )
    rs = render_scene(make_scene(text), 48, 48)
    img, cov, report = render_reference(rs)
    assert "/World/Broken: non-finite points (1 of 3)" in report["excluded"]
    assert cov.any()
    assert np.all(np.isfinite(img))
    assert img.max() > 0


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.usefixtures("offscreen")
def test_2048_square_render() -> None:
    """The large-image extreme: 2048² (4096² takes ~4x as long and 4 GB; 2048² shows the
    chunked paths work). Checked against the flat-quad closed form on a pixel subsample."""
    from usdlight.render.reference import render_reference

    w = h = 2048
    eye, target, fov = (0.0, -0.5, 2.5), (0.0, 0.0, 0.0), 60.0
    cam = pinhole(eye, target, (0, 1, 0), fov, 0.1, 10.0)
    bulb, c = np.array([0.3, 0.2, 1.0]), np.array([1.0, 1.0, 1.0])
    rs = scene(
        [render_mesh("/Q", QUAD)],
        [material((0.8, 0.8, 0.8))],
        [point_light(bulb, c, 0.01)],
        cam,
        w,
        h,
    )
    img, cov, report = render_reference(rs)
    assert img.shape == (h, w, 3)
    assert cov.sum() > 0.3 * w * h
    o, d = look_at_rays(eye, target, (0, 1, 0), fov, w, h)
    sub = (slice(None, None, 7), slice(None, None, 5))
    o, d, cv, im = o[sub], d[sub], cov[sub], img[sub]
    x = o + (-o[..., 2] / d[..., 2])[..., None] * d
    inside = (np.abs(x[..., 0]) < 1 - 1e-3) & (np.abs(x[..., 1]) < 1 - 1e-3)
    to_l = bulb - x
    d2 = np.sum(to_l**2, axis=-1)
    expected = 0.8 * c * (to_l[..., 2] / np.sqrt(d2) / np.maximum(d2, 0.01))[..., None]
    assert np.all(cv[inside])
    np.testing.assert_allclose(im[inside], expected[inside], rtol=0, atol=1e-9)
    assert report["seconds"]["total"] < 60
