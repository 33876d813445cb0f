"""Brute-force checks that the normalized lights deliver the irradiance of the real emitters.

For an emitter of uniform radiance L (UsdLux's base radiance), the irradiance on a small
receiver facing it is E = ∫ L cosθ_r cosθ_e / |x - y|² dA over the emitter surface (or
E = ∫ L cosθ dω over the directions that hit it). The integrals here are deterministic
Gauss-Legendre quadratures over the emitter geometry and use none of the code's formulas.
The model's on-axis irradiance is E_model = π c_src / f(d²) (MODEL.md §2: c = E⊥/π; the
spot factor is 1 on the axis), with f(d²) = max(d² + d2_offset, d2_min).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from usdlight.scene.lights import LightNormalization, NormalizedLight, normalize_light
from usdlight.scene.model import RawLight

pytestmark = pytest.mark.filterwarnings("error")

Floats = npt.NDArray[np.float64]
PI = math.pi
DISTANCES = (0.5, 1.0, 2.0, 5.0, 20.0)  # × the emitter's size


def raw(type_name: str, authored: Mapping[str, Any], matrix: Any = None) -> RawLight:
    return RawLight(
        path="/L",
        layer=None,
        type_name=type_name,
        applied_schemas=(),
        world_matrix=np.eye(4) if matrix is None else np.asarray(matrix, float),
        authored=dict(authored),
        fallbacks={},
        relationships={},
    )


def one(n: LightNormalization) -> NormalizedLight:
    assert len(n.lights) == 1
    return n.lights[0]


def model_irradiance(light: NormalizedLight, d: float) -> float:
    """E_model = π c / f(d²) on the light's axis (grey lights: channel 0)."""
    assert light.falloff is not None
    f = max(d * d + light.falloff.d2_offset, light.falloff.d2_min)
    return PI * light.color[0] / f


def gauss(a: float, b: float, n: int) -> tuple[Floats, Floats]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (a + b), 0.5 * (b - a) * w


def surface_irradiance(
    points: Floats, normals: Floats, weights: Floats, receiver: Floats, facing: Floats
) -> float:
    """Σ w cosθ_r cosθ_e / |x - y|² for emitter samples (points, normals, area weights)."""
    v = receiver - points
    dist2 = np.einsum("...k,...k", v, v)
    dist = np.sqrt(dist2)
    cos_e = np.maximum(np.einsum("...k,...k", normals, v) / dist, 0.0)
    cos_r = np.maximum(-np.einsum("...k,k", v, facing) / dist, 0.0)
    return float(np.sum(weights * cos_e * cos_r / dist2))


# --------------------------------------------------------------------------- sphere


def sphere_true(r: float, d: float, n_u: int = 256, n_phi: int = 32) -> float:
    """Unit-radiance sphere of radius r at the origin, receiver at (0, 0, d) facing it."""
    receiver = np.array([0.0, 0.0, d])
    facing = np.array([0.0, 0.0, -1.0])
    if d <= r * (1 + 1e-12):
        # receiver on the surface: integrate cos over the directions whose ray hits the
        # sphere (ray o + t ω, o = (0,0,d), ω = (sinθ, 0, -cosθ): |o + t ω|² = r²)
        mu, w = gauss(0.0, 1.0, n_u)
        b = -d * mu  # o·ω
        disc = b * b - (d * d - r * r)
        hit = (disc >= 0) & (-b + np.sqrt(np.maximum(disc, 0.0)) > 0)
        return float(2 * PI * np.sum(w * mu * hit))
    # the visible cap: surface points y with (x - y)·n_y > 0, i.e. cos(polar) > r/d
    u, wu = gauss(r / d, 1.0, n_u)
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * PI
    uu, pp = np.meshgrid(u, phi, indexing="ij")
    s = np.sqrt(1 - uu * uu)
    normals = np.stack([s * np.cos(pp), s * np.sin(pp), uu], axis=-1)
    weights = (wu[:, None] * np.full(n_phi, 2 * PI / n_phi)[None, :]) * r * r
    return surface_irradiance(r * normals, normals, weights, receiver, facing)


