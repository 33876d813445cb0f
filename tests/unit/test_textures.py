"""Tests of usdlight.textures on images written here with OpenImageIO, against answers
computed independently with numpy (or by hand) from the arrays that were written."""

from __future__ import annotations

import dataclasses
import math
import struct
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import OpenImageIO as oiio
import pytest

from usdlight.color import CONVERSION_TOLERANCE, ColorSpaceError
from usdlight.textures import (
    TextureError,
    TextureStats,
    iter_chunks,
    latlong_row_weights,
    split_package_path,
    texture_stats,
)

# Any numpy warning raised by the code under test fails the test.
pytestmark = pytest.mark.filterwarnings("error")


def write(
    path: Path,
    pixels: npt.NDArray[Any],
    fmt: str,
    *,
    tile: int = 0,
    attributes: dict[str, Any] | None = None,
) -> str:
    """Write `pixels` (rows, width, channels) to `path` stored as `fmt`; return the path."""
    height, width, channels = pixels.shape
    spec = oiio.ImageSpec(width, height, channels, fmt)
    if tile:
        spec.tile_width = spec.tile_height = tile
    for name, value in (attributes or {}).items():
        spec.attribute(name, value)
    out = oiio.ImageOutput.create(str(path))
    assert out is not None, oiio.geterror()
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(pixels), out.geterror()
    assert out.close(), out.geterror()
    del out  # the file is complete once the ImageOutput is gone
    return str(path)


