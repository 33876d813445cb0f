"""Texture statistics read from image files in bounded memory.

Everything here is a pure function of the file's contents: no caching. By default values are
the ones *stored* in the file, as OpenImageIO converts them to float (integer formats map to
[0, 1]). Given a source colour space (UsdUVTexture's ``sourceColorSpace``: ``auto``, ``sRGB``,
``raw``, or any name :func:`usdlight.color.canonical_space` takes), :func:`texture_stats`
converts every band's colour channels to a rendering space through OpenColorIO before summing
them: the mean of linearized texels, not the linearization of the mean.

Paths may name a member of a USDZ package, as USD resolves them: ``/abs/pkg.usdz[tex/a.png]``,
nested ``/abs/a.usdz[b.usdz[c.png]]``. The member is read with :mod:`zipfile` (no pxr), copied
in blocks to a temporary file with the member's suffix for OpenImageIO, and that file is
deleted when reading ends, also on errors. A path naming an existing file is always that file,
brackets or not.

The file is read through `usdlight.imageio` (OpenImageIO); :func:`open_texture` is the one
way in, for the means here and for `usdlight.shading.texturing`'s texels. Reading is done in
bands of whole rows (``ImageInput.read_scanlines`` for scanline files,
``ImageInput.read_tiles`` over full-width rows of tiles for tiled files) of the first subimage
at its top MIP level, so a large texture is never held whole at float32.

Alpha is read as stored too (unassociated alpha is not premultiplied on read; see
`usdlight.imageio`).
"""

from __future__ import annotations

import contextlib
import math
import os
import posixpath
import shutil
import tempfile
import zipfile
from collections.abc import Generator, Iterator
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import IO

import numpy as np
import numpy.typing as npt

from usdlight.color import (
    DEFAULT_RENDERING_SPACE,
    canonical_space,
    convert_pixels,
    is_data,
    resolve_texture_space,
)
from usdlight.imageio import ImageInfo, ImageReader, ImageReadError, open_image
from usdlight.wording import one_line

