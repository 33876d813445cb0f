"""Issue 16's float32 paths: the Phong preview's fragment shader against the float64 reference.

The `phong` preview (route `phong-shader`) evaluates docs/model.md §5 in float32 on the GPU;
the reference (`render_reference`) in float64 on the same pixels. On tiny scenes built
here (no stage), read from the float framebuffer, the two are compared:

* per pixel, in linear values: `|preview − reference| <= expm1((1 + p) δ) r + 8 · 2^-24 M`,
  with `δ = FLOAT32_LOBE_ERROR` (5.2e-7: the largest error of a float32 lobe base measured
  on the p sweep below), `r` the reference pixel and `M` the brightest covered pixel. A
  lobe `b^p` turns a base error δ into the relative error `(1 + δ)^p − 1 <= expm1(p δ)`;
  the diffuse part and the falloff carry δ (the 1 in `1 + p`); the float32 framebuffer and
  the interpolated varyings carry a few units of 2^-24 of the image's scale (the last term);
* in display code values (sRGB, 8 bits, after an exposure that puts the brightest pixel at
  1): within 1 level on >= 99.9 % of the covered pixels, issue 16's target;
* the p sweep: the highlight agrees to one display level up to `PREVIEW_MAX_EXPONENT`
  (2e4) and departs beyond it (MAT213's premise; at p = 1e6 a quarter of the highlight's
  pixels are off by more than a level).

All marked `render` and skipped where off-screen VTK rendering is not available.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from usdlight.render.reference import render_reference
from usdlight.scene.lights import Falloff, NormalizedLight, float32_cone_error
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial
from usdlight.tolerances import (
    FLOAT32_LOBE_ERROR,
    PREVIEW_CONE_MIN_DEG,
    PREVIEW_MAX_EXPONENT,
)

pytestmark = [pytest.mark.render, pytest.mark.filterwarnings("error")]

WITHIN_SHARE = 0.999
"""Issue 16's target: within one display level on at least this share of covered pixels."""


