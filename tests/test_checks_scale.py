"""The batched mesh checks (`mesh_checks.check_meshes`) against the per-mesh ones (`check_mesh`).

Every record `check_meshes` returns must equal `check_mesh`'s for the same mesh, on batches
where several members carry defects (flipped and tilted normals, zero-area faces, slivers,
non-manifold edges and vertices, repeated vertices, unused and non-finite points, bad
normal lengths, bad indices), of every kind a batch groups (face sizes, point precision,
normals interpolation, indexed normals, orientation). Clean members must be passed by the
batch's screen (not re-checked alone), defective ones re-checked alone; members never share
an edge (identical members stacked together are no non-manifold edge).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from usdlight.scene.mesh_checks import batched, check_mesh, check_meshes, driver, topology
from usdlight.scene.mesh_checks.driver import uniform_size
from usdlight.scene.mesh_checks.records import EdgeSet, Elements, MeshChecks
from usdlight.scene.model import MeshRecord, PrimvarData

DEFECTS = (
    "flipped", "tilted", "zero_area", "sliver", "nonmanifold_edge", "bowtie", "repeated",
    "unused", "nonfinite_point", "long_normal", "zero_normal", "nan_normal", "bad_index",
)  # fmt: skip


def _grid(rng: np.random.Generator, nx: int, ny: int, faces: str) -> tuple[Any, list[list[int]]]:
    """Points of an nx x ny grid (z jitter small enough that every face faces +z) and its
    faces: quads, triangles, or a mix."""
    x, y = np.meshgrid(np.arange(nx + 1, dtype=np.float64), np.arange(ny + 1, dtype=np.float64))
    z = 0.05 * rng.random(x.shape)
    pts = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    out: list[list[int]] = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            # mixed: the first cell split, the second not, the others at random
            coin = i + j == 0 or (i + j > 1 and rng.random() < 0.5)
            split = faces == "tri" or (faces == "mixed" and coin)
            out += [[a, b, c], [a, c, d]] if split else [[a, b, c, d]]
    return pts, out


def _mesh(
    rng: np.random.Generator, name: str, defects: tuple[str, ...], *, faces: str = "tri",
    interpolation: str | None = "vertex", dtype: Any = np.float32, left: bool = False,
    indexed: bool = False,
) -> MeshRecord:  # fmt: skip
    nx, ny = int(rng.integers(2, 6)), int(rng.integers(2, 6))
    pts, polys = _grid(rng, nx, ny, faces)
    if left:  # wound clockwise seen from +z: leftHanded faces +z
        polys = [p[::-1] for p in polys]
    pts = list(map(tuple, pts))
    n_grid = len(pts)
    tilt: dict[str, int] = {}

    def add(*new: tuple[float, float, float]) -> list[int]:
        pts.extend(new)
        return list(range(len(pts) - len(new), len(pts)))

    for d in defects:
        if d == "zero_area":
            polys.append(add((10.0, 0.0, 0.0), (11.0, 0.0, 0.0), (12.0, 0.0, 0.0)))
        elif d == "sliver":
            polys.append(add((10.0, 5.0, 0.0), (11.0, 5.0, 0.0), (10.5, 5.0 + 1e-5, 0.0)))
        elif d == "nonmanifold_edge":  # a third face on the edge between the first two cells
            polys.append([polys[0][1], polys[0][2], *add((1.0, 0.5, 1.0))])
        elif d == "bowtie":  # a fan of its own at the grid's last point
            polys.append([n_grid - 1, *add((nx + 1.0, ny + 0.0, 0.0), (nx + 1.0, ny + 1.0, 0.0))])
        elif d == "repeated":
            polys.append([polys[0][0], polys[0][0], *add((-1.0, -1.0, 0.0))])
        elif d == "unused":
            add((-5.0, -5.0, 0.0))
        elif d in ("flipped", "tilted", "long_normal", "zero_normal", "nan_normal"):
            tilt[d] = int(rng.integers(0, len(polys)))
    counts = np.array([len(p) for p in polys], dtype=np.int32)
    fvi = np.array([i for p in polys for i in p], dtype=np.int32)
    points = np.array(pts, dtype=dtype)
    if "nonfinite_point" in defects:
        points[int(rng.integers(0, n_grid)), 0] = np.inf
    if "bad_index" in defects:
        fvi[int(rng.integers(0, fvi.shape[0]))] = points.shape[0]
    normals = None
    if interpolation is not None:
        normals = _normals(counts, fvi, points.shape[0], interpolation, tilt, indexed)
    return MeshRecord(
        path=f"/World/{name}", layer=None, points=points, face_vertex_counts=counts,
        face_vertex_indices=fvi, world_matrix=np.eye(4),
        orientation="leftHanded" if left else "rightHanded", normals=normals,
    )  # fmt: skip


def _normals(
    counts: Any, fvi: Any, n_points: int, interpolation: str, tilt: dict[str, int], indexed: bool
) -> PrimvarData:
    """Normals facing +z, with the `tilt` defects at their faces (name -> face)."""
    size = {"vertex": n_points, "faceVarying": fvi.shape[0], "uniform": counts.shape[0],
            "constant": 1}[interpolation]  # fmt: skip
    values = np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (size, 1))
    for d, face in tilt.items():
        start = int(counts[:face].sum())
        rows = {
            "vertex": fvi[start : start + counts[face]],
            "faceVarying": np.arange(start, start + counts[face]),
            "uniform": [face],
            "constant": [0],
        }
        row = np.asarray(rows[interpolation])
        values[row] = {
            "flipped": (0.0, 0.0, -1.0),
            "tilted": (0.0, np.sin(1.1), np.cos(1.1)),  # 63 degrees off every face
            "long_normal": (0.0, 0.0, 1.5),
            "zero_normal": (0.0, 0.0, 0.0),
            "nan_normal": (np.nan, 0.0, 1.0),
        }[d]
    indices = None
    if indexed:  # every row as its own value, plus one value no index refers to
        indices = np.arange(size, dtype=np.int32)[::-1].copy()
        values = np.concatenate([values[::-1], [[0.0, 0.0, 1.0]]]).astype(np.float32)
    return PrimvarData(values, interpolation, indices)


def _fields(c: MeshChecks) -> Iterator[tuple[str, Any]]:
    for f in dataclasses.fields(c):
        if f.name != "mesh":
            yield f.name, getattr(c, f.name)


def _assert_same(batched_record: MeshChecks, alone: MeshChecks) -> None:
    assert batched_record.mesh is alone.mesh
    for (name, a), (_, b) in zip(_fields(batched_record), _fields(alone), strict=True):
        if name == "max_unit_error":  # float32 rounding (see `batched`)
            assert a == pytest.approx(b, abs=1e-6), name
        else:
            assert a == b, (alone.path, name)


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The paths `check_meshes` checks alone (through `check_mesh`)."""
    alone: list[str] = []

    def counting(mesh: MeshRecord) -> MeshChecks:
        alone.append(mesh.path)
        return check_mesh(mesh)

    monkeypatch.setattr(batched, "check_mesh", counting)
    return alone


