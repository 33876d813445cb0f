"""Tests of usdlight.scene.lights against values worked out by hand from MODEL.md §2-§3.

Every light is a hand-built `RawLight` (no stage). Each table row carries the arithmetic
that gives its expected numbers; the expected values never call the code's own formulas.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pytest
from pxr import UsdLux

from usdlight.scene.lights import (
    CYLINDER_BROADSIDE_LOSS,
    LightNormalization,
    NormalizedLight,
    cone_irradiance,
    distant_tilt_leak,
    has_shaping,
    normalize_light,
    rect_as_disk_error,
    rect_on_axis_irradiance,
    softness_affected_fraction,
    thomsen_ellipsoid_area,
)
from usdlight.scene.lights.frame import light_frame
from usdlight.scene.model import AssetValue, MeshRecord, RawLight

# Any numpy warning raised by the code under test fails the test.
pytestmark = pytest.mark.filterwarnings("error")

PI = math.pi
S2_100 = math.sin(math.radians(100.0)) ** 2  # sin²100° = sin²80° = 0.969846


def raw(
    type_name: str,
    authored: Mapping[str, Any] | None = None,
    matrix: Any = None,
    schemas: Sequence[str] = (),
    visible: bool = True,
    blackbody: Mapping[float, tuple[float, float, float]] | None = None,
    rels: Mapping[str, tuple[str, ...]] | None = None,
    has_light_api: bool = True,
    path: str = "/L",
) -> RawLight:
    return RawLight(
        path=path,
        layer=None,
        type_name=type_name,
        applied_schemas=tuple(schemas),
        world_matrix=np.eye(4) if matrix is None else np.asarray(matrix, float),
        authored=dict(authored or {}),
        fallbacks={},
        relationships=dict(rels or {}),
        visible=visible,
        blackbody=dict(blackbody or {}),
        has_light_api=has_light_api,
    )


def norm(
    type_name: str, authored: Mapping[str, Any] | None = None, **kw: Any
) -> LightNormalization:
    meshes = kw.pop("meshes", None)
    texture_mean = kw.pop("texture_mean", None)
    return normalize_light(raw(type_name, authored, **kw), meshes, texture_mean)


def scale(sx: float, sy: float, sz: float, t: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.diag([sx, sy, sz, 1.0])
    m[3, :3] = t
    return m


def rows(x: Sequence[float], y: Sequence[float], z: Sequence[float]) -> np.ndarray:
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = x, y, z
    return m


def grey(v: float) -> tuple[float, float, float]:
    return (v, v, v)


def numbers(obj: Any) -> Iterator[float]:
    """Every number in a to_dict() tree (strings are skipped)."""
    if isinstance(obj, bool):
        return
    if isinstance(obj, int | float):
        yield float(obj)
    elif isinstance(obj, Mapping):
        for v in obj.values():
            yield from numbers(v)
    elif isinstance(obj, list | tuple):
        for v in obj:
            yield from numbers(v)


def assert_all_finite(n: LightNormalization) -> None:
    for light in n.lights:
        values = list(numbers(light.to_dict()))
        assert values, light
        assert all(math.isfinite(v) for v in values), light.to_dict()
    if n.ambient is not None:
        assert all(math.isfinite(v) for v in numbers(n.ambient.to_dict()))


def only(n: LightNormalization) -> NormalizedLight:
    assert len(n.lights) == 1, n.lights
    return n.lights[0]


def falloff_tuple(light: NormalizedLight) -> tuple[float, float] | None:
    return None if light.falloff is None else (light.falloff.d2_offset, light.falloff.d2_min)


def oor(n: LightNormalization) -> dict[str, Any]:
    """out_of_range entries as attribute -> value used."""
    return {o.attribute: o.used for o in n.out_of_range}


def approx_text(n: LightNormalization) -> str:
    """Everything said about the light (losses, features not modelled, notes, ranges)."""
    return " | ".join(only(n).approximations)


# ------------------------------------------------------------------ c_src and f(d²)

INT = "inputs:intensity"
N = "inputs:normalize"

# (type, authored, matrix, form, c_src (grey), falloff (d2_offset, d2_min) or None)
COLOR_CASES = [
    # DistantLight angle 0: θ_h = 0 -> L/π = 2/π = 0.63662
    ("DistantLight", {INT: 2.0, "inputs:angle": 0.0}, None, "directional", 2 / PI, None),
    # normalize on, θ_h = 0 -> L/π = 2/π
    ("DistantLight", {INT: 2.0, "inputs:angle": 0.0, N: True}, None, "directional", 2 / PI, None),
    # angle 60: θ_h = 30, off -> L sin²30° = 1 · 0.5² = 0.25
    ("DistantLight", {INT: 1.0, "inputs:angle": 60.0}, None, "directional", 0.25, None),
    # angle 60, on -> L/π = 1/π
    ("DistantLight", {INT: 1.0, "inputs:angle": 60.0, N: True}, None, "directional", 1 / PI, None),
    # angle 1: θ_h = 0.5°, off -> sin²(0.5°) = 0.0087265² = 7.6152e-5
    ("DistantLight", {INT: 1.0, "inputs:angle": 1.0}, None, "directional", 7.615242e-5, None),
    # angle 180: θ_h = 90, off -> L sin²90° = 3; on -> L/π = 3/π
    ("DistantLight", {INT: 3.0, "inputs:angle": 180.0}, None, "directional", 3.0, None),
    ("DistantLight", {INT: 3.0, "inputs:angle": 180.0, N: True}, None, "directional", 3 / PI, None),
    # angle 200: θ_h = 100 > 90, off -> L = 3
    ("DistantLight", {INT: 3.0, "inputs:angle": 200.0}, None, "directional", 3.0, None),
    # angle 200, on -> L/(π(2 - sin²100°)) = 3/(π · 1.030154) = 0.926989
    (
        "DistantLight",
        {INT: 3.0, "inputs:angle": 200.0, N: True},
        None,
        "directional",
        3 / (PI * (2 - S2_100)),
        None,
    ),
    # angle 360: θ_h = 180, off -> L = 1; on -> L/(π(2 - 0)) = 1/(2π)
    ("DistantLight", {INT: 1.0, "inputs:angle": 360.0}, None, "directional", 1.0, None),
    (
        "DistantLight",
        {INT: 1.0, "inputs:angle": 360.0, N: True},
        None,
        "directional",
        1 / (2 * PI),
        None,
    ),
    # SphereLight r 0.5, L 4: c = L r² = 4 · 0.25 = 1, f = max(d², r²): d2_min 0.25
    ("SphereLight", {INT: 4.0, "inputs:radius": 0.5}, None, "point", 1.0, (0.0, 0.25)),
    # normalize on -> L/(4π) = 4/(4π) = 1/π, the floor stays r² = 0.25
    ("SphereLight", {INT: 4.0, "inputs:radius": 0.5, N: True}, None, "point", 1 / PI, (0.0, 0.25)),
    # uniform scale 2: r_world = 0.5 · 2 = 1 -> c = 4 · 1 = 4, d2_min 1
    ("SphereLight", {INT: 4.0, "inputs:radius": 0.5}, scale(2, 2, 2), "point", 4.0, (0.0, 1.0)),
    # uniform scale 2, on: L/(4π) = 1/π regardless of size; d2_min 1
    (
        "SphereLight",
        {INT: 4.0, "inputs:radius": 0.5, N: True},
        scale(2, 2, 2),
        "point",
        1 / PI,
        (0.0, 1.0),
    ),
    # treatAsPoint changes no number: 4 · 0.25 = 1
    (
        "SphereLight",
        {INT: 4.0, "inputs:radius": 0.5, "treatAsPoint": True},
        None,
        "point",
        1.0,
        (0.0, 0.25),
    ),
    # radius fallback 0.5, intensity fallback 1: c = 1 · 0.25
    ("SphereLight", {}, None, "point", 0.25, (0.0, 0.25)),
    # exposure 1 doubles: 4 · 2 · 0.25 = 2
    (
        "SphereLight",
        {INT: 4.0, "inputs:exposure": 1.0, "inputs:radius": 0.5},
        None,
        "point",
        2.0,
        (0.0, 0.25),
    ),
    # exposure -1 halves: 4 · 0.5 · 0.25 = 0.5
    (
        "SphereLight",
        {INT: 4.0, "inputs:exposure": -1.0, "inputs:radius": 0.5},
        None,
        "point",
        0.5,
        (0.0, 0.25),
    ),
    # exposure -60 clamped to -50: 2^-50 · 1 · 0.25 = 2.2204e-16
    (
        "SphereLight",
        {INT: 1.0, "inputs:exposure": -60.0},
        None,
        "point",
        2.0**-50 * 0.25,
        (0.0, 0.25),
    ),
    # exposure 60 clamped to 50: 2^50 · 0.25 = 2.8147e14
    (
        "SphereLight",
        {INT: 1.0, "inputs:exposure": 60.0},
        None,
        "point",
        2.0**50 * 0.25,
        (0.0, 0.25),
    ),
    # intensity 1e30 stays a number: 1e30 · 0.25 = 2.5e29
    ("SphereLight", {INT: 1e30, "inputs:radius": 0.5}, None, "point", 2.5e29, (0.0, 0.25)),
    # DiskLight r 0.5: c = L r² = 0.25; f = d² + r²: d2_offset 0.25
    ("DiskLight", {INT: 1.0, "inputs:radius": 0.5}, None, "spot", 0.25, (0.25, 0.0)),
    # on: L/π
    ("DiskLight", {INT: 1.0, "inputs:radius": 0.5, N: True}, None, "spot", 1 / PI, (0.25, 0.0)),
    # scale (2,3,1): |X × Y| = |(2,0,0) × (0,3,0)| = 6 -> r² = 0.25 · 6 = 1.5
    ("DiskLight", {INT: 1.0, "inputs:radius": 0.5}, scale(2, 3, 1), "spot", 1.5, (1.5, 0.0)),
    # scale (1,1,5): |X × Y| = 1, the Z scale does not change the disk
    ("DiskLight", {INT: 1.0, "inputs:radius": 0.5}, scale(1, 1, 5), "spot", 0.25, (0.25, 0.0)),
    # RectLight 2 x 1: c = L w h/π = 2/π = 0.63662; f = d² + wh/π: d2_offset 2/π
    (
        "RectLight",
        {INT: 1.0, "inputs:width": 2.0, "inputs:height": 1.0},
        None,
        "spot",
        2 / PI,
        (2 / PI, 0.0),
    ),
    # on: L/π; offset still wh/π = 2/π
    (
        "RectLight",
        {INT: 1.0, "inputs:width": 2.0, "inputs:height": 1.0, N: True},
        None,
        "spot",
        1 / PI,
        (2 / PI, 0.0),
    ),
    # scale (2,3,1): w h = 2 · 1 · 6 = 12 -> c = 12/π, offset 12/π
    (
        "RectLight",
        {INT: 1.0, "inputs:width": 2.0, "inputs:height": 1.0},
        scale(2, 3, 1),
        "spot",
        12 / PI,
        (12 / PI, 0.0),
    ),
    # fallbacks 1 x 1: c = 1/π
    ("RectLight", {}, None, "spot", 1 / PI, (1 / PI, 0.0)),
    # CylinderLight ℓ 2 r 0.5: c = L r ℓ/2 = 0.5 · 2/2 = 0.5; f = max(d², r²): d2_min 0.25
    (
        "CylinderLight",
        {INT: 1.0, "inputs:length": 2.0, "inputs:radius": 0.5},
        None,
        "point",
        0.5,
        (0.0, 0.25),
    ),
    # on: L/(4π)
    (
        "CylinderLight",
        {INT: 1.0, "inputs:length": 2.0, "inputs:radius": 0.5, N: True},
        None,
        "point",
        1 / (4 * PI),
        (0.0, 0.25),
    ),
    # scale (3,1,1): ℓ = 2 · |X| = 6 -> c = 0.5 · 6/2 = 1.5, radius unchanged (|Y × Z| = 1)
    (
        "CylinderLight",
        {INT: 1.0, "inputs:length": 2.0, "inputs:radius": 0.5},
        scale(3, 1, 1),
        "point",
        1.5,
        (0.0, 0.25),
    ),
    # scale (1,2,2): r = 0.5 · sqrt(|Y × Z|) = 0.5 · sqrt(4) = 1 -> c = 1 · 2/2 = 1, d2_min 1
    (
        "CylinderLight",
        {INT: 1.0, "inputs:length": 2.0, "inputs:radius": 0.5},
        scale(1, 2, 2),
        "point",
        1.0,
        (0.0, 1.0),
    ),
    # scale (1,1,4): r = 0.5 · sqrt(1 · 4) = 1 -> c = 1, d2_min 1
    (
        "CylinderLight",
        {INT: 1.0, "inputs:length": 2.0, "inputs:radius": 0.5},
        scale(1, 1, 4),
        "point",
        1.0,
        (0.0, 1.0),
    ),
]


@pytest.mark.parametrize(
    ("type_name", "authored", "matrix", "form", "c_src", "falloff"), COLOR_CASES
)
def test_color_and_falloff(
    type_name: str,
    authored: dict[str, Any],
    matrix: Any,
    form: str,
    c_src: float,
    falloff: tuple[float, float] | None,
) -> None:
    n = norm(type_name, authored, matrix=matrix)
    light = only(n)
    assert light.form == form
    assert light.color == pytest.approx(grey(c_src), rel=1e-6)
    if falloff is None:
        assert light.falloff is None
    else:
        assert falloff_tuple(light) == pytest.approx(falloff, rel=1e-12, abs=1e-300)
    assert light.diffuse_scale == light.specular_scale == 1.0
    assert n.ambient is None
    assert_all_finite(n)


def test_color_is_multiplied_per_channel() -> None:
    # sphere r 1, L = 2 · (1, 0.5, 0.25) -> L r² = (2, 1, 0.5)
    n = norm("SphereLight", {INT: 2.0, "inputs:radius": 1.0, "inputs:color": (1.0, 0.5, 0.25)})
    assert only(n).color == pytest.approx((2.0, 1.0, 0.5))


def test_diffuse_and_specular_multipliers() -> None:
    n = norm("SphereLight", {"inputs:diffuse": 0.5, "inputs:specular": 2.0})
    light = only(n)
    assert (light.diffuse_scale, light.specular_scale) == (0.5, 2.0)
    n = norm("SphereLight", {"inputs:diffuse": -1.0})
    assert only(n).diffuse_scale == 0.0
    assert oor(n)["inputs:diffuse"] == 0.0


def test_exposure_clamp_is_reported() -> None:
    n = norm("SphereLight", {"inputs:exposure": 60.0})
    assert oor(n) == {"inputs:exposure": 50.0}
    n = norm("SphereLight", {"inputs:exposure": -60.0})
    assert oor(n) == {"inputs:exposure": -50.0}
    assert norm("SphereLight", {"inputs:exposure": 50.0}).out_of_range == ()


def test_radiance_overflow_drops_the_light() -> None:
    # 1e30 · 2^50 = 1.1e45 > 1e30: not kept as a number
    n = norm("SphereLight", {INT: 1e30, "inputs:exposure": 50.0})
    assert only(n).form == "none"
    assert "inputs:intensity" in oor(n)
    assert_all_finite(n)


# -------------------------------------------------------------------- spot shaping

S = ("ShapingAPI",)
CONE = "inputs:shaping:cone:angle"
FOCUS = "inputs:shaping:focus"
TINT = "inputs:shaping:focusTint"

# (type, authored, schemas, [(form, c_src rgb, cone, exponent), ...])
SPOT_CASES = [
    # sphere r 0.5 L 4 (c = 1), cone 30 focus 2 -> spot θ_max 30, f = focus = 2
    ("SphereLight", {INT: 4.0, CONE: 30.0, FOCUS: 2.0}, S, [("spot", grey(1.0), 30.0, 2.0)]),
    # ShapingAPI, no cone authored: schema fallback 90°, focus 0 -> f 0
    ("SphereLight", {}, S, [("spot", grey(0.25), 90.0, 0.0)]),
    # cone 0 -> spot of 0°
    ("SphereLight", {CONE: 0.0}, S, [("spot", grey(0.25), 0.0, 0.0)]),
    # cone 180 focus 0 -> no cone: a point
    ("SphereLight", {CONE: 180.0}, S, [("point", grey(0.25), None, None)]),
    # cone 200 (clamped to 180) -> a point
    ("SphereLight", {CONE: 200.0}, S, [("point", grey(0.25), None, None)]),
    # focusTint 0.5, focus 3, c = 1: part 0 (c·0.5, f 0), part 1 (c·(1-0.5), f 0 + 3)
    (
        "SphereLight",
        {INT: 4.0, CONE: 60.0, FOCUS: 3.0, TINT: grey(0.5)},
        S,
        [("spot", grey(0.5), 60.0, 0.0), ("spot", grey(0.5), 60.0, 3.0)],
    ),
    # tint (0.2, 0.5, 1): part 0 = c ⊙ tint, part 1 = c ⊙ (0.8, 0.5, 0)
    (
        "SphereLight",
        {INT: 4.0, CONE: 60.0, FOCUS: 3.0, TINT: (0.2, 0.5, 1.0)},
        S,
        [("spot", (0.2, 0.5, 1.0), 60.0, 0.0), ("spot", (0.8, 0.5, 0.0), 60.0, 3.0)],
    ),
    # cone 180 with focus and tint: the focus still shapes the emission, so two 180° spots
    # (0.5, f 0) + (0.5, f 3) whose colours sum to c = 1
    (
        "SphereLight",
        {INT: 4.0, CONE: 180.0, FOCUS: 3.0, TINT: grey(0.5)},
        S,
        [("spot", grey(0.5), 180.0, 0.0), ("spot", grey(0.5), 180.0, 3.0)],
    ),
    # focusTint 0 -> one part, f = 3
    (
        "SphereLight",
        {INT: 4.0, CONE: 60.0, FOCUS: 3.0, TINT: grey(0.0)},
        S,
        [("spot", grey(1.0), 60.0, 3.0)],
    ),
    # focus 0 with a tint -> one part, f = 0
    (
        "SphereLight",
        {INT: 4.0, CONE: 60.0, FOCUS: 0.0, TINT: grey(0.5)},
        S,
        [("spot", grey(1.0), 60.0, 0.0)],
    ),
    # DiskLight without ShapingAPI: spot 90°, f = 1 + 0 = 1; c = L r² = 0.25
    ("DiskLight", {}, (), [("spot", grey(0.25), 90.0, 1.0)]),
    # ShapingAPI without a cone: min(90, 90) = 90
    ("DiskLight", {}, S, [("spot", grey(0.25), 90.0, 1.0)]),
    # cone 40 -> 40
    ("DiskLight", {CONE: 40.0}, S, [("spot", grey(0.25), 40.0, 1.0)]),
    # cone 120 -> min(120, 90) = 90
    ("DiskLight", {CONE: 120.0}, S, [("spot", grey(0.25), 90.0, 1.0)]),
    # cone 0 -> 0
    ("DiskLight", {CONE: 0.0}, S, [("spot", grey(0.25), 0.0, 1.0)]),
    # focus 2 -> f = 1 + 2 = 3
    ("DiskLight", {FOCUS: 2.0}, S, [("spot", grey(0.25), 90.0, 3.0)]),
    # disk r 1 (c = 1), tint 0.5 focus 3: (0.5, f 1) and (0.5, f 1 + 3 = 4)
    (
        "DiskLight",
        {"inputs:radius": 1.0, FOCUS: 3.0, TINT: grey(0.5)},
        S,
        [("spot", grey(0.5), 90.0, 1.0), ("spot", grey(0.5), 90.0, 4.0)],
    ),
    # RectLight 1 x 1 (c = 1/π), cone 40 focus 1: θ_max 40, f = 1 + 1 = 2
    ("RectLight", {CONE: 40.0, FOCUS: 1.0}, S, [("spot", grey(1 / PI), 40.0, 2.0)]),
    # rect tint 0.5 focus 3: (0.5/π, f 1) and (0.5/π, f 4)
    (
        "RectLight",
        {FOCUS: 3.0, TINT: grey(0.5)},
        S,
        [("spot", grey(0.5 / PI), 90.0, 1.0), ("spot", grey(0.5 / PI), 90.0, 4.0)],
    ),
]


@pytest.mark.parametrize(("type_name", "authored", "schemas", "parts"), SPOT_CASES)
def test_spot_shaping(
    type_name: str,
    authored: dict[str, Any],
    schemas: tuple[str, ...],
    parts: list[tuple[str, tuple[float, float, float], float | None, float | None]],
) -> None:
    n = norm(type_name, authored, schemas=schemas)
    assert len(n.lights) == len(parts)
    for k, (light, (form, rgb, cone, exponent)) in enumerate(zip(n.lights, parts, strict=True)):
        assert light.part == k
        assert light.form == form
        assert light.color == pytest.approx(rgb, rel=1e-12, abs=1e-15)
        assert light.cone_angle_deg == cone
        assert light.falloff_exponent == exponent
        assert light.position == (0.0, 0.0, 0.0)
        if form == "spot":
            assert light.direction == pytest.approx((0.0, 0.0, -1.0))
    # the parts of a split light share one falloff and add up to the unsplit colour
    assert len({falloff_tuple(x) for x in n.lights}) == 1
    assert_all_finite(n)


def test_focus_tint_split_preserves_the_total() -> None:
    base = only(norm("DiskLight", {"inputs:radius": 1.0}, schemas=S)).color
    n = norm("DiskLight", {"inputs:radius": 1.0, FOCUS: 2.0, TINT: (0.1, 0.6, 0.9)}, schemas=S)
    total = np.sum([x.color for x in n.lights], axis=0)
    assert total == pytest.approx(base)


def test_cone_softness_loss() -> None:
    # cone 60, softness 0.5: inner edge 60 · (1 - 0.5) = 30°;
    # changed fraction (cos30 - cos60)/(1 - cos60) = (0.866025 - 0.5)/0.5 = 0.732051
    n = norm("SphereLight", {CONE: 60.0, "inputs:shaping:cone:softness": 0.5}, schemas=S)
    (loss,) = [x for x in n.losses if "softness" in x.text]
    assert loss.error == pytest.approx(0.732051, rel=1e-5)
    assert "softness" in approx_text(n)


# ----------------------------------------------------------------- out-of-range inputs

NAN = float("nan")
INF = float("inf")

# (type, authored, schemas, attribute reported, value used)
RANGE_CASES = [
    ("SphereLight", {INT: NAN}, (), INT, 1.0),
    ("SphereLight", {INT: INF}, (), INT, 1.0),
    ("SphereLight", {INT: -1.0}, (), INT, 0.0),
    ("SphereLight", {"inputs:exposure": NAN}, (), "inputs:exposure", 0.0),
    ("SphereLight", {"inputs:radius": -1.0}, (), "inputs:radius", 0.0),
    ("SphereLight", {"inputs:radius": NAN}, (), "inputs:radius", 0.5),
    ("SphereLight", {"inputs:color": (NAN, 1.0, 1.0)}, (), "inputs:color", [1.0, 1.0, 1.0]),
    ("SphereLight", {"inputs:color": (-1.0, 1.0, 1.0)}, (), "inputs:color", [0.0, 1.0, 1.0]),
    ("SphereLight", {"inputs:color": "red"}, (), "inputs:color", [1.0, 1.0, 1.0]),
    ("DistantLight", {"inputs:angle": NAN}, (), "inputs:angle", 0.53),
    ("DistantLight", {"inputs:angle": -5.0}, (), "inputs:angle", 0.0),
    ("DistantLight", {"inputs:angle": 400.0}, (), "inputs:angle", 360.0),
    ("SphereLight", {CONE: NAN}, S, CONE, 90.0),
    ("SphereLight", {CONE: -10.0}, S, CONE, 0.0),
    ("SphereLight", {CONE: 200.0}, S, CONE, 180.0),
    ("DiskLight", {CONE: -10.0}, S, CONE, 0.0),
    ("DiskLight", {CONE: 200.0}, S, CONE, 180.0),
    (
        "SphereLight",
        {CONE: 30.0, "inputs:shaping:cone:softness": NAN},
        S,
        "inputs:shaping:cone:softness",
        0.0,
    ),
    (
        "SphereLight",
        {CONE: 30.0, "inputs:shaping:cone:softness": -0.5},
        S,
        "inputs:shaping:cone:softness",
        0.0,
    ),
    (
        "SphereLight",
        {CONE: 30.0, "inputs:shaping:cone:softness": 1.5},
        S,
        "inputs:shaping:cone:softness",
        1.0,
    ),
    ("SphereLight", {CONE: 30.0, FOCUS: -2.0}, S, FOCUS, 0.0),
    ("DiskLight", {FOCUS: -2.0}, S, FOCUS, 0.0),
    ("SphereLight", {CONE: 30.0, FOCUS: NAN}, S, FOCUS, 0.0),
    ("SphereLight", {CONE: 30.0, FOCUS: 1.0, TINT: (NAN, 0.0, 0.0)}, S, TINT, [0.0, 0.0, 0.0]),
    ("RectLight", {"inputs:width": -2.0}, (), "inputs:width", 0.0),
    ("CylinderLight", {"inputs:length": NAN}, (), "inputs:length", 1.0),
    ("DomeLight", {"inputs:diffuse": NAN}, (), "inputs:diffuse", 1.0),
]


@pytest.mark.parametrize(("type_name", "authored", "schemas", "attribute", "used"), RANGE_CASES)
def test_out_of_range_is_reported_and_outputs_stay_finite(
    type_name: str,
    authored: dict[str, Any],
    schemas: tuple[str, ...],
    attribute: str,
    used: Any,
) -> None:
    n = norm(type_name, authored, schemas=schemas)
    assert oor(n)[attribute] == used
    assert_all_finite(n)
    if n.dropped is None:
        # the entry is also said in the light's approximations
        said = n.lights[0].approximations if n.lights else ()
        if n.ambient is not None:
            said = n.ambient.approximations
        assert attribute in " | ".join(said)


def test_clamped_values_are_the_ones_used() -> None:
    # cone -10 -> a spot of 0°; cone 200 -> 180 (a point); disk cone 200 -> 90
    assert only(norm("SphereLight", {CONE: -10.0}, schemas=S)).cone_angle_deg == 0.0
    assert only(norm("SphereLight", {CONE: 200.0}, schemas=S)).form == "point"
    assert only(norm("DiskLight", {CONE: 200.0}, schemas=S)).cone_angle_deg == 90.0
    # negative focus -> 0: disk exponent 1 + 0 = 1
    assert only(norm("DiskLight", {FOCUS: -2.0}, schemas=S)).falloff_exponent == 1.0
    # NaN angle -> the 0.53° fallback: θ_h 0.265° = 0.0046251 rad, sin² = 2.13916e-5
    light = only(norm("DistantLight", {"inputs:angle": NAN}))
    assert light.color == pytest.approx(grey(2.13916e-5), rel=1e-5)
    # negative colour channel clamped to 0: sphere r 0.5 -> (0, 0.25, 0.25)
    light = only(norm("SphereLight", {"inputs:color": (-1.0, 1.0, 1.0)}))
    assert light.color == pytest.approx((0.0, 0.25, 0.25))


def test_negative_intensity_is_dropped() -> None:
    n = norm("SphereLight", {INT: -3.0})
    assert only(n).form == "none"
    assert n.dropped == "zero intensity"
    assert oor(n) == {INT: 0.0}


# ---------------------------------------------------------------- colour temperature


def bb(t: float) -> tuple[float, float, float]:
    v = UsdLux.BlackbodyTemperatureAsRgb(t)
    return (float(v[0]), float(v[1]), float(v[2]))


def blackbody_map(*temps: float) -> dict[float, tuple[float, float, float]]:
    # what scene/extract/lights.py stores: B(T) for the authored T and the 6500 K fallback
    return {float(t): bb(t) for t in (*temps, 6500.0)}


CT = "inputs:colorTemperature"
ENABLE = "inputs:enableColorTemperature"


@pytest.mark.parametrize(
    ("temperature", "effective", "clamped"),
    [
        (500.0, 1000.0, True),  # below USD's range: B(1000) is used
        (20000.0, 10000.0, True),  # above: B(10000)
        (3000.0, 3000.0, False),
        (6500.0, 6500.0, False),  # not exactly white, kept as is
    ],
)
def test_color_temperature(temperature: float, effective: float, clamped: bool) -> None:
    n = norm(
        "SphereLight",
        {INT: 4.0, "inputs:radius": 0.5, ENABLE: True, CT: temperature},
        blackbody=blackbody_map(temperature),
    )
    # c = L r² ⊙ B(T) = 1 · B(T_effective); B may exceed 1 and is never clamped
    assert only(n).color == pytest.approx(bb(effective), rel=1e-12)
    notes = [x for x in n.notes if "colour temperature" in x]
    if clamped:
        (note,) = notes
        assert f"{effective:.0f} K used" in note
    else:
        assert notes == []


def test_color_temperature_off_is_white() -> None:
    n = norm("SphereLight", {CT: 2000.0}, blackbody=blackbody_map(2000.0))
    assert only(n).color == pytest.approx(grey(0.25))


def test_color_temperature_is_multiplied_with_color() -> None:
    n = norm(
        "SphereLight",
        {"inputs:radius": 1.0, "inputs:color": (0.5, 1.0, 2.0), ENABLE: True, CT: 3000.0},
        blackbody=blackbody_map(3000.0),
    )
    r, g, b = bb(3000.0)
    assert only(n).color == pytest.approx((0.5 * r, g, 2.0 * b))


def test_negative_color_temperature_uses_1000k() -> None:
    n = norm(
        "SphereLight",
        {INT: 4.0, "inputs:radius": 0.5, ENABLE: True, CT: -100.0},
        blackbody=blackbody_map(-100.0),
    )
    # USD clamps T to [1000, 10000]: B(-100) = B(1000) = (4.3055, 0.11836, 0)
    assert only(n).color == pytest.approx(bb(1000.0), rel=1e-9)


# ---------------------------------------------------------------------------- dome


def test_dome_is_ambient() -> None:
    # ambient = L · diffuse = 2 · 0.5 = 1
    n = norm("DomeLight", {INT: 2.0, "inputs:diffuse": 0.5})
    assert n.lights == ()
    assert n.ambient is not None
    assert n.ambient.color == pytest.approx(grey(1.0))
    assert "directionality" in " ".join(n.ambient.approximations)


@pytest.mark.parametrize("type_name", ["DomeLight", "DomeLight_1"])
def test_dome_ignores_normalize_and_transform(type_name: str) -> None:
    # normalize ignored, and a scale does not change the ambient: 3 · 1
    n = norm(type_name, {INT: 3.0, N: True}, matrix=scale(5, 5, 5))
    assert n.ambient is not None
    assert n.ambient.color == pytest.approx(grey(3.0))
    # exposure 1 doubles: 3 · 2 = 6
    n = norm(type_name, {INT: 3.0, "inputs:exposure": 1.0})
    assert n.ambient is not None
    assert n.ambient.color == pytest.approx(grey(6.0))


def test_dome_texture_uses_its_solid_angle_weighted_mean() -> None:
    calls: list[tuple[str, str]] = []

    def texture_mean(path: str, weighting: str) -> tuple[float, float, float]:
        calls.append((path, weighting))
        return (0.5, 0.25, 1.0)

    tex = AssetValue("sky.exr", "/abs/sky.exr")
    n = norm("DomeLight", {INT: 2.0, "inputs:texture:file": tex}, texture_mean=texture_mean)
    assert calls == [("/abs/sky.exr", "latlong-solid-angle")]
    assert n.ambient is not None
    # 2 · (0.5, 0.25, 1) = (1, 0.5, 2)
    assert n.ambient.color == pytest.approx((1.0, 0.5, 2.0))
    # unreadable texture: white, and said
    n = norm("DomeLight", {INT: 2.0, "inputs:texture:file": tex})
    assert n.ambient is not None
    assert n.ambient.color == pytest.approx(grey(2.0))
    assert any("could not be read" in x for x in n.not_modeled)


def test_dome_with_shaping_is_flagged() -> None:
    n = norm("DomeLight", {CONE: 30.0}, schemas=S)
    assert n.shaping_ignored is True
    assert norm("DomeLight").shaping_ignored is False


def test_rect_texture_uses_its_uniform_mean() -> None:
    def texture_mean(path: str, weighting: str) -> tuple[float, float, float]:
        assert weighting == "uniform"
        return (0.5, 0.5, 0.25)

    tex = AssetValue("a.png", "/abs/a.png")
    n = norm("RectLight", {"inputs:texture:file": tex}, texture_mean=texture_mean)
    # 1 x 1: L/π ⊙ mean = (0.5, 0.5, 0.25)/π
    assert only(n).color == pytest.approx((0.5 / PI, 0.5 / PI, 0.25 / PI))


# ---------------------------------------------------------------- dropped lights


@pytest.mark.parametrize(
    ("type_name", "kw", "reason"),
    [
        ("SphereLight", {"authored": {INT: 0.0}}, "zero intensity"),
        ("SphereLight", {"authored": {"inputs:color": (0.0, 0.0, 0.0)}}, "zero"),
        ("SphereLight", {"visible": False}, "invisible"),
        ("DomeLight", {"visible": False}, "invisible"),
        ("SphereLight", {"matrix": scale(0, 0, 0)}, "singular"),
        ("DiskLight", {"matrix": scale(1, 1, 0)}, "singular"),
        ("DistantLight", {"matrix": scale(1, 0, 1)}, "singular"),
        ("PortalLight", {}, "not modelled"),
        ("PluginLight", {}, "not modelled"),
        ("LightFilter", {}, "not modelled"),
        ("PluginLightFilter", {}, "not modelled"),
        ("SphereLight", {"has_light_api": False}, "not a UsdLux light"),
        ("FancyLight", {}, "unknown"),
        ("GeometryLight", {}, "no geometry"),
        ("GeometryLight", {"rels": {"geometry": ("/Nowhere",)}}, "not a readable mesh"),
    ],
)
def test_dropped_lights(type_name: str, kw: dict[str, Any], reason: str) -> None:
    n = norm(type_name, **kw)
    light = only(n)
    assert light.form == "none"
    assert light.color == (0.0, 0.0, 0.0)
    assert light.diffuse_scale == light.specular_scale == 0.0
    assert n.dropped is not None
    assert reason in n.dropped
    assert light.approximations == (n.dropped,)
    assert n.ambient is None
    assert_all_finite(n)


def test_zero_scale_is_singular() -> None:
    n = norm("SphereLight", matrix=scale(0, 0, 0))
    assert n.singular is True
    assert only(n).form == "none"
    assert norm("SphereLight").singular is False


@pytest.mark.parametrize("s", [1e-5, 1e-9, 1e-100, 1e9, 1e100])
def test_uniform_scale_is_never_singular(s: float) -> None:
    """Singularity is scale-free (issue 16's extremes): a sphere of radius 0.5 under a
    uniform scale s is a point light of radius 0.5 s: c_src = L r² = 0.25 s², floor r²."""
    n = norm("SphereLight", {"inputs:radius": 0.5}, matrix=scale(s, s, s))
    assert n.singular is False
    light = only(n)
    assert light.form == "point"
    assert light.color == pytest.approx(grey(0.25 * s * s), rel=1e-12)
    assert falloff_tuple(light) == pytest.approx((0.0, 0.25 * s * s), rel=1e-12)


def test_coplanar_axes_are_singular_whatever_the_scale() -> None:
    """Z in the XY plane (rows dependent): singular at any scale; Z tilted out of it by
    1e-9 rad is not (its unit rows' determinant is sin 1e-9, far above 1e-12)."""
    for s in (1e-9, 1.0, 1e9):
        assert norm("DiskLight", matrix=rows((s, 0, 0), (0, s, 0), (s, s, 0))).singular
    tilted = norm("DiskLight", matrix=rows((1, 0, 0), (0, 1, 0), (1, 0, 1e-9)))
    assert not tilted.singular


def test_radiance_above_the_limit_is_said_so() -> None:
    """intensity 1e15 at exposure 50: L = 1e15 · 2^50 = 1.13e30 > 1e30: dark, and the
    reason is the radiance, not a "zero colour"."""
    n = norm("SphereLight", {"inputs:intensity": 1e15, "inputs:exposure": 50.0})
    assert n.dropped == "radiance out of range (above the radiance limit 1e+30)"
    assert [(o.attribute, o.reason) for o in n.out_of_range] == [
        ("inputs:intensity", "above the radiance limit 1e+30")
    ]


@pytest.mark.parametrize("type_name", ["SphereLight", "DiskLight", "CylinderLight"])
def test_size_whose_square_overflows_is_dropped(type_name: str) -> None:
    """radius 1e155: r² = 1e310 is infinite, and colour (1, 0, 0) · inf would be NaN in
    the green channel: the light is dropped and the radius reported, nothing non-finite."""
    n = norm(type_name, {"inputs:radius": 1e155, "inputs:color": (1.0, 0.0, 0.0)})
    assert n.dropped == "its world-space size overflows float64 (no finite colour or falloff)"
    assert ("inputs:radius", "a size that overflows") in [
        (o.attribute, o.reason) for o in n.out_of_range
    ]
    assert_all_finite(n)


# ----------------------------------------------------------------- legacy names


def test_legacy_intensity_is_read_and_listed() -> None:
    # legacy intensity 3, r 0.5: 3 · 0.25 = 0.75
    n = norm("SphereLight", {"intensity": 3.0, "inputs:radius": 0.5})
    assert only(n).color == pytest.approx(grey(0.75))
    assert n.legacy == ("intensity",)


def test_prefixed_name_wins_over_legacy() -> None:
    # inputs:intensity 2 wins over intensity 5: 2 · 0.25 = 0.5
    n = norm("SphereLight", {INT: 2.0, "intensity": 5.0})
    assert only(n).color == pytest.approx(grey(0.5))
    assert n.legacy == ()


def test_several_legacy_names() -> None:
    # radius 1, color (1, 0, 0), intensity fallback 1: (1, 0, 0) · 1²
    n = norm("SphereLight", {"radius": 1.0, "color": (1.0, 0.0, 0.0)})
    assert only(n).color == pytest.approx((1.0, 0.0, 0.0))
    assert set(n.legacy) == {"radius", "color"}
    # a legacy shaping attribute: cone 30
    n = norm("SphereLight", {"shaping:cone:angle": 30.0}, schemas=S)
    assert only(n).cone_angle_deg == 30.0
    assert n.legacy == ("shaping:cone:angle",)


# ---------------------------------------------------------- features not modelled


def test_light_filters_are_ignored_and_said() -> None:
    n = norm("SphereLight", rels={"light:filters": ("/F2", "/F1")})
    assert n.not_modeled == ("light filter /F1 ignored", "light filter /F2 ignored")
    assert "light filter /F1 ignored" in only(n).approximations


def test_ies_profile_is_ignored_and_said() -> None:
    ies = AssetValue("spot.ies", "/abs/spot.ies")
    n = norm("SphereLight", {CONE: 30.0, "inputs:shaping:ies:file": ies}, schemas=S)
    assert any("IES profile @spot.ies@" in x for x in n.not_modeled)
    assert "IES profile" in approx_text(n)
    assert only(n).cone_angle_deg == 30.0  # the light itself is still modelled


def test_shadow_disabled_note() -> None:
    n = norm("SphereLight", {"inputs:shadow:enable": False}, schemas=("ShadowAPI",))
    assert any("shadows are disabled" in x for x in n.notes)


def test_cylinder_loss_is_quarter_pi() -> None:
    n = norm("CylinderLight")
    (loss,) = n.losses
    # broadside: point model / true = π/4 -> error 1 - 0.785398 = 0.214602
    assert loss.error == pytest.approx(0.214602, rel=1e-5)


def test_square_rect_loss() -> None:
    # 1 x 1 at d = sqrt(wh) = 1. Model: π · (1/π)/(1 + 1/π) = π/(π + 1) = 0.758547.
    # Exact (Howell C-11, X = Y = 0.5): sqrt(1.25) = 1.118034; 0.5/1.118034 = 0.447214;
    # atan(0.447214) = 0.420534; 2 · 2 · 0.447214 · 0.420534 = 0.752275.
    # Error 0.758547/0.752275 - 1 = 0.008338.
    n = norm("RectLight")
    (loss,) = [x for x in n.losses if "rect shape" in x.text]
    assert loss.error == pytest.approx(0.008338, rel=1e-3)


def test_distant_light_angular_size_loss() -> None:
    # angle 180: θ_h = 90. A plane tilted 90° sees half the hemisphere's cosine-weighted
    # solid angle: (π/2)/π = 0.5.
    n = norm("DistantLight", {"inputs:angle": 180.0})
    assert n.distant_half_angle_deg == 90.0
    assert n.distant_tilt_leak == pytest.approx(0.5, rel=1e-3)
    # angle 0: no loss, no leak
    n = norm("DistantLight", {"inputs:angle": 0.0})
    assert n.distant_half_angle_deg == 0.0
    assert n.distant_tilt_leak is None
    assert n.losses == ()


# ------------------------------------------------------------------------ transforms


@pytest.mark.parametrize(
    ("matrix", "direction", "position"),
    [
        (np.eye(4), (0, 0, -1), (0, 0, 0)),
        (scale(1, 1, 1, t=(1, 2, 3)), (0, 0, -1), (1, 2, 3)),
        # rotateX 90: rows X (1,0,0), Y (0,0,1), Z (0,-1,0) -> d = -Z = (0, 1, 0)
        (rows((1, 0, 0), (0, 0, 1), (0, -1, 0)), (0, 1, 0), (0, 0, 0)),
        # non-uniform scale: direction still unit
        (scale(1, 1, 5), (0, 0, -1), (0, 0, 0)),
        # mirrored (det -1) in X: Z row untouched -> (0, 0, -1)
        (scale(-1, 1, 1), (0, 0, -1), (0, 0, 0)),
        # mirrored in Z: Z row (0,0,-1) -> d = (0, 0, 1)
        (scale(1, 1, -1), (0, 0, 1), (0, 0, 0)),
        # Z row 3·(2,1,2)/3 = (2,1,2), |Z| = 3 -> d = -(2,1,2)/3 (X, Y completing a frame)
        (
            rows((1 / 3, 2 / 3, -2 / 3), (2 / 3, -2 / 3, -1 / 3), (2, 1, 2)),
            (-2 / 3, -1 / 3, -2 / 3),
            (0, 0, 0),
        ),
    ],
)
@pytest.mark.parametrize("type_name", ["DistantLight", "DiskLight", "RectLight"])
def test_direction_is_minus_z_row(
    type_name: str, matrix: np.ndarray, direction: tuple[float, ...], position: tuple[float, ...]
) -> None:
    n = norm(type_name, matrix=matrix)
    light = only(n)
    assert light.direction is not None
    assert light.direction == pytest.approx(direction, abs=1e-12)
    assert math.fsum(c * c for c in light.direction) == pytest.approx(1.0, abs=1e-12)
    if type_name != "DistantLight":
        assert light.position == pytest.approx(position)
    assert not n.singular
    assert not any("sheared" in x for x in n.notes)


def test_sheared_transform_is_noted() -> None:
    # Z row (0, 1, 1) is not orthogonal to Y (0, 1, 0): a shear. d = -(0, 1, 1)/√2
    n = norm("DiskLight", matrix=rows((1, 0, 0), (0, 1, 0), (0, 1, 1)))
    assert any("sheared" in x for x in n.notes)
    assert only(n).direction == pytest.approx((0.0, -1 / math.sqrt(2), -1 / math.sqrt(2)))
    # the disk's area scale |X × Y| = 1 is exact under the shear: r² = 0.25
    assert only(n).color == pytest.approx(grey(0.25))


# ---------------------------------------------------------------- ellipsoid sphere


def ellipsoid_area(a: float, b: float, c: float, n: int = 200) -> float:
    """Surface area by Gauss-Legendre quadrature of |∂p/∂θ × ∂p/∂φ| (independent of Thomsen)."""
    x, w = np.polynomial.legendre.leggauss(n)
    theta, wt = 0.5 * math.pi * (x + 1), 0.5 * math.pi * w
    phi, wp = math.pi * (x + 1), math.pi * w
    t, p = np.meshgrid(theta, phi, indexing="ij")
    st, ct, sp, cp = np.sin(t), np.cos(t), np.sin(p), np.cos(p)
    # p(θ, φ) = (a sθ cφ, b sθ sφ, c cθ); the cross product of its partials:
    nx, ny, nz = b * c * st * st * cp, a * c * st * st * sp, a * b * st * ct
    return float(wt @ np.sqrt(nx * nx + ny * ny + nz * nz) @ wp)


def test_ellipsoid_quadrature_is_right() -> None:
    assert ellipsoid_area(1, 1, 1) == pytest.approx(4 * PI, rel=1e-12)
    # prolate spheroid a = b = 1, c = 2: 2π a² (1 + c/(a e) asin e), e = sqrt(1 - 1/4)
    e = math.sqrt(0.75)
    assert ellipsoid_area(1, 1, 2) == pytest.approx(2 * PI * (1 + 2 / e * math.asin(e)), rel=1e-9)


@pytest.mark.parametrize(
    "axes",
    [(1.0, 1.0, 1.0), (2.0, 2.0, 2.0), (1.0, 2.0, 3.0), (1.0, 1.0, 10.0), (0.1, 1.0, 1.0)],
)
def test_thomsen_ellipsoid_area(axes: tuple[float, float, float]) -> None:
    # Thomsen p = 1.6 is within 1.061 % of the true area; a sphere is exact (4π r²)
    exact = ellipsoid_area(*axes)
    assert thomsen_ellipsoid_area(*axes) == pytest.approx(exact, rel=0.01061)
    if len(set(axes)) == 1:
        assert thomsen_ellipsoid_area(*axes) == pytest.approx(4 * PI * axes[0] ** 2, rel=1e-12)


@pytest.mark.parametrize(
    "matrix",
    [
        scale(1, 2, 3),
        # the same scale followed by a rotation about Z by 90° (rows rotate, norms stay)
        rows((0, 1, 0), (-2, 0, 0), (0, 0, 3)),
    ],
)
def test_sphere_under_non_uniform_scale(matrix: np.ndarray) -> None:
    # r 0.5, scale (1, 2, 3): an ellipsoid with semi-axes (0.5, 1, 1.5)
    n = norm("SphereLight", {INT: 1.0, "inputs:radius": 0.5}, matrix=matrix)
    light = only(n)
    r_true = math.sqrt(ellipsoid_area(0.5, 1.0, 1.5) / (4 * PI))  # ≈ 1.0115
    assert light.falloff is not None
    r_model = math.sqrt(light.falloff.d2_min)
    # Thomsen's ≤ 1.061 % area error is ≤ 0.53 % on the radius
    assert r_model == pytest.approx(r_true, rel=0.0053)
    assert light.color == pytest.approx(grey(r_model**2), rel=1e-12)  # c = L r²
    assert "Thomsen" in approx_text(n)


def test_sphere_under_shear_uses_the_ellipsoid_semi_axes() -> None:
    m = rows((1, 0, 0), (0.6, 0.8, 0), (0, 0, 1))
    n = norm("SphereLight", {INT: 1.0, "inputs:radius": 1.0}, matrix=m)
    # the image of the unit sphere under the 3x3 is an ellipsoid with semi-axes = its
    # singular values: M Mᵀ block [[1, .6], [.6, 1]] -> 1 ± 0.6 -> (√1.6, √0.4) and 1
    axes = np.linalg.svd(m[:3, :3], compute_uv=False)
    assert axes == pytest.approx([math.sqrt(1.6), 1.0, math.sqrt(0.4)])
    r2_true = ellipsoid_area(*axes) / (4 * PI)
    assert only(n).color == pytest.approx(grey(r2_true), rel=0.011)


# ---------------------------------------------------------------------- mesh lights


def quad_mesh(path: str = "/Mesh", matrix: np.ndarray | None = None) -> MeshRecord:
    # 2 x 1 quad in the XY plane, lifted to z = 3 by the world matrix translation
    return MeshRecord(
        path=path,
        layer=None,
        points=np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], dtype=np.float32),
        face_vertex_counts=np.array([4], dtype=np.int32),
        face_vertex_indices=np.array([0, 1, 2, 3], dtype=np.int32),
        world_matrix=scale(1, 1, 1, t=(0, 0, 3)) if matrix is None else matrix,
    )


