"""usdlight.scene.geometry.newell: the one Newell face-normal implementation, by hand."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from usdlight.scene.geometry import newell
from usdlight.tolerances import FACE_AREA_REL, FACE_AREA_REL32, SLIVER_REL

pytestmark = pytest.mark.filterwarnings("error")


def _by_hand(pts: npt.NDArray[np.float64], face: list[int]) -> tuple[list[float], float]:
    """Newell vector and squared edge sum of one face, one corner after another in Python."""
    o = pts[face[0]]
    rel = [pts[i] - o for i in face]
    n = [0.0, 0.0, 0.0]
    edge = 0.0
    for a, b in zip(rel, rel[1:] + rel[:1], strict=True):
        n[0] += a[1] * b[2] - a[2] * b[1]
        n[1] += a[2] * b[0] - a[0] * b[2]
        n[2] += a[0] * b[1] - a[1] * b[0]
        edge += float(np.dot(b - a, b - a))
    return n, edge


def test_newell_sums_of_a_unit_square_and_a_triangle() -> None:
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    cols = newell.point_columns(pts)
    quad = [np.array([i]) for i in range(4)]
    nx, ny, nz, edge_sq = newell.newell_sums(cols, quad)
    assert (nx[0], ny[0], nz[0], edge_sq[0]) == (0.0, 0.0, 2.0, 4.0)  # twice the area; 4 edges
    tri = [np.array([0]), np.array([2]), np.array([1])]  # clockwise seen from +z
    nx, ny, nz, edge_sq = newell.newell_sums(cols, tri)
    assert (nx[0], ny[0], nz[0], edge_sq[0]) == (0.0, 0.0, -1.0, 4.0)


def test_newell_vectors_of_mixed_sizes_equal_the_sum_by_hand() -> None:
    """Faces of 3, 4, 5, 9, 12 and 20 corners (the last three padded to 16 or 32 corners
    with their last corner repeated) give each face's own sum, in its own order, exactly."""
    rng = np.random.default_rng(5)
    sizes = [3, 12, 4, 20, 5, 9, 3]
    pts = rng.normal(size=(sum(sizes), 3)) + 1e3
    fvi = rng.permutation(pts.shape[0]).astype(np.int64)
    counts = np.array(sizes, dtype=np.int64)
    vec, edge_sq = newell.newell_vectors(newell.point_columns(pts), counts, fvi)
    start = 0
    for f, k in enumerate(sizes):
        n, edge = _by_hand(pts, fvi[start : start + k].tolist())
        assert vec[f].tolist() == n
        assert edge_sq[f] == edge
        start += k


def test_newell_vectors_of_one_size_and_of_none() -> None:
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], dtype=np.float64)
    counts = np.array([3, 3], dtype=np.int64)
    fvi = np.array([0, 1, 2, 0, 3, 1], dtype=np.int64)
    vec, edge_sq = newell.newell_vectors(newell.point_columns(pts), counts, fvi)
    assert vec.tolist() == [[0.0, 0.0, 4.0], [0.0, 4.0, 0.0]]
    assert edge_sq.tolist() == [16.0, 16.0]
    vec, edge_sq = newell.newell_vectors(newell.point_columns(pts), counts[:0], fvi[:0])
    assert vec.shape == (0, 3)
    assert edge_sq.shape == (0,)


def test_has_area_is_scale_free_and_rejects_collinear_and_nonfinite_faces() -> None:
    length = np.array([2.0, 2e-12, 0.0, math.nan, 3e-13, 1.0])
    edge_sq = np.array([4.0, 4e-12, 0.0, 1.0, 1.0, math.inf])
    assert newell.has_area(length, edge_sq).tolist() == [True, True, False, False, False, False]
    # float32 resolves less: the same relative area is no area at FACE_AREA_REL32
    assert FACE_AREA_REL32 > FACE_AREA_REL
    rel = np.array([1e-7])
    assert bool(newell.has_area(rel, np.ones(1))[0])
    assert not bool(newell.has_area(rel, np.ones(1), FACE_AREA_REL32)[0])


def test_judged_tells_slivers_from_fat_faces() -> None:
    """Twice the area over the squared edge sum: 0.58 for an equilateral triangle, about
    1/(2r) for a triangle r times longer than high."""
    side = 1.0
    equilateral = math.sqrt(3) / 2 * side * side  # twice the area
    r = 10_000.0  # 10000:1, thinner than SLIVER_REL allows
    needle = 1.0 / r  # twice the area of the triangle (0,0) (1,0) (0.5, 1/r)
    assert newell.judged(np.array([equilateral, needle]), np.array([3.0, 2.0])).tolist() == [
        True,
        False,
    ]
    assert 1.0 / (2 * r) < SLIVER_REL < equilateral / 3.0


def test_face_normals_unit_areas_and_zero_for_degenerate_faces() -> None:
    pts = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [4, 0, 0]], dtype=np.float64)
    counts = np.array([4, 3, 2], dtype=np.int64)
    fvi = np.array([0, 1, 2, 3, 0, 1, 4, 0, 1], dtype=np.int64)  # a square, a line, an edge
    normals, areas, edge_sq = newell.face_normals(newell.point_columns(pts), counts, fvi)
    assert normals.tolist() == [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    assert areas.tolist() == [4.0, 0.0, 0.0]
    assert edge_sq[0] == 16.0


def test_unit_block_normalizes_in_the_sums_precision() -> None:
    pts = np.array([[0, 0, 0], [3, 0, 0], [0, 4, 0], [1, 1, 0]], dtype=np.float32)
    cols = newell.point_columns(pts, np.float32)
    corners = [np.array([0, 0]), np.array([1, 1]), np.array([2, 3])]  # two fat triangles
    nx, ny, nz, edge_sq = newell.newell_sums(cols, corners)
    assert nx.dtype == np.float32
    rows = np.zeros((2, 3), dtype=np.float32)
    alive, sound = newell.unit_block(nx, ny, nz, edge_sq, FACE_AREA_REL32, rows)
    assert alive.tolist() == [True, True]
    assert sound.tolist() == [True, True]
    assert rows.tolist() == [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    flat = [np.array([0]), np.array([1]), np.array([1])]  # a repeated corner: no area
    nx, ny, nz, edge_sq = newell.newell_sums(cols, flat)
    rows = np.ones((1, 3), dtype=np.float32)
    alive, sound = newell.unit_block(nx, ny, nz, edge_sq, FACE_AREA_REL32, rows)
    assert (alive.tolist(), sound.tolist(), rows.tolist()) == ([False], [False], [[0, 0, 0]])
