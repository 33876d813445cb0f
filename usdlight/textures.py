"""Texture statistics read from image files in bounded memory.

Everything here is a pure function of the file's contents: no colour management, no caching.
Values are the ones *stored* in the file, as OpenImageIO converts them to float (integer
formats map to [0, 1]); linearizing an sRGB texture is a later step, which can be applied per
chunk by consuming :func:`iter_chunks` directly.

Reading is done in bands of whole rows (``ImageInput.read_scanlines`` for scanline files,
``ImageInput.read_tiles`` over full-width rows of tiles for tiled files) of the first subimage
at its top MIP level, so a large texture is never held whole at float32.

Alpha is read as stored too: files that store unassociated alpha (PNG, TGA, some TIFFs) are
opened with ``oiio:UnassociatedAlpha=1``, which stops OpenImageIO premultiplying the colour
on read.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import OpenImageIO as oiio

__all__ = [
    "WEIGHTINGS",
    "TextureError",
    "TextureStats",
    "iter_chunks",
    "latlong_row_weights",
    "texture_stats",
]

WEIGHTINGS = ("uniform", "latlong-solid-angle")
"""The accepted values of ``texture_stats(weighting=...)``."""

Float32s = npt.NDArray[np.float32]
Float64s = npt.NDArray[np.float64]


class TextureError(Exception):
    """A texture file is missing, unreadable or not an image (the message is one line)."""


@dataclass(frozen=True, slots=True)
class TextureStats:
    """Size, format and mean value of a texture's first subimage at its top MIP level."""

    path: str
    width: int
    height: int
    channels: int
    format: str
    """OpenImageIO's name for the stored pixel type: "uint8", "uint16", "half", "float", ..."""
    mean_rgb: tuple[float, float, float]
    """Mean colour as stored (integer formats in [0, 1]); a grey image repeats its channel.

    NaN when no texel is finite."""
    mean_alpha: float | None
    """Mean alpha over the same texels and weights as `mean_rgb`; None without alpha."""
    color_space: str | None
    """The ``oiio:ColorSpace`` the reader reports for the file, None if it reports none.

    This is the reader's reading of the file's metadata, in OIIO's canonical names (an EXR
    tagged "ACEScg" reports "lin_ap1_scene"). Some readers fill in their format's default:
    OIIO's PNG reader reports "srgb_rec709_scene" for an untagged PNG too."""
    weighting: str
    """"uniform" or "latlong-solid-angle"."""
    nonfinite: int
    """Texels left out of both means because a colour or alpha value is NaN or infinite."""


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _open(path: str) -> tuple[oiio.ImageInput, oiio.ImageSpec]:
    """Open `path` at subimage 0, MIP level 0; return (ImageInput, ImageSpec)."""
    p = Path(path)
    if not p.exists():
        raise TextureError(f"texture not found: {path}")
    if not p.is_file():
        raise TextureError(f"texture is not a file: {path}")
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(path, config)
    if inp is None:
        reason = _one_line(oiio.geterror()) or "unknown error"
        raise TextureError(f"cannot read texture {path}: {reason}")
    spec = inp.spec()
    problem = None
    if spec.deep:
        problem = "deep images are not supported"
    elif spec.depth > 1:
        problem = "volume images are not supported"
    elif spec.width < 1 or spec.height < 1 or spec.nchannels < 1:
        problem = "the image is empty"
    if problem is not None:
        inp.close()
        raise TextureError(f"cannot read texture {path}: {problem}")
    return inp, spec


