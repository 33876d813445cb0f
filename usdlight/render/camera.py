"""Cameras: a UsdGeomCamera or a framing of the bounds -> VTK's camera model. Pure numpy.

VTK's model (`vtkCamera`) is what `usdlight.shading.scene.Camera` holds: position, focal
point, view-up, a *vertical* view angle (the image aspect comes from the viewport), a window
centre (off-axis shift in units of half the window), near/far, or an orthographic parallel
scale (half the image height). `view_matrix`, `projection_matrix`, `project` and
`pixel_rays` reproduce vtkCamera's transforms (`ComputeViewTransform`,
`GetCompositeProjectionTransformMatrix(aspect, -1, 1)`) exactly, so the exact reference and
the VTK previews agree to the pixel (tests project with vtkCamera and compare).

From a UsdGeomCamera, as GfCamera::GetFrustum and CameraUtilConformWindow do
(docs/rendering.md §5):

* the aperture window is ``[-H/2, H/2] x [-V/2, V/2]`` shifted by the aperture offsets,
  divided by the focal length (perspective; apertures and focal length share units) or
  scaled by GfCamera's aperture unit, 0.1 (orthographic: apertures in tenths of a scene
  unit);
* it is conformed to the image aspect with USD's default policy, `CameraUtilFit` (expand:
  keep the window's width when it is wider than the image, else its height, and grow the
  other side about the window's centre);
* vertical view angle ``2·atan(half height)``, offsets -> window centre, clipping range ->
  near/far, and the frame from the world matrix (row-vector convention): position = the
  translation row, the camera looks down ``−Z`` (``−M[2, :3]``) with ``+Y`` (``M[1, :3]``)
  up; scale and shear are dropped, like GfFrustum's ``SetPositionAndRotationFromMatrix``.

Image convention everywhere: pixel (row j, column i) has its centre at
``x = i + 0.5, y = j + 0.5`` with row 0 at the **top** of the image.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import FloatArray
from usdlight.scene.model import CameraRecord
from usdlight.shading.scene import Camera
from usdlight.tolerances import (
    CLIP_NEAR_FALLBACK,
    CLIP_NEAR_FAR_RATIO,
    FRAME_MIN_DEPTH_REL,
    FRAME_NEAR_FLOOR,
    FRAME_NEAR_PAD,
)
from usdlight.vectors import unit_vector

__all__ = [
    "APERTURE_UNIT",
    "FRAME_NEAR_FLOOR",
    "FRAME_NEAR_PAD",
    "auto_camera",
    "camera_frame",
    "camera_from_record",
    "configure_vtk_camera",
    "conform_window_fit",
    "framed_bounds",
    "pixel_rays",
    "project",
    "projection_matrix",
    "view_matrix",
]

APERTURE_UNIT: Final = 0.1
"""GfCamera: apertures of an orthographic camera are in tenths of a scene unit."""
USD_FALLBACKS: Final = {
    "focal_length": 50.0,
    "horizontal_aperture": 20.955,
    "vertical_aperture": 15.2908,
}
"""UsdGeomCamera's schema fallbacks, used for non-positive or non-finite values."""
AUTO_VIEW_ANGLE_DEG: Final = 30.0
"""Vertical field of view of `auto_camera` (a 50 mm lens on a 24 mm-high sensor is 27°)."""
AUTO_AZIMUTH_DEG: Final = 30.0
AUTO_ELEVATION_DEG: Final = 20.0
"""`auto_camera` looks at the bounds from 30° to the side and 20° above (a product shot)."""
FRAME_MARGIN: Final = 0.05
"""`auto_camera` leaves this fraction of the image's width (height) free on each side of the
framed box on the tighter of the two axes: the box's 8 projected corners span the central
90 % of the frame, close enough to read the asset, far enough that a silhouette's
anti-aliased edge and a highlight on it are not cut by the border."""
FRAME_MIN_EXTENT: Final = 1.0
"""The side of the cube `auto_camera` frames around degenerate bounds (a single point, a
zero-size or non-finite scene): one scene unit, the size USD's own unit cube has."""


