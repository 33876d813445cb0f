"""RenderScene -> image through VTK off-screen: flat, true Gouraud and per-pixel Phong.

The fast previews of a stage, drawn by VTK (OpenGL2, EGL, Mesa llvmpipe here) and compared
with the exact float64 reference renderer. What VTK does by itself, and where that differs
from the lecture's model, is in `docs/rendering.md`; this module sidesteps every difference:

- ``flat``: the model (`usdlight.shading.model`) evaluated once per source polygon, at its
  centroid with its face normal, in float64; drawn unlit, one colour per triangle (a
  ``flat`` varying). VTK's own flat shading lights per fragment and is not used.
- ``gouraud``: the model evaluated in float64 at every triangle corner (authored normals),
  drawn unlit with the colours interpolated across the triangle (perspective-correct, as
  the G-buffer's barycentrics). VTK's own "Gouraud" is per-pixel Phong and is not used.
- ``phong``: lighting per fragment on the GPU. When every light, material and option can be
  said exactly with stock ``vtkLight``/``vtkProperty`` (directional, point, spot below 90°,
  exponents up to 128, falloff floor never reached, the Phong lobe, no light linking),
  VTK's own Phong shader draws it (route ``phong-vtk``). Otherwise (90° disk/rect spots, the
  falloff floor, Blinn, split diffuse/specular scales, exponents above 128, p = 0, light
  links, an orthographic camera with a glossy material, more than `VTK_STOCK_MAX_LIGHTS`
  lights) a fragment-shader replacement at ``//VTK::Light::Impl`` evaluates docs/model.md §5
  with every guard of `usdlight.shading.model`, in float32 (route ``phong-shader``), the
  lights in a uniform table; above `SHADER_MAX_LIGHTS` lights it draws several passes
  into a Float32 buffer and sums them.

Textured terms (`ShadingMaterial.textures`, `usdlight.shading.texturing`): ``flat`` looks
them up once per polygon (at the mean of its corners' texture coordinates), ``gouraud`` at
every corner before lighting it, ``phong`` per fragment: the linearized float32 texels are
uploaded as an RGBA32F texture (direct scalars: no 8-bit mapping, no sRGB decode, no
mipmaps) and the fragment shader repeats the sampler's arithmetic (UsdTransform2d, UDIM tile,
wrap, bilinear weights between `texelFetch`-ed texels, scale and bias), so it filters exactly
as the reference does rather than with the GPU's fixed-point filter. A scene with a textured
material takes the shader route under ``auto``.

Colours travel as float vertex attributes, never as VTK scalars (those go through RGBA8), so
values above 1 survive until the framebuffer: the RGBA8 buffer clamps and rounds them, the
Float32 one (``float_output``) keeps them. Lighting is two-sided as in VTK: a triangle seen
from the back (``gl_FrontFacing``; the winding as seen by the camera in numpy) has its
normals flipped.

Every render is deterministic: no MSAA, no FXAA, no light kit, no automatic headlight, a
fixed window size, the scene's camera; repeated renders are byte-identical.
pyvista/vtk are imported inside functions only.
"""

from __future__ import annotations

import importlib
import math
import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Literal

import numpy as np

from usdlight.render.camera import configure_vtk_camera
from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.lights import NormalizedLight
from usdlight.scene.materials import MAX_BLINN_EXPONENT, ROUGHNESS_FLOOR
from usdlight.scene.texture_map import TermTexture
from usdlight.shading.model import (
    NORMAL_MIN_LENGTH,
    light_illuminates,
    shade,
    specular_normalization,
)
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial
from usdlight.shading.texturing import (
    OUTPUT_CHANNELS,
    UDIM_COLUMNS,
    UDIM_FIRST,
    TextureAtlas,
    TextureCache,
    fallback_note,
    lookup_primvar,
    material_arrays,
    missing_texcoords_note,
    reduced_note,
    sample,
    texture_output,
)

Mode = Literal["flat", "gouraud", "phong"]
SpecularLobe = Literal["phong", "blinn"]
PhongRoute = Literal["auto", "vtk", "shader"]

MODES: tuple[Mode, ...] = ("flat", "gouraud", "phong")

VTK_MAX_EXPONENT = 128.0
"""vtkProperty::SpecularPower and vtkLight::Exponent are clamped to [0, 128] (VTK 9.7)."""
VTK_SPOT_LIMIT_DEG = 90.0
"""A positional vtkLight is a spot only below this ConeAngle (docs/rendering.md §3)."""
VTK_POINT_CONE_DEG = 180.0
"""ConeAngle that makes a positional vtkLight a point light (the default, 30, is a spot)."""
VTK_SPECULAR_FLOOR = 1e-5
"""VTK's lobe is pow(max(1e-5, R·e), p): where R·e <= 0 it still gives 1e-5^p, not 0."""
VTK_FLOOR_LEVEL = 0.25 / 255.0
"""Largest stray lobe (k_s · c · 1e-5^p) accepted as exact on the stock route: a quarter of
an 8-bit level, so no rounded pixel moves."""
VTK_STOCK_MAX_LIGHTS = 8
"""``auto`` uses stock lights only up to this many: VTK unrolls its shader per light and
llvmpipe's compile time grows steeply (measured: 256 lights 36 s, 1024 lights 9 min), while
the replacement loops over a uniform light table (256 lights: 0.1 s)."""
SHADER_MAX_LIGHTS = 256
"""Lights per shader pass. The light table is a uniform array of 20 floats per light and
llvmpipe's default uniform block holds ~20k floats (1024 lights fail to link); more lights
are drawn in passes of this many into a Float32 buffer and summed in float64."""
FALLBACK_KD = 0.18
"""docs/model.md §4: the material of a triangle whose material index is out of range."""

_EGL_WINDOW = "vtkEGLRenderWindow"
_KIND_DIRECTIONAL, _KIND_POINT, _KIND_SPOT = 0, 1, 2
_NO_CUT = -2.0
"""cos θ_max stand-in for "no cone cut" (a spot of 180° or more)."""


# --------------------------------------------------------------------------- data


@dataclass(frozen=True, slots=True)
class _Triangles:
    """Every drawn triangle of the scene, concatenated."""

    positions: FloatArray
    """(t, 3, 3) float64."""
    normals: FloatArray
    """(t, 3, 3) float64 corner normals as authored."""
    face_normals: FloatArray
    """(t, 3) float64 source-polygon normals."""
    face_centroids: FloatArray
    """(t, 3) float64 source-polygon centroids."""
    material: IntArray
    """(t,) int64 index into the materials used for drawing."""
    mesh: IntArray
    """(t,) int64 index into `paths`."""
    paths: tuple[str, ...]
    """Prim path of each mesh (for light linking)."""
    meshes: tuple[RenderMesh, ...] = ()
    """The drawn meshes (`mesh` indexes them): their texture coordinates."""
    local: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    """(t,) int64 each triangle's index within its mesh."""

    @property
    def count(self) -> int:
        return int(self.positions.shape[0])