KINDS = [
    {"faces": "tri"},
    {"faces": "quad"},
    {"faces": "mixed"},
    {"faces": "tri", "interpolation": "faceVarying"},
    {"faces": "quad", "interpolation": "uniform"},
    {"faces": "tri", "interpolation": "constant"},
    {"faces": "mixed", "interpolation": "faceVarying", "indexed": True},
    {"faces": "tri", "dtype": np.float64},
    {"faces": "quad", "left": True},
    {"faces": "tri", "interpolation": None},
]


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: "-".join(f"{v}" for v in k.values()))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_records_equal_per_mesh(
    kind: dict[str, Any], seed: int, counted: list[str]
) -> None:
    rng = np.random.default_rng(seed)
    meshes, defective = [], set()
    for i in range(40):  # one batch: 40 small meshes, a third of them with defects
        picked: tuple[str, ...] = ()
        if i % 3 == 1:
            picked = tuple(rng.choice(DEFECTS, size=int(rng.integers(1, 3)), replace=False))
        if kind.get("interpolation", "vertex") is None:
            picked = tuple(
                d for d in picked if "normal" not in d and d not in ("flipped", "tilted")
            )
        mesh = _mesh(rng, f"m{i}", picked, **kind)
        meshes.append(mesh)
        if picked:
            defective.add(mesh.path)
    out = check_meshes(meshes)
    assert len(out) == len(meshes)
    for record, mesh in zip(out, meshes, strict=True):
        _assert_same(record, check_mesh(mesh))
    clean = {m.path for m in meshes} - defective
    flagged = {c.path for c in out if _has_fact(c)}
    assert flagged <= defective
    unstackable = {m.path for m in meshes if int(m.face_vertex_indices.max()) >= m.n_points}
    assert unstackable <= set(counted)
    if not unstackable:  # (a bad index makes its batch unstackable: all checked alone)
        assert clean.isdisjoint(counted)  # the screen passed every clean member


