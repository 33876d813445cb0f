"""The per-pixel texture sampler (`usdlight.shading.texturing`): bilinear weights, wrap modes,
UDIM tile choice, UsdTransform2d, outputs and linearization, against values worked out by hand.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from usdlight.scene.materials import blinn_exponent
from usdlight.scene.texture_map import TermTexture, TextureLookup
from usdlight.shading.texturing import (
    TextureAtlas,
    TextureCache,
    Tile,
    load_atlas,
    reduction_factor,
    resolve_wrap,
    roughness_exponents,
    sample,
    texture_output,
    transform_st,
)
from usdlight.textures import texture_stats


def atlas(
    texels: list[list[list[float]]], wrap_s: str = "repeat", wrap_t: str = "repeat"
) -> TextureAtlas:
    t = np.asarray(texels, dtype=np.float32)
    if t.shape[-1] == 3:
        t = np.concatenate([t, np.ones((*t.shape[:2], 1), np.float32)], axis=2)
    h, w = t.shape[:2]
    return TextureAtlas(t, (Tile(0, 0, w, h),), False, wrap_s, wrap_t)


LOOK = TextureLookup(node="/M/tex", file="tex.png", wrap_s="repeat", wrap_t="repeat")
A, B, C, D = (0.1, 0.2, 0.3), (0.5, 0.6, 0.7), (0.9, 0.0, 0.4), (0.25, 1.0, 0.0)


def test_bilinear_on_a_2x2_texture_by_hand() -> None:
    # rows top-down as read: row 0 = [A, B] (t in (0.5, 1] with the flip), row 1 = [C, D]
    at = atlas([[A, B], [C, D]])
    got = sample(LOOK, at, [(0.5, 0.5), (0.25, 0.75), (0.75, 0.25), (0.5, 0.75), (0.375, 0.25)])
    mean = np.mean([A, B, C, D], axis=0)
    assert got[0, :3] == pytest.approx(mean)
    assert got[1, :3] == pytest.approx(A)  # texel centre of the top-left texel
    assert got[2, :3] == pytest.approx(D)  # bottom-right
    assert got[3, :3] == pytest.approx(np.add(A, B) / 2)
    # x = 0.375 * 2 - 0.5 = 0.25 between C (0.75) and D (0.25)
    assert got[4, :3] == pytest.approx(0.75 * np.array(C) + 0.25 * np.array(D))
    assert got[:, 3] == pytest.approx(1.0)


def test_flip_t_off_reads_row_0_at_t_0() -> None:
    at = atlas([[A, A], [C, C]])
    look = TextureLookup(node="/t", file="f", flip_t=False)
    assert sample(look, at, [(0.5, 0.25)])[0, :3] == pytest.approx(A)


@pytest.mark.parametrize(
    ("mode", "at_edge", "past_end"),
    [
        # texture [a, b] (w = 2): s = 0 sits between texel -1 and texel 0; s = 1.25 on texel 2
        ("repeat", "ab", "a"),
        ("mirror", "a", "b"),
        ("clamp", "a", "b"),
        ("black", "a/2", "0"),
    ],
)
def test_wrap_modes_by_hand(mode: str, at_edge: str, past_end: str) -> None:
    a, b = np.array([0.2, 0.4, 0.8]), np.array([1.0, 0.5, 0.0])
    at = atlas([[tuple(a), tuple(b)]], wrap_s=mode, wrap_t="clamp")
    got = sample(LOOK, at, [(0.0, 0.5), (1.25, 0.5)])[:, :3]
    expect = {"ab": (a + b) / 2, "a": a, "b": b, "a/2": a / 2, "0": np.zeros(3)}
    assert got[0] == pytest.approx(expect[at_edge])
    assert got[1] == pytest.approx(expect[past_end])


def test_black_wrap_is_zero_in_alpha_too_before_bias() -> None:
    at = atlas([[(1.0, 1.0, 1.0)]], wrap_s="black", wrap_t="black")
    look = TextureLookup(node="/t", file="f", bias=(0.1, 0.1, 0.1, 0.2))
    got = sample(look, at, [(3.0, 3.0)])
    assert got[0] == pytest.approx([0.1, 0.1, 0.1, 0.2])


def test_udim_tile_choice_and_missing_tiles() -> None:
    texels = np.zeros((3, 2, 4), np.float32)
    texels[0:1, 0:1] = (*A, 1.0)  # tile 1001: 1x1
    texels[1:3, 0:2] = (*B, 1.0)  # tile 1021 (s in [0, 1), t in [2, 3)): 2x2
    at = TextureAtlas(texels, (Tile(1001, 0, 1, 1), Tile(1021, 1, 2, 2)), True, "clamp", "clamp")
    look = TextureLookup(node="/t", file="t.<UDIM>.png", tiles={1001: "a", 1021: "b"},
                         fallback=(0.0, 0.0, 1.0, 1.0))  # fmt: skip
    got = sample(look, at, [(0.3, 0.4), (0.5, 2.5), (0.99, 2.01), (1.5, 0.5), (-0.2, 0.5),
                            (10.5, 0.5), (float("nan"), 0.5)])  # fmt: skip
    assert got[0, :3] == pytest.approx(A)
    assert got[1, :3] == pytest.approx(B)
    assert got[2, :3] == pytest.approx(B)  # clamped inside its tile, never tile 1001's texel
    for row in got[3:]:  # 1002 is not in the set; s < 0, s >= 10 and NaN are off the grid
        assert row == pytest.approx([0.0, 0.0, 1.0, 1.0])


def test_transform2d_by_hand() -> None:
    look = TextureLookup(node="/t", file="f", scale_st=(2.0, 1.0), rotation_deg=90.0,
                         translation_st=(0.1, 0.2))  # fmt: skip
    # scale: (0.5, 0.5); rotate 90°: (-0.5, 0.5); translate: (-0.4, 0.7)
    assert transform_st(look, [(0.25, 0.5)])[0] == pytest.approx([-0.4, 0.7])


def test_outputs_scale_bias_and_term_affine() -> None:
    at = atlas([[(0.2, 0.4, 0.6)]])
    look = TextureLookup(node="/t", file="f", scale=(2.0, 1.0, 1.0, 0.5), bias=(0.0, 0.1, 0.0, 0.0),
                         output="a")  # fmt: skip
    rgba = sample(look, at, [(0.5, 0.5)])
    assert rgba[0] == pytest.approx([0.4, 0.5, 0.6, 0.5])
    term = TermTexture("kd", look, offset=(0.1, 0.0, 0.0), gain=(1.0, 2.0, 0.0))
    assert texture_output(term, rgba)[0] == pytest.approx([0.6, 1.0, 0.0])
    rgb = TermTexture("kd", TextureLookup(node="/t", file="f"))
    assert texture_output(rgb, rgba)[0] == pytest.approx([0.4, 0.5, 0.6])


def test_unreadable_texture_gives_the_fallback_unscaled() -> None:
    look = TextureLookup(node="/t", file="/nonexistent.png", fallback=(0.3, 0.2, 0.1, 1.0),
                         scale=(2.0, 2.0, 2.0, 2.0))  # fmt: skip
    got = TextureCache("lin_rec709_scene").get(look)
    assert isinstance(got, str)
    assert "nonexistent" in got
    assert sample(look, None, [(0.5, 0.5)])[0] == pytest.approx([0.3, 0.2, 0.1, 1.0])


def test_wrap_metadata() -> None:
    assert resolve_wrap("useMetadata", "periodic") == "repeat"
    assert resolve_wrap("useMetadata", "mirror") == "mirror"
    assert resolve_wrap("useMetadata", None) == "black"
    assert resolve_wrap("clamp", "periodic") == "clamp"


def test_roughness_exponents_follow_materials_blinn_exponent() -> None:
    r = np.array([0.0, 0.0005, 0.1, 0.5, 0.77, 1.0, 1.5])
    p, pb = roughness_exponents(r)
    assert pb == pytest.approx([blinn_exponent(float(x)) for x in r])
    assert p == pytest.approx(pb / 4.0)
    assert pb[3] == pytest.approx(30.0)  # α = 0.25: 2/0.0625 - 2
    assert pb[5] == 0.0


def _write(path: Path, pixels: np.ndarray, fmt: str, **attrs: str) -> None:
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    for k, v in attrs.items():
        spec.attribute(k, v)
    assert out.open(str(path), spec)
    assert out.write_image(pixels)
    out.close()


def _srgb_to_linear(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def test_load_linearizes_as_the_mean_does(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    path = tmp_path / "t.png"
    _write(path, pixels, "uint8")
    at = load_atlas(TextureLookup(node="/t", file=str(path), source_color_space="sRGB"),
                    "lin_rec709_scene")  # fmt: skip
    assert at.texels.shape == (5, 7, 4)
    hand = np.vectorize(_srgb_to_linear)(pixels / 255.0)
    assert at.texels[..., :3] == pytest.approx(hand, abs=2e-4)
    assert at.texels[..., 3] == pytest.approx(1.0)
    stats = texture_stats(str(path), source_color_space="sRGB", rendering_space="lin_rec709_scene")
    assert at.texels[..., :3].reshape(-1, 3).mean(axis=0) == pytest.approx(stats.mean_rgb, abs=1e-6)
    assert at.wrap_s == at.wrap_t == "black"  # useMetadata, and a PNG carries none
    raw = load_atlas(TextureLookup(node="/t", file=str(path), source_color_space="raw"),
                     "lin_rec709_scene")  # fmt: skip
    assert raw.texels[..., :3] == pytest.approx(pixels / 255.0, abs=1e-6)


def test_grey_image_repeats_its_channel_and_exr_wrap_metadata(tmp_path: Path) -> None:
    pixels = np.array([[[0.25], [2.0]]], dtype=np.float32)
    path = tmp_path / "g.exr"
    _write(path, pixels, "float", wrapmodes="mirror,clamp")
    look = TextureLookup(node="/t", file=str(path), source_color_space="raw")
    at = load_atlas(look, "lin_rec709_scene")
    assert at.texels[0, :, :3] == pytest.approx(np.array([[0.25] * 3, [2.0] * 3]))
    assert (at.wrap_s, at.wrap_t) == ("mirror", "clamp")
    assert math.isclose(float(sample(look, at, [(0.5, 0.5)])[0, 0]), 1.125)


def _block_means(img: np.ndarray, f: int) -> np.ndarray:
    """Box-reduce by hand, block by block (ragged edge blocks average what they have)."""
    h, w = img.shape[:2]
    out = np.zeros((-(-h // f), -(-w // f), img.shape[2]))
    for r in range(out.shape[0]):
        for c in range(out.shape[1]):
            out[r, c] = img[r * f : (r + 1) * f, c * f : (c + 1) * f].mean(axis=(0, 1))
    return out


def test_large_textures_are_box_reduced_within_the_budget(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    pixels = rng.random((5, 7, 3)).astype(np.float32)
    path = tmp_path / "big.exr"
    _write(path, pixels, "float")
    look = TextureLookup(node="/t", file=str(path), source_color_space="raw")
    # 7 x 5 = 35 texels > 12; factor 2 gives 4 x 3 = 12
    at = load_atlas(look, "lin_rec709_scene", budget=12)
    assert at.reduced == 2
    assert at.texels.shape == (3, 4, 4)
    assert at.texels[..., :3] == pytest.approx(_block_means(pixels, 2), abs=1e-6)
    assert load_atlas(look, "lin_rec709_scene").reduced == 1


def test_tiled_file_reduced_across_tile_rows(tmp_path: Path) -> None:
    # 16 x 300 in 16 x 16 tiles, reduced by 7: read in bands of 240 rows (whole tile rows),
    # not a multiple of 7, so a band's last rows wait for the next band
    rng = np.random.default_rng(6)
    pixels = rng.random((300, 16, 3)).astype(np.float32)
    path = tmp_path / "tiled.tif"
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(16, 300, 3, "float")
    spec.tile_width = spec.tile_height = 16
    assert out.open(str(path), spec)
    assert out.write_image(pixels)
    out.close()
    look = TextureLookup(node="/t", file=str(path), source_color_space="raw")
    at = load_atlas(look, "lin_rec709_scene", budget=140)  # 3 x 43 = 129 at 7, 150 at 6
    assert at.reduced == 7
    assert at.texels[..., :3] == pytest.approx(_block_means(pixels, 7), abs=1e-6)


def test_udim_tiles_on_a_grid(tmp_path: Path) -> None:
    colours = {1001: (1.0, 0.0, 0.0), 1002: (0.0, 1.0, 0.0), 1011: (0.0, 0.0, 1.0),
               1013: (0.5, 0.5, 0.5)}  # fmt: skip
    tiles = {}
    for number, colour in colours.items():
        px = np.broadcast_to(np.asarray(colour, np.float32), (2, 2, 3)).copy()
        tiles[number] = str(tmp_path / f"t.{number}.exr")
        _write(Path(tiles[number]), px, "float")
    look = TextureLookup(node="/t", file="t.<UDIM>.exr", tiles=tiles, source_color_space="raw",
                         fallback=(0.25, 0.25, 0.25, 1.0))  # fmt: skip
    at = load_atlas(look, "lin_rec709_scene")
    assert {(t.row0, t.col0) for t in at.tiles} == {(0, 0), (0, 2), (2, 0), (2, 2)}
    got = sample(look, at, [(0.5, 0.5), (1.5, 0.5), (0.5, 1.5), (2.5, 1.5), (2.5, 0.5)])
    for row, number in zip(got[:4], (1001, 1002, 1011, 1013), strict=True):
        assert row[:3] == pytest.approx(colours[number])
    assert got[4] == pytest.approx([0.25, 0.25, 0.25, 1.0])  # 1003: no file


def test_reduction_factor_keeps_the_atlas_uploadable() -> None:
    assert reduction_factor([(4096, 4096)], 4096 * 4096) == 1
    assert reduction_factor([(8192, 8192)], 4096 * 4096) == 2
    # 4M texels but 65536 wide: a GL texture side is at most 16384
    assert reduction_factor([(65536, 64)], 4096 * 4096, max_side=16384) == 4
    # ten 4k UDIM tiles: 160M texels -> ceil(4096/f)^2 * 10 <= 16M at f = 4 (1024^2 * 10)
    assert reduction_factor([(4096, 4096)] * 10, 4096 * 4096) == 4