def _tuple3(v: FloatArray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _positive(value: float, fallback: float) -> float:
    return value if math.isfinite(value) and value > 0.0 else fallback


def _clip_range(near: float, far: float) -> tuple[float, float]:
    if not (math.isfinite(near) and near > 0.0):
        usable_far = math.isfinite(far) and far > 0.0
        near = far * CLIP_NEAR_FAR_RATIO if usable_far else CLIP_NEAR_FALLBACK
    if not (math.isfinite(far) and far > near):
        far = near * (1.0 / CLIP_NEAR_FAR_RATIO)
    return near, far


def _frame_from_matrix(m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, unit forward (−Z) and unit up (+Y, orthogonalized) of a row-vector matrix."""
    mat = np.asarray(m, dtype=np.float64).reshape(4, 4)
    position = mat[3, :3].copy()
    if not np.all(np.isfinite(position)):
        position = np.zeros(3)
    forward = unit_vector(-mat[2, :3])
    if forward is None:
        forward = np.array([0.0, 0.0, -1.0])
    up_raw = mat[1, :3] - float(np.dot(mat[1, :3], forward)) * forward
    up = unit_vector(up_raw)
    if up is None:
        up = _any_perpendicular(forward)
    return position, forward, up


def _any_perpendicular(d: FloatArray) -> FloatArray:
    """A unit vector perpendicular to the unit vector `d`."""
    helper = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u = unit_vector(helper - float(np.dot(helper, d)) * d)  # |helper·d| < 0.9: never None
    return u if u is not None else np.array([1.0, 0.0, 0.0])


def conform_window_fit(half_w: float, half_h: float, aspect: float) -> tuple[float, float]:
    """CameraUtilConformWindow with CameraUtilFit: the half extents of the window grown
    in one direction to the image aspect `aspect` (width / height)."""
    if half_w / half_h > aspect:
        return half_w, half_w / aspect  # MatchHorizontally: keep the width
    return half_h * aspect, half_h  # MatchVertically: keep the height


def camera_from_record(record: CameraRecord, width: int, height: int) -> Camera:
    """The VTK camera that shows what `record` shows in a `width` x `height` image.

    Non-positive or non-finite focal length / apertures use UsdGeomCamera's fallbacks; an
    unusable clipping range becomes a positive one (see the module docs for the mapping).
    """
    aspect = float(width) / float(height)
    focal = _positive(record.focal_length, USD_FALLBACKS["focal_length"])
    h_ap = _positive(record.horizontal_aperture, USD_FALLBACKS["horizontal_aperture"])
    v_ap = _positive(record.vertical_aperture, USD_FALLBACKS["vertical_aperture"])
    off_h = record.horizontal_aperture_offset
    off_v = record.vertical_aperture_offset
    off_h = off_h if math.isfinite(off_h) else 0.0
    off_v = off_v if math.isfinite(off_v) else 0.0
    orthographic = record.projection == "orthographic"
    scale = APERTURE_UNIT if orthographic else 1.0 / focal
    half_w, half_h = conform_window_fit(h_ap / 2.0 * scale, v_ap / 2.0 * scale, aspect)
    center = (off_h * scale / half_w, off_v * scale / half_h)
    near, far = _clip_range(*record.clipping_range)
    position, forward, up = _frame_from_matrix(record.world_matrix)
    distance = math.sqrt(near * far)
    return Camera(
        position=_tuple3(position),
        focal_point=_tuple3(position + forward * distance),
        view_up=_tuple3(up),
        view_angle_deg=math.degrees(2.0 * math.atan(half_h)) if not orthographic else 30.0,
        near=near,
        far=far,
        window_center=(float(center[0]), float(center[1])),
        orthographic=orthographic,
        parallel_scale=half_h if orthographic else 1.0,
        source=record.path,
    )


def _box_corners(lo: FloatArray, hi: FloatArray) -> FloatArray:
    """(8, 3) corners of the box `[lo, hi]`."""
    sel = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)], dtype=bool)
    out: FloatArray = np.where(sel, hi[None, :], lo[None, :])
    return out


def framed_bounds(
    bounds_lo: npt.ArrayLike, bounds_hi: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The box `auto_camera` frames: `[lo, hi]` itself, or a cube of side `FRAME_MIN_EXTENT`
    about its centre when it is degenerate (a single point, zero size) or non-finite (about
    the origin). A flat or thin box (a plane, a line) is framed as it is."""
    lo = np.asarray(bounds_lo, dtype=np.float64).reshape(3)
    hi = np.asarray(bounds_hi, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
        lo, hi = np.zeros(3), np.zeros(3)
    if not float(np.max(hi - lo)) > 0.0:
        half = FRAME_MIN_EXTENT / 2.0
        center = (lo + hi) / 2.0
        lo, hi = center - half, center + half
    return lo, hi


def _fit_axis(u: FloatArray, z: FloatArray, slope: float) -> tuple[float, float]:
    """The smallest pull-back `t` along the view axis, and the sideways shift `a`, that put
    every point (sideways coordinate `u`, depth `z` from a reference plane) inside
    `|u − a| <= slope · (z + t)`. Both bounds are met with equality by the extreme points,
    so the fit is tight: `t = (U + L) / (2 slope)`, `a = (U − L) / 2` with
    `U = max(u − slope z)` and `L = max(−u − slope z)`."""
    upper = float(np.max(u - slope * z))
    lower = float(np.max(-u - slope * z))
    return (upper + lower) / (2.0 * slope), (upper - lower) / 2.0


def auto_camera(
    bounds_lo: npt.ArrayLike,
    bounds_hi: npt.ArrayLike,
    up_axis: str,
    width: int,
    height: int,
    *,
    view_angle_deg: float = AUTO_VIEW_ANGLE_DEG,
    orthographic: bool = False,
) -> Camera:
    """A camera framing the box `[bounds_lo, bounds_hi]` tightly.

    It looks along a fixed direction: from `AUTO_AZIMUTH_DEG` to the side of the stage's
    front (+Z for a Y-up stage, −Y for Z-up) and `AUTO_ELEVATION_DEG` above, with the
    stage's up axis up in the image. The box's 8 corners are projected, and the camera is
    placed (pulled back along the view and shifted sideways, with the window centre left at
    0) so that they fill the frame in both width and height up to `FRAME_MARGIN` on each
    side, exactly on the tighter axis (perspective: vertical angle `view_angle_deg` and the
    horizontal one the image aspect gives; orthographic: the parallel scale). Degenerate
    bounds are framed as `framed_bounds` says. Near and far enclose the corners.
    """
    lo, hi = framed_bounds(bounds_lo, bounds_hi)
    az, el = math.radians(AUTO_AZIMUTH_DEG), math.radians(AUTO_ELEVATION_DEG)
    if up_axis.upper() == "Z":
        up = np.array([0.0, 0.0, 1.0])
        to_camera = np.array(
            [math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)]
        )
    else:
        up = np.array([0.0, 1.0, 0.0])
        to_camera = np.array(
            [math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)]
        )
    forward = -to_camera
    view_up = unit_vector(up - float(np.dot(up, forward)) * forward)
    if view_up is None:  # not reached: the elevation keeps `forward` off the up axis
        view_up = _any_perpendicular(forward)
    right = np.cross(forward, view_up)
    center = (lo + hi) / 2.0
    rel = _box_corners(lo, hi) - center
    x, y, z = rel @ right, rel @ view_up, rel @ forward  # depth from the centre's plane
    aspect = float(width) / float(height)
    fill = 1.0 - 2.0 * FRAME_MARGIN
    diag = float(np.linalg.norm(hi - lo))
    if orthographic:
        shift_x = (float(x.max()) + float(x.min())) / 2.0
        shift_y = (float(y.max()) + float(y.min())) / 2.0
        half_h = max((float(y.max()) - float(y.min())) / 2.0,
                     (float(x.max()) - float(x.min())) / 2.0 / aspect) / fill  # fmt: skip
        pull = diag  # any distance in front of every corner: the image does not depend on it
        parallel_scale = half_h
    else:
        tan_v = math.tan(math.radians(view_angle_deg) / 2.0)
        pull_x, shift_x = _fit_axis(x, z, tan_v * aspect * fill)
        pull_y, shift_y = _fit_axis(y, z, tan_v * fill)
        pull = max(pull_x, pull_y, float(-z.min()) + FRAME_MIN_DEPTH_REL * diag)
        parallel_scale = 1.0
    position = center + right * shift_x + view_up * shift_y - forward * pull
    depth = z + pull
    pad = FRAME_NEAR_PAD * (float(depth.max()) - float(depth.min())) + FRAME_NEAR_FLOOR * diag
    far = float(depth.max()) + pad
    near = max(float(depth.min()) - pad, far * FRAME_NEAR_FLOOR)
    return Camera(
        position=_tuple3(position),
        focal_point=_tuple3(position + forward * pull),
        view_up=_tuple3(view_up),
        view_angle_deg=float(view_angle_deg),
        near=near,
        far=far,
        orthographic=orthographic,
        parallel_scale=parallel_scale,
        source="auto",
    )


def camera_frame(camera: Camera) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit (right, up, forward) of the camera, as vtkCamera's view transform builds them:
    forward = focal point − position, right = forward × view-up, up = right × forward."""
    pos = np.asarray(camera.position, dtype=np.float64)
    forward = unit_vector(np.asarray(camera.focal_point, dtype=np.float64) - pos)
    if forward is None:
        forward = np.array([0.0, 0.0, -1.0])
    right = unit_vector(np.cross(forward, np.asarray(camera.view_up, dtype=np.float64)))
    if right is None:  # view-up along the view: any perpendicular will do
        right = unit_vector(np.cross(forward, _any_perpendicular(forward)))
        assert right is not None  # the cross product of two orthogonal unit vectors
    up = np.cross(right, forward)
    return right, up, forward


def view_matrix(camera: Camera) -> FloatArray:
    """(4, 4) world -> camera for column vectors, vtkCamera's ViewTransformMatrix: the
    camera at the origin looking down −z with +y up."""
    right, up, forward = camera_frame(camera)
    pos = np.asarray(camera.position, dtype=np.float64)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, up, -forward
    m[:3, 3] = -(m[:3, :3] @ pos)
    return m


def projection_matrix(camera: Camera, aspect: float) -> FloatArray:
    """(4, 4) camera -> clip for column vectors, vtkCamera's
    `GetProjectionTransformMatrix(aspect, -1, 1)` (OpenGL NDC, z in [-1, 1])."""
    n, f = camera.near, camera.far
    cx, cy = camera.window_center
    m = np.zeros((4, 4))
    if camera.orthographic:
        h = camera.parallel_scale
        w = h * aspect
        xmin, xmax, ymin, ymax = (cx - 1) * w, (cx + 1) * w, (cy - 1) * h, (cy + 1) * h
        m[0, 0] = 2.0 / (xmax - xmin)
        m[1, 1] = 2.0 / (ymax - ymin)
        m[2, 2] = -2.0 / (f - n)
        m[0, 3] = -(xmax + xmin) / (xmax - xmin)
        m[1, 3] = -(ymax + ymin) / (ymax - ymin)
        m[2, 3] = -(f + n) / (f - n)
        m[3, 3] = 1.0
        return m
    h = n * math.tan(math.radians(camera.view_angle_deg) / 2.0)
    w = h * aspect
    xmin, xmax, ymin, ymax = (cx - 1) * w, (cx + 1) * w, (cy - 1) * h, (cy + 1) * h
    m[0, 0] = 2.0 * n / (xmax - xmin)
    m[1, 1] = 2.0 * n / (ymax - ymin)
    m[0, 2] = (xmax + xmin) / (xmax - xmin)
    m[1, 2] = (ymax + ymin) / (ymax - ymin)
    m[2, 2] = -(f + n) / (f - n)
    m[2, 3] = -2.0 * f * n / (f - n)
    m[3, 2] = -1.0
    return m


def project(camera: Camera, width: int, height: int, points: npt.ArrayLike) -> FloatArray:
    """Image coordinates of world points.

    Parameters
    ----------
    points : (n, 3) float

    Returns
    -------
    xyd : (n, 3) float64
        Columns: x in pixels from the left edge, y in pixels from the **top** edge (pixel
        (j, i) has its centre at (i + 0.5, j + 0.5)), and the depth along the view axis
        (positive in front of the camera). Points at depth <= 0 of a perspective camera
        get NaN image coordinates.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    v = view_matrix(camera)
    cam = p @ v[:3, :3].T + v[:3, 3]
    depth = -cam[:, 2]
    aspect = float(width) / float(height)
    cx, cy = camera.window_center
    out = np.zeros((p.shape[0], 3))
    if camera.orthographic:
        ndc_x = cam[:, 0] / (camera.parallel_scale * aspect) - cx
        ndc_y = cam[:, 1] / camera.parallel_scale - cy
    else:
        t = math.tan(math.radians(camera.view_angle_deg) / 2.0)
        front = depth > 0.0
        safe = np.where(front, depth, 1.0)
        ndc_x = np.where(front, cam[:, 0] / safe / (t * aspect) - cx, np.nan)
        ndc_y = np.where(front, cam[:, 1] / safe / t - cy, np.nan)
    out[:, 0] = (ndc_x + 1.0) * 0.5 * width
    out[:, 1] = (1.0 - ndc_y) * 0.5 * height
    out[:, 2] = depth
    return out


def pixel_rays(
    camera: Camera, width: int, height: int, rows: tuple[int, int] | None = None
) -> tuple[FloatArray, FloatArray]:
    """The ray through every pixel centre (of the image rows `rows[0] <= r < rows[1]` only,
    when given: the same numbers as those rows of the whole image's rays, bit for bit, as
    every value is computed per pixel; H is then `rows[1] - rows[0]`).

    Returns
    -------
    origins : (H, W, 3) float64
        The camera position (perspective: a read-only broadcast view) or the pixel's point
        on the plane through the camera position (orthographic).
    directions : (H, W, 3) float64
        Unit directions; row 0 is the top of the image.
    """
    right, up, forward = camera_frame(camera)
    aspect = float(width) / float(height)
    cx, cy = camera.window_center
    ndc_x = (np.arange(width, dtype=np.float64) + 0.5) / width * 2.0 - 1.0
    first, last = (0, height) if rows is None else rows
    ndc_y = 1.0 - (np.arange(first, last, dtype=np.float64) + 0.5) / height * 2.0
    pos = np.asarray(camera.position, dtype=np.float64)
    if camera.orthographic:
        sx = (ndc_x + cx) * camera.parallel_scale * aspect
        sy = (ndc_y + cy) * camera.parallel_scale
        origins = (
            pos[None, None, :]
            + sx[None, :, None] * right[None, None, :]
            + sy[:, None, None] * up[None, None, :]
        )
        directions = np.broadcast_to(forward, (last - first, width, 3)).copy()
        return origins, directions
    t = math.tan(math.radians(camera.view_angle_deg) / 2.0)
    sx = (ndc_x + cx) * t * aspect
    sy = (ndc_y + cy) * t
    # forward + sx·right + sy·up over |that| = sqrt(1 + sx² + sy²) (orthonormal frame).
    inv = 1.0 / np.sqrt(1.0 + sx[None, :] ** 2 + sy[:, None] ** 2)
    d = np.zeros((last - first, width, 3))
    for k in range(3):
        d[:, :, k] = (forward[k] + sx[None, :] * right[k] + sy[:, None] * up[k]) * inv
    return np.broadcast_to(pos, (last - first, width, 3)), d


def configure_vtk_camera(camera: Camera, vtk_camera: Any) -> None:
    """Set a `vtkCamera` to `camera` (position, focal point, view-up, angle or parallel
    scale, window centre, clipping range). No VTK import: the object is duck-typed."""
    vtk_camera.SetPosition(*camera.position)
    vtk_camera.SetFocalPoint(*camera.focal_point)
    vtk_camera.SetViewUp(*camera.view_up)
    vtk_camera.SetViewAngle(camera.view_angle_deg)
    vtk_camera.SetUseHorizontalViewAngle(0)
    vtk_camera.SetWindowCenter(*camera.window_center)
    vtk_camera.SetParallelProjection(1 if camera.orthographic else 0)
    vtk_camera.SetParallelScale(camera.parallel_scale)
    vtk_camera.SetClippingRange(camera.near, camera.far)
