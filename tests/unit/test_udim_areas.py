"""UDIM tile areas and per-corner texture coordinates, against areas computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from usdlight.scene.materials import corner_texcoords, udim_tile_areas
from usdlight.scene.model import MeshRecord, PrimvarData


def _mesh(counts: list[int], indices: list[int], n_points: int) -> MeshRecord:
    return MeshRecord(
        path="/M",
        layer=None,
        points=np.zeros((n_points, 3), dtype=np.float32),
        face_vertex_counts=np.array(counts, dtype=np.int32),
        face_vertex_indices=np.array(indices, dtype=np.int32),
        world_matrix=np.eye(4),
    )


def test_tile_areas_of_a_triangle_and_a_quad() -> None:
    # triangle (0,0) (1,0) (0,1): area 1/2, centroid (1/3, 1/3) -> 1001;
    # quad (1,1) (3,1) (3,2) (1,2): area 2, centroid (2, 1.5) -> 1001 + 2 + 10 = 1013
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [3, 1], [3, 2], [1, 2]], dtype=np.float64)
    areas = udim_tile_areas([(uv, np.array([3, 4]))])
    assert areas == pytest.approx({1001: 0.5, 1013: 2.0})


def test_tile_areas_skip_a_mismatched_mesh() -> None:
    uv = np.zeros((5, 2))
    assert udim_tile_areas([(uv, np.array([3, 3]))]) == {}


def test_corner_texcoords_by_interpolation() -> None:
    mesh = _mesh([3, 3], [0, 1, 2, 2, 1, 3], 4)
    values = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.float32)
    vertex = corner_texcoords(mesh, PrimvarData(values, "vertex"))
    assert vertex is not None
    assert vertex.tolist() == [[0, 0], [1, 0], [0, 1], [0, 1], [1, 0], [1, 1]]
    indexed = PrimvarData(values[:2], "faceVarying", indices=np.array([0, 1, 1, 0, 0, 1]))
    corners = corner_texcoords(mesh, indexed)
    assert corners is not None
    assert corners.tolist() == [[0, 0], [1, 0], [1, 0], [0, 0], [0, 0], [1, 0]]
    uniform = corner_texcoords(mesh, PrimvarData(values[:2], "uniform"))
    assert uniform is not None
    assert uniform.tolist() == [[0, 0]] * 3 + [[1, 0]] * 3
    assert corner_texcoords(mesh, PrimvarData(values[:3], "vertex")) is None
