"""How far an image is from the reference, measured where the user looks (pure numpy).

Every agreement figure of usdlight (render's summary, `RenderResult.agreement`, bench, the
tests) is computed here, on the pixels both images cover:

* ``*_lsb``: differences of the **display-encoded 8-bit images**, exactly what the PNGs hold
  (exposure, then the OpenColorIO view transform, then rounding: `usdlight.render.images.
  to_display`, the function that writes the PNG). A pixel's difference is the largest of
  its three channels' absolute code-value differences, so "within 1 LSB" means every
  channel is. One *linear* 8-bit level in a dark tone is several display steps; measuring
  the display codes counts what a user comparing the PNGs sees.
* ``rmse_linear``: the root mean square of the linear float differences over every channel
  of the common pixels (the exposed linear values, as the EXR holds them).
* ``max_rel_linear``: the largest ``|a - r| / max(|r|, RELATIVE_ERROR_FLOOR)`` over every
  channel of the common pixels: relative to the reference, with a floor so that black
  pixels do not divide by zero (`usdlight.tolerances.RELATIVE_ERROR_FLOOR`).

With no pixel covered by both images every figure is NaN and `pixels` is 0: never a
"100 % agree" for an empty image. Per-mesh figures are the same function on a mask
(`image_error(..., mask=...)`, `errors_by_id`): the reference's triangle ids say which
pixel belongs to which mesh.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from usdlight.tolerances import RELATIVE_ERROR_FLOOR

__all__ = [
    "RELATIVE_ERROR_FLOOR",
    "ImageError",
    "errors_by_id",
    "image_error",
    "pixel_lsb",
]


@dataclass(frozen=True)
class ImageError:
    """One image's error against the reference on `pixels` common pixels.

    `max_lsb` and `mean_lsb` are the worst and the mean per-pixel display difference (the
    largest channel's, in 8-bit code values); `frac_over_tol` the share of pixels whose
    difference exceeds `tolerance_lsb`, `frac_over_1lsb` the share beyond 1 LSB whatever
    the tolerance (the CONTRACT key); `rmse_linear` and `max_rel_linear` are of the linear
    float images (see the module docs). All NaN, and `pixels` 0, when nothing is common."""

    max_lsb: float
    mean_lsb: float
    frac_over_tol: float
    tolerance_lsb: float
    rmse_linear: float
    max_rel_linear: float
    pixels: int
    frac_over_1lsb: float = math.nan

    @property
    def within_tol(self) -> float:
        """Share of the common pixels within `tolerance_lsb` (NaN when there are none)."""
        return 1.0 - self.frac_over_tol

    @property
    def within_1lsb(self) -> float:
        """Share of the common pixels within 1 display LSB (NaN when there are none)."""
        return 1.0 - self.frac_over_1lsb

    def to_dict(self) -> dict[str, float]:
        """The CONTRACT's bench error keys: ``max_lsb mean_lsb frac_over_1lsb rmse_linear
        max_rel_linear`` (NaN where nothing is common; JSON writers turn it into null)."""
        return {
            "max_lsb": self.max_lsb,
            "mean_lsb": self.mean_lsb,
            "frac_over_1lsb": self.frac_over_1lsb,
            "rmse_linear": self.rmse_linear,
            "max_rel_linear": self.max_rel_linear,
        }


def _nothing(tolerance_lsb: float) -> ImageError:
    nan = math.nan
    return ImageError(nan, nan, nan, float(tolerance_lsb), nan, nan, 0, nan)


def pixel_lsb(display_u8: npt.ArrayLike, ref_display_u8: npt.ArrayLike) -> npt.NDArray[np.int16]:
    """(H, W) per-pixel display difference: the largest channel's ``|a - r|`` in code values
    of two (H, W, 3) uint8 images."""
    a = np.asarray(display_u8)
    r = np.asarray(ref_display_u8)
    if a.shape != r.shape or a.ndim != 3:
        raise ValueError(f"images must have one (H, W, C) shape, not {a.shape} and {r.shape}")
    if a.dtype != np.uint8 or r.dtype != np.uint8:
        raise ValueError(f"display images must be uint8 code values, not {a.dtype}, {r.dtype}")
    diff: npt.NDArray[np.int16] = np.abs(a.astype(np.int16) - r.astype(np.int16)).max(axis=2)
    return diff


def image_error(
    display_u8: npt.ArrayLike,
    ref_display_u8: npt.ArrayLike,
    linear: npt.ArrayLike,
    ref_linear: npt.ArrayLike,
    covered: npt.ArrayLike,
    ref_covered: npt.ArrayLike,
    tolerance_lsb: float = 1,
    *,
    mask: npt.ArrayLike | None = None,
) -> ImageError:
    """The error of an image against the reference on the pixels both cover.

    Parameters
    ----------
    display_u8, ref_display_u8 : (H, W, 3) uint8, the display-encoded images (the PNGs).
    linear, ref_linear : (H, W, 3) float, the linear images they were encoded from.
    covered, ref_covered : (H, W) bool, where each image draws something.
    tolerance_lsb : the display difference (code values) a pixel may have and still agree.
    mask : optional (H, W) bool further restricting the pixels (one mesh's, say).
    """
    both = np.asarray(covered, dtype=bool) & np.asarray(ref_covered, dtype=bool)
    if mask is not None:
        both = both & np.asarray(mask, dtype=bool)
    diff = pixel_lsb(display_u8, ref_display_u8)
    if both.shape != diff.shape:
        raise ValueError(f"coverage {both.shape} does not match the images {diff.shape}")
    if not bool(both.any()):
        return _nothing(tolerance_lsb)
    d = diff[both].astype(np.float64)
    a = np.asarray(linear, dtype=np.float64)[both]
    r = np.asarray(ref_linear, dtype=np.float64)[both]
    if a.shape != r.shape:
        raise ValueError(f"linear images differ in shape: {a.shape} and {r.shape}")
    gap = np.abs(a - r)
    return ImageError(
        max_lsb=float(d.max()),
        mean_lsb=float(d.mean()),
        frac_over_tol=float(np.mean(d > tolerance_lsb)),
        tolerance_lsb=float(tolerance_lsb),
        rmse_linear=float(np.sqrt(np.mean(gap * gap))),
        max_rel_linear=float((gap / np.maximum(np.abs(r), RELATIVE_ERROR_FLOOR)).max()),
        pixels=int(both.sum()),
        frac_over_1lsb=float(np.mean(d > 1.0)),
    )


def errors_by_id(
    display_u8: npt.ArrayLike,
    ref_display_u8: npt.ArrayLike,
    linear: npt.ArrayLike,
    ref_linear: npt.ArrayLike,
    covered: npt.ArrayLike,
    ref_covered: npt.ArrayLike,
    pixel_ids: npt.ArrayLike,
    ids: Iterable[int] | None = None,
    tolerance_lsb: float = 1,
) -> dict[int, ImageError]:
    """`image_error` per id of `pixel_ids` ((H, W) ints, e.g. the mesh index of the
    reference's triangle at each pixel; negative where none).

    `ids` are the ids to report (default: every non-negative id the reference covers);
    an id with no common pixel gets the all-NaN error."""
    labels: npt.NDArray[Any] = np.asarray(pixel_ids)
    if ids is None:
        seen = labels[np.asarray(ref_covered, dtype=bool) & (labels >= 0)]
        ids = (int(i) for i in np.unique(seen))
    return {
        int(i): image_error(
            display_u8,
            ref_display_u8,
            linear,
            ref_linear,
            covered,
            ref_covered,
            tolerance_lsb,
            mask=labels == int(i),
        )
        for i in ids
    }