def test_mesh_light_is_a_point_at_the_centroid() -> None:
    mesh = quad_mesh()
    n = normalize_light(
        raw("Mesh", {INT: 1.0}, schemas=("MeshLightAPI",), path="/Mesh"), {"/Mesh": mesh}
    )
    light = only(n)
    assert light.form == "point"
    assert light.source_type == "MeshLightAPI"
    # centroid of [0,2] x [0,1] at z = 3
    assert light.position == pytest.approx((1.0, 0.5, 3.0))
    # A = 2: c = L A/(4π) = 2/(4π) = 0.159155; f = max(d², A/π): d2_min 2/π = 0.63662
    assert light.color == pytest.approx(grey(0.159155), rel=1e-5)
    assert falloff_tuple(light) == pytest.approx((0.0, 0.63662), rel=1e-5)
    assert any("centroid" in x.text for x in n.losses)


def test_mesh_light_normalized_and_scaled() -> None:
    # normalize on: L/(4π)
    n = normalize_light(
        raw("Mesh", {INT: 1.0, N: True}, schemas=("MeshLightAPI",), path="/Mesh"),
        {"/Mesh": quad_mesh()},
    )
    assert only(n).color == pytest.approx(grey(1 / (4 * PI)))
    # mesh scaled 2: A = 2 · 4 = 8 -> c = 8/(4π), d2_min 8/π; centroid (2, 1, 3)
    mesh = quad_mesh(matrix=scale(2, 2, 2, t=(0, 0, 3)))
    n = normalize_light(raw("Mesh", schemas=("MeshLightAPI",), path="/Mesh"), {"/Mesh": mesh})
    light = only(n)
    assert light.color == pytest.approx(grey(8 / (4 * PI)))
    assert falloff_tuple(light) == pytest.approx((0.0, 8 / PI))
    assert light.position == pytest.approx((2.0, 1.0, 3.0))


