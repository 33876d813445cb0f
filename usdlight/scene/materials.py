"""Material networks -> the lecture's `k_a, k_d, k_s, p` (docs/model.md §4). Pure: no pxr, no I/O.

A material's surface shader is found through its render-context outputs (`mtlx` first, then
the universal one, the order Storm uses), its inputs are evaluated through connections,
NodeGraphs and interface inputs down to constants, texture means and primvar means, and the
resulting UsdPreviewSurface inputs become Phong / Blinn terms. MaterialX `standard_surface`
and OpenPBR are first mapped to UsdPreviewSurface inputs the way MaterialX's own translation
graphs do (`standard_surface_to_usd.mtlx`, `open_pbr_to_standard_surface.mtlx`).

Reading textures, converting colours and looking up primvars are done by the caller's
`MaterialEnv`; everything here is arithmetic on their answers.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from usdlight.findings import Location
from usdlight.scene.model import (
    AssetValue,
    BindingRecord,
    Connection,
    MeshRecord,
    PrimvarData,
    PrimvarMean,
    RawMaterial,
    Scene,
    ShaderInput,
    ShaderNode,
)
from usdlight.scene.mtlx import UDIM_TOKEN
from usdlight.scene.texture_map import RGBA, TermTexture, TextureLookup

RGB = tuple[float, float, float]
Vec = tuple[float, ...]

ROUGHNESS_FLOOR = 0.001
"""docs/model.md §4: roughness is clamped to [0.001, 1] so a mirror keeps a finite exponent."""
MAX_BLINN_EXPONENT = 1e6
"""docs/model.md §4: the Blinn exponent cap; 2/α² − 2 reaches 2e12 at the roughness floor."""
DEFAULT_DIFFUSE = 0.18
"""UsdPreviewSurface's diffuseColor fallback, used when nothing at all is bound."""
_IGNORED_INPUTS = ("normal", "displacement")
"""Surface inputs the model does not use (it shades with the mesh normals)."""
_MAX_DEPTH = 64
"""Connection chains longer than this are cut (a cycle guard; real networks are < 10 deep)."""

SOURCES = ("UsdPreviewSurface", "MaterialX", "displayColor", "fallback", "unsupported")
"""Values of a normalized material's `source`."""

PREVIEW_SURFACE = "UsdPreviewSurface"
MTLX_PREVIEW = "ND_UsdPreviewSurface_surfaceshader"
MTLX_STANDARD = "ND_standard_surface_surfaceshader"
MTLX_OPENPBR = "ND_open_pbr_surface_surfaceshader"
MAYA_LAMBERT = "MayaND_lambert_surfaceshader"
MAYA_PHONG = "MayaND_phong_surfaceshader"
MAYA_BLINN = "MayaND_blinn_surfaceshader"
MTLX_GLTF_PBR = "ND_gltf_pbr_surfaceshader"
MAYA_SURFACES = (MAYA_LAMBERT, MAYA_PHONG, MAYA_BLINN)
SUPPORTED_SURFACES = (
    PREVIEW_SURFACE, MTLX_PREVIEW, MTLX_STANDARD, MTLX_OPENPBR, MTLX_GLTF_PBR, *MAYA_SURFACES,
)  # fmt: skip
PASS_THROUGH: Mapping[str, tuple[str, str]] = {
    "MayaND_fileTexture_color4": ("inColor", "defaultColor"),
    "MayaND_fileTexture_color3": ("inColor", "defaultColor"),
    "MayaND_fileTexture_float": ("inColor", "defaultColor"),
}
"""Nodes whose output is one of their inputs for a mean (id -> (input, fallback input)):
maya-usd's fileTexture wraps a MaterialX image with colour-management flags only."""
EMPTY_ARC_MESSAGE = "Cannot determine file format"
"""How Sdf words an arc to a file this USD has no format plugin for (composed as empty)."""
_CONTEXT_ORDER = ("mtlx", "")
"""Render contexts tried first, in Storm's order; other contexts follow by name."""

PREVIEW_FALLBACKS: Mapping[str, Any] = {
    "diffuseColor": (0.18, 0.18, 0.18),
    "emissiveColor": (0.0, 0.0, 0.0),
    "useSpecularWorkflow": 0,
    "specularColor": (0.0, 0.0, 0.0),
    "metallic": 0.0,
    "roughness": 0.5,
    "clearcoat": 0.0,
    "clearcoatRoughness": 0.01,
    "opacity": 1.0,
    "opacityMode": "transparent",
    "opacityThreshold": 0.0,
    "ior": 1.5,
    "normal": (0.0, 0.0, 1.0),
    "displacement": 0.0,
    "occlusion": 1.0,
}
"""UsdPreviewSurface v2.5 inputs and their fallbacks."""

STANDARD_SURFACE_DEFAULTS: Mapping[str, Any] = {
    "base": 1.0,
    "base_color": (0.8, 0.8, 0.8),
    "metalness": 0.0,
    "specular": 1.0,
    "specular_color": (1.0, 1.0, 1.0),
    "specular_roughness": 0.2,
    "specular_IOR": 1.5,
    "coat": 0.0,
    "coat_color": (1.0, 1.0, 1.0),
    "coat_roughness": 0.1,
    "emission": 0.0,
    "emission_color": (1.0, 1.0, 1.0),
    "opacity": (1.0, 1.0, 1.0),
    "transmission": 0.0,
    "subsurface": 0.0,
    "sheen": 0.0,
    "thin_film_thickness": 0.0,
}
"""MaterialX 1.39 `ND_standard_surface_surfaceshader` defaults of the inputs usdlight reads."""

OPENPBR_DEFAULTS: Mapping[str, Any] = {
    "base_weight": 1.0,
    "base_color": (0.8, 0.8, 0.8),
    "base_metalness": 0.0,
    "specular_weight": 1.0,
    "specular_color": (1.0, 1.0, 1.0),
    "specular_roughness": 0.3,
    "specular_ior": 1.5,
    "coat_weight": 0.0,
    "coat_color": (1.0, 1.0, 1.0),
    "coat_roughness": 0.0,
    "emission_luminance": 0.0,
    "emission_color": (1.0, 1.0, 1.0),
    "geometry_opacity": 1.0,
    "transmission_weight": 0.0,
    "subsurface_weight": 0.0,
    "fuzz_weight": 0.0,
    "thin_film_weight": 0.0,
}
"""MaterialX 1.39 `ND_open_pbr_surface_surfaceshader` defaults of the inputs usdlight reads."""

GLTF_PBR_DEFAULTS: Mapping[str, Any] = {
    "base_color": (1.0, 1.0, 1.0),
    "metallic": 1.0,
    "roughness": 1.0,
    "occlusion": 1.0,
    "ior": 1.5,
    "specular": 1.0,
    "specular_color": (1.0, 1.0, 1.0),
    "alpha": 1.0,
    "alpha_mode": 0.0,
    "alpha_cutoff": 0.5,
    "emissive": (0.0, 0.0, 0.0),
    "emissive_strength": 1.0,
    "clearcoat": 0.0,
    "transmission": 0.0,
    "iridescence": 0.0,
    "sheen_color": (0.0, 0.0, 0.0),
    "thickness": 0.0,
}
"""MaterialX 1.39 `ND_gltf_pbr_surfaceshader` defaults of the inputs usdlight reads (glTF
2.0's own defaults: a white, fully metallic, fully rough surface)."""
GLTF_ALPHA_MODES = {0: "opaque", 1: "mask", 2: "blend"}
"""glTF `alphaMode` as MaterialX's gltf_pbr encodes it (`alpha_mode` integer)."""

MAYA_DEFAULTS: Mapping[str, Any] = {
    "color": (0.5, 0.5, 0.5),
    "diffuse": 0.8,
    "incandescence": (0.0, 0.0, 0.0),
    "transparency": (0.0, 0.0, 0.0),
    "specularColor": (0.5, 0.5, 0.5),
    "cosinePower": 20.0,
    "eccentricity": 0.3,
}
"""Maya's lambert / phong / blinn defaults (maya-usd writes the Maya attributes as inputs)."""
MIN_ECCENTRICITY = 1e-3
"""Blinn eccentricity floor: 4(1 - e²)/e² is 4e6 at 1e-3, already past the exponent cap."""

