"""Scene -> normalized lights (and, as they land, materials): the model the renderer uses.

Wires the pure normalizers to the readers they need (textures through OpenImageIO).
"""

from __future__ import annotations

from usdlight.scene.lights import RGB, LightNormalization, normalize_scene_lights
from usdlight.scene.model import Scene


def read_texture_mean(path: str, weighting: str) -> RGB | None:
    """Mean RGB of a texture file, or None when it cannot be read.

    Textures inside a package (`asset.usdz[tex.png]`) are not read yet: None.
    """
    from usdlight.textures import TextureError, texture_stats

    if "[" in path:
        return None
    try:
        return texture_stats(path, weighting).mean_rgb
    except TextureError:
        return None


def normalized_lights(scene: Scene) -> tuple[LightNormalization, ...]:
    """Every light prim of the scene normalized (MODEL.md §3), sorted by path."""
    return normalize_scene_lights(scene, read_texture_mean)