def test_geometry_light_targets_its_mesh() -> None:
    n = normalize_light(
        raw("GeometryLight", {INT: 1.0}, rels={"geometry": ("/Mesh",)}), {"/Mesh": quad_mesh()}
    )
    light = only(n)
    assert light.source_type == "GeometryLight"
    assert light.position == pytest.approx((1.0, 0.5, 3.0))
    assert light.color == pytest.approx(grey(2 / (4 * PI)))


# --------------------------------------------------------------- helper functions


def test_cone_irradiance_by_hand() -> None:
    # facing plane: π sin²α -> 90°: π, 30°: π/4; a cone past the hemisphere still gives π
    assert cone_irradiance(90.0, 0.0) == pytest.approx(PI, rel=1e-4)
    assert cone_irradiance(30.0, 0.0) == pytest.approx(PI / 4, rel=1e-4)
    assert cone_irradiance(180.0, 0.0) == pytest.approx(PI, rel=1e-4)
    # hemisphere on a plane tilted 90°: ∫ max(0, x) dω over {z > 0} = π/2
    assert cone_irradiance(90.0, 90.0) == pytest.approx(PI / 2, rel=1e-4)
    # a 10° cone on a plane tilted 90° sees half its directions at tiny cosines: > 0
    assert 0 < cone_irradiance(10.0, 90.0) < 0.1 * cone_irradiance(10.0, 0.0)
    assert cone_irradiance(0.0, 0.0) == 0.0


