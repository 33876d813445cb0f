"""How a Phong term varies over a surface when a texture feeds it: what a per-pixel preview
looks up.

`normalize` reports a textured term as the texture's mean (the model's numbers). The previews
and the reference image can instead shade with the texture per pixel: each `TermTexture` of a
`NormalizedMaterial` says which texture, through which texture coordinates, and how the term
follows the texture's output. Pure data; the materials normalizer fills it, the renderers read
it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

RGB = tuple[float, float, float]
RGBA = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class TextureLookup:
    """One texture node (UsdUVTexture, MaterialX image / tiledimage / gltf_image) as sampled."""

    node: str
    """The texture shader's path."""
    file: str
    """The resolved file (a package path such as `a.usdz[tex.png]` allowed). For a UDIM
    texture the authored pattern with `<UDIM>`; `tiles` then holds the files."""
    tiles: Mapping[int, str] = field(default_factory=dict)
    """UDIM tile number (1001, 1002, ...) -> resolved file; empty when not a UDIM texture."""
    primvar: str | None = "st"
    """The texture-coordinate primvar the reader names (None: no reader; use `st`)."""
    scale_st: tuple[float, float] = (1.0, 1.0)
    rotation_deg: float = 0.0
    translation_st: tuple[float, float] = (0.0, 0.0)
    """UsdTransform2d between the reader and the texture: st' = R(rot)·(S·st) + T."""
    wrap_s: str = "useMetadata"
    wrap_t: str = "useMetadata"
    """`repeat`, `mirror`, `clamp`, `black` or `useMetadata` (UsdUVTexture's tokens)."""
    source_color_space: str = "auto"
    """As authored (`auto`, `sRGB`, `raw`, a named space); linearize as the mean is."""
    scale: RGBA = (1.0, 1.0, 1.0, 1.0)
    bias: RGBA = (0.0, 0.0, 0.0, 0.0)
    """UsdUVTexture's output = texel · scale + bias (MaterialX images: 1 and 0)."""
    output: str = "rgb"
    """Which output the network reads: `rgb`, `r`, `g`, `b` or `a` (one channel broadcast)."""
    fallback: RGBA = (0.0, 0.0, 0.0, 1.0)
    """The output where the texture cannot be read (`inputs:fallback`)."""
    flip_t: bool = True
    """UsdUVTexture's t = 0 is the image's bottom row (OpenImageIO's row 0 is its top)."""


@dataclass(frozen=True, slots=True)
class TermTexture:
    """A Phong term (or roughness) as an affine function of one texture's output.

    term(pixel) = offset + gain ⊙ value(pixel), where value is the lookup's output (one channel
    broadcast to three). For `roughness`, only component 0 is used, and `p` / `p_blinn` follow
    from the per-pixel roughness with docs/model.md §4's mapping.
    """

    term: str
    """`kd`, `ks` or `roughness`."""
    lookup: TextureLookup
    offset: RGB = (0.0, 0.0, 0.0)
    gain: RGB = (1.0, 1.0, 1.0)
