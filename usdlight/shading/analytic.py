"""Closed-form surfaces: exact ray hits and normals of a sphere and a torus, and their meshes.

What a tessellated mesh approximates, computed without the mesh: the ray through a pixel is
intersected with the exact surface in float64 and the exact surface normal and position are
shaded with docs/model.md §5 (`usdlight.shading.model.shade_material`). The image this gives
(`closed_form_image`) is independent of every renderer (no triangles, no rasterizer, no
interpolated normals), so the error of any shading mode of a mesh against it is the whole
error the user gets from choosing a mode *and* a tessellation, where the error against the
reference renderer is the part the mode adds on that mesh.

* `Sphere`: centre and radius; `hits` solves the quadratic in the numerically stable form
  (the near root as ``c / q``, the discriminant from the ray's distance to the centre);
* `Torus`: centre, unit axis, major radius `R` (centre to tube centre) and minor radius `r`
  (the tube's), ``R > r > 0``; `hits` moves the ray origin to its entry into the bounding
  sphere (radius ``R + r``, so the quartic's coefficients are O(1)), takes every root of the
  quartic as an eigenvalue of its companion matrix (batched `numpy.linalg.eigvals`),
  polishes each real part with Newton steps, keeps the nearest one that lies on the
  surface within `TORUS_HIT_TOLERANCE` of the torus' size and polishes that one again (a
  complex pair's real part can be pulled to within the tolerance of a real root without
  reaching it; a pair with a tiny imaginary part is a ray that grazes the tube, and counts
  as a hit when its real part is that close to the surface);
* `Polygons` and each shape's `polygons(segments)`: the shape as a polygon mesh with its
  vertices on the exact surface, wound counter-clockwise seen from outside. ``segments`` is
  the number of segments around the axis (longitude), and the profile gets the same angular
  step: a sphere ``segments // 2`` latitude bands over its half circle (triangle fans at the
  poles, quads between: ``segments**2 - 2 * segments`` triangles once the quads are split),
  a torus ``segments`` around its tube (``segments**2`` quads, ``2 * segments**2``
  triangles). The meshes carry no normals: a renderer computes smooth (averaged) ones.

Pure numpy, float64; imports nothing from `usdlight.render` (the rays come from the caller,
e.g. `usdlight.render.camera.pixel_rays`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final, Protocol

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.lights import NormalizedLight
from usdlight.shading.model import Specular, shade_material
from usdlight.shading.scene import ShadingMaterial
from usdlight.tolerances import TORUS_HIT_TOLERANCE
from usdlight.vectors import unit_rows, unit_vector

__all__ = [
    "NEWTON_STEPS",
    "TORUS_HIT_TOLERANCE",
    "Hits",
    "Polygons",
    "Shape",
    "Sphere",
    "Torus",
    "closed_form_image",
]

NEWTON_STEPS: Final = 4
"""Newton steps polishing each quartic root from its eigenvalue, and again the nearest one:
the eigenvalues of a well-scaled companion matrix are within ~1e-14 of a simple root
already, and Newton doubles the correct digits per step, so two would do; four leave room
for roots that are close together (rays near the silhouette), where convergence is slower."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Hits:
    """Where N rays meet a surface first (in front of their origins).

    Attributes
    ----------
    hit : (N,) bool
    t : (N,) float64, distance along the unit ray; +inf where `hit` is False.
    position : (N, 3) float64, world space; 0 where missed.
    normal : (N, 3) float64, the exact outward unit normal; 0 where missed.
    """

    hit: BoolArray
    t: FloatArray
    position: FloatArray
    normal: FloatArray


@dataclass(frozen=True, slots=True)
class Polygons:
    """A polygon mesh in UsdGeomMesh's layout (world space, counter-clockwise from outside)."""

    points: FloatArray
    """(n_points, 3) float64."""
    face_vertex_counts: IntArray
    """(n_faces,) int64: 3 or 4."""
    face_vertex_indices: IntArray
    """(sum(face_vertex_counts),) int64."""

    @property
    def n_triangles(self) -> int:
        """Triangles once every polygon is fanned (a quad is two)."""
        return int(np.sum(self.face_vertex_counts - 2))


