"""Tests of usdlight.color against answers worked out here independently: the IEC 61966-2-1
sRGB formula, and the ACEScg to Rec.709 matrix derived from the published primaries."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from usdlight.color import (
    CONFIG_URI,
    CONVERSION_TOLERANCE,
    DEFAULT_RENDERING_SPACE,
    ColorSpaceError,
    canonical_space,
    convert_pixels,
    convert_rgb,
    is_data,
    resolve_texture_space,
)

SRGB = "sRGB Encoded Rec.709 (sRGB)"
LINEAR_709 = "Linear Rec.709 (sRGB)"
RAW = "Raw"

Float64s = npt.NDArray[np.float64]


def srgb_eotf(v: float) -> float:
    """IEC 61966-2-1: encoded sRGB value -> linear."""
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4


def close(got: tuple[float, ...], exact: tuple[float, ...]) -> bool:
    """Within CONVERSION_TOLERANCE of the colour's size, as the constant is defined."""
    scale = max(1.0, *(abs(v) for v in exact))
    return all(abs(g - e) <= CONVERSION_TOLERANCE * scale for g, e in zip(got, exact, strict=True))


def rgb_to_xyz(primaries: list[tuple[float, float]], white: tuple[float, float]) -> Float64s:
    """The RGB -> XYZ matrix of a space given its primaries' and white's xy chromaticities."""
    xyz = np.array([[x / y, 1.0, (1 - x - y) / y] for x, y in primaries]).T
    wx, wy = white
    scale = np.linalg.solve(xyz, np.array([wx / wy, 1.0, (1 - wx - wy) / wy]))
    matrix: Float64s = xyz * scale
    return matrix


def xyz_white(white: tuple[float, float]) -> Float64s:
    wx, wy = white
    return np.array([wx / wy, 1.0, (1 - wx - wy) / wy])


def acescg_to_rec709() -> Float64s:
    """From the AP1 and Rec.709 primaries (ACES S-2014-004, ITU-R BT.709), with a Bradford
    adaptation from the ACES white to D65."""
    ap1_white, d65 = (0.32168, 0.33767), (0.3127, 0.3290)
    ap1 = rgb_to_xyz([(0.713, 0.293), (0.165, 0.830), (0.128, 0.044)], ap1_white)
    rec709 = rgb_to_xyz([(0.64, 0.33), (0.30, 0.60), (0.15, 0.06)], d65)
    bradford = np.array(
        [[0.8951, 0.2664, -0.1614], [-0.7502, 1.7135, 0.0367], [0.0389, -0.0685, 1.0296]]
    )
    gain = (bradford @ xyz_white(d65)) / (bradford @ xyz_white(ap1_white))
    adapt = np.linalg.inv(bradford) @ np.diag(gain) @ bradford
    matrix: Float64s = np.linalg.inv(rec709) @ adapt @ ap1
    return matrix


# --- names ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        # USD / Color-Interop names
        ("lin_rec709_scene", LINEAR_709),
        ("srgb_rec709_scene", SRGB),
        ("lin_ap1_scene", "ACEScg"),
        ("lin_ap0_scene", "ACES2065-1"),
        ("g22_rec709_scene", "Gamma 2.2 Encoded Rec.709"),
        ("lin_p3d65_scene", "Linear P3-D65"),
        ("srgb_p3d65_scene", "sRGB Encoded P3-D65"),
        ("lin_rec2020_scene", "Linear Rec.2020"),
        ("lin_ciexyzd65_scene", "CIE XYZ-D65 - Scene-referred"),  # inactive in the config
        # OCIO names and aliases
        ("ACEScg", "ACEScg"),
        ("sRGB - Texture", SRGB),
        ("Linear Rec.709 (sRGB)", LINEAR_709),
        ("srgb_tx", SRGB),
        ("Raw", RAW),
        # UsdUVTexture sourceColorSpace tokens
        ("sRGB", SRGB),
        ("raw", RAW),
        # USD data names
        ("data", RAW),
        ("identity", RAW),
    ],
)
def test_canonical_space_names(name: str, expected: str) -> None:
    assert canonical_space(name) == expected


@pytest.mark.parametrize(
    ("name", "expected"),
    [("ACESCG", "ACEScg"), ("SRGB", SRGB), ("Lin_Rec709_Scene", LINEAR_709), ("IDENTITY", RAW)],
)
def test_canonical_space_ignores_case(name: str, expected: str) -> None:
    assert canonical_space(name) == expected