_INF = math.inf
_UNIT = (0.0, 1.0)
_NON_NEGATIVE = (0.0, _INF)
RANGES: Mapping[str, Mapping[str, tuple[float, float]]] = {
    "preview": {
        "diffuseColor": _UNIT,
        "specularColor": _UNIT,
        "emissiveColor": _NON_NEGATIVE,
        "metallic": _UNIT,
        "roughness": _UNIT,
        "clearcoat": _UNIT,
        "clearcoatRoughness": _UNIT,
        "opacity": _UNIT,
        "opacityThreshold": _UNIT,
        "occlusion": _UNIT,
        "ior": (0.0, _INF),
    },
    "standard_surface": {
        "base": _UNIT,
        "base_color": _UNIT,
        "metalness": _UNIT,
        "specular": _NON_NEGATIVE,
        "specular_color": _UNIT,
        "specular_roughness": _UNIT,
        "specular_IOR": (0.0, _INF),
        "coat": _UNIT,
        "coat_color": _UNIT,
        "coat_roughness": _UNIT,
        "emission": _NON_NEGATIVE,
        "emission_color": _NON_NEGATIVE,
        "opacity": _UNIT,
    },
    "maya": {
        "color": _UNIT,
        "diffuse": _UNIT,
        "incandescence": _NON_NEGATIVE,
        "transparency": _UNIT,
        "specularColor": _UNIT,
        "cosinePower": (2.0, _INF),
        "eccentricity": _UNIT,
    },
    "open_pbr_surface": {
        "base_weight": _UNIT,
        "base_color": _UNIT,
        "base_metalness": _UNIT,
        "specular_weight": _NON_NEGATIVE,
        "specular_color": _UNIT,
        "specular_roughness": _UNIT,
        "specular_ior": (0.0, _INF),
        "coat_weight": _UNIT,
        "coat_color": _UNIT,
        "coat_roughness": _UNIT,
        "emission_luminance": _NON_NEGATIVE,
        "emission_color": _NON_NEGATIVE,
        "geometry_opacity": _UNIT,
    },
    "gltf_pbr": {
        "base_color": _UNIT,
        "metallic": _UNIT,
        "roughness": _UNIT,
        "occlusion": _UNIT,
        "ior": (0.0, _INF),
        "specular": _UNIT,
        "specular_color": _NON_NEGATIVE,
        "alpha": _UNIT,
        "alpha_mode": (0.0, 2.0),
        "alpha_cutoff": _UNIT,
        "emissive": _UNIT,
        "emissive_strength": _NON_NEGATIVE,
        "clearcoat": _UNIT,
        "transmission": _UNIT,
        "iridescence": _UNIT,
        "sheen_color": _UNIT,
        "thickness": _NON_NEGATIVE,
    },
}
"""Valid ranges of the inputs each surface family reads. `ior` must be > 0 (the lower bound
is exclusive for IOR inputs: F0 = ((n − 1)/(n + 1))² is undefined at n = −1 and meaningless
below 0); every other bound is inclusive. Out-of-range values are clamped, non-finite ones
replaced by the fallback, and both are reported (MAT204)."""
_EXCLUSIVE_LOW = frozenset({"ior", "specular_IOR", "specular_ior"})


# --- what the caller supplies -------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TextureSample:
    """The mean of a texture file, linearized into the rendering space."""

    mean_rgb: RGB
    mean_alpha: float | None
    """None when the file has no alpha channel (UsdUVTexture then reads alpha 1)."""
    width: int
    height: int
    format: str
    color_space: str
    """The colour space the texels were decoded from (`Raw` for data)."""


TextureReader = Callable[[str, str], "TextureSample | str"]
"""(resolved path, source colour space token) -> the sample, or a one-line error."""
ColorConverter = Callable[[RGB, str], RGB]
"""(rgb, its colour space name) -> rgb in the rendering space."""
PrimvarLookup = Callable[[str], "PrimvarMean | None"]
TexcoordLookup = Callable[[str], "Sequence[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]]"]
"""(primvar name) -> for every bound mesh that has it: the (n_corners, 2) texture coordinate
of each face corner (`corner_texcoords`) and the mesh's faceVertexCounts."""


@dataclass(frozen=True, slots=True)
class MaterialEnv:
    """What normalizing a material needs from outside: textures, colours, primvars."""

    read_texture: TextureReader
    to_rendering: ColorConverter
    rendering_space: str = "lin_rec709_scene"
    primvar: PrimvarLookup = lambda _name: None
    texcoords: TexcoordLookup = lambda _name: ()


# --- results -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TextureUse:
    """A texture node the surface reads, and what came of reading it."""

    node: str
    """The texture shader's path."""
    feeds: tuple[str, ...]
    """The surface inputs it contributes to, e.g. ('diffuseColor',)."""
    authored: str | None
    """The `file` asset path as authored (None when no file is authored)."""
    resolved: str | None
    source_color_space: str
    """As authored (`auto`, `sRGB`, `raw`, a named space) or the MaterialX colorSpace."""
    status: str
    """`read`, `unresolved` (the asset does not resolve), `unreadable`, `no-file`."""
    error: str | None = None
    color_space: str | None = None
    """The colour space it was decoded from when read (`Raw` for data)."""
    mean: Vec | None = None
    """The value the node outputs on average (after scale/bias), or its fallback."""
    size: tuple[int, int] | None = None
    tiles: tuple[int, ...] = ()
    """The UDIM tiles read (a `<UDIM>` file); empty for a single file."""
    missing_tiles: tuple[int, ...] = ()
    """UDIM tiles the bound meshes' texture coordinates reach that have no file (MAT212)."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "node": self.node,
            "feeds": list(self.feeds),
            "file": self.authored,
            "resolved": self.resolved,
            "source_color_space": self.source_color_space,
            "color_space": self.color_space,
            "status": self.status,
            "error": self.error,
            "mean": list(self.mean) if self.mean is not None else None,
            "size": list(self.size) if self.size is not None else None,
        }


@dataclass(frozen=True, slots=True)
class InputProblem:
    """A surface input whose value is out of its range or not finite."""

    node: str
    input: str
    value: str
    """The offending value as text (it may be NaN)."""
    low: float
    high: float
    used: Vec
    """What the normalizer used instead (clamped value or fallback)."""
    nonfinite: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "node": self.node,
            "input": self.input,
            "value": self.value,
            "range": [self.low, self.high if math.isfinite(self.high) else None],
            "used": list(self.used),
            "nonfinite": self.nonfinite,
        }


@dataclass(frozen=True, slots=True)
class NormalizedMaterial:
    """One entry of the `materials` list of `usdlight.scene/1`."""

    path: str
    source: str
    """One of SOURCES."""
    ka: RGB
    kd: RGB
    ks: RGB
    p: float
    """Phong exponent for (R·e)^p."""
    p_blinn: float
    """Blinn exponent for (n·h)^p."""
    emission: RGB
    opacity: float
    approximations: tuple[str, ...] = ()
    opacity_threshold: float = 0.0
    opacity_mode: str = "transparent"
    workflow: str | None = None
    """`metallic` or `specular` for surfaces, None for fallbacks."""
    shader: str | None = None
    shader_id: str | None = None
    render_context: str | None = None
    textures: tuple[TextureUse, ...] = ()
    term_textures: tuple[TermTexture, ...] = ()
    """Terms a texture feeds, as per-pixel lookups for the previews (the numbers above stay
    the texture's mean: the model's numbers)."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "source": self.source,
            "ka": list(self.ka),
            "kd": list(self.kd),
            "ks": list(self.ks),
            "p": self.p,
            "p_blinn": self.p_blinn,
            "emission": list(self.emission),
            "opacity": self.opacity,
            "opacity_threshold": self.opacity_threshold,
            "opacity_mode": self.opacity_mode,
            "workflow": self.workflow,
            "shader": self.shader,
            "shader_id": self.shader_id,
            "render_context": self.render_context,
            "textures": [t.to_dict() for t in self.textures],
            "approximations": list(self.approximations),
        }


@dataclass(frozen=True, slots=True)
class UnsupportedSurface:
    context: str
    """The render context ('' universal, 'mtlx', 'arnold', ...)."""
    shader: str
    shader_id: str | None


@dataclass(frozen=True, slots=True)
class MaterialNormalization:
    """A Material, what it normalizes to, and everything that went wrong on the way."""

    raw: RawMaterial
    material: NormalizedMaterial
    unsupported: tuple[UnsupportedSurface, ...] = ()
    """Surfaces found in render contexts that usdlight cannot map (all of them when no
    supported surface exists; otherwise the ones ignored in favour of the supported one)."""
    unconnected: bool = False
    """No render context's surface output is connected to anything."""
    dangling: tuple[str, ...] = ()
    """Connections to prims that do not exist (or are not shading nodes)."""
    problems: tuple[InputProblem, ...] = ()
    textures: tuple[TextureUse, ...] = ()

    @property
    def path(self) -> str:
        return self.raw.path

    @property
    def usable(self) -> bool:
        """Whether a surface was found and mapped (else meshes fall back to displayColor)."""
        return self.material.source not in ("unsupported", "fallback")

    def location(self, prop: str | None = None) -> Location:
        return self.raw.location(prop)


# --- UsdPreviewSurface -> Phong -------------------------------------------------------------


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def fresnel_f0(ior: float) -> float:
    """Normal-incidence reflectance ((n − 1)/(n + 1))² of a dielectric; 0 at n = 1.

    Requires n > 0; tends to 1 as n grows (and as n → 0). Symmetric: f0(n) = f0(1/n)."""
    r = (ior - 1.0) / (ior + 1.0)
    return r * r


def blinn_exponent(roughness: float) -> float:
    """docs/model.md §4: `p_blinn = min(2/α² − 2, 1e6)`, `α = r²`, `r = clamp(roughness, 0.001, 1)`.

    Roughness 1 gives exactly 0; roughness 0 gives the cap. Never NaN for finite input."""
    r = _clamp(roughness, ROUGHNESS_FLOOR, 1.0)
    alpha = r * r
    return min(max(2.0 / (alpha * alpha) - 2.0, 0.0), MAX_BLINN_EXPONENT)


@dataclass(frozen=True, slots=True)
class PreviewInputs:
    """UsdPreviewSurface inputs after evaluation and range checks (all finite, in range)."""

    diffuse_color: RGB = (0.18, 0.18, 0.18)
    emissive_color: RGB = (0.0, 0.0, 0.0)
    use_specular_workflow: bool = False
    specular_color: RGB = (0.0, 0.0, 0.0)
    metallic: float = 0.0
    roughness: float = 0.5
    clearcoat: float = 0.0
    opacity: float = 1.0
    opacity_threshold: float = 0.0
    opacity_mode: str = "transparent"
    ior: float = 1.5
    occlusion: float = 1.0


@dataclass(frozen=True, slots=True)
class PhongTerms:
    ka: RGB
    kd: RGB
    ks: RGB
    p: float
    p_blinn: float
    emission: RGB
    opacity: float


