"""UsdGeomCamera prims -> `CameraRecord` (projection, apertures, clipping, world matrix)."""

from __future__ import annotations

from pxr import Gf, Usd, UsdGeom

from usdlight.scene.extract.context import Context
from usdlight.scene.model import CameraRecord


def camera_from_prim(prim: Usd.Prim, ctx: Context) -> CameraRecord:
    """Read a UsdGeomCamera's projection parameters and world transform."""
    cam = UsdGeom.Camera(prim)
    t = ctx.time

    def get(attr: Usd.Attribute, default: float) -> float:
        v = attr.Get(t)
        return float(v) if v is not None else default

    clip = cam.GetClippingRangeAttr().Get(t) or Gf.Vec2f(1.0, 1e6)
    return CameraRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        world_matrix=ctx.world(prim),
        projection=str(cam.GetProjectionAttr().Get(t) or "perspective"),
        focal_length=get(cam.GetFocalLengthAttr(), 50.0),
        horizontal_aperture=get(cam.GetHorizontalApertureAttr(), 20.955),
        vertical_aperture=get(cam.GetVerticalApertureAttr(), 15.2908),
        horizontal_aperture_offset=get(cam.GetHorizontalApertureOffsetAttr(), 0.0),
        vertical_aperture_offset=get(cam.GetVerticalApertureOffsetAttr(), 0.0),
        clipping_range=(float(clip[0]), float(clip[1])),
    )