@dataclass(frozen=True, slots=True)
class _View:
    eye: FloatArray
    """(3,) the camera position."""
    back: FloatArray
    """(3,) unit vector from the focal point towards the camera (−view direction)."""
    orthographic: bool


@dataclass(frozen=True, slots=True)
class _Light:
    """A light as the shaders need it; only lights that can light something."""

    source: NormalizedLight
    kind: int
    position: FloatArray
    """(3,) world space (zeros for a directional light)."""
    direction: FloatArray
    """(3,) unit, the way the light travels (zeros for a point light)."""
    cos_max: float
    """cos θ_max of a spot, `_NO_CUT` for no cut."""
    exponent: float
    """Spot exponent (0: no factor)."""
    d2_offset: float
    d2_min: float


_Gathered = tuple[_Triangles, tuple[ShadingMaterial, ...], list[str]]
"""Triangles, the materials they index (fallback appended) and notes."""


def _gather(rs: RenderScene) -> _Gathered:
    """Concatenate the meshes; materials out of range get the §4 fallback material."""
    notes: list[str] = []
    materials = tuple(rs.materials)
    meshes = [m for m in rs.meshes if m.n_triangles > 0]
    if not meshes:
        z3 = np.zeros((0, 3, 3))
        z = np.zeros((0, 3))
        zi = np.zeros(0, np.int64)
        return _Triangles(z3, z3.copy(), z, z.copy(), zi, zi.copy(), ()), materials, notes
    material = np.concatenate([np.asarray(m.material, dtype=np.int64) for m in meshes])
    bad = (material < 0) | (material >= len(materials))
    if bad.any():
        fallback = ShadingMaterial(
            name="<fallback>",
            ka=(FALLBACK_KD,) * 3,
            kd=(FALLBACK_KD,) * 3,
            ks=(0.0, 0.0, 0.0),
            p=0.0,
            p_blinn=0.0,
        )
        material = np.where(bad, len(materials), material)
        materials = (*materials, fallback)
        notes.append(
            f"{int(bad.sum())} triangles have a material index outside the scene's "
            f"{len(rs.materials)} materials: drawn with k_d = {FALLBACK_KD}"
        )
    tris = _Triangles(
        positions=np.concatenate([np.asarray(m.positions, np.float64) for m in meshes]),
        normals=np.concatenate([np.asarray(m.normals, np.float64) for m in meshes]),
        face_normals=np.concatenate([np.asarray(m.face_normals, np.float64) for m in meshes]),
        face_centroids=np.concatenate([np.asarray(m.face_centroids, np.float64) for m in meshes]),
        material=material,
        mesh=np.concatenate([np.full(m.n_triangles, i, np.int64) for i, m in enumerate(meshes)]),
        paths=tuple(m.path for m in meshes),
        meshes=tuple(meshes),
        local=np.concatenate([np.arange(m.n_triangles, dtype=np.int64) for m in meshes]),
    )
    return tris, materials, notes


def _view(camera: Camera) -> _View:
    eye = np.asarray(camera.position, dtype=np.float64)
    back = eye - np.asarray(camera.focal_point, dtype=np.float64)
    length = float(np.linalg.norm(back))
    back = back / length if length > 0.0 else np.array([0.0, 0.0, 1.0])
    return _View(eye=eye, back=back, orthographic=bool(camera.orthographic))


def _unit3(v: Sequence[float] | None) -> FloatArray | None:
    if v is None:
        return None
    a = np.asarray(v, dtype=np.float64).reshape(3)
    length = float(np.linalg.norm(a))
    if not math.isfinite(length) or length < NORMAL_MIN_LENGTH:
        return None
    return a / length


def _finite(x: float | None, default: float = 0.0) -> float:
    return float(x) if x is not None and math.isfinite(x) else default


def _drawable_lights(lights: Sequence[NormalizedLight]) -> list[_Light]:
    """The lights that can light something, as `shading.model` reads them.

    Dropped like the model drops them: form ``none``, a directional light without direction,
    a point/spot without (finite) position, a spot with cone <= 0 or without axis, black."""
    out: list[_Light] = []
    zero = np.zeros(3)
    for light in lights:
        color = np.asarray(light.color, dtype=np.float64)
        if not np.any(np.isfinite(color) & (color != 0.0)):
            continue
        if light.form == "directional":
            d = _unit3(light.direction)
            if d is not None:
                out.append(_Light(light, _KIND_DIRECTIONAL, zero, d, _NO_CUT, 0.0, 0.0, 0.0))
            continue
        if light.form not in ("point", "spot") or light.position is None:
            continue
        pos = np.asarray(light.position, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(pos)):
            continue
        fo = light.falloff
        offset = _finite(fo.d2_offset) if fo is not None else 0.0
        floor = _finite(fo.d2_min) if fo is not None else 0.0
        if light.form == "point":
            out.append(_Light(light, _KIND_POINT, pos, zero, _NO_CUT, 0.0, offset, floor))
            continue
        cone = _finite(light.cone_angle_deg, 180.0)
        axis = _unit3(light.direction)
        if cone <= 0.0 or axis is None:
            continue
        cos_max = math.cos(math.radians(cone)) if cone < 180.0 else _NO_CUT
        exponent = max(_finite(light.falloff_exponent), 0.0)
        out.append(_Light(light, _KIND_SPOT, pos, axis, cos_max, exponent, offset, floor))
    return out


def _energy_factor(material: ShadingMaterial, lobe: SpecularLobe, normalized: bool) -> float:
    if not normalized:
        return 1.0
    exponent = material.p_blinn if lobe == "blinn" else material.p
    return float(specular_normalization(exponent, lobe))


def _base_colour(material: ShadingMaterial, ambient: Sequence[float]) -> FloatArray:
    """emission + c_a k_a, (3,) float64."""
    emission = np.asarray(material.emission, float)
    out: FloatArray = emission + np.asarray(ambient, float) * np.asarray(material.ka, float)
    return out


def _has_links(lights: Sequence[NormalizedLight]) -> bool:
    return any(light.light_link is not None for light in lights)


# --------------------------------------------------------------------------- numpy shading


def _facing_sign(normals: FloatArray, points: FloatArray, view: _View) -> FloatArray:
    """(n,) +1 where the plane with `normals` (n, 3) through `points` (n, 3) faces the eye,
    −1 where it is seen from behind (its normals are flipped there, as VTK does)."""
    if view.orthographic:
        side = normals @ view.back
    else:
        side = np.einsum("ij,ij->i", normals, view.eye[None, :] - points)
    return np.where(side < 0.0, -1.0, 1.0)