class Shape(Protocol):
    """A closed-form surface: exact ray hits and a tessellation."""

    def hits(self, origins: npt.ArrayLike, directions: npt.ArrayLike) -> Hits: ...

    def normal_at(self, points: npt.ArrayLike) -> FloatArray: ...

    def polygons(self, segments: int) -> Polygons: ...


def _rays(origins: npt.ArrayLike, directions: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(N, 3) origins (broadcast) and unit directions, float64."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    o = np.broadcast_to(np.asarray(origins, dtype=np.float64).reshape(-1, 3), d.shape)
    unit = unit_rows(d)
    return np.asarray(o), unit.unit


def _rowdot(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("ij,ij->i", a, b)
    return out


def _segments(segments: int) -> int:
    n = int(segments)
    if n < 4 or n % 2:
        raise ValueError(f"segments must be an even number of at least 4, not {segments!r}")
    return n


def _frame(axis: Vec3) -> FloatArray:
    """(3, 3) rows e1, e2, a: an orthonormal frame whose third row is the unit `axis`."""
    a = unit_vector(np.asarray(axis, dtype=np.float64))
    if a is None:
        raise ValueError(f"the axis {axis!r} has no direction")
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = unit_vector(np.cross(helper, a))
    assert e1 is not None  # helper is never parallel to a
    e2 = np.cross(a, e1)
    return np.stack([e1, e2, a])


def _newton(coeffs: FloatArray, s: FloatArray) -> FloatArray:
    """`NEWTON_STEPS` Newton steps on the monic quartics s⁴ + k3 s³ + k2 s² + k1 s + k0.

    coeffs : (m, 4, 1) rows (k3, k2, k1, k0); s : (m, k) starting points, one quartic a row.
    """
    k3, k2, k1, k0 = coeffs[:, 0], coeffs[:, 1], coeffs[:, 2], coeffs[:, 3]
    with np.errstate(all="ignore"):
        for _ in range(NEWTON_STEPS):
            value = (((s + k3) * s + k2) * s + k1) * s + k0
            slope = ((4.0 * s + 3.0 * k3) * s + 2.0 * k2) * s + k1
            step = np.where(slope != 0.0, value / np.where(slope != 0.0, slope, 1.0), 0.0)
            s = s - np.where(np.isfinite(step), step, 0.0)
    return s


@dataclass(frozen=True, slots=True)
class Sphere:
    """A sphere; `polygons` puts its poles on `pole_axis` (a UV sphere)."""

    center: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 1.0
    pole_axis: Vec3 = (0.0, 1.0, 0.0)

    def hits(self, origins: npt.ArrayLike, directions: npt.ArrayLike) -> Hits:
        """The first hit of each ray ((N, 3) or (3,) origins, (N, 3) directions)."""
        o, d = _rays(origins, directions)
        c = np.asarray(self.center, dtype=np.float64)
        r = float(self.radius)
        oc = o - c
        b = _rowdot(oc, d)  # t of the closest approach is -b
        closest = oc - b[:, None] * d
        disc = r * r - _rowdot(closest, closest)  # half-chord², without b² - c's cancellation
        cc = _rowdot(oc, oc) - r * r
        with np.errstate(all="ignore"):
            root = np.sqrt(np.maximum(disc, 0.0))
            q = -b + root  # > 0 for a sphere ahead of an outside origin
            near = np.where(q > 0.0, cc / np.where(q > 0.0, q, 1.0), -np.inf)
            far = -b + root
            t = np.where(near > 0.0, near, far)  # an origin inside sees the far wall
        hit = (disc >= 0.0) & np.isfinite(t) & (t > 0.0) & (r > 0.0)
        t = np.where(hit, t, np.inf)
        position = np.where(hit[:, None], o + np.where(hit, t, 0.0)[:, None] * d, 0.0)
        normal = np.where(hit[:, None], self.normal_at(position), 0.0)
        return Hits(hit, t, position, normal)

    def normal_at(self, points: npt.ArrayLike) -> FloatArray:
        """(N, 3) exact outward unit normals at (N, 3) points on the surface (the direction
        from the centre; zero at the centre itself)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out: FloatArray = unit_rows(p - np.asarray(self.center, dtype=np.float64)).unit
        return out

    def polygons(self, segments: int) -> Polygons:
        """`segments` longitudes x `segments // 2` latitude bands (see the module docs)."""
        n = _segments(segments)
        bands = n // 2
        frame = _frame(self.pole_axis)  # e1, e2, pole
        lon = 2.0 * math.pi * np.arange(n) / n
        lat = math.pi * np.arange(1, bands) / bands  # polar angle of each ring
        ring = (
            np.sin(lat)[:, None, None]
            * (np.cos(lon)[None, :, None] * frame[0] + np.sin(lon)[None, :, None] * frame[1])
            + np.cos(lat)[:, None, None] * frame[2]
        )
        unit = np.concatenate([frame[2][None], ring.reshape(-1, 3), -frame[2][None]])
        points = np.asarray(self.center, dtype=np.float64) + float(self.radius) * unit
        top, bottom = 0, 1 + (bands - 1) * n

        def at(j: IntArray | int, i: IntArray) -> IntArray:  # ring j (0 = first below the pole)
            out: IntArray = 1 + np.asarray(j) * n + i % n
            return out

        i = np.arange(n)
        # Seen from outside, counter-clockwise runs towards increasing longitude at the top
        # (the pole axis up, e1 to e2 turning anticlockwise seen from above).
        fans_top = np.stack([np.full(n, top), at(0, i), at(0, i + 1)], axis=1)
        j = np.arange(bands - 2)
        jj, ii = np.meshgrid(j, i, indexing="ij")
        quads = np.stack([at(jj, ii), at(jj + 1, ii), at(jj + 1, ii + 1), at(jj, ii + 1)], axis=-1)
        fans_bottom = np.stack([at(bands - 2, i), np.full(n, bottom), at(bands - 2, i + 1)], axis=1)
        counts = np.concatenate([np.full(n, 3), np.full(quads.shape[0] * n, 4), np.full(n, 3)])
        indices = np.concatenate([fans_top.ravel(), quads.reshape(-1), fans_bottom.ravel()])
        return Polygons(points, counts.astype(np.int64), indices.astype(np.int64))


@dataclass(frozen=True, slots=True)
class Torus:
    """A ring torus around `axis` through `center`: major radius `major` > minor `minor` > 0."""

    center: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    major: float = 1.0
    minor: float = 0.4

    def __post_init__(self) -> None:
        if not (self.major > self.minor > 0.0):
            raise ValueError(
                f"a ring torus needs major > minor > 0, not {self.major}, {self.minor}"
            )

    def _local(self, points: FloatArray) -> FloatArray:
        """(N, 3) world points in the torus' frame (axis = z)."""
        out: FloatArray = (points - np.asarray(self.center, dtype=np.float64)) @ _frame(self.axis).T
        return out

    def normal_at(self, points: npt.ArrayLike) -> FloatArray:
        """(N, 3) exact outward unit normals at (N, 3) points on the surface: the direction
        from the nearest point of the tube's centre circle (points on the axis, which is off
        the surface of a ring torus, get the axis)."""
        local = self._local(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        rho = np.hypot(local[:, 0], local[:, 1])
        scale = float(self.major) / np.where(rho > 0.0, rho, 1.0)
        from_circle = local.copy()
        from_circle[:, 0] -= local[:, 0] * scale
        from_circle[:, 1] -= local[:, 1] * scale
        out: FloatArray = unit_rows(from_circle @ _frame(self.axis)).unit
        return out

    def distance_to_surface(self, points: npt.ArrayLike) -> FloatArray:
        """(N,) | distance from each point to the tube's centre circle - minor |."""
        local = self._local(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        rho = np.hypot(local[:, 0], local[:, 1])
        out: FloatArray = np.abs(np.hypot(rho - float(self.major), local[:, 2]) - self.minor)
        return out

    def hits(self, origins: npt.ArrayLike, directions: npt.ArrayLike) -> Hits:
        """The first hit of each ray ((N, 3) or (3,) origins, (N, 3) directions)."""
        o_w, d_w = _rays(origins, directions)
        n = d_w.shape[0]
        big_r, small_r = float(self.major), float(self.minor)
        bound = Sphere(self.center, big_r + small_r).hits(o_w, d_w)
        frame = _frame(self.axis)
        # Start at the bounding sphere (or at the origin when it is inside): O(1) coefficients.
        inside = self._inside_bound(o_w)
        start = np.where(inside, 0.0, np.where(bound.hit, bound.t, 0.0))
        candidates = bound.hit | inside
        o = self._local(o_w + start[:, None] * d_w)
        d = d_w @ frame.T
        t = np.full(n, np.inf)
        idx = np.flatnonzero(candidates)
        if idx.size:
            s = self._nearest_root(o[idx], d[idx])
            t[idx] = np.where(np.isfinite(s), start[idx] + s, np.inf)
        hit = np.isfinite(t)
        position = np.where(hit[:, None], o_w + np.where(hit, t, 0.0)[:, None] * d_w, 0.0)
        normal = np.zeros((n, 3))
        if hit.any():
            normal[hit] = self.normal_at(position[hit])
        return Hits(hit, t, position, normal)

    def _inside_bound(self, origins: FloatArray) -> BoolArray:
        rel = origins - np.asarray(self.center, dtype=np.float64)
        out: BoolArray = _rowdot(rel, rel) < (float(self.major) + float(self.minor)) ** 2
        return out

    def _nearest_root(self, o: FloatArray, d: FloatArray) -> FloatArray:
        """The smallest s >= 0 with o + s d on the torus (local frame, unit d); inf if none.

        (|p|² + R² - r²)² = 4R² (p_x² + p_y²) with p = o + s d is the monic quartic
        s⁴ + 2B s³ + (B² + 2C - 4R² a2) s² + (2BC - 4R² a1) s + C² - 4R² a0, where
        B = 2 o·d, C = |o|² + R² - r², a2 = d_x² + d_y², a1 = 2 (o_x d_x + o_y d_y) and
        a0 = o_x² + o_y²."""
        big_r, small_r = float(self.major), float(self.minor)
        b = 2.0 * _rowdot(o, d)
        c = _rowdot(o, o) + big_r * big_r - small_r * small_r
        a2 = d[:, 0] ** 2 + d[:, 1] ** 2
        a1 = 2.0 * (o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1])
        a0 = o[:, 0] ** 2 + o[:, 1] ** 2
        four_r2 = 4.0 * big_r * big_r
        coeffs = np.stack(
            [
                2.0 * b,
                b * b + 2.0 * c - four_r2 * a2,
                2.0 * b * c - four_r2 * a1,
                c * c - four_r2 * a0,
            ],
            axis=1,
        )
        m = coeffs.shape[0]
        companion = np.zeros((m, 4, 4))
        companion[:, 0, :] = -coeffs
        companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
        s = np.linalg.eigvals(companion).real  # (m, 4)
        s = _newton(coeffs[:, :, None], s)
        # A complex pair's real part may have been pulled towards a real root without
        # reaching it: polish the nearest candidate again before trusting it.
        best = np.where(self._on_surface(o, d, s), s, np.inf).min(axis=1)
        found = np.isfinite(best)
        best[found] = _newton(coeffs[found, :, None], best[found, None])[:, 0]
        out: FloatArray = np.where(
            found & self._on_surface(o, d, best[:, None])[:, 0], best, np.inf
        )
        return out

    def _on_surface(self, o: FloatArray, d: FloatArray, s: FloatArray) -> BoolArray:
        """(m, k): s >= 0 and o + s d within `TORUS_HIT_TOLERANCE` of the surface (local)."""
        big_r, small_r = float(self.major), float(self.minor)
        with np.errstate(all="ignore"):
            points = o[:, None, :] + s[:, :, None] * d[:, None, :]
            rho = np.hypot(points[..., 0], points[..., 1])
            off = np.abs(np.hypot(rho - big_r, points[..., 2]) - small_r)
        out: BoolArray = (s >= 0.0) & (off <= TORUS_HIT_TOLERANCE * (big_r + small_r))
        return out

    def polygons(self, segments: int) -> Polygons:
        """`segments` around the axis x `segments` around the tube (quads; module docs)."""
        n = _segments(segments)
        frame = _frame(self.axis)
        u = 2.0 * math.pi * np.arange(n) / n  # around the axis
        v = 2.0 * math.pi * np.arange(n) / n  # around the tube, 0 on the outer equator
        uu, vv = np.meshgrid(u, v, indexing="ij")
        rho = float(self.major) + float(self.minor) * np.cos(vv)
        local = np.stack([rho * np.cos(uu), rho * np.sin(uu), float(self.minor) * np.sin(vv)], -1)
        points = np.asarray(self.center, dtype=np.float64) + local.reshape(-1, 3) @ frame
        ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")

        def at(i: IntArray, j: IntArray) -> IntArray:
            out: IntArray = (i % n) * n + j % n
            return out

        # d/du × d/dv points outwards for this parametrization, so (u, v) -> (u + 1, v) ->
        # (u + 1, v + 1) -> (u, v + 1) is counter-clockwise seen from outside.
        quads = np.stack([at(ii, jj), at(ii + 1, jj), at(ii + 1, jj + 1), at(ii, jj + 1)], -1)
        counts = np.full(n * n, 4, dtype=np.int64)
        return Polygons(points, counts, quads.reshape(-1).astype(np.int64))


def closed_form_image(
    shape: Shape,
    origins: npt.ArrayLike,
    directions: npt.ArrayLike,
    material: ShadingMaterial,
    lights: Sequence[NormalizedLight],
    ambient: Sequence[float],
    eye: npt.ArrayLike,
    *,
    specular: Specular = "phong",
    energy_normalized: bool = True,
    eye_is_direction: bool = False,
) -> tuple[FloatArray, BoolArray]:
    """docs/model.md §5 at the exact hit of every pixel's ray (one material, no mesh).

    Parameters
    ----------
    shape : the closed-form surface (`Sphere`, `Torus`).
    origins, directions : (H, W, 3) the pixel rays (e.g. `render.camera.pixel_rays`).
    material, lights, ambient : what `shade` evaluates.
    eye : (3,) the eye position, or with `eye_is_direction` the unit vector towards it.
    specular, energy_normalized, eye_is_direction : as `shade`.

    Returns
    -------
    image : (H, W, 3) float64 linear radiance, 0 where no ray hits.
    covered : (H, W) bool, the pixels whose ray hits the surface.
    """
    d = np.asarray(directions, dtype=np.float64)
    if d.ndim != 3 or d.shape[2] != 3:
        raise ValueError(f"directions must have shape (H, W, 3), not {d.shape}")
    h, w = d.shape[:2]
    o = np.broadcast_to(np.asarray(origins, dtype=np.float64), d.shape)
    found = shape.hits(o.reshape(-1, 3), d.reshape(-1, 3))
    image = np.zeros((h * w, 3))
    sel = found.hit
    if sel.any():
        image[sel] = shade_material(
            found.position[sel],
            found.normal[sel],
            eye,
            [material],
            np.zeros(int(np.count_nonzero(sel)), dtype=np.int64),
            lights,
            ambient,
            specular=specular,
            energy_normalized=energy_normalized,
            eye_is_direction=eye_is_direction,
        )
    return image.reshape(h, w, 3), sel.reshape(h, w)