@pytest.mark.parametrize("k", DISTANCES)
@pytest.mark.parametrize("normalize", [False, True])
def test_sphere_is_exact(k: float, normalize: bool) -> None:
    r, intensity = 0.5, 3.0
    d = k * 2 * r  # size = the diameter: d = r ... 40 r, all on or outside the surface
    light = one(
        normalize_light(
            raw(
                "SphereLight",
                {"inputs:intensity": intensity, "inputs:radius": r, "inputs:normalize": normalize},
            )
        )
    )
    L = intensity / (4 * PI * r * r) if normalize else intensity
    assert model_irradiance(light, d) == pytest.approx(L * sphere_true(r, d), rel=1e-9)


def test_sphere_transformed_is_exact() -> None:
    # uniform scale 3 and a translation: a sphere of radius 1.5 at (1, 2, 3)
    m = np.diag([3.0, 3.0, 3.0, 1.0])
    m[3, :3] = (1.0, 2.0, 3.0)
    light = one(normalize_light(raw("SphereLight", {"inputs:radius": 0.5}, m)))
    assert light.position == pytest.approx((1.0, 2.0, 3.0))
    for d in (1.5, 3.0, 30.0):
        assert model_irradiance(light, d) == pytest.approx(sphere_true(1.5, d), rel=1e-9)


def test_sphere_inside_is_bounded_by_the_contact_value() -> None:
    # d < r is inside the emitter; the falloff floor max(d², r²) keeps the surface value π L
    light = one(normalize_light(raw("SphereLight", {"inputs:radius": 0.5})))
    assert model_irradiance(light, 0.1) == pytest.approx(sphere_true(0.5, 0.5), rel=1e-12)
    assert model_irradiance(light, 0.0) == pytest.approx(PI, rel=1e-12)


# ----------------------------------------------------------------------------- disk


def disk_true(r: float, d: float, n: int = 128) -> float:
    """Unit-radiance disk of radius r in z = 0 emitting along -Z, receiver at (0, 0, -d)."""
    rho, wr = gauss(0.0, r, n)
    phi, wp = gauss(0.0, 2 * PI, n)
    rr, pp = np.meshgrid(rho, phi, indexing="ij")
    points = np.stack([rr * np.cos(pp), rr * np.sin(pp), np.zeros_like(rr)], axis=-1)
    normals = np.broadcast_to(np.array([0.0, 0.0, -1.0]), points.shape)
    weights = wr[:, None] * wp[None, :] * rr
    return surface_irradiance(
        points, normals, weights, np.array([0.0, 0.0, -d]), np.array([0.0, 0.0, 1.0])
    )


@pytest.mark.parametrize("k", DISTANCES)
@pytest.mark.parametrize("normalize", [False, True])
def test_disk_is_exact_on_axis(k: float, normalize: bool) -> None:
    r = 0.5
    d = k * r
    light = one(
        normalize_light(raw("DiskLight", {"inputs:radius": r, "inputs:normalize": normalize}))
    )
    assert light.direction == pytest.approx((0.0, 0.0, -1.0))
    L = 1 / (PI * r * r) if normalize else 1.0
    # the d² + r² falloff is exact on the axis
    assert model_irradiance(light, d) == pytest.approx(L * disk_true(r, d), rel=1e-9)


def test_disk_under_uniform_scale_is_exact() -> None:
    # scale 2: radius 1
    light = one(normalize_light(raw("DiskLight", {"inputs:radius": 0.5}, np.diag([2, 2, 2, 1]))))
    for d in (0.5, 2.0, 10.0):
        assert model_irradiance(light, d) == pytest.approx(disk_true(1.0, d), rel=1e-9)


# ----------------------------------------------------------------------------- rect


