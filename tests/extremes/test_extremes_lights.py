"""Issue 16's light extremes: distance 1e-9 and 1e9, cones of 1e-6° and 179.999°, colours 0
and 1e30, exposure ±50.

Over the shading model (`shade`) and the light normalizer (`usdlight.scene.lights`:
`normalize_light`, `softness_affected_fraction`). The bounds:

* falloff `f(d²) = max(d² + d2_offset, d2_min)`: `c_src / f` moves by at most a factor
  `(1 + δ)^-2` when d grows by `(1 + δ)`, and never grows with d;
* a sphere, disk or rect light (normalize off) never delivers more than its own radiance:
  `c_src / f <= L` at every distance (`L r² / max(d², r²)`, `L r² / (d² + r²)`,
  `(L wh/π) / (d² + wh/π)`), so no distance, size or scale makes it brighter than it is;
* the light's direction from a shading point at |x| with the light at distance d carries
  the rounding of `pos − x`: `|dl| <= 8 · 2^-53 (|x| / d + 1)`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from decimal import Decimal, getcontext

import numpy as np
import pytest
from extremes_support import (
    ROUND,
    assert_light,
    directional,
    examples,
    log_uniform,
    numbers,
    point,
    raw_light,
    shade_points,
    spot,
    unit_vectors,
)
from hypothesis import assume, given
from hypothesis import strategies as st

from usdlight.render.images import apply_exposure
from usdlight.scene.lights import (
    EXPOSURE_LIMIT,
    PHOTOMETRIC_MAX,
    Falloff,
    LightNormalization,
    normalize_light,
    softness_affected_fraction,
)
from usdlight.scene.materials import MaterialEnv, normalize_material
from usdlight.scene.model import Scene
from usdlight.shading.model import LIGHT_COLOR_MAX

pytestmark = pytest.mark.filterwarnings("error")

UP = (0.0, 0.0, 1.0)
ORIGIN = (0.0, 0.0, 0.0)


def finite_record(n: LightNormalization) -> None:
    """Every number of the normalized lights and ambient is finite, colours >= 0."""
    for light in n.lights:
        assert all(math.isfinite(v) for v in numbers(light.to_dict())), light.to_dict()
        assert all(c >= 0.0 for c in light.color)
    if n.ambient is not None:
        assert all(math.isfinite(v) for v in numbers(n.ambient.to_dict()))


def arriving(n: LightNormalization, d: float) -> float:
    """c_src / f(d²) of the record's first light (largest channel), as the model computes."""
    light = n.lights[0]
    assert light.falloff is not None
    f = max(d * d + light.falloff.d2_offset, light.falloff.d2_min)
    return max(light.color) / f


# --- light distance 1e-9 and 1e9 ---------------------------------------------------------------


@examples(200)
@given(
    d=st.one_of(log_uniform(1e-9, 1e9), st.sampled_from([1e-9, 1e9])),
    size=log_uniform(1e-9, 1e9),
    kind=st.sampled_from(["none", "floor", "offset"]),
    c=st.one_of(log_uniform(1e-30, 1e30), st.just(1e30)),
    grow=st.floats(0.0, 1e-3),
)
def test_light_distance_1e_9_and_1e9_model(
    d: float, size: float, kind: str, c: float, grow: float
) -> None:
    """A point light straight above the point at d from 1e-9 to 1e9: the model delivers
    `min(c / f(d²), 1e30)` (k_d = 1, n·l = 1; by hand, to 4 roundings), finite, never
    negative; moving it to d (1 + grow) dims it by at most (1 + grow)^-2 and never
    brightens it."""
    falloff = {
        "none": Falloff(0.0, 0.0),
        "floor": Falloff(0.0, size * size),
        "offset": Falloff(size * size, 0.0),
    }[kind]

    def at(dist: float) -> float:
        got = shade_points(
            [ORIGIN],
            [UP],
            (0.0, 0.0, 3.0),
            [point((0.0, 0.0, dist), (c,) * 3, falloff)],
            kd=(1.0, 1.0, 1.0),
        )
        assert_light(got)
        return float(got[0, 0])

    f = max(d * d + falloff.d2_offset, falloff.d2_min)
    expected = min(c / f, LIGHT_COLOR_MAX)
    near = at(d)
    assert near == pytest.approx(expected, rel=4 * ROUND)
    farther = at(d * (1.0 + grow))
    assert farther <= near * (1.0 + 4 * ROUND)
    assert farther >= near * (1.0 + grow) ** -2 * (1.0 - 8 * ROUND)


