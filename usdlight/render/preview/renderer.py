"""The preview renderer: an off-screen VTK window that draws a RenderScene in one mode.

`PreviewRenderer.render` (and `render_preview`, one render in a fresh window) gathers the
scene's triangles (`usdlight.render.preview.triangles`), picks the route (see the package
docs) and builds its actors: unlit actors of float64 colours for ``flat`` and ``gouraud``
(`preview.colours`), stock VTK lights and properties for ``phong-vtk`` when
`vtk_light_losses` finds nothing they cannot say (`preview.stock`), or the GLSL of
`preview.glsl` in shader actors for ``phong-shader``, in passes of `SHADER_MAX_LIGHTS`
lights. It then draws them into a Float32 framebuffer (by default; RGBA8 on request) and
reads the image back.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from types import TracebackType
from typing import Any, Final, Literal

import numpy as np

from usdlight.render.backend import load_vtk, numpy_support
from usdlight.render.camera import configure_vtk_camera
from usdlight.render.preview.colours import cache_for, flat, gouraud_patch
from usdlight.render.preview.glsl import STRIDE, fragment_lighting, light_table, textured_terms
from usdlight.render.preview.stock import stock_actor, stock_lights, vtk_light_losses
from usdlight.render.preview.triangles import (
    DrawnLight,
    Gathered,
    Patch,
    SpecularLobe,
    Triangles,
    View,
    drawable_lights,
    gather,
    groups,
    has_links,
    patch,
    view_of,
)
from usdlight.render.preview.vtk_objects import (
    download_float,
    material_terms,
    materials_actor,
    shader_actor,
    unlit_actor,
)
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.shading.model import light_illuminates, scene_needs
from usdlight.shading.scene import RenderScene
from usdlight.shading.texturing import TextureCache

__all__ = [
    "MERGE_MIN_ACTORS",
    "MODES",
    "SHADER_MAX_LIGHTS",
    "VTK_STOCK_MAX_LIGHTS",
    "Mode",
    "PhongRoute",
    "PreviewRenderer",
    "render_preview",
]

Mode = Literal["flat", "gouraud", "phong"]
PhongRoute = Literal["auto", "vtk", "shader"]

MODES: tuple[Mode, ...] = ("flat", "gouraud", "phong")

VTK_STOCK_MAX_LIGHTS: Final = 8
"""``auto`` uses stock lights only up to this many: VTK unrolls its shader per light and
llvmpipe's compile time grows steeply with the number of lights, while the replacement
loops over a uniform light table and compiles once, whatever the count."""
MERGE_MIN_ACTORS: Final = 32
"""From this many per-material actors on, route ``phong-shader`` draws them as one actor
with the materials' terms per vertex (`materials_actor`). Each actor costs a few
milliseconds to build and draw (its polydata, mapper, shader bindings), so a scene of
1,000 materials spends seconds on them, while a few dozen cost a fraction of the frame: below
this count the actors stay one per material, their terms uniforms (llvmpipe compiles a
uniform's and a varying's arithmetic apart, so the colours differ in float32's last bits)."""
SHADER_MAX_LIGHTS: Final = 256
"""Lights per shader pass. The light table is a uniform array of 20 floats per light and
llvmpipe's default uniform block holds ~20k floats (1024 lights fail to link); more lights
are drawn in passes of this many into a Float32 buffer and summed in float64."""


class PreviewRenderer:
    """An off-screen VTK window reused across renders (creating a window and its OpenGL
    context costs more than drawing a small scene in it).

    ``with PreviewRenderer() as r: image, coverage, info = r.render(rs, "phong")``. Each
    render builds its own vtkRenderer, actors and lights; compiled shader programs stay
    cached in the window, so a second render of the same kind of scene is warm. One thread
    at a time."""

    def __init__(self) -> None:
        self._window: Any = None
        self._gathered: tuple[RenderScene, Gathered] | None = None
        """The last scene rendered and its gathered triangles (the next mode reuses them)."""
        self._last: tuple[list[list[Any]], list[Any], RenderScene, bool, str] | None = None
        """The last render's passes of actors, stock lights, scene, buffer and route."""

    def __enter__(self) -> PreviewRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def forget(self) -> None:
        """Drop the last scene's triangles and actors (the window and its compiled shader
        programs stay): what a batch does between stages."""
        self._gathered = self._last = None

    def close(self) -> None:
        """Release the window and its OpenGL context (and the last scene's data)."""
        self.forget()
        if self._window is not None:
            self._window.Finalize()
            self._window = None

    def open(self) -> float:
        """Create the window and its context now; returns the seconds it took (0 if open)."""
        if self._window is not None:
            return 0.0
        t0 = time.perf_counter()
        vtk = load_vtk()
        window = vtk.vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.SetMultiSamples(0)
        window.SetAlphaBitPlanes(1)
        window.SetBorders(0)
        window.SetSize(1, 1)
        window.Initialize()
        self._window = window
        return time.perf_counter() - t0

    def render(
        self,
        rs: RenderScene,
        mode: Mode,
        *,
        specular: SpecularLobe = "phong",
        energy_normalized: bool = True,
        float_output: bool = True,
        phong_route: PhongRoute = "auto",
        textures: bool = True,
        texture_cache: TextureCache | None = None,
    ) -> tuple[FloatArray, BoolArray, dict[str, Any]]:
        """See `render_preview`."""
        if mode not in MODES:
            raise ValueError(f"unknown shading mode {mode!r}; expected one of {MODES}")
        if specular not in ("phong", "blinn"):
            raise ValueError(f"unknown specular lobe {specular!r}; expected 'phong' or 'blinn'")
        if phong_route not in ("auto", "vtk", "shader"):
            raise ValueError(f"unknown phong route {phong_route!r}")
        width, height = int(rs.width), int(rs.height)
        if width < 1 or height < 1:
            raise ValueError(f"the image must be at least 1x1, not {width}x{height}")
        t0 = time.perf_counter()
        gathered = self._gather(rs)
        tris, materials, notes = gathered
        view = view_of(rs.camera)
        lights = drawable_lights(rs.lights)
        timings: dict[str, float] = {}
        info: dict[str, Any] = {
            "mode": mode,
            "route": mode,
            "specular": specular,
            "energy_normalized": energy_normalized,
            "float_output": float_output,
            "size": (width, height),
            "triangles": tris.count,
            "lights": len(lights),
            "losses": list(notes),
            "timings": timings,
        }
        if any(m.opacity < 1.0 for m in materials):
            info["losses"].append("opacity below 1 is drawn opaque")
        cache = cache_for(rs, textures, texture_cache)
        texture_notes: list[str] = []
        used = set(tris.used_materials)
        textured = cache is not None and any(materials[i].textures for i in used)
        if tris.count == 0:
            info["route"] = "empty"
            timings["total"] = time.perf_counter() - t0
            return np.zeros((height, width, 3)), np.zeros((height, width), bool), info

        actors: list[Any] = []
        vtk_lights: list[Any] = []
        passes: list[list[Any]] = []
        if mode == "flat":
            colours = flat(rs, gathered, specular, energy_normalized, cache, texture_notes)
            # one colour per triangle through a flat varying: three points of its own each
            flat_patch = patch(tris, np.arange(tris.count), unrolled=True)
            corners = np.repeat(colours.astype(np.float32), 3, axis=0)  # as VTK reads them
            actors.append(unlit_actor(_points(tris, flat_patch), None, corners, flat=True))
        elif mode == "gouraud":
            shared, colours = gouraud_patch(
                rs, gathered, specular, energy_normalized, cache, texture_notes
            )
            actors.append(unlit_actor(_points(tris, shared), _cells(shared), colours, flat=False))
        else:
            losses = vtk_light_losses(
                rs, specular=specular, energy_normalized=energy_normalized, gathered=gathered
            )
            info["vtk_light_losses"] = losses
            few = len(lights) <= VTK_STOCK_MAX_LIGHTS
            stock_ok = not losses and few and not textured
            if phong_route == "vtk" or (phong_route == "auto" and stock_ok):
                info["route"] = "phong-vtk"
                info["losses"].extend(losses)
                if textured:
                    info["losses"].append(
                        "textures drawn as their means (stock vtkLight/vtkProperty cannot look "
                        "them up)"
                    )
                vtk_lights = stock_lights(lights)
                actors = _stock_actors(rs, gathered, energy_normalized, lit=bool(vtk_lights))
            else:
                info["route"] = "phong-shader"
                passes = _shader_passes(
                    rs, gathered, lights, view, specular, energy_normalized, cache, texture_notes
                )
                info["passes"] = len(passes)
        info["texture_notes"] = sorted(set(texture_notes))
        info["losses"].extend(info["texture_notes"])
        t1 = time.perf_counter()
        timings["prepare"] = t1 - t0

        timings["window"] = self.open()
        if not passes:
            passes = [actors]
        timings["setup"] = timings["render"] = timings["readback"] = 0.0
        self._last = (passes, vtk_lights, rs, float_output, str(info["route"]))
        rgba = self._frame(timings)
        t3 = time.perf_counter()
        rgba = rgba[::-1]
        image = np.ascontiguousarray(rgba[..., :3], dtype=np.float64)  # one copy, flipped
        coverage = np.ascontiguousarray(rgba[..., 3] > 0.0)
        timings["readback"] += time.perf_counter() - t3
        timings["total"] = time.perf_counter() - t0
        return image, coverage, info

    def _frame(self, timings: dict[str, float]) -> FloatArray:
        """The last render's passes drawn: (H, W, 4), rows bottom-up."""
        assert self._last is not None
        passes, vtk_lights, rs, float_output, route = self._last
        if len(passes) == 1:
            return self._draw(passes[0], vtk_lights, rs, float_output, route, timings)
        # light batches: sum the float passes; RGBA8 output rounds the sum as GL would
        rgba = np.zeros((int(rs.height), int(rs.width), 4))
        for pass_actors in passes:
            layer = self._draw(pass_actors, [], rs, True, route, timings)
            rgba[..., :3] += layer[..., :3]
            rgba[..., 3] = np.maximum(rgba[..., 3], layer[..., 3])
        if not float_output:
            rgba[..., :3] = np.round(np.clip(rgba[..., :3], 0.0, 1.0) * 255.0) / 255.0
        return rgba

    def _gather(self, rs: RenderScene) -> Gathered:
        """`gather(rs)`, once per scene: the modes of one scene drawn in turn share it."""
        if self._gathered is None or self._gathered[0] is not rs:
            self._gathered = (rs, gather(rs))
        return self._gathered[1]

    def _draw(
        self,
        actors: Sequence[Any],
        vtk_lights: Sequence[Any],
        rs: RenderScene,
        float_output: bool,
        route: str,
        timings: dict[str, float],
    ) -> FloatArray:
        """One frame of `actors` (and stock lights) -> (H, W, 4) float32 (the Float32
        buffer as read) or float64 (RGBA8 / 255), rows bottom-up."""
        vtk = load_vtk()
        t0 = time.perf_counter()
        width, height = int(rs.width), int(rs.height)
        window = self._window
        renderer = vtk.vtkRenderer()
        renderer.SetBackground(0.0, 0.0, 0.0)
        renderer.SetBackgroundAlpha(0.0)
        renderer.AutomaticLightCreationOff()
        renderer.SetUseFXAA(False)
        for lt in vtk_lights:
            renderer.AddLight(lt)
        errors: list[str] = []

        def on_error(caller: Any, event: str, *args: Any) -> None:
            errors.append(f"{caller.GetClassName()}: {event}")

        for actor in actors:
            actor.GetMapper().AddObserver("ErrorEvent", on_error)
            renderer.AddActor(actor)
        camera = vtk.vtkCamera()
        configure_vtk_camera(rs.camera, camera)
        renderer.SetActiveCamera(camera)
        fb_pass = None
        if float_output:
            fb_pass = vtk.vtkFramebufferPass()
            fb_pass.SetColorFormat(vtk.vtkTextureObject.Float32)
            fb_pass.SetDelegatePass(vtk.vtkRenderStepsPass())
            renderer.SetPass(fb_pass)
        window.AddRenderer(renderer)
        window.SetSize(width, height)
        t1 = time.perf_counter()
        timings["setup"] += t1 - t0
        try:
            window.Render()
            if errors:
                raise RuntimeError(
                    f"VTK could not draw the {route} preview ({errors[0]}); "
                    "the shader log is on stderr"
                )
            t2 = time.perf_counter()
            timings["render"] += t2 - t1
            if fb_pass is not None:
                rgba = download_float(vtk, fb_pass, width, height)
            else:
                vtk_to_numpy = numpy_support().vtk_to_numpy
                buf = vtk.vtkUnsignedCharArray()
                window.GetRGBACharPixelData(0, 0, width - 1, height - 1, 0, buf)
                rgba = vtk_to_numpy(buf).reshape(height, width, 4).astype(np.float64) / 255.0
        finally:
            if fb_pass is not None:
                fb_pass.ReleaseGraphicsResources(window)
            window.RemoveRenderer(renderer)
        timings["readback"] += time.perf_counter() - t2
        return rgba


def render_preview(
    rs: RenderScene,
    mode: Mode,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    float_output: bool = True,
    phong_route: PhongRoute = "auto",
    textures: bool = True,
    texture_cache: TextureCache | None = None,
) -> tuple[FloatArray, BoolArray, dict[str, Any]]:
    """Draw `rs` off-screen with VTK at ``rs.width`` x ``rs.height`` in a fresh window.

    Parameters
    ----------
    rs : RenderScene
    mode : "flat" | "gouraud" | "phong"
        Flat: one colour per source polygon. Gouraud: float64 per-corner lighting,
        interpolated. Phong: per-fragment lighting (see `phong_route`).
    specular : "phong" | "blinn"
        The lobe, ``max(0, R·e)^p`` or ``max(0, n·h)^p_blinn``.
    energy_normalized : bool
        Multiply k_s by (p + 2)/2 (Phong) or (p_blinn + 8)/8 (Blinn).
    float_output : bool
        Read a Float32 framebuffer (default: unclamped, no 8-bit rounding, so the display
        transform is applied to full-precision values) instead of the RGBA8 one (clamped to
        [0, 1] and rounded to 1/255 *before* any display encoding: what a stock VTK
        application shows, kept to measure what the float buffer costs and saves).
    phong_route : "auto" | "vtk" | "shader"
        ``auto`` draws with stock VTK lights only when `vtk_light_losses` is empty and there
        are at most `VTK_STOCK_MAX_LIGHTS` lights, else with the docs/model.md §5 fragment
        shader; ``vtk`` forces stock lights (what they cannot say is listed in
        ``info["losses"]``); ``shader`` forces the shader. A scene with a textured material
        always takes the shader under ``auto``.
    textures : bool
        Look textured terms up per fragment (phong), per vertex (gouraud) or per polygon
        (flat) with `usdlight.shading.texturing`; False draws every term at its texture's
        mean (what `normalize` reports).
    texture_cache : TextureCache or None
        Textures already read (e.g. by the reference of the same run); None reads them.

    Returns
    -------
    image : (H, W, 3) float64
        Linear RGB, row 0 at the top (the RGBA8 framebuffer / 255 without `float_output`).
    coverage : (H, W) bool
        Where a triangle was drawn.
    info : dict
        ``route`` (``flat``, ``gouraud``, ``phong-vtk``, ``phong-shader``, ``empty``),
        ``losses`` (what the drawing could not say), ``vtk_light_losses`` (phong),
        ``timings`` in seconds (``prepare``: numpy shading and VTK data; ``window``;
        ``setup``; ``render``: the frame, shader compilation included; ``readback``;
        ``total``), counts and options.

    Use `PreviewRenderer` to draw many scenes in one window.
    """
    with PreviewRenderer() as renderer:
        return renderer.render(
            rs,
            mode,
            specular=specular,
            energy_normalized=energy_normalized,
            float_output=float_output,
            phong_route=phong_route,
            textures=textures,
            texture_cache=texture_cache,
        )


def _merged_materials(tris: Triangles, sels: Sequence[IntArray]) -> tuple[Patch, IntArray] | None:
    """The triangles of `sels` one group after another as one patch, and the material of
    each of its points; None when a point is shared by triangles of two materials (a flat
    varying would give one of them the other's terms)."""
    order = np.concatenate(list(sels))
    p = patch(tris, order)
    material = np.repeat(tris.material[order], 3)
    of_point = np.full(p.vertex.shape[0], -1, dtype=np.int64)
    of_point[p.triangles.reshape(-1)] = material
    if not bool(np.all(of_point[p.triangles.reshape(-1)] == material)):
        return None
    return p, of_point


def _points(tris: Triangles, p: Patch) -> FloatArray:
    """The patch's points: the vertices themselves when it uses every one as it is."""
    if not p.unrolled and p.triangles is tris.triangles:
        return tris.vertices
    out: FloatArray = tris.vertices[p.vertex]
    return out


def _cells(p: Patch) -> IntArray | None:
    """The patch's triangles for `polydata` (None: unrolled, three points each in order)."""
    return None if p.unrolled else p.triangles


def _stock_actors(
    rs: RenderScene, gathered: Gathered, energy_normalized: bool, lit: bool
) -> list[Any]:
    """Route ``phong-vtk``: one stock actor per material."""
    tris, materials, _ = gathered
    actors = []
    for mat, _, sel in groups(tris, by_mesh=False):
        p = patch(tris, sel)
        actors.append(
            stock_actor(
                _points(tris, p),
                _cells(p),
                tris.vertex_normals[p.vertex],
                materials[mat],
                rs,
                energy_normalized,
                lit=lit,
            )
        )
    return actors


def _shader_passes(
    rs: RenderScene,
    gathered: Gathered,
    lights: Sequence[DrawnLight],
    view: View,
    specular: SpecularLobe,
    energy_normalized: bool,
    cache: TextureCache | None,
    texture_notes: list[str],
) -> list[list[Any]]:
    """Route ``phong-shader``: the actors of each pass of at most `SHADER_MAX_LIGHTS` lights.

    One actor per material (and per mesh where light links or textures differ per mesh);
    an actor's rows of the light table are switched off for lights whose link leaves its
    mesh out. Without light links or textures, from `MERGE_MIN_ACTORS` materials on, their
    triangles go into one actor that carries each material's terms per vertex
    (`materials_actor`: a scene of 1,000 materials is one actor, not 1,000), in the order
    the actors would have been drawn, unless a vertex is shared by two materials' triangles.
    Only the first pass adds emission and ambient."""
    tris, materials, _ = gathered
    used = set(tris.used_materials)
    textured = cache is not None and any(materials[i].textures for i in used)
    table = light_table(lights, view)
    batch = min(len(lights), SHADER_MAX_LIGHTS)  # 0: ambient and emission only
    code = fragment_lighting(batch, view, specular, scene_needs(rs, specular))
    linked = has_links([lt.source for lt in lights])
    actor_groups = []
    for mat, mesh, sel in groups(tris, by_mesh=linked or textured):
        path = tris.paths[mesh] if mesh >= 0 else None
        on = np.array([light_illuminates(lt.source, path) for lt in lights], float)
        actor_groups.append((mat, mesh, sel, on))
    merged = None
    if not linked and not textured and len(actor_groups) >= MERGE_MIN_ACTORS:
        merged = _merged_materials(tris, [sel for _, _, sel, _ in actor_groups])
    passes = []
    for first in range(0, len(lights), batch) if batch else [0]:
        part = slice(first, first + batch)
        rows = np.zeros((batch, STRIDE))  # padding rows are off (column 19 = 0)
        rows[: len(table[part])] = table[part]
        pass_actors = []
        if merged is not None:
            p, vertex_material = merged
            per_material = np.array([np.concatenate([*t[:3], [t[3]]]) for t in (
                material_terms(m, rs, specular, energy_normalized, with_base=first == 0)
                for m in materials)])  # fmt: skip
            pass_actors.append(
                materials_actor(
                    _points(tris, p),
                    p.triangles,
                    tris.vertex_normals[p.vertex],
                    per_material[vertex_material],
                    view,
                    code,
                    rows,
                )
            )
            passes.append(pass_actors)
            continue
        for mat, mesh, sel, on in actor_groups:
            actor_rows = rows.copy()
            actor_rows[: len(on[part]), 19] *= on[part]
            terms = None
            if cache is not None and materials[mat].textures and mesh >= 0:
                terms = textured_terms(
                    materials[mat],
                    tris.meshes[mesh],
                    tris.local[sel],
                    cache,
                    rs,
                    specular,
                    energy_normalized,
                    first == 0,
                    texture_notes,
                )
            p = patch(tris, sel, unrolled=terms is not None)  # texture coordinates per corner
            pass_actors.append(
                shader_actor(
                    _points(tris, p),
                    _cells(p),
                    tris.vertex_normals[p.vertex],
                    materials[mat],
                    rs,
                    view,
                    specular,
                    energy_normalized,
                    code,
                    actor_rows,
                    with_base=first == 0,
                    texturing=terms,
                )
            )
        passes.append(pass_actors)
    return passes