def rect_true(w: float, h: float, d: float, n: int = 160) -> float:
    """Unit-radiance w x h rectangle in z = 0 emitting along -Z, receiver at (0, 0, -d)."""
    x, wx = gauss(-w / 2, w / 2, n)
    y, wy = gauss(-h / 2, h / 2, n)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    points = np.stack([xx, yy, np.zeros_like(xx)], axis=-1)
    normals = np.broadcast_to(np.array([0.0, 0.0, -1.0]), points.shape)
    weights = wx[:, None] * wy[None, :]
    return surface_irradiance(
        points, normals, weights, np.array([0.0, 0.0, -d]), np.array([0.0, 0.0, 1.0])
    )


RECTS = [
    # (authored w, h, world scale, world w, world h)
    (1.0, 1.0, (1.0, 1.0, 1.0), 1.0, 1.0),
    (2.0, 1.0, (1.0, 1.0, 1.0), 2.0, 1.0),
    (4.0, 0.5, (1.0, 1.0, 1.0), 4.0, 0.5),
    (2.0, 1.0, (2.0, 3.0, 1.0), 4.0, 3.0),
]


def rect_light(w: float, h: float, s: tuple[float, float, float]) -> LightNormalization:
    m = np.diag([*s, 1.0])
    return normalize_light(raw("RectLight", {"inputs:width": w, "inputs:height": h}, m))