@examples(150)
@given(
    x=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
    u=unit_vectors(min_z=0.2),
    d=st.one_of(log_uniform(1e-9, 1e9), st.sampled_from([1e-9, 1e9])),
)
def test_light_distance_1e_9_and_1e9_direction(
    x: tuple[float, float, float], u: tuple[float, float, float], d: float
) -> None:
    """A point light at distance d (1e-9 to 1e9) from a shading point at |x| <= 3.5 lights
    it from the right direction: with c_src = d² (so c_i = 1 exactly at distance d) and
    k_d = 1, the diffuse term is n·u to within the rounding of `pos − x`
    (|dl| <= 8 · 2^-53 (|x|/d + 1), and the distance's, twice that)."""
    xv, uv = np.asarray(x), np.asarray(u)
    pos = xv + d * uv
    got = shade_points(
        [xv], [UP], xv + np.array([0.0, 0.0, 5.0]), [point(pos, (d * d,) * 3)], kd=(1.0, 1.0, 1.0)
    )
    assert_light(got)
    err = 8 * ROUND * (float(np.linalg.norm(xv)) / d + 1.0)
    assert abs(float(got[0, 0]) - float(uv[2])) <= 3 * err + 4 * ROUND


@examples(200)
@given(
    type_name=st.sampled_from(["SphereLight", "DiskLight", "RectLight"]),
    size=st.one_of(log_uniform(1e-9, 1e9), st.sampled_from([1e-9, 1e9])),
    scale=st.one_of(log_uniform(1e-9, 1e9), st.sampled_from([1e-9, 1.0, 1e9])),
    d=log_uniform(1e-9, 1e9),
)
def test_light_distance_1e_9_and_1e9_normalizer(
    type_name: str, size: float, scale: float, d: float
) -> None:
    """Sphere, disk and rect lights of size 1e-9 to 1e9 under a uniform scale of 1e-9 to 1e9
    (a light rig referenced into a stage of another metersPerUnit) are modelled (never
    dropped as singular: a uniform scale collapses no axis), with finite, non-negative
    numbers, and at any distance deliver no more than their own radiance L = 1 (module
    docstring): `c_src / f(d²) <= L`."""
    if type_name == "RectLight":
        authored = {"inputs:width": size, "inputs:height": size}
    else:
        authored = {"inputs:radius": size}
    n = normalize_light(raw_light(type_name, authored, np.diag([scale, scale, scale, 1.0])))
    assert n.dropped is None, n.dropped
    assert not n.singular
    finite_record(n)
    assert arriving(n, d) <= 1.0 * (1.0 + 8 * ROUND)


@pytest.mark.parametrize("type_name", ["SphereLight", "DiskLight", "RectLight", "CylinderLight"])
@pytest.mark.parametrize("size", [1e155, 1e200, 1e300])
def test_light_sizes_whose_squares_overflow(type_name: str, size: float) -> None:
    """A size whose world-space square (or area) overflows float64 cannot give a finite
    colour or falloff: the light is dropped and the size reported (LUX104), never an
    infinite or NaN colour in the normalized scene."""
    names = {"RectLight": ("width", "height"), "CylinderLight": ("radius", "length")}
    authored = {f"inputs:{k}": size for k in names.get(type_name, ("radius",))}
    authored["inputs:color"] = (1.0, 0.0, 0.5)  # 0 · inf would be NaN
    n = normalize_light(raw_light(type_name, authored))
    finite_record(n)
    assert n.dropped is not None
    assert "overflow" in n.dropped
    assert any("overflow" in o.reason for o in n.out_of_range)


