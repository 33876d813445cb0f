"""The reference image: MODEL.md §5 evaluated exactly, in float64, at every pixel centre.

`render_reference` = the exact G-buffer (`render.gbuffer`: VTK decides which triangle each
pixel sees, numpy intersects the pixel's ray with it) + `shading.model.shade` at the hit
points. Linear radiance in the stage's rendering colour space, background 0, no clamping.
Every fast path (VTK flat / Gouraud / Phong) is measured against this image.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from usdlight.render.camera import camera_frame
from usdlight.render.gbuffer import gbuffer
from usdlight.scene.arrays import BoolArray, FloatArray
from usdlight.shading.model import Specular, bad_normal_mask, shade_material
from usdlight.shading.scene import RenderScene

__all__ = ["render_reference"]


def render_reference(
    rs: RenderScene, *, specular: Specular = "phong", energy_normalized: bool = True
) -> tuple[FloatArray, BoolArray, dict[str, Any]]:
    """Render `rs` with the reference evaluation.

    Parameters
    ----------
    rs : the scene (its camera, width and height are used).
    specular : "phong" `(R·e)^p` or "blinn" `(n·h)^p_blinn`.
    energy_normalized : MODEL.md §4's `(p+2)/2` / `(p_blinn+8)/8` on `k_s` (default), or the
        lecture-exact evaluation.

    Returns
    -------
    image : (H, W, 3) float64
        Linear RGB; 0 where no surface is seen. Row 0 is the top of the image.
    covered : (H, W) bool
        Pixels that see a surface.
    report : dict
        JSON-ready facts: counts of covered, back-facing and normal-less pixels (and the
        meshes those belong to), pixels dropped on grazing rays, excluded meshes, the
        materials whose opacity is ignored, and the seconds spent.
    """
    t0 = time.perf_counter()
    g = gbuffer(rs)
    t1 = time.perf_counter()
    h, w = rs.height, rs.width
    image = np.zeros((h, w, 3), dtype=np.float64)
    cov = g.covered
    positions = g.position[cov]
    normals = g.normal[cov]
    mesh_idx = g.mesh[cov]
    mat_idx = g.material[cov]
    cam = rs.camera
    if cam.orthographic:
        _, _, forward = camera_frame(cam)
        eye: Any = -forward
    else:
        eye = np.asarray(cam.position, dtype=np.float64)
    paths = None
    if any(light.light_link is not None for light in rs.lights) and rs.meshes:
        names = np.array([m.path for m in rs.meshes], dtype=object)
        paths = names[mesh_idx]
    if positions.shape[0]:
        image[cov] = shade_material(
            positions,
            normals,
            eye,
            rs.materials,
            mat_idx,
            rs.lights,
            rs.ambient,
            specular=specular,
            energy_normalized=energy_normalized,
            eye_is_direction=cam.orthographic,
            mesh_paths=paths,
        )
    t2 = time.perf_counter()
    bad = bad_normal_mask(normals)
    bad_meshes = sorted({rs.meshes[int(k)].path for k in np.unique(mesh_idx[bad])})
    used = np.unique(mat_idx)
    translucent = sorted(
        rs.materials[int(k)].name for k in used if rs.materials[int(k)].opacity < 1.0
    )
    report: dict[str, Any] = {
        "mode": "reference",
        "specular": specular,
        "energy_normalized": energy_normalized,
        "stage": rs.stage,
        "camera": cam.source,
        "size": [w, h],
        "meshes": len(rs.meshes),
        "triangles": int(sum(m.n_triangles for m in rs.meshes)),
        "lights": len(rs.lights),
        "covered_pixels": int(np.count_nonzero(cov)),
        "back_facing_pixels": int(np.count_nonzero(g.back_facing)),
        "no_normal_pixels": int(np.count_nonzero(bad)),
        "no_normal_meshes": bad_meshes,
        "grazing_pixels_dropped": g.dropped,
        "excluded": list(rs.excluded),
        "opacity_ignored": translucent,
        "seconds": {"gbuffer": t1 - t0, "shade": t2 - t1, "total": t2 - t0},
    }
    return image, cov, report
