"""The reference image: docs/model.md §5 evaluated exactly, in float64, at every pixel centre.

`render_reference` = the exact G-buffer (`render.gbuffer`: VTK decides which triangle each
pixel sees, numpy intersects the pixel's ray with it) + `shading.model.shade` at the hit
points. Linear radiance in the stage's rendering colour space, background 0, no clamping.
Every fast path (VTK flat / Gouraud / Phong) is measured against this image.

Textured terms (`ShadingMaterial.textures`) are looked up at every pixel through
`shading.texturing`: the pixel's texture coordinates interpolate its triangle's corners with
the G-buffer's barycentrics, and a textured roughness gives `p` / `p_blinn` per pixel. On a
textured scene the same G-buffer is shaded a second time with every term at its texture's
mean (what `normalize` reports), and `report["texture_mean_cost"]` says how far that image is
from the textured one (`mean_cost`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from usdlight.render.camera import camera_frame
from usdlight.render.gbuffer import GBuffer, gbuffer
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.shading.model import (
    MaterialArrays,
    ShadingNeeds,
    Specular,
    bad_normal_mask,
    scene_needs,
    shade,
)
from usdlight.shading.scene import RenderScene
from usdlight.shading.texturing import TextureCache, material_arrays

__all__ = ["LSB", "mean_cost", "mean_cost_note", "render_reference"]

LSB = 1.0 / 255.0
"""One 8-bit level of a linear value in [0, 1]: the unit of every agreement figure."""


def mean_cost(textured: FloatArray, mean: FloatArray, covered: BoolArray) -> dict[str, float]:
    """How far the mean-colour image is from the textured one, on `covered` pixels.

    Both linear (H, W, 3). Values are clipped to [0, 1] and rounded to 8 bits, as the
    previews' agreement is measured. Returns the share of pixels whose every channel is
    within 1 LSB, the worst difference in LSB, the RMSE (linear, unclipped, over every
    channel of the covered pixels) and the pixel count."""
    cov = np.asarray(covered, dtype=np.bool_)
    n = int(np.count_nonzero(cov))
    if n == 0:
        return {"within_1_lsb": 1.0, "worst_lsb": 0.0, "rmse": 0.0, "pixels": 0.0}
    a = np.asarray(textured, dtype=np.float64)[cov]
    b = np.asarray(mean, dtype=np.float64)[cov]
    a8 = np.rint(np.clip(a, 0.0, 1.0) / LSB)
    b8 = np.rint(np.clip(b, 0.0, 1.0) / LSB)
    diff = np.abs(a8 - b8).max(axis=1)
    return {
        "within_1_lsb": float(np.mean(diff <= 1.0)),
        "worst_lsb": float(diff.max()),
        "rmse": float(np.sqrt(np.mean((a - b) ** 2))),
        "pixels": float(n),
    }


def mean_cost_note(cost: dict[str, float], exposure_ev: float | None = None) -> str:
    """One line for the render summary: what reading the textures as their means costs
    (`exposure_ev`: the EV both images were exposed by before `mean_cost`, if any)."""
    where = "linear" if exposure_ev is None else f"linear, exposed {exposure_ev:+.2f} EV"
    return (
        f"textures read as their means (normalize's numbers): {cost['within_1_lsb'] * 100:.2f} % "
        f"of covered pixels within 1 LSB of the textured reference, worst {cost['worst_lsb']:.0f} "
        f"LSB, RMSE {cost['rmse']:.4g} ({where})"
    )


def pixel_triangles(rs: RenderScene, g: GBuffer) -> IntArray:
    """(H, W) each covered pixel's triangle within its mesh (-1 elsewhere)."""
    starts = np.zeros(len(rs.meshes) + 1, dtype=np.int64)
    starts[1:] = np.cumsum([m.n_triangles for m in rs.meshes])
    local: IntArray = np.where(g.triangle >= 0, g.triangle - starts[np.maximum(g.mesh, 0)], -1)
    return local


