"""The OpenImageIO / OpenColorIO edge: `usdlight.imageio`, `usdlight.textures.open_texture`
and `channel_layout`, `usdlight.color.apply_display`, on files written here."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest

from usdlight.color import apply_display
from usdlight.imageio import ImageReadError, ImageWriteError, open_image, read_image, write_image
from usdlight.textures import TextureError, channel_layout, open_texture


def _write(path: Path, pixels: np.ndarray, pixel_type: str, **kw: object) -> Path:
    write_image(path, pixels, pixel_type, **kw)  # type: ignore[arg-type]
    return path


def test_info_and_bands_of_a_scanline_file(tmp_path: Path) -> None:
    pix = (np.arange(5 * 4 * 3, dtype=np.uint8).reshape(5, 4, 3) * 4).astype(np.uint8)
    path = _write(tmp_path / "a.png", pix, "uint8")
    with closing(open_image(str(path))) as reader:
        info = reader.info
        assert (info.width, info.height, info.channels) == (4, 5, 3)
        assert info.alpha_channel == -1
        assert info.format == "uint8"
        assert info.integer
        assert info.wrap_modes == ""
        bands = list(reader.bands(2))
    assert [first for first, _ in bands] == [0, 2, 4]
    assert [b.shape for _, b in bands] == [(2, 4, 3), (2, 4, 3), (1, 4, 3)]
    got = np.concatenate([b for _, b in bands])
    np.testing.assert_allclose(got, pix / 255.0, rtol=0, atol=1e-7)  # OIIO: float32 of n/255


def test_float_exr_attributes_in_order_and_read_back_by_prefix(tmp_path: Path) -> None:
    pix = np.full((2, 3, 4), 0.25, dtype=np.float32)
    path = _write(
        tmp_path / "a.exr",
        pix,
        "float",
        attributes=[("compression", "zip"), ("usdlight:mode", "phong"), ("other:x", "1")],
        channel_names=("R", "G", "B", "A"),
        alpha_channel=3,
    )
    with closing(open_image(str(path))) as reader:
        assert reader.info.format == "float"
        assert not reader.info.integer
        assert reader.info.alpha_channel == 3
    pixels, attributes = read_image(path, "usdlight:")
    assert pixels.shape == (2, 3, 4)
    assert attributes == {"usdlight:mode": "phong"}
    assert "other:x" in read_image(path)[1]


def test_open_errors_are_one_line_and_name_the_shown_path(tmp_path: Path) -> None:
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png\n\nat all")
    with pytest.raises(ImageReadError) as info:
        open_image(str(bad), "pkg.usdz[bad.png]")
    assert info.value.rows is None
    assert info.value.reason
    assert "\n" not in info.value.reason
    for path, message in (
        (bad, r"^cannot read texture .*bad\.png: "),
        (tmp_path / "missing.png", "texture not found"),
        (tmp_path, "texture is not a file"),
    ):
        with pytest.raises(TextureError, match=message), open_texture(str(path)):
            pass


def test_write_errors_are_image_write_errors(tmp_path: Path) -> None:
    with pytest.raises(ImageWriteError):
        write_image(tmp_path / "a.unknown-format", np.zeros((1, 1, 3), np.uint8), "uint8")
    with pytest.raises(ImageWriteError):
        write_image(tmp_path / "no" / "such" / "a.png", np.zeros((1, 1, 3), np.uint8), "uint8")


def test_open_texture_reads_a_package_member(tmp_path: Path) -> None:
    import zipfile

    png = _write(tmp_path / "t.png", np.full((2, 2, 3), 255, np.uint8), "uint8")
    pkg = tmp_path / "p.usdz"
    with zipfile.ZipFile(pkg, "w", zipfile.ZIP_STORED) as z:
        z.write(png, "tex/t.png")
    with open_texture(f"{pkg}[tex/t.png]") as texture:
        assert (texture.info.width, texture.info.height) == (2, 2)
        (first, band), *rest = list(texture.bands(8))
    assert first == 0
    assert not rest
    assert float(band.min()) == 1.0


@pytest.mark.parametrize(
    ("channels", "alpha", "expected"),
    [
        (3, -1, ((0, 1, 2), None)),
        (4, 3, ((0, 1, 2), 3)),
        (4, -1, ((0, 1, 2), None)),  # a fourth channel that is not alpha is ignored
        (1, -1, ((0, 0, 0), None)),  # grey repeats its channel
        (2, -1, ((0, 0, 0), 1)),  # grey + alpha, whatever the channels are called
        (1, 0, ((0, 0, 0), None)),  # a lone alpha channel reads as grey
        (4, 0, ((1, 2, 3), 0)),  # alpha first
    ],
)
def test_channel_layout(channels: int, alpha: int, expected: tuple[object, object]) -> None:
    assert channel_layout(channels, alpha) == expected


def test_apply_display_is_the_srgb_curve_in_place() -> None:
    rgb = np.array([[[0.0, 0.5, 1.0]]], dtype=np.float32)
    apply_display(rgb, "lin_rec709_scene", "sRGB - Display", "Un-tone-mapped")
    expected = [0.0, 1.055 * 0.5 ** (1 / 2.4) - 0.055, 1.0]
    np.testing.assert_allclose(rgb[0, 0], expected, atol=2e-3)  # OCIO's C1 form of the curve
    with pytest.raises(ValueError, match="display"):
        apply_display(rgb, "lin_rec709_scene", "no such display", "Un-tone-mapped")
    with pytest.raises(ValueError, match="float32"):
        apply_display(rgb.astype(np.float64), "lin_rec709_scene", "sRGB - Display", "x")  # type: ignore[arg-type]