__all__ = [
    "WEIGHTINGS",
    "OpenTexture",
    "TextureError",
    "TextureStats",
    "channel_layout",
    "iter_chunks",
    "latlong_row_weights",
    "open_texture",
    "split_package_path",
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
    """The ``oiio:ColorSpace`` the reader reports for the file, None if it reports none
    (`usdlight.imageio.ImageInfo.color_space`: OIIO's reading of the metadata, which may be
    its format's default, as for an untagged PNG)."""
    weighting: str
    """"uniform" or "latlong-solid-angle"."""
    nonfinite: int
    """Texels left out of both means because a colour or alpha value is NaN or infinite (as
    stored, or once converted to the rendering space)."""
    source_color_space: str | None = None
    """The canonical colour space the colour was converted from (see
    :func:`usdlight.color.resolve_texture_space`); None when values are as stored."""
    rendering_space: str | None = None
    """The canonical colour space `mean_rgb` is in; None when values are as stored."""


def _unescape(component: str) -> str:
    return component.replace("\\[", "[").replace("\\]", "]")


def split_package_path(path: str) -> tuple[str, tuple[str, ...]] | None:
    """``(package, members)`` of a package-relative path, None for a plain path.

    ``"/a/pkg.usdz[tex/w.png]"`` gives ``("/a/pkg.usdz", ("tex/w.png",))`` and
    ``"/a/a.usdz[b.usdz[c.png]]"`` gives ``("/a/a.usdz", ("b.usdz", "c.png"))``: each member
    lies in the archive before it. As in USD's ArJoinPackageRelativePath, a bracket inside a
    name is escaped with a backslash.
    """
    parts: list[str] = []
    rest = path
    while rest.endswith("]"):
        i = 0
        while i < len(rest) and rest[i] != "[":
            i += 2 if rest[i] == "\\" else 1
        if i >= len(rest) - 1 or i == 0:
            break
        parts.append(_unescape(rest[:i]))
        rest = rest[i + 1 : -1]
    if not parts:
        return None
    return parts[0], (*parts[1:], _unescape(rest))


def _member(archive: zipfile.ZipFile, name: str, path: str, where: str) -> zipfile.ZipInfo:
    for candidate in (name, posixpath.normpath(name)):
        with contextlib.suppress(KeyError):
            info = archive.getinfo(candidate)
            if info.is_dir():
                raise TextureError(f"texture is not a file: {path} ({name!r} in {where})")
            return info
    raise TextureError(f"texture not found: {path} (no member {name!r} in {where})")


@contextlib.contextmanager
def _local_file(path: str) -> Iterator[str]:
    """A filesystem path holding `path`'s bytes: `path` itself, or a temporary copy of a
    package member, deleted on exit."""
    split = None if Path(path).exists() else split_package_path(path)
    if split is None:
        yield path
        return
    package, members = split
    if not Path(package).is_file():
        raise TextureError(f"texture not found: {path} (no package {package})")
    fd, local = tempfile.mkstemp(prefix="usdlight-", suffix=PurePosixPath(members[-1]).suffix)
    try:
        with contextlib.ExitStack() as stack:
            out = stack.enter_context(os.fdopen(fd, "wb"))
            where = package
            source: IO[bytes] = stack.enter_context(Path(package).open("rb"))
            try:
                for name in members:
                    archive = stack.enter_context(zipfile.ZipFile(source))
                    source = stack.enter_context(archive.open(_member(archive, name, path, where)))
                    where = f"{where}[{name}]"
                shutil.copyfileobj(source, out)
            except (zipfile.BadZipFile, NotImplementedError, RuntimeError, EOFError) as error:
                reason = one_line(str(error)) or type(error).__name__
                raise TextureError(f"cannot read texture {path}: {where}: {reason}") from None
            except OSError as error:
                reason = one_line(str(error)) or type(error).__name__
                raise TextureError(f"cannot read texture {path}: {reason}") from None
        yield local
    finally:
        Path(local).unlink(missing_ok=True)


def _read_error(path: str, exc: ImageReadError) -> TextureError:
    """The one-line TextureError naming texture `path` for a failed open or read."""
    if exc.rows is None:
        return TextureError(f"cannot read texture {path}: {exc.reason}")
    first, end = exc.rows
    return TextureError(f"cannot read texture {path} at rows {first}-{end}: {exc.reason}")


@dataclass(frozen=True, slots=True)
class OpenTexture:
    """A texture open for reading (from :func:`open_texture`); errors name its `path`."""

    path: str
    reader: ImageReader

    @property
    def info(self) -> ImageInfo:
        """Size, channels, stored format and metadata of the texture's top MIP level."""
        return self.reader.info

    def bands(self, max_rows: int) -> Iterator[tuple[int, Float32s]]:
        """`usdlight.imageio.ImageReader.bands`, raising TextureError (one line)."""
        try:
            yield from self.reader.bands(max_rows)
        except ImageReadError as exc:
            raise _read_error(self.path, exc) from None


@contextlib.contextmanager
def open_texture(path: str) -> Iterator[OpenTexture]:
    """The texture `path` (a file, or a package member: see the module docs) open at its
    first subimage's top MIP level; closed on exit, and a member's temporary copy deleted.

    Raises TextureError (one line) if the file, package or member is missing or is not an
    image OpenImageIO reads (deep, volume and empty images are refused too)."""
    with _local_file(path) as local:
        p = Path(local)
        if not p.exists():
            raise TextureError(f"texture not found: {path}")
        if not p.is_file():
            raise TextureError(f"texture is not a file: {path}")
        try:
            reader = open_image(local, path)
        except ImageReadError as exc:
            raise _read_error(path, exc) from None
        try:
            yield OpenTexture(path, reader)
        finally:
            reader.close()


def iter_chunks(
    path: str, max_rows_per_chunk: int = 256
) -> Generator[tuple[int, Float32s], None, None]:
    """Yield ``(first_row, pixels)`` bands covering the image top to bottom.

    `pixels` is float32 of shape ``(rows, width, channels)`` with every channel in file
    order, values as stored (integer formats scaled to [0, 1], unassociated alpha not
    premultiplied). `first_row` counts from the top of the data window. Bands hold at most
    `max_rows_per_chunk` rows, except in tiled files, where a band is a whole number of tile
    rows (at least one). The file is closed (and a package member's temporary copy deleted)
    when the generator finishes or is closed.

    `path` may name a package member (``pkg.usdz[tex.png]``). Raises TextureError (one line)
    if the file, package or member is missing, not an image, or fails mid-read.
    """
    if max_rows_per_chunk < 1:
        raise ValueError(f"max_rows_per_chunk must be at least 1, not {max_rows_per_chunk}")
    with open_texture(path) as texture:
        yield from texture.bands(max_rows_per_chunk)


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


def channel_layout(nchannels: int, alpha_channel: int) -> tuple[tuple[int, int, int], int | None]:
    """(colour channel indices, alpha index or None) from a channel count and the file's
    alpha index (-1: none): a grey image repeats its channel, grey + alpha is two channels
    whatever they are called, and a lone alpha channel reads as grey."""
    alpha: int | None = alpha_channel if 0 <= alpha_channel < nchannels else None
    if alpha is None and nchannels == 2:
        alpha = 1  # grey + alpha, whatever the channels are called
    colour = [c for c in range(nchannels) if c != alpha]
    if not colour:  # a lone alpha channel: read it as grey
        colour, alpha = [0], None
    if len(colour) < 3:
        colour = colour[:1] * 3
    return (colour[0], colour[1], colour[2]), alpha


def _weighted_sums(
    pix: Float32s, w: Float64s, width: int, bad: npt.NDArray[np.bool_] | None = None
) -> tuple[Float64s, float, int]:
    """(per-channel weighted sums, sum of weights, texels left out) of a band.

    `pix` is ``(rows, width, channels)`` and `w` the rows' weights; a texel is left out when a
    channel is not finite or `bad` (``(rows, width)``) marks it.
    """
    if bad is None and np.isfinite(pix).all():
        counts: Float64s = np.full(pix.shape[0], float(width))
        left_out = 0
    else:
        finite: npt.NDArray[np.bool_] = np.all(np.isfinite(pix), axis=2)  # (rows, width)
        if bad is not None:
            finite &= ~bad
        pix = np.where(finite[:, :, None], pix, np.float32(0.0))
        counts = np.count_nonzero(finite, axis=1).astype(np.float64)
        left_out = finite.size - int(np.count_nonzero(finite))
    # Per-row float64 sums (einsum casts in small buffers, no float64 copy), then the row
    # weights.
    sums: Float64s = w @ np.einsum("rwc->rc", pix, dtype=np.float64)
    return sums, float(w @ counts), left_out


def texture_stats(
    path: str,
    weighting: str = "uniform",
    max_rows_per_chunk: int = 256,
    *,
    source_color_space: str | None = None,
    rendering_space: str = DEFAULT_RENDERING_SPACE,
) -> TextureStats:
    """Mean colour and alpha of a texture, read `max_rows_per_chunk` rows at a time.

    ``weighting="uniform"`` gives every texel the same weight. ``"latlong-solid-angle"``
    treats the image as an equirectangular environment map (top row at +90 degrees latitude,
    bottom row at -90) and weights each texel by the solid angle it covers, see
    :func:`latlong_row_weights`; the mean is then ``sum(w * texel) / sum(w)`` over the finite
    texels. Sums are accumulated in float64.

    With `source_color_space` None (the default) values are as stored. Otherwise it is
    resolved with :func:`usdlight.color.resolve_texture_space` from the file's
    ``oiio:ColorSpace`` and pixel format (so ``"auto"`` reads the file's metadata, else sRGB
    for uint8 and raw for other formats), and every band's colour channels are converted from
    that space to `rendering_space` (OpenColorIO, float32, within
    :data:`usdlight.color.CONVERSION_TOLERANCE`) before they are summed; alpha never is. A raw
    (data) source or rendering space, or the same space on both sides, converts nothing.

    A texel whose colour or alpha holds a NaN or infinity, as stored or once converted, is left
    out of both means and counted in `nonfinite`. `path` may name a package member
    (``pkg.usdz[tex.png]``). Raises TextureError (one line) for a missing, unreadable or
    non-image file, package or member; ColorSpaceError (a ValueError) for an unknown colour
    space; ValueError for a bad `weighting` or `max_rows_per_chunk`.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, not {weighting!r}")
    if max_rows_per_chunk < 1:
        raise ValueError(f"max_rows_per_chunk must be at least 1, not {max_rows_per_chunk}")
    target = canonical_space(rendering_space) if source_color_space is not None else None
    with open_texture(path) as texture:
        info = texture.info
        width, height, nch = info.width, info.height, info.channels
        color_space = info.color_space
        fmt = info.format
        source = (
            None
            if source_color_space is None
            else resolve_texture_space(source_color_space, color_space, fmt)
        )
        convert = (
            source is not None
            and target is not None
            and source != target
            and not is_data(source)
            and not is_data(target)
        )
        colour, alpha = channel_layout(nch, info.alpha_channel)
        may_be_nonfinite = not info.integer
        if convert:
            # Colour first, then alpha: the layout convert_pixels works on.
            used = [*colour, *([] if alpha is None else [alpha])]
            out_index = list(range(len(used)))
        else:
            used = sorted({*colour, *([] if alpha is None else [alpha])})
            out_index = [used.index(c) for c in colour] + (
                [] if alpha is None else [used.index(alpha)]
            )
        row_w = (
            latlong_row_weights(height)
            if weighting == "latlong-solid-angle"
            else np.ones(height, dtype=np.float64)
        )
        lo, hi = min(used), max(used) + 1
        contiguous = used == list(range(lo, hi))
        sums = np.zeros(len(used), dtype=np.float64)
        total_w = 0.0
        nonfinite = 0
        for first, chunk in texture.bands(max_rows_per_chunk):
            # A view when the channels used are adjacent (RGB, RGBA, Y, YA), else a copy.
            pix = chunk[:, :, lo:hi] if contiguous else chunk[:, :, used]
            w = row_w[first : first + pix.shape[0]]
            bad = None
            if convert and source is not None and target is not None:
                if not (pix.flags.c_contiguous and pix.flags.writeable):
                    pix = np.array(pix, dtype=np.float32, order="C")
                # What is not finite as stored stays out, even if the conversion makes
                # it finite (OCIO's ACEScc decoding does); integer texels always are.
                if may_be_nonfinite and not np.isfinite(pix).all():
                    bad = ~np.all(np.isfinite(pix), axis=2)
                pix = convert_pixels(pix, source, target, in_place=True)
            band_sums, band_w, band_out = _weighted_sums(pix, w, width, bad)
            sums += band_sums
            total_w += band_w
            nonfinite += band_out
            del chunk, pix, bad  # let the band go before the next one is read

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
        source_color_space=source,
        rendering_space=target if source is not None else None,
    )