def _shade(
    rs: RenderScene,
    tris: _Triangles,
    materials: Sequence[ShadingMaterial],
    points: FloatArray,
    normals: FloatArray,
    per_point: int,
    lobe: SpecularLobe,
    energy_normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
) -> FloatArray:
    """`shade` at `points`/`normals` (n, 3), `per_point` points per triangle (1: the source
    polygon's centroid, 3: the corners); textured terms looked up there through `cache`."""
    view = _view(rs.camera)
    paths = None
    if _has_links(rs.lights):
        paths = np.asarray(tris.paths, dtype=object)[np.repeat(tris.mesh, per_point)]
    weights = None
    if per_point == 3:
        weights = np.tile(np.eye(3), (tris.count, 1))
    arrays, texture_notes = material_arrays(
        materials,
        np.repeat(tris.material, per_point),
        tris.meshes,
        np.repeat(tris.mesh, per_point),
        np.repeat(tris.local, per_point),
        weights,
        cache,
    )
    if notes is not None:
        notes.extend(texture_notes)
    return shade(
        points,
        normals,
        view.back if view.orthographic else view.eye,
        arrays,
        rs.lights,
        rs.ambient,
        specular=lobe,
        energy_normalized=energy_normalized,
        eye_is_direction=view.orthographic,
        mesh_paths=paths,
    )


def _flat(
    rs: RenderScene,
    g: _Gathered,
    lobe: SpecularLobe,
    normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
) -> FloatArray:
    tris, materials, _ = g
    if tris.count == 0:
        return np.zeros((0, 3))
    sign = _facing_sign(tris.face_normals, tris.face_centroids, _view(rs.camera))
    normals = tris.face_normals * sign[:, None]
    return _shade(
        rs, tris, materials, tris.face_centroids, normals, 1, lobe, normalized, cache, notes
    )


def _gouraud(
    rs: RenderScene,
    g: _Gathered,
    lobe: SpecularLobe,
    normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
) -> FloatArray:
    tris, materials, _ = g
    if tris.count == 0:
        return np.zeros((0, 3, 3))
    p = tris.positions
    geometric = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    sign = _facing_sign(geometric, p[:, 0], _view(rs.camera))
    normals = (tris.normals * sign[:, None, None]).reshape(-1, 3)
    colours = _shade(
        rs, tris, materials, p.reshape(-1, 3), normals, 3, lobe, normalized, cache, notes
    )
    return colours.reshape(-1, 3, 3)


def _cache(
    rs: RenderScene, textures: bool, given: TextureCache | None = None
) -> TextureCache | None:
    """The texture cache of one render: `given` (shared across renders) when it reads into
    the scene's rendering space, else a fresh one; None without textures."""
    if not (textures and rs.textured):
        return None
    if given is not None and given.rendering_space == rs.rendering_space:
        return given
    return TextureCache(rs.rendering_space)


def flat_colours(
    rs: RenderScene,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    textures: bool = True,
) -> FloatArray:
    """The flat-shaded colour of every triangle: its source polygon's, float64.

    The model at the polygon centroid with the polygon normal (flipped when the polygon is
    seen from behind), so all triangles of one polygon share one colour. A textured term is
    looked up once per polygon, at the mean of its corners' texture coordinates (the
    centroid's, for a planar polygon); `textures=False` uses the texture's mean.

    Returns
    -------
    colours : (t, 3) float64, the triangles of `rs.meshes` in order.
    """
    return _flat(rs, _gather(rs), specular, energy_normalized, _cache(rs, textures))


def gouraud_colours(
    rs: RenderScene,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    textures: bool = True,
) -> FloatArray:
    """The model at every triangle corner, float64 (what ``gouraud`` interpolates).

    Normals are flipped on triangles the camera sees from behind. A textured term is looked
    up at each corner's texture coordinates (lighting per vertex with the vertex's `k_d`,
    `k_s`, `p`; the texture's detail between vertices is lost, as the highlight's is).

    Returns
    -------
    colours : (t, 3, 3) float64, corner c of triangle t.
    """
    return _gouraud(rs, _gather(rs), specular, energy_normalized, _cache(rs, textures))


# --------------------------------------------------------------------------- what stock VTK can say


def vtk_light_losses(
    rs: RenderScene, *, specular: SpecularLobe = "phong", energy_normalized: bool = True
) -> list[str]:
    """Why stock vtkLight/vtkProperty cannot draw `rs` exactly (empty: they can).

    Checked: the lobe; per material the exponent limit, p = 0 and VTK's 1e-5 lobe floor;
    a glossy material under an orthographic camera; degenerate normals; per light split
    diffuse/specular scales, light links, a negative falloff offset, whether the falloff
    floor ``max(·, d2_min)`` can be reached inside the scene's bounds, 90°..180° cones,
    shaped 180° spots and spot exponents above 128."""
    losses: list[str] = []
    if specular == "blinn":
        losses.append("VTK's lobe is Phong (R·e)^p; Blinn (n·h)^p needs the shader")
    tris, materials, _ = _gather(rs)
    lights = _drawable_lights(rs.lights)
    brightest = max(
        (float(np.max(np.abs(lt.source.color))) * lt.source.specular_scale for lt in lights),
        default=0.0,
    )
    glossy = False
    for index in sorted({int(i) for i in np.unique(tris.material)}):
        mat = materials[index]
        ks = max(abs(k) for k in mat.ks) * _energy_factor(mat, "phong", energy_normalized)
        if ks <= 0.0 or not lights:
            continue
        glossy = True
        if mat.p > VTK_MAX_EXPONENT:
            losses.append(f"material {mat.name!r}: p = {mat.p:g} above VTK's limit 128")
        elif not mat.p > 0.0 or ks * brightest * VTK_SPECULAR_FLOOR**mat.p > VTK_FLOOR_LEVEL:
            losses.append(
                f"material {mat.name!r}: p = {mat.p:g}; VTK's pow(max(1e-5, R·e), p) lights "
                "where R·e <= 0"
            )
    if glossy and rs.camera.orthographic:
        losses.append(
            "orthographic camera: VTK's stock lobe takes e = normalize(−vertexVC), towards the "
            "camera position, not the parallel view direction"
        )
    if tris.count:
        lengths = np.linalg.norm(tris.normals, axis=2)
        if not bool(np.all(np.isfinite(lengths) & (lengths >= NORMAL_MIN_LENGTH))):
            losses.append("degenerate normals (VTK normalizes them to NaN)")
    lo, hi = rs.bounds()
    for light in lights:
        src = light.source
        name = f"{src.path}[{src.part}]"
        if src.diffuse_scale != src.specular_scale:
            losses.append(f"{name}: diffuse and specular scales differ (one colour in vtkLight)")
        if src.light_link is not None and not all(
            light_illuminates(src, path) for path in tris.paths
        ):
            losses.append(f"{name}: light linking (vtkLight lights every actor)")
        if light.kind == _KIND_DIRECTIONAL:
            continue
        if light.d2_offset < 0.0:
            losses.append(f"{name}: negative falloff offset")
        gap = np.maximum(np.maximum(lo - light.position, light.position - hi), 0.0)
        if tris.count and float(gap @ gap) + light.d2_offset < light.d2_min:
            losses.append(
                f"{name}: falloff floor max(d² + {light.d2_offset:g}, {light.d2_min:g}) is "
                "reached inside the scene bounds; vtkLight attenuation is 1/(a0 + a1 d + a2 d²)"
            )
        if light.kind == _KIND_SPOT:
            cone = _finite(src.cone_angle_deg, 180.0)
            if VTK_SPOT_LIMIT_DEG <= cone < VTK_POINT_CONE_DEG:
                losses.append(f"{name}: a {cone:g}° spot (vtkLight spots are below 90°)")
            elif cone >= VTK_POINT_CONE_DEG and light.exponent > 0.0:
                losses.append(f"{name}: a 180° spot with exponent {light.exponent:g}")
            if light.exponent > VTK_MAX_EXPONENT:
                losses.append(f"{name}: spot exponent {light.exponent:g} above VTK's limit 128")
    return losses


