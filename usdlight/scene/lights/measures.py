"""The irradiance and error measures behind the light conversion's `approximations`.

Pure functions of numbers (no records): each computes what a real UsdLux emitter delivers,
or how far the model's stand-in for it is off, so the conversion can say the size of what
it loses (docs/model.md §3, "Why these numbers"). Irradiances are per unit radiance.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

CYLINDER_BROADSIDE_LOSS: Final = 1.0 - math.pi / 4.0
"""Relative irradiance lost broadside to a cylinder modelled as an isotropic point of equal
power: its side emits π L · 2π r ℓ, and the point delivers π/4 of the true broadside
irradiance (-21.5 %)."""


def thomsen_ellipsoid_area(a: float, b: float, c: float) -> float:
    """Surface area of an ellipsoid with semi-axes a, b, c (Thomsen, p = 1.6, <= 1.06 % error).

    Evaluated on the semi-axes divided by the largest, so that `(a b)^p` never overflows
    (it would past 1e96); an area beyond float64 comes back as infinity, 0 axes as 0."""
    p = 1.6
    top = max(abs(a), abs(b), abs(c))
    if not top > 0.0 or not math.isfinite(top):
        return 0.0 if top == 0.0 else math.inf
    a, b, c = abs(a) / top, abs(b) / top, abs(c) / top
    mean = ((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3.0
    return float(4.0 * math.pi * mean ** (1.0 / p) * top * top)


def cone_irradiance(half_angle_deg: float, tilt_deg: float, n: int = 256) -> float:
    """Irradiance (per unit radiance) on a plane tilted `tilt_deg` from a uniform cone.

    Midpoint quadrature over the cone in polar coordinates: E = ∫ max(0, n·ω) dω.
    Exact closed forms exist only piecewise; this is within 1e-4 relative at n = 256.
    """
    alpha = math.radians(min(max(half_angle_deg, 0.0), 180.0))
    beta = math.radians(tilt_deg)
    theta = (np.arange(n) + 0.5) / n * alpha
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2.0 * math.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    cos_n = np.sin(beta) * np.sin(t) * np.cos(p) + np.cos(beta) * np.cos(t)
    d_omega = np.sin(t) * (alpha / n) * (2.0 * math.pi / (2 * n))
    return float(np.sum(np.maximum(cos_n, 0.0) * d_omega))


def rect_on_axis_irradiance(width: float, height: float, distance: float) -> float:
    """Exact irradiance (per unit radiance) on axis at `distance` from a Lambertian rectangle.

    Sum of four corner form factors (Howell's catalogue, C-11): with X = w/2d, Y = h/2d,
    E = 2 [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))].
    """
    x, y = width / (2.0 * distance), height / (2.0 * distance)
    sx, sy = math.sqrt(1.0 + x * x), math.sqrt(1.0 + y * y)
    return 2.0 * (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy))


def softness_affected_fraction(cone_deg: float, softness: float) -> float:
    """Fraction of a cone's solid angle whose intensity the dropped softness would change.

    UsdLux smooths the edge over the outer `softness` fraction of the cone angle. The ratio
    `(cos inner − cos outer) / (1 − cos outer)` is evaluated in half angles,
    `sin((o + i)/2) sin((o − i)/2) / sin²(o/2)`, which does not cancel: for a 1e-6° cone
    both cosines round to 1 in float64 and the direct form gives 0/0 or 1.
    """
    outer = math.radians(min(max(cone_deg, 0.0), 180.0))
    s = min(max(softness, 0.0), 1.0)
    half = math.sin(0.5 * outer)
    total = half * half
    if not total > 0.0:
        return 0.0
    # o + i = o (2 − s), o − i = o s
    share = math.sin(0.5 * outer * (2.0 - s)) * math.sin(0.5 * outer * s) / total
    return min(max(share, 0.0), 1.0)


def float32_cone_error(cone_deg: float) -> float:
    """Relative error of the lit solid angle of a spot of half-angle `cone_deg` as the
    float32 Phong preview cuts it: the cut's cosine is resolved to 2^-24 (float32's spacing
    below 1), and the solid angle is 2π (1 − cos θ), so the error is
    `2^-24 / (2 sin²(θ/2))`; 1 (nothing or everything wrong) where float32 rounds cos θ to 1
    and the preview lights no point at all. See `tolerances.PREVIEW_CONE_MIN_DEG`."""
    theta = math.radians(min(max(cone_deg, 0.0), 180.0))
    if float(np.float32(math.cos(theta))) >= 1.0:
        return 1.0
    half = math.sin(0.5 * theta)
    return min(1.0, 2.0**-24 / (2.0 * half * half))


def distant_tilt_leak(half_angle_deg: float) -> float:
    """Fraction of the facing irradiance a surface tilted 90° away still receives from a
    uniform cone of half-angle `half_angle_deg` (a distant light of `angle` = twice it); the
    directional model gives such a surface nothing. 0 for a cone without extent."""
    facing = cone_irradiance(half_angle_deg, 0.0)
    return cone_irradiance(half_angle_deg, 90.0) / facing if facing > 0 else 0.0


def rect_as_disk_error(width: float, height: float, area: float) -> float:
    """Relative on-axis irradiance error of a `width` x `height` Lambertian rectangle (of
    world-space area `area`: w h, less under a shear) modelled as the disk of equal area,
    at distance √area: the disk's π r²/(d² + r²) with r² = area/π against the exact
    `rect_on_axis_irradiance` (0.8 % for a 1 x 1 rect at distance 1)."""
    d = math.sqrt(area)
    exact = rect_on_axis_irradiance(width, height, d)
    model = math.pi * (area / math.pi) / (d * d + area / math.pi)
    return abs(model - exact) / exact if exact > 0 else 0.0