def preview_to_phong(s: PreviewInputs) -> PhongTerms:
    """docs/model.md §4, both workflows.

    Metallic: `F0 = mix(F0_ior, diffuseColor, metallic)`; specular: `F0 = specularColor`,
    metallic 0. `k_d = diffuse · (1 − metallic) · (1 − F0) · occlusion`, `k_s = F0 ·
    occlusion`, `k_a = k_d`, `p = p_blinn / 4`.
    """
    if s.use_specular_workflow:
        metallic = 0.0
        f0: RGB = s.specular_color
    else:
        metallic = s.metallic
        base = fresnel_f0(s.ior)
        f0 = tuple(base + (d - base) * metallic for d in s.diffuse_color)  # type: ignore[assignment]
    kd: RGB = tuple(
        d * (1.0 - metallic) * (1.0 - f) * s.occlusion
        for d, f in zip(s.diffuse_color, f0, strict=True)
    )  # type: ignore[assignment]
    ks: RGB = tuple(f * s.occlusion for f in f0)  # type: ignore[assignment]
    p_blinn = blinn_exponent(s.roughness)
    return PhongTerms(
        ka=kd,
        kd=kd,
        ks=ks,
        p=p_blinn / 4.0,
        p_blinn=p_blinn,
        emission=s.emissive_color,
        opacity=s.opacity,
    )


def fallback_material(
    path: str, source: str, kd: RGB, opacity: float, approximations: Sequence[str] = ()
) -> NormalizedMaterial:
    """docs/model.md §4 fallbacks: `k_d` given, `k_s = 0`, `p = p_blinn = 0`, emission 0."""
    return NormalizedMaterial(
        path=path,
        source=source,
        ka=kd,
        kd=kd,
        ks=(0.0, 0.0, 0.0),
        p=0.0,
        p_blinn=0.0,
        emission=(0.0, 0.0, 0.0),
        opacity=opacity,
        approximations=tuple(approximations),
    )


# --- network evaluation ---------------------------------------------------------------------

_TYPE_WIDTHS = {
    "float": 1, "integer": 1, "int": 1, "boolean": 1, "bool": 1,
    "color3": 3, "color4": 4, "vector2": 2, "vector3": 3, "vector4": 4,
    "float2": 2, "float3": 3, "float4": 4, "normal": 3, "point": 3, "vector": 3,
}  # fmt: skip
_TYPE_NAME_WIDTHS = {
    "float": 1, "double": 1, "half": 1, "int": 1, "bool": 1,
    "float2": 2, "double2": 2, "half2": 2, "texCoord2f": 2,
    "float3": 3, "double3": 3, "half3": 3, "color3f": 3, "color3d": 3, "color3h": 3,
    "normal3f": 3, "point3f": 3, "vector3f": 3,
    "float4": 4, "double4": 4, "half4": 4, "color4f": 4, "color4d": 4, "color4h": 4,
}  # fmt: skip
_SWIZZLE = {"r": 0, "g": 1, "b": 2, "a": 3, "x": 0, "y": 1, "z": 2, "w": 3}


def _output_width(shader_id: str) -> int | None:
    """The output width a MaterialX / UsdPrimvarReader id names (its last type token)."""
    width = None
    for token in re.split(r"_", shader_id):
        stripped = re.sub(r"(FA|I)$", "", token) if token not in _TYPE_WIDTHS else token
        if stripped in _TYPE_WIDTHS:
            width = _TYPE_WIDTHS[stripped]
    return width


