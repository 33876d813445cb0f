"""What the shading schemas say: surface ids, input defaults (fallbacks) and valid ranges.

Facts copied from the schemas usdlight reads (UsdPreviewSurface v2.5, MaterialX 1.39's
standard_surface, OpenPBR and glTF PBR node definitions, maya-usd's Maya surfaces); no logic.
The evaluator range-checks inputs against `RANGES`; the translators fill what is not authored
from the `*_DEFAULTS` / `PREVIEW_FALLBACKS` tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

DEFAULT_DIFFUSE = 0.18
"""The fallback grey, written once: UsdPreviewSurface's schema fallback of `diffuseColor`
(each channel; `PREVIEW_FALLBACKS` and `PreviewInputs` take it from here), and the `k_d`
usdlight gives faces when nothing usable is bound and no displayColor is authored."""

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

PREVIEW_FALLBACKS: Mapping[str, Any] = {
    "diffuseColor": (DEFAULT_DIFFUSE,) * 3,  # the schema's own fallback is that grey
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
EXCLUSIVE_LOW = frozenset({"ior", "specular_IOR", "specular_ior"})
"""Inputs whose lower bound is exclusive (an IOR must be > 0)."""