def _has_fact(c: MeshChecks) -> bool:
    counted_sets = (v for _, v in _fields(c) if isinstance(v, Elements | EdgeSet))
    return any(v.count > 0 for v in counted_sets) or c.counts_mismatch is not None


def test_every_defect_is_found_and_checked_alone(counted: list[str]) -> None:
    """Each defect alone in one member of a batch of clean meshes: that member (only) is
    checked alone, and has the fact the defect makes."""
    rng = np.random.default_rng(7)
    expect = {
        "flipped": "flipped_faces", "tilted": "smoothing_outliers", "zero_area": "zero_area",
        "sliver": "folded_slivers", "nonmanifold_edge": "nonmanifold_edges",
        "bowtie": "nonmanifold_vertices", "repeated": "repeated_vertex",
        "unused": "unused_points", "nonfinite_point": "nonfinite_points",
        "long_normal": "normals_not_unit", "zero_normal": "normals_zero",
        "nan_normal": "normals_nonfinite", "bad_index": "bad_indices",
    }  # fmt: skip
    for defect, fact in expect.items():
        counted.clear()
        meshes = [_mesh(rng, f"c{i}", ()) for i in range(5)]
        odd = _mesh(rng, "odd", (defect,))
        meshes.insert(2, odd)
        out = check_meshes(meshes)
        for record, mesh in zip(out, meshes, strict=True):
            _assert_same(record, check_mesh(mesh))
        if defect == "sliver":  # folded over nothing (no GEO315), but judged: counted out of all
            assert out[2].folded_slivers == Elements(0, odd.n_faces)
        else:
            assert getattr(out[2], fact).count > 0, defect
        if defect == "bad_index":
            assert set(counted) == {m.path for m in meshes}  # the batch cannot be stacked
        else:
            assert counted == [odd.path], defect


def test_identical_members_share_no_edge(counted: list[str]) -> None:
    """Three copies of one mesh stacked: no edge joins two of them, each keeps its own
    boundary, and its edge count is the grid's closed form, 3 n m + n + m (n x m quads,
    each split by one diagonal)."""
    mesh = _mesh(np.random.default_rng(3), "copy", ())
    xs = np.unique(mesh.points[:, 0]).size - 1
    ys = np.unique(mesh.points[:, 1]).size - 1
    out = check_meshes([mesh, mesh, mesh])
    assert counted == []
    for record in out:
        assert record.nonmanifold_edges.count == 0
        assert record.nonmanifold_vertices.count == 0
        assert record.nonmanifold_edges.total == 3 * xs * ys + xs + ys
        _assert_same(record, check_mesh(mesh))


