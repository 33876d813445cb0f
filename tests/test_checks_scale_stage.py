"""STG006's ground areas (`rules.stage._ground_areas`) over many meshes, batched: the same
values as the per-mesh implementation before batching (kept here as the reference, verbatim
but for its names), on meshes of every kind the rule skips or mirrors; and a hand value."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import pytest

from usdlight.rules import stage
from usdlight.rules.stage import UP_AXIS_FLAT_COS, UP_AXIS_LOW_BAND, UP_AXIS_MAX_FACES
from usdlight.scene.arrays import FloatArray
from usdlight.scene.geometry import face_normals
from usdlight.scene.model import MeshRecord


def _reference_ground_areas(
    meshes: Sequence[MeshRecord],
) -> tuple[FloatArray, float, FloatArray, FloatArray, int]:
    """Per axis (X, Y, Z): the area of faces facing +axis (within `UP_AXIS_FLAT_COS`) whose
    centroid lies in the lowest `UP_AXIS_LOW_BAND` of the world bounds along it; the total
    area; the world bounds; and the number of faces examined. Visible meshes with a valid
    topology and a finite, non-singular transform only (the others are other rules'
    findings); normals follow the winding, `orientation` and a mirroring transform."""
    faces: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    examined = 0
    for mesh in meshes:
        if not mesh.visible:
            continue
        counts = np.asarray(mesh.face_vertex_counts).reshape(-1)
        fvi = np.asarray(mesh.face_vertex_indices).reshape(-1)
        pts = np.asarray(mesh.points).reshape(-1, 3)
        m = np.asarray(mesh.world_matrix, dtype=np.float64).reshape(4, 4)
        if counts.size == 0 or pts.shape[0] == 0 or not np.all(np.isfinite(m)):
            continue
        det = float(np.linalg.det(m[:3, :3]))
        if not (math.isfinite(det) and det != 0.0):
            continue
        if int(counts.min()) < 0 or int(counts.sum(dtype=np.int64)) != fvi.size:
            continue
        box = _reference_world_box(pts, m)
        if box is None:
            continue
        stride = max(1, -(-counts.size // UP_AXIS_MAX_FACES))
        sel_counts, sel_fvi = stage._sampled_faces(counts, fvi, stride)
        if sel_fvi.size and (int(sel_fvi.min()) < 0 or int(sel_fvi.max()) >= pts.shape[0]):
            continue
        lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
        corners = np.asarray(pts[sel_fvi], dtype=np.float64) @ m[:3, :3] + m[3, :3]
        normals, areas = face_normals(corners, sel_counts, np.arange(sel_fvi.size))
        if (mesh.orientation == "leftHanded") != (det < 0.0):
            normals = -normals
        starts = np.zeros(sel_counts.size, dtype=np.int64)
        starts[1:] = np.cumsum(sel_counts)[:-1]
        nonempty = sel_counts > 0
        centroids = np.zeros((sel_counts.size, 3))
        centroids[nonempty] = np.add.reduceat(corners, starts[nonempty], axis=0)
        centroids /= np.maximum(sel_counts, 1)[:, None]
        faces.append((normals, areas * stride, centroids))
        examined += int(sel_counts.size)
    ground = np.zeros(3)
    if not faces:
        return ground, 0.0, np.zeros(3), np.zeros(3), 0
    normals = np.concatenate([f[0] for f in faces])
    areas = np.concatenate([f[1] for f in faces])
    centroids = np.concatenate([f[2] for f in faces])
    band = lo + UP_AXIS_LOW_BAND * (hi - lo)
    up = normals >= UP_AXIS_FLAT_COS
    low = centroids <= band[None, :]
    ground = ((up & low) * areas[:, None]).sum(axis=0)
    return ground, float(areas.sum()), lo, hi, examined


def _reference_world_box(pts: FloatArray, m: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """World bounds of a mesh's points, or None when a point is not finite. A transform
    without rotation (scale and translation only) maps the local box exactly, so only its
    8 corners are transformed; any other transform maps every point."""
    # column by column: numpy's reduction along axis 0 of an (n, 3) array is much slower
    local_lo = np.array([pts[:, k].min() for k in range(3)], dtype=np.float64)
    local_hi = np.array([pts[:, k].max() for k in range(3)], dtype=np.float64)
    if not (np.all(np.isfinite(local_lo)) and np.all(np.isfinite(local_hi))):
        return None
    m3 = m[:3, :3]
    if np.count_nonzero(m3 - np.diag(np.diag(m3))) == 0:
        sel = np.array([[(k >> j) & 1 for j in range(3)] for k in range(8)], dtype=bool)
        world = np.where(sel, local_hi, local_lo) @ m3 + m[3, :3]
    else:
        world = np.asarray(pts, dtype=np.float64) @ m3 + m[3, :3]
    lo = np.array([world[:, k].min() for k in range(3)])
    hi = np.array([world[:, k].max() for k in range(3)])
    return lo, hi


def _quad_grid(rng: np.random.Generator, name: str) -> MeshRecord:
    n = int(rng.integers(2, 8))
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    pts = np.stack([x, y, 0.3 * rng.random(x.shape)], axis=-1).reshape(-1, 3)
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).reshape(-1)
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], axis=1)
    split = rng.random() < 0.5
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1) if split else quads
    k = 3 if split else 4
    return MeshRecord(
        path=f"/World/{name}", layer=None,
        points=pts.astype(np.float32 if rng.random() < 0.7 else np.float64),
        face_vertex_counts=np.full(faces.size // k, k, dtype=np.int32),
        face_vertex_indices=faces.reshape(-1).astype(np.int32), world_matrix=np.eye(4),
    )  # fmt: skip


def _matrix(rng: np.random.Generator, how: str) -> FloatArray:
    m = np.eye(4)
    m[3, :3] = rng.normal(0.0, 50.0, 3)
    if how == "scale":
        m[:3, :3] = np.diag(rng.uniform(0.1, 3.0, 3))
    elif how == "mirror":
        m[0, 0] = -1.5
    elif how == "rotate":
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        m[:3, :3] = q
    elif how == "singular":
        m[2, 2] = 0.0
    elif how == "nan":
        m[3, 0] = np.nan
    return m


def _scene(seed: int, n: int, broken: bool = True) -> list[MeshRecord]:
    """n small meshes under every kind of transform, some hidden or left-handed; with
    `broken`, some with a non-finite point or an index out of range too."""
    rng = np.random.default_rng(seed)
    hows = ["move", "move", "scale", "mirror", "rotate", "singular", "nan"]
    out = []
    for i in range(n):
        mesh = _quad_grid(rng, f"m{i}")
        mesh = dataclasses.replace(mesh, world_matrix=_matrix(rng, hows[i % len(hows)]))
        odd = rng.random()
        if odd < 0.05:
            mesh = dataclasses.replace(mesh, visible=False)
        elif odd < 0.1:
            mesh = dataclasses.replace(mesh, orientation="leftHanded")
        elif odd < 0.13 and broken:
            pts = np.array(mesh.points)
            pts[0, 1] = np.inf
            mesh = dataclasses.replace(mesh, points=pts)
        elif odd < 0.16 and broken:
            fvi = np.array(mesh.face_vertex_indices)
            fvi[-1] = mesh.n_points
            mesh = dataclasses.replace(mesh, face_vertex_indices=fvi)
        out.append(mesh)
    return out


@pytest.mark.parametrize("broken", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_batched_ground_areas_equal_the_per_mesh_ones(
    seed: int, broken: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    meshes = _scene(seed, 150, broken)
    alone: list[str] = []

    def counting(mesh: MeshRecord) -> object:
        alone.append(mesh.path)
        return real(mesh)

    real = stage._mesh_faces
    monkeypatch.setattr(stage, "_mesh_faces", counting)
    got = stage._ground_areas(meshes)
    if not broken:  # every mesh in one batch (a broken one sends its batch alone)
        assert alone == []
    want = _reference_ground_areas(meshes)
    for a, b in zip(got, want, strict=True):
        assert np.array_equal(a, b)  # bit for bit


def test_a_big_mesh_is_sampled_beside_batched_ones() -> None:
    rng = np.random.default_rng(9)
    x, y = np.meshgrid(np.arange(301.0), np.arange(201.0))
    pts = np.stack([x, y, np.zeros_like(x)], axis=-1).reshape(-1, 3)
    a = (np.arange(200)[:, None] * 301 + np.arange(300)[None, :]).reshape(-1)
    tris = np.stack([a, a + 1, a + 302, a, a + 302, a + 301], axis=1).reshape(-1)
    big = MeshRecord(path="/World/big", layer=None, points=pts,
                     face_vertex_counts=np.full(tris.size // 3, 3, dtype=np.int32),
                     face_vertex_indices=tris.astype(np.int32),
                     world_matrix=np.eye(4))  # fmt: skip
    assert big.n_faces > UP_AXIS_MAX_FACES
    meshes = [*_scene(11, 20), big, *_scene(12, 20)]
    del rng
    for a, b in zip(stage._ground_areas(meshes), _reference_ground_areas(meshes), strict=True):
        assert np.array_equal(a, b)


def test_ground_of_two_floors_by_hand() -> None:
    """Two 1 x 1 quads facing +z, one at z = 0 and one at z = 10 (the top of the bounds):
    only the first is ground along Z; 2 m^2 in all, 2 faces examined."""
    quad = MeshRecord(path="/World/a", layer=None,
                      points=np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32),
                      face_vertex_counts=np.array([4], np.int32),
                      face_vertex_indices=np.arange(4, dtype=np.int32),
                      world_matrix=np.eye(4))  # fmt: skip
    up = np.eye(4)
    up[3, 2] = 10.0
    ground, total, lo, hi, examined = stage._ground_areas(
        [quad, dataclasses.replace(quad, path="/World/b", world_matrix=up)]
    )
    assert total == pytest.approx(2.0)
    assert ground == pytest.approx([0.0, 0.0, 1.0])
    assert list(lo) == [0.0, 0.0, 0.0]
    assert list(hi) == [1.0, 1.0, 10.0]
    assert examined == 2
    assert math.isclose(UP_AXIS_FLAT_COS, math.cos(math.radians(10.0)))