def _as_vec(value: Any) -> Vec | None:
    """A numeric value (scalar, tuple, bool) as a tuple of floats; None for anything else."""
    if isinstance(value, bool):
        return (1.0 if value else 0.0,)
    if isinstance(value, int | float):
        return (float(value),)
    if (
        isinstance(value, tuple)
        and value
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        return tuple(float(v) for v in value)
    return None


def fit(vec: Vec, width: int) -> Vec:
    """`vec` adapted to `width` as MaterialX's convert does: a scalar is repeated, longer
    vectors are cut, a colour3 -> colour4 gets alpha 1."""
    if len(vec) == width:
        return vec
    if len(vec) == 1:
        return vec * width
    if len(vec) > width:
        return vec[:width]
    return vec + (1.0,) * (width - len(vec))


def _mean(vec: Vec) -> float:
    return sum(vec) / len(vec)


def _fmt(vec: Vec) -> str:
    if len(vec) == 1:
        return f"{vec[0]:g}"
    return "(" + ", ".join(f"{v:g}" for v in vec) + ")"


@dataclass
class _Evaluator:
    """Evaluates one material network's inputs to plain values, collecting what it skipped."""

    raw: RawMaterial
    env: MaterialEnv
    notes: list[str] = field(default_factory=list)
    problems: list[InputProblem] = field(default_factory=list)
    textures: dict[str, TextureUse] = field(default_factory=dict)
    dangling: list[str] = field(default_factory=list)
    feeding: str = ""
    varying: bool = False
    """Whether the value being evaluated comes from a texture or primvar (not a constant)."""
    overrides: Mapping[str, Vec] = field(default_factory=dict)
    """Texture node path -> the RGBA output to use instead of reading it (how a term's
    dependence on one texture is measured: see `_term_textures`)."""
    lookups: dict[str, TextureLookup] = field(default_factory=dict)
    """Every texture node read, as a per-pixel lookup (texture coordinates, transform, wrap)."""

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    # values ---------------------------------------------------------------------------

    def node(self, path: str) -> ShaderNode | None:
        node = self.raw.nodes.get(path)
        if node is None and path not in self.dangling:
            self.dangling.append(path)
        return node

    def authored(self, inp: ShaderInput) -> Any:
        """An authored input value, colours converted into the rendering space."""
        value = inp.value
        vec = _as_vec(value)
        if vec is not None and inp.type_name.startswith("color") and len(vec) >= 3:
            space = inp.color_space or "lin_rec709_scene"
            if all(math.isfinite(v) for v in vec[:3]):
                rgb = self.env.to_rendering((vec[0], vec[1], vec[2]), space)
                return rgb + vec[3:]
        return value

    def input_value(self, node: ShaderNode, name: str, depth: int = 0) -> Any:
        """The value of `node`'s input `name`: connected source, else authored, else None."""
        inp = node.inputs.get(name)
        if inp is None:
            return None
        for conn in inp.connections[:1]:
            value = self.connection_value(conn, depth + 1)
            if value is not None:
                return value
            return self.authored(inp) if inp.value is not None else None
        return self.authored(inp) if inp.value is not None else None

    def connection_value(self, conn: Connection, depth: int) -> Any:
        if depth > _MAX_DEPTH:
            self.note(f"connection chain at {conn.source} is too deep (a cycle?): cut")
            return None
        src = self.node(conn.source)
        if src is None:
            return None
        if conn.kind == "input":  # an interface input of a NodeGraph or the Material
            return self.input_value(src, conn.name, depth)
        if src.kind != "Shader":  # a NodeGraph (or Material) output: follow it inside
            for inner in src.outputs.get(conn.name, ())[:1]:
                return self.connection_value(inner, depth + 1)
            return None
        return self.shader_output(src, conn.name, depth)

    def number(self, node: ShaderNode, name: str, default: Vec, depth: int) -> Vec:
        vec = _as_vec(self.input_value(node, name, depth))
        return fit(vec, len(default)) if vec is not None else default

    # shader nodes ---------------------------------------------------------------------

    def shader_output(self, node: ShaderNode, output: str, depth: int) -> Any:
        sid = node.shader_id or ""
        if sid == "UsdUVTexture":
            return self.uv_texture(node, output, depth)
        if sid.startswith("UsdPrimvarReader_"):
            name = self.input_value(node, "varname", depth)
            fallback = _as_vec(self.input_value(node, "fallback", depth))
            return self.primvar(str(name) if name else "", fallback, _output_width(sid) or 1)
        if sid in ("UsdTransform2d", "ND_UsdTransform2d_vector2"):
            return self.input_value(node, "in", depth)
        if sid.startswith("ND_UsdUVTexture"):  # MaterialX's UsdUVTexture, _23 included
            return self.uv_texture(node, output, depth, mtlx=True)
        if sid.startswith("ND_UsdPrimvarReader_"):
            name = self.input_value(node, "varname", depth)
            fallback = _as_vec(self.input_value(node, "fallback", depth))
            return self.primvar(str(name) if name else "", fallback, _output_width(sid) or 1)
        if sid in PASS_THROUGH:
            through, default = PASS_THROUGH[sid]
            value = self.input_value(node, through, depth)
            return value if value is not None else self.input_value(node, default, depth)
        if sid.startswith("ND_"):
            return self.mtlx_node(node, sid, depth, output)
        self.note(
            f"{self.feeding or 'an input'} is connected to {sid or 'an untyped shader'} "
            f"({node.path}), which usdlight does not evaluate: its fallback is used"
        )
        return None

    def primvar(self, name: str, fallback: Vec | None, width: int) -> Vec | None:
        pv = self.env.primvar(name) if name else None
        if pv is not None and pv.count > 0 and pv.mean:
            self.varying = True
            self.note(
                f"{self.feeding}: primvar {name!r} read as its mean over {pv.count} "
                "element(s) of the bound meshes"
            )
            return fit(pv.mean, width)
        self.note(f"{self.feeding}: primvar {name!r} not found on the bound meshes: fallback used")
        return fit(fallback, width) if fallback is not None else (0.0,) * width

    def texture(
        self,
        node: ShaderNode,
        asset: Any,
        space: str,
        fallback: Vec,
        scale: Vec,
        bias: Vec,
        lookup: TextureLookup | None = None,
    ) -> Vec:
        """A texture's mean RGBA (scale and bias applied to texels) or its fallback."""
        override = self.overrides.get(node.path)
        if override is not None:
            self.varying = True
            return override
        feeds = (self.feeding,) if self.feeding else ()
        previous = self.textures.get(node.path)
        if previous is not None:
            self.textures[node.path] = _add_feed(previous, self.feeding)
            if previous.status == "read" and previous.mean is not None:
                self.varying = True
                return previous.mean
            return fallback
        authored = asset.authored if isinstance(asset, AssetValue) else None
        resolved = asset.resolved if isinstance(asset, AssetValue) else None
        use = TextureUse(
            node=node.path,
            feeds=feeds,
            authored=authored,
            resolved=resolved,
            source_color_space=space,
            status="no-file",
            mean=fallback,
        )
        if not authored:
            self.note(f"{self.feeding}: texture {node.path} has no file: fallback used")
        elif resolved is None:
            udim = UDIM_TOKEN in authored
            error = "no tile of the <UDIM> pattern exists" if udim else "does not resolve"
            use = replace(use, status="unresolved", error=error)
        else:
            tiles = asset.tiles if isinstance(asset, AssetValue) else ()
            corners: list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]] = []
            if tiles:
                primvar = (lookup.primvar if lookup is not None else None) or "st"
                place = lookup or TextureLookup(node.path, "")
                corners = [(_placed(uv, place), n) for uv, n in self.env.texcoords(primvar)]
                use = replace(
                    use,
                    tiles=tuple(t for t, _ in tiles),
                    missing_tiles=_missing_tiles(tiles, [uv for uv, _ in corners]),
                )
            weights = udim_tile_areas(corners) if tiles else {}
            sample = self._sample(resolved, tiles, space, weights)
            if isinstance(sample, str):
                use = replace(use, status="unreadable", error=sample)
            else:
                alpha = sample.mean_alpha if sample.mean_alpha is not None else 1.0
                rgba = (*sample.mean_rgb, alpha)
                mean = tuple(v * s + b for v, s, b in zip(rgba, scale, bias, strict=True))
                use = replace(
                    use,
                    status="read",
                    color_space=sample.color_space,
                    mean=mean,
                    size=(sample.width, sample.height),
                )
                self.varying = True
                if lookup is not None:
                    self.lookups[node.path] = replace(
                        lookup, file=resolved, tiles=dict(tiles), fallback=_rgba(fallback)
                    )
                if tiles and self.feeding not in _IGNORED_INPUTS:
                    used = [t for t, _ in tiles if weights.get(t, 0.0) > 0.0]
                    how = (
                        f"the {len(used)} tile(s) the bound meshes use, each weighted by the UV "
                        "area of the faces on it (a face counts for the tile of its UV centroid)"
                        if used
                        else f"its {len(tiles)} tiles, each weighted equally (tile-count "
                        "weighting: no texture coordinates on the bound meshes reach a tile)"
                    )
                    self.note(
                        f"{self.feeding}: UDIM texture @{authored}@ read as the mean of {how}"
                    )
                elif self.feeding not in _IGNORED_INPUTS:
                    self.note(
                        f"{self.feeding}: texture @{authored}@ ({sample.width}x{sample.height}) "
                        "read as its mean"
                    )
        self.textures[node.path] = use
        return use.mean if use.mean is not None else fallback

    def _sample(
        self,
        resolved: str,
        tiles: tuple[tuple[int, str], ...],
        space: str,
        areas: Mapping[int, float],
    ) -> TextureSample | str:
        """One file's sample, or a UDIM texture's tile means weighted by the UV area the
        bound meshes put on each tile (`areas`; every tile equally when none is used)."""
        if not tiles:
            return self.env.read_texture(resolved, space)
        samples: list[TextureSample] = []
        weights: list[float] = []
        use_areas = any(areas.get(t, 0.0) > 0.0 for t, _ in tiles)
        for tile, path in tiles:
            one = self.env.read_texture(path, space)
            if isinstance(one, str):
                return f"UDIM tile {tile}: {one}"
            samples.append(one)
            weights.append(areas.get(tile, 0.0) if use_areas else 1.0)
        n = sum(weights)
        rgb: RGB = tuple(
            sum(x.mean_rgb[i] * w for x, w in zip(samples, weights, strict=True)) / n
            for i in range(3)
        )  # type: ignore[assignment]
        alphas = [x.mean_alpha for x in samples]
        alpha = (
            None
            if all(a is None for a in alphas)
            else sum((1.0 if a is None else a) * w for a, w in zip(alphas, weights, strict=True))
            / n
        )
        first = samples[0]
        return TextureSample(rgb, alpha, first.width, first.height, first.format,
                             first.color_space)  # fmt: skip

    def uv_texture(
        self, node: ShaderNode, output: str, depth: int, mtlx: bool = False
    ) -> Vec | None:
        asset = self.input_value(node, "file", depth)
        if mtlx:  # MaterialX has no sourceColorSpace: the file input's colour space
            file_input = node.inputs.get("file")
            space: Any = (file_input.color_space if file_input else None) or "raw"
        else:
            space = self.input_value(node, "sourceColorSpace", depth) or "auto"
        fallback = self.number(node, "fallback", (0.0, 0.0, 0.0, 1.0), depth)
        scale = self.number(node, "scale", (1.0, 1.0, 1.0, 1.0), depth)
        bias = self.number(node, "bias", (0.0, 0.0, 0.0, 0.0), depth)
        lookup = self.lookup(node, "st", str(space), scale, bias, depth)
        wrap_s = self.input_value(node, "wrapS", depth)
        wrap_t = self.input_value(node, "wrapT", depth)
        lookup = replace(
            lookup,
            wrap_s=_WRAPS.get(str(wrap_s), str(wrap_s)) if wrap_s else lookup.wrap_s,
            wrap_t=_WRAPS.get(str(wrap_t), str(wrap_t)) if wrap_t else lookup.wrap_t,
        )
        rgba = self.texture(node, asset, str(space), fallback, scale, bias, lookup)
        if output == "rgb":
            return rgba[:3]
        if output in _SWIZZLE and output in "rgba":
            return (rgba[_SWIZZLE[output]],)
        return rgba

    def mtlx_node(self, node: ShaderNode, sid: str, depth: int, output: str = "out") -> Vec | None:
        width = _output_width(sid) or 3
        kind = sid.split("_")[1] if "_" in sid else ""
        gltf = sid.startswith(("ND_gltf_image_", "ND_gltf_normalmap_", "ND_gltf_colorimage"))
        if kind in ("image", "tiledimage") or gltf:
            return self.mtlx_image(node, sid, width, depth, gltf, output)
        if kind == "geompropvalue":
            name = self.input_value(node, "geomprop", depth)
            fallback = _as_vec(self.input_value(node, "default", depth))
            return self.primvar(str(name) if name else "", fallback, width)
        if kind in ("constant", "dot"):
            vec = _as_vec(self.input_value(node, "value" if kind == "constant" else "in", depth))
            return fit(vec, width) if vec is not None else None
        if kind == "convert":
            vec = _as_vec(self.input_value(node, "in", depth))
            return fit(vec, width) if vec is not None else None
        if kind == "swizzle":
            vec = _as_vec(self.input_value(node, "in", depth))
            channels = str(self.input_value(node, "channels", depth) or "")
            if vec is None:
                return None
            out = [
                vec[_SWIZZLE[c]] if c in _SWIZZLE and _SWIZZLE[c] < len(vec) else float(c == "1")
                for c in channels
            ]
            return fit(tuple(out) or vec, width)
        if kind in ("multiply", "add", "subtract", "divide", "mix"):
            return self.mtlx_math(node, kind, width, depth)
        self.note(
            f"{self.feeding or 'an input'} is connected to {sid} ({node.path}), which "
            "usdlight does not evaluate: its fallback is used"
        )
        return None

    def mtlx_image(
        self, node: ShaderNode, sid: str, width: int, depth: int, gltf: bool, output: str
    ) -> Vec | None:
        """MaterialX image, tiledimage and glTF images (`gltf_image`: texel · factor;
        `gltf_colorimage`: texel · color · geomcolor, alpha on `outa`)."""
        asset = self.input_value(node, "file", depth)
        file_input = node.inputs.get("file")
        space = (file_input.color_space if file_input else None) or "raw"
        colorimage = sid == "ND_gltf_colorimage"
        if colorimage:
            width = 4
            color = self.number(node, "color", (1.0,) * 4, depth)
            geom = self.number(node, "geomcolor", (1.0,) * 4, depth)
            scale: Vec = tuple(a * b for a, b in zip(color, geom, strict=True))
        elif gltf and "factor" in node.inputs:
            scale = fit(self.number(node, "factor", (1.0,) * width, depth), 4)
        else:
            scale = (1.0,) * 4
        default = fit(self.number(node, "default", (0.0,) * width, depth), 4)
        if gltf:  # MaterialX's gltf_image graphs multiply the image node's result, default too
            default = tuple(d * k for d, k in zip(default, scale, strict=True))
        lookup = self.lookup(node, "texcoord", space, scale, (0.0,) * 4, depth)
        u_mode = self.input_value(node, "uaddressmode", depth)
        v_mode = self.input_value(node, "vaddressmode", depth)
        lookup = replace(
            lookup,
            wrap_s=_WRAPS.get(str(u_mode), "repeat") if u_mode else "repeat",
            wrap_t=_WRAPS.get(str(v_mode), "repeat") if v_mode else "repeat",
            output="rgb" if width >= 3 else "r",
        )
        if sid.startswith("ND_tiledimage_"):
            lookup = self.tiled(node, lookup, depth)
        rgba = self.texture(node, asset, space, default, scale, (0.0,) * 4, lookup)
        if colorimage:
            return (rgba[3],) if output == "outa" else rgba[:3]
        return fit(rgba, width) if width != 4 else rgba

    def tiled(self, node: ShaderNode, lookup: TextureLookup, depth: int) -> TextureLookup:
        """MaterialX tiledimage's placement after the reader's: st' = (st · uvtiling −
        uvoffset) / realworldimagesize · realworldtilesize (`NG_tiledimage_*`), folded into
        the lookup's scale and translation (exact unless a rotation precedes an unequal
        tiling, which a scale-then-rotate transform cannot hold: then said, and dropped)."""
        tiling = _pair(self.number(node, "uvtiling", (1.0, 1.0), depth))
        offset = _pair(self.number(node, "uvoffset", (0.0, 0.0), depth))
        image = _pair(self.number(node, "realworldimagesize", (1.0, 1.0), depth))
        tile = _pair(self.number(node, "realworldtilesize", (1.0, 1.0), depth))
        k = tuple(t * w / i if i != 0.0 else t for t, w, i in zip(tiling, tile, image, strict=True))
        shift = tuple(
            -o * w / i if i != 0.0 else -o for o, w, i in zip(offset, tile, image, strict=True)
        )
        if lookup.rotation_deg != 0.0 and k[0] != k[1]:
            self.note(f"{node.path}: unequal uvtiling after a rotation: previews ignore the tiling")
            return lookup
        return replace(
            lookup,
            scale_st=(lookup.scale_st[0] * k[0], lookup.scale_st[1] * k[1]),
            translation_st=(
                lookup.translation_st[0] * k[0] + shift[0],
                lookup.translation_st[1] * k[1] + shift[1],
            ),
        )

    def lookup(
        self, node: ShaderNode, coord: str, space: str, scale: Vec, bias: Vec, depth: int
    ) -> TextureLookup:
        """The texture coordinates a texture node reads: the primvar reader (UsdPrimvarReader,
        MaterialX geompropvalue / texcoord) and a UsdTransform2d between them."""
        primvar: str | None = None
        scale_st, rotation, translation = (1.0, 1.0), 0.0, (0.0, 0.0)
        inp = node.inputs.get(coord)
        conn = inp.connections[0] if inp is not None and inp.connections else None
        for _ in range(_MAX_DEPTH):
            if conn is None:
                break
            src = self.raw.nodes.get(conn.source)
            if src is None:
                break
            if conn.kind == "input" or src.kind != "Shader":
                nxt = src.inputs.get(conn.name) if conn.kind == "input" else None
                outs = nxt.connections if nxt is not None else src.outputs.get(conn.name, ())
                conn = outs[0] if outs else None
                continue
            sid = src.shader_id or ""
            if sid in ("UsdTransform2d", "ND_UsdTransform2d_vector2"):
                scale_st = _pair(self.number(src, "scale", (1.0, 1.0), depth))
                rotation = self.number(src, "rotation", (0.0,), depth)[0]
                translation = _pair(self.number(src, "translation", (0.0, 0.0), depth))
                nxt = src.inputs.get("in")
                conn = nxt.connections[0] if nxt is not None and nxt.connections else None
                continue
            if "PrimvarReader" in sid:
                name = self.input_value(src, "varname", depth)
                primvar = str(name) if isinstance(name, str) and name else None
            elif "geompropvalue" in sid:
                name = self.input_value(src, "geomprop", depth)
                primvar = str(name) if isinstance(name, str) and name else None
            elif sid.startswith("ND_texcoord_"):
                primvar = "st"
            break
        return TextureLookup(
            node=node.path,
            file="",
            primvar=primvar,
            scale_st=scale_st,
            rotation_deg=rotation,
            translation_st=translation,
            source_color_space=space,
            scale=_rgba(scale),
            bias=_rgba(bias),
        )

    def mtlx_math(self, node: ShaderNode, kind: str, width: int, depth: int) -> Vec | None:
        names = ("bg", "fg", "mix") if kind == "mix" else ("in1", "in2")
        defaults = {
            "mix": (0.0,),
            "in1": (0.0,),
            "in2": (1.0,) if kind in ("multiply", "divide") else (0.0,),
            "bg": (0.0,),
            "fg": (0.0,),
        }
        before = self.varying
        parts: list[Vec] = []
        varying = 0
        for name in names:
            self.varying = False
            vec = _as_vec(self.input_value(node, name, depth))
            varying += self.varying
            parts.append(fit(vec if vec is not None else defaults[name], width))
        self.varying = before or varying > 0
        if varying > 1:
            self.note(
                f"{self.feeding}: {kind} of two varying values ({node.path}) taken as the "
                f"{kind} of their means"
            )
        a, b = parts[0], parts[1]
        if kind == "multiply":
            return tuple(x * y for x, y in zip(a, b, strict=True))
        if kind == "add":
            return tuple(x + y for x, y in zip(a, b, strict=True))
        if kind == "subtract":
            return tuple(x - y for x, y in zip(a, b, strict=True))
        if kind == "divide":
            return tuple(x / y if y != 0.0 else 0.0 for x, y in zip(a, b, strict=True))
        m = parts[2]
        return tuple(x * (1.0 - t) + y * t for x, y, t in zip(a, b, m, strict=True))

    # surface inputs -------------------------------------------------------------------

    def surface_input(
        self, node: ShaderNode, name: str, default: Any, family: str
    ) -> tuple[Any, bool]:
        """A surface input's value (range-checked for numbers) and whether it varies."""
        self.feeding, self.varying = name, False
        raw = self.input_value(node, name)
        varying = self.varying
        self.feeding = ""
        if isinstance(default, str):
            return (str(raw) if isinstance(raw, str) and raw else default), False
        vec = _as_vec(raw)
        want = len(default) if isinstance(default, tuple) else 1
        fallback: Vec = default if isinstance(default, tuple) else (float(default),)
        if vec is None:
            return (default, varying)
        vec = fit(vec, want)
        rng = RANGES[family].get(name)
        # A constant is judged as authored, in its own colour space: a saturated ACEScg red
        # is a valid colour even though it is outside Rec.709 once converted.
        inp = node.inputs.get(name)
        as_authored = _as_vec(inp.value) if inp and not inp.connections else None
        judged = fit(as_authored, want) if as_authored is not None else vec
        if not all(math.isfinite(v) for v in judged + vec):
            low, high = rng or (-_INF, _INF)
            self.problems.append(InputProblem(node.path, name, _fmt(judged), low, high,
                                              fallback, True))  # fmt: skip
            vec = fallback
        elif rng is not None:
            lo, hi = rng
            clamped = tuple(_clamp(v, lo, hi) for v in vec)
            if _outside(name, judged, lo, hi):
                used = fallback if name in _EXCLUSIVE_LOW else clamped
                self.problems.append(InputProblem(node.path, name, _fmt(judged), lo, hi, used))
                vec = used
            elif _outside(name, vec, lo, hi):
                self.note(f"{name} {_fmt(vec)} is outside the rendering gamut: clamped")
                vec = fallback if name in _EXCLUSIVE_LOW else clamped
        return (vec if isinstance(default, tuple) else vec[0]), varying

    def connected(self, node: ShaderNode, name: str) -> bool:
        inp = node.inputs.get(name)
        return bool(inp and inp.connections)