# --------------------------------------------------------------------------- GLSL


def _glsl_float(x: float) -> str:
    f32max = float(np.finfo(np.float32).max)
    x = 0.0 if math.isnan(x) else max(-f32max, min(f32max, x))
    text = f"{x:.9g}"
    if not any(ch in text for ch in ".e"):
        text += ".0"
    return text


def _glsl_vec(values: Sequence[float] | FloatArray) -> str:
    return f"vec{len(values)}(" + ", ".join(_glsl_float(float(v)) for v in values) + ")"


_STRIDE = 20
"""Floats per light in the ``ulL`` uniform table (see `_light_table`)."""


def _light_table(lights: Sequence[_Light], view: _View) -> FloatArray:
    """(n, _STRIDE) float64, one row per light, as the fragment shader reads ``ulL``.

    Columns: 0-2 position − eye (eye-relative keeps float32 precise far from the origin),
    3 kind, 4-6 direction, 7 cos θ_max, 8-10 diffuse colour (c × diffuse_scale),
    11 d2_offset, 12-14 specular colour (c × specular_scale), 15 d2_min, 16 spot exponent,
    19 on (1; an actor's mesh outside the light's link gets 0). Clipped to float32."""
    table = np.zeros((len(lights), _STRIDE))
    for row, lt in zip(table, lights, strict=True):
        colour = np.nan_to_num(np.asarray(lt.source.color, float), posinf=0.0, neginf=0.0)
        row[0:3] = lt.position - view.eye if lt.kind != _KIND_DIRECTIONAL else 0.0
        row[3] = lt.kind
        row[4:7] = lt.direction
        row[7] = lt.cos_max
        row[8:11] = colour * _finite(lt.source.diffuse_scale)
        row[11] = lt.d2_offset
        row[12:15] = colour * _finite(lt.source.specular_scale)
        row[15] = lt.d2_min
        row[16] = lt.exponent
        row[19] = 1.0
    f32max = float(np.finfo(np.float32).max)
    out: FloatArray = np.clip(np.nan_to_num(table), -f32max, f32max)
    return out


_FS_LIGHTING = """
  vec3 ulCol = ulBase;
  float ulLen = length(ulNormal);
  if (ulLen >= @NMIN@)
  {
    vec3 n = ulNormal / ulLen;
    if (!gl_FrontFacing) { n = -n; }
    vec3 e = @EYE@;
    for (int i = 0; i < @COUNT@; ++i)
    {
      int b = @STRIDE@ * i;
      if (!(ulL[b + 19] > 0.5)) { continue; }
      vec3 axis = vec3(ulL[b + 4], ulL[b + 5], ulL[b + 6]);
      vec3 l = -axis;
      float att = 1.0;
      float kind = ulL[b + 3];
      if (kind > 0.5)
      {
        vec3 tl = vec3(ulL[b], ulL[b + 1], ulL[b + 2]) - ulRel;
        float d2 = dot(tl, tl);
        float f = max(d2 + ulL[b + 11], ulL[b + 15]);
        if (!(d2 > 0.0) || !(f > 0.0)) { continue; }
        l = tl * inversesqrt(d2);
        att = 1.0 / f;
        if (kind > 1.5)
        {
          float cd = clamp(dot(-l, axis), -1.0, 1.0);
          if (cd <= ulL[b + 7]) { continue; }
          float ex = ulL[b + 16];
          if (ex > 0.0)
          {
            if (!(cd > 0.0)) { continue; }
            att *= pow(cd, ex);
          }
        }
      }
      float nl = min(dot(n, l), 1.0);
      if (!(nl > 0.0)) { continue; }
      ulCol += (att * nl) * vec3(ulL[b + 8], ulL[b + 9], ulL[b + 10]) * ulKd;
@LOBE@
    }
  }
  gl_FragData[0] = vec4(ulCol, 1.0);
"""

_LOBE_PHONG = """\
      float sb = min(dot(2.0 * nl * n - l, e), 1.0);
      if (sb > 0.0)
      {
        ulCol += (att * pow(sb, ulP)) * vec3(ulL[b + 12], ulL[b + 13], ulL[b + 14]) * ulKs;
      }"""

_LOBE_BLINN = """\
      vec3 h = l + e;
      float hl = length(h);
      if (hl > 0.0)
      {
        float sb = min(dot(n, h) / hl, 1.0);
        if (sb > 0.0)
        {
          ulCol += (att * pow(sb, ulP)) * vec3(ulL[b + 12], ulL[b + 13], ulL[b + 14]) * ulKs;
        }
      }"""


def _fragment_lighting(count: int, view: _View, lobe: SpecularLobe) -> tuple[str, str]:
    """(declarations, body): the code replacing //VTK::Light::Impl, docs/model.md §5 per fragment.

    Inputs: the ``ulRel`` (position − eye) and ``ulNormal`` varyings; the uniforms ``ulBase``
    (emission + c_a k_a), ``ulKd``, ``ulKs`` (energy factor included), ``ulP`` and the light
    table ``ulL[count * _STRIDE]`` (`_light_table`). The lights are uniforms, not constants:
    llvmpipe compiles a loop over a uniform array in a fraction of a second, while constant
    arrays (and VTK's own shader, unrolled per light) take minutes at 1000 lights."""
    if count == 0:  # emission and ambient only
        return "", "\n  gl_FragData[0] = vec4(ulBase, 1.0);\n"
    eye = "UL_BACK" if view.orthographic else "normalize(-ulRel)"
    body = (
        _FS_LIGHTING.replace("@EYE@", eye)
        .replace("@NMIN@", _glsl_float(NORMAL_MIN_LENGTH))
        .replace("@COUNT@", str(count))
        .replace("@STRIDE@", str(_STRIDE))
        .replace("@LOBE@", _LOBE_BLINN if lobe == "blinn" else _LOBE_PHONG)
    )
    return f"const vec3 UL_BACK = {_glsl_vec(view.back)};\n", body


# --------------------------------------------------------------------------- VTK


def _vtk() -> Any:
    """Import vtk lazily, selecting the EGL window (no X probe) before the first window."""
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", _EGL_WINDOW)
    import vtkmodules.all as vtk

    return vtk


def _numpy_support() -> Any:
    _vtk()
    return importlib.import_module("vtkmodules.util.numpy_support")


