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
    """Surface area of an ellipsoid with semi-axes a, b, c (Thomsen, p = 1.6, <= 1.06 % error)."""
    p = 1.6
    mean = ((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3.0
    return float(4.0 * math.pi * mean ** (1.0 / p))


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

    UsdLux smooths the edge over the outer `softness` fraction of the cone angle.
    """
    outer = math.radians(min(cone_deg, 180.0))
    inner = outer * (1.0 - min(max(softness, 0.0), 1.0))
    total = 1.0 - math.cos(outer)
    return (math.cos(inner) - math.cos(outer)) / total if total > 0 else 0.0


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