_WRAPS: Mapping[str, str] = {
    "periodic": "repeat",
    "repeat": "repeat",
    "mirror": "mirror",
    "clamp": "clamp",
    "constant": "black",
    "black": "black",
    "useMetadata": "useMetadata",
}
"""UsdUVTexture wrap tokens and MaterialX address modes -> TextureLookup's wrap tokens."""
UDIM_COLUMNS = 10
"""A UDIM row holds 10 tiles (1001-1010): u in [0, 10)."""


def _pair(vec: Vec) -> tuple[float, float]:
    v = fit(vec, 2)
    return (v[0], v[1])


def _rgba(vec: Vec) -> RGBA:
    v = fit(vec, 4)
    return (v[0], v[1], v[2], v[3])


def corner_texcoords(mesh: MeshRecord, data: PrimvarData) -> np.ndarray[Any, Any] | None:
    """A texture-coordinate primvar as one (u, v) per face corner (float64), whatever its
    interpolation and indexing; None when its size does not fit the mesh's topology."""
    values = np.asarray(data.values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 2:
        return None
    if data.indices is not None:
        idx = np.asarray(data.indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= len(values)):
            return None
        values = values[idx]
    n_corners = int(mesh.face_vertex_indices.shape[0])
    kind = data.interpolation
    if kind == "faceVarying" and len(values) == n_corners:
        return values
    if kind in ("vertex", "varying") and len(values) == mesh.n_points:
        fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
        if fvi.size and (fvi.min() < 0 or fvi.max() >= len(values)):
            return None
        return values[fvi]
    if kind == "uniform" and len(values) == mesh.n_faces:
        return np.repeat(values, np.asarray(mesh.face_vertex_counts, dtype=np.int64), axis=0)
    if kind == "constant" and len(values) >= 1:
        return np.broadcast_to(values[0], (n_corners, 2))
    return None


def _placed(uv: np.ndarray[Any, Any], lookup: TextureLookup) -> np.ndarray[Any, Any]:
    """UsdTransform2d applied to texture coordinates: st' = R(rotation) · (S · st) + T."""
    identity = (lookup.scale_st, lookup.rotation_deg, lookup.translation_st)
    if identity == ((1.0, 1.0), 0.0, (0.0, 0.0)):
        return uv
    angle = math.radians(lookup.rotation_deg)
    c, s = math.cos(angle), math.sin(angle)
    su = uv[:, 0] * lookup.scale_st[0]
    sv = uv[:, 1] * lookup.scale_st[1]
    return np.stack(
        (c * su - s * sv + lookup.translation_st[0], s * su + c * sv + lookup.translation_st[1]),
        axis=1,
    )


def udim_tile_areas(
    meshes: Sequence[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]],
) -> dict[int, float]:
    """UV area per UDIM tile over every face of `meshes` ((corner uv, faceVertexCounts) each):
    each face's shoelace area in UV goes wholly to the tile of its corners' centroid (a face
    straddling a tile edge is not split)."""
    totals: dict[int, float] = {}
    for uv, counts_in in meshes:
        counts = np.asarray(counts_in, dtype=np.int64)
        if int(counts.sum()) != len(uv) or not len(uv) or (counts < 0).any():
            continue
        keep = counts > 0
        counts = counts[keep]
        starts = np.cumsum(counts) - counts
        nxt = np.arange(1, len(uv) + 1)
        nxt[starts + counts - 1] = starts
        cross = uv[:, 0] * uv[nxt, 1] - uv[nxt, 0] * uv[:, 1]
        area = 0.5 * np.abs(np.add.reduceat(cross, starts))
        centre = np.add.reduceat(uv, starts, axis=0) / counts[:, None]
        ok = (
            np.isfinite(area)
            & (centre[:, 0] >= 0.0)
            & (centre[:, 0] < UDIM_COLUMNS)
            & (centre[:, 1] >= 0.0)
        )
        cells = np.floor(centre[ok]).astype(np.int64)
        ids = 1001 + cells[:, 0] + UDIM_COLUMNS * cells[:, 1]
        found, inverse = np.unique(ids, return_inverse=True)
        sums = np.bincount(inverse, weights=area[ok], minlength=len(found))
        for tile, value in zip(found.tolist(), sums.tolist(), strict=True):
            totals[tile] = totals.get(tile, 0.0) + value
    return totals


