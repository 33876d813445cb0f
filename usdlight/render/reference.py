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
from usdlight.render.gbuffer import BAND_PIXELS, GBuffer, gbuffer_bands, triangle_starts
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
    if g.local_triangle is not None:
        return g.local_triangle
    starts = triangle_starts(rs.meshes)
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
    band_pixels: int = BAND_PIXELS,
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
    band_pixels : the G-buffer and the shading go band by band of about this many pixels
        (`gbuffer.BAND_PIXELS`); every pixel is shaded alone, so the image is the same, bit
        for bit, whatever the bands.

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
    h, w = rs.height, rs.width
    cam = rs.camera
    if cam.orthographic:
        _, _, forward = camera_frame(cam)
        eye: Any = -forward
    else:
        eye = np.asarray(cam.position, dtype=np.float64)
    names = None
    if any(light.light_link is not None for light in rs.lights) and rs.meshes:
        names = np.array([m.path for m in rs.meshes], dtype=object)
    textured = textures and rs.textured
    evaluated = scene_needs(rs, specular) if needs is None else needs
    cache = None
    if textured:
        shared = texture_cache is not None and texture_cache.rendering_space == rs.rendering_space
        cache = texture_cache if shared else TextureCache(rs.rendering_space)
    mean_image = np.zeros((h, w, 3)) if textured and measure_mean else None
    image = np.zeros((h, w, 3), dtype=np.float64)
    covered = np.zeros((h, w), dtype=np.bool_)
    counts = {"back": 0, "bad": 0, "dropped": 0}
    bad_mesh: set[int] = set()
    used: set[int] = set()
    notes: set[str] = set()
    seconds = {"gbuffer": 0.0, "shade": 0.0, "mean_image": 0.0}

    def shaded(x: FloatArray, n: FloatArray, terms: MaterialArrays, paths: Any) -> FloatArray:
        """The points `x` (normals `n`, of the meshes `paths`) shaded with the terms `terms`."""
        return shade(
            x,
            n,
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

    bands = gbuffer_bands(rs, band_pixels=band_pixels)
    while True:
        t_band = time.perf_counter()
        g = next(bands, None)
        seconds["gbuffer"] += time.perf_counter() - t_band
        if g is None:
            break
        t_shade = time.perf_counter()
        rows = slice(g.row0, g.row0 + g.height)
        cov = g.covered
        covered[rows] = cov
        positions = g.position[cov]
        normals = g.normal[cov]
        mesh_idx = g.mesh[cov]
        mat_idx = g.material[cov]
        paths = None if names is None else names[mesh_idx]
        arrays, band_notes = material_arrays(
            rs.materials,
            mat_idx,
            rs.meshes,
            mesh_idx,
            pixel_triangles(rs, g)[cov] if cache is not None else [],  # where textures are read
            g.barycentric[cov] if cache is not None else None,
            cache,
            evaluated,
        )
        notes.update(band_notes)

        if positions.shape[0]:
            image[rows][cov] = shaded(positions, normals, arrays, paths)
        t_mean = time.perf_counter()
        seconds["shade"] += t_mean - t_shade
        if mean_image is not None and positions.shape[0]:
            means, _ = material_arrays(
                rs.materials, mat_idx, rs.meshes, mesh_idx, [], None, None, evaluated
            )
            mean_image[rows][cov] = shaded(positions, normals, means, paths)
        seconds["mean_image"] += time.perf_counter() - t_mean
        bad = bad_normal_mask(normals)
        counts["back"] += int(np.count_nonzero(g.back_facing))
        counts["bad"] += int(np.count_nonzero(bad))
        counts["dropped"] += g.dropped
        bad_mesh.update(int(k) for k in np.unique(mesh_idx[bad]))
        used.update(int(k) for k in np.unique(mat_idx))
        del g, positions, normals, arrays
    cost = None
    kept: FloatArray | None = None
    t_cost = time.perf_counter()
    if mean_image is not None:
        cost = mean_cost(image, mean_image, covered)
        if keep_mean_image:
            kept = mean_image
        del mean_image
    t2 = time.perf_counter()
    seconds["mean_image"] += t2 - t_cost
    translucent = sorted(
        rs.materials[k].name for k in sorted(used) if rs.materials[k].opacity < 1.0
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
        "covered_pixels": int(np.count_nonzero(covered)),
        "back_facing_pixels": counts["back"],
        "no_normal_pixels": counts["bad"],
        "no_normal_meshes": sorted({rs.meshes[k].path for k in bad_mesh}),
        "grazing_pixels_dropped": counts["dropped"],
        "excluded": list(rs.excluded),
        "opacity_ignored": translucent,
        "texture_notes": sorted(notes),
        "seconds": {"gbuffer": seconds["gbuffer"], "shade": seconds["shade"], "total": t2 - t0},
    }
    if cost is not None:
        report["texture_mean_cost"] = cost
        report["seconds"]["mean_image"] = seconds["mean_image"]
        if kept is not None:
            report["mean_image"] = kept
    return image, covered, report