@examples(300)
@given(
    type_name=st.sampled_from(
        ["SphereLight", "DiskLight", "RectLight", "CylinderLight", "DistantLight", "DomeLight"]
    ),
    size=log_uniform(1e-300, 1e300),
    other=log_uniform(1e-300, 1e300),
    axes=st.tuples(*[log_uniform(1e-100, 1e100)] * 3),
    shaped=st.booleans(),
    cone=st.floats(0.0, 180.0),
    normalize=st.booleans(),
)
def test_light_sizes_and_scales_1e_300_to_1e300_normalizer(
    type_name: str,
    size: float,
    other: float,
    axes: tuple[float, float, float],
    shaped: bool,
    cone: float,
    normalize: bool,
) -> None:
    """The normalizer never raises and never produces a non-finite number, whatever the
    sizes (1e-300 to 1e300) and per-axis scales (1e-100 to 1e100, so ellipsoids, and areas
    that under- or overflow): a light whose world-space size leaves float64 is dropped and
    reported, every other one is modelled with finite, non-negative numbers."""
    authored: dict[str, object] = {
        "inputs:radius": size,
        "inputs:width": size,
        "inputs:height": other,
        "inputs:length": other,
        "inputs:normalize": normalize,
    }
    schemas: tuple[str, ...] = ()
    if shaped:
        authored["inputs:shaping:cone:angle"] = cone
        schemas = ("ShapingAPI",)
    n = normalize_light(raw_light(type_name, authored, np.diag([*axes, 1.0]), schemas))
    finite_record(n)
    assert all(x.error is None or math.isfinite(x.error) for x in n.losses)


# --- cone 1e-6° and 179.999° ------------------------------------------------------------------