def _vtk_array(values: FloatArray, name: str) -> Any:
    numpy_to_vtk = _numpy_support().numpy_to_vtk
    clean = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0)
    arr = numpy_to_vtk(np.ascontiguousarray(clean, dtype=np.float32), deep=True)
    arr.SetName(name)
    return arr


def _polydata(positions: FloatArray) -> Any:
    """Unrolled triangles (t, 3, 3) -> vtkPolyData with 3t points and t triangles."""
    vtk = _vtk()
    numpy_to_vtk = _numpy_support().numpy_to_vtk
    count = positions.shape[0]
    points = vtk.vtkPoints()
    points.SetData(numpy_to_vtk(np.ascontiguousarray(positions.reshape(-1, 3)), deep=True))
    cells = vtk.vtkCellArray()
    offsets = numpy_to_vtk(np.arange(0, 3 * count + 1, 3, dtype=np.int64), deep=True)
    connectivity = numpy_to_vtk(np.arange(3 * count, dtype=np.int64), deep=True)
    cells.SetData(offsets, connectivity)
    poly = vtk.vtkPolyData()
    poly.SetPoints(points)
    poly.SetPolys(cells)
    return poly


def _actor(poly: Any) -> tuple[Any, Any]:
    vtk = _vtk()
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.BackfaceCullingOff()
    prop.FrontfaceCullingOff()
    return actor, mapper


def _pass_through(
    actor: Any, names: Sequence[str], qualifier: str = "", fs_extra: str = ""
) -> None:
    """Vertex attributes ``<name>In`` -> varyings ``<name>`` in the fragment shader.

    One replacement per tag and shader: a second one for the same tag would replace it."""
    sp = actor.GetShaderProperty()
    vs_dec = "".join(f"in vec3 {n}In;\n{qualifier}out vec3 {n};\n" for n in names)
    vs_impl = "".join(f"  {n} = {n}In;\n" for n in names)
    fs_dec = "".join(f"{qualifier}in vec3 {n};\n" for n in names) + fs_extra
    tag_dec, tag_impl = "//VTK::Normal::Dec", "//VTK::Normal::Impl"
    sp.AddVertexShaderReplacement(tag_dec, True, f"{tag_dec}\n{vs_dec}", False)
    sp.AddVertexShaderReplacement(tag_impl, True, f"{tag_impl}\n{vs_impl}", False)
    sp.AddFragmentShaderReplacement(tag_dec, True, f"{tag_dec}\n{fs_dec}", False)


def _unlit_actor(positions: FloatArray, colours: FloatArray, flat: bool) -> Any:
    """Triangles (t, 3, 3) with float colours per corner (t, 3, 3), drawn unlit.

    ``flat`` uses a flat varying: one colour per triangle, bit-exact (no interpolation)."""
    poly = _polydata(positions)
    poly.GetPointData().AddArray(_vtk_array(colours.reshape(-1, 3), "ulColour"))
    actor, mapper = _actor(poly)
    mapper.MapDataArrayToVertexAttribute("ulColourIn", "ulColour", 0, -1)
    actor.GetProperty().LightingOff()
    _pass_through(actor, ["ulColour"], "flat " if flat else "")
    actor.GetShaderProperty().AddFragmentShaderReplacement(
        "//VTK::Light::Impl", True, "  gl_FragData[0] = vec4(ulColour, 1.0);\n", False
    )
    return actor


def _shader_actor(
    positions: FloatArray,
    normals: FloatArray,
    material: ShadingMaterial,
    rs: RenderScene,
    view: _View,
    lobe: SpecularLobe,
    energy_normalized: bool,
    code: tuple[str, str],
    table: FloatArray,
    with_base: bool = True,
    texturing: _Texturing | None = None,
) -> Any:
    """Triangles of one material (and mesh) lit per fragment by the §5 replacement.

    `table` holds the lights (`_light_table`); without `with_base` the emission and ambient
    are left out (the later passes of a scene drawn in light batches). With `texturing`
    (`_texturing`) the material's terms are computed per fragment from its textures."""
    poly = _polydata(positions)
    pd = poly.GetPointData()
    pd.AddArray(_vtk_array(positions.reshape(-1, 3) - view.eye[None, :], "ulRel"))
    pd.AddArray(_vtk_array(normals.reshape(-1, 3), "ulNormal"))
    names = ["ulRel", "ulNormal"]
    for name, corners in texturing.uvs if texturing is not None else ():
        uvw = np.zeros((corners.shape[0] * 3, 3))
        uvw[:, :2] = corners.reshape(-1, 2)
        pd.AddArray(_vtk_array(uvw, name))
        names.append(name)
    actor, mapper = _actor(poly)
    for name in names:
        mapper.MapDataArrayToVertexAttribute(f"{name}In", name, 0, -1)
    actor.GetProperty().LightingOff()
    decl, body = code
    _pass_through(actor, names, fs_extra=decl)
    sp = actor.GetShaderProperty()
    if texturing is not None:
        for sampler, atlas in texturing.textures:
            actor.GetProperty().SetTexture(sampler, _float_texture(atlas))
        sp.AddFragmentShaderReplacement(
            "//VTK::TMap::Dec", True, f"//VTK::TMap::Dec\n{texturing.functions}", False
        )
        sp.AddFragmentShaderReplacement(
            "//VTK::Light::Impl", True, texturing.prologue + body, False
        )
        if table.size:
            uniforms = sp.GetFragmentCustomUniforms()
            uniforms.SetUniform1fv("ulL", int(table.size), [float(x) for x in table.reshape(-1)])
        return actor
    sp.AddFragmentShaderReplacement("//VTK::Light::Impl", True, body, False)
    uniforms = sp.GetFragmentCustomUniforms()
    ks = np.asarray(material.ks, float) * _energy_factor(material, lobe, energy_normalized)
    exponent = material.p_blinn if lobe == "blinn" else material.p
    exponent = 0.0 if not exponent > 0.0 else min(exponent, float(np.finfo(np.float32).max))
    base = _base_colour(material, rs.ambient) if with_base else np.zeros(3)
    uniforms.SetUniform3f("ulBase", [float(x) for x in base])
    uniforms.SetUniform3f("ulKd", [float(x) for x in material.kd])
    uniforms.SetUniform3f("ulKs", [float(x) for x in ks])
    uniforms.SetUniformf("ulP", float(exponent))
    if table.size:
        uniforms.SetUniform1fv("ulL", int(table.size), [float(x) for x in table.reshape(-1)])
    return actor


@dataclass(frozen=True, slots=True)
class _Texturing:
    """What a textured material's shader actor needs (see `_texturing`)."""

    functions: str
    """GLSL sampler functions (after VTK's sampler declarations at ``//VTK::TMap::Dec``)."""
    prologue: str
    """GLSL statements defining ``ulBase``, ``ulKd``, ``ulKs``, ``ulP`` for the fragment."""
    uvs: list[tuple[str, FloatArray]]
    """Vertex attribute name -> (t, 3, 2) texture coordinates at the triangles' corners."""
    textures: list[tuple[str, TextureAtlas]]
    """Sampler name -> texels."""