def test_big_and_odd_meshes_are_checked_alone(counted: list[str]) -> None:
    """A mesh of BATCH_CORNERS corners or more and one without faces are checked alone;
    one whose normals GEO303 reports has its whole batch checked member by member."""
    rng = np.random.default_rng(5)
    small = _mesh(rng, "small", ())
    pts, polys = _grid(rng, 120, 100, "tri")  # 72,000 corners
    big = MeshRecord(
        path="/World/big", layer=None, points=pts.astype(np.float32),
        face_vertex_counts=np.full(len(polys), 3, dtype=np.int32),
        face_vertex_indices=np.asarray(polys, dtype=np.int32).reshape(-1),
        world_matrix=np.eye(4),
    )  # fmt: skip
    short = dataclasses.replace(small, path="/World/short", normals=PrimvarData(
        np.zeros((2, 3), dtype=np.float32), "vertex"))  # fmt: skip
    empty = dataclasses.replace(
        small, path="/World/empty", face_vertex_counts=np.zeros(0, dtype=np.int32),
        face_vertex_indices=np.zeros(0, dtype=np.int32), normals=None,
    )  # fmt: skip
    meshes = [small, big, short, empty, dataclasses.replace(small, path="/World/small2")]
    assert check_meshes([small, meshes[-1]]) is not None
    assert counted == []  # the two small ones alone: batched

    out = check_meshes(meshes)
    assert counted == ["/World/big", "/World/empty", "/World/small", "/World/short",
                       "/World/small2"]  # fmt: skip
    for record, mesh in zip(out, meshes, strict=True):
        _assert_same(record, check_mesh(mesh))
    assert out[2].normals_count_error is not None


def _shuffled(mesh: MeshRecord, rng: np.random.Generator) -> MeshRecord:
    """The same mesh with its points renumbered at random (a badly ordered mesh: every run
    of corners reaches every range of points)."""
    perm = rng.permutation(mesh.n_points)
    inverse = np.argsort(perm)
    points = mesh.points[perm]
    fvi = inverse[mesh.face_vertex_indices].astype(np.int32)
    return dataclasses.replace(mesh, points=points, face_vertex_indices=fvi, normals=None)


@pytest.mark.parametrize("seed", range(8))
def test_links_range_by_range_equal_one_sort(seed: int) -> None:
    """`topology.linked_half_edges` sorting and linking a few points' half-edges at a time
    gives the links of one sort of every key (the range-free path, the old one), on meshes
    with non-manifold and same-direction edges, repeated vertices and bowties, well and
    badly ordered, of one face size and of several."""
    rng = np.random.default_rng(seed)
    faces = ("tri", "quad", "mixed")[seed % 3]
    picked = tuple(rng.choice(["nonmanifold_edge", "bowtie", "repeated", "unused"], size=2))
    mesh = _mesh(rng, "m", picked, faces=faces, interpolation=None)
    if seed % 2:
        mesh = _shuffled(mesh, rng)
    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    k = uniform_size(counts)
    face_ok = counts >= 3
    whole = topology.linked_half_edges(fvi, counts, face_ok, k, mesh.n_points, 16, 8, 1 << 30)
    for bucket in (64, 7, 1):
        ranged = topology.linked_half_edges(fvi, counts, face_ok, k, mesh.n_points, 16, 8, bucket)
        assert ranged.nonmanifold == whole.nonmanifold
        assert ranged.flips == whole.flips
        assert np.array_equal(ranged.step, whole.step)
        # the open fans' starts, as a set: their order follows the link chunks, and which
        # start of a point the fan walk takes does not change how many fans it finds
        assert np.array_equal(np.sort(ranged.starts), np.sort(whole.starts))
        assert np.array_equal(ranged.cut, whole.cut)
        assert np.array_equal(ranged.ok_face, whole.ok_face)
    if "nonmanifold_edge" in picked:
        assert whole.nonmanifold.count == 1


def test_check_mesh_range_by_range(monkeypatch: pytest.MonkeyPatch) -> None:
    """check_mesh with the half-edges sorted a few at a time: the same records."""
    rng = np.random.default_rng(21)
    meshes = [_mesh(rng, f"m{i}", tuple(rng.choice(DEFECTS, size=2, replace=False)),
                    faces=("tri", "quad", "mixed")[i % 3]) for i in range(30)]  # fmt: skip
    want = [check_mesh(m) for m in meshes]
    monkeypatch.setattr(driver, "_SORT_BUCKET", 5)
    for mesh, expected in zip(meshes, want, strict=True):
        _assert_same(check_mesh(mesh), expected)