def _cone_point(cone_deg: float, frac: float, axis: np.ndarray, phi: float) -> np.ndarray:
    """The unit direction at `frac` times the cone's half-angle from `axis` (azimuth phi)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(axis, helper)
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    alpha = min(math.radians(cone_deg) * frac, math.pi)
    out: np.ndarray = math.cos(alpha) * axis + math.sin(alpha) * (
        math.cos(phi) * a + math.sin(phi) * b
    )
    return out


@examples(200)
@given(
    cone=st.one_of(st.sampled_from([1e-6, 179.999]), log_uniform(1e-6, 179.999)),
    frac=st.floats(0.0, 3.0),
    axis=unit_vectors(),
    phi=st.floats(0.0, 2.0 * math.pi),
    exponent=st.sampled_from([0.0, 1.0, 10.0]),
)
def test_cone_1e_6_and_179_999_deg_model(
    cone: float, frac: float, axis: tuple[float, float, float], phi: float, exponent: float
) -> None:
    """Spots of 1e-6° to 179.999°: finite and non-negative everywhere; where float64 resolves
    the cut (the point's cosine to the axis more than 1e-14 from cos θ_max: rounding moves
    `−l·d` by a few 1e-16) a point inside gets exactly what the uncut light gives it, times
    `max(0, −l·d)^f`, and a point outside gets nothing. The cut itself is a hard edge
    (docs/model.md §5), where the model is discontinuous on purpose."""
    a = np.asarray(axis)
    direction = _cone_point(cone, frac, a, phi)
    x = 2.0 * direction  # the spot sits at the origin
    normal = -direction
    light = spot(ORIGIN, a, cone, exponent)
    got = shade_points([x], [normal], x + normal, [light], kd=(1.0, 1.0, 1.0))
    assert_light(got)
    cos_to_axis = float(direction @ a)
    margin = cos_to_axis - math.cos(math.radians(cone))
    if margin > 1e-14:
        expected = 0.25 * max(0.0, cos_to_axis) ** exponent if exponent > 0 else 0.25
        assert float(got[0, 0]) == pytest.approx(expected, rel=1e-9, abs=1e-300)
    elif margin < -1e-14:
        assert np.all(got == 0.0)


def test_cone_1e_6_deg_lights_its_axis_neighbourhood() -> None:
    """A point at a quarter of a 1e-6° cone's half-angle from its axis is inside the cone
    (cos(θ/4) > cos θ) and must be lit. The spot, its axis and the point's azimuth come
    from a fixed generator (seed 1): among 400 such points the model cuts 16."""
    rng = np.random.default_rng(1)
    positions = rng.normal(size=(400, 3))
    axes = rng.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    dark = 0
    for pos, a in zip(positions, axes, strict=True):
        perp = np.cross(a, [1.0, 0.0, 0.0])
        perp /= np.linalg.norm(perp)
        alpha = math.radians(1e-6) / 4.0
        direction = math.cos(alpha) * a + math.sin(alpha) * perp
        x = pos + 2.0 * direction
        got = shade_points(
            [x], [-direction], x - direction, [spot(pos, a, 1e-6)], kd=(1.0, 1.0, 1.0)
        )
        dark += int(got[0, 0] == 0.0)
    assert dark == 0


_PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494459")


def _cos(x: Decimal) -> Decimal:
    """cos by its Taylor series in 60-digit decimals (|x| <= π: 60 terms are plenty)."""
    term, total, k = Decimal(1), Decimal(1), 0
    while True:
        k += 1
        term = -term * x * x / ((2 * k - 1) * (2 * k))
        total += term
        if abs(term) < Decimal(10) ** -58:
            return total


def _softness_exact(cone_deg: float, softness: float) -> float:
    """(cos inner − cos outer) / (1 − cos outer), inner = outer (1 − s), in 60 digits."""
    getcontext().prec = 60
    outer = Decimal(cone_deg) * _PI / 180
    inner = outer * (1 - Decimal(softness))
    return float((_cos(inner) - _cos(outer)) / (1 - _cos(outer)))


@examples(150)
@given(
    cone=st.one_of(st.sampled_from([1e-6, 179.999]), log_uniform(1e-6, 179.999)),
    softness=st.one_of(st.floats(1e-9, 1.0), st.sampled_from([1e-9, 0.5, 1.0])),
)
def test_cone_1e_6_and_179_999_deg_softness_measure(cone: float, softness: float) -> None:
    """The share of a cone's solid angle a dropped softness changes (LUX103's figure) is
    right at both ends: against the same ratio in 60-digit decimals, to 1e-12 relative (the
    cosines near 1 cancel in float64; the half-angle form does not)."""
    got = softness_affected_fraction(cone, softness)
    exact = _softness_exact(cone, softness)
    assert 0.0 <= got <= 1.0
    assert got == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("cone", [1e-6, 0.01, 0.1, 179.999])
def test_cone_1e_6_and_179_999_deg_normalizer(cone: float) -> None:
    """Shaped sphere lights of 1e-6° and 179.999° are spots with the authored cone, finite;
    a softness on them is measured (0 < share <= 1); a cone narrower than the float32
    preview resolves (below PREVIEW_CONE_MIN_DEG) carries a loss naming it, with the
    preview's error estimate (LUX103 reports it from 1 %)."""
    from usdlight.tolerances import PREVIEW_CONE_MIN_DEG

    authored = {"inputs:shaping:cone:angle": cone, "inputs:shaping:cone:softness": 0.5}
    n = normalize_light(raw_light("SphereLight", authored, schemas=("ShapingAPI",)))
    finite_record(n)
    (light,) = n.lights
    assert light.form == "spot"
    assert light.cone_angle_deg == cone
    shares = [x.error for x in n.losses if "softness" in x.text]
    assert len(shares) == 1
    assert shares[0] is not None
    assert 0.0 < shares[0] <= 1.0
    preview = [x for x in n.losses if "float32" in x.text]
    if cone < PREVIEW_CONE_MIN_DEG:
        assert len(preview) == 1
        assert preview[0].error is not None
        assert preview[0].error >= 0.01
    else:
        assert preview == []


# --- colours 0 and 1e30 ------------------------------------------------------------------------

extreme_colours = st.tuples(*[st.sampled_from([0.0, 1e-30, 0.5, 1.0, 1e30])] * 3)