def _float_texture(atlas: TextureAtlas) -> Any:
    """The atlas as an RGBA float32 vtkTexture: direct scalars (no 8-bit mapping, no sRGB
    decode), no interpolation, no mipmaps; the shader fetches texels and filters them."""
    vtk = _vtk()
    numpy_to_vtk = _numpy_support().numpy_to_vtk
    rows, cols = atlas.texels.shape[:2]
    image = vtk.vtkImageData()
    image.SetDimensions(cols, rows, 1)
    scalars = numpy_to_vtk(np.ascontiguousarray(atlas.texels.reshape(-1, 4)), deep=True)
    scalars.SetName("ulTexels")
    image.GetPointData().SetScalars(scalars)
    texture = vtk.vtkTexture()
    texture.SetInputData(image)
    texture.SetColorModeToDirectScalars()
    texture.InterpolateOff()
    texture.RepeatOff()
    texture.MipmapOff()
    return texture


_GLSL_WRAP = {
    "repeat": "  float {v} = {i} - {n} * floor({i} / {n});\n"
    "  if ({v} >= {n}) {{ {v} -= {n}; }} if ({v} < 0.0) {{ {v} += {n}; }}\n",
    "mirror": "  float {v} = {i} - 2.0 * {n} * floor({i} / (2.0 * {n}));\n"
    "  if ({v} >= 2.0 * {n}) {{ {v} -= 2.0 * {n}; }} if ({v} < 0.0) {{ {v} += 2.0 * {n}; }}\n"
    "  if ({v} >= {n}) {{ {v} = 2.0 * {n} - 1.0 - {v}; }}\n",
    "clamp": "  float {v} = clamp({i}, 0.0, {n} - 1.0);\n",
    "black": "  if ({i} < 0.0 || {i} >= {n}) {{ return vec4(0.0); }}\n  float {v} = {i};\n",
}
"""GLSL of `texturing._wrap_index` per mode: texel index {i} of an axis of {n} texels ->
{v} (float arithmetic is exact on these integers; the two fix-ups absorb a division that
rounds across an integer)."""


def _glsl_sampler(k: int, term: TermTexture, atlas: TextureAtlas) -> str:
    """``vec4 ulSample<k>(vec2 st)``: `texturing.sample` in GLSL (same transform, tile
    choice, wrap, bilinear weights, scale and bias) on sampler ``ulTex<k>``."""
    lookup = term.lookup
    theta = math.radians(lookup.rotation_deg)
    cr, sr = math.cos(theta), math.sin(theta)
    fallback = _glsl_vec(lookup.fallback)
    scale, bias = _glsl_vec(lookup.scale), _glsl_vec(lookup.bias)
    flip = "1.0 - t" if lookup.flip_t else "t"
    texel = (
        f"vec4 ulTexel{k}(float i, float j, vec2 o, float w, float h)\n{{\n"
        + _GLSL_WRAP[atlas.wrap_s].format(v="ii", i="i", n="w")
        + _GLSL_WRAP[atlas.wrap_t].format(v="jj", i="j", n="h")
        + f"  return texelFetch(ulTex{k}, ivec2(int(o.x + ii), int(o.y + jj)), 0);\n}}\n"
    )
    bilerp = (
        f"vec4 ulBilerp{k}(float s, float t, vec2 o, float w, float h)\n{{\n"
        f"  float x = s * w - 0.5;\n  float y = ({flip}) * h - 0.5;\n"
        "  float x0 = floor(x);\n  float y0 = floor(y);\n"
        "  float fx = x - x0;\n  float fy = y - y0;\n"
        f"  return (1.0 - fx) * (1.0 - fy) * ulTexel{k}(x0, y0, o, w, h)\n"
        f"    + fx * (1.0 - fy) * ulTexel{k}(x0 + 1.0, y0, o, w, h)\n"
        f"    + (1.0 - fx) * fy * ulTexel{k}(x0, y0 + 1.0, o, w, h)\n"
        f"    + fx * fy * ulTexel{k}(x0 + 1.0, y0 + 1.0, o, w, h);\n}}\n"
    )
    head = (
        f"vec4 ulSample{k}(vec2 st)\n{{\n"
        f"  float u = st.x * {_glsl_float(lookup.scale_st[0])};\n"
        f"  float v = st.y * {_glsl_float(lookup.scale_st[1])};\n"
        f"  vec2 c = vec2({_glsl_float(cr)} * u - {_glsl_float(sr)} * v + "
        f"{_glsl_float(lookup.translation_st[0])}, {_glsl_float(sr)} * u + "
        f"{_glsl_float(cr)} * v + {_glsl_float(lookup.translation_st[1])});\n"
        f"  if (any(isnan(c)) || any(isinf(c))) {{ return {fallback}; }}\n"
    )
    if not atlas.udim:
        tile = atlas.tiles[0]
        body = (
            f"  return ulBilerp{k}(c.x, c.y, {_glsl_vec((tile.col0, tile.row0))}, "
            f"{_glsl_float(tile.width)}, "
            f"{_glsl_float(tile.height)}) * {scale} + {bias};\n}}\n"
        )
    else:
        body = (
            "  float fu = floor(c.x);\n  float fv = floor(c.y);\n"
            f"  if (!(fu >= 0.0 && fu < {_glsl_float(UDIM_COLUMNS)} && fv >= 0.0)) "
            f"{{ return {fallback}; }}\n"
            f"  float n = {_glsl_float(UDIM_FIRST)} + fu + {_glsl_float(UDIM_COLUMNS)} * fv;\n"
            "  vec2 l = c - vec2(fu, fv);\n"
        )
        for tile in atlas.tiles:
            body += (
                f"  if (n == {_glsl_float(tile.number)}) {{ return ulBilerp{k}(l.x, l.y, "
                f"{_glsl_vec((tile.col0, tile.row0))}, {_glsl_float(tile.width)}, "
                f"{_glsl_float(tile.height)}) * {scale} + {bias}; }}\n"
            )
        body += f"  return {fallback};\n}}\n"
    return texel + bilerp + head + body


def _glsl_term(k: int, term: TermTexture) -> str:
    """The GLSL expression of `texturing.texture_output` for sample ``ulS<k>``."""
    out = term.lookup.output
    value = (
        f"vec3(ulS{k}.{'rgba'[OUTPUT_CHANNELS[out]]})"
        if out in OUTPUT_CHANNELS
        else (f"ulS{k}.rgb")
    )
    return f"({_glsl_vec(term.offset)} + {_glsl_vec(term.gain)} * {value})"


