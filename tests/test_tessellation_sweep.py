"""The closed-form surfaces (`usdlight.shading.analytic`) and the tessellation sweep
(`benchmarks/tessellation_sweep.py`).

Expected values are independent of the code under test: ray hits worked out by hand on the
axes, a torus' nearest hit found by marching its signed distance, pixels shaded by writing
the lecture's equation out, and the closed-form image against the float64 reference renderer
on a very fine mesh (two renderers that share only the §5 equation: one intersects the exact
surface, the other VTK's triangles). The sweep runs end to end with ``--quick``.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from usdlight.scene.geometry import face_normals
from usdlight.scene.lights import NormalizedLight
from usdlight.shading.analytic import Polygons, Sphere, Torus, closed_form_image
from usdlight.shading.scene import ShadingMaterial
from usdlight.tolerances import TORUS_HIT_TOLERANCE

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "benchmarks" / "tessellation_sweep.py"
TILTED = (0.0, math.sin(math.radians(60.0)), math.cos(math.radians(60.0)))


def _sun(direction: tuple[float, float, float], irradiance: float) -> NormalizedLight:
    """A directional light delivering `irradiance` to a facing surface: c = E/π."""
    return NormalizedLight(
        "/Sun", 0, "DistantLight", "directional", (irradiance / math.pi,) * 3, direction=direction
    )


def _one_ray(origin: Any, direction: Any) -> tuple[np.ndarray, np.ndarray]:
    """A 1x1 image's ray, as `closed_form_image` takes them."""
    return (
        np.asarray(origin, float).reshape(1, 1, 3),
        np.asarray(direction, float).reshape(1, 1, 3),
    )


# --------------------------------------------------------------------------- by hand


def test_sphere_centre_pixel_is_the_equation_written_out() -> None:
    # Head-on: the light shines along the view, so at the centre n = l = e and R·e = 1.
    kd, ks, ka, p, irradiance, ambient = 0.6, 0.04, 0.3, 50.0, 2.5, 0.02
    material = ShadingMaterial("/M", (ka,) * 3, (kd,) * 3, (ks,) * 3, p, 4 * p)
    o, d = _one_ray((0.0, 0.0, 4.0), (0.0, 0.0, -1.0))
    image, covered = closed_form_image(
        Sphere(),
        o,
        d,
        material,
        [_sun((0.0, 0.0, -1.0), irradiance)],
        (ambient,) * 3,
        (0.0, 0.0, 4.0),
    )
    expected = ambient * ka + kd * irradiance / math.pi + ks * (p + 2) / 2 * irradiance / math.pi
    assert covered[0, 0]
    np.testing.assert_allclose(image[0, 0], expected, rtol=1e-13)


def test_sphere_off_centre_pixel_is_the_equation_written_out() -> None:
    # A ray parallel to the axis at x = 0.6 meets the unit sphere at (0.6, 0, 0.8), where
    # n = (0.6, 0, 0.8); light and eye along +z: n·l = 0.8, R = 2(n·l)n - l = (0.96, 0, 0.28).
    kd, ks, p, irradiance = 0.5, 0.25, 2.0, math.pi
    material = ShadingMaterial("/M", (0.0,) * 3, (kd,) * 3, (ks,) * 3, p, 4 * p)
    o, d = _one_ray((0.6, 0.0, 4.0), (0.0, 0.0, -1.0))
    image, _ = closed_form_image(
        Sphere(),
        o,
        d,
        material,
        [_sun((0.0, 0.0, -1.0), irradiance)],
        (0.0,) * 3,
        (0.0, 0.0, 1.0),
        eye_is_direction=True,
    )
    expected = kd * 0.8 + ks * (p + 2) / 2 * 0.28**p
    np.testing.assert_allclose(image[0, 0], expected, rtol=1e-12)
    hits = Sphere().hits(o.reshape(1, 3), d.reshape(1, 3))
    np.testing.assert_allclose(hits.t, [3.2], rtol=1e-15)
    np.testing.assert_allclose(hits.normal, [[0.6, 0.0, 0.8]], atol=1e-15)


def test_sphere_misses_and_hits_from_inside() -> None:
    sphere = Sphere((1.0, 2.0, 3.0), 0.5)
    o = np.array([[1.0, 2.0, 10.0], [1.0, 2.6, 10.0], [1.0, 2.0, 3.0], [1.0, 2.0, 10.0]])
    d = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    hits = sphere.hits(o, d)
    # head on; passing 0.6 from the centre (radius 0.5): missed; from the centre: the far
    # wall at 0.5; the sphere behind the origin: missed
    assert hits.hit.tolist() == [True, False, True, False]
    np.testing.assert_allclose(hits.t[hits.hit], [6.5, 0.5], rtol=1e-15)
    np.testing.assert_allclose(hits.normal[2], [1.0, 0.0, 0.0], atol=1e-15)