def test_rect_on_axis_irradiance_by_hand() -> None:
    # square 2 x 2 at d = 1: X = Y = 1, sqrt(2) = 1.414214;
    # 2 · 2 · (1/1.414214) · atan(1/1.414214) = 4 · 0.707107 · 0.615480 = 1.740840
    assert rect_on_axis_irradiance(2.0, 2.0, 1.0) == pytest.approx(1.740840, rel=1e-6)
    # very close: an infinite plane, π; very far: w h/d²
    assert rect_on_axis_irradiance(1.0, 1.0, 1e-9) == pytest.approx(PI, rel=1e-6)
    assert rect_on_axis_irradiance(1.0, 2.0, 1e4) == pytest.approx(2e-8, rel=1e-6)


def test_softness_affected_fraction_by_hand() -> None:
    assert softness_affected_fraction(90.0, 0.0) == 0.0
    assert softness_affected_fraction(90.0, 1.0) == pytest.approx(1.0)
    # (cos 30° - cos 60°)/(1 - cos 60°) = 0.366025/0.5 = 0.732051
    assert softness_affected_fraction(60.0, 0.5) == pytest.approx(0.732051, rel=1e-6)
    assert softness_affected_fraction(0.0, 0.5) == 0.0
    # a 1e-6° cone: both cosines round to 1; the small-angle limit is
    # (o² − i²)/o² = 1 − (1 − s)² = s (2 − s) = 0.75 at s = 0.5 (error O(o²) = 3e-16)
    assert softness_affected_fraction(1e-6, 0.5) == pytest.approx(0.75, rel=1e-12)
    assert softness_affected_fraction(1e-6, 1e-9) == pytest.approx(2e-9 - 1e-18, rel=1e-9)


