"""Image files and display transforms of the render outputs.

The files are written and read through `usdlight.imageio` (OpenImageIO), the display
transform is `usdlight.color.apply_display` (OpenColorIO): this module imports neither
library itself.

* `write_exr`: linear radiance, half (default) or float, ZIP compression, metadata as string
  attributes `usdlight:<key>`, the colour space as `oiio:ColorSpace`, no `DateTime`.
* `to_display`: linear scene values -> 8-bit display code values through OCIO's built-in
  studio config (`usdlight.color.CONFIG_URI`), display "sRGB - Display", view
  "Un-tone-mapped" (the sRGB curve, values above 1 clip) or "ACES 2.0 - SDR 100 nits
  (Rec.709)" (tone-mapped). Clamped to [0, 1] before rounding to the nearest code value.
* `write_png`: 8-bit RGB with the metadata as PNG text chunks.
* `read_image`: pixels and the `usdlight:*` attributes back (tests, the HTML report).
* `auto_exposure` / `apply_exposure`: the exposure of a preview, in EV (stops): the linear
  image is multiplied by ``2^EV`` before the display transform (and before the EXR is
  written). See `auto_exposure` for how the automatic value is chosen.

Identical inputs give identical bytes: no timestamps, no host names, sorted attributes.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from typing import Any, Final, Literal

import numpy as np
import numpy.typing as npt

from usdlight import imageio
from usdlight.color import DEFAULT_RENDERING_SPACE, apply_display, canonical_space
from usdlight.imageio import ImageWriteError
from usdlight.tolerances import EXPOSURE_EPSILON

__all__ = [
    "DISPLAY",
    "EXPOSURE_EPSILON",
    "EXPOSURE_HIGHLIGHT_PERCENTILE",
    "EXPOSURE_HIGHLIGHT_WHITE",
    "EXPOSURE_KEY",
    "EXPOSURE_RANGE_EV",
    "LUMINANCE_WEIGHTS",
    "METADATA_PREFIX",
    "VIEWS",
    "ImageWriteError",
    "View",
    "apply_exposure",
    "auto_exposure",
    "luminance",
    "read_image",
    "to_display",
    "write_exr",
    "write_png",
]

View = Literal["un-tone-mapped", "tone-mapped"]
DISPLAY: Final = "sRGB - Display"
VIEWS: Final[Mapping[str, str]] = {
    "un-tone-mapped": "Un-tone-mapped",
    "tone-mapped": "ACES 2.0 - SDR 100 nits (Rec.709)",
}
"""usdlight's view names -> the config's (both exist in OCIO 2.6's built-in configs)."""
METADATA_PREFIX: Final = "usdlight:"

# The automatic exposure operator: its key, highlight limit and range define what "auto"
# means (a preview setting, like the view); they are not tolerances of a measurement.
# `EXPOSURE_EPSILON`, the one threshold of the operator, is in usdlight.tolerances.
EXPOSURE_KEY: Final = 0.18
"""The linear value the log-average luminance of the covered pixels is mapped to: Reinhard's
key for a normally lit scene ("middle grey", 18 % reflectance; sRGB code value 118). A fact
of photographic exposure, not the material fallback grey: that one (also 0.18, the
UsdPreviewSurface `diffuseColor` fallback) is `usdlight.scene.materials.DEFAULT_DIFFUSE`,
and the two would not change together."""
EXPOSURE_HIGHLIGHT_PERCENTILE: Final = 99.0
"""The automatic exposure is never brighter than the one that maps this percentile of the
covered pixels' luminance to `EXPOSURE_HIGHLIGHT_WHITE`: at most 1 % of what is drawn clips,
even when a few strong lights make the key's exposure burn the lit sides out."""
EXPOSURE_HIGHLIGHT_WHITE: Final = 0.8
"""Where the highlight percentile lands (linear 0.8, sRGB code value 231): a little below
white, so that a large evenly lit surface at the percentile (a Cornell box's back wall under
a camera light) stays grey-white instead of clipping whole."""
EXPOSURE_RANGE_EV: Final = (-50.0, 50.0)
"""The automatic exposure is clamped to this range of stops (2^±50 ≈ 1e±15, far inside
float32; UsdLux clamps its own `inputs:exposure` to the same range, docs/model.md §2)."""
LUMINANCE_WEIGHTS: Final = (0.2126, 0.7152, 0.0722)
"""Relative luminance Y of linear Rec.709 / sRGB primaries (ITU-R BT.709), the rendering
space of the previews; stages in another rendering space are weighted the same (the
exposure is a preview setting, not a measurement)."""


def luminance(image_linear: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(H, W) relative luminance (`LUMINANCE_WEIGHTS`) of an (H, W, 3) linear image;
    non-finite values count as 0."""
    img = np.asarray(image_linear, dtype=np.float64)
    with np.errstate(all="ignore"):
        y = img @ np.asarray(LUMINANCE_WEIGHTS, dtype=np.float64)
    out: npt.NDArray[np.float64] = np.where(np.isfinite(y), np.maximum(y, 0.0), 0.0)
    return out


def auto_exposure(image_linear: npt.ArrayLike, covered: npt.ArrayLike) -> tuple[float, str | None]:
    """The automatic exposure (EV) of an image, and a note when none could be measured.

    ``L_avg = exp(mean(ln Y))`` over the covered pixels whose luminance ``Y`` is at least
    `EXPOSURE_EPSILON` times the brightest covered one (the geometric mean, taken in
    float64 logs); ``EV = log2(EXPOSURE_KEY / L_avg)``, lowered to
    ``log2(EXPOSURE_HIGHLIGHT_WHITE / Y_p)`` when that is smaller, ``Y_p`` the
    `EXPOSURE_HIGHLIGHT_PERCENTILE` percentile of the same pixels' luminance (numpy's linear
    interpolation), then clamped to `EXPOSURE_RANGE_EV`.
    An image with no covered pixel, or black everywhere it is covered (no light, no
    emission, no ambient), gets 0 EV and a note saying why: nothing is divided by zero.
    """
    mask = np.asarray(covered, dtype=bool)
    y = luminance(image_linear)[mask]
    if y.size == 0:
        return 0.0, "exposure 0 EV: nothing is drawn, so there is no luminance to expose for"
    brightest = float(y.max())
    if not brightest > 0.0:
        return 0.0, (
            "exposure 0 EV: the image is black wherever something is drawn "
            "(no light, no emission and no ambient reach the camera)"
        )
    used = y[y >= EXPOSURE_EPSILON * brightest]
    log_average = float(np.exp(np.mean(np.log(used))))
    key_ev = math.log2(EXPOSURE_KEY / log_average)
    highlight = float(np.percentile(used, EXPOSURE_HIGHLIGHT_PERCENTILE))
    ev = min(key_ev, math.log2(EXPOSURE_HIGHLIGHT_WHITE / highlight))
    lo, hi = EXPOSURE_RANGE_EV
    return float(min(max(ev, lo), hi)), None


def apply_exposure(image_linear: npt.ArrayLike, ev: float) -> npt.NDArray[np.float64]:
    """The linear image times ``2^ev`` (float64; 0 EV returns the same values)."""
    img = np.asarray(image_linear, dtype=np.float64)
    if ev == 0.0:
        return img
    out: npt.NDArray[np.float64] = img * (2.0**ev)
    return out


def to_display(
    image_linear: npt.ArrayLike,
    view: View = "un-tone-mapped",
    *,
    space: str = DEFAULT_RENDERING_SPACE,
) -> npt.NDArray[np.uint8]:
    """8-bit display code values of a linear image.

    Parameters
    ----------
    image_linear : (H, W, 3) float, linear values in colour space `space`.
    view : "un-tone-mapped" (default) or "tone-mapped" (ACES 2.0 SDR).
    space : the image's colour space (any name `usdlight.color.canonical_space` takes).

    Returns
    -------
    (H, W, 3) uint8. NaN counts as 0 and +inf as a very bright value.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of {sorted(VIEWS)}")
    img = np.asarray(image_linear, dtype=np.float64)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must have shape (H, W, 3), not {img.shape}")
    f32max = float(np.finfo(np.float32).max)
    with np.errstate(all="ignore"):
        clean = np.nan_to_num(img, nan=0.0, posinf=f32max, neginf=-f32max)
        rgb = np.ascontiguousarray(np.clip(clean, -f32max, f32max), dtype=np.float32)
    apply_display(rgb, space, DISPLAY, VIEWS[view])
    with np.errstate(all="ignore"):
        code = np.rint(np.clip(np.nan_to_num(rgb, nan=0.0), 0.0, 1.0) * 255.0)
    out: npt.NDArray[np.uint8] = code.astype(np.uint8)
    return out


def _attributes(metadata: Mapping[str, Any]) -> list[tuple[str, str]]:
    """`usdlight:<key>` string attributes, sorted (a key already starting with `usdlight:`
    is not prefixed twice); None and "" are not written (OpenEXR drops empty strings, so
    they could not round-trip)."""
    out = []
    for key in sorted(metadata):
        value = metadata[key]
        if value is None or str(value) == "":
            continue
        name = key if key.startswith(METADATA_PREFIX) else f"{METADATA_PREFIX}{key}"
        out.append((name, str(value)))
    return out


def write_exr(
    path: str | os.PathLike[str],
    image_linear: npt.ArrayLike,
    metadata: Mapping[str, Any],
    half: bool = True,
    *,
    alpha: npt.ArrayLike | None = None,
    space: str = DEFAULT_RENDERING_SPACE,
) -> None:
    """Write linear radiance as OpenEXR (ZIP compression).

    Parameters
    ----------
    image_linear : (H, W, 3) float; row 0 is the top.
    metadata : written as string attributes `usdlight:<key>` (e.g. shading mode, camera,
        stage, time).
    half : 16-bit half floats (default; 11 bits of mantissa, values up to 65504) or 32-bit.
    alpha : optional (H, W) coverage, written as a fourth channel A.
    space : the pixels' colour space, recorded as `oiio:ColorSpace`.
    """
    img = np.asarray(image_linear, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must have shape (H, W, 3), not {img.shape}")
    if alpha is not None:
        a = np.asarray(alpha, dtype=np.float32).reshape(img.shape[0], img.shape[1], 1)
        img = np.concatenate([img, a], axis=2)
    c = img.shape[2]
    attributes = [
        ("compression", "zip"),
        ("DateTime", ""),  # OIIO stamps the write time otherwise: not reproducible
        ("oiio:ColorSpace", canonical_space(space)),
        *_attributes(metadata),
    ]
    imageio.write_image(
        path,
        img,
        "half" if half else "float",
        attributes,
        channel_names=("R", "G", "B", "A")[:c],
        alpha_channel=3 if c == 4 else None,
    )


def write_png(
    path: str | os.PathLike[str],
    display_uint8: npt.ArrayLike,
    metadata: Mapping[str, Any],
) -> None:
    """Write 8-bit display values (from `to_display`) as PNG, metadata as text chunks."""
    img = np.asarray(display_uint8)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 3) uint8 image, not {img.dtype} {img.shape}")
    imageio.write_image(path, img, "uint8", _attributes(metadata))


def read_image(path: str | os.PathLike[str]) -> tuple[npt.NDArray[Any], dict[str, str]]:
    """Pixels (H, W, C) in the file's own type (float32 for half/float EXR, uint8 for PNG)
    and the `usdlight:` metadata, keyed as stored (`{"usdlight:camera": ...}`)."""
    return imageio.read_image(path, METADATA_PREFIX)