def test_torus_hits_on_the_axes() -> None:
    torus = Torus(major=1.0, minor=0.4)  # axis z
    o = np.array([[1.0, 0.0, 5.0], [0.0, 0.0, 5.0], [5.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    d = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    hits = torus.hits(o, d)
    # down onto the top of the tube at (1, 0, 0.4); down the hole: missed; along x onto the
    # outer equator at x = 1.4; along y likewise at y = 1.4
    assert hits.hit.tolist() == [True, False, True, True]
    np.testing.assert_allclose(hits.t[hits.hit], [4.6, 3.6, 3.6], rtol=1e-14)
    np.testing.assert_allclose(hits.normal[hits.hit], [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-14)


def _signed_distance(torus: Torus, points: np.ndarray) -> np.ndarray:
    """The torus' signed distance (negative inside the tube), written from its definition in
    its own frame: |(ρ - R, z)| - r, with ρ the distance from the axis."""
    axis = np.asarray(torus.axis, float) / np.linalg.norm(torus.axis)
    rel = points - np.asarray(torus.center, float)
    z = rel @ axis
    rho = np.linalg.norm(rel - z[..., None] * axis, axis=-1)
    out: np.ndarray = np.hypot(rho - torus.major, z) - torus.minor
    return out


def test_torus_first_hit_matches_marching_its_signed_distance() -> None:
    rng = np.random.default_rng(16)
    torus = Torus((0.2, -0.1, 0.3), TILTED, 1.0, 0.4)
    n = 600
    o = rng.normal(size=(n, 3))
    o = 5.0 * o / np.linalg.norm(o, axis=1)[:, None]
    d = rng.uniform(-1.5, 1.5, size=(n, 3)) - o
    d /= np.linalg.norm(d, axis=1)[:, None]
    hits = torus.hits(o, d)
    # March each ray in steps of 2e-3 to its first inside sample, then bisect the bracket.
    ts = np.arange(0.0, 10.0, 2e-3)
    sd = _signed_distance(torus, o[:, None, :] + ts[None, :, None] * d[:, None, :])
    inside = sd < 0.0
    marched = inside.any(axis=1)
    lo = ts[np.maximum(np.argmax(inside, axis=1) - 1, 0)]
    hi = ts[np.argmax(inside, axis=1)]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        neg = _signed_distance(torus, o + mid[:, None] * d) < 0.0
        hi, lo = np.where(neg, mid, hi), np.where(neg, lo, mid)
    # A ray that only dips into the tube between two samples (a near-tangent one) is missed
    # by the march: every marched hit is found, and nothing else but such grazing rays.
    assert np.all(hits.hit[marched])
    extra = hits.hit & ~marched
    assert np.all(
        np.abs(_signed_distance(torus, o[extra] + (hits.t[extra] + 1e-3)[:, None] * d[extra]))
        < 1e-5
    )
    np.testing.assert_allclose(hits.t[marched], hi[marched], atol=1e-9)
    pts = hits.position[hits.hit]
    off = np.abs(_signed_distance(torus, pts))
    assert off.max() <= TORUS_HIT_TOLERANCE * (torus.major + torus.minor)
    # a ray that goes well into the tube (not a grazing one) lands on the surface to rounding
    deep = (sd.min(axis=1) < -1e-3)[hits.hit]
    assert off[deep].max() < 1e-14
    # the normal is the signed distance's gradient (central differences)
    eps = 1e-6
    grad = np.stack(
        [
            (_signed_distance(torus, pts + eps * e) - _signed_distance(torus, pts - eps * e))
            / (2 * eps)
            for e in np.eye(3)
        ],
        axis=1,
    )
    np.testing.assert_allclose(hits.normal[hits.hit], grad, atol=1e-6)
    assert marched.sum() > n // 4  # the rays do hit it


# --------------------------------------------------------------------------- tessellations


def _centroids(poly: Polygons) -> np.ndarray:
    counts = poly.face_vertex_counts
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out: np.ndarray = (
        np.add.reduceat(poly.points[poly.face_vertex_indices], starts) / counts[:, None]
    )
    return out


@pytest.mark.parametrize(
    ("shape", "segments", "triangles", "faces"),
    [
        # sphere: N longitudes x N/2 bands: 2N pole triangles + N(N/2 - 2) quads
        (Sphere((0.5, 0.0, -1.0), 2.0, (1.0, 1.0, 0.0)), 8, 8 * 8 - 2 * 8, 8 + 8 + 8 * 2),
        (Sphere(), 64, 64 * 64 - 2 * 64, 64 * 32),
        # torus: N x N quads
        (Torus((0.0, 1.0, 0.0), TILTED, 2.0, 0.5), 8, 2 * 8 * 8, 8 * 8),
        (Torus(), 64, 2 * 64 * 64, 64 * 64),
    ],
)
def test_tessellation_counts_vertices_and_winding(
    shape: Sphere | Torus, segments: int, triangles: int, faces: int
) -> None:
    poly = shape.polygons(segments)
    assert poly.n_triangles == triangles
    assert poly.face_vertex_counts.shape == (faces,)
    if isinstance(shape, Sphere):
        radius = np.linalg.norm(poly.points - np.asarray(shape.center), axis=1)
        np.testing.assert_allclose(radius, shape.radius, rtol=1e-15)
    else:
        assert np.abs(_signed_distance(shape, poly.points)).max() < 1e-14
    # every vertex is used, and every face is wound counter-clockwise seen from outside:
    # its Newell normal points the way the exact normals of its corners do
    assert np.unique(poly.face_vertex_indices).size == poly.points.shape[0]
    fn, area = face_normals(poly.points, poly.face_vertex_counts, poly.face_vertex_indices)
    exact = shape.normal_at(poly.points)[poly.face_vertex_indices]
    starts = np.concatenate([[0], np.cumsum(poly.face_vertex_counts)[:-1]])
    mean_exact = np.add.reduceat(exact, starts)
    assert np.all(area > 0.0)
    assert np.all(np.einsum("ij,ij->i", fn, mean_exact) > 0.0)


def test_tessellation_rejects_odd_or_tiny_segment_counts() -> None:
    for bad in (3, 7, 0):
        with pytest.raises(ValueError, match="even number"):
            Sphere().polygons(bad)
    with pytest.raises(ValueError, match="major > minor"):
        Torus(major=0.4, minor=0.4)


# --------------------------------------------------------------------------- renderers

FINE_BOUND = 2e-3
"""The closed form against the reference on a 512-segment sphere, as a share of the image's
peak. At h = 2π/512 per segment the interpolated normal of a facet is off the exact one by
up to ~h²/8 ≈ 2e-5 rad (and the facet off the sphere by as much of the radius), and the
p = 50 lobe changes by at most 2√p·e^(-1/2) ≈ 8.6 times its peak per radian, so ~2e-4 of the
peak is expected; the worst of the three lights measures 5e-4 (the pole fans are coarser).
The silhouette's pixels are left out (not covered by both)."""


@pytest.mark.render
@pytest.mark.usefixtures("renderer")  # skips where off-screen VTK does not render
def test_closed_form_agrees_with_the_reference_on_a_fine_mesh() -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import tessellation_sweep as sweep
    finally:
        sys.path.remove(str(SCRIPT.parent))
    from usdlight.render.camera import pixel_rays
    from usdlight.render.reference import render_reference

    shape, camera = sweep.SHAPES["sphere"]
    size = 64
    fine = sweep.mesh_of(shape.polygons(512), "/Sphere")
    coarse = sweep.mesh_of(shape.polygons(16), "/Sphere")
    for light in sweep.LIGHTS.values():
        cf, cf_cov = closed_form_image(
            shape,
            *pixel_rays(camera, size, size),
            sweep.MATERIAL,
            (light,),
            sweep.AMBIENT,
            camera.position,
        )
        ref, ref_cov, _ = render_reference(sweep.scene_of(fine, light, camera, size))
        both = ref_cov & cf_cov
        assert both.sum() > 0.99 * cf_cov.sum()
        assert np.abs(ref - cf)[both].max() / cf.max() < FINE_BOUND, light.form
        # and a coarse mesh is measurably off, so the bound can fail
        img, cov, _ = render_reference(sweep.scene_of(coarse, light, camera, size))
        assert np.abs(img - cf)[cov & cf_cov].max() / cf.max() > 10 * FINE_BOUND, light.form


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.usefixtures("renderer")
def test_quick_sweep_end_to_end(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--output", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    rows = _read(tmp_path / "tessellation_sweep.csv")
    figure = (tmp_path / "tessellation_sweep.png").read_bytes()
    assert figure[:8] == b"\x89PNG\r\n\x1a\n"
    # 2 shapes x 3 lights x 3 tessellations x 4 modes
    assert len(rows) == 2 * 3 * 3 * 4

    def err(shape: str, light: str, segments: int, mode: str, key: str = "cf_mean_lsb") -> float:
        (row,) = [
            r
            for r in rows
            if (r["shape"], r["light"], r["segments"], r["mode"])
            == (shape, light, str(segments), mode)
        ]
        return float(row[key])

    for light in ("directional", "point", "spot"):
        # phong draws what the reference draws (issue 16's target: beyond 1 display LSB on
        # under 0.1 % of the pixels); both share the mesh's error against the closed form
        assert err("sphere", light, 8, "phong", "ref_frac_over_1lsb") < 1e-3
        assert err("sphere", light, 8, "phong") == pytest.approx(
            err("sphere", light, 8, "reference"), abs=0.05
        )
        assert err("sphere", light, 8, "phong") < min(
            err("sphere", light, 8, "flat"), err("sphere", light, 8, "gouraud")
        )
        # every mode converges to the closed form as the mesh is refined
        for mode in ("flat", "gouraud", "phong"):
            assert (
                err("sphere", light, 8, mode)
                > err("sphere", light, 32, mode)
                > err("sphere", light, 128, mode)
            )
    # The expected shape on the coarsest sphere: flat > gouraud > phong. Not under the spot:
    # its hard cone edge crosses whole triangles there, and interpolating the corners'
    # colours across it is no better than one colour per polygon (measured, not asserted).
    for light in ("directional", "point"):
        assert (
            err("sphere", light, 8, "flat")
            > err("sphere", light, 8, "gouraud")
            > err("sphere", light, 8, "phong")
        )