def srgb8(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB encoding of linear values clipped to [0, 1], as 8-bit code values."""
    v = np.clip(linear, 0.0, 1.0)
    encoded = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1.0 / 2.4) - 0.055)
    out: np.ndarray = np.round(encoded * 255.0)
    return out


def sphere_cap(
    size: float,
    n: int = 8,
    offset: tuple[float, float, float] = (0, 0, 0),
    radius: float = 1.0,
) -> RenderMesh:
    """Triangles of a sphere of `radius` over [-size, size]² (in units of the radius) around
    its +z pole (smooth normals, the sphere's own), moved by `offset` (positions rounded to
    float32, as a `point3f[]` holds them, when offset is set)."""
    u = np.linspace(-size, size, n + 1)
    gx, gy = np.meshgrid(u, u)
    gz = np.sqrt(np.maximum(1.0 - gx * gx - gy * gy, 0.0))
    grid = np.stack([gx, gy, gz], axis=-1)
    tris = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = grid[j, i], grid[j, i + 1], grid[j + 1, i + 1], grid[j + 1, i]
            tris += [(a, b, c), (a, c, d)]
    local = np.array(tris, dtype=np.float64)
    normals = local / np.linalg.norm(local, axis=2, keepdims=True)
    positions = radius * local + np.asarray(offset, dtype=np.float64)
    if any(offset):
        positions = positions.astype(np.float32).astype(np.float64)  # authored as point3f
    e1 = positions[:, 1] - positions[:, 0]
    e2 = positions[:, 2] - positions[:, 0]
    fn = np.cross(e1, e2)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    return RenderMesh(
        path="/Cap",
        positions=positions,
        normals=normals,
        face_normals=fn,
        face_centroids=positions.mean(axis=1),
        material=np.zeros(len(positions), dtype=np.int64),
        face=np.arange(len(positions)),
    )


def flat_patch(size: float, n: int = 4) -> RenderMesh:
    """Triangles of the square [-size, size]² in z = 0, facing +z."""
    u = np.linspace(-size, size, n + 1)
    gx, gy = np.meshgrid(u, u)
    grid = np.stack([gx, gy, np.zeros_like(gx)], axis=-1)
    tris = []
    for j in range(n):
        for i in range(n):
            a, b, c, d = grid[j, i], grid[j, i + 1], grid[j + 1, i + 1], grid[j + 1, i]
            tris += [(a, b, c), (a, c, d)]
    positions = np.array(tris, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0])
    return RenderMesh(
        path="/Patch",
        positions=positions,
        normals=np.tile(up, (len(positions), 3, 1)),
        face_normals=np.tile(up, (len(positions), 1)),
        face_centroids=positions.mean(axis=1),
        material=np.zeros(len(positions), dtype=np.int64),
        face=np.arange(len(positions)),
    )


def sun(direction: tuple[float, float, float] = (0.0, 0.0, -1.0)) -> NormalizedLight:
    return NormalizedLight(
        path="/Sun",
        part=0,
        source_type="DistantLight",
        form="directional",
        color=(1.0, 1.0, 1.0),
        direction=direction,
    )


def scene(
    mesh: RenderMesh,
    material: ShadingMaterial,
    lights: tuple[NormalizedLight, ...],
    view_half: float,
    centre: tuple[float, float, float] = (0.0, 0.0, 1.0),
    size: int = 64,
    distance: float = 2.0,
) -> RenderScene:
    """The mesh seen from `distance` above `centre`, `view_half` units either side."""
    c = np.asarray(centre, dtype=np.float64)
    angle = 2.0 * math.degrees(math.atan(view_half / distance))
    eye = tuple(c + np.array([0.0, 0.0, distance]))
    cam = Camera(eye, tuple(c), (0.0, 1.0, 0.0), angle, 0.25 * distance, 5.0 * distance)
    return RenderScene("extremes", (mesh,), (material,), lights, (0.0, 0.0, 0.0), cam, size, size)


def compare(renderer: Any, rs: RenderScene, **kw: Any) -> tuple[np.ndarray, np.ndarray]:
    """(preview, reference) linear RGB of the pixels both cover (shader route, float)."""
    img, cov, info = renderer.render(rs, "phong", float_output=True, phong_route="shader", **kw)
    assert info["route"] == "phong-shader"
    ref, ref_cov, _ = render_reference(rs, **kw)
    both = cov & ref_cov
    assert np.count_nonzero(both) >= 0.95 * np.count_nonzero(ref_cov)
    return img[both], ref[both]


def display_levels(preview: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|Δ| in 8-bit sRGB code values after exposing the brightest reference pixel to 1."""
    k = 1.0 / float(np.max(reference))
    out: np.ndarray = np.abs(srgb8(preview * k) - srgb8(reference * k))
    return out


def bound(reference: np.ndarray, exponent: float) -> np.ndarray:
    """The module's per-pixel bound: `expm1((1 + p) δ) |r| + 8 · 2^-24 M`."""
    scale = 8.0 * 2.0**-24 * float(np.max(np.abs(reference)))
    out: np.ndarray = np.expm1((1.0 + exponent) * FLOAT32_LOBE_ERROR) * np.abs(reference) + scale
    return out


def highlight(p: float, size: int = 64, spec: str = "phong") -> RenderScene:
    """A highlight of exponent p, seen about three lobe widths either side of its peak
    (`(1 − 2θ²)^p`: width 1/sqrt(2p) in the normal's angle), lecture-exact k_s = 1."""
    half = min(3.0 / math.sqrt(2.0 * max(p, 1.0)), 0.5)
    exponent = p if spec == "phong" else p / 4.0
    mat = ShadingMaterial("/M", (0.0,) * 3, (0.0,) * 3, (1.0,) * 3, exponent, 4.0 * exponent)
    return scene(sphere_cap(1.2 * half), mat, (sun(),), half, size=size)


# --- the GLSL Phong shader against the float64 reference ---------------------------------------


def _lights_mix() -> tuple[NormalizedLight, ...]:
    bulb = NormalizedLight(
        path="/Bulb",
        part=0,
        source_type="SphereLight",
        form="point",
        color=(2.0, 1.5, 1.0),
        position=(0.4, 0.3, 1.6),
        falloff=Falloff(0.0, 0.01),
    )
    cone = NormalizedLight(
        path="/Spot",
        part=0,
        source_type="DiskLight",
        form="spot",
        color=(1.0, 1.0, 2.0),
        position=(-0.3, 0.0, 2.0),
        direction=(0.15, 0.0, -1.0),
        cone_angle_deg=20.0,
        falloff_exponent=2.0,
        falloff=Falloff(0.05, 0.0),
    )
    return (sun((0.3, -0.2, -1.0)), bulb, cone)


@pytest.mark.parametrize(("p", "spec"), [(1.0, "phong"), (50.0, "phong"), (50.0, "blinn")])
def test_float32_glsl_phong_within_bound_of_reference(renderer: Any, p: float, spec: str) -> None:
    """A glossy cap under a directional, a point and a spot light: every pixel within the
    module's bound `δ ((1 + p) r + M 2^-20)` of the float64 reference, and within one
    display level on >= 99.9 % of the covered pixels."""
    mat = ShadingMaterial("/M", (0.2, 0.2, 0.2), (0.5, 0.4, 0.3), (0.4, 0.4, 0.4), p, 4.0 * p)
    rs = scene(sphere_cap(0.5), mat, _lights_mix(), 0.45)
    preview, reference = compare(renderer, rs, specular=spec)
    exponent = p if spec == "phong" else 4.0 * p
    assert np.all(np.abs(preview - reference) <= bound(reference, exponent))
    levels = display_levels(preview, reference)
    assert np.mean(np.all(levels <= 1.0, axis=1)) >= WITHIN_SHARE


@pytest.mark.parametrize("p", [1e2, 1e3, 1e4, PREVIEW_MAX_EXPONENT])
def test_float32_glsl_p_sweep_within_one_level_up_to_the_limit(renderer: Any, p: float) -> None:
    """Highlights up to PREVIEW_MAX_EXPONENT (2e4) are resolved: the float32 lobe errs by
    at most `p δ` relative (δ = FLOAT32_LOBE_ERROR, what the limit is derived from), so
    every pixel stays within one display level of the reference, at 64² and 128²."""
    for size in (64, 128):
        preview, reference = compare(renderer, highlight(p, size), energy_normalized=False)
        assert np.all(np.abs(preview - reference) <= bound(reference, p))
        assert float(np.max(display_levels(preview, reference))) <= 1.0


@pytest.mark.parametrize(("p", "share"), [(1e5, 0.01), (1e6, 0.1)])
def test_float32_glsl_p_sweep_departs_beyond_the_limit(
    renderer: Any, p: float, share: float
) -> None:
    """Past PREVIEW_MAX_EXPONENT the float32 highlight departs, as derived: at p = 1e5 more
    than 1 % of the highlight's pixels are off by more than one display level (1.9 %
    measured at 64²), at 1e6 more than 10 % (26 %). This is what MAT213 reports; if a
    better shader closes the gap, this test says the limit must be measured again."""
    preview, reference = compare(renderer, highlight(p), energy_normalized=False)
    levels = display_levels(preview, reference)[:, 0]
    assert float(np.mean(levels > 1.0)) > share


def test_float32_glsl_blinn_sweep_within_one_level_up_to_the_limit(renderer: Any) -> None:
    """The Blinn lobe of the same material (p_blinn = 4p) at p = PREVIEW_MAX_EXPONENT: its
    float32 base n·h errs less (1.3e-7 to 2e-7 measured), so it stays within one level
    too: MAT213's limit, stated on p, covers both lobes."""
    preview, reference = compare(
        renderer,
        highlight(4.0 * PREVIEW_MAX_EXPONENT, spec="blinn"),
        energy_normalized=False,
        specular="blinn",
    )
    assert float(np.max(display_levels(preview, reference))) <= 1.0


# --- other float32 limits of the preview -------------------------------------------------------


@pytest.mark.parametrize("offset", [1e4, 1e7])
def test_float32_positions_1e7_from_the_origin_preview(renderer: Any, offset: float) -> None:
    """A glossy cap of radius 1000 authored (float32: spacing 1 at 1e7, a thousandth of the
    radius) at 1e4 and 1e7 units from the origin, seen from nearby: the preview keeps its
    precision (VTK draws relative to the data, and the shader's light table is
    eye-relative), within one display level of the reference on >= 99.9 % of the pixels.
    (Geometry smaller than float32's spacing there cannot be authored at all: a unit cap
    at 1e7 collapses onto integer points in the file itself.)"""
    r = 1000.0
    o = (offset, -offset, 0.5 * offset)
    mat = ShadingMaterial("/M", (0.2, 0.2, 0.2), (0.5, 0.4, 0.3), (0.4, 0.4, 0.4), 30.0, 120.0)
    bulb = NormalizedLight(
        path="/Bulb",
        part=0,
        source_type="SphereLight",
        form="point",
        color=(2.0 * r * r, 2.0 * r * r, 2.0 * r * r),
        position=(o[0] + 0.4 * r, o[1] + 0.3 * r, o[2] + 1.6 * r),
        falloff=Falloff(0.0, 0.01 * r * r),
    )
    cap = sphere_cap(0.5, offset=o, radius=r)
    rs = scene(cap, mat, (bulb,), 0.6 * r, (o[0], o[1], o[2] + r), distance=2.0 * r)
    preview, reference = compare(renderer, rs)
    levels = display_levels(preview, reference)
    assert np.mean(np.all(levels <= 1.0, axis=1)) >= WITHIN_SHARE


@pytest.mark.parametrize("cone", [0.005, 0.05, 1.0])
def test_float32_cone_limit_of_the_preview(renderer: Any, cone: float) -> None:
    """A spot straight above a flat patch: the float32 preview's lit area against the
    reference's. From PREVIEW_CONE_MIN_DEG (0.2°) up it agrees to the pixel here; narrower
    cones are the limit the normalizer notes (its estimate `float32_cone_error`: 16 % at
    0.05°, and at 0.005° float32 rounds cos θ_max to 1 and nothing is lit)."""
    reach = math.tan(math.radians(cone))  # the lit disk's radius on the patch, 1 below
    flat = flat_patch(2.0 * reach)
    spot = NormalizedLight(
        path="/Spot",
        part=0,
        source_type="SphereLight",
        form="spot",
        color=(1.0, 1.0, 1.0),
        position=(0.0, 0.0, 1.0),
        direction=(0.0, 0.0, -1.0),
        cone_angle_deg=cone,
        falloff_exponent=0.0,
        falloff=Falloff(0.0, 0.0),
    )
    mat = ShadingMaterial("/M", (0.0,) * 3, (1.0,) * 3, (0.0,) * 3, 0.0, 0.0)
    rs = scene(flat, mat, (spot,), 2.0 * reach, centre=(0.0, 0.0, 0.0))
    preview, reference = compare(renderer, rs)
    lit_ref = reference[:, 0] > 0.0
    lit_preview = preview[:, 0] > 0.0
    assert np.count_nonzero(lit_ref) > 100
    wrong = np.count_nonzero(lit_ref != lit_preview) / np.count_nonzero(lit_ref)
    estimate = float32_cone_error(cone)
    if cone >= PREVIEW_CONE_MIN_DEG:
        assert wrong <= estimate + 0.02  # within the estimate (<= 1 %) and edge pixels
    elif estimate >= 1.0:
        assert np.count_nonzero(lit_preview) == 0
    else:
        assert wrong > 0.01  # the limit is real: more than the 1 % LUX103 reports from
        assert wrong <= 2.0 * estimate