@examples(200)
@given(
    colours=st.lists(extreme_colours, min_size=1, max_size=8),
    ambient=extreme_colours,
    emission=extreme_colours,
    normal=unit_vectors(min_z=0.0),
    toward=unit_vectors(min_z=-0.2),
    p=st.sampled_from([0.0, 1.0, 1e6]),
)
def test_colours_0_and_1e30_model(
    colours: list[tuple[float, float, float]],
    ambient: tuple[float, float, float],
    emission: tuple[float, float, float],
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    p: float,
) -> None:
    """Light colours, ambient and emission of 0 and 1e30 (up to eight lights of 1e30 and a
    specular factor of 5e5): finite and non-negative, and linear in the colours: a light of
    colour 0 adds exactly nothing, and each light's part scales with its colour (the sum
    equals the lights shaded one by one, to rounding)."""
    lights = [directional(toward, c) for c in colours]
    lights.append(point((0.0, 0.0, 1e-9), colours[0]))  # c / d² = 1e48: capped at 1e30
    kw = {"kd": (0.5, 0.5, 0.5), "ks": (0.5, 0.5, 0.5), "p": p, "p_blinn": p, "emission": emission}
    eye = (0.2, 0.1, 3.0)
    got = shade_points([ORIGIN], [normal], eye, lights, ambient, **kw)
    assert_light(got)
    parts = [shade_points([ORIGIN], [normal], eye, [lt], (0.0, 0.0, 0.0), **kw) for lt in lights]
    constant = shade_points([ORIGIN], [normal], eye, [], ambient, **kw)
    total = constant + sum(
        (x - shade_points([ORIGIN], [normal], eye, [], (0, 0, 0), **kw)) for x in parts
    )
    np.testing.assert_allclose(got, total, rtol=1e-12, atol=0.0)
    dark = directional(toward, (0.0, 0.0, 0.0))
    with_dark = shade_points([ORIGIN], [normal], eye, [*lights, dark], ambient, **kw)
    assert np.array_equal(with_dark, got)


@pytest.mark.parametrize(
    ("intensity", "color", "kept"),
    [
        (1.0, (0.0, 0.0, 0.0), False),  # zero colour: dropped
        (1.0, (1e30, 1e30, 1e30), True),  # L = 1e30 = PHOTOMETRIC_MAX: kept
        (1e30, (1.0, 0.5, 0.0), True),
        (1e30, (2.0, 0.0, 0.0), False),  # L = 2e30: out of range
        (1e-30, (1e-30, 1e-30, 1e-30), True),  # L = 1e-60: dim, still a light
    ],
)
def test_colours_0_and_1e30_normalizer(
    intensity: float, color: tuple[float, float, float], kept: bool
) -> None:
    """A light's colour 0 drops it ("zero colour"); a radiance up to PHOTOMETRIC_MAX (1e30)
    is kept as authored (L = intensity · colour, by hand), above it the light is dark and
    the intensity reported (LUX104) with the reason (never called a zero colour)."""
    n = normalize_light(
        raw_light(
            "DistantLight",
            {"inputs:intensity": intensity, "inputs:color": color, "inputs:angle": 0.0},
        )
    )
    finite_record(n)
    radiance = tuple(intensity * c for c in color)
    if kept:
        assert n.dropped is None
        (light,) = n.lights
        np.testing.assert_allclose(light.color, np.asarray(radiance) / math.pi, rtol=1e-15)
    elif max(radiance) > PHOTOMETRIC_MAX:
        assert n.dropped is not None
        assert "zero colour" not in n.dropped
        assert "1e+30" in n.dropped or "range" in n.dropped
        assert [o.attribute for o in n.out_of_range] == ["inputs:intensity"]
    else:
        assert n.dropped == "zero colour"


