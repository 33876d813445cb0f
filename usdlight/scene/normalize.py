"""Scene -> normalized lights and materials: the model the renderer uses.

Wires the pure normalizers to the readers they need (textures through OpenImageIO, colours
through OpenColorIO). Plain computations: each call computes afresh. A caller that needs a
value more than once holds a `usdlight.analysis.Analysis`, which computes each once.
"""

from __future__ import annotations

from usdlight.scene.lights import RGB, LightNormalization, normalize_scene_lights
from usdlight.scene.materials import SceneMaterials, TextureSample, normalize_scene_materials
from usdlight.scene.mesh_checks import MeshChecks
from usdlight.scene.model import MeshRecord, Scene
from usdlight.wording import one_line


def read_texture_mean(path: str, weighting: str) -> RGB | None:
    """Mean RGB of a light's texture, linearized (`auto`) into Rec.709, or None if unreadable."""
    from usdlight.textures import TextureError, texture_stats

    try:
        return texture_stats(path, weighting, source_color_space="auto").mean_rgb
    except TextureError:
        return None


def normalized_lights(scene: Scene) -> tuple[LightNormalization, ...]:
    """Every light prim of the scene normalized (docs/model.md §3), sorted by path."""
    return normalize_scene_lights(scene, read_texture_mean)


def rendering_space(scene: Scene) -> str:
    """The stage's rendering colour space (its default prim's colorSpace), else Rec.709."""
    from usdlight.color import DEFAULT_RENDERING_SPACE, ColorSpaceError, canonical_space

    name = scene.stage.meta.color_space
    if not name:
        return DEFAULT_RENDERING_SPACE
    try:
        canonical_space(name)
    except ColorSpaceError:
        return DEFAULT_RENDERING_SPACE
    return name


def normalized_materials(scene: Scene, target_space: str | None = None) -> SceneMaterials:
    """Every material normalized (docs/model.md §4) and every mesh's material resolved, in
    the rendering colour space `target_space` (None: `rendering_space(scene)`)."""
    # OpenImageIO and OpenColorIO are imported only when a texture or a colour conversion
    # is needed: most lints need neither, and their import is a noticeable part of start-up
    target = rendering_space(scene) if target_space is None else target_space

    def read(path: str, space: str) -> TextureSample | str:
        from usdlight.textures import TextureError, texture_stats

        try:
            stats = texture_stats(path, source_color_space=space, rendering_space=target)
        except (TextureError, ValueError) as exc:  # ColorSpaceError is a ValueError
            return one_line(str(exc))
        if not all(v == v for v in stats.mean_rgb):  # no finite texel at all
            return f"texture {path} has no finite texel"
        return TextureSample(
            mean_rgb=stats.mean_rgb,
            mean_alpha=stats.mean_alpha,
            width=stats.width,
            height=stats.height,
            format=stats.format,
            color_space=stats.source_color_space or "Raw",
        )

    def to_rendering(rgb: RGB, space: str) -> RGB:
        if space == target:  # what convert_rgb gives for one space
            return (float(rgb[0]), float(rgb[1]), float(rgb[2]))
        from usdlight.color import ColorSpaceError, convert_rgb

        try:
            return convert_rgb(rgb, space, target)
        except ColorSpaceError:
            return rgb  # an unknown space name: the value is used as authored

    return normalize_scene_materials(scene, read, to_rendering, target)


def checked_meshes(scene: Scene) -> tuple[MeshChecks, ...]:
    """Every mesh's GEO facts (`scene.mesh_checks.check_meshes`: small ones a batch at a time),
    sorted by path."""
    from usdlight.scene.mesh_checks import check_meshes

    return check_meshes(sorted(scene.meshes, key=_path))


def _path(mesh: MeshRecord) -> str:
    return mesh.path
