"""Scene -> normalized lights and materials: the model the renderer uses.

Wires the pure normalizers to the readers they need (textures through OpenImageIO, colours
through OpenColorIO). Results are memoized for the last scene seen, so the lint rules that
read lights or materials, and `normalize`, compute them once per stage.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any, TypeVar

from usdlight.scene.lights import RGB, LightNormalization, normalize_scene_lights
from usdlight.scene.materials import SceneMaterials, TextureSample, normalize_scene_materials
from usdlight.scene.mesh_checks import MeshChecks
from usdlight.scene.model import MeshRecord, Scene

T = TypeVar("T")
_memo = threading.local()


def _memoized(kind: str, scene: Scene, compute: Callable[[Scene], T]) -> T:
    """`compute(scene)`, reused while `scene` is the last scene asked about (per thread).

    Identity, not equality, is the key. The scene is held weakly and its entry dropped when
    it dies: a memo that kept the last scene alive would keep its mesh arrays alive past the
    stage's closing, and USD copies every array still viewing a `.usdc` file it closes
    (0.3-0.5 s for a 4M-triangle mesh, measured).
    """
    slot: dict[str, tuple[weakref.ref[Scene], Any]] = getattr(_memo, "slot", None) or {}
    _memo.slot = slot
    held = slot.get(kind)
    if held is not None and held[0]() is scene:
        return held[1]  # type: ignore[no-any-return]
    value = compute(scene)

    def drop(ref: weakref.ref[Scene]) -> None:
        if slot.get(kind, (None,))[0] is ref:
            del slot[kind]

    slot[kind] = (weakref.ref(scene, drop), value)
    return value


def read_texture_mean(path: str, weighting: str) -> RGB | None:
    """Mean RGB of a light's texture, linearized (`auto`) into Rec.709, or None if unreadable."""
    from usdlight.textures import TextureError, texture_stats

    try:
        return texture_stats(path, weighting, source_color_space="auto").mean_rgb
    except TextureError:
        return None


def normalized_lights(scene: Scene) -> tuple[LightNormalization, ...]:
    """Every light prim of the scene normalized (docs/model.md §3), sorted by path."""
    return _memoized("lights", scene, lambda s: normalize_scene_lights(s, read_texture_mean))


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


def _materials(scene: Scene) -> SceneMaterials:
    # OpenImageIO and OpenColorIO are imported when a texture or a colour conversion is
    # needed (about 30 ms of a lint's start-up otherwise)
    target = rendering_space(scene)

    def read(path: str, space: str) -> TextureSample | str:
        from usdlight.textures import TextureError, texture_stats

        try:
            stats = texture_stats(path, source_color_space=space, rendering_space=target)
        except (TextureError, ValueError) as exc:  # ColorSpaceError is a ValueError
            return " ".join(str(exc).split())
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


def normalized_materials(scene: Scene) -> SceneMaterials:
    """Every material normalized (docs/model.md §4) and every mesh's material resolved."""
    return _memoized("materials", scene, _materials)


def checked_meshes(scene: Scene) -> tuple[MeshChecks, ...]:
    """Every mesh's GEO facts (`scene.mesh_checks.check_mesh`), sorted by path."""
    from usdlight.scene.mesh_checks import check_mesh

    return _memoized(
        "meshes", scene, lambda s: tuple(check_mesh(m) for m in sorted(s.meshes, key=_path))
    )


def _path(mesh: MeshRecord) -> str:
    return mesh.path