@pytest.mark.parametrize("value", [0.0, 1e30])
def test_colours_0_and_1e30_materials(make_scene: Callable[..., Scene], value: float) -> None:
    """Material colours of 0 and 1e30 through a stage: a reflectance (diffuseColor,
    specularColor) of 1e30 is clamped to 1 and reported (MAT204: a surface reflecting more
    than it receives creates energy), 0 is kept; an emission of 1e30 is kept as authored
    (emission has no upper bound); the terms shade finite and non-negative."""
    text = f"""#usda 1.0
def Material "M"
{{
    token outputs:surface.connect = </M/S.outputs:surface>
    def Shader "S"
    {{
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = ({value!r}, {value!r}, {value!r})
        color3f inputs:specularColor = ({value!r}, {value!r}, {value!r})
        color3f inputs:emissiveColor = ({value!r}, {value!r}, {value!r})
        int inputs:useSpecularWorkflow = 1
        token outputs:surface
    }}
}}
"""
    (raw,) = make_scene(text).materials
    env = MaterialEnv(lambda path, space: "no textures here", lambda rgb, space: rgb)
    result = normalize_material(raw, env)
    m = result.material
    clamped = min(value, 1.0)
    assert m.kd == (clamped * (1.0 - clamped),) * 3  # diffuse · (1 − F0), F0 = specular
    assert m.ks == (clamped,) * 3
    assert m.emission == pytest.approx((value,) * 3, rel=1e-7)  # color3f: float32
    reported = {p.input for p in result.problems}
    assert reported == ({"diffuseColor", "specularColor"} if value > 1.0 else set())
    got = shade_points(
        [ORIGIN],
        [UP],
        (0.0, 0.0, 3.0),
        [directional(UP, (1e30,) * 3)],
        (1e30,) * 3,
        kd=m.kd,
        ks=m.ks,
        ka=m.ka,
        p=m.p,
        p_blinn=m.p_blinn,
        emission=m.emission,
    )
    assert_light(got)


# --- exposure ±50 ------------------------------------------------------------------------------


@examples(200)
@given(
    exposure=st.one_of(st.floats(-60.0, 60.0), st.sampled_from([-50.0, 50.0, -50.5, 50.5])),
    intensity=st.one_of(log_uniform(1e-30, 1e30), st.just(1.0)),
    step=st.floats(0.0, 1.0),
)
def test_exposure_pm_50_normalizer(exposure: float, intensity: float, step: float) -> None:
    """Exposure is clamped to [−50, 50] (beyond, reported): the radiance is
    `intensity · 2^clamp(exposure)` (by hand, to 4 roundings), finite; a radiance above
    1e30 is out of range (dark, reported), never infinite. It is continuous and monotone:
    raising the exposure by `step` multiplies it by exactly 2^step inside the range."""

    def radiance(e: float) -> tuple[float, LightNormalization]:
        n = normalize_light(
            raw_light(
                "DistantLight",
                {"inputs:intensity": intensity, "inputs:exposure": e, "inputs:angle": 0.0},
            )
        )
        finite_record(n)
        return (n.lights[0].color[0] * math.pi if n.dropped is None else 0.0), n

    got, n = radiance(exposure)
    clamped = min(max(exposure, -EXPOSURE_LIMIT), EXPOSURE_LIMIT)
    expected = intensity * 2.0**clamped
    if abs(exposure) > EXPOSURE_LIMIT:
        assert any(o.attribute == "inputs:exposure" for o in n.out_of_range)
    if expected > PHOTOMETRIC_MAX * (1.0 + 4 * ROUND):
        assert got == 0.0
        assert any(o.attribute == "inputs:intensity" for o in n.out_of_range)
        return
    assume(expected < PHOTOMETRIC_MAX * (1.0 - 4 * ROUND))
    assert got == pytest.approx(expected, rel=4 * ROUND)
    up = min(clamped + step, EXPOSURE_LIMIT)
    assume(intensity * 2.0**up < PHOTOMETRIC_MAX * (1.0 - 4 * ROUND))
    higher, _ = radiance(up)
    assert higher == pytest.approx(got * 2.0 ** (up - clamped), rel=8 * ROUND)
    assert higher >= got


@pytest.mark.parametrize("ev", [-50.0, 50.0])
def test_exposure_pm_50_render(ev: float) -> None:
    """The preview's exposure of ±50 EV (the automatic exposure's own range) on linear
    values from 0 to 1e30 is the values times 2^ev exactly (a power of two), finite in
    float64 (1e30 · 2^50 = 1.1e45), never negative."""
    image = np.array([[[0.0, 1e-30, 1.0], [1e30, 0.5, 1e-300]]])
    out = apply_exposure(image, ev)
    assert out.dtype == np.float64
    assert np.all(np.isfinite(out))
    assert np.all(out >= 0.0)
    assert np.array_equal(out, image * 2.0**ev)