def _missing_tiles(
    tiles: Sequence[tuple[int, str]], texcoords: Sequence[np.ndarray[Any, Any]]
) -> tuple[int, ...]:
    """UDIM tiles the texture coordinates reach that have no file.

    A coordinate on a tile edge belongs to the tile below / left of it (`ceil(u) − 1`), so
    the usual [0, 1] square is tile 1001 alone; coordinates outside u in [0, 10), v >= 0
    address no tile and are ignored."""
    used: set[int] = set()
    for values in texcoords:
        uv = np.asarray(values, dtype=np.float64).reshape(-1, 2)
        uv = uv[np.isfinite(uv).all(axis=1)]
        cells = np.maximum(np.ceil(uv) - 1.0, 0.0)
        ok = (uv[:, 0] >= 0.0) & (uv[:, 0] < UDIM_COLUMNS) & (uv[:, 1] >= 0.0)
        ids = 1001 + cells[ok, 0].astype(np.int64) + UDIM_COLUMNS * cells[ok, 1].astype(np.int64)
        used.update(int(t) for t in np.unique(ids))
    have = {t for t, _ in tiles}
    return tuple(sorted(used - have))


def _outside(name: str, vec: Vec, lo: float, hi: float) -> bool:
    if name in _EXCLUSIVE_LOW:
        return any(v <= lo or v > hi for v in vec)
    return any(v < lo or v > hi for v in vec)


def _add_feed(use: TextureUse, feeding: str) -> TextureUse:
    if not feeding or feeding in use.feeds:
        return use
    return replace(use, feeds=(*use.feeds, feeding))


# --- surfaces -------------------------------------------------------------------------------


def _preview_inputs(ev: _Evaluator, node: ShaderNode) -> PreviewInputs:
    def get(name: str) -> Any:
        return ev.surface_input(node, name, PREVIEW_FALLBACKS[name], "preview")[0]

    workflow = get("useSpecularWorkflow")
    inputs = PreviewInputs(
        diffuse_color=get("diffuseColor"),
        emissive_color=get("emissiveColor"),
        use_specular_workflow=bool(round(workflow)) if isinstance(workflow, float) else False,
        specular_color=get("specularColor"),
        metallic=get("metallic"),
        roughness=get("roughness"),
        clearcoat=get("clearcoat"),
        opacity=get("opacity"),
        opacity_threshold=get("opacityThreshold"),
        opacity_mode=get("opacityMode"),
        ior=get("ior"),
        occlusion=get("occlusion"),
    )
    if inputs.clearcoat > 0.0:
        ev.note(f"clearcoat {inputs.clearcoat:g} ignored: the model has one specular lobe")
    for name, what in (("normal", "normal map"), ("displacement", "displacement")):
        if ev.connected(node, name):
            ev.feeding = name
            ev.input_value(node, name)  # records the texture (MAT203, MAT207)
            ev.feeding = ""
            ev.note(f"{what} ignored: the model shades with the mesh normals")
    return inputs


def _mtlx_inputs(
    ev: _Evaluator, node: ShaderNode, family: str, defaults: Mapping[str, Any]
) -> dict[str, Any]:
    return {
        name: ev.surface_input(node, name, default, family)[0] for name, default in defaults.items()
    }


def _mix3(a: Vec, b: Vec, t: float) -> Vec:
    return tuple(x * (1.0 - t) + y * t for x, y in zip(a, b, strict=True))


def _standard_to_preview(ev: _Evaluator, s: Mapping[str, Any]) -> PreviewInputs:
    """MaterialX's `NG_standard_surface_to_UsdPreviewSurface`, input for input."""
    coat_attenuation = _mix3((1.0, 1.0, 1.0), s["coat_color"], s["coat"])
    diffuse = tuple(
        c * s["base"] * a for c, a in zip(s["base_color"], coat_attenuation, strict=True)
    )
    clearcoat = _mean(tuple(c * s["coat"] for c in s["coat_color"]))
    if s["specular"] != 1.0 or s["specular_color"] != (1.0, 1.0, 1.0):
        ev.note("specular weight and colour are not mapped (MaterialX's translation drops them)")
    for name in ("transmission", "subsurface", "sheen", "thin_film_thickness"):
        if s.get(name, 0.0) > 0.0:
            ev.note(f"{name} ignored: local illumination has no such lobe")
    if clearcoat > 0.0:
        ev.note(f"coat {clearcoat:g} ignored: the model has one specular lobe")
    return PreviewInputs(
        diffuse_color=diffuse,
        emissive_color=tuple(c * s["emission"] for c in s["emission_color"]),
        metallic=s["metalness"],
        roughness=s["specular_roughness"],
        clearcoat=clearcoat,
        opacity=_mean(s["opacity"]),
        ior=s["specular_IOR"],
    )


def _gltf_to_preview(ev: _Evaluator, node: ShaderNode, g: Mapping[str, Any]) -> PreviewInputs:
    """MaterialX's glTF PBR (the metal-roughness model UsdPreviewSurface's metallic workflow
    is): base_color, metallic, roughness, occlusion and ior map one to one; emissive ·
    emissive_strength is the emission; alpha counts in `blend` and `mask` mode (mask: the
    cutoff is the opacity threshold)."""
    for name in ("transmission", "iridescence", "thickness"):
        if g[name] > 0.0:
            ev.note(f"{name} ignored: local illumination has no such lobe")
    if any(c > 0.0 for c in g["sheen_color"]):
        ev.note("sheen ignored: local illumination has no such lobe")
    if g["specular"] != 1.0 or g["specular_color"] != (1.0, 1.0, 1.0):
        ev.note("specular and specular_color (KHR_materials_specular) are not mapped")
    if g["clearcoat"] > 0.0:
        ev.note(f"clearcoat {g['clearcoat']:g} ignored: the model has one specular lobe")
    mode = GLTF_ALPHA_MODES.get(round(g["alpha_mode"]), "opaque")
    if mode == "opaque" and g["alpha"] < 1.0:
        ev.note(f"alpha {g['alpha']:g} ignored: alpha_mode is opaque")
    if ev.connected(node, "normal"):
        ev.feeding = "normal"
        ev.input_value(node, "normal")  # records the texture (MAT203, MAT207)
        ev.feeding = ""
        ev.note("normal map ignored: the model shades with the mesh normals")
    return PreviewInputs(
        diffuse_color=g["base_color"],
        emissive_color=tuple(c * g["emissive_strength"] for c in g["emissive"]),
        metallic=g["metallic"],
        roughness=g["roughness"],
        clearcoat=g["clearcoat"],
        opacity=g["alpha"] if mode != "opaque" else 1.0,
        opacity_threshold=g["alpha_cutoff"] if mode == "mask" else 0.0,
        ior=g["ior"],
        occlusion=g["occlusion"],
    )


def _openpbr_to_standard(ev: _Evaluator, o: Mapping[str, Any]) -> dict[str, Any]:
    """MaterialX's `NG_open_pbr_surface_to_standard_surface` for the inputs read here."""
    for name in ("transmission_weight", "subsurface_weight", "fuzz_weight", "thin_film_weight"):
        if o[name] > 0.0:
            ev.note(f"{name} ignored: local illumination has no such lobe")
    return {
        "base": o["base_weight"],
        "base_color": o["base_color"],
        "metalness": o["base_metalness"],
        "specular": o["specular_weight"],
        "specular_color": o["specular_color"],
        "specular_roughness": o["specular_roughness"] * (1.0 - o["coat_weight"])
        + o["coat_roughness"] * o["coat_weight"],
        "specular_IOR": o["specular_ior"],
        "coat": o["coat_weight"],
        "coat_color": o["coat_color"],
        "coat_roughness": o["coat_roughness"],
        "emission": o["emission_luminance"],
        "emission_color": o["emission_color"],
        "opacity": (o["geometry_opacity"],) * 3,
    }


def maya_blinn_exponent(eccentricity: float) -> float:
    """Maya blinn's eccentricity `e` as a Blinn exponent: `4 (1 − e²) / e²`, capped at 1e6.

    Maya's blinn uses the Trowbridge-Reitz distribution `D = (e² / (1 − (1 − e²) cos²α))²`;
    near its peak `D ≈ 1 − 2 (1 − e²)/e² · α²`, and `cos^n α ≈ 1 − n α²/2`, so the exponent
    with the same curvature at the peak is `n = 4 (1 − e²)/e²` (0.3 gives 40.4)."""
    e = _clamp(eccentricity, MIN_ECCENTRICITY, 1.0)
    return min(4.0 * (1.0 - e * e) / (e * e), MAX_BLINN_EXPONENT)


