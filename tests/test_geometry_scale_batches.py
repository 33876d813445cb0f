"""`usdlight.scene.geometry.batches` against the same computation made member by member."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from usdlight.scene.geometry import newell
from usdlight.scene.geometry.batches import MeshArrays, batch_meshes, batches


@dataclass(frozen=True)
class _Normals:
    values: np.ndarray
    interpolation: str
    indices: np.ndarray | None = None


def _random_mesh(rng: np.random.Generator, n_faces: int, dtype: type = np.float32) -> MeshArrays:
    n_points = int(rng.integers(3, 20))
    counts = rng.integers(3, 7, size=n_faces).astype(np.int32)
    fvi = rng.integers(0, n_points, size=int(counts.sum())).astype(np.int32)
    points = rng.normal(size=(n_points, 3)).astype(dtype)
    normals = _Normals(rng.normal(size=(n_points, 3)).astype(np.float32), "vertex")
    return MeshArrays(points, counts, fvi, normals)


def _meshes(seed: int, sizes: list[int]) -> list[MeshArrays]:
    rng = np.random.default_rng(seed)
    return [_random_mesh(rng, n) for n in sizes]


def test_stacked_arrays_are_the_members_shifted() -> None:
    meshes = _meshes(1, [4, 0, 7, 1, 0, 5])
    b = batch_meshes(meshes)
    assert b.n_members == 6
    assert b.points.dtype == np.float32  # dtype kept
    for m, mesh in enumerate(meshes):
        assert np.array_equal(b.points[b.point_slice(m)], mesh.points)
        assert np.array_equal(b.face_counts[b.face_slice(m)], mesh.face_vertex_counts)
        shifted = b.face_indices[b.corner_slice(m)] - b.point_offsets[m]
        assert np.array_equal(shifted, mesh.face_vertex_indices)
        assert mesh.normals is not None
        assert b.normals is not None
        assert np.array_equal(b.normals[b.point_slice(m)], mesh.normals.values)
    assert b.normals_interpolation == "vertex"


def test_per_member_sum_of_face_areas_matches_member_by_member() -> None:
    meshes = _meshes(2, [3, 0, 0, 9, 2, 0, 6])  # empty members, also consecutive and last
    b = batch_meshes(meshes)
    _, areas, _ = newell.face_normals(newell.point_columns(b.points), b.face_counts, b.face_indices)
    summed = b.per_member_sum(areas)
    zero = b.per_member_sum(areas == 0.0)
    for m, mesh in enumerate(meshes):
        _, own, _ = newell.face_normals(
            newell.point_columns(mesh.points),
            mesh.face_vertex_counts.astype(np.int64),
            mesh.face_vertex_indices.astype(np.int64),
        )
        assert summed[m] == pytest.approx(float(own.sum()), rel=1e-12, abs=0.0)
        assert int(zero[m]) == int(np.count_nonzero(own == 0.0))
    assert zero.dtype == np.int64


def test_per_member_sum_of_rows_and_points() -> None:
    meshes = _meshes(3, [2, 5, 0, 1])
    b = batch_meshes(meshes)
    rows = b.per_member_sum(b.points.astype(np.float64), "point")
    for m, mesh in enumerate(meshes):
        assert np.allclose(rows[m], mesh.points.astype(np.float64).sum(axis=0))
    with pytest.raises(ValueError, match="values for"):
        b.per_member_sum(np.zeros(3), "corner")


def test_member_lookups() -> None:
    meshes = _meshes(4, [3, 0, 2, 4])
    b = batch_meshes(meshes)
    expected = np.concatenate(
        [np.full(n.face_vertex_counts.shape[0], m) for m, n in enumerate(meshes)]
    )
    assert np.array_equal(b.member_of_face(np.arange(b.face_counts.shape[0])), expected)
    assert np.array_equal(b.members("face"), expected)
    corners = np.concatenate(
        [np.full(n.face_vertex_indices.shape[0], m) for m, n in enumerate(meshes)]
    )
    assert np.array_equal(b.member_of_corner(np.arange(b.face_indices.shape[0])), corners)


def test_mixed_interpolations_give_no_stacked_normals() -> None:
    rng = np.random.default_rng(5)
    a, c = _random_mesh(rng, 3), _random_mesh(rng, 2)
    faceted = MeshArrays(c.points, c.face_vertex_counts, c.face_vertex_indices,
                         _Normals(np.ones((2, 3), np.float32), "uniform"))  # fmt: skip
    assert batch_meshes([a, faceted]).normals is None
    bare = MeshArrays(c.points, c.face_vertex_counts, c.face_vertex_indices)
    assert batch_meshes([a, bare]).normals is None


def test_indexed_normals_are_expanded_and_wrong_counts_refused() -> None:
    rng = np.random.default_rng(6)
    mesh = _random_mesh(rng, 2)
    n = mesh.face_vertex_indices.shape[0]
    values = rng.normal(size=(2, 3)).astype(np.float32)
    idx = rng.integers(0, 2, size=n)
    indexed = MeshArrays(mesh.points, mesh.face_vertex_counts, mesh.face_vertex_indices,
                         _Normals(values, "faceVarying", idx))  # fmt: skip
    b = batch_meshes([indexed, indexed])
    assert b.normals is not None
    assert np.array_equal(b.normals[b.corner_slice(1)], values[idx])
    short = MeshArrays(mesh.points, mesh.face_vertex_counts, mesh.face_vertex_indices,
                       _Normals(values, "faceVarying"))  # fmt: skip
    assert batch_meshes([indexed, short]).normals is None


def test_bad_topology_is_refused() -> None:
    good = MeshArrays(np.zeros((3, 3)), np.array([3]), np.array([0, 1, 2]))
    outside = MeshArrays(np.zeros((3, 3)), np.array([3]), np.array([0, 1, 3]))
    short = MeshArrays(np.zeros((3, 3)), np.array([4]), np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="member 1"):
        batch_meshes([good, outside])
    with pytest.raises(ValueError, match="member 0"):
        batch_meshes([short, good])
    with pytest.raises(ValueError, match="at least one"):
        batch_meshes([])


def test_batches_bounded_and_big_meshes_alone() -> None:
    sizes = [0, 10, 10, 10, 50, 5, 100, 0, 30, 30]
    meshes = [MeshArrays(np.zeros((1, 3)), np.array([n]), np.zeros(n, np.int64)) for n in sizes]
    runs = list(batches(meshes, max_corners=40))
    assert [i for run in runs for i in run] == list(range(len(sizes)))
    for run in runs:
        total = sum(sizes[i] for i in run)
        assert total <= 40 or len(run) == 1
    assert runs == [[0, 1, 2, 3], [4], [5], [6], [7, 8], [9]]
