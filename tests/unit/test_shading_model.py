"""MODEL.md §5 (`usdlight.shading.model`) against values worked out by hand.

Each expected value is written from the lecture's formulas with `math` on scalars (angles
chosen so the cosines are known), never by calling the code's own vector arithmetic. Every
guard of §5 has its own test; any numpy warning fails the test.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.shading.model import (
    LIGHT_COLOR_MAX,
    MaterialArrays,
    bad_normal_mask,
    light_illuminates,
    shade,
    shade_material,
    specular_normalization,
)
from usdlight.shading.scene import ShadingMaterial

pytestmark = pytest.mark.filterwarnings("error")

UP = (0.0, 0.0, 1.0)
ORIGIN = (0.0, 0.0, 0.0)


def directional(
    toward: Sequence[float], color: Sequence[float] = (1.0, 1.0, 1.0), **kw: Any
) -> NormalizedLight:
    """A directional light whose `l` (towards the light) is `toward` (so d = -toward)."""
    t = np.asarray(toward, dtype=float)
    t = t / np.linalg.norm(t)
    return NormalizedLight(
        path=kw.pop("path", "/Sun"),
        part=0,
        source_type="DistantLight",
        form="directional",
        color=(float(color[0]), float(color[1]), float(color[2])),
        direction=(float(-t[0]), float(-t[1]), float(-t[2])),
        **kw,
    )


def point(
    position: Sequence[float],
    color: Sequence[float] = (1.0, 1.0, 1.0),
    falloff: Falloff | None = None,
    **kw: Any,
) -> NormalizedLight:
    return NormalizedLight(
        path=kw.pop("path", "/Bulb"),
        part=0,
        source_type="SphereLight",
        form="point",
        color=(float(color[0]), float(color[1]), float(color[2])),
        position=(float(position[0]), float(position[1]), float(position[2])),
        falloff=falloff if falloff is not None else Falloff(0.0, 0.0),
        **kw,
    )


def spot(
    position: Sequence[float],
    axis: Sequence[float],
    cone: float,
    exponent: float = 0.0,
    falloff: Falloff | None = None,
) -> NormalizedLight:
    return NormalizedLight(
        path="/Spot",
        part=0,
        source_type="SphereLight",
        form="spot",
        color=(1.0, 1.0, 1.0),
        position=(float(position[0]), float(position[1]), float(position[2])),
        direction=(float(axis[0]), float(axis[1]), float(axis[2])),
        cone_angle_deg=cone,
        falloff_exponent=exponent,
        falloff=falloff if falloff is not None else Falloff(0.0, 0.0),
    )


def one(
    position: Sequence[float] = ORIGIN,
    normal: Sequence[float] = UP,
    eye: Sequence[float] = (0.0, 0.0, 10.0),
    lights: Sequence[NormalizedLight] = (),
    ambient: Sequence[float] = (0.0, 0.0, 0.0),
    **material: Any,
) -> np.ndarray:
    """Shade one point; returns its RGB."""
    kw = {k: material.pop(k) for k in ("specular", "energy_normalized") if k in material}
    mat = MaterialArrays.uniform(1, **material)
    out = shade([position], [normal], eye, mat, lights, ambient, **kw)
    assert out.shape == (1, 3)
    return out[0]


# --------------------------------------------------------------------------- diffuse


def test_lambert_facing_and_tilted() -> None:
    kd = (0.5, 0.25, 1.0)
    facing = one(lights=[directional(UP, (2.0, 2.0, 2.0))], kd=kd)
    np.testing.assert_allclose(facing, [1.0, 0.5, 2.0], rtol=1e-15)
    # l at 60° from n: n·l = cos 60° = 0.5.
    tilted = directional((math.sin(math.radians(60)), 0.0, math.cos(math.radians(60))))
    np.testing.assert_allclose(one(lights=[tilted], kd=kd), [0.25, 0.125, 0.5], rtol=1e-14)


def test_back_side_gets_no_diffuse() -> None:
    assert np.all(one(lights=[directional((0.0, 0.3, -1.0))], kd=(1, 1, 1)) == 0.0)


# --------------------------------------------------------------------------- the guards


def test_zero_power_does_not_light_the_back_side() -> None:
    """p = 0 (roughness 1): 0^0 = 1 must not light a surface facing away from the light.

    The eye sits on the mirror direction R of the back-lit point, so R·e = 1 and an
    unguarded (R·e)^0 would add k_s.
    """
    l_dir = np.array([0.0, 0.6, -0.8])  # below the surface: n·l = -0.8
    r = 2.0 * float(l_dir @ np.array(UP)) * np.array(UP) - l_dir  # (0, -0.6, -0.8)
    for specular in ("phong", "blinn"):
        c = one(
            eye=tuple(5.0 * r),
            lights=[directional(l_dir)],
            ks=(1, 1, 1),
            p=0.0,
            p_blinn=0.0,
            specular=specular,
        )
        assert np.all(c == 0.0), specular


def test_zero_power_with_the_eye_behind_the_highlight_is_dark() -> None:
    """n·l > 0 but R·e <= 0 (eye below, or exactly perpendicular): the base is <= 0."""
    light = directional(UP)  # R = n
    below = one(eye=(0.0, 0.0, -5.0), lights=[light], ks=(1, 1, 1), p=0.0)
    grazing = one(eye=(5.0, 0.0, 0.0), lights=[light], ks=(1, 1, 1), p=0.0)  # R·e = 0
    assert np.all(below == 0.0)
    assert np.all(grazing == 0.0)
    # With the eye anywhere above, p = 0 gives the constant lobe k_s·(0+2)/2 = k_s.
    lobe = one(eye=(3.0, 1.0, 0.5), lights=[light], ks=(0.25, 0.25, 0.25), p=0.0)
    np.testing.assert_allclose(lobe, [0.25, 0.25, 0.25], rtol=1e-15)


def test_blinn_half_vector_undefined_when_l_is_minus_e() -> None:
    """h = (l + e)/|l + e| is 0/0 when the eye is exactly opposite the light."""
    l_dir = np.array([0.6, 0.0, 0.8])
    c = one(
        eye=tuple(-5.0 * l_dir),
        lights=[directional(l_dir)],
        ks=(1, 1, 1),
        p_blinn=0.0,
        specular="blinn",
    )
    assert np.all(np.isfinite(c))
    assert np.all(c == 0.0)  # kd = 0: only the (guarded) specular could contribute


@pytest.mark.parametrize(
    "normal",
    [(0.0, 0.0, 0.0), (np.nan, 0.0, 1.0), (np.inf, 0.0, 0.0), (1e-300, 0.0, 0.0)],
)
def test_unusable_normals_get_no_light_but_keep_emission_and_ambient(normal: Any) -> None:
    c = one(
        normal=normal,
        lights=[directional(UP), point((0.0, 0.0, 1.0))],
        ambient=(0.5, 0.5, 0.5),
        kd=(1, 1, 1),
        ka=(0.2, 0.4, 0.6),
        ks=(1, 1, 1),
        p=10.0,
        emission=(0.01, 0.02, 0.03),
    )
    np.testing.assert_allclose(c, [0.01 + 0.1, 0.02 + 0.2, 0.03 + 0.3], rtol=1e-15)
    assert bad_normal_mask([normal]).tolist() == [True]


def test_bad_normal_mask() -> None:
    normals = [(0, 0, 1), (0, 0, 0), (np.nan, 0, 0), (0, 0, 2), (1e-13, 0, 0), (1e200, 1e200, 0)]
    assert bad_normal_mask(normals).tolist() == [False, True, True, False, True, False]


def test_unnormalized_normal_is_normalized() -> None:
    c = one(normal=(0.0, 0.0, 7.0), lights=[directional(UP)], kd=(1, 1, 1))
    np.testing.assert_allclose(c, [1.0, 1.0, 1.0], rtol=1e-15)


def test_falloff_floor_bounds_the_light_as_d_goes_to_zero() -> None:
    """Sphere light of radius r = 0.5: f(d²) = max(d², r²) = 0.25 for d < 0.5."""
    fo = Falloff(0.0, 0.25)
    near = one(lights=[point((0.0, 0.0, 1e-9), falloff=fo)], kd=(1, 1, 1))
    np.testing.assert_allclose(near, [4.0, 4.0, 4.0], rtol=1e-15)  # 1 · n·l(=1) / 0.25
    far = one(lights=[point((0.0, 0.0, 2.0), falloff=fo)], kd=(1, 1, 1))
    np.testing.assert_allclose(far, [0.25, 0.25, 0.25], rtol=1e-15)  # 1 / 2²
    # Disk light: f = d² + r², r² = 1, at d = 0.5 -> 1/1.25.
    disk = one(lights=[point((0.0, 0.0, 0.5), falloff=Falloff(1.0, 0.0))], kd=(1, 1, 1))
    np.testing.assert_allclose(disk, [0.8, 0.8, 0.8], rtol=1e-15)


def test_light_at_the_point_and_zero_floor_give_nothing_not_infinity() -> None:
    at = one(lights=[point(ORIGIN, falloff=Falloff(0.0, 0.25))], kd=(1, 1, 1), ks=(1, 1, 1))
    assert np.all(at == 0.0)  # d = 0: no direction
    # d = 1e-200: d² underflows to 0, the light is at the point.
    under = one(lights=[point((0.0, 0.0, 1e-200), falloff=Falloff(0.0, 0.0))], kd=(1, 1, 1))
    assert np.all(under == 0.0)
    # d = 1e-155: d² = 1e-310 and 1/d² overflows; c_i is capped at LIGHT_COLOR_MAX.
    tiny = one(lights=[point((0.0, 0.0, 1e-155), falloff=Falloff(0.0, 0.0))], kd=(1, 1, 1))
    assert tiny[0] == pytest.approx(LIGHT_COLOR_MAX, rel=1e-6)


def test_cone_zero_gives_no_light_even_on_the_axis() -> None:
    c = one(lights=[spot((0.0, 0.0, 1.0), (0.0, 0.0, -1.0), cone=0.0)], kd=(1, 1, 1))
    assert np.all(c == 0.0)


def _spot_at_angle(angle_deg: float, cone: float, exponent: float) -> float:
    """Red channel at the origin (n = +z, kd = 1) of a spot 1 unit away along +z whose axis
    is tilted `angle_deg` away from pointing at the origin: n·l = 1, d = 1, so the value is
    the spot factor itself."""
    a = math.radians(angle_deg)
    axis = (math.sin(a), 0.0, -math.cos(a))
    light = spot((0.0, 0.0, 1.0), axis, cone=cone, exponent=exponent)
    return float(one(lights=[light], kd=(1, 1, 1))[0])


def test_cone_180_or_more_is_a_point_light() -> None:
    plain = float(one(lights=[point((0.0, 0.0, 1.0))], kd=(1, 1, 1))[0])
    assert plain == pytest.approx(1.0, rel=1e-15)
    for angle in (0.0, 90.0, 150.0, 180.0):  # the point lies behind the "axis" at 150°, 180°
        assert _spot_at_angle(angle, 180.0, 0.0) == pytest.approx(plain, rel=1e-12)
    assert _spot_at_angle(170.0, 250.0, 0.0) == pytest.approx(plain, rel=1e-12)


def test_wide_cone_with_exponent_clamps_the_negative_base() -> None:
    """A 180° cone with exponent 2: factor max(0, −l·d)², so 0 behind the light."""
    assert _spot_at_angle(60.0, 180.0, 2.0) == pytest.approx(0.25, rel=1e-12)  # cos²60°
    assert _spot_at_angle(120.0, 180.0, 2.0) == 0.0
    assert _spot_at_angle(120.0, 150.0, 1.0) == 0.0  # inside the cone, base < 0 -> 0
    assert _spot_at_angle(120.0, 150.0, 0.0) == pytest.approx(1.0, rel=1e-12)  # focus 0


def test_spot_edge_is_a_hard_cut() -> None:
    f = 3.0
    inside = _spot_at_angle(29.9, 30.0, f)
    assert inside == pytest.approx(math.cos(math.radians(29.9)) ** f, rel=1e-12)
    assert _spot_at_angle(30.1, 30.0, f) == 0.0
    assert _spot_at_angle(0.0, 30.0, f) == pytest.approx(1.0, rel=1e-15)


def test_huge_exponent_stays_finite() -> None:
    """p = 1e6: (R·e)^p is 1 at the exact peak, 0 a hair off it; (p+2)/2 = 500001."""
    light = directional(UP)
    peak = one(eye=(0.0, 0.0, 3.0), lights=[light], ks=(1, 1, 1), p=1e6)
    np.testing.assert_allclose(peak, [500001.0] * 3, rtol=1e-12)
    # 0.01/3 rad off the peak: cos^1e6 = exp(-1e6·(0.01/3)²/2) = exp(-5.56)
    near = one(eye=(0.01, 0.0, 3.0), lights=[light], ks=(1, 1, 1), p=1e6)
    assert near[0] == pytest.approx(500001.0 * math.exp(-1e6 * (0.01 / 3.0) ** 2 / 2), rel=1e-3)
    off = one(eye=(0.5, 0.0, 3.0), lights=[light], ks=(1, 1, 1), p=1e6)
    assert np.all(off == 0.0)  # 0.165 rad off: cos^1e6 underflows
    blinn = one(eye=(0.0, 0.0, 3.0), lights=[light], ks=(1, 1, 1), p_blinn=1e6, specular="blinn")
    np.testing.assert_allclose(blinn, [(1e6 + 8.0) / 8.0] * 3, rtol=1e-12)
    mirror = one(eye=(0.01, 0.0, 3.0), lights=[light], ks=(1, 1, 1), p=np.inf)
    assert np.all(mirror == 0.0)


def test_phong_and_blinn_peaks_by_hand() -> None:
    """l at 30° from n, the eye straight above the point (e = n).

    Phong: R = 2(n·l)n − l is at 30° on the other side, R·e = cos 30°.
    Blinn: h bisects l and e, at 15° from n, n·h = cos 15°.
    """
    l30 = (math.sin(math.radians(30)), 0.0, math.cos(math.radians(30)))
    args: dict[str, Any] = {"eye": (0.0, 0.0, 4.0), "lights": [directional(l30)], "ks": (1, 1, 1)}
    p, pb = 10.0, 40.0
    phong = one(p=p, p_blinn=pb, specular="phong", energy_normalized=False, **args)
    blinn = one(p=p, p_blinn=pb, specular="blinn", energy_normalized=False, **args)
    assert phong[0] == pytest.approx(math.cos(math.radians(30)) ** p, rel=1e-13)  # 0.2373
    assert blinn[0] == pytest.approx(math.cos(math.radians(15)) ** pb, rel=1e-13)  # 0.2503
    # Energy normalization: (10 + 2)/2 = 6 and (40 + 8)/8 = 6.
    phong_n = one(p=p, p_blinn=pb, specular="phong", **args)
    blinn_n = one(p=p, p_blinn=pb, specular="blinn", **args)
    assert phong_n[0] == pytest.approx(6.0 * phong[0], rel=1e-14)
    assert blinn_n[0] == pytest.approx(6.0 * blinn[0], rel=1e-14)


def test_specular_normalization_factors() -> None:
    np.testing.assert_allclose(
        specular_normalization(np.array([0.0, 2.0, 98.0]), "phong"), [1.0, 2.0, 50.0]
    )
    np.testing.assert_allclose(
        specular_normalization(np.array([0.0, 8.0, 792.0]), "blinn"), [1.0, 2.0, 100.0]
    )
    np.testing.assert_allclose(specular_normalization(np.array([-3.0, np.nan]), "phong"), [1, 1])
    with pytest.raises(ValueError, match="specular"):
        specular_normalization(1.0, "ward")  # type: ignore[arg-type]


def test_eye_at_the_point_gives_no_highlight() -> None:
    c = one(eye=ORIGIN, lights=[directional(UP)], kd=(0.5, 0.5, 0.5), ks=(1, 1, 1), p=0.0)
    np.testing.assert_allclose(c, [0.5, 0.5, 0.5], rtol=1e-15)


def test_eye_as_direction() -> None:
    """Orthographic cameras pass −view direction: the same e for every point."""
    mat = MaterialArrays.uniform(2, ks=(1, 1, 1), p=4.0)
    l_dir = (0.0, 0.6, 0.8)
    pts = [(0.0, 0.0, 0.0), (100.0, -5.0, 0.0)]
    out = shade(
        pts,
        [UP, UP],
        (0.0, -0.6, 0.8),
        mat,
        [directional(l_dir)],
        ORIGIN,
        eye_is_direction=True,
        energy_normalized=False,
    )
    np.testing.assert_allclose(out, np.ones((2, 3)), rtol=1e-14)  # e = R exactly


# --------------------------------------------------------------------------- sums and scales


def test_two_lights_add() -> None:
    a = directional((0.0, 0.6, 0.8), (1.0, 0.5, 0.25), path="/A")
    b = point((1.0, 0.0, 1.0), (0.5, 0.5, 2.0), path="/B")
    kw: dict[str, Any] = {"kd": (0.3, 0.6, 0.9), "ks": (0.2, 0.2, 0.2), "p": 8.0}
    both = one(lights=[a, b], **kw)
    np.testing.assert_allclose(both, one(lights=[a], **kw) + one(lights=[b], **kw), rtol=1e-14)
    # By hand: a gives c·kd·0.8; b at distance √2 (n·l = 1/√2) gives c/2 · kd/√2.
    diffuse = np.array([1.0, 0.5, 0.25]) * 0.8 + np.array([0.5, 0.5, 2.0]) / 2.0 / math.sqrt(2)
    np.testing.assert_allclose(one(lights=[a, b], kd=(1, 1, 1)), diffuse, rtol=1e-14)


def test_ambient_and_emission_only_without_lights() -> None:
    c = one(ambient=(0.5, 1.0, 2.0), kd=(9, 9, 9), ka=(0.2, 0.3, 0.4), emission=(1.0, 0.0, 0.5))
    np.testing.assert_allclose(c, [1.1, 0.3, 1.3], rtol=1e-15)


def test_diffuse_and_specular_scales() -> None:
    kw: dict[str, Any] = {"eye": (0.0, 0.0, 2.0), "kd": (0.5, 0.5, 0.5), "ks": (0.1, 0.1, 0.1)}
    base = one(lights=[directional(UP)], **kw)
    np.testing.assert_allclose(base, [0.6, 0.6, 0.6], rtol=1e-14)  # 0.5 + 0.1·(0+2)/2
    scaled = one(lights=[directional(UP, diffuse_scale=0.5, specular_scale=3.0)], **kw)
    np.testing.assert_allclose(scaled, [0.25 + 0.3] * 3, rtol=1e-14)
    off = one(lights=[directional(UP, diffuse_scale=0.0, specular_scale=0.0)], **kw)
    assert np.all(off == 0.0)


def test_form_none_and_broken_lights_contribute_nothing() -> None:
    dead = [
        NormalizedLight(path="/X", part=0, source_type="PortalLight", form="none", color=(1, 1, 1)),
        NormalizedLight(
            path="/D",
            part=0,
            source_type="DistantLight",
            form="directional",
            color=(1, 1, 1),
            direction=(0.0, 0.0, 0.0),
        ),
        NormalizedLight(
            path="/P",
            part=0,
            source_type="SphereLight",
            form="point",
            color=(1, 1, 1),
            position=(np.nan, 0.0, 1.0),
        ),
        spot((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), cone=45.0),  # no axis
    ]
    assert np.all(one(lights=dead, kd=(1, 1, 1), ks=(1, 1, 1)) == 0.0)


# --------------------------------------------------------------------------- light linking


LINK = {"include_root": False, "includes": ["/World/A"], "excludes": ["/World/A/B"]}


@pytest.mark.parametrize(
    ("path", "lit"),
    [
        ("/World/A", True),
        ("/World/A/X/Mesh", True),
        ("/World/A/B", False),
        ("/World/A/B/Mesh", False),
        ("/World/AB", False),  # a sibling whose name starts alike is not a descendant
        ("/World/C", False),
        (None, True),
    ],
)
def test_light_link_membership(path: str | None, lit: bool) -> None:
    assert light_illuminates(directional(UP, light_link=LINK), path) is lit


def test_light_link_include_root_and_exclude() -> None:
    link = {"include_root": True, "includes": [], "excludes": ["/World/Hidden"]}
    light = directional(UP, light_link=link)
    assert light_illuminates(light, "/World/Other")
    assert not light_illuminates(light, "/World/Hidden/Mesh")
    assert light_illuminates(directional(UP), "/Anything")  # no link: lights everything


def test_light_link_in_shade() -> None:
    linked = directional(UP, (1.0, 1.0, 1.0), light_link=LINK, path="/Linked")
    free = directional(UP, (0.5, 0.5, 0.5), path="/Free")
    mat = MaterialArrays.uniform(3, kd=(1, 1, 1))
    pts, nrm = np.zeros((3, 3)), np.tile(UP, (3, 1))
    paths = ["/World/A/Mesh", "/World/A/B/Mesh", "/World/C"]
    out = shade(pts, nrm, (0, 0, 5), mat, [linked, free], ORIGIN, mesh_paths=paths)
    np.testing.assert_allclose(out[:, 0], [1.5, 0.5, 0.5], rtol=1e-15)
    one_path = shade(pts, nrm, (0, 0, 5), mat, [linked, free], ORIGIN, mesh_path="/World/C")
    np.testing.assert_allclose(one_path[:, 0], [0.5, 0.5, 0.5], rtol=1e-15)


# --------------------------------------------------------------------------- arrays


def test_shade_material_uses_the_index() -> None:
    mats = [
        ShadingMaterial("/M0", ka=(0, 0, 0), kd=(1.0, 0.0, 0.0), ks=(0, 0, 0), p=0, p_blinn=0),
        ShadingMaterial(
            "/M1",
            ka=(0, 0, 0),
            kd=(0.0, 0.5, 0.0),
            ks=(0, 0, 0),
            p=0,
            p_blinn=0,
            emission=(0.0, 0.0, 0.25),
        ),
    ]
    out = shade_material(
        np.zeros((3, 3)), np.tile(UP, (3, 1)), (0, 0, 1), mats, [1, 0, 1], [directional(UP)], ORIGIN
    )
    np.testing.assert_allclose(out, [[0, 0.5, 0.25], [1, 0, 0], [0, 0.5, 0.25]], rtol=1e-15)
    with pytest.raises(IndexError):
        MaterialArrays.from_materials(mats, [2])


def test_many_points_chunked_and_garbage_inputs_stay_finite() -> None:
    """More points than one chunk, with NaN/inf/huge inputs mixed in: finite, no warning."""
    rng = np.random.default_rng(7)
    n = 300_000
    pos = rng.normal(size=(n, 3))
    nrm = rng.normal(size=(n, 3))
    pos[::97] = np.nan
    nrm[::89] = np.inf
    nrm[::83] = 0.0
    pos[::79] = 1e200
    mat = MaterialArrays.uniform(n, kd=(0.5, 0.5, 0.5), ks=(0.5, 0.5, 0.5), p=1e6, p_blinn=0.0)
    lights = [
        directional((0.2, 0.3, 1.0)),
        point((0.0, 0.0, 0.0), falloff=Falloff(0.0, 0.0)),
        spot((1.0, 1.0, 1.0), (-1.0, -1.0, -1.0), cone=45.0, exponent=1e6),
    ]
    for specular in ("phong", "blinn"):
        out = shade(pos, nrm, (0.0, 0.0, 5.0), mat, lights, (0.1, 0.1, 0.1), specular=specular)
        assert out.shape == (n, 3)
        assert np.all(np.isfinite(out))
    # The same point gives the same value whichever chunk it falls in.
    first = shade(pos[:10], nrm[:10], (0.0, 0.0, 5.0), mat.take(slice(0, 10)), lights, ORIGIN)
    again = shade(pos, nrm, (0.0, 0.0, 5.0), mat, lights, ORIGIN)[:10]
    np.testing.assert_array_equal(first, again)


def test_shape_errors() -> None:
    mat = MaterialArrays.uniform(2)
    with pytest.raises(ValueError, match="normals"):
        shade(np.zeros((2, 3)), np.zeros((3, 3)), ORIGIN, mat, [], ORIGIN)
    with pytest.raises(ValueError, match=r"materials\.kd"):
        shade(np.zeros((3, 3)), np.zeros((3, 3)), ORIGIN, mat, [], ORIGIN)
    with pytest.raises(ValueError, match="specular"):
        shade(np.zeros((2, 3)), np.zeros((2, 3)), ORIGIN, mat, [], ORIGIN, specular="ward")  # type: ignore[arg-type]
