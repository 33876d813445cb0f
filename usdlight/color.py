"""Colour spaces and conversions through OpenColorIO's built-in studio config.

The one module of usdlight that imports PyOpenColorIO (on first use): colour-space names,
colour and pixel conversions (the textures' linearization, authored colours) and the display
transform of the render outputs (`apply_display`, used by `usdlight.render.images`).

Every conversion is an OCIO CPU processor built from the config named by :data:`CONFIG_URI`;
nothing here writes a matrix or a transfer function by hand. Names are what a USD file may
hold: USD / Color-Interop names (``lin_rec709_scene``, ``srgb_rec709_scene``,
``lin_ap1_scene``, ...), the config's own colour space names and aliases (``ACEScg``,
``sRGB - Texture``, ``Raw``, ...), UsdUVTexture's ``sourceColorSpace`` tokens (``sRGB``,
``raw``; ``auto`` is resolved by :func:`resolve_texture_space`, it is not a space) and USD's
data names (``raw``, ``data``, ``identity``). :func:`canonical_space` maps each of them,
ignoring case, to the config's colour space name. Role names (``scene_linear``,
``texture_paint``, ...) are not accepted: what they mean depends on the config.

Precision: OCIO processes float32. Values go in and come out as float32 whatever the caller
holds, so a converted value carries float32 rounding (a few 1e-7 of the colour's size, see
:data:`CONVERSION_TOLERANCE`). Processors are built without OCIO's fast log/exp/pow
approximation (``OPTIMIZATION_FAST_LOG_EXP_POW``, on in OCIO's default optimization), which
errs by up to 2.5e-5 on the sRGB decoding of [0, 1]; the exact pow is slower, and its
accuracy is what the tolerances and the golden images rest on.
"""

from __future__ import annotations

import functools
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from usdlight.tolerances import CONVERSION_TOLERANCE

__all__ = [
    "CONFIG_URI",
    "CONVERSION_TOLERANCE",
    "DEFAULT_RENDERING_SPACE",
    "ColorSpaceError",
    "apply_display",
    "canonical_space",
    "convert_pixels",
    "convert_rgb",
    "is_data",
    "resolve_texture_space",
]

CONFIG_URI: Final = "ocio://studio-config-latest"
"""OCIO's built-in studio config (OCIO 2.6: ``studio-config-v5.0.0_aces-v2.1_ocio-v2.6``).

The studio config is the CG config plus camera encodings (ARRI LogC, ADX, S-Log, ...), which
maya-usd writes on textures; every Color-Interop name (``lin_rec709_scene``, ...) is an
alias in it from OCIO 2.5 on, hence ``opencolorio>=2.5`` in pyproject.toml."""

DEFAULT_RENDERING_SPACE: Final = "lin_rec709_scene"
"""USD's default colour space (an alias of "Linear Rec.709 (sRGB)" in the config)."""

Float32s = npt.NDArray[np.float32]
RGB = tuple[float, float, float]

_AUTO: Final = "auto"
"""UsdUVTexture's `sourceColorSpace` token for "ask the file": not a colour space."""

_SRGB_TOKEN: Final = ("srgb", "srgb_rec709_scene")
"""UsdUVTexture's `sRGB` token (lower-cased) and the Color-Interop name it stands for."""

_USD_DATA_NAMES: Final = ("raw", "data", "identity")
"""USD's names for "values are not colours", all meaning the config's `data` role space."""


@functools.cache
def _ocio() -> Any:
    """PyOpenColorIO, imported on first use: a lint that converts no colour never pays its
    start-up."""
    import PyOpenColorIO

    return PyOpenColorIO


@functools.cache
def _exact_optimization() -> Any:
    """Processors without the fast approximate log/exp/pow (see the module docstring)."""
    ocio = _ocio()
    return ocio.OptimizationFlags(
        int(ocio.OPTIMIZATION_DEFAULT) & ~int(ocio.OPTIMIZATION_FAST_LOG_EXP_POW)
    )


class ColorSpaceError(ValueError):
    """A colour space name the config does not know, or `auto` (the message is one line)."""


@functools.cache
def _config() -> Any:
    """The OCIO config, loaded once."""
    return _ocio().Config.CreateFromFile(CONFIG_URI)


@functools.cache
def _names() -> dict[str, str]:
    """Every accepted name, lower-cased, mapped to the config's colour space name.

    Built from every colour space of the config (scene- and display-referred, active and
    inactive): its name, then its aliases, then its Color-Interop ID, with an earlier key
    never overwritten; then UsdUVTexture's `sRGB`, and USD's data names, which always mean the
    config's data space.
    """
    config = _config()
    ocio = _ocio()
    spaces = list(config.getColorSpaces(ocio.SEARCH_REFERENCE_SPACE_ALL, ocio.COLORSPACE_ALL))
    table: dict[str, str] = {}
    for keys in (
        [[cs.getName()] for cs in spaces],
        [list(cs.getAliases()) for cs in spaces],
        [[cs.getInteropID()] for cs in spaces],
    ):
        for cs, names in zip(spaces, keys, strict=True):
            for name in names:
                if name:
                    table.setdefault(str(name).lower(), str(cs.getName()))
    token, interop_name = _SRGB_TOKEN
    table.setdefault(token, table[interop_name])
    data_space = str(config.getRoleColorSpace("data"))
    for name in _USD_DATA_NAMES:
        table[name] = data_space
    return table


def canonical_space(name: str) -> str:
    """The config's colour space name for `name` (any case), e.g. "ACEScg" for "lin_ap1_scene".

    Raises ColorSpaceError for ``auto`` and for a name the config does not know.
    """
    if name.lower() == _AUTO:
        raise ColorSpaceError(
            f"{name!r} is not a colour space: resolve it from the file with resolve_texture_space"
        )
    canonical = _names().get(name.lower())
    if canonical is None:
        raise ColorSpaceError(f"unknown colour space {name!r} (not in OCIO config {CONFIG_URI})")
    return canonical