def render_reference(
    rs: RenderScene,
    *,
    specular: Specular = "phong",
    energy_normalized: bool = True,
    textures: bool = True,
    measure_mean: bool = True,
    keep_mean_image: bool = False,
    texture_cache: TextureCache | None = None,
    needs: ShadingNeeds | None = None,
) -> tuple[FloatArray, BoolArray, dict[str, Any]]:
    """Render `rs` with the reference evaluation.

    Parameters
    ----------
    rs : the scene (its camera, width and height are used).
    specular : "phong" `(R·e)^p` or "blinn" `(n·h)^p_blinn`.
    energy_normalized : docs/model.md §4's `(p+2)/2` / `(p_blinn+8)/8` on `k_s` (default), or the
        lecture-exact evaluation.
    textures : look textured terms up per pixel (default); False draws every term at its
        texture's mean.
    measure_mean : on a textured scene (with `textures`), also shade the mean-colour image
        and put `mean_cost`'s figures in `report["texture_mean_cost"]`.
    texture_cache : textures already read (shared by the renders of one run, when it reads
        into `rs.rendering_space`); None reads them.
    keep_mean_image : also return that image as `report["mean_image"]` ((H, W, 3) float64,
        not JSON: pop it), to measure the cost again after an exposure.
    needs : the parts of the model evaluated; None: what the scene uses (`scene_needs`),
        `ShadingNeeds.general(specular)` forces every part (the same image).

    Returns
    -------
    image : (H, W, 3) float64
        Linear RGB; 0 where no surface is seen. Row 0 is the top of the image.
    covered : (H, W) bool
        Pixels that see a surface.
    report : dict
        JSON-ready facts: counts of covered, back-facing and normal-less pixels (and the
        meshes those belong to), pixels dropped on grazing rays, excluded meshes, the
        materials whose opacity is ignored, texture notes (`texture_notes`: meshes without
        the texture coordinates a texture needs, unreadable textures), the mean-colour
        figures (`texture_mean_cost`, textured scenes) and the seconds spent.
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
    textured = textures and rs.textured
    evaluated = scene_needs(rs, specular) if needs is None else needs
    cache = None
    if textured:
        shared = texture_cache is not None and texture_cache.rendering_space == rs.rendering_space
        cache = texture_cache if shared else TextureCache(rs.rendering_space)
    arrays, notes = material_arrays(
        rs.materials,
        mat_idx,
        rs.meshes,
        mesh_idx,
        pixel_triangles(rs, g)[cov] if cache is not None else [],  # where textures are read
        g.barycentric[cov] if cache is not None else None,
        cache,
        evaluated,
    )

    def shaded(terms: MaterialArrays) -> FloatArray:
        """The covered pixels shaded with the material terms `terms`."""
        return shade(
            positions,
            normals,
            eye,
            terms,
            rs.lights,
            rs.ambient,
            specular=specular,
            energy_normalized=energy_normalized,
            eye_is_direction=cam.orthographic,
            mesh_paths=paths,
            needs=evaluated,
        )

    if positions.shape[0]:
        image[cov] = shaded(arrays)
    cost = None
    kept: FloatArray | None = None
    t_mean = time.perf_counter()
    if textured and measure_mean:
        mean_image = np.zeros_like(image)
        if positions.shape[0]:
            means, _ = material_arrays(
                rs.materials, mat_idx, rs.meshes, mesh_idx, [], None, None, evaluated
            )
            mean_image[cov] = shaded(means)
        cost = mean_cost(image, mean_image, cov)
        if keep_mean_image:
            kept = mean_image
        del mean_image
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
        "texture_notes": notes,
        "seconds": {"gbuffer": t1 - t0, "shade": t_mean - t1, "total": t2 - t0},
    }
    if cost is not None:
        report["texture_mean_cost"] = cost
        report["seconds"]["mean_image"] = t2 - t_mean
        if kept is not None:
            report["mean_image"] = kept
    return image, cov, report