@pytest.mark.parametrize(("w", "h", "s", "ww", "wh"), RECTS)
def test_rect_error_is_the_reported_loss(
    w: float, h: float, s: tuple[float, float, float], ww: float, wh: float
) -> None:
    n = rect_light(w, h, s)
    (loss,) = [x for x in n.losses if x.error is not None and "rect" in x.text]
    d = math.sqrt(ww * wh)
    err = abs(model_irradiance(one(n), d) / rect_true(ww, wh, d) - 1)
    # the loss is the model's on-axis error at d = sqrt(wh), measured independently here
    assert err == pytest.approx(loss.error, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize(("w", "h", "s", "ww", "wh"), RECTS)
def test_rect_converges_to_exact(
    w: float, h: float, s: tuple[float, float, float], ww: float, wh: float
) -> None:
    n = rect_light(w, h, s)
    (loss,) = [x for x in n.losses if x.error is not None and "rect" in x.text]
    assert loss.error is not None
    size = math.sqrt(ww * wh)
    errors = {
        k: abs(model_irradiance(one(n), k * size) / rect_true(ww, wh, k * size) - 1)
        for k in DISTANCES
    }
    # at d >= sqrt(wh) the error is at most the reported one and shrinks with distance
    assert errors[1.0] <= loss.error * (1 + 1e-6)
    assert errors[1.0] > errors[2.0] > errors[5.0] > errors[20.0]
    # converging to exact: at 20 x the longer side the error is below 1e-3 (at 20 sqrt(wh) a
    # 4 x 0.5 rect is still 0.26 % off: its second moment (w² + h²)/12 is large)
    far = 20 * max(ww, wh)
    assert abs(model_irradiance(one(n), far) / rect_true(ww, wh, far) - 1) < 1e-3
    # nearer than sqrt(wh) the error grows beyond the reported one (2 x 1 at 0.5 sqrt(wh):
    # 8.4 % against 5.9 %; 4 x 0.5: 71 % against 53 %): the model always overestimates
    # and is bounded by the infinite-plane value π, which it reaches (exactly) at d = 0
    for k in DISTANCES:
        d = k * size
        assert rect_true(ww, wh, d) < model_irradiance(one(n), d) < PI
    assert model_irradiance(one(n), 0.0) == pytest.approx(PI)


# ------------------------------------------------------------------------- cylinder


def cylinder_true(r: float, length: float, dist: float, n_x: int = 32, n_phi: int = 2048) -> float:
    """Unit-radiance cylinder along X (no caps), receiver broadside at (0, 0, dist)."""
    x, wx = gauss(-length / 2, length / 2, n_x)
    phi = (np.arange(n_phi) + 0.5) / n_phi * 2 * PI
    xx, pp = np.meshgrid(x, phi, indexing="ij")
    normals = np.stack([np.zeros_like(xx), np.sin(pp), np.cos(pp)], axis=-1)
    points = np.stack([xx, r * np.sin(pp), r * np.cos(pp)], axis=-1)
    weights = wx[:, None] * (2 * PI / n_phi) * r * np.ones_like(pp)
    return surface_irradiance(
        points, normals, weights, np.array([0.0, 0.0, dist]), np.array([0.0, 0.0, -1.0])
    )


def test_cylinder_broadside_is_quarter_pi() -> None:
    r, length = 0.5, 2.0
    n = normalize_light(raw("CylinderLight", {"inputs:radius": r, "inputs:length": length}))
    dist = 50 * length
    ratio = model_irradiance(one(n), dist) / cylinder_true(r, length, dist)
    # far field: true E = L · 2 r ℓ / D² (projected area), model π (r ℓ/2) / D² -> π/4
    assert ratio == pytest.approx(PI / 4, rel=5e-3)
    (loss,) = [x for x in n.losses if x.error is not None]
    assert 1 - ratio == pytest.approx(loss.error, rel=2e-2)


def test_cylinder_power_is_preserved() -> None:
    # the point's power 4π D² E_model(D) equals the real light's flux through a sphere of
    # radius D (E is symmetric about the cylinder's X axis: integrate over the polar angle)
    r, length, dist = 0.05, 1.0, 100.0
    n = normalize_light(raw("CylinderLight", {"inputs:radius": r, "inputs:length": length}))
    gamma, wg = gauss(0.0, PI, 48)
    x, wx = gauss(-length / 2, length / 2, 16)
    phi = (np.arange(512) + 0.5) / 512 * 2 * PI
    xx, pp = np.meshgrid(x, phi, indexing="ij")
    normals = np.stack([np.zeros_like(xx), np.sin(pp), np.cos(pp)], axis=-1)
    points = np.stack([xx, r * np.sin(pp), r * np.cos(pp)], axis=-1)
    weights = wx[:, None] * (2 * PI / 512) * r * np.ones_like(pp)
    flux = 0.0
    for g, w in zip(gamma, wg, strict=True):
        direction = np.array([math.cos(g), 0.0, math.sin(g)])
        e = surface_irradiance(points, normals, weights, dist * direction, -direction)
        flux += 2 * PI * dist * dist * math.sin(g) * w * e
    # real power: π L · 2π r ℓ = 2π² · 0.05 = 0.98696
    assert flux == pytest.approx(2 * PI * PI * r * length, rel=1e-3)
    assert 4 * PI * dist * dist * model_irradiance(one(n), dist) == pytest.approx(flux, rel=1e-3)


# -------------------------------------------------------------------------- distant


def cone_facing(alpha: float, n: int = 256) -> float:
    """∫ cos dω over a cone of half-angle α around a facing plane's normal (front side)."""
    t, w = gauss(0.0, min(alpha, PI / 2), n)
    return float(2 * PI * np.sum(w * np.cos(t) * np.sin(t)))


def cone_projected(alpha: float, n: int = 512) -> float:
    """∫ |cos| dω over the whole cone (front and back): the normalizing area."""
    total = cone_facing(alpha, n)
    if alpha > PI / 2:  # the part behind the plane, integrated on its own (|cos| has a kink)
        t, w = gauss(PI / 2, alpha, n)
        total += float(2 * PI * np.sum(w * -np.cos(t) * np.sin(t)))
    return total


@pytest.mark.parametrize("half_deg", [1.0, 30.0, 60.0, 90.0, 100.0, 150.0, 180.0])
def test_distant_light_cone(half_deg: float) -> None:
    alpha = math.radians(half_deg)
    for normalize in (False, True):
        n = normalize_light(
            raw("DistantLight", {"inputs:angle": 2 * half_deg, "inputs:normalize": normalize})
        )
        light = one(n)
        assert light.form == "directional"
        # normalize on divides the radiance by the cone's projected solid angle
        L = 1 / cone_projected(alpha) if normalize else 1.0
        assert PI * light.color[0] == pytest.approx(L * cone_facing(alpha), rel=1e-9)