def test_default_rendering_space_is_linear_rec709() -> None:
    assert DEFAULT_RENDERING_SPACE == "lin_rec709_scene"
    assert canonical_space(DEFAULT_RENDERING_SPACE) == LINEAR_709
    assert CONFIG_URI == "ocio://studio-config-latest"


@pytest.mark.parametrize("name", ["auto", "AUTO", "not_a_space", "", "scene_linear", "unknown"])
def test_canonical_space_rejects_auto_roles_and_unknown_names(name: str) -> None:
    with pytest.raises(ColorSpaceError) as caught:
        canonical_space(name)
    message = str(caught.value)
    assert "\n" not in message
    assert repr(name) in message
    assert isinstance(caught.value, ValueError)


def test_is_data() -> None:
    assert all(is_data(n) for n in ("raw", "Raw", "data", "identity", "none", "Utility - Raw"))
    assert not any(is_data(n) for n in ("sRGB", "ACEScg", "lin_rec709_scene"))
    with pytest.raises(ColorSpaceError):
        is_data("auto")


# --- conversions ------------------------------------------------------------------------


@pytest.mark.parametrize("value", [0.5, 0.02, 1.0, 0.0, 128 / 255])
def test_srgb_to_linear_is_the_srgb_eotf(value: float) -> None:
    got = convert_rgb((value, value, value), "sRGB", "lin_rec709_scene")
    assert close(got, (srgb_eotf(value),) * 3), got


def test_srgb_half_decodes_to_the_formula() -> None:
    # The value named in the brief, spelled out: 0.21404114...
    got = convert_rgb((0.5, 0.5, 0.5), "srgb_rec709_scene", "lin_rec709_scene")
    assert got == pytest.approx(
        (((0.5 + 0.055) / 1.055) ** 2.4,) * 3, rel=0, abs=CONVERSION_TOLERANCE
    )


def test_linear_to_srgb_inverts() -> None:
    linear = srgb_eotf(0.73)
    assert close(convert_rgb((linear,) * 3, "lin_rec709_scene", "sRGB"), (0.73,) * 3)


def test_acescg_white_stays_white() -> None:
    assert close(convert_rgb((1.0, 1.0, 1.0), "ACEScg", "lin_rec709_scene"), (1.0, 1.0, 1.0))


@pytest.mark.parametrize("primary", [0, 1, 2])
def test_acescg_primaries_match_the_bradford_matrix(primary: int) -> None:
    rgb = [0.0, 0.0, 0.0]
    rgb[primary] = 1.0
    got = convert_rgb((rgb[0], rgb[1], rgb[2]), "lin_ap1_scene", "lin_rec709_scene")
    expected = tuple(float(v) for v in acescg_to_rec709()[:, primary])
    assert close(got, expected), (got, expected)
    assert got != (rgb[0], rgb[1], rgb[2])  # AP1 primaries lie outside Rec.709


def test_acescg_red_is_out_of_rec709_gamut() -> None:
    r, g, b = convert_rgb((1.0, 0.0, 0.0), "ACEScg", "lin_rec709_scene")
    assert r > 1.7
    assert g < 0
    assert b < 0


@pytest.mark.parametrize(
    ("src", "dst"),
    [("raw", "ACEScg"), ("sRGB", "data"), ("identity", "sRGB"), ("ACEScg", "lin_ap1_scene")],
)
def test_identity_conversions_are_exact(src: str, dst: str) -> None:
    rgb = (0.1234567890123, 2.5, -1.0)  # not float32-representable: no rounding happens
    assert convert_rgb(rgb, src, dst) == rgb


def test_convert_rgb_rejects_unknown_spaces() -> None:
    with pytest.raises(ColorSpaceError, match="nope"):
        convert_rgb((0.5, 0.5, 0.5), "nope", "ACEScg")
    with pytest.raises(ColorSpaceError, match="auto"):
        convert_rgb((0.5, 0.5, 0.5), "sRGB", "auto")


@pytest.mark.parametrize("channels", [3, 4, 5])
def test_convert_pixels_colour_only(channels: int) -> None:
    rng = np.random.default_rng(11)
    pixels = rng.random((6, 7, channels), dtype=np.float32)
    before = pixels.copy()
    out = convert_pixels(pixels, "sRGB", "lin_rec709_scene")
    assert out is not pixels
    assert out.dtype == np.float32
    assert out.shape == pixels.shape
    np.testing.assert_array_equal(pixels, before)  # input untouched
    np.testing.assert_array_equal(out[..., 3:], pixels[..., 3:])  # alpha and others, bit for bit
    expected = np.vectorize(srgb_eotf)(pixels[..., :3].astype(np.float64))
    np.testing.assert_allclose(out[..., :3], expected, rtol=0, atol=CONVERSION_TOLERANCE)