def _maya_terms(ev: _Evaluator, node: ShaderNode, sid: str) -> PhongTerms:
    """maya-usd's lambert / phong / blinn: the lecture's model as Maya evaluates it.

    `k_d = color · diffuse`, `k_s = specularColor` (no Fresnel), phong's `cosinePower` is the
    Phong exponent itself (`p_blinn = 4 p`), blinn's eccentricity becomes `p_blinn` by
    `maya_blinn_exponent`, `emission = incandescence`, `opacity = 1 − mean(transparency)`."""
    names = ["color", "diffuse", "incandescence", "transparency"]
    if sid != MAYA_LAMBERT:
        names += ["specularColor", "cosinePower" if sid == MAYA_PHONG else "eccentricity"]
    v = {name: ev.surface_input(node, name, MAYA_DEFAULTS[name], "maya")[0] for name in names}
    kd: RGB = tuple(c * v["diffuse"] for c in v["color"])
    opacity = 1.0 - _mean(v["transparency"])
    if sid == MAYA_LAMBERT:
        ks: RGB = (0.0, 0.0, 0.0)
        p = p_blinn = 0.0
    elif sid == MAYA_PHONG:
        ks = v["specularColor"]
        p = min(v["cosinePower"], MAX_BLINN_EXPONENT / 4.0)
        p_blinn = 4.0 * p
    else:
        ks = v["specularColor"]
        p_blinn = maya_blinn_exponent(v["eccentricity"])
        p = p_blinn / 4.0
        ev.note("blinn eccentricity read as a Blinn exponent; specularRollOff ignored")
    if sid != MAYA_LAMBERT:
        ev.note(
            "Maya's specular is not energy-normalized: compare with the lecture-exact evaluation"
        )
    return PhongTerms(kd, kd, ks, p, p_blinn, v["incandescence"], opacity)


def _find_surface(
    raw: RawMaterial, ev: _Evaluator
) -> tuple[ShaderNode | None, str | None, list[UnsupportedSurface], bool]:
    """(supported surface shader, its context, unsupported ones, whether any was connected)."""
    contexts = [c for c in _CONTEXT_ORDER if c in raw.surface_outputs]
    contexts += sorted(c for c in raw.surface_outputs if c not in _CONTEXT_ORDER)
    chosen: tuple[ShaderNode, str] | None = None
    unsupported: list[UnsupportedSurface] = []
    connected = False
    for context in contexts:
        for conn in raw.surface_outputs[context][:1]:
            connected = True
            node = _follow_to_shader(raw, conn, ev)
            if node is None:
                continue
            if node.shader_id in SUPPORTED_SURFACES:
                if chosen is None:
                    chosen = (node, context)
            else:
                unsupported.append(UnsupportedSurface(context, node.path, node.shader_id))
    if chosen is None:
        return None, None, unsupported, connected
    return chosen[0], chosen[1], unsupported, connected


def _follow_to_shader(raw: RawMaterial, conn: Connection, ev: _Evaluator) -> ShaderNode | None:
    for _ in range(_MAX_DEPTH):
        node = ev.node(conn.source)
        if node is None:
            return None
        if node.kind == "Shader":
            return node
        nxt = node.outputs.get(conn.name, ())
        if not nxt:
            return None
        conn = nxt[0]
    return None


def _surface_terms(
    ev: _Evaluator, shader: ShaderNode, sid: str
) -> tuple[PreviewInputs, PhongTerms]:
    """A supported surface shader's UsdPreviewSurface inputs and Phong terms."""
    if sid in MAYA_SURFACES:
        terms = _maya_terms(ev, shader, sid)
        return PreviewInputs(use_specular_workflow=True, opacity=terms.opacity), terms
    if sid in (PREVIEW_SURFACE, MTLX_PREVIEW):
        inputs = _preview_inputs(ev, shader)
    elif sid == MTLX_STANDARD:
        values = _mtlx_inputs(ev, shader, "standard_surface", STANDARD_SURFACE_DEFAULTS)
        inputs = _standard_to_preview(ev, values)
    elif sid == MTLX_GLTF_PBR:
        inputs = _gltf_to_preview(
            ev, shader, _mtlx_inputs(ev, shader, "gltf_pbr", GLTF_PBR_DEFAULTS)
        )
    else:
        values = _mtlx_inputs(ev, shader, "open_pbr_surface", OPENPBR_DEFAULTS)
        inputs = _standard_to_preview(ev, _openpbr_to_standard(ev, values))
    return inputs, preview_to_phong(inputs)


AFFINE_TOLERANCE = 1e-9
"""How far a term may be from affine in a texture's output and still be called affine.
The terms are O(1) sums and products of float64s, so an affine chain agrees to ~1e-15; a
non-affine one (metallic inside F0, a product of two textures) misses by >= 1e-3 at the
midpoint for any texture that actually changes the term."""
_PER_PIXEL_TERMS = ("kd", "ks", "roughness")


def _terms_at(
    raw: RawMaterial, env: MaterialEnv, shader: ShaderNode, sid: str, overrides: Mapping[str, Vec]
) -> dict[str, np.ndarray[Any, Any]]:
    """kd, ks and roughness with some textures' outputs replaced (a throw-away evaluation)."""
    ev = _Evaluator(raw, env, overrides=overrides)
    inputs, terms = _surface_terms(ev, shader, sid)
    out = {"kd": np.array(terms.kd, dtype=np.float64), "ks": np.array(terms.ks, dtype=np.float64)}
    if sid not in MAYA_SURFACES:
        out["roughness"] = np.full(3, inputs.roughness, dtype=np.float64)
    return out


def _term_textures(
    raw: RawMaterial, env: MaterialEnv, shader: ShaderNode, sid: str, ev: _Evaluator
) -> tuple[TermTexture, ...]:
    """kd, ks and roughness as affine functions of the one texture that feeds each.

    The translator is evaluated again with a texture's output replaced by 0, by each unit
    channel and by 0.5 everywhere: the differences are the gains per channel, the value at 0
    the offset, and the midpoint proves the map affine (to AFFINE_TOLERANCE). A term that
    depends on two textures, on mixed channels, or non-affinely (e.g. kd on a textured
    metallic, through F0) is left out and said in `approximations`."""
    if not ev.lookups:
        return ()
    deps: dict[str, list[tuple[str, list[int], list[np.ndarray[Any, Any]], bool]]] = {}
    for path in sorted(ev.lookups):
        zero = _terms_at(raw, env, shader, sid, {path: (0.0,) * 4})
        units = []
        for c in range(4):
            unit = tuple(1.0 if i == c else 0.0 for i in range(4))
            units.append(_terms_at(raw, env, shader, sid, {path: unit}))
        half = _terms_at(raw, env, shader, sid, {path: (0.5,) * 4})
        for term in zero:
            gains = [units[c][term] - zero[term] for c in range(4)]
            channels = [c for c in range(4) if np.max(np.abs(gains[c])) > AFFINE_TOLERANCE]
            if not channels:
                continue
            predicted = zero[term] + 0.5 * sum(gains)
            affine = bool(np.max(np.abs(half[term] - predicted)) <= AFFINE_TOLERANCE)
            deps.setdefault(term, []).append((path, channels, gains, affine))
    out: list[TermTexture] = []
    for term in _PER_PIXEL_TERMS:
        found = deps.get(term, [])
        if not found:
            continue
        if len(found) > 1:
            names = ", ".join(p for p, *_ in found)
            ev.note(f"{term} depends on {len(found)} textures ({names}): previews shade it "
                    "with its mean")  # fmt: skip
            continue
        path, channels, gains, affine = found[0]
        zero_value = _terms_at(raw, env, shader, sid, {path: (0.0,) * 4})[term]
        diagonal = (
            channels
            and set(channels) <= {0, 1, 2}
            and all(np.max(np.abs(np.delete(gains[c], c))) <= AFFINE_TOLERANCE for c in channels)
        )
        if not affine:
            ev.note(f"{term} depends non-affinely on texture {path}: previews shade it with "
                    "its mean")  # fmt: skip
            continue
        if len(channels) == 1:
            output, gain = "rgba"[channels[0]], gains[channels[0]]
        elif diagonal and term != "roughness":
            output = "rgb"
            gain = np.array([gains[c][c] if c in channels else 0.0 for c in range(3)])
        else:
            ev.note(f"{term} mixes channels of texture {path}: previews shade it with its mean")
            continue
        lookup = replace(ev.lookups[path], output=output)
        out.append(
            TermTexture(
                term=term,
                lookup=lookup,
                offset=(float(zero_value[0]), float(zero_value[1]), float(zero_value[2])),
                gain=(float(gain[0]), float(gain[1]), float(gain[2])),
            )
        )
    return tuple(out)