def test_thomsen_ellipsoid_area_does_not_overflow() -> None:
    """Semi-axes of 1e150 (a radius of 1e150 under scale (1, 2, 3)): (a b)^1.6 alone would
    overflow; the area is the (1, 2, 3) one times 1e300, and past float64, infinite."""
    assert thomsen_ellipsoid_area(1e150, 2e150, 3e150) == pytest.approx(
        thomsen_ellipsoid_area(1.0, 2.0, 3.0) * 1e300, rel=1e-12
    )
    assert thomsen_ellipsoid_area(1e160, 2e160, 3e160) == math.inf
    assert thomsen_ellipsoid_area(0.0, 0.0, 0.0) == 0.0


def test_distant_tilt_leak_by_hand() -> None:
    # hemisphere: a plane tilted 90° gets (π/2)/π = 0.5 of the facing irradiance
    assert distant_tilt_leak(90.0) == pytest.approx(0.5, rel=1e-3)
    # no cone, no leak; a narrow cone leaks a little, a wider one more
    assert distant_tilt_leak(0.0) == 0.0
    assert 0.0 < distant_tilt_leak(1.0) < distant_tilt_leak(10.0) < distant_tilt_leak(45.0) < 0.5


def test_rect_as_disk_error_by_hand() -> None:
    # 1 x 1 at d = 1: model π/(π + 1) = 0.758547 against Howell's 0.752275 (see
    # test_square_rect_loss): 0.008338
    assert rect_as_disk_error(1.0, 1.0, 1.0) == pytest.approx(0.008338, rel=1e-3)
    # the error depends on the shape only: a 2 x 2 rect at d = 2 is the same picture
    assert rect_as_disk_error(2.0, 2.0, 4.0) == pytest.approx(rect_as_disk_error(1.0, 1.0, 1.0))
    # a long thin rect is far from its equal-area disk
    assert rect_as_disk_error(10.0, 0.1, 1.0) > 10 * rect_as_disk_error(1.0, 1.0, 1.0)