def is_data(name: str) -> bool:
    """True for the config's data space ("Raw"): its values are never converted.

    Raises ColorSpaceError like :func:`canonical_space`.
    """
    return bool(_config().getColorSpace(canonical_space(name)).isData())


@functools.cache
def _processor(src: str, dst: str) -> Any:
    """OCIO CPU processor from canonical space `src` to canonical space `dst`, or None when
    the conversion is the identity (either side data, or the same space)."""
    config = _config()
    if src == dst or config.getColorSpace(src).isData() or config.getColorSpace(dst).isData():
        return None
    return config.getProcessor(src, dst).getOptimizedCPUProcessor(_exact_optimization())


def convert_rgb(rgb: RGB, src: str, dst: str) -> RGB:
    """One colour from space `src` to space `dst` (any names :func:`canonical_space` takes).

    The identity (the input returned as floats, not rounded) when either space is data or both
    are the same space; otherwise computed in float32, within :data:`CONVERSION_TOLERANCE`.
    Raises ColorSpaceError for an unknown name.
    """
    cpu = _processor(canonical_space(src), canonical_space(dst))
    if cpu is None:
        return (float(rgb[0]), float(rgb[1]), float(rgb[2]))
    r, g, b = cpu.applyRGB([float(v) for v in rgb])
    return (float(r), float(g), float(b))


def convert_pixels(pixels: Float32s, src: str, dst: str, *, in_place: bool = False) -> Float32s:
    """Pixels of shape ``(..., C)``, ``C >= 3``, with their first three channels converted
    from space `src` to space `dst`; channels from the fourth on (alpha, ...) are untouched.

    By default the result is a new C-contiguous float32 array and `pixels` (any float dtype)
    is left alone. With ``in_place=True``, `pixels` must be a C-contiguous float32 array; it is
    converted where it lies and returned (no copy of a 3- or 4-channel array, a copy of the
    three colour channels otherwise). The identity conversions of :func:`convert_rgb` change
    no value. Raises ColorSpaceError for an unknown name, ValueError for a bad array.
    """
    if pixels.ndim < 1 or pixels.shape[-1] < 3:
        raise ValueError(f"pixels must have shape (..., C) with C >= 3, not {pixels.shape}")
    if in_place:
        if pixels.dtype != np.float32 or not pixels.flags.c_contiguous:
            raise ValueError("in_place conversion needs a C-contiguous float32 array")
        out = pixels
    else:
        out = np.array(pixels, dtype=np.float32, order="C", copy=True)
    cpu = _processor(canonical_space(src), canonical_space(dst))
    if cpu is None or out.size == 0:
        return out
    channels = out.shape[-1]
    if channels == 3:
        cpu.applyRGB(out)
    elif channels == 4:
        # applyRGBA is the fast path for RGBA; put alpha back bit for bit afterwards.
        alpha = out[..., 3].copy()
        cpu.applyRGBA(out)
        out[..., 3] = alpha
    else:
        rgb = np.ascontiguousarray(out[..., :3])
        cpu.applyRGB(rgb)
        out[..., :3] = rgb
    return out


def resolve_texture_space(
    source_color_space: str, file_color_space: str | None, pixel_format: str
) -> str:
    """The canonical colour space of a texture's texels.

    `source_color_space` is UsdUVTexture's ``inputs:sourceColorSpace`` (or any colour space
    name). ``auto`` means the file's own colour-space metadata, `file_color_space` (what
    OpenImageIO reports as ``oiio:ColorSpace``), when it names a space
    :func:`canonical_space` accepts; otherwise sRGB for 8-bit integer images
    (`pixel_format` ``"uint8"``, OpenImageIO's name) and raw for every other format. Any other
    value goes through :func:`canonical_space`. Raises ColorSpaceError for an unknown name.
    """
    if source_color_space.lower() != _AUTO:
        return canonical_space(source_color_space)
    if file_color_space:
        try:
            return canonical_space(file_color_space)
        except ColorSpaceError:
            pass  # metadata this config cannot read: fall back on the format
    return canonical_space("sRGB" if pixel_format == "uint8" else "raw")


@functools.cache
def _display_processor(space: str, display: str, view: str) -> Any:
    """OCIO CPU processor from canonical space `space` to `display`'s `view` (exact)."""
    config = _config()
    if display not in list(config.getDisplays()):
        raise ValueError(f"display {display!r} is not in OCIO config {CONFIG_URI}")
    if view not in list(config.getViews(display)):
        raise ValueError(f"view {view!r} of {display!r} is not in OCIO config {CONFIG_URI}")
    transform = _ocio().DisplayViewTransform(src=space, display=display, view=view)
    return config.getProcessor(transform).getOptimizedCPUProcessor(_exact_optimization())


def apply_display(rgb: Float32s, space: str, display: str, view: str) -> None:
    """Turn linear `rgb` (``(..., 3)`` C-contiguous float32, in colour space `space`: any name
    :func:`canonical_space` takes) into `display`'s `view` values, in place (display code
    values as floats, not clamped). Raises ColorSpaceError for an unknown space, ValueError
    for a display or view the config lacks."""
    if rgb.dtype != np.float32 or not rgb.flags.c_contiguous or rgb.shape[-1:] != (3,):
        raise ValueError("apply_display needs a C-contiguous (..., 3) float32 array")
    if rgb.size:
        _display_processor(canonical_space(space), display, view).applyRGB(rgb)