def normalize_material(raw: RawMaterial, env: MaterialEnv) -> MaterialNormalization:
    """One Material -> its Phong terms (docs/model.md §4) with every approximation named."""
    ev = _Evaluator(raw, env)
    shader, context, unsupported, connected = _find_surface(raw, ev)
    if shader is None:
        if unsupported:
            ids = ", ".join(sorted({u.shader_id or "(no id)" for u in unsupported}))
            why = f"surface shader {ids} cannot be mapped: meshes fall back to displayColor"
        elif connected:
            why = "the surface output leads to no shader: meshes fall back to displayColor"
        else:
            why = "no surface shader is connected: meshes fall back to displayColor"
        material = fallback_material(
            raw.path,
            "unsupported",
            (DEFAULT_DIFFUSE,) * 3,
            1.0,
            [why],
        )
        return MaterialNormalization(
            raw=raw,
            material=material,
            unsupported=tuple(unsupported),
            unconnected=not connected,
            dangling=tuple(ev.dangling),
        )
    sid = shader.shader_id or ""
    source = PREVIEW_SURFACE if sid == PREVIEW_SURFACE else "MaterialX"
    inputs, terms = _surface_terms(ev, shader, sid)
    term_textures = _term_textures(raw, env, shader, sid, ev)
    for u in unsupported:
        ev.note(f"{u.context or 'universal'} surface {u.shader_id} ignored for {sid}")
    if inputs.opacity_threshold > 0.0:
        ev.note(f"opacityThreshold {inputs.opacity_threshold:g}: cut-out where opacity is below it")
    material = NormalizedMaterial(
        path=raw.path,
        source=source,
        ka=terms.ka,
        kd=terms.kd,
        ks=terms.ks,
        p=terms.p,
        p_blinn=terms.p_blinn,
        emission=terms.emission,
        opacity=terms.opacity,
        approximations=tuple(ev.notes),
        opacity_threshold=inputs.opacity_threshold,
        opacity_mode=inputs.opacity_mode,
        workflow="specular" if inputs.use_specular_workflow else "metallic",
        shader=shader.path,
        shader_id=sid,
        render_context=context,
        textures=tuple(ev.textures.values()),
        term_textures=term_textures,
    )
    return MaterialNormalization(
        raw=raw,
        material=material,
        unsupported=tuple(unsupported),
        dangling=tuple(ev.dangling),
        problems=tuple(ev.problems),
        textures=tuple(ev.textures.values()),
    )


# --- meshes -> materials --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class SubsetShading:
    path: str
    family: str
    binding: BindingRecord | None
    material: str | None
    """The bound material used for the subset's faces (None: not bound or unresolved)."""
    faces: int
    counts: bool
    """Whether the subset is honoured by renderers (family `materialBind`, face elements)."""


@dataclass(frozen=True, slots=True)
class MeshShading:
    """Which material each part of a mesh gets, and the fallback it needs, if any."""

    mesh: MeshRecord
    binding: BindingRecord | None
    material: str | None
    """The `meshes[].material` of docs/contract.md: the usable bound material, or None."""
    bound_material: str | None
    """The bound Material (usable or not), None when nothing resolves."""
    subsets: tuple[SubsetShading, ...]
    uncovered_faces: int
    """Faces that get neither the mesh's usable material nor a subset's."""
    fallback: NormalizedMaterial | None
    """The displayColor / default entry (path = the mesh's path) for uncovered faces."""
    explained: Mapping[str, str] = field(default_factory=dict)
    """Mesh or subset path -> the prim of an arc this USD composes as empty (an unreadable
    `.mtlx` document, STG004) that its unresolved binding points into: not a MAT208."""

    @property
    def path(self) -> str:
        return self.mesh.path

    def location(self, prop: str | None = None) -> Location:
        return self.mesh.location(prop)


def display_color_material(mesh: MeshRecord, to_rendering: ColorConverter) -> NormalizedMaterial:
    """docs/model.md §4: `k_d = displayColor` (constant or mean), else 0.18; opacity likewise."""
    notes: list[str] = []
    dc = mesh.primvar_means.get("displayColor")
    opacity = 1.0
    do = mesh.primvar_means.get("displayOpacity")
    if do is not None and do.count > 0 and do.mean:
        opacity = _clamp(do.mean[0], 0.0, 1.0)
        if do.count > 1:
            notes.append(f"displayOpacity: the mean of {do.count} values")
    if dc is not None and dc.count > 0 and len(dc.mean) >= 3:
        rgb = to_rendering((dc.mean[0], dc.mean[1], dc.mean[2]), "lin_rec709_scene")
        kd: RGB = (_clamp(rgb[0], 0.0, 1.0), _clamp(rgb[1], 0.0, 1.0), _clamp(rgb[2], 0.0, 1.0))
        if dc.count > 1:
            notes.append(f"displayColor: the mean of {dc.count} values")
        return fallback_material(mesh.path, "displayColor", kd, opacity, notes)
    grey: RGB = (DEFAULT_DIFFUSE, DEFAULT_DIFFUSE, DEFAULT_DIFFUSE)
    return fallback_material(mesh.path, "fallback", grey, opacity, notes)


def _subset_face_mask(mesh: MeshRecord, subset_indices: Any) -> np.ndarray:
    """A bool per face of `mesh`: is it among the subset's in-range indices."""
    indices = np.asarray(subset_indices, dtype=np.int64).ravel()
    mask = np.zeros(mesh.n_faces, dtype=bool)
    mask[indices[(indices >= 0) & (indices < mesh.n_faces)]] = True
    return mask


def _explained(
    parts: Sequence[tuple[str, BindingRecord | None]], empty_arcs: Sequence[str]
) -> dict[str, str]:
    out: dict[str, str] = {}
    for prim, binding in parts:
        target = binding.target if binding is not None and binding.material is None else None
        for arc in empty_arcs if target else ():
            if target == arc or (target or "").startswith(arc.rstrip("/") + "/"):
                out[prim] = arc
    return out


def mesh_shading(
    mesh: MeshRecord,
    materials: Mapping[str, MaterialNormalization],
    to_rendering: ColorConverter,
    empty_arcs: Sequence[str] = (),
) -> MeshShading:
    """Resolve which material each face of `mesh` gets (docs/contract.md `meshes[].material`).

    `empty_arcs` are prims whose referenced file this USD cannot read (STG004): a binding
    into one of them is `explained`, not unresolved."""

    def usable(path: str | None) -> str | None:
        norm = materials.get(path) if path else None
        return path if norm is not None and norm.usable else None

    bound = mesh.binding.material if mesh.binding else None
    own = usable(bound)
    subsets: list[SubsetShading] = []
    covered = np.zeros(mesh.n_faces, dtype=bool)
    for s in mesh.subsets:
        honoured = s.family == "materialBind" and s.element_type == "face"
        faces = _subset_face_mask(mesh, s.indices) if honoured else np.zeros(0, dtype=bool)
        if honoured and usable(s.material) is not None:
            covered |= faces
        n_faces = int(np.count_nonzero(faces))
        subsets.append(SubsetShading(s.path, s.family, s.binding, s.material, n_faces, honoured))
    uncovered = 0 if own is not None else mesh.n_faces - int(np.count_nonzero(covered))
    fallback = display_color_material(mesh, to_rendering) if uncovered > 0 else None
    return MeshShading(
        mesh=mesh,
        binding=mesh.binding,
        material=own,
        bound_material=bound,
        subsets=tuple(subsets),
        uncovered_faces=uncovered,
        fallback=fallback,
        explained=_explained(
            [(mesh.path, mesh.binding)] + [(s.path, s.binding) for s in mesh.subsets], empty_arcs
        ),
    )


@dataclass(frozen=True, slots=True)
class SceneMaterials:
    """Every material of a scene normalized, and every mesh's resolved shading."""

    materials: Mapping[str, MaterialNormalization]
    meshes: tuple[MeshShading, ...]

    def listed(self) -> list[NormalizedMaterial]:
        """docs/contract.md's `materials`: every material bound to a mesh or subset, and the
        fallback entries, sorted by path."""
        bound: set[str] = set()
        out: list[NormalizedMaterial] = []
        for m in self.meshes:
            if m.bound_material:
                bound.add(m.bound_material)
            bound.update(s.material for s in m.subsets if s.material)
            if m.fallback is not None:
                out.append(m.fallback)
        out.extend(self.materials[p].material for p in bound if p in self.materials)
        return sorted(out, key=lambda n: n.path)


def _merge_means(means: Sequence[PrimvarMean]) -> PrimvarMean | None:
    usable = [m for m in means if m.count > 0 and m.mean]
    if not usable:
        return None
    width = min(len(m.mean) for m in usable)
    total = sum(m.count for m in usable)
    mean = tuple(sum(m.mean[i] * m.count for m in usable) / total for i in range(width))
    return PrimvarMean(name=usable[0].name, mean=mean, count=total)


def normalize_scene_materials(
    scene: Scene,
    read_texture: TextureReader,
    to_rendering: ColorConverter,
    rendering_space: str,
) -> SceneMaterials:
    """Normalize every Material of `scene` and resolve every mesh's material."""
    users: dict[str, list[MeshRecord]] = {}
    for mesh in scene.meshes:
        targets = {mesh.material, *(s.material for s in mesh.subsets)}
        for path in targets:
            if path:
                users.setdefault(path, []).append(mesh)
    cache: dict[tuple[str, str], TextureSample | str] = {}

    def cached_read(path: str, space: str) -> TextureSample | str:
        key = (path, space)
        if key not in cache:
            cache[key] = read_texture(path, space)
        return cache[key]

    materials: dict[str, MaterialNormalization] = {}
    for raw in sorted(scene.materials, key=lambda m: m.path):
        bound_meshes = users.get(raw.path, [])

        def lookup(name: str, meshes: list[MeshRecord] = bound_meshes) -> PrimvarMean | None:
            return _merge_means([m.primvar_means[name] for m in meshes if name in m.primvar_means])

        def texcoords(name: str, meshes: list[MeshRecord] = bound_meshes) -> list[Any]:
            out = []
            for m in meshes:
                uv = corner_texcoords(m, m.texcoords[name]) if name in m.texcoords else None
                if uv is not None:
                    out.append((uv, m.face_vertex_counts))
            return out

        env = MaterialEnv(cached_read, to_rendering, rendering_space, lookup, texcoords)
        materials[raw.path] = normalize_material(raw, env)
    empty_arcs = sorted(
        {
            d.prim
            for d in scene.stage.diagnostics
            if d.kind == "composition" and d.prim and EMPTY_ARC_MESSAGE in d.message
        }
    )
    meshes = tuple(
        mesh_shading(m, materials, to_rendering, empty_arcs)
        for m in sorted(scene.meshes, key=lambda m: m.path)
    )
    return SceneMaterials(materials=materials, meshes=meshes)