def _chunks(
    inp: oiio.ImageInput, spec: oiio.ImageSpec, path: str, max_rows: int
) -> Iterator[tuple[int, Float32s]]:
    width, height, nch = int(spec.width), int(spec.height), int(spec.nchannels)
    x0, y0, z0 = int(spec.x), int(spec.y), int(spec.z)
    tile_h = int(spec.tile_height) if spec.tile_width > 0 else 0
    # Tiled files are read in full-width bands of whole tile rows (read_tiles wants
    # tile-aligned bounds): the largest multiple of the tile height within max_rows, and at
    # least one row of tiles.
    step = max(tile_h, max_rows // tile_h * tile_h) if tile_h else max_rows
    for first in range(0, height, step):
        rows = min(step, height - first)
        ybegin, yend = y0 + first, y0 + first + rows
        if tile_h:
            data = inp.read_tiles(
                0, 0, x0, x0 + width, ybegin, yend, z0, z0 + 1, 0, nch, oiio.FLOAT
            )
        else:
            data = inp.read_scanlines(0, 0, ybegin, yend, z0, 0, nch, oiio.FLOAT)
        if data is None:
            reason = _one_line(inp.geterror() or oiio.geterror()) or "read failed"
            raise TextureError(
                f"cannot read texture {path} at rows {first}-{first + rows}: {reason}"
            )
        chunk = np.asarray(data, dtype=np.float32).reshape(rows, width, nch)
        del data
        yield first, chunk
        del chunk  # hold no band while reading the next


def iter_chunks(path: str, max_rows_per_chunk: int = 256) -> Iterator[tuple[int, Float32s]]:
    """Yield ``(first_row, pixels)`` bands covering the image top to bottom.

    `pixels` is float32 of shape ``(rows, width, channels)`` with every channel in file
    order, values as stored (integer formats scaled to [0, 1], unassociated alpha not
    premultiplied). `first_row` counts from the top of the data window. Bands hold at most
    `max_rows_per_chunk` rows, except in tiled files, where a band is a whole number of tile
    rows (at least one). The file is closed when the generator finishes or is closed.

    Raises TextureError (one line) if the file is missing, not an image, or fails mid-read.
    """
    if max_rows_per_chunk < 1:
        raise ValueError(f"max_rows_per_chunk must be at least 1, not {max_rows_per_chunk}")
    inp, spec = _open(path)
    try:
        yield from _chunks(inp, spec, path, max_rows_per_chunk)
    finally:
        inp.close()


def latlong_row_weights(height: int) -> Float64s:
    """Solid angle per pixel of each row of a lat-long map, up to one common factor.

    Row ``j`` spans latitudes ``lat_top = pi/2 - pi*j/H`` to ``lat_bottom = lat_top - pi/H``,
    so its pixels each cover exactly ``(2*pi/W) * (sin(lat_top) - sin(lat_bottom))``
    steradians. By the sum-to-product identity that band is ``2*sin(pi/(2H)) *
    cos(lat_centre)`` with ``lat_centre = pi/2 - pi*(j + 0.5)/H``: exactly proportional to the
    cosine at the row centre. It is evaluated in that form, which avoids the cancellation of
    ``1 - cos(...)`` in the polar rows. The returned weights sum to 2 (the sphere's 4*pi over
    the 2*pi of longitude).
    """
    centre = math.pi / 2 - math.pi * (np.arange(height, dtype=np.float64) + 0.5) / height
    weights: Float64s = 2.0 * math.sin(math.pi / (2 * height)) * np.cos(centre)
    return weights


def _layout(nchannels: int, alpha_channel: int) -> tuple[tuple[int, int, int], int | None]:
    """(colour channel indices, alpha index or None) from a channel count and alpha index."""
    alpha: int | None = alpha_channel if 0 <= alpha_channel < nchannels else None
    if alpha is None and nchannels == 2:
        alpha = 1  # grey + alpha, whatever the channels are called
    colour = [c for c in range(nchannels) if c != alpha]
    if not colour:  # a lone alpha channel: read it as grey
        colour, alpha = [0], None
    if len(colour) < 3:
        colour = colour[:1] * 3
    return (colour[0], colour[1], colour[2]), alpha


def texture_stats(
    path: str, weighting: str = "uniform", max_rows_per_chunk: int = 256
) -> TextureStats:
    """Mean colour and alpha of a texture, read `max_rows_per_chunk` rows at a time.

    ``weighting="uniform"`` gives every texel the same weight. ``"latlong-solid-angle"``
    treats the image as an equirectangular environment map (top row at +90 degrees latitude,
    bottom row at -90) and weights each texel by the solid angle it covers, see
    :func:`latlong_row_weights`; the mean is then ``sum(w * texel) / sum(w)`` over the finite
    texels. Sums are accumulated in float64.

    A texel whose colour or alpha holds a NaN or infinity is left out of both means and
    counted in `nonfinite`. Raises TextureError (one line) for a missing, unreadable or
    non-image file, ValueError for a bad `weighting` or `max_rows_per_chunk`.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, not {weighting!r}")
    if max_rows_per_chunk < 1:
        raise ValueError(f"max_rows_per_chunk must be at least 1, not {max_rows_per_chunk}")
    inp, spec = _open(path)
    try:
        width, height, nch = int(spec.width), int(spec.height), int(spec.nchannels)
        colour, alpha = _layout(nch, int(spec.alpha_channel))
        used = sorted({*colour, *([] if alpha is None else [alpha])})
        out_index = [used.index(c) for c in colour] + ([] if alpha is None else [used.index(alpha)])
        row_w = (
            latlong_row_weights(height)
            if weighting == "latlong-solid-angle"
            else np.ones(height, dtype=np.float64)
        )
        lo, hi = used[0], used[-1] + 1
        contiguous = used == list(range(lo, hi))
        sums = np.zeros(len(used), dtype=np.float64)
        total_w = 0.0
        nonfinite = 0
        for first, chunk in _chunks(inp, spec, path, max_rows_per_chunk):
            # A view when the channels used are adjacent (RGB, RGBA, Y, YA), else a copy.
            pix = chunk[:, :, lo:hi] if contiguous else chunk[:, :, used]
            w = row_w[first : first + pix.shape[0]]
            if np.isfinite(pix).all():
                counts: Float64s = np.full(pix.shape[0], float(width))
            else:
                finite: npt.NDArray[np.bool_] = np.all(np.isfinite(pix), axis=2)  # (rows, width)
                pix = np.where(finite[:, :, None], pix, np.float32(0.0))
                counts = np.count_nonzero(finite, axis=1).astype(np.float64)
                nonfinite += finite.size - int(np.count_nonzero(finite))
            # Per-row float64 sums (einsum casts in small buffers, no float64 copy), then
            # the row weights.
            sums += w @ np.einsum("rwc->rc", pix, dtype=np.float64)
            total_w += float(w @ counts)
            del chunk, pix  # let the band go before the next one is read
        color_space = str(spec.get_string_attribute("oiio:ColorSpace")) or None
        fmt = str(spec.format)
    finally:
        inp.close()

    means = sums / total_w if total_w > 0 else np.full(len(used), math.nan)
    picked = [float(means[i]) for i in out_index]
    return TextureStats(
        path=path,
        width=width,
        height=height,
        channels=nch,
        format=fmt,
        mean_rgb=(picked[0], picked[1], picked[2]),
        mean_alpha=picked[3] if alpha is not None else None,
        color_space=color_space,
        weighting=weighting,
        nonfinite=nonfinite,
    )