def _texturing(
    material: ShadingMaterial,
    mesh: RenderMesh,
    sel: IntArray,
    cache: TextureCache,
    rs: RenderScene,
    lobe: SpecularLobe,
    energy_normalized: bool,
    with_base: bool,
    notes: list[str],
) -> _Texturing:
    """The per-fragment terms of `material` on triangles `sel` (within `mesh`).

    A term whose primvar the mesh lacks stays at the texture's mean (noted); an unreadable
    texture gives its fallback (noted). `k_a` follows a textured `k_d` when the material's
    `k_a` is its `k_d` (docs/model.md §4); the energy factor follows a textured roughness."""
    exponent = material.p_blinn if lobe == "blinn" else material.p
    exponent = 0.0 if not exponent > 0.0 else min(exponent, float(np.finfo(np.float32).max))
    lines = [
        f"  vec3 ulKd = {_glsl_vec(material.kd)};",
        f"  vec3 ulKs = {_glsl_vec(material.ks)};",
        f"  vec3 ulKa = {_glsl_vec(material.ka)};",
        f"  float ulP = {_glsl_float(exponent)};",
    ]
    functions: list[str] = []
    uvs: dict[str, str] = {}
    uv_arrays: list[tuple[str, FloatArray]] = []
    textures: list[tuple[str, TextureAtlas]] = []
    ka_follows = tuple(material.ka) == tuple(material.kd)
    for k, term in enumerate(material.textures):
        name = lookup_primvar(term.lookup)
        coords = mesh.texcoords.get(name)
        if coords is None:
            notes.append(missing_texcoords_note(mesh, name, material.name, term))
            continue
        atlas = cache.get(term.lookup)
        if isinstance(atlas, str):
            notes.append(fallback_note(term.lookup, atlas))
            value = texture_output(term, sample(term.lookup, None, np.zeros((1, 2))))[0]
            expr = _glsl_vec(value)
        else:
            if atlas.reduced > 1:
                notes.append(reduced_note(term.lookup, atlas))
            if name not in uvs:
                uvs[name] = f"ulUV{len(uvs)}"
                uv_arrays.append((uvs[name], coords.corners[sel]))
            functions.append(_glsl_sampler(k, term, atlas))
            textures.append((f"ulTex{k}", atlas))
            lines.append(f"  vec4 ulS{k} = ulSample{k}({uvs[name]}.xy);")
            expr = _glsl_term(k, term)
        if term.term == "kd":
            lines.append(f"  ulKd = {expr};")
            if ka_follows:
                lines.append("  ulKa = ulKd;")
        elif term.term == "ks":
            lines.append(f"  ulKs = {expr};")
        elif term.term == "roughness":
            lines += [
                f"  float ulR{k} = clamp({expr}.x, {_glsl_float(ROUGHNESS_FLOOR)}, 1.0);",
                f"  float ulA{k} = ulR{k} * ulR{k};",
                f"  ulP = min(max(2.0 / (ulA{k} * ulA{k}) - 2.0, 0.0), "
                f"{_glsl_float(MAX_BLINN_EXPONENT)});",
            ]
            if lobe != "blinn":
                lines.append("  ulP = ulP / 4.0;")
    if energy_normalized:
        lines.append(
            "  ulKs *= (ulP + 8.0) / 8.0;" if lobe == "blinn" else "  ulKs *= (ulP + 2.0) / 2.0;"
        )
    if with_base:
        emission = _glsl_vec(material.emission)
        lines.append(f"  vec3 ulBase = {emission} + {_glsl_vec(rs.ambient)} * ulKa;")
    else:
        lines.append("  vec3 ulBase = vec3(0.0);")
    return _Texturing(
        functions="".join(functions),
        prologue="\n".join(lines) + "\n",
        uvs=uv_arrays,
        textures=textures,
    )


def _stock_actor(
    positions: FloatArray,
    normals: FloatArray,
    material: ShadingMaterial,
    rs: RenderScene,
    energy_normalized: bool,
    lit: bool,
) -> Any:
    """Triangles of one material drawn by VTK's own per-fragment Phong."""
    poly = _polydata(positions)
    poly.GetPointData().SetNormals(_vtk_array(normals.reshape(-1, 3), "Normals"))
    actor, _ = _actor(poly)
    prop = actor.GetProperty()
    prop.SetInterpolationToPhong()
    prop.SetAmbient(1.0)
    prop.SetAmbientColor(*(float(x) for x in _base_colour(material, rs.ambient)))
    prop.SetDiffuse(1.0)
    prop.SetDiffuseColor(*(float(x) for x in material.kd))
    ks = np.asarray(material.ks, float) * _energy_factor(material, "phong", energy_normalized)
    prop.SetSpecular(1.0)
    prop.SetSpecularColor(*(float(x) for x in ks))
    prop.SetSpecularPower(float(min(max(material.p, 0.0), VTK_MAX_EXPONENT)))
    if not lit:
        # no light switched on: VTK's unlit colour is ambient + diffuse; keep the ambient
        prop.SetDiffuse(0.0)
        prop.LightingOff()
    return actor


def _stock_lights(lights: Sequence[_Light]) -> list[Any]:
    """Scene vtkLights, the nearest VTK can say (`vtk_light_losses` lists what differs).

    Colour = DiffuseColor × Intensity (c × diffuse_scale); positional attenuation
    1/(d2_offset + d²); a 90°..180° cone becomes just under 90°; exponents cap at 128."""
    vtk = _vtk()
    out = []
    for light in lights:
        c = np.nan_to_num(np.asarray(light.source.color, float)) * light.source.diffuse_scale
        scale = float(np.max(c))
        if not scale > 0.0:
            continue
        lt = vtk.vtkLight()
        lt.SetLightTypeToSceneLight()
        lt.SetDiffuseColor(*(float(x) for x in c / scale))
        lt.SetSpecularColor(*(float(x) for x in c / scale))
        lt.SetIntensity(scale)
        if light.kind == _KIND_DIRECTIONAL:
            lt.SetPositional(False)
            lt.SetPosition(*(float(x) for x in -light.direction))
            lt.SetFocalPoint(0.0, 0.0, 0.0)
        else:
            axis = light.direction if light.kind == _KIND_SPOT else np.array([0.0, 0.0, -1.0])
            lt.SetPositional(True)
            lt.SetPosition(*(float(x) for x in light.position))
            lt.SetFocalPoint(*(float(x) for x in light.position + axis))
            lt.SetAttenuationValues(max(light.d2_offset, 0.0), 0.0, 1.0)
            cone = VTK_POINT_CONE_DEG
            if light.kind == _KIND_SPOT and light.cos_max != _NO_CUT:
                cone = min(_finite(light.source.cone_angle_deg, 180.0), VTK_POINT_CONE_DEG)
                if cone >= VTK_SPOT_LIMIT_DEG:
                    cone = math.nextafter(VTK_SPOT_LIMIT_DEG, 0.0)
            lt.SetConeAngle(cone)
            lt.SetExponent(min(light.exponent, VTK_MAX_EXPONENT))
        out.append(lt)
    return out


def _groups(tris: _Triangles, by_mesh: bool) -> Iterator[tuple[int, int, IntArray]]:
    """(material, mesh or −1, triangle indices), in ascending order."""
    key = tris.material * (len(tris.paths) + 1) + (tris.mesh if by_mesh else 0)
    for k in np.unique(key):
        sel = np.flatnonzero(key == k)
        yield int(tris.material[sel[0]]), int(tris.mesh[sel[0]]) if by_mesh else -1, sel


