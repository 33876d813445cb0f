"""Tests of usdlight.scene.geometry on hand-built meshes with hand-computed answers."""

from __future__ import annotations

import math
import warnings
from typing import cast

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usdlight.scene.geometry import (
    expand_to_corners,
    expected_count,
    face_ids,
    face_normals,
    normals_kind,
    vertex_average_normals,
)

# Any numpy warning raised by the code under test fails the test.
pytestmark = pytest.mark.filterwarnings("error")

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int64]


def unit(v: npt.ArrayLike) -> Floats:
    a = np.asarray(v, dtype=np.float64)
    out: Floats = a / np.linalg.norm(a, axis=-1, keepdims=True)
    return out


def ints(v: npt.ArrayLike) -> Ints:
    return np.asarray(v, dtype=np.int64)


# --------------------------------------------------------------------------------------------
# meshes


def cube() -> tuple[Floats, Ints, Ints]:
    """Unit cube [0, 1]^3: 8 shared points (index 4x + 2y + z), 6 outward quads."""
    pts = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float64)

    def i(x: int, y: int, z: int) -> int:
        return 4 * x + 2 * y + z

    faces = [
        [i(1, 0, 0), i(1, 1, 0), i(1, 1, 1), i(1, 0, 1)],  # +x
        [i(0, 0, 0), i(0, 0, 1), i(0, 1, 1), i(0, 1, 0)],  # -x
        [i(0, 1, 0), i(0, 1, 1), i(1, 1, 1), i(1, 1, 0)],  # +y
        [i(0, 0, 0), i(1, 0, 0), i(1, 0, 1), i(0, 0, 1)],  # -y
        [i(0, 0, 1), i(1, 0, 1), i(1, 1, 1), i(0, 1, 1)],  # +z
        [i(0, 0, 0), i(0, 1, 0), i(1, 1, 0), i(1, 0, 0)],  # -z
    ]
    return pts, ints([4] * 6), ints(faces).ravel()


CUBE_FACE_NORMALS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
)


def octahedron() -> tuple[Floats, Ints, Ints]:
    """Regular octahedron with vertices on the axes: 0:+x 1:-x 2:+y 3:-y 4:+z 5:-z."""
    pts = np.array(
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
    )
    faces = []
    for sx in (1, -1):
        for sy in (1, -1):
            for sz in (1, -1):
                a, b, c = (0 if sx > 0 else 1), (2 if sy > 0 else 3), (4 if sz > 0 else 5)
                # (x, y, z) is counter-clockwise seen from outside in the +++ octant; every
                # mirror reverses it.
                faces.append([a, b, c] if sx * sy * sz > 0 else [a, c, b])
    return pts, ints([3] * 8), ints(faces).ravel()


def octahedron_face_normals() -> Floats:
    return unit(
        [[sx, sy, sz] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)],
    )


def strip(n: int = 3) -> tuple[Floats, Ints, Ints]:
    """n unit quads in the z=0 plane along x; points (i, 0, 0) -> 2i, (i, 1, 0) -> 2i+1."""
    pts = np.array([[i, j, 0] for i in range(n + 1) for j in (0, 1)], dtype=np.float64)
    faces = [[2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1] for i in range(n)]
    return pts, ints([4] * n), ints(faces).ravel()


def l_shape() -> tuple[Floats, Ints, Ints]:
    """A concave hexagon, counter-clockwise from +z, area 3, reflex corner at (1, 1)."""
    pts = np.array(
        [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], dtype=np.float64
    )
    return pts, ints([6]), ints([0, 1, 2, 3, 4, 5])


def l_with_wall() -> tuple[Floats, Ints, Ints]:
    """The L plus a 1 x 2 quad hanging down (normal +x) from its edge (1,1)-(1,2)."""
    pts, _, fvi = l_shape()
    pts = np.vstack([pts, [[1, 2, -2], [1, 1, -2]]])
    return pts, ints([6, 4]), np.concatenate([fvi, ints([4, 3, 7, 6])])


def roof() -> tuple[Floats, Ints, Ints]:
    """Two triangles folded at a right angle along the x axis.

    T1 = (0,0,0) (1,0,0) (0,2,0): normal +z, area 1.
    T2 = (1,0,0) (0,0,0) (0,0,-1): normal -y, area 1/2.
    """
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, -1]], dtype=np.float64)
    return pts, ints([3, 3]), ints([0, 1, 2, 1, 0, 3])


def split_corner() -> tuple[Floats, Ints, Ints]:
    """The cube's corner (1,1,1): quads +x and +y, and the +z face split into two triangles
    along its diagonal through (1,1,1)."""
    pts, _, _ = cube()

    def i(x: int, y: int, z: int) -> int:
        return 4 * x + 2 * y + z

    faces = [
        [i(1, 0, 0), i(1, 1, 0), i(1, 1, 1), i(1, 0, 1)],  # +x quad
        [i(0, 1, 0), i(0, 1, 1), i(1, 1, 1), i(1, 1, 0)],  # +y quad
        [i(0, 0, 1), i(1, 0, 1), i(1, 1, 1)],  # +z triangle
        [i(0, 0, 1), i(1, 1, 1), i(0, 1, 1)],  # +z triangle
    ]
    return pts, ints([4, 4, 3, 3]), ints([v for f in faces for v in f])