def halves(height: int, width: int) -> npt.NDArray[np.uint8]:
    """RGB uint8 image: left half 255, right half 0."""
    pixels = np.zeros((height, width, 3), dtype=np.uint8)
    pixels[:, : width // 2] = 255
    return pixels


# --- integer formats --------------------------------------------------------------------


def test_png_halves_mean_is_exactly_one_half(tmp_path: Path) -> None:
    path = write(tmp_path / "halves.png", halves(6, 10), "uint8")
    stats = texture_stats(path)
    assert stats == TextureStats(
        path=path,
        width=10,
        height=6,
        channels=3,
        format="uint8",
        mean_rgb=(0.5, 0.5, 0.5),
        mean_alpha=None,
        color_space="srgb_rec709_scene",  # the writer tags PNGs sRGB
        weighting="uniform",
        nonfinite=0,
    )


def test_png_per_channel_means_match_numpy(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    pixels = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    path = write(tmp_path / "random8.png", pixels, "uint8")
    expected = pixels.astype(np.float64).mean(axis=(0, 1)) / 255.0
    for rows in (1, 5, 256):
        stats = texture_stats(path, max_rows_per_chunk=rows)
        assert stats.mean_rgb == pytest.approx(tuple(expected), abs=1e-7)


def test_png_16bit(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    pixels = rng.integers(0, 65536, size=(20, 30, 3), dtype=np.uint16)
    path = write(tmp_path / "random16.png", pixels, "uint16")
    stats = texture_stats(path, max_rows_per_chunk=7)
    assert (stats.format, stats.channels, stats.width, stats.height) == ("uint16", 3, 30, 20)
    expected = pixels.astype(np.float64).mean(axis=(0, 1)) / 65535.0
    assert stats.mean_rgb == pytest.approx(tuple(expected), abs=1e-7)


def test_grey_png_replicates_its_channel(tmp_path: Path) -> None:
    pixels = np.zeros((4, 5, 1), dtype=np.uint8)
    pixels[0] = 255  # one row of five white texels out of twenty
    pixels[1, 0] = 51  # 0.2
    path = write(tmp_path / "grey.png", pixels, "uint8")
    stats = texture_stats(path)
    expected = (5 * 1.0 + 0.2) / 20
    assert stats.channels == 1
    assert stats.mean_rgb == pytest.approx((expected,) * 3, abs=1e-7)
    assert stats.mean_alpha is None


def test_rgba_png_alpha_separate_and_colour_not_premultiplied(tmp_path: Path) -> None:
    pixels = np.zeros((2, 4, 4), dtype=np.uint8)
    pixels[..., 0] = 200
    pixels[..., 1] = 100
    pixels[..., 2] = 0
    pixels[0, :, 3] = 255
    pixels[1, :, 3] = 51
    # Store the colour as given (PNG alpha is unassociated): no un-premultiplying on write.
    path = write(tmp_path / "rgba.png", pixels, "uint8", attributes={"oiio:UnassociatedAlpha": 1})
    stats = texture_stats(path)
    assert stats.channels == 4
    assert stats.mean_rgb == pytest.approx((200 / 255, 100 / 255, 0.0), abs=1e-7)
    assert stats.mean_alpha == pytest.approx((1.0 + 0.2) / 2, abs=1e-7)


def test_grey_alpha_png(tmp_path: Path) -> None:
    pixels = np.zeros((2, 2, 2), dtype=np.uint8)
    pixels[..., 0] = [[255, 0], [0, 0]]
    pixels[..., 1] = 102  # 0.4
    path = write(tmp_path / "ga.png", pixels, "uint8", attributes={"oiio:UnassociatedAlpha": 1})
    stats = texture_stats(path)
    assert stats.mean_rgb == pytest.approx((0.25, 0.25, 0.25), abs=1e-7)
    assert stats.mean_alpha == pytest.approx(0.4, abs=1e-7)


# --- float formats, non-finite texels ---------------------------------------------------


@pytest.mark.parametrize(("fmt", "dtype"), [("half", np.float16), ("float", np.float32)])
def test_exr_hdr_values_and_nonfinite_texels(
    tmp_path: Path, fmt: str, dtype: type[np.floating[Any]]
) -> None:
    rng = np.random.default_rng(3)
    pixels = (rng.random((9, 11, 3)) * 40.0).astype(dtype)  # well above 1
    pixels[2, 3, 1] = np.nan  # one bad channel makes the whole texel bad
    pixels[5, 0, :] = np.inf
    pixels[8, 10, 2] = -np.inf
    path = write(tmp_path / f"hdr_{fmt}.exr", pixels, fmt)
    stats = texture_stats(path, max_rows_per_chunk=4)

    values = pixels.astype(np.float64)
    good = np.isfinite(values).all(axis=2)
    expected = values[good].mean(axis=0)
    assert stats.format == fmt
    assert stats.nonfinite == 3
    assert max(stats.mean_rgb) > 1.0
    assert stats.mean_rgb == pytest.approx(tuple(expected), rel=1e-6)
    assert stats.color_space is None  # nothing was recorded in the file


def test_all_texels_nonfinite_gives_nan_mean(tmp_path: Path) -> None:
    pixels = np.full((2, 3, 3), np.nan, dtype=np.float32)
    stats = texture_stats(write(tmp_path / "nan.exr", pixels, "float"))
    assert stats.nonfinite == 6
    assert all(math.isnan(v) for v in stats.mean_rgb)


def test_rgba_exr_nonfinite_alpha_excludes_the_texel(tmp_path: Path) -> None:
    pixels = np.ones((1, 4, 4), dtype=np.float32)
    pixels[0, :, 0] = [1.0, 2.0, 3.0, 100.0]
    pixels[0, :, 3] = [0.5, 0.5, 1.0, np.nan]
    stats = texture_stats(write(tmp_path / "rgba.exr", pixels, "float"))
    assert stats.nonfinite == 1
    assert stats.mean_rgb == pytest.approx((2.0, 1.0, 1.0))
    assert stats.mean_alpha == pytest.approx(2.0 / 3.0)


def test_color_space_metadata_is_reported(tmp_path: Path) -> None:
    linear_png = write(
        tmp_path / "lin.png", halves(2, 2), "uint8", attributes={"oiio:ColorSpace": "lin_rec709"}
    )
    assert texture_stats(linear_png).color_space == "lin_rec709_scene"
    acescg = write(
        tmp_path / "ap1.exr",
        np.zeros((2, 2, 3), dtype=np.float32),
        "half",
        attributes={"oiio:ColorSpace": "ACEScg"},
    )
    assert texture_stats(acescg).color_space == "lin_ap1_scene"  # OIIO's canonical name
    untagged = write(tmp_path / "plain.exr", np.zeros((2, 2, 3), dtype=np.float32), "half")
    assert texture_stats(untagged).color_space is None


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def test_hand_built_png_without_colour_chunks(tmp_path: Path) -> None:
    # 3x2 RGB, 8 bit, no sRGB/gAMA/iCCP chunk; row 0 red-green-blue, row 1 all 51 (0.2).
    rows = [bytes([255, 0, 0, 0, 255, 0, 0, 0, 255]), bytes([51] * 9)]
    png = (
        b"\x89PNG\r\n\x1a\n"
        + png_chunk(b"IHDR", struct.pack(">IIBBBBB", 3, 2, 8, 2, 0, 0, 0))
        + png_chunk(b"IDAT", zlib.compress(b"".join(b"\x00" + row for row in rows)))
        + png_chunk(b"IEND", b"")
    )
    path = tmp_path / "bare.png"
    path.write_bytes(png)
    stats = texture_stats(str(path))
    third = (1.0 + 0.2 * 3) / 6
    assert (stats.width, stats.height, stats.channels, stats.format) == (3, 2, 3, "uint8")
    assert stats.mean_rgb == pytest.approx((third, third, third), abs=1e-7)
    # OIIO's PNG reader reports sRGB for an untagged PNG (the PNG default): color_space
    # cannot tell "tagged sRGB" from "untagged" for PNG.
    assert stats.color_space == "srgb_rec709_scene"


# --- lat-long weighting -----------------------------------------------------------------


def test_latlong_top_half_bright_is_one_half_by_symmetry(tmp_path: Path) -> None:
    height = 32
    pixels = np.zeros((height, 2 * height, 3), dtype=np.float32)
    pixels[: height // 2] = 1.0
    path = write(tmp_path / "half_sky.exr", pixels, "half")
    stats = texture_stats(path, weighting="latlong-solid-angle", max_rows_per_chunk=5)
    assert stats.weighting == "latlong-solid-angle"
    assert stats.mean_rgb == pytest.approx((0.5, 0.5, 0.5), abs=1e-12)


def test_latlong_top_quarter_is_the_polar_cap_fraction(tmp_path: Path) -> None:
    # Rows above latitude 45 degrees: cap area 2*pi*(1 - sin 45deg) of the sphere's 4*pi.
    height = 40
    pixels = np.zeros((height, 2 * height, 3), dtype=np.float32)
    pixels[: height // 4] = 1.0
    path = write(tmp_path / "cap.exr", pixels, "half")
    weighted = texture_stats(path, weighting="latlong-solid-angle")
    uniform = texture_stats(path)
    assert weighted.mean_rgb[0] == pytest.approx((1 - math.sqrt(0.5)) / 2, abs=1e-12)
    assert uniform.mean_rgb[0] == pytest.approx(0.25, abs=1e-12)


@pytest.mark.parametrize("height", [2, 7, 64, 1000])
def test_latlong_top_row_band_solid_angle_fraction(tmp_path: Path, height: int) -> None:
    pixels = np.zeros((height, 2 * height, 3), dtype=np.float32)
    pixels[0] = 1.0
    path = write(tmp_path / "band.exr", pixels, "half")
    stats = texture_stats(path, weighting="latlong-solid-angle", max_rows_per_chunk=3)
    top = math.radians(90.0)
    fraction = (math.sin(top) - math.sin(top - math.radians(180.0 / height))) / 2
    assert stats.mean_rgb[0] == pytest.approx(fraction, rel=1e-9)


def test_latlong_row_weights_are_the_exact_band_solid_angles() -> None:
    height = 9
    lat = np.radians(90.0 - 180.0 * np.arange(height + 1) / height)
    bands = np.sin(lat[:-1]) - np.sin(lat[1:])
    weights = latlong_row_weights(height)
    np.testing.assert_allclose(weights, bands, rtol=1e-12)
    assert weights.sum() == pytest.approx(2.0)


# --- chunked reading --------------------------------------------------------------------


def test_iter_chunks_bands_cover_the_image(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    pixels = rng.integers(0, 256, size=(10, 6, 3), dtype=np.uint8)
    path = write(tmp_path / "bands.png", pixels, "uint8")
    chunks = list(iter_chunks(path, max_rows_per_chunk=3))
    assert [first for first, _ in chunks] == [0, 3, 6, 9]
    assert [c.shape for _, c in chunks] == [(3, 6, 3)] * 3 + [(1, 6, 3)]
    assert all(c.dtype == np.float32 for _, c in chunks)
    whole = np.concatenate([c for _, c in chunks])
    np.testing.assert_allclose(whole, pixels / 255.0, atol=1e-7)


def test_iter_chunks_tiled_file_uses_whole_tile_rows(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    pixels = rng.random((70, 100, 3)).astype(np.float32)
    path = write(tmp_path / "tiled.exr", pixels, "float", tile=32)
    chunks = list(iter_chunks(path, max_rows_per_chunk=40))
    assert [(first, c.shape) for first, c in chunks] == [
        (0, (32, 100, 3)),
        (32, (32, 100, 3)),
        (64, (6, 100, 3)),
    ]
    np.testing.assert_array_equal(np.concatenate([c for _, c in chunks]), pixels)
    # Fewer rows than a tile still reads a whole tile row at a time.
    assert [first for first, _ in iter_chunks(path, max_rows_per_chunk=10)] == [0, 32, 64]
    stats = texture_stats(path, max_rows_per_chunk=10)
    expected = pixels.astype(np.float64).mean(axis=(0, 1))
    assert stats.mean_rgb == pytest.approx(tuple(expected), rel=1e-9)


def test_data_window_offset(tmp_path: Path) -> None:
    pixels = np.arange(4 * 8 * 3, dtype=np.float32).reshape(4, 8, 3)
    spec = oiio.ImageSpec(8, 4, 3, "float")
    spec.x, spec.y, spec.full_width, spec.full_height = 10, 5, 20, 12
    path = str(tmp_path / "offset.exr")
    out = oiio.ImageOutput.create(path)
    assert out is not None
    assert out.open(path, spec)
    assert out.write_image(pixels)
    assert out.close()
    del out
    assert [first for first, _ in iter_chunks(path, max_rows_per_chunk=3)] == [0, 3]
    stats = texture_stats(path, max_rows_per_chunk=3)
    assert (stats.width, stats.height) == (8, 4)
    assert stats.mean_rgb == pytest.approx(tuple(pixels.mean(axis=(0, 1))))


def test_top_mip_level_only(tmp_path: Path) -> None:
    path = str(tmp_path / "mipped.exr")

    def level_spec(width: int, height: int) -> Any:
        spec = oiio.ImageSpec(width, height, 3, "half")
        spec.tile_width = spec.tile_height = 16
        spec.attribute("textureformat", "Plain Texture")  # makes the EXR writer mipmap
        return spec

    out = oiio.ImageOutput.create(path)
    assert out is not None
    assert out.open(path, level_spec(64, 32), "Create")
    assert out.write_image(np.full((32, 64, 3), 0.25, dtype=np.float32))
    width, height = 32, 16
    while True:  # the whole pyramid, down to 1x1, at a different value
        assert out.open(path, level_spec(width, height), "AppendMIPLevel"), out.geterror()
        assert out.write_image(np.full((height, width, 3), 0.75, dtype=np.float32))
        if width == height == 1:
            break
        width, height = max(width // 2, 1), max(height // 2, 1)
    assert out.close()
    del out
    stats = texture_stats(path)
    assert (stats.width, stats.height) == (64, 32)
    assert stats.mean_rgb == (0.25, 0.25, 0.25)


def test_first_subimage_only(tmp_path: Path) -> None:
    path = str(tmp_path / "parts.exr")
    specs = [oiio.ImageSpec(8, 4, 3, "half"), oiio.ImageSpec(16, 4, 3, "half")]
    specs[0].attribute("name", "first")
    specs[1].attribute("name", "second")
    specs[0].full_width = 16  # EXR parts share one display window
    out = oiio.ImageOutput.create(path)
    assert out is not None
    assert out.open(path, specs)
    assert out.write_image(np.full((4, 8, 3), 0.25, dtype=np.float32))
    assert out.open(path, specs[1], "AppendSubimage")
    assert out.write_image(np.full((4, 16, 3), 0.75, dtype=np.float32))
    assert out.close()
    del out
    stats = texture_stats(path)
    assert (stats.width, stats.mean_rgb) == (8, (0.25, 0.25, 0.25))


def test_large_float_image_chunked_mean_matches_numpy(tmp_path: Path) -> None:
    rng = np.random.default_rng(6)
    height, width = 2048, 4096
    pixels = rng.random((height, width, 3), dtype=np.float32) * np.float32(4.0)
    pixels[::97, ::89, 0] += np.float32(10.0)  # something the halves would not average out
    path = write(tmp_path / "large.exr", pixels, "float", attributes={"compression": "none"})
    values = pixels.astype(np.float64)

    stats = texture_stats(path)
    assert (stats.width, stats.height, stats.nonfinite) == (width, height, 0)
    assert stats.mean_rgb == pytest.approx(tuple(values.mean(axis=(0, 1))), rel=1e-12)

    lat = np.radians(90.0 - 180.0 * np.arange(height + 1) / height)
    band = np.sin(lat[:-1]) - np.sin(lat[1:])
    expected = (values * band[:, None, None]).sum(axis=(0, 1)) / (band.sum() * width)
    weighted = texture_stats(path, weighting="latlong-solid-angle", max_rows_per_chunk=1000)
    assert weighted.mean_rgb == pytest.approx(tuple(expected), rel=1e-12)


# --- errors -----------------------------------------------------------------------------


def one_line_error(path: str) -> str:
    with pytest.raises(TextureError) as caught:
        texture_stats(path)
    message = str(caught.value)
    assert "\n" not in message
    assert path in message
    return message


def test_missing_file(tmp_path: Path) -> None:
    message = one_line_error(str(tmp_path / "nope.png"))
    assert message.startswith("texture not found:")
    with pytest.raises(TextureError, match="not found"):
        next(iter_chunks(str(tmp_path / "nope.png")))


def test_text_file_named_png(tmp_path: Path) -> None:
    path = tmp_path / "fake.png"
    path.write_text("this is not\na PNG\n")
    assert one_line_error(str(path)).startswith("cannot read texture")


def test_directory(tmp_path: Path) -> None:
    (tmp_path / "dir.png").mkdir()
    assert one_line_error(str(tmp_path / "dir.png")).startswith("texture is not a file:")


def test_truncated_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    pixels = rng.integers(0, 256, size=(64, 64, 3), dtype=np.uint8)
    path = tmp_path / "cut.png"
    write(path, pixels, "uint8")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    # The header is intact, so the file opens and fails while its pixels are read.
    assert one_line_error(str(path)).startswith(f"cannot read texture {path} at rows 0-64:")


def test_bad_arguments(tmp_path: Path) -> None:
    path = write(tmp_path / "ok.png", halves(2, 2), "uint8")
    with pytest.raises(ValueError, match="weighting"):
        texture_stats(path, weighting="cubemap")
    with pytest.raises(ValueError, match="max_rows_per_chunk"):
        texture_stats(path, max_rows_per_chunk=0)
    with pytest.raises(ValueError, match="max_rows_per_chunk"):
        next(iter_chunks(path, max_rows_per_chunk=0))


# --- colour spaces: linearized means -------------------------------------------------------
#
# Expected values use the IEC 61966-2-1 sRGB formula on the stored 8-bit codes, in float64;
# the conversion runs in float32 within CONVERSION_TOLERANCE, and so does a mean of converted
# texels.

SRGB = "sRGB Encoded Rec.709 (sRGB)"
LINEAR_709 = "Linear Rec.709 (sRGB)"

# The ACEScg -> linear Rec.709 matrix as published (e.g. in the ACES documentation), rounded
# to 5 decimals: its first column is where ACEScg red (1, 0, 0) lands.
ACESCG_RED_IN_REC709 = (1.70505, -0.13026, -0.02400)
PUBLISHED_DIGITS = 5e-6
"""Half a unit in the 5th decimal: the rounding of ACESCG_RED_IN_REC709."""


def srgb_eotf(v: float) -> float:
    """IEC 61966-2-1: encoded sRGB value -> linear."""
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4


def linearized(stats: TextureStats) -> bool:
    return (stats.source_color_space, stats.rendering_space) == (SRGB, LINEAR_709)


def test_srgb_halves_linearized_mean_is_one_half(tmp_path: Path) -> None:
    path = write(tmp_path / "halves.png", halves(6, 10), "uint8")
    stored = texture_stats(path)
    linear = texture_stats(path, source_color_space="auto")
    assert stored.mean_rgb == (0.5, 0.5, 0.5)
    # 0 and 1 decode to themselves, so the mean of decoded texels is 0.5 too, while decoding
    # the mean would give srgb_eotf(0.5) = 0.214.
    assert linear.mean_rgb == pytest.approx((0.5,) * 3, rel=0, abs=CONVERSION_TOLERANCE)
    assert linearized(linear)
    assert stored.source_color_space is None
    assert stored.rendering_space is None


def test_srgb_mid_grey_is_the_eotf_of_its_code(tmp_path: Path) -> None:
    pixels = np.full((5, 8, 3), 128, dtype=np.uint8)
    path = write(tmp_path / "grey128.png", pixels, "uint8")
    stats = texture_stats(path, source_color_space="sRGB")
    expected = ((128 / 255 + 0.055) / 1.055) ** 2.4  # 0.21586
    assert stats.mean_rgb == pytest.approx((expected,) * 3, rel=0, abs=CONVERSION_TOLERANCE)
    assert linearized(stats)


def test_linearized_mean_is_the_mean_of_decoded_texels_not_the_decoded_mean(
    tmp_path: Path,
) -> None:
    pixels = np.full((4, 6, 3), 255, dtype=np.uint8)
    pixels[:, :3] = 128  # half 128, half 255
    path = write(tmp_path / "mix.png", pixels, "uint8")
    stats = texture_stats(path, source_color_space="auto")
    mean_of_decoded = (srgb_eotf(128 / 255) + 1.0) / 2  # 0.6079
    decoded_mean = srgb_eotf((128 / 255 + 1.0) / 2)  # 0.5239
    assert stats.mean_rgb == pytest.approx((mean_of_decoded,) * 3, abs=CONVERSION_TOLERANCE)
    assert abs(stats.mean_rgb[0] - decoded_mean) > 0.05


def test_linearized_random_png_matches_numpy_for_any_chunking(tmp_path: Path) -> None:
    rng = np.random.default_rng(21)
    pixels = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    path = write(tmp_path / "random8.png", pixels, "uint8")
    decoded = np.vectorize(srgb_eotf)(pixels.astype(np.float64) / 255.0)
    expected = decoded.mean(axis=(0, 1))
    one = texture_stats(path, max_rows_per_chunk=1, source_color_space="auto")
    many = texture_stats(path, max_rows_per_chunk=256, source_color_space="auto")
    assert one.mean_rgb == pytest.approx(tuple(expected), rel=0, abs=CONVERSION_TOLERANCE)
    assert many.mean_rgb == pytest.approx(one.mean_rgb, rel=0, abs=1e-12)
    weighted = texture_stats(
        path, weighting="latlong-solid-angle", max_rows_per_chunk=5, source_color_space="sRGB"
    )
    band = latlong_row_weights(37)
    expected_w = (decoded * band[:, None, None]).sum(axis=(0, 1)) / (band.sum() * 53)
    assert weighted.mean_rgb == pytest.approx(tuple(expected_w), rel=0, abs=CONVERSION_TOLERANCE)


@pytest.mark.parametrize(
    ("name", "fmt", "dtype"),
    [
        ("deep.tif", "uint16", np.uint16),
        ("hdr.exr", "float", np.float32),
        ("hdr.exr", "half", np.float16),
        ("plain.tif", "uint8", np.uint8),  # untagged 8-bit TIFF: sRGB by the format rule
    ],
)
def test_auto_on_untagged_non_8bit_files_converts_nothing(
    tmp_path: Path, name: str, fmt: str, dtype: type[np.generic]
) -> None:
    rng = np.random.default_rng(22)
    if np.issubdtype(dtype, np.integer):
        top = int(np.iinfo(np.dtype(dtype)).max)
        pixels = rng.integers(0, top + 1, size=(9, 11, 3)).astype(dtype)
        values = pixels.astype(np.float64) / top
    else:
        pixels = (rng.random((9, 11, 3)) * 4.0).astype(dtype)
        values = pixels.astype(np.float64)
    path = write(tmp_path / name, pixels, fmt)
    stats = texture_stats(path, source_color_space="auto")
    assert stats.color_space is None  # OIIO reports nothing for these files
    assert stats.format == fmt
    if fmt == "uint8":
        expected = np.vectorize(srgb_eotf)(values).mean(axis=(0, 1))
        assert stats.source_color_space == SRGB
        assert stats.mean_rgb == pytest.approx(tuple(expected), rel=0, abs=CONVERSION_TOLERANCE)
    else:
        assert stats.source_color_space == "Raw"
        assert stats.rendering_space == LINEAR_709
        # As stored: float formats exactly, integer codes up to float32 rounding of code/max.
        exact = np.issubdtype(dtype, np.floating)
        assert stats.mean_rgb == pytest.approx(
            tuple(values.mean(axis=(0, 1))), rel=1e-12, abs=0 if exact else 1e-7
        )


def test_auto_on_16bit_png_follows_the_png_default_srgb(tmp_path: Path) -> None:
    # OIIO's PNG reader reports sRGB for every PNG, so a 16-bit PNG is decoded as sRGB.
    pixels = np.full((3, 4, 3), 65535 // 2, dtype=np.uint16)
    stats = texture_stats(write(tmp_path / "deep.png", pixels, "uint16"), source_color_space="auto")
    assert (stats.color_space, stats.source_color_space) == ("srgb_rec709_scene", SRGB)
    expected = srgb_eotf((65535 // 2) / 65535)
    assert stats.mean_rgb == pytest.approx((expected,) * 3, rel=0, abs=CONVERSION_TOLERANCE)


def test_explicit_spaces_override_the_file(tmp_path: Path) -> None:
    png = write(tmp_path / "grey128.png", np.full((2, 2, 3), 128, dtype=np.uint8), "uint8")
    raw = texture_stats(png, source_color_space="raw")
    assert raw.mean_rgb == pytest.approx((128 / 255,) * 3, abs=1e-7)
    assert (raw.source_color_space, raw.rendering_space) == ("Raw", LINEAR_709)
    exr = write(tmp_path / "half.exr", np.full((2, 2, 3), 0.5, dtype=np.float32), "half")
    srgb = texture_stats(exr, source_color_space="sRGB")
    assert srgb.mean_rgb == pytest.approx((srgb_eotf(0.5),) * 3, abs=CONVERSION_TOLERANCE)
    assert srgb.source_color_space == SRGB


def test_tagged_acescg_exr_is_converted_to_rec709(tmp_path: Path) -> None:
    pixels = np.zeros((2, 4, 3), dtype=np.float32)
    pixels[:, :2] = 1.0  # white
    pixels[:, 2:, 0] = 1.0  # ACEScg red
    path = write(tmp_path / "ap1.exr", pixels, "float", attributes={"oiio:ColorSpace": "ACEScg"})
    stats = texture_stats(path, source_color_space="auto")
    assert (stats.source_color_space, stats.rendering_space) == ("ACEScg", LINEAR_709)
    expected = tuple((1.0 + red) / 2 for red in ACESCG_RED_IN_REC709)
    assert stats.mean_rgb == pytest.approx(expected, rel=0, abs=PUBLISHED_DIGITS)
    same = texture_stats(path, source_color_space="auto", rendering_space="lin_ap1_scene")
    assert same.mean_rgb == pytest.approx((1.0, 0.5, 0.5), abs=1e-12)  # nothing to convert


def test_rendering_space_acescg_keeps_white_and_black(tmp_path: Path) -> None:
    path = write(tmp_path / "halves.png", halves(4, 4), "uint8")
    stats = texture_stats(path, source_color_space="auto", rendering_space="ACEScg")
    assert stats.rendering_space == "ACEScg"
    assert stats.mean_rgb == pytest.approx((0.5,) * 3, rel=0, abs=CONVERSION_TOLERANCE)


def test_alpha_is_never_converted(tmp_path: Path) -> None:
    pixels = np.zeros((2, 4, 4), dtype=np.uint8)
    pixels[..., :3] = 128
    pixels[0, :, 3] = 255
    pixels[1, :, 3] = 51  # 0.2; decoded as sRGB it would be 0.0331
    path = write(tmp_path / "rgba.png", pixels, "uint8", attributes={"oiio:UnassociatedAlpha": 1})
    stored = texture_stats(path)
    linear = texture_stats(path, source_color_space="auto")
    assert linear.mean_alpha == stored.mean_alpha
    assert linear.mean_alpha == pytest.approx((1.0 + 0.2) / 2, abs=1e-7)
    assert linear.mean_rgb == pytest.approx((srgb_eotf(128 / 255),) * 3, abs=CONVERSION_TOLERANCE)


def test_grey_and_grey_alpha_are_linearized(tmp_path: Path) -> None:
    grey = np.full((3, 3, 1), 128, dtype=np.uint8)
    stats = texture_stats(write(tmp_path / "y.png", grey, "uint8"), source_color_space="auto")
    assert stats.mean_rgb == pytest.approx((srgb_eotf(128 / 255),) * 3, abs=CONVERSION_TOLERANCE)
    ga = np.zeros((2, 2, 2), dtype=np.uint8)
    ga[..., 0] = 128
    ga[..., 1] = 102  # 0.4
    path = write(tmp_path / "ya.png", ga, "uint8", attributes={"oiio:UnassociatedAlpha": 1})
    stats = texture_stats(path, source_color_space="auto")
    assert stats.mean_alpha == pytest.approx(0.4, abs=1e-7)
    assert stats.mean_rgb == pytest.approx((srgb_eotf(128 / 255),) * 3, abs=CONVERSION_TOLERANCE)


def test_nonfinite_texels_are_left_out_before_and_after_conversion(tmp_path: Path) -> None:
    pixels = np.full((1, 5, 3), 0.5, dtype=np.float32)
    pixels[0, 1, 0] = np.nan  # not finite as stored
    pixels[0, 2, :] = np.inf
    pixels[0, 3, :] = 3e38  # finite as stored, decodes past float32's range
    path = write(tmp_path / "bad.exr", pixels, "float")
    stats = texture_stats(path, source_color_space="sRGB")
    assert stats.nonfinite == 3
    assert stats.mean_rgb == pytest.approx((srgb_eotf(0.5),) * 3, abs=CONVERSION_TOLERANCE)
    assert texture_stats(path).nonfinite == 2  # as stored, 3e38 counts


def test_stored_nonfinite_texels_stay_out_when_the_conversion_makes_them_finite(
    tmp_path: Path,
) -> None:
    # OCIO's ACEScc decoding turns NaN and infinities into finite numbers: the texel must
    # still be left out, as the same image without it shows.
    clean = np.full((2, 3, 3), 0.5, dtype=np.float32)
    dirty = clean.copy()
    dirty[1, 2, 0] = np.nan
    dirty[0, 1, :] = np.inf
    a = write(tmp_path / "clean.exr", clean, "float")
    b = write(tmp_path / "dirty.exr", dirty, "float")
    expected = texture_stats(a, source_color_space="ACEScc")
    got = texture_stats(b, source_color_space="ACEScc")
    assert got.nonfinite == 2
    assert got.mean_rgb == expected.mean_rgb
    assert 0.5 < got.mean_rgb[0] < 0.52  # 2 ** (0.5 * 17.52 - 9.72) = 0.514: converted


def test_unknown_colour_spaces_raise(tmp_path: Path) -> None:
    path = write(tmp_path / "ok.png", halves(2, 2), "uint8")
    with pytest.raises(ColorSpaceError, match="bogus"):
        texture_stats(path, source_color_space="bogus")
    with pytest.raises(ColorSpaceError, match="nowhere"):
        texture_stats(path, source_color_space="auto", rendering_space="nowhere")


# --- textures inside USDZ packages ---------------------------------------------------------


def make_usdz(path: Path, members: dict[str, bytes | Path]) -> str:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for name, data in members.items():
            if isinstance(data, Path):
                archive.write(data, name)
            else:
                archive.writestr(name, data)
    return str(path)


@pytest.fixture
def scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private temporary directory for the code under test, to see what it leaves behind."""
    directory = tmp_path / "scratch"
    directory.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(directory))
    return directory


def test_texture_in_usdz_reads_like_the_loose_file(tmp_path: Path, scratch: Path) -> None:
    rng = np.random.default_rng(23)
    pixels = rng.integers(0, 256, size=(20, 30, 4), dtype=np.uint8)
    loose = write(tmp_path / "wood.png", pixels, "uint8", attributes={"oiio:UnassociatedAlpha": 1})
    package = make_usdz(
        tmp_path / "pkg.usdz", {"scene.usda": b"#usda 1.0\n", "textures/wood.png": Path(loose)}
    )
    member = f"{package}[textures/wood.png]"
    for source in (None, "auto"):
        packed = texture_stats(member, max_rows_per_chunk=7, source_color_space=source)
        assert packed.path == member
        assert dataclasses.replace(packed, path=loose) == texture_stats(
            loose, source_color_space=source
        )
    expected = pixels.astype(np.float64).mean(axis=(0, 1)) / 255.0
    assert texture_stats(member).mean_rgb == pytest.approx(tuple(expected[:3]), abs=1e-7)
    chunks = np.concatenate([c for _, c in iter_chunks(member, max_rows_per_chunk=6)])
    np.testing.assert_allclose(chunks, pixels / 255.0, atol=1e-7)
    assert list(scratch.iterdir()) == []  # the temporary copies are gone


def test_texture_in_nested_usdz(tmp_path: Path, scratch: Path) -> None:
    loose = write(tmp_path / "c.exr", np.full((3, 3, 3), 0.25, dtype=np.float32), "half")
    inner = make_usdz(tmp_path / "b.usdz", {"tex/c.exr": Path(loose)})
    outer = make_usdz(tmp_path / "a.usdz", {"b.usdz": Path(inner)})
    stats = texture_stats(f"{outer}[b.usdz[tex/c.exr]]")
    assert stats.mean_rgb == (0.25, 0.25, 0.25)
    assert list(scratch.iterdir()) == []


def test_usdz_errors_are_one_line_and_leave_nothing(tmp_path: Path, scratch: Path) -> None:
    png = write(tmp_path / "t.png", halves(2, 2), "uint8")
    package = make_usdz(
        tmp_path / "pkg.usdz", {"t.png": Path(png), "fake.png": b"not\na png", "dir/": b""}
    )
    cases = {
        f"{package}[missing.png]": "texture not found:",
        f"{tmp_path}/absent.usdz[t.png]": "texture not found:",
        f"{package}[fake.png]": "cannot read texture",
        f"{package}[t.png[x.png]]": "cannot read texture",  # t.png is not an archive
        f"{png}[t.png]": "cannot read texture",  # neither is a PNG
        f"{package}[dir/]": "texture is not a file:",
    }
    for path, start in cases.items():
        assert one_line_error(path).startswith(start), path
    with pytest.raises(TextureError, match=r"missing\.png"):
        next(iter_chunks(f"{package}[missing.png]"))
    assert list(scratch.iterdir()) == []


def test_usdz_temporary_copy_removed_when_iteration_stops_early(
    tmp_path: Path, scratch: Path
) -> None:
    png = write(tmp_path / "t.png", halves(8, 4), "uint8")
    package = make_usdz(tmp_path / "pkg.usdz", {"t.png": Path(png)})
    chunks = iter_chunks(f"{package}[t.png]", max_rows_per_chunk=2)
    next(chunks)
    assert len(list(scratch.iterdir())) == 1
    chunks.close()
    assert list(scratch.iterdir()) == []


def test_a_file_with_brackets_in_its_name_is_that_file(tmp_path: Path) -> None:
    path = write(tmp_path / "odd[1].png", halves(2, 2), "uint8")
    assert texture_stats(path).mean_rgb == (0.5, 0.5, 0.5)


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("/a/pkg.usdz[tex/w.png]", ("/a/pkg.usdz", ("tex/w.png",))),
        ("/a/a.usdz[b.usdz[c.png]]", ("/a/a.usdz", ("b.usdz", "c.png"))),
        ("/a/x\\[1\\].usdz[c\\].png]", ("/a/x[1].usdz", ("c].png",))),
        ("/a/plain.png", None),
        ("/a/x[1].png", None),
        ("[a]", None),
    ],
)
def test_split_package_path(path: str, expected: tuple[str, tuple[str, ...]] | None) -> None:
    assert split_package_path(path) == expected