def _download_float(vtk: Any, fb_pass: Any, width: int, height: int) -> FloatArray:
    """(height, width, 4) float64, bottom-up, from the Float32 colour texture."""
    texture = fb_pass.GetColorTexture()
    if texture.GetWidth() != width or texture.GetHeight() != height:
        raise RuntimeError("the float colour buffer has the wrong size")
    comps = int(texture.GetComponents())
    pbo = texture.Download()
    out = np.zeros((height, width, comps), dtype=np.float32)
    if not pbo.Download2D(vtk.VTK_FLOAT, out, [width, height], comps, [0, 0]):
        raise RuntimeError("could not download the float colour buffer")
    if comps < 4:
        out = np.concatenate([out, np.ones((height, width, 4 - comps), np.float32)], axis=2)
    return out.astype(np.float64)


class PreviewRenderer:
    """An off-screen VTK window reused across renders (creating one costs 70-230 ms).

    ``with PreviewRenderer() as r: image, coverage, info = r.render(rs, "phong")``. Each
    render builds its own vtkRenderer, actors and lights; compiled shader programs stay
    cached in the window, so a second render of the same kind of scene is warm. One thread
    at a time."""

    def __init__(self) -> None:
        self._window: Any = None

    def __enter__(self) -> PreviewRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Release the window and its OpenGL context."""
        if self._window is not None:
            self._window.Finalize()
            self._window = None

    def open(self) -> float:
        """Create the window and its context now; returns the seconds it took (0 if open)."""
        if self._window is not None:
            return 0.0
        t0 = time.perf_counter()
        vtk = _vtk()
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
        float_output: bool = False,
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
        gathered = _gather(rs)
        tris, materials, notes = gathered
        view = _view(rs.camera)
        lights = _drawable_lights(rs.lights)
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
        cache = _cache(rs, textures, texture_cache)
        texture_notes: list[str] = []
        used = {int(i) for i in np.unique(tris.material)}
        textured = cache is not None and any(materials[i].textures for i in used)
        if tris.count == 0:
            info["route"] = "empty"
            timings["total"] = time.perf_counter() - t0
            return np.zeros((height, width, 3)), np.zeros((height, width), bool), info

        actors: list[Any] = []
        vtk_lights: list[Any] = []
        passes: list[list[Any]] = []
        if mode == "flat":
            colours = _flat(rs, gathered, specular, energy_normalized, cache, texture_notes)
            corners = np.repeat(colours[:, None, :], 3, axis=1)
            actors.append(_unlit_actor(tris.positions, corners, flat=True))
        elif mode == "gouraud":
            actors.append(
                _unlit_actor(
                    tris.positions,
                    _gouraud(rs, gathered, specular, energy_normalized, cache, texture_notes),
                    False,
                )
            )
        else:
            losses = vtk_light_losses(rs, specular=specular, energy_normalized=energy_normalized)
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
                vtk_lights = _stock_lights(lights)
                for mat, _, sel in _groups(tris, by_mesh=False):
                    actors.append(
                        _stock_actor(
                            tris.positions[sel],
                            tris.normals[sel],
                            materials[mat],
                            rs,
                            energy_normalized,
                            lit=bool(vtk_lights),
                        )
                    )
            else:
                info["route"] = "phong-shader"
                table = _light_table(lights, view)
                batch = min(len(lights), SHADER_MAX_LIGHTS)  # 0: ambient and emission only
                code = _fragment_lighting(batch, view, specular)
                linked = _has_links([lt.source for lt in lights])
                groups = []
                for mat, mesh, sel in _groups(tris, by_mesh=linked or textured):
                    path = tris.paths[mesh] if mesh >= 0 else None
                    on = np.array([light_illuminates(lt.source, path) for lt in lights], float)
                    groups.append((mat, mesh, sel, on))
                for first in range(0, len(lights), batch) if batch else [0]:
                    part = slice(first, first + batch)
                    rows = np.zeros((batch, _STRIDE))  # padding rows are off (column 19 = 0)
                    rows[: len(table[part])] = table[part]
                    pass_actors = []
                    for mat, mesh, sel, on in groups:
                        actor_rows = rows.copy()
                        actor_rows[: len(on[part]), 19] *= on[part]
                        texturing = None
                        if cache is not None and materials[mat].textures and mesh >= 0:
                            texturing = _texturing(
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
                        pass_actors.append(
                            _shader_actor(
                                tris.positions[sel],
                                tris.normals[sel],
                                materials[mat],
                                rs,
                                view,
                                specular,
                                energy_normalized,
                                code,
                                actor_rows,
                                with_base=first == 0,
                                texturing=texturing,
                            )
                        )
                    passes.append(pass_actors)
                info["passes"] = len(passes)
        info["texture_notes"] = sorted(set(texture_notes))
        info["losses"].extend(info["texture_notes"])
        t1 = time.perf_counter()
        timings["prepare"] = t1 - t0

        timings["window"] = self.open()
        if not passes:
            passes = [actors]
        timings["setup"] = timings["render"] = timings["readback"] = 0.0
        if len(passes) == 1:
            rgba = self._draw(passes[0], vtk_lights, rs, float_output, info["route"], timings)
        else:
            # light batches: sum the float passes; RGBA8 output rounds the sum as GL would
            rgba = np.zeros((height, width, 4))
            for pass_actors in passes:
                layer = self._draw(pass_actors, [], rs, True, info["route"], timings)
                rgba[..., :3] += layer[..., :3]
                rgba[..., 3] = np.maximum(rgba[..., 3], layer[..., 3])
            if not float_output:
                rgba[..., :3] = np.round(np.clip(rgba[..., :3], 0.0, 1.0) * 255.0) / 255.0
        t3 = time.perf_counter()
        rgba = rgba[::-1]
        image = np.ascontiguousarray(rgba[..., :3])
        coverage = np.ascontiguousarray(rgba[..., 3] > 0.0)
        timings["readback"] += time.perf_counter() - t3
        timings["total"] = time.perf_counter() - t0
        return image, coverage, info

    def _draw(
        self,
        actors: Sequence[Any],
        vtk_lights: Sequence[Any],
        rs: RenderScene,
        float_output: bool,
        route: str,
        timings: dict[str, float],
    ) -> FloatArray:
        """One frame of `actors` (and stock lights) -> (H, W, 4) float64, rows bottom-up."""
        vtk = _vtk()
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
                rgba = _download_float(vtk, fb_pass, width, height)
            else:
                vtk_to_numpy = _numpy_support().vtk_to_numpy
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
    float_output: bool = False,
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
        Read a Float32 framebuffer (unclamped, no 8-bit rounding) instead of RGBA8.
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
        Linear RGB, row 0 at the top; the RGBA8 framebuffer / 255 unless `float_output`.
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