def cylinder(n: int = 8) -> tuple[Floats, Ints, Ints]:
    """An n-sided prism of radius 1 and height 1 with a top cap and no bottom.

    Points: bottom ring k -> k, top ring k -> n + k, at angle 2*pi*k/n. Faces: n side quads
    (outward), then the top cap n-gon (normal +z).
    """
    theta = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(theta), np.sin(theta), np.zeros(n)], axis=1)
    pts = np.vstack([ring, ring + np.array([0.0, 0.0, 1.0])])
    k = np.arange(n)
    side = np.stack([k, (k + 1) % n, n + (k + 1) % n, n + k], axis=1)
    fvi = np.concatenate([side.ravel(), n + k])
    return pts, ints([4] * n + [n]), ints(fvi)


def radial(pts: Floats) -> Floats:
    return unit(pts * [1, 1, 0])


# --------------------------------------------------------------------------------------------
# face_ids, expected_count


def test_face_ids_repeats_each_face_index_by_its_count() -> None:
    got = face_ids(ints([3, 4, 0, 2]))
    np.testing.assert_array_equal(got, [0, 0, 0, 1, 1, 1, 1, 3, 3])
    assert got.dtype == np.int64


def test_face_ids_of_empty_mesh_is_empty() -> None:
    assert face_ids(ints([])).shape == (0,)


@pytest.mark.parametrize(
    ("interpolation", "expected"),
    [("constant", 1), ("uniform", 6), ("varying", 8), ("vertex", 8), ("faceVarying", 24)],
)
def test_expected_count(interpolation: str, expected: int) -> None:
    assert expected_count(interpolation, 8, 6, 24) == expected


def test_expected_count_unknown_interpolation_is_none() -> None:
    assert expected_count("perPoint", 8, 6, 24) is None
    assert expected_count("facevarying", 8, 6, 24) is None


# --------------------------------------------------------------------------------------------
# face_normals


def test_cube_face_normals_are_the_axes_with_unit_area() -> None:
    normals, areas = face_normals(*cube())
    np.testing.assert_allclose(normals, CUBE_FACE_NORMALS, atol=1e-15)
    np.testing.assert_allclose(areas, np.ones(6), rtol=1e-15)
    assert normals.dtype == np.float64
    assert areas.dtype == np.float64


