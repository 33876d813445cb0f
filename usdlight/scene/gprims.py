"""UsdGeom's implicit surfaces (gprims) as polygon meshes: pure numpy.

Each function tessellates one schema exactly as UsdGeom defines it, centred at the origin:

* `Sphere`: `radius` (fallback 1);
* `Cube`: edge `size` (fallback 2);
* `Cylinder`: `height` 2, `radius` 1 along `axis` (Z); `Cylinder_1`: `radiusBottom` and
  `radiusTop` (1) for the ends at -height/2 and +height/2;
* `Cone`: `height` 2, `radius` 1, the base at -height/2 and the apex at +height/2;
* `Capsule`: a cylinder of `height` 1 (the spine without the caps) and `radius` 0.5 capped
  by two half spheres; `Capsule_1`: `radiusBottom` / `radiusTop` (0.5) are the radii of the
  side's ends, and each cap is the spherical segment tangent to the side along that end
  (C1 continuity: radius r / cos φ for a side tilted by φ), as usd-core 26.11 bounds it;
* `Plane`: `width` 2, `length` 2, normal along `axis` (Z): width runs along x (z for axis X),
  length along y (z for axis Y).

Normals are analytic and faceVarying: smooth on curved surfaces (the exact surface normal at
every corner; a cone's apex corner takes the normal of the side at the middle of its face),
flat on caps and cube faces. `st` is faceVarying: u around the axis (0 to 1 from +x, seam
included twice), v along the profile from bottom to top; each cube face and the plane span
the unit square. Faces are wound counter-clockwise seen from outside (`rightHanded`);
`orientation = "leftHanded"` reverses every face, so the winding and the outward normals
agree either way.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.vectors import unit_rows

SEGMENTS = 64
"""Segments around the axis of every round gprim (and steps per half turn of latitude,
SEGMENTS // 2 over a sphere's 180°). A circle of radius R pixels drawn with n chords is off
by R (1 - cos(π/n)) at the middle of each chord; an object filling a 512 px preview has
R = 256 px, and n = 64 puts the silhouette within 0.31 px of the circle (n = 51 would be the
least below half a pixel; 64 keeps the quarter turns of capsule caps whole)."""

GPRIM_TYPES = ("Sphere", "Cube", "Cylinder", "Cone", "Capsule", "Plane", "Cylinder_1",
               "Capsule_1")  # fmt: skip
"""The UsdGeom gprim types tessellated here."""

DEFAULTS: Mapping[str, Mapping[str, float | str]] = {
    "Sphere": {"radius": 1.0},
    "Cube": {"size": 2.0},
    "Cylinder": {"height": 2.0, "radius": 1.0, "axis": "Z"},
    "Cone": {"height": 2.0, "radius": 1.0, "axis": "Z"},
    "Capsule": {"height": 1.0, "radius": 0.5, "axis": "Z"},
    "Plane": {"width": 2.0, "length": 2.0, "axis": "Z"},
    "Cylinder_1": {"height": 2.0, "radiusTop": 1.0, "radiusBottom": 1.0, "axis": "Z"},
    "Capsule_1": {"height": 1.0, "radiusTop": 0.5, "radiusBottom": 0.5, "axis": "Z"},
}
"""Every parameter each schema reads, with UsdGeom's fallback value."""

_AXES = ("X", "Y", "Z")


@dataclass(frozen=True, slots=True)
class Tessellation:
    """A gprim as a polygon mesh, in the gprim's own space.

    points : (n, 3) float64
    face_vertex_counts : (f,) int32, 3 or 4
    face_vertex_indices : (c,) int32
    normals : (c, 3) float32, faceVarying, unit
    st : (c, 2) float32, faceVarying
    """

    points: FloatArray
    face_vertex_counts: IntArray
    face_vertex_indices: IntArray
    normals: FloatArray
    st: FloatArray


class GprimError(ValueError):
    """A gprim whose parameters describe no surface (the message says which, one line)."""


# --- parameters and extents ---------------------------------------------------------------


def _dims(type_name: str, params: Mapping[str, float | str]) -> dict[str, float | str]:
    """The schema's parameters with fallbacks filled in, checked (GprimError otherwise)."""
    if type_name not in DEFAULTS:
        raise GprimError(f"{type_name} is not a gprim usdlight tessellates")
    out: dict[str, float | str] = dict(DEFAULTS[type_name])
    for key in out:
        value = params.get(key)
        if value is not None:
            out[key] = value
    axis = out.get("axis", "Z")
    if axis not in _AXES:
        raise GprimError(f"axis {axis!r} is not X, Y or Z")
    for key, value in out.items():
        if key == "axis":
            continue
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise GprimError(f"{key} is not a number")
        if not math.isfinite(float(value)) or float(value) < 0.0:
            raise GprimError(f"{key} {value} is not a finite, non-negative number")
        if float(value) == 0.0 and not key.startswith("radius"):
            raise GprimError(f"{key} is 0: the {type_name} has no area")
    radii = [float(out[k]) for k in ("radius", "radiusTop", "radiusBottom") if k in out]
    if radii and max(radii) == 0.0:
        raise GprimError(f"the {type_name}'s radius is 0: it has no area")
    return out


def _place(axis_aligned: FloatArray, axis: str) -> FloatArray:
    """Points or vectors built with the spine along z, turned so the spine is `axis`.

    A cyclic permutation of the coordinates (a rotation, so the winding is kept): for X,
    (u, v, w) -> (w, u, v); for Y, (u, v, w) -> (v, w, u).
    """
    if axis == "X":
        return axis_aligned[..., [2, 0, 1]]
    if axis == "Y":
        return axis_aligned[..., [1, 2, 0]]
    return axis_aligned


def schema_extent(type_name: str, params: Mapping[str, float | str]) -> FloatArray:
    """(2, 3) float64: the extent (min, max) UsdGeom's schema gives for these parameters.

    Raises GprimError for parameters that describe no surface.
    """
    d = _dims(type_name, params)
    axis = str(d.get("axis", "Z"))
    if type_name == "Sphere":
        r = float(d["radius"])
        return np.array([[-r] * 3, [r] * 3], dtype=np.float64)
    if type_name == "Cube":
        s = float(d["size"]) / 2.0
        return np.array([[-s] * 3, [s] * 3], dtype=np.float64)
    if type_name == "Plane":
        w, length = float(d["width"]) / 2.0, float(d["length"]) / 2.0
        half = {"Z": (w, length, 0.0), "X": (0.0, length, w), "Y": (w, 0.0, length)}[axis]
        return np.array([[-x for x in half], list(half)], dtype=np.float64)
    h = float(d["height"]) / 2.0
    if type_name in ("Cylinder", "Cone"):
        r = float(d["radius"])
        lo, hi = np.array([-r, -r, -h]), np.array([r, r, h])
    elif type_name == "Cylinder_1":
        r = max(float(d["radiusTop"]), float(d["radiusBottom"]))
        lo, hi = np.array([-r, -r, -h]), np.array([r, r, h])
    elif type_name == "Capsule":
        r = float(d["radius"])
        lo, hi = np.array([-r, -r, -h - r]), np.array([r, r, h + r])
    else:  # Capsule_1: the larger cap's sphere holds the widest circle
        rt, rb = float(d["radiusTop"]), float(d["radiusBottom"])
        _phi, big_b, zb, big_t, zt = _capsule_caps(float(d["height"]), rb, rt)
        r = max(big_b, big_t)
        lo, hi = np.array([-r, -r, zb - big_b]), np.array([r, r, zt + big_t])
    return np.stack([_place(lo, axis), _place(hi, axis)]).astype(np.float64)


# --- surfaces of revolution -----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Strip:
    """One band of a surface of revolution between two profile nodes (radius, height), with
    the (radial, axial) normal at each end (equal ends: flat across the band's height)."""

    r0: float
    z0: float
    n0: tuple[float, float]
    r1: float
    z1: float
    n1: tuple[float, float]


def _revolve(strips: list[_Strip], segments: int) -> Tessellation:
    """A closed or open surface of revolution about z from bottom-to-top `strips`.

    Consecutive strips share their common ring of points; a ring of radius 0 is one point
    (a pole or an apex), its band made of triangles. Winding: counter-clockwise seen from
    the side the profile's normals point to (outward for a profile going bottom -> top).
    """
    theta = np.arange(segments + 1, dtype=np.float64) * (2.0 * math.pi / segments)
    cos, sin = np.cos(theta), np.sin(theta)
    points: list[FloatArray] = []
    counts: list[IntArray] = []
    indices: list[IntArray] = []
    normals: list[FloatArray] = []
    sts: list[FloatArray] = []
    lengths = np.array([math.hypot(s.r1 - s.r0, s.z1 - s.z0) for s in strips])
    v_at = np.concatenate([[0.0], np.cumsum(lengths)]) / max(float(lengths.sum()), 1e-300)
    ring_start: dict[int, int] = {}
    n_points = 0

    def ring(node: int, r: float, z: float) -> int:
        nonlocal n_points
        if node in ring_start:
            return ring_start[node]
        ring_start[node] = n_points
        if r == 0.0:
            points.append(np.array([[0.0, 0.0, z]]))
            n_points += 1
        else:
            points.append(np.stack([r * cos[:-1], r * sin[:-1], np.full(segments, z)], axis=1))
            n_points += segments
        return ring_start[node]

    j = np.arange(segments)
    jn = (j + 1) % segments
    mid = (theta[:-1] + theta[1:]) / 2.0
    for k, s in enumerate(strips):
        if s.r0 == 0.0 and s.r1 == 0.0:
            continue
        a, b = ring(k, s.r0, s.z0), ring(k + 1, s.r1, s.z1)

        def corner_normals(n: tuple[float, float], at: FloatArray) -> FloatArray:
            out = np.stack([n[0] * np.cos(at), n[0] * np.sin(at), np.full(at.shape, n[1])], 1)
            return unit_rows(out).unit

        u0, u1 = theta[:-1] / (2 * math.pi), theta[1:] / (2 * math.pi)
        v0, v1 = np.full(segments, v_at[k]), np.full(segments, v_at[k + 1])
        if s.r0 == 0.0:  # a triangle fan from the bottom pole: pole, ring j+1, ring j
            face = np.stack([np.full(segments, a), b + jn, b + j], axis=1)
            fn = [corner_normals(s.n0, mid), corner_normals(s.n1, theta[1:]),
                  corner_normals(s.n1, theta[:-1])]  # fmt: skip
            st = [np.stack([(u0 + u1) / 2, v0], 1), np.stack([u1, v1], 1), np.stack([u0, v1], 1)]
        elif s.r1 == 0.0:  # a fan to the top pole: ring j, ring j+1, pole
            face = np.stack([a + j, a + jn, np.full(segments, b)], axis=1)
            fn = [corner_normals(s.n0, theta[:-1]), corner_normals(s.n0, theta[1:]),
                  corner_normals(s.n1, mid)]  # fmt: skip
            st = [np.stack([u0, v0], 1), np.stack([u1, v0], 1), np.stack([(u0 + u1) / 2, v1], 1)]
        else:
            face = np.stack([a + j, a + jn, b + jn, b + j], axis=1)
            fn = [corner_normals(s.n0, theta[:-1]), corner_normals(s.n0, theta[1:]),
                  corner_normals(s.n1, theta[1:]), corner_normals(s.n1, theta[:-1])]  # fmt: skip
            st = [np.stack([u0, v0], 1), np.stack([u1, v0], 1), np.stack([u1, v1], 1),
                  np.stack([u0, v1], 1)]  # fmt: skip
        counts.append(np.full(segments, face.shape[1], dtype=np.int32))
        indices.append(face.reshape(-1).astype(np.int32))
        normals.append(np.stack(fn, axis=1).reshape(-1, 3))
        sts.append(np.stack(st, axis=1).reshape(-1, 2))
    return Tessellation(
        points=np.concatenate(points).astype(np.float64),
        face_vertex_counts=np.concatenate(counts),
        face_vertex_indices=np.concatenate(indices),
        normals=np.concatenate(normals).astype(np.float32),
        st=np.concatenate(sts).astype(np.float32),
    )


def _arc(radius: float, centre_z: float, lat0: float, lat1: float, steps: int) -> list[_Strip]:
    """Bands of a sphere of `radius` centred at (0, 0, centre_z) from latitude lat0 to lat1
    (radians, -π/2 at the bottom pole), with the sphere's normals."""
    lats = np.linspace(lat0, lat1, max(steps, 1) + 1)
    out = []
    for la, lb in itertools.pairwise(lats):
        na, nb = (math.cos(la), math.sin(la)), (math.cos(lb), math.sin(lb))
        ra = 0.0 if abs(la) == math.pi / 2 else radius * na[0]
        rb = 0.0 if abs(lb) == math.pi / 2 else radius * nb[0]
        out.append(_Strip(ra, centre_z + radius * na[1], na, rb, centre_z + radius * nb[1], nb))
    return out


def _frustum(height: float, r_bottom: float, r_top: float) -> list[_Strip]:
    """Bottom cap, side, top cap of a cylinder (or cone, frustum) along z."""
    h = height / 2.0
    side_n = (height, r_bottom - r_top)
    length = math.hypot(*side_n)
    side = (side_n[0] / length, side_n[1] / length)
    down, up = (0.0, -1.0), (0.0, 1.0)
    strips = []
    if r_bottom > 0.0:
        strips.append(_Strip(0.0, -h, down, r_bottom, -h, down))
    strips.append(_Strip(r_bottom, -h, side, r_top, h, side))
    if r_top > 0.0:
        strips.append(_Strip(r_top, h, up, 0.0, h, up))
    return strips


def _capsule_caps(height: float, r_bottom: float, r_top: float) -> tuple[float, ...]:
    """(tilt φ of the side, bottom sphere radius, its centre's z, top radius, top centre z).

    The side runs from radius r_bottom at -height/2 to r_top at +height/2; each cap is the
    sphere tangent to it along that end circle (C1), so its radius is r / cos φ and its
    centre is r tan φ below that end on the axis (equal radii: half spheres of radius r).
    """
    phi = math.atan2(r_bottom - r_top, height)
    c = math.cos(phi)
    t = math.tan(phi)
    h = height / 2.0
    return phi, r_bottom / c, -h - r_bottom * t, r_top / c, h - r_top * t


def _capsule(height: float, r_bottom: float, r_top: float, segments: int) -> list[_Strip]:
    """Two spherical caps joined by the cone tangent to both (a capsule for equal radii)."""
    h = height / 2.0
    phi, big_b, zb, big_t, zt = _capsule_caps(height, r_bottom, r_top)
    quarter = segments // 4
    bottom_steps = max(1, round(quarter * (phi + math.pi / 2) / (math.pi / 2)))
    top_steps = max(1, round(quarter * (math.pi / 2 - phi) / (math.pi / 2)))
    side = (math.cos(phi), math.sin(phi))
    strips = _arc(big_b, zb, -math.pi / 2, phi, bottom_steps) if r_bottom > 0.0 else []
    strips.append(_Strip(r_bottom, -h, side, r_top, h, side))
    if r_top > 0.0:
        strips += _arc(big_t, zt, phi, math.pi / 2, top_steps)
    return strips


# --- boxes ----------------------------------------------------------------------------------


_BOX_CORNERS = np.array([
    [-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
    [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1],
], dtype=np.float64)  # fmt: skip

_BOX_FACES = np.array([
    [4, 5, 6, 7], [1, 0, 3, 2], [5, 1, 2, 6], [0, 4, 7, 3], [7, 6, 2, 3], [0, 1, 5, 4],
], dtype=np.int32)  # fmt: skip
"""The cube's faces (+z, -z, +x, -x, +y, -y) over `_BOX_CORNERS`, counter-clockwise seen
from outside."""

_BOX_NORMALS = np.array(
    [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], dtype=np.float32
)

_UNIT_SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float32)


def _cube(size: float) -> Tessellation:
    return Tessellation(
        points=_BOX_CORNERS * (size / 2.0),
        face_vertex_counts=np.full(6, 4, dtype=np.int32),
        face_vertex_indices=_BOX_FACES.reshape(-1),
        normals=np.repeat(_BOX_NORMALS, 4, axis=0),
        st=np.tile(_UNIT_SQUARE, (6, 1)),
    )


def _plane(width: float, length: float, axis: str) -> Tessellation:
    w, ln = width / 2.0, length / 2.0
    # (u, v) span the plane so that u x v is the +axis normal
    u_dir, v_dir, u_half, v_half = {
        "Z": ((1, 0, 0), (0, 1, 0), w, ln),
        "X": ((0, 1, 0), (0, 0, 1), ln, w),
        "Y": ((0, 0, 1), (1, 0, 0), ln, w),
    }[axis]
    u, v = np.array(u_dir, float) * u_half, np.array(v_dir, float) * v_half
    points = np.stack([-u - v, u - v, u + v, -u + v])
    normal = np.zeros(3, dtype=np.float32)
    normal[_AXES.index(axis)] = 1.0
    return Tessellation(
        points=points,
        face_vertex_counts=np.array([4], dtype=np.int32),
        face_vertex_indices=np.arange(4, dtype=np.int32),
        normals=np.tile(normal, (4, 1)),
        st=_UNIT_SQUARE.copy(),
    )


# --- entry point ----------------------------------------------------------------------------


def reverse_winding(counts: IntArray, indices: IntArray) -> IntArray:
    """(c,) corner order that reverses every face: `indices[order]` is the reversed
    topology and `corner_values[order]` the matching faceVarying values.

    counts : (f,) int, every face's corner count; indices : (c,) its corners.
    """
    counts64 = np.asarray(counts, dtype=np.int64)
    starts = np.zeros(counts64.shape[0], dtype=np.int64)
    if counts64.shape[0] > 1:
        starts[1:] = np.cumsum(counts64)[:-1]
    start = np.repeat(starts, counts64)
    local = np.arange(int(counts64.sum()), dtype=np.int64) - start
    order: IntArray = start + np.repeat(counts64, counts64) - 1 - local
    return order


def tessellate(
    type_name: str,
    params: Mapping[str, float | str],
    left_handed: bool = False,
    segments: int = SEGMENTS,
) -> Tessellation:
    """The gprim `type_name` with `params` (missing ones take the schema's fallbacks).

    Parameters
    ----------
    type_name : one of `GPRIM_TYPES`.
    params : the schema's attributes by name (`radius`, `height`, `axis`, ...).
    left_handed : the gprim's `orientation` is `leftHanded`: every face is reversed.
    segments : segments around the axis (a multiple of 4).

    Raises
    ------
    GprimError
        An unknown type, or parameters that describe no surface (negative, zero, NaN).
    """
    d = _dims(type_name, params)
    axis = str(d.get("axis", "Z"))
    if type_name == "Cube":
        mesh = _cube(float(d["size"]))
    elif type_name == "Plane":
        mesh = _plane(float(d["width"]), float(d["length"]), axis)
    else:
        if type_name == "Sphere":
            strips = _arc(float(d["radius"]), 0.0, -math.pi / 2, math.pi / 2, segments // 2)
        elif type_name in ("Cylinder", "Cone"):
            r = float(d["radius"])
            strips = _frustum(float(d["height"]), r, r if type_name == "Cylinder" else 0.0)
        elif type_name == "Cylinder_1":
            strips = _frustum(float(d["height"]), float(d["radiusBottom"]), float(d["radiusTop"]))
        elif type_name == "Capsule":
            r = float(d["radius"])
            strips = _capsule(float(d["height"]), r, r, segments)
        else:
            strips = _capsule(
                float(d["height"]), float(d["radiusBottom"]), float(d["radiusTop"]), segments
            )
        mesh = _revolve(strips, segments)
        mesh = Tessellation(
            points=_place(mesh.points, axis),
            face_vertex_counts=mesh.face_vertex_counts,
            face_vertex_indices=mesh.face_vertex_indices,
            normals=_place(mesh.normals, axis),
            st=mesh.st,
        )
    if not left_handed:
        return mesh
    order = reverse_winding(mesh.face_vertex_counts, mesh.face_vertex_indices)
    return Tessellation(
        points=mesh.points,
        face_vertex_counts=mesh.face_vertex_counts,
        face_vertex_indices=mesh.face_vertex_indices[order],
        normals=mesh.normals[order],
        st=mesh.st[order],
    )