def test_convert_pixels_in_place() -> None:
    pixels = np.full((2, 3, 4), 0.5, dtype=np.float32)
    pixels[..., 3] = np.nan  # alpha is put back as it was, NaN included
    out = convert_pixels(pixels, "sRGB", "lin_rec709_scene", in_place=True)
    assert out is pixels
    assert np.isnan(pixels[..., 3]).all()
    np.testing.assert_allclose(pixels[..., :3], srgb_eotf(0.5), rtol=0, atol=CONVERSION_TOLERANCE)
    with pytest.raises(ValueError, match="float32"):
        convert_pixels(np.zeros((2, 3), dtype=np.float64), "sRGB", "ACEScg", in_place=True)
    with pytest.raises(ValueError, match="contiguous"):
        convert_pixels(np.zeros((2, 4), dtype=np.float32)[:, :3], "sRGB", "ACEScg", in_place=True)


def test_convert_pixels_accepts_float64_and_single_pixels() -> None:
    out = convert_pixels(np.array([1.0, 0.0, 0.0]), "ACEScg", "lin_rec709_scene")
    assert out.dtype == np.float32
    expected = acescg_to_rec709()[:, 0]
    np.testing.assert_allclose(out, expected, rtol=0, atol=2 * CONVERSION_TOLERANCE)


def test_convert_pixels_raw_is_identity_and_bad_shapes_fail() -> None:
    pixels = np.array([[0.25, 3.0, -2.0, 0.5]], dtype=np.float32)
    np.testing.assert_array_equal(convert_pixels(pixels, "raw", "ACEScg"), pixels)
    with pytest.raises(ValueError, match="C >= 3"):
        convert_pixels(np.zeros((4, 2), dtype=np.float32), "sRGB", "ACEScg")


def test_convert_pixels_matches_convert_rgb_for_hdr_values() -> None:
    rng = np.random.default_rng(12)
    pixels = (rng.random((50, 3)) * 100).astype(np.float32)
    out = convert_pixels(pixels, "ACEScg", "lin_rec709_scene")
    exact = pixels.astype(np.float64) @ acescg_to_rec709().T
    scale = np.maximum(1.0, np.abs(exact).max(axis=1, keepdims=True))
    assert (np.abs(out - exact) <= CONVERSION_TOLERANCE * scale).all()


# --- texture colour spaces --------------------------------------------------------------


@pytest.mark.parametrize(
    ("source", "file_space", "fmt", "expected"),
    [
        ("auto", None, "uint8", SRGB),
        ("auto", "", "uint8", SRGB),
        ("auto", None, "float", RAW),
        ("auto", None, "half", RAW),
        ("auto", None, "uint16", RAW),
        ("AUTO", None, "uint16", RAW),
        ("auto", "lin_ap1_scene", "uint8", "ACEScg"),
        ("auto", "srgb_rec709_scene", "half", SRGB),
        ("auto", "lin_rec709_scene", "uint8", LINEAR_709),
        ("auto", "data", "uint8", RAW),  # what OIIO reports for an EXR tagged "Raw"
        ("auto", "made_up_space", "uint8", SRGB),  # unreadable metadata: by format
        ("auto", "made_up_space", "half", RAW),
        ("auto", "auto", "float", RAW),
        ("sRGB", None, "float", SRGB),
        ("sRGB", "lin_ap1_scene", "half", SRGB),  # an explicit value beats the file
        ("raw", "srgb_rec709_scene", "uint8", RAW),
        ("ACEScg", None, "uint8", "ACEScg"),
        ("lin_rec709_scene", None, "half", LINEAR_709),
    ],
)
def test_resolve_texture_space(
    source: str, file_space: str | None, fmt: str, expected: str
) -> None:
    assert resolve_texture_space(source, file_space, fmt) == expected


def test_resolve_texture_space_rejects_unknown_explicit_names() -> None:
    with pytest.raises(ColorSpaceError, match="bogus"):
        resolve_texture_space("bogus", "srgb_rec709_scene", "uint8")