def test_single_triangle() -> None:
    # authored float32 points are promoted (the annotation says float64; runtime accepts both)
    pts = cast(Floats, np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], dtype=np.float32))
    normals, areas = face_normals(pts, ints([3]), ints([0, 1, 2]))
    np.testing.assert_allclose(normals, [[0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(areas, [3.0], rtol=1e-15)
    normals, areas = face_normals(pts, ints([3]), ints([0, 2, 1]))
    np.testing.assert_allclose(normals, [[0, 0, -1]], atol=1e-15)
    np.testing.assert_allclose(areas, [3.0], rtol=1e-15)


def test_octahedron_face_normals_and_areas() -> None:
    normals, areas = face_normals(*octahedron())
    np.testing.assert_allclose(normals, octahedron_face_normals(), atol=1e-15)
    # equilateral triangles of side sqrt(2): sqrt(3)/4 * 2
    np.testing.assert_allclose(areas, np.full(8, math.sqrt(3) / 2), rtol=1e-14)


def test_concave_l_shape_normal_and_area() -> None:
    pts, counts, fvi = l_shape()
    normals, areas = face_normals(pts, counts, fvi)
    np.testing.assert_allclose(normals, [[0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(areas, [3.0], rtol=1e-15)
    # same polygon, starting at the reflex corner and reversed
    normals, areas = face_normals(pts, counts, ints([3, 2, 1, 0, 5, 4]))
    np.testing.assert_allclose(normals, [[0, 0, -1]], atol=1e-15)
    np.testing.assert_allclose(areas, [3.0], rtol=1e-15)


def test_strip_of_quads_and_mixed_polygon_sizes() -> None:
    pts, counts, fvi = strip(3)
    # append a clockwise triangle (0,0) (0,1) (1,0) and a counter-clockwise pentagon of
    # strip points, in the same plane
    counts = np.concatenate([counts, ints([3, 5])])
    fvi = np.concatenate([fvi, ints([0, 1, 2]), ints([0, 2, 4, 5, 1])])
    normals, areas = face_normals(pts, counts, fvi)
    np.testing.assert_allclose(normals, [[0, 0, 1]] * 3 + [[0, 0, -1], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(areas, [1, 1, 1, 0.5, 2], rtol=1e-15)


def test_non_planar_quad_uses_newell_best_fit() -> None:
    # A square in xy with two opposite corners lifted: Newell's normal is still +z, and the
    # vector area is the projected area 1.
    pts = np.array([[0, 0, 0], [1, 0, 0.25], [1, 1, 0], [0, 1, 0.25]])
    normals, areas = face_normals(pts, ints([4]), ints([0, 1, 2, 3]))
    np.testing.assert_allclose(normals, [[0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(areas, [1.0], rtol=1e-15)


def test_empty_mesh_shapes() -> None:
    normals, areas = face_normals(np.zeros((0, 3)), ints([]), ints([]))
    assert normals.shape == (0, 3)
    assert areas.shape == (0,)
    normals, areas = face_normals(np.zeros((3, 3)), ints([0, 0]), ints([]))
    np.testing.assert_array_equal(normals, np.zeros((2, 3)))
    np.testing.assert_array_equal(areas, np.zeros(2))


def test_degenerate_faces_give_zero_normal_zero_area_without_warnings() -> None:
    pts = np.array(
        [
            [0, 0, 0],
            [1, 0, 0],
            [0, 1, 0],
            [0.1, 0.2, 0.3],
            [0.2, 0.4, 0.6],
            [0.3, 0.6, 0.9],  # collinear, not exactly representable
            [np.nan, 0, 0],
            [np.inf, 0, 0],
        ]
    )
    counts = ints([3, 3, 3, 2, 1, 0, 4, 3, 3, 3])
    faces = [
        [0, 1, 2],  # good triangle
        [3, 4, 5],  # collinear
        [0, 0, 1],  # repeated vertex
        [0, 1],  # two corners
        [2],  # one corner
        [],  # no corner
        [1, 1, 1, 1],  # all the same point
        [0, 1, 6],  # NaN point
        [0, 1, 7],  # inf point
        [0, 2, 1],  # good triangle, reversed
    ]
    assert [len(f) for f in faces] == counts.tolist()
    fvi = ints([v for f in faces for v in f])
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        normals, areas = face_normals(pts, counts, fvi)
    expected_n = np.zeros((10, 3))
    expected_n[0] = [0, 0, 1]
    expected_n[9] = [0, 0, -1]
    expected_a = np.zeros(10)
    expected_a[[0, 9]] = 0.5
    np.testing.assert_allclose(normals, expected_n, atol=1e-15)
    np.testing.assert_allclose(areas, expected_a, rtol=1e-15)
    assert np.all(np.isfinite(normals))
    assert np.all(np.isfinite(areas))


def test_counts_not_matching_indices_raise() -> None:
    with pytest.raises(ValueError, match="corners"):
        face_normals(np.zeros((3, 3)), ints([3, 3]), ints([0, 1, 2]))


FAR = np.array([1e6, -1e6, 1e6])


def test_small_faces_far_from_origin_keep_their_normals() -> None:
    # Triangles with edges ~1e-3, whose coordinates are not representable exactly: at the
    # origin and shifted by 1e6 (shifting back is exact) they must agree to 1e-9. A naive
    # sum of cross products of absolute positions gets this wrong by ~1e-1.
    rng = np.random.default_rng(7)
    base = rng.uniform(-1e-3, 1e-3, size=(60, 3))
    far = base + FAR
    local = far - FAR  # exactly the geometry `far` holds
    counts = ints([3] * 20)
    fvi = np.arange(60, dtype=np.int64)
    near_n, near_a = face_normals(local, counts, fvi)
    far_n, far_a = face_normals(far, counts, fvi)
    np.testing.assert_allclose(far_n, near_n, atol=1e-9)
    np.testing.assert_allclose(far_a, near_a, rtol=1e-9)
    # and the near result is the plain cross product's
    tri = local.reshape(20, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    np.testing.assert_allclose(near_n, unit(cross), atol=1e-12)
    np.testing.assert_allclose(near_a, 0.5 * np.linalg.norm(cross, axis=1), rtol=1e-12)


def test_unit_cube_far_from_origin() -> None:
    pts, counts, fvi = cube()
    normals, areas = face_normals(pts * 1e-3 + FAR, counts, fvi)
    np.testing.assert_allclose(normals, CUBE_FACE_NORMALS, atol=1e-9)
    np.testing.assert_allclose(areas, np.full(6, 1e-6), rtol=1e-6)


coords = st.integers(min_value=-256, max_value=256).map(lambda k: k / 64.0)
triangles = st.lists(coords, min_size=9, max_size=9)


@settings(max_examples=200, deadline=None)
@given(triangles)
def test_triangle_normal_matches_cross_product(values: list[float]) -> None:
    tri = np.array(values, dtype=np.float64).reshape(3, 3)
    cross = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    normals, areas = face_normals(tri, ints([3]), ints([0, 1, 2]))
    if np.linalg.norm(cross) == 0.0:
        np.testing.assert_array_equal(normals, np.zeros((1, 3)))
        np.testing.assert_array_equal(areas, [0.0])
        return
    np.testing.assert_allclose(normals[0], cross / np.linalg.norm(cross), atol=1e-12)
    np.testing.assert_allclose(areas[0], 0.5 * np.linalg.norm(cross), rtol=1e-12)
    far_n, far_a = face_normals(tri + FAR, ints([3]), ints([0, 1, 2]))
    np.testing.assert_allclose(far_n, normals, atol=1e-9)
    np.testing.assert_allclose(far_a, areas, rtol=1e-9)


@settings(max_examples=100, deadline=None)
@given(
    st.integers(min_value=3, max_value=40),
    st.floats(min_value=0.01, max_value=100.0),
    st.lists(st.floats(min_value=-1, max_value=1), min_size=4, max_size=4).filter(
        lambda q: sum(x * x for x in q) > 0.01
    ),
)
def test_regular_polygon_in_a_rotated_plane(n: int, r: float, quat: list[float]) -> None:
    w, x, y, z = np.array(quat) / np.linalg.norm(quat)
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    theta = 2 * np.pi * np.arange(n) / n
    flat = np.stack([r * np.cos(theta), r * np.sin(theta), np.zeros(n)], axis=1)
    pts = flat @ rot.T
    normals, areas = face_normals(pts, ints([n]), np.arange(n, dtype=np.int64))
    np.testing.assert_allclose(normals[0], rot[:, 2], atol=1e-12)
    np.testing.assert_allclose(areas[0], 0.5 * n * r * r * math.sin(2 * math.pi / n), rtol=1e-12)


# --------------------------------------------------------------------------------------------
# expand_to_corners


def test_expand_constant_uniform_vertex_varying_facevarying() -> None:
    _, counts, fvi = strip(2)  # 6 points, 2 faces, 8 corners
    got = expand_to_corners(np.array([[1.0, 2.0, 3.0]]), "constant", None, counts, fvi, 6)
    assert got is not None
    np.testing.assert_array_equal(got, np.tile([1.0, 2.0, 3.0], (8, 1)))

    got = expand_to_corners(np.array([10.0, 20.0]), "uniform", None, counts, fvi, 6)
    assert got is not None
    np.testing.assert_array_equal(got, [[10]] * 4 + [[20]] * 4)

    per_point = np.arange(6, dtype=np.float64) * 100
    for interpolation in ("vertex", "varying"):
        got = expand_to_corners(per_point, interpolation, None, counts, fvi, 6)
        assert got is not None
        # faces [0, 2, 3, 1] and [2, 4, 5, 3]
        np.testing.assert_array_equal(got[:, 0], [0, 200, 300, 100, 200, 400, 500, 300])

    per_corner = np.arange(16, dtype=np.float64).reshape(8, 2)
    got = expand_to_corners(per_corner, "faceVarying", None, counts, fvi, 6)
    assert got is not None
    np.testing.assert_array_equal(got, per_corner)
    assert got is not per_corner


def test_expand_indexed() -> None:
    _, counts, fvi = strip(2)
    values = np.array([[0.0, 0, 1], [0.0, 1, 0]])
    got = expand_to_corners(values, "uniform", ints([1, 0]), counts, fvi, 6)
    assert got is not None
    np.testing.assert_array_equal(got, [[0, 1, 0]] * 4 + [[0, 0, 1]] * 4)
    # indexed faceVarying: 8 indices into 2 values
    idx = ints([0, 0, 1, 1, 0, 1, 0, 1])
    got = expand_to_corners(values, "faceVarying", idx, counts, fvi, 6)
    assert got is not None
    np.testing.assert_array_equal(got, values[idx])


@pytest.mark.parametrize(
    ("values", "interpolation", "indices"),
    [
        (np.zeros((2, 3)), "constant", None),
        (np.zeros((3, 3)), "uniform", None),
        (np.zeros((5, 3)), "vertex", None),
        (np.zeros((7, 3)), "varying", None),
        (np.zeros((6, 3)), "faceVarying", None),
        (np.zeros((8, 3)), "vertex", None),
        (np.zeros((2, 3)), "uniform", ints([0, 1, 1])),  # 3 indices for 2 faces
        (np.zeros((2, 3)), "uniform", ints([0, 2])),  # index out of range
        (np.zeros((2, 3)), "uniform", ints([-1, 0])),  # negative index
        (np.zeros((2, 3)), "perFace", None),  # unknown interpolation
    ],
)
def test_expand_rejects_wrong_counts_and_indices(
    values: Floats, interpolation: str, indices: Ints | None
) -> None:
    _, counts, fvi = strip(2)
    assert expand_to_corners(values, interpolation, indices, counts, fvi, 6) is None


def test_expand_rejects_bad_topology() -> None:
    _, counts, fvi = strip(2)
    values = np.zeros((6, 3))
    bad_fvi = fvi.copy()
    bad_fvi[3] = 6  # point index out of range
    assert expand_to_corners(values, "vertex", None, counts, bad_fvi, 6) is None
    assert expand_to_corners(values, "vertex", None, ints([4, 3]), fvi, 6) is None
    assert expand_to_corners(values, "vertex", None, counts, fvi, 6) is not None


# --------------------------------------------------------------------------------------------
# vertex_average_normals


@pytest.mark.parametrize("weighting", ["unweighted", "area", "angle"])
def test_octahedron_vertex_normals_are_vertex_directions(weighting: str) -> None:
    pts, counts, fvi = octahedron()
    fn, areas = face_normals(pts, counts, fvi)
    got = vertex_average_normals(fn, areas, counts, fvi, pts, 6, weighting)
    np.testing.assert_allclose(got, pts, atol=1e-14)


@pytest.mark.parametrize("weighting", ["unweighted", "area", "angle"])
def test_cube_vertex_normals_are_corner_directions(weighting: str) -> None:
    pts, counts, fvi = cube()
    fn, areas = face_normals(pts, counts, fvi)
    got = vertex_average_normals(fn, areas, counts, fvi, pts, 8, weighting)
    np.testing.assert_allclose(got, unit(pts - 0.5), atol=1e-14)


def test_split_cube_corner_angle_and_area_weighting_ignore_the_split() -> None:
    pts, counts, fvi = split_corner()
    fn, areas = face_normals(pts, counts, fvi)
    corner = 7  # (1, 1, 1)
    for weighting, expected in [
        ("unweighted", unit([1, 1, 2])),  # the +z face counts twice
        ("area", unit([1, 1, 1])),  # 1, 1, 1/2 + 1/2
        ("angle", unit([1, 1, 1])),  # 90, 90, 45 + 45 degrees
    ]:
        got = vertex_average_normals(fn, areas, counts, fvi, pts, 8, weighting)
        np.testing.assert_allclose(got[corner], expected, atol=1e-14)


def test_roof_weightings_by_hand() -> None:
    pts, counts, fvi = roof()
    fn, areas = face_normals(pts, counts, fvi)
    np.testing.assert_allclose(fn, [[0, 0, 1], [0, -1, 0]], atol=1e-15)
    np.testing.assert_allclose(areas, [1.0, 0.5], rtol=1e-15)
    unw = vertex_average_normals(fn, areas, counts, fvi, pts, 4, "unweighted")
    area = vertex_average_normals(fn, areas, counts, fvi, pts, 4, "area")
    angle = vertex_average_normals(fn, areas, counts, fvi, pts, 4, "angle")
    for got in (unw, area, angle):
        np.testing.assert_allclose(got[2], [0, 0, 1], atol=1e-15)
        np.testing.assert_allclose(got[3], [0, -1, 0], atol=1e-15)
    np.testing.assert_allclose(unw[:2], [unit([0, -1, 1])] * 2, atol=1e-15)
    np.testing.assert_allclose(area[:2], [unit([0, -0.5, 1])] * 2, atol=1e-15)
    # P0: both angles are 90 degrees; P1: atan(2) in T1 (+z), 45 degrees in T2 (-y)
    np.testing.assert_allclose(angle[0], unit([0, -1, 1]), atol=1e-15)
    np.testing.assert_allclose(angle[1], unit([0, -math.pi / 4, math.atan(2)]), atol=1e-15)


def test_angle_weighting_uses_the_reflex_interior_angle_of_a_concave_polygon() -> None:
    pts, counts, fvi = l_with_wall()
    fn, areas = face_normals(pts, counts, fvi)
    np.testing.assert_allclose(fn, [[0, 0, 1], [1, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(areas, [3.0, 2.0], rtol=1e-15)
    reflex = 3  # (1, 1, 0): 270 degrees in the L, 90 in the wall
    angle = vertex_average_normals(fn, areas, counts, fvi, pts, 8, "angle")
    np.testing.assert_allclose(angle[reflex], unit([1, 0, 3]), atol=1e-14)
    # (1, 2, 0): 90 degrees in both
    np.testing.assert_allclose(angle[4], unit([1, 0, 1]), atol=1e-14)
    area = vertex_average_normals(fn, areas, counts, fvi, pts, 8, "area")
    np.testing.assert_allclose(area[reflex], unit([2, 0, 3]), atol=1e-14)
    unw = vertex_average_normals(fn, areas, counts, fvi, pts, 8, "unweighted")
    np.testing.assert_allclose(unw[reflex], unit([1, 0, 1]), atol=1e-14)
    # points of only the L have its normal
    for got in (angle, area, unw):
        np.testing.assert_allclose(got[[0, 1, 2, 5]], [[0, 0, 1]] * 4, atol=1e-15)
        np.testing.assert_allclose(got[[6, 7]], [[1, 0, 0]] * 2, atol=1e-15)


def test_angle_weighting_of_a_left_handed_mesh_is_the_same_up_to_sign() -> None:
    pts, counts, fvi = l_with_wall()
    fn, areas = face_normals(pts, counts, fvi)
    got = vertex_average_normals(-fn, areas, counts, fvi, pts, 8, "angle")
    np.testing.assert_allclose(got[3], -unit([1, 0, 3]), atol=1e-14)


def test_unused_points_and_cancelling_faces_get_zero_without_warnings() -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], dtype=np.float64)
    counts = ints([3, 3, 3])
    fvi = ints([0, 1, 2, 0, 2, 1, 0, 0, 0])  # a triangle, its reverse, a degenerate face
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        fn, areas = face_normals(pts, counts, fvi)
        for weighting in ("unweighted", "area", "angle"):
            got = vertex_average_normals(fn, areas, counts, fvi, pts, 4, weighting)
            np.testing.assert_array_equal(got, np.zeros((4, 3)))


def test_unknown_weighting_raises() -> None:
    pts, counts, fvi = cube()
    fn, areas = face_normals(pts, counts, fvi)
    with pytest.raises(ValueError, match="weighting"):
        vertex_average_normals(fn, areas, counts, fvi, pts, 8, "cotangent")


# --------------------------------------------------------------------------------------------
# normals_kind


def cube_corner_face_normals() -> Floats:
    _, counts, _ = cube()
    return CUBE_FACE_NORMALS[face_ids(counts)]


def test_cube_face_normals_per_corner_are_flat() -> None:
    pts, counts, fvi = cube()
    normals = cube_corner_face_normals()
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "flat"


def test_cube_uniform_face_normals_are_flat_and_indexed_too() -> None:
    pts, counts, fvi = cube()
    assert normals_kind(pts, counts, fvi, CUBE_FACE_NORMALS, "uniform", None) == "flat"
    # the same through indices, in a scrambled table, not normalized
    table = CUBE_FACE_NORMALS[[3, 0, 5, 1, 4, 2]] * 7.0
    idx = ints([1, 3, 5, 0, 4, 2])
    assert normals_kind(pts, counts, fvi, table, "uniform", idx) == "flat"
    # wrong face order is not flat
    assert normals_kind(pts, counts, fvi, table, "uniform", None) == "custom"


def test_constant_normal_on_planar_strip_is_flat_and_on_cube_custom() -> None:
    pts, counts, fvi = strip(4)
    up, down = np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, -1.0]])
    assert normals_kind(pts, counts, fvi, up, "constant", None) == "flat"
    assert normals_kind(pts, counts, fvi, down, "constant", None) == "custom"
    cpts, ccounts, cfvi = cube()
    assert normals_kind(cpts, ccounts, cfvi, up, "constant", None) == "custom"


def test_single_triangle_vertex_normals_equal_to_face_normal_are_flat() -> None:
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], dtype=np.float64)
    normals = np.array([[0.0, 0, 1]] * 3)
    assert normals_kind(pts, ints([3]), ints([0, 1, 2]), normals, "vertex", None) == "flat"
    tilted = normals.copy()
    tilted[1] = unit([0, 0.1, 1])  # 5.7 degrees off
    assert normals_kind(pts, ints([3]), ints([0, 1, 2]), tilted, "vertex", None) == "custom"


def test_cube_corner_directions_are_averaged() -> None:
    pts, counts, fvi = cube()
    vn = unit(pts - 0.5)
    assert normals_kind(pts, counts, fvi, vn, "vertex", None) == "averaged"
    assert normals_kind(pts, counts, fvi, vn * 3.0, "varying", None) == "averaged"
    # the same normals as faceVarying
    assert normals_kind(pts, counts, fvi, vn[fvi], "faceVarying", None) == "averaged"


def test_octahedron_vertex_directions_are_averaged() -> None:
    pts, counts, fvi = octahedron()
    assert normals_kind(pts, counts, fvi, pts, "vertex", None) == "averaged"


def test_area_weighted_roof_is_averaged_though_unweighted_differs() -> None:
    pts, counts, fvi = roof()
    normals = np.array([[0, -0.5, 1], [0, -0.5, 1], [0, 0, 1], [0, -1, 0]], dtype=np.float64)
    # unweighted and angle averages at P0 are (0, -1, 1): 18 degrees away
    assert math.degrees(math.acos(float(unit(normals[0]) @ unit([0, -1, 1])))) > 10
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "averaged"
    normals[0] = [0, -1, 1]  # unweighted/angle at P0, area at P1: still one standard average each
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "averaged"
    normals[0] = [0, -1, 3]  # none of them
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "custom"


def test_angle_weighted_concave_mesh_is_averaged() -> None:
    pts, counts, fvi = l_with_wall()
    normals = np.array([[0, 0, 1]] * 8, dtype=np.float64)
    normals[3] = unit([1, 0, 3])  # angle weighting with the 270-degree reflex angle
    normals[4] = unit([1, 0, 1])
    normals[[6, 7]] = [1, 0, 0]
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "averaged"
    # (an unsigned 90-degree angle at the reflex corner would give (1, 0, 1) instead)
    normals[3] = unit([1, 0, 5])  # none of the averages
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "custom"


def test_cylinder_smooth_sides_hard_cap_is_mixed() -> None:
    n = 8
    pts, counts, fvi = cylinder(n)
    fid = face_ids(counts)
    normals = radial(pts)[fvi]
    normals[fid == n] = [0, 0, 1]  # the cap's corners
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "mixed"
    # indexed: 2n radial directions (bottom and top rings share them) + the cap normal
    table = np.vstack([radial(pts)[:n], [[0.0, 0.0, 1.0]]])
    idx = np.where(fid == n, n, fvi % n)
    assert normals_kind(pts, counts, fvi, table, "faceVarying", idx) == "mixed"


def test_cylinder_with_a_wrong_group_is_custom() -> None:
    n = 8
    pts, counts, fvi = cylinder(n)
    fid = face_ids(counts)
    normals = radial(pts)[fvi]
    normals[fid == n] = unit([0.2, 0, 1])  # cap corners share a normal, but not the cap's
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "custom"
    normals = radial(pts)[fvi]
    normals[fid == n] = [0, 0, 1]
    normals[fvi == 0] = unit([1, 0.1, 0])  # one smooth group off by 5.7 degrees
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "custom"


def test_cylinder_smooth_everywhere_is_averaged() -> None:
    n = 8
    pts, counts, fvi = cylinder(n)
    normals = radial(pts)
    # top ring: unweighted average of two side normals at +-pi/n (sum 2 cos(pi/n) radial)
    # and the cap's +z
    normals[n:] = unit(2 * math.cos(math.pi / n) * radial(pts)[n:] + [0, 0, 1])
    assert normals_kind(pts, counts, fvi, normals, "vertex", None) == "averaged"


def test_cube_hard_everywhere_is_flat_not_mixed() -> None:
    pts, counts, fvi = cube()
    normals = cube_corner_face_normals()
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "flat"
    normals[0] = unit([1, 0, 0.1])  # one corner bent away from its face
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "custom"


def test_corners_of_a_point_disagreeing_are_not_averaged_even_if_their_mean_is() -> None:
    pts, counts, fvi = cube()
    normals = unit(pts - 0.5)[fvi]
    at_corner = np.flatnonzero(fvi == 7)
    assert at_corner.size == 3
    # three directions ~8 degrees apart whose mean is still (1, 1, 1)
    spread = np.array([[1, -1, 0], [0, 1, -1], [-1, 0, 1]], dtype=np.float64) * 0.1
    normals[at_corner] = unit(np.ones(3) / math.sqrt(3) + spread)
    np.testing.assert_allclose(unit(normals[at_corner].sum(axis=0)), unit([1, 1, 1]), atol=1e-15)
    assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "custom"


def test_custom_vertex_normals() -> None:
    pts, counts, fvi = cube()
    up = np.tile([0.0, 0.0, 1.0], (8, 1))
    assert normals_kind(pts, counts, fvi, up, "vertex", None) == "custom"


def test_tolerance() -> None:
    pts, counts, fvi = cube()
    vn = unit(pts - 0.5)
    c, s = math.cos(math.radians(0.5)), math.sin(math.radians(0.5))
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    vn[7] = rot @ vn[7]  # 0.5 degrees off
    assert normals_kind(pts, counts, fvi, vn, "vertex", None) == "averaged"
    assert normals_kind(pts, counts, fvi, vn, "vertex", None, angle_tol_deg=0.1) == "custom"


def test_left_handed_flips_face_normals() -> None:
    pts, counts, fvi = cube()
    vn = unit(pts - 0.5)
    assert normals_kind(pts, counts, fvi, -vn, "vertex", None) == "custom"
    assert normals_kind(pts, counts, fvi, -vn, "vertex", None, left_handed=True) == "averaged"
    assert normals_kind(pts, counts, fvi, vn, "vertex", None, left_handed=True) == "custom"
    flat = -CUBE_FACE_NORMALS
    assert normals_kind(pts, counts, fvi, flat, "uniform", None, left_handed=True) == "flat"
    assert normals_kind(pts, counts, fvi, flat, "uniform", None) == "custom"


def test_degenerate_faces_are_ignored() -> None:
    pts, counts, fvi = cube()
    # a collinear triangle along the cube's edge x=0,y=0 plus a repeated-point quad
    counts = np.concatenate([counts, ints([3, 4])])
    fvi = np.concatenate([fvi, ints([0, 1, 1]), ints([2, 2, 2, 2])])
    normals = np.vstack([cube_corner_face_normals(), unit(np.ones((7, 3)))])
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        assert normals_kind(pts, counts, fvi, normals, "faceVarying", None) == "flat"
        vn = unit(pts - 0.5)
        assert normals_kind(pts, counts, fvi, vn, "vertex", None) == "averaged"


def test_only_degenerate_faces_is_custom() -> None:
    pts = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2]], dtype=np.float64)
    normals = np.array([[0.0, 0, 1]] * 3)
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        assert normals_kind(pts, ints([3]), ints([0, 1, 2]), normals, "vertex", None) == "custom"


@pytest.mark.parametrize(
    "bad",
    [
        [np.nan, 0.0, 1.0],
        [np.inf, 0.0, 0.0],
        [0.0, 0.0, 0.0],
    ],
)
def test_non_finite_or_zero_normal_is_invalid(bad: list[float]) -> None:
    pts, counts, fvi = cube()
    vn = unit(pts - 0.5)
    vn[3] = bad
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        assert normals_kind(pts, counts, fvi, vn, "vertex", None) == "invalid"


def test_an_unused_bad_entry_of_an_indexed_table_is_invalid() -> None:
    pts, counts, fvi = cube()
    table = np.vstack([CUBE_FACE_NORMALS, [[np.nan, 0, 0]]])
    idx = np.arange(6, dtype=np.int64)
    assert normals_kind(pts, counts, fvi, table, "uniform", idx) == "invalid"
    assert normals_kind(pts, counts, fvi, table[:6], "uniform", idx) == "flat"


@pytest.mark.parametrize(
    ("normals", "interpolation", "indices"),
    [
        (np.ones((7, 3)), "vertex", None),  # 7 normals for 8 points
        (np.ones((8, 3)), "uniform", None),
        (np.ones((23, 3)), "faceVarying", None),
        (np.ones((2, 3)), "constant", None),
        (np.ones((8, 3)), "perVertex", None),
        (np.ones((6, 3)), "uniform", ints([0, 1, 2, 3, 4, 6])),
        (np.ones((6, 3)), "uniform", ints([0, 1, 2])),
        (np.ones((8, 2)), "vertex", None),  # 2 components
    ],
)
def test_unexpandable_normals_are_invalid(
    normals: Floats, interpolation: str, indices: Ints | None
) -> None:
    pts, counts, fvi = cube()
    assert normals_kind(pts, counts, fvi, normals, interpolation, indices) == "invalid"


def test_bad_topology_is_invalid() -> None:
    pts, counts, fvi = cube()
    vn = unit(pts - 0.5)
    assert normals_kind(pts, counts, fvi, vn, "vertex", None) == "averaged"
    bad = fvi.copy()
    bad[5] = 8
    assert normals_kind(pts, counts, bad, vn, "vertex", None) == "invalid"
    assert normals_kind(pts, counts[:-1], fvi, vn, "vertex", None) == "invalid"


def test_normals_far_from_origin() -> None:
    pts, counts, fvi = cube()
    far = pts * 1e-3 + FAR
    vn = unit(pts - 0.5)
    assert normals_kind(far, counts, fvi, vn, "vertex", None) == "averaged"
    assert normals_kind(far, counts, fvi, CUBE_FACE_NORMALS, "uniform", None) == "flat"


def _kind_cases() -> list[tuple[str, tuple[object, ...]]]:
    """(expected kind, normals_kind arguments) of the hand-checked cases above."""
    cases: list[tuple[str, tuple[object, ...]]] = []
    pts, counts, fvi = cube()
    cases.append(("flat", (pts, counts, fvi, cube_corner_face_normals(), "faceVarying", None)))
    cases.append(("averaged", (pts, counts, fvi, unit(pts - 0.5), "vertex", None)))
    cases.append(("averaged", (pts, counts, fvi, unit(pts - 0.5)[fvi], "faceVarying", None)))
    bent = cube_corner_face_normals()
    bent[0] = unit([1, 0, 0.1])
    cases.append(("custom", (pts, counts, fvi, bent, "faceVarying", None)))
    opts, ocounts, ofvi = octahedron()
    cases.append(("averaged", (opts, ocounts, ofvi, opts, "vertex", None)))
    rpts, rcounts, rfvi = roof()
    roof_normals = np.array([[0, -0.5, 1], [0, -0.5, 1], [0, 0, 1], [0, -1, 0]], dtype=float)
    cases.append(("averaged", (rpts, rcounts, rfvi, roof_normals, "vertex", None)))
    n = 8
    cpts, ccounts, cfvi = cylinder(n)
    fid = face_ids(ccounts)
    hard = radial(cpts)[cfvi]
    hard[fid == n] = [0, 0, 1]
    cases.append(("mixed", (cpts, ccounts, cfvi, hard, "faceVarying", None)))
    smooth = radial(cpts)
    smooth[n:] = unit(2 * math.cos(math.pi / n) * radial(cpts)[n:] + [0, 0, 1])
    cases.append(("averaged", (cpts, ccounts, cfvi, smooth, "vertex", None)))
    return cases


def test_normals_kind_in_runs_and_in_any_point_order(monkeypatch: pytest.MonkeyPatch) -> None:
    """The hand-checked kinds again, with the per-point sums gathered over runs of a few
    corners (both ways a run adds into them), and with the points numbered at random."""
    import usdlight.scene.geometry.kinds as geometry

    cases = _kind_cases()
    for expected, args in cases:
        assert normals_kind(*args) == expected  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    monkeypatch.setattr(geometry, "_RUN_CORNERS", 4)
    for slack in (4, 0):  # into the window of points a run touches; into its points only
        monkeypatch.setattr(geometry, "_WINDOW_SLACK", slack)
        _check_kinds(cases, rng)


def _check_kinds(cases: list[tuple[str, tuple[object, ...]]], rng: np.random.Generator) -> None:
    for expected, args in cases:
        assert normals_kind(*args) == expected  # type: ignore[arg-type]
        pts, counts, fvi, normals, interpolation, indices = args
        assert isinstance(pts, np.ndarray)
        assert isinstance(fvi, np.ndarray)
        assert isinstance(normals, np.ndarray)
        order = rng.permutation(pts.shape[0])  # new point i is old point order[i]
        renumber = np.argsort(order)
        moved = normals[order] if interpolation == "vertex" else normals
        got = normals_kind(pts[order], counts, renumber[fvi], moved, interpolation, indices)  # type: ignore[arg-type]
        assert got == expected


def test_unit_rows_in_runs_is_unit_rows(monkeypatch: pytest.MonkeyPatch) -> None:
    """The run-by-run form of usdlight.vectors.unit_rows gives the same bits, runs or not."""
    import usdlight.scene.geometry.mesh as mesh
    from usdlight.vectors import unit_rows

    rng = np.random.default_rng(11)
    v = rng.normal(size=(37, 3)).astype(np.float32)
    v[3] = 0.0
    v[5, 1] = np.nan
    expected = unit_rows(v)
    monkeypatch.setattr(mesh, "_ROWS", 4)
    got = mesh.unit_rows_in_runs(v)
    for a, b in zip(got, expected, strict=True):
        assert np.array_equal(a, b)