def test_cylinder_broadside_loss_is_one_minus_quarter_pi() -> None:
    assert pytest.approx(0.214602, rel=1e-5) == CYLINDER_BROADSIDE_LOSS


def test_light_frame_by_hand() -> None:
    # Z row (0, 0, 2): direction (0, 0, -1); position from the translation row
    m = np.diag([1.0, 1.0, 2.0, 1.0])
    m[3, :3] = (1.0, 2.0, 3.0)
    f = light_frame(m)
    assert f.direction == (0.0, 0.0, -1.0)
    assert f.position == (1.0, 2.0, 3.0)
    assert (f.determinant, f.singular, f.sheared) == (2.0, False, False)
    assert f.area_scale() == 1.0
    # a zero Z row: no direction, singular
    f = light_frame(np.diag([1.0, 1.0, 0.0, 1.0]))
    assert f.direction is None
    assert f.singular
    # a non-finite matrix: determinant 0, singular; position falls back to the origin
    m = np.eye(4)
    m[3, 0] = math.inf
    f = light_frame(m)
    assert f.determinant == 0.0
    assert f.singular
    assert f.position == (0.0, 0.0, 0.0)
    # Z (0, 1, 1) against Y (0, 1, 0): cos 45° is a shear; X × Y still has length 1
    f = light_frame(rows((1, 0, 0), (0, 1, 0), (0, 1, 1)))
    assert f.sheared
    assert f.area_scale() == 1.0


def test_has_shaping() -> None:
    assert not has_shaping(raw("SphereLight"))
    assert has_shaping(raw("SphereLight", schemas=["ShapingAPI"]))
    assert has_shaping(raw("SphereLight", {"inputs:shaping:focus": 1.0}))
    assert has_shaping(raw("SphereLight", {"shaping:cone:angle": 30.0}))
