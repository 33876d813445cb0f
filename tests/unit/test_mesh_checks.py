"""Tests of usdlight.scene.mesh_checks (and the GEO rules on top) on hand-built meshes.

Every expected count is worked by hand from the construction (which face, which corner,
which point), or, for the random meshes, computed by pymeshlab or a plain Python count.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt
import pytest

from usdlight.scene.mesh_checks import MeshChecks, check_mesh
from usdlight.scene.model import MeshRecord, PrimvarData
from usdlight.tolerances import (
    MAX_SAMPLE_INDICES,
    NORMAL_UNIT_TOLERANCE,
    SMOOTHING_MAX_ANGLE_DEG,
)

# Any numpy warning raised by the code under test fails the test.
pytestmark = pytest.mark.filterwarnings("error")

Floats = npt.NDArray[np.float64]
Ints = npt.NDArray[np.int32]
Mesh = tuple[Floats, Ints, Ints]

# --------------------------------------------------------------------------------------------
# meshes


def ints(v: npt.ArrayLike) -> Ints:
    return np.asarray(v, dtype=np.int32)


def _i(x: int, y: int, z: int) -> int:
    """Point index of the unit cube's corner (x, y, z)."""
    return 4 * x + 2 * y + z


CUBE_FACES = (
    (_i(1, 0, 0), _i(1, 1, 0), _i(1, 1, 1), _i(1, 0, 1)),  # +x
    (_i(0, 0, 0), _i(0, 0, 1), _i(0, 1, 1), _i(0, 1, 0)),  # -x
    (_i(0, 1, 0), _i(0, 1, 1), _i(1, 1, 1), _i(1, 1, 0)),  # +y
    (_i(0, 0, 0), _i(1, 0, 0), _i(1, 0, 1), _i(0, 0, 1)),  # -y
    (_i(0, 0, 1), _i(1, 0, 1), _i(1, 1, 1), _i(0, 1, 1)),  # +z
    (_i(0, 0, 0), _i(0, 1, 0), _i(1, 1, 0), _i(1, 0, 0)),  # -z
)
"""Each quad counter-clockwise seen from outside (checked by hand: for +x, (0,1,0) x (0,0,1)
= (1,0,0))."""

CUBE_NORMALS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
"""The outward normal of each CUBE_FACES quad."""


def cube_points(dtype: npt.DTypeLike = np.float64) -> Floats:
    """Unit cube [0, 1]^3, point 4x + 2y + z at (x, y, z)."""
    return np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=dtype)


def cube(triangles: bool = False) -> tuple[Floats, Ints, Ints, Floats]:
    """Points, counts, indices and flat faceVarying normals of the unit cube."""
    faces: list[tuple[int, ...]] = []
    normals: list[tuple[int, int, int]] = []
    for quad, n in zip(CUBE_FACES, CUBE_NORMALS, strict=True):
        a, b, c, d = quad
        split = [(a, b, c), (a, c, d)] if triangles else [quad]
        for f in split:
            faces.append(f)
            normals.extend([n] * len(f))
    counts = ints([len(f) for f in faces])
    return cube_points(), counts, ints([p for f in faces for p in f]), np.array(normals, float)


def grid(
    n: int, cell: float = 1.0, origin: Sequence[float] = (0.0, 0.0, 0.0),
    triangles: bool = False, dtype: npt.DTypeLike = np.float64,
) -> Mesh:  # fmt: skip
    """An n x n grid of cells in the z = 0 plane (+z up), point j*(n+1)+i at (i, j) * cell.

    Cell j*n+i is the quad (i,j) (i+1,j) (i+1,j+1) (i,j+1), counter-clockwise from +z; as
    triangles it is the two faces 2*(j*n+i) and 2*(j*n+i)+1."""
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    pts = np.stack([ii.ravel() * cell, jj.ravel() * cell, np.zeros(ii.size)], axis=1)
    pts = (pts + np.asarray(origin, dtype=np.float64)).astype(dtype)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    i, j = i.ravel(), j.ravel()
    w = n + 1
    a, b, c, d = j * w + i, j * w + i + 1, (j + 1) * w + i + 1, (j + 1) * w + i
    if triangles:
        fvi = np.stack([a, b, c, a, c, d], axis=1).ravel()
        return pts, ints(np.full(2 * n * n, 3)), ints(fvi)
    return pts, ints(np.full(n * n, 4)), ints(np.stack([a, b, c, d], axis=1).ravel())


def uv_sphere(n_lat: int = 8, n_lon: int = 12, triangles: bool = False) -> Mesh:
    """A unit sphere: triangle fans at the poles, quads between the rings, all outward.

    Point 0 is the north pole, the last point the south pole, ring a (1..n_lat-1) at polar
    angle pi*a/n_lat. Outwardness by hand: at the north cap (0, ring b, ring b+1) has a
    cross product with z = sin^2(theta) sin(dphi) > 0; a quad at phi = 0 runs south (-z)
    then east (+y), and (-z) x (+y) = +x."""
    pts = [(0.0, 0.0, 1.0)]
    for a in range(1, n_lat):
        theta = math.pi * a / n_lat
        for b in range(n_lon):
            phi = 2.0 * math.pi * b / n_lon
            pts.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                        math.cos(theta)))  # fmt: skip
    pts.append((0.0, 0.0, -1.0))
    south = len(pts) - 1

    def ring(a: int, b: int) -> int:
        return 1 + (a - 1) * n_lon + b % n_lon

    faces: list[tuple[int, ...]] = []
    for b in range(n_lon):
        faces.append((0, ring(1, b), ring(1, b + 1)))
        for a in range(1, n_lat - 1):
            q = (ring(a, b), ring(a + 1, b), ring(a + 1, b + 1), ring(a, b + 1))
            faces.extend([q[:3], (q[0], q[2], q[3])] if triangles else [q])
        faces.append((south, ring(n_lat - 1, b + 1), ring(n_lat - 1, b)))
    counts = ints([len(f) for f in faces])
    return np.array(pts, dtype=np.float64), counts, ints([p for f in faces for p in f])


def tetra(apex: int, others: tuple[int, int, int]) -> list[tuple[int, int, int]]:
    """A closed tetrahedron on four point indices with consistent winding (every edge is
    traversed once each way: checked edge by edge for (0, 1, 2, 3))."""
    p0, p1, p2, p3 = apex, *others
    return [(p0, p2, p1), (p0, p1, p3), (p1, p2, p3), (p2, p0, p3)]


def record(
    pts: npt.ArrayLike,
    counts: npt.ArrayLike,
    fvi: npt.ArrayLike,
    normals: npt.ArrayLike | None = None,
    interpolation: str = "faceVarying",
    *,
    indices: npt.ArrayLike | None = None,
    orientation: str = "rightHanded",
    matrix: npt.ArrayLike | None = None,
    scheme: str = "none",
) -> MeshRecord:
    primvar = None
    if normals is not None:
        primvar = PrimvarData(
            values=np.asarray(normals, dtype=np.float32).reshape(-1, 3),
            interpolation=interpolation,
            indices=None if indices is None else np.asarray(indices, dtype=np.int64),
            source="primvar",
            name="primvars:normals",
            type_name="normal3f[]",
        )
    return MeshRecord(
        path="/W/M",
        layer="test.usda",
        points=np.asarray(pts),
        face_vertex_counts=ints(counts),
        face_vertex_indices=ints(fvi),
        world_matrix=np.eye(4) if matrix is None else np.asarray(matrix, dtype=np.float64),
        orientation=orientation,
        subdivision_scheme=scheme,
        normals=primvar,
    )


def checked(mesh: MeshRecord) -> MeshChecks:
    """check_mesh with every warning (numpy RuntimeWarnings included) turned into an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return check_mesh(mesh)


def assert_clean(c: MeshChecks) -> None:
    """Every fact of `c` says "nothing wrong"."""
    assert c.counts_mismatch is None
    assert c.small_faces.count == 0
    assert c.bad_indices.count == 0
    assert c.zero_area.count == 0
    assert c.nonmanifold_edges.count == 0
    assert c.nonmanifold_vertices.count == 0
    assert c.winding_flips.count == 0
    assert c.unused_points.count == 0
    assert c.normals_type_error is None
    assert c.normals_count_error is None
    assert c.normals_nonfinite.count == 0
    assert c.normals_zero.count == 0
    assert c.normals_not_unit.count == 0
    assert c.flipped_faces.count == 0
    assert c.smoothing_outliers.count == 0


def flat_grid_normals(n_corners: int) -> Floats:
    return np.tile([0.0, 0.0, 1.0], (n_corners, 1))


def sphere_normals(pts: Floats) -> Floats:
    """Smooth vertex normals of the unit sphere: the positions themselves."""
    out: Floats = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    return out


# --------------------------------------------------------------------------------------------
# .usda text


META = '#usda 1.0\n(\n    upAxis = "Z"\n    metersPerUnit = 1\n    defaultPrim = "W"\n)\n'


def _tuples(a: npt.ArrayLike) -> str:
    rows = np.asarray(a, dtype=np.float64).reshape(-1, 3)
    return "[" + ", ".join(f"({x!r}, {y!r}, {z!r})" for x, y, z in rows.tolist()) + "]"


def _list(a: npt.ArrayLike) -> str:
    return "[" + ", ".join(str(int(v)) for v in np.asarray(a).ravel()) + "]"


def usda_mesh(
    pts: npt.ArrayLike,
    counts: npt.ArrayLike,
    fvi: npt.ArrayLike,
    normals: npt.ArrayLike | None = None,
    interpolation: str = "faceVarying",
    *,
    scheme: str | None = "none",
    orientation: str | None = None,
    name: str = "M",
) -> str:
    lines = [f'    def Mesh "{name}"', "    {"]
    if scheme is not None:
        lines.append(f'        uniform token subdivisionScheme = "{scheme}"')
    if orientation is not None:
        lines.append(f'        uniform token orientation = "{orientation}"')
    lines += [
        f"        int[] faceVertexCounts = {_list(counts)}",
        f"        int[] faceVertexIndices = {_list(fvi)}",
        f"        point3f[] points = {_tuples(pts)}",
    ]
    if normals is not None:
        lines += [
            f"        normal3f[] normals = {_tuples(normals)} (",
            f'            interpolation = "{interpolation}"',
            "        )",
        ]
    lines.append("    }")
    return "\n".join(lines) + "\n"


def stage(*meshes: str, xform: str = "") -> str:
    return f'{META}def Xform "W"\n{{\n{xform}{"".join(meshes)}}}\n'


def geo(result) -> list[tuple[str, str | None]]:
    return sorted((f.code, f.location.prim) for f in result.findings if f.code.startswith("GEO"))


def geo_finding(result, code: str):
    found = [f for f in result.findings if f.code == code]
    assert len(found) == 1, [f.code for f in result.findings]
    return found[0]


# --------------------------------------------------------------------------------------------
# 1. a correct closed cube


@pytest.mark.parametrize(
    ("triangles", "n_faces", "n_edges", "n_corners"), [(False, 6, 12, 24), (True, 12, 18, 36)]
)
def test_closed_cube_with_flat_normals_is_clean(
    triangles: bool, n_faces: int, n_edges: int, n_corners: int
) -> None:
    # A cube has 12 edges; triangulated, each quad adds one diagonal: 18.
    pts, counts, fvi, normals = cube(triangles)
    c = checked(record(pts, counts, fvi, normals))
    assert_clean(c)
    assert c.flipped_faces.total == n_faces
    assert c.nonmanifold_edges.total == n_edges
    assert c.unused_points.total == 8
    assert c.normals_not_unit.total == n_corners


def test_closed_cube_with_mixed_faces_is_clean() -> None:
    # 5 quads and the top quad split into two triangles: the general (not equal-sized) path.
    pts = cube_points()
    top = CUBE_FACES[4]
    rest = [p for f in CUBE_FACES[:4] + CUBE_FACES[5:] for p in f]
    fvi = ints([*rest, top[0], top[1], top[2], top[0], top[2], top[3]])
    normals = np.array([n for n in CUBE_NORMALS[:4] + CUBE_NORMALS[5:] for _ in range(4)]
                       + [CUBE_NORMALS[4]] * 6, float)  # fmt: skip
    counts = ints([4, 4, 4, 4, 4, 3, 3])
    c = checked(record(pts, counts, fvi, normals))
    assert_clean(c)
    assert c.nonmanifold_edges.total == 13  # 12 + the top's diagonal


def test_closed_cube_lints_without_geo_findings(lint_text) -> None:
    pts, counts, fvi, normals = cube()
    assert geo(lint_text(stage(usda_mesh(pts, counts, fvi, normals)))) == []


# --------------------------------------------------------------------------------------------
# 2. flipped faces


@pytest.mark.parametrize("triangles", [False, True])
@pytest.mark.parametrize("face", [0, 1234, 2499])
def test_geo304_one_flipped_face_among_many(face: int, triangles: bool) -> None:
    pts, counts, fvi = grid(50, triangles=triangles)
    k = 3 if triangles else 4
    normals = flat_grid_normals(fvi.shape[0])
    normals[face * k : (face + 1) * k] *= -1.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (face,)
    assert c.flipped_faces.total == counts.shape[0]


def test_first_indices_are_at_most_max_sample_indices() -> None:
    pts, counts, fvi = grid(50)
    c = checked(record(pts, counts, fvi, -flat_grid_normals(fvi.shape[0])))
    assert c.flipped_faces.first == tuple(range(MAX_SAMPLE_INDICES))


def test_geo304_first_indices_in_the_report_are_few(lint_text) -> None:
    pts, counts, fvi = grid(10)
    text = stage(usda_mesh(pts, counts, fvi, -flat_grid_normals(fvi.shape[0])))
    f = geo_finding(lint_text(text), "GEO304")
    assert f.data["count"] == 100
    assert f.data["first_indices"] == list(range(MAX_SAMPLE_INDICES))


@pytest.mark.parametrize("triangles", [False, True])
def test_geo304_all_faces_flipped(triangles: bool) -> None:
    pts, counts, fvi = grid(50, triangles=triangles)
    c = checked(record(pts, counts, fvi, -flat_grid_normals(fvi.shape[0])))
    assert c.flipped_faces.count == (5000 if triangles else 2500)
    assert c.flipped_faces.count == c.flipped_faces.total


def test_geo304_one_flipped_vertex_normal_face_through_lint(lint_text) -> None:
    # 10x10 quads, the 4 corners of face 37 turned inward: exactly one GEO304 counting 1.
    pts, counts, fvi = grid(10)
    normals = flat_grid_normals(fvi.shape[0])
    normals[37 * 4 : 38 * 4] *= -1.0
    f = geo_finding(lint_text(stage(usda_mesh(pts, counts, fvi, normals))), "GEO304")
    assert f.location.prim == "/W/M"
    assert f.data["count"] == 1
    assert f.data["first_indices"] == [37]


def test_geo304_smooth_normals_inverted_on_one_sphere_face() -> None:
    # Vertex normals cannot flip a single face; faceVarying ones can: face 30 inward.
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts)[fvi]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    normals[starts[30] : starts[30] + counts[30]] *= -1.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (30,)


# --------------------------------------------------------------------------------------------
# 3. orientation


def _reversed_cube() -> tuple[Floats, Ints, Ints, Floats]:
    """The cube with every face's corners in reverse order, normals still outward."""
    pts, counts, _, normals = cube()
    fvi = ints([p for f in CUBE_FACES for p in reversed(f)])
    return pts, counts, fvi, normals


def test_geo304_left_handed_reversed_winding_is_correct() -> None:
    pts, counts, fvi, normals = _reversed_cube()
    c = checked(record(pts, counts, fvi, normals, orientation="leftHanded"))
    assert_clean(c)


def test_geo304_reversed_winding_right_handed_flips_every_face() -> None:
    pts, counts, fvi, normals = _reversed_cube()
    c = checked(record(pts, counts, fvi, normals, orientation="rightHanded"))
    assert c.flipped_faces.count == 6
    assert c.flipped_faces.total == 6
    assert c.winding_flips.count == 0  # reversed consistently: neighbours still agree


def test_geo304_left_handed_cube_through_lint(lint_text) -> None:
    pts, counts, fvi, normals = _reversed_cube()
    text = stage(usda_mesh(pts, counts, fvi, normals, orientation="leftHanded"))
    assert geo(lint_text(text)) == []
    text = stage(usda_mesh(pts, counts, fvi, normals))
    # Every face flipped; the flipped faces' corners are GEO304's, not GEO307's as well.
    assert geo(lint_text(text)) == [("GEO304", "/W/M")]


# --------------------------------------------------------------------------------------------
# 4. mirroring transforms


def test_geo304_mirroring_world_transform_does_not_flip() -> None:
    pts, counts, fvi, normals = cube()
    c = checked(record(pts, counts, fvi, normals, matrix=np.diag([-1.0, 1.0, 1.0, 1.0])))
    assert_clean(c)


def test_geo304_mirroring_xform_through_lint(lint_text, make_scene) -> None:
    pts, counts, fvi, normals = cube()
    xform = (
        "    double3 xformOp:scale = (-1, 1, 1)\n"
        '    uniform token[] xformOpOrder = ["xformOp:scale"]\n'
    )
    text = stage(usda_mesh(pts, counts, fvi, normals), xform=xform)
    (mesh,) = make_scene(text).meshes
    assert np.linalg.det(mesh.world_matrix) == pytest.approx(-1.0)  # really mirrored
    assert geo(lint_text(text)) == []


# --------------------------------------------------------------------------------------------
# 5. GEO301: not unit


def test_geo301_counts_long_vertex_normals() -> None:
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts)
    normals[[3, 10, 17]] *= 2.0
    c = checked(record(pts, counts, fvi, normals, "vertex"))
    assert c.normals_not_unit.count == 3
    assert c.normals_not_unit.total == pts.shape[0]
    assert c.normals_not_unit.first == (3, 10, 17)
    assert c.max_unit_error == pytest.approx(1.0, abs=1e-6)
    assert c.normals_zero.count == 0
    assert c.normals_nonfinite.count == 0
    # A normal twice as long still points the right way: no flips, no smoothing outliers.
    assert c.flipped_faces.count == 0
    assert c.smoothing_outliers.count == 0


def test_geo301_counts_long_face_varying_normals_on_mixed_faces() -> None:
    pts, counts, fvi = uv_sphere()  # triangles and quads: the general path
    normals = sphere_normals(pts)[fvi]
    normals[[0, 5, 100]] *= 2.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.normals_not_unit.count == 3
    assert c.normals_not_unit.total == fvi.shape[0]
    assert c.normals_not_unit.first == (0, 5, 100)
    assert c.max_unit_error == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("triangles", [False, True])
def test_geo301_counts_long_face_varying_normals_on_equal_faces(triangles: bool) -> None:
    pts, counts, fvi, normals = cube(triangles)
    normals[[0, 5, 9]] *= 2.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.normals_not_unit.count == 3
    assert c.normals_not_unit.first == (0, 5, 9)
    assert c.max_unit_error == pytest.approx(1.0, abs=1e-6)


def test_geo301_long_face_varying_normals_on_a_triangle_through_lint(lint_text) -> None:
    # The rule's own docstring example: one triangle whose normals are (0, 0, 2).
    text = stage(usda_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [3], [0, 1, 2], [(0, 0, 2)] * 3))
    f = geo_finding(lint_text(text), "GEO301")
    assert f.data["count"] == 3


def test_geo301_long_vertex_normals_on_a_triangle_through_lint(lint_text) -> None:
    text = stage(
        usda_mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [3], [0, 1, 2], [(0, 0, 2)] * 3, "vertex")
    )
    f = geo_finding(lint_text(text), "GEO301")
    assert f.data["count"] == 3
    assert f.data["max_error"] == pytest.approx(1.0)


def test_geo301_within_tolerance_is_not_counted() -> None:
    assert NORMAL_UNIT_TOLERANCE > 5e-4
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts) * (1.0 + 5e-4)
    c = checked(record(pts, counts, fvi, normals, "vertex"))
    assert c.normals_not_unit.count == 0
    assert c.max_unit_error == pytest.approx(5e-4, abs=1e-6)


def test_geo301_half_precision_rounding_is_not_counted() -> None:
    pts, counts, fvi = uv_sphere(16, 24)
    rng = np.random.default_rng(7)
    jitter = rng.normal(scale=0.05, size=pts.shape)  # directions off the grid of exact halves
    normals = sphere_normals(sphere_normals(pts) + jitter).astype(np.float16).astype(np.float32)
    expected = float(np.max(np.abs(np.linalg.norm(normals.astype(np.float64), axis=1) - 1.0)))
    assert 1e-4 < expected < NORMAL_UNIT_TOLERANCE  # the rounding is visible, and small
    c = checked(record(pts, counts, fvi, normals, "vertex"))
    assert c.normals_not_unit.count == 0
    assert c.max_unit_error == pytest.approx(expected, rel=1e-3)


# --------------------------------------------------------------------------------------------
# 6. GEO302: zero and non-finite


def test_geo302_counts_zero_and_nonfinite_vertex_normals_separately() -> None:
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts)
    normals[[4, 20]] = 0.0
    normals[7] = (np.nan, 0.0, 1.0)
    normals[30] = (0.0, np.inf, 0.0)
    normals[41] = (np.nan, np.nan, np.nan)
    c = checked(record(pts, counts, fvi, normals, "vertex"))
    assert c.normals_zero.count == 2
    assert c.normals_zero.first == (4, 20)
    assert c.normals_nonfinite.count == 3
    assert c.normals_nonfinite.first == (7, 30, 41)
    assert c.normals_not_unit.count == 0
    assert c.flipped_faces.count == 0
    assert math.isfinite(c.max_unit_error)
    assert c.max_unit_error < 1e-6
    assert math.isfinite(c.max_smoothing_deg)


def test_geo302_counts_zero_and_nonfinite_face_varying_normals_on_mixed_faces() -> None:
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts)[fvi]
    normals[[0, 1, 2]] = np.nan  # the whole first (cap) triangle
    normals[[3, 50]] = 0.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.normals_nonfinite.count == 3
    assert c.normals_nonfinite.first == (0, 1, 2)
    assert c.normals_zero.count == 2
    assert c.normals_zero.first == (3, 50)
    assert c.flipped_faces.count == 0
    assert c.smoothing_outliers.count == 0


@pytest.mark.parametrize("bad", [np.nan, 0.0, np.inf])
@pytest.mark.parametrize("triangles", [False, True])
def test_geo302_degenerate_normals_do_not_flip_faces(triangles: bool, bad: float) -> None:
    # A whole face of NaN / zero / infinite normals, and one corner of another face: none
    # of these faces has a direction to compare, so none is "flipped" (NVIDIA's validator
    # reports NaN normals as a winding error).
    pts, counts, fvi = grid(6, triangles=triangles)
    k = 3 if triangles else 4
    normals = flat_grid_normals(fvi.shape[0])
    normals[2 * k : 3 * k] = bad
    normals[5 * k] = bad
    c = checked(record(pts, counts, fvi, normals))
    assert c.flipped_faces.count == 0
    assert c.smoothing_outliers.count == 0
    assert math.isfinite(c.max_unit_error)
    assert math.isfinite(c.max_smoothing_deg)


@pytest.mark.parametrize("triangles", [False, True])
def test_geo302_counts_degenerate_face_varying_normals_on_equal_faces(triangles: bool) -> None:
    pts, counts, fvi = grid(6, triangles=triangles)
    normals = flat_grid_normals(fvi.shape[0])
    normals[[1, 8]] = 0.0
    normals[[2, 3, 30]] = np.nan
    c = checked(record(pts, counts, fvi, normals))
    assert c.normals_zero.count == 2
    assert c.normals_zero.first == (1, 8)
    assert c.normals_nonfinite.count == 3
    assert c.normals_nonfinite.first == (2, 3, 30)
    assert c.flipped_faces.count == 0


# --------------------------------------------------------------------------------------------
# 7. GEO303: count and index errors


def _values(n: int) -> Floats:
    return np.tile([0.0, 0.0, 1.0], (n, 1))


@pytest.mark.parametrize(
    ("interpolation", "n_values"),
    [
        ("vertex", 7),  # 8 points
        ("vertex", 9),
        ("varying", 24),
        ("faceVarying", 23),  # 24 corners
        ("faceVarying", 8),
        ("uniform", 5),  # 6 faces
        ("uniform", 24),
        ("constant", 2),  # exactly 1
        ("constant", 0),
        ("perPoint", 8),  # unknown interpolation
    ],
)
def test_geo303_wrong_count_for_interpolation(interpolation: str, n_values: int) -> None:
    pts, counts, fvi, _ = cube()
    c = checked(record(pts, counts, fvi, _values(n_values), interpolation))
    assert c.normals_count_error is not None
    assert "\n" not in c.normals_count_error
    assert c.normals_count_error.strip()
    assert c.flipped_faces.count == 0  # nothing is matched to the faces


@pytest.mark.parametrize("bad_index", [6, 100, -1])
def test_geo303_indexed_normals_with_out_of_range_index(bad_index: int) -> None:
    pts, counts, fvi, _ = cube()
    indices = np.repeat(np.arange(6), 4)
    indices[13] = bad_index
    c = checked(record(pts, counts, fvi, CUBE_NORMALS, indices=indices))
    assert c.normals_count_error is not None
    assert "\n" not in c.normals_count_error


def test_geo303_indexed_normals_with_too_few_indices() -> None:
    pts, counts, fvi, _ = cube()
    c = checked(record(pts, counts, fvi, CUBE_NORMALS, indices=np.repeat(np.arange(6), 4)[:-1]))
    assert c.normals_count_error is not None


def test_geo303_correct_indexed_normals() -> None:
    # 6 values for 24 corners: face f's corners index value f.
    pts, counts, fvi, _ = cube()
    c = checked(record(pts, counts, fvi, CUBE_NORMALS, indices=np.repeat(np.arange(6), 4)))
    assert_clean(c)
    assert c.normals_not_unit.total == 6  # values, not corners
    assert c.normals_element == "value"


def test_geo303_indexed_normals_pointing_inward_are_flipped() -> None:
    # The indexed path is judged like the direct one: face 2 (+y) indexes -y's value.
    pts, counts, fvi, _ = cube()
    indices = np.repeat(np.arange(6), 4)
    indices[8:12] = 3
    c = checked(record(pts, counts, fvi, CUBE_NORMALS, indices=indices))
    assert c.normals_count_error is None
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (2,)


@pytest.mark.parametrize(
    ("interpolation", "values"),
    [
        ("uniform", CUBE_NORMALS),
        ("faceVarying", [n for n in CUBE_NORMALS for _ in range(4)]),
    ],
)
def test_geo303_correct_counts(interpolation: str, values) -> None:
    pts, counts, fvi, _ = cube()
    c = checked(record(pts, counts, fvi, values, interpolation))
    assert_clean(c)


def test_geo303_correct_constant_normal_on_a_plane() -> None:
    pts, counts, fvi = grid(3)
    c = checked(record(pts, counts, fvi, [(0.0, 0.0, 1.0)], "constant"))
    assert_clean(c)


def test_geo304_constant_normal_on_a_cube() -> None:
    # One +z normal for the whole cube: the -z face (5) opposes it, the sides are at 90
    # degrees (corner sum 0, not flipped) and the top agrees. Each side corner is 90 degrees
    # from its face and 54.7 from the (equal by symmetry) averages of its point's three
    # faces: 4 sides x 4 corners are smoothing outliers; the flipped face's are GEO304's.
    # GEO307 counts the elements the interpolation names: the one constant value.
    pts, counts, fvi, _ = cube()
    c = checked(record(pts, counts, fvi, [(0.0, 0.0, 1.0)], "constant"))
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (5,)
    assert (c.smoothing_outliers.count, c.smoothing_outliers.total) == (1, 1)
    assert c.smoothing_outliers.first == (0,)
    assert c.smoothing_element == "mesh"


def test_geo304_uniform_normals_one_face_inward() -> None:
    pts, counts, fvi, _ = cube()
    values = np.array(CUBE_NORMALS, dtype=np.float64)
    values[2] *= -1.0
    c = checked(record(pts, counts, fvi, values, "uniform"))
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (2,)
    assert c.smoothing_outliers.count == 0


@pytest.mark.parametrize("interpolation", ["vertex", "varying"])
def test_geo303_indexed_smooth_vertex_normals(interpolation: str) -> None:
    # Values stored in reverse order, point i indexing value 7 - i.
    pts, counts, fvi, _ = cube()
    values = sphere_normals(pts - 0.5)[::-1]
    c = checked(record(pts, counts, fvi, values, interpolation, indices=7 - np.arange(8)))
    assert_clean(c)


def test_geo303_count_error_through_lint(lint_text) -> None:
    pts, counts, fvi, _ = cube()
    text = stage(usda_mesh(pts, counts, fvi, _values(7), "vertex"))
    f = geo_finding(lint_text(text), "GEO303")
    assert f.location.prim == "/W/M"
    assert "\n" not in f.data["reason"]


# --------------------------------------------------------------------------------------------
# 8. GEO305 / GEO306


QUAD_PTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]


def test_geo305_bad_normals_on_a_subdivision_surface(lint_text) -> None:
    # Control first: on a polygonal mesh these vertex normals fire GEO301 (length 1.5),
    # GEO302 (a zero one) and GEO304 (unit-normalized corners sum to z = 1 + 0 - 1 - 1 < 0).
    normals = np.array([(0, 0, 1.5), (0, 0, 0), (0, 0, -1), (0, 0, -1)], dtype=np.float64)
    poly = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], normals, "vertex")))
    assert {"GEO301", "GEO302", "GEO304"} <= {c for c, _ in geo(poly)}
    subdiv = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], normals, "vertex",
                                       scheme=None)))  # fmt: skip
    assert geo(subdiv) == [("GEO305", "/W/M")]


def test_geo305_count_mismatch_on_a_subdivision_surface(lint_text) -> None:
    normals = [(0, 0, 1)] * 3  # 3 for 4 points
    poly = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], normals, "vertex")))
    assert geo(poly) == [("GEO303", "/W/M")]
    subdiv = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], normals, "vertex",
                                       scheme=None)))  # fmt: skip
    assert geo(subdiv) == [("GEO305", "/W/M")]
    explicit = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], normals, "vertex",
                                         scheme="loop")))  # fmt: skip
    assert geo(explicit) == [("GEO305", "/W/M")]


def test_geo306_polygonal_mesh_without_normals(lint_text) -> None:
    result = lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3])))
    f = geo_finding(result, "GEO306")
    assert f.location.prim == "/W/M"
    assert str(f.severity) == "info"
    assert geo(result) == [("GEO306", "/W/M")]


def test_geo306_not_on_a_subdivision_surface(lint_text) -> None:
    assert geo(lint_text(stage(usda_mesh(QUAD_PTS, [4], [0, 1, 2, 3], scheme=None)))) == []


# --------------------------------------------------------------------------------------------
# 9. GEO307: smoothing


def test_geo307_plane_with_normals_along_x() -> None:
    # 9 quads, 16 points, all vertex normals 90 degrees off: counted in points, the elements
    # the interpolation names (36 corners before issue 13)
    pts, counts, fvi = grid(3)
    c = checked(record(pts, counts, fvi, np.tile([1.0, 0.0, 0.0], (16, 1)), "vertex"))
    assert c.smoothing_outliers.count == 16
    assert c.smoothing_outliers.total == 16
    assert c.smoothing_element == "point"
    assert c.max_smoothing_deg == pytest.approx(90.0, abs=1e-3)


def test_geo307_plane_with_normals_along_x_through_lint(lint_text) -> None:
    pts, counts, fvi = grid(3)
    text = stage(usda_mesh(pts, counts, fvi, np.tile([1.0, 0.0, 0.0], (16, 1)), "vertex"))
    f = geo_finding(lint_text(text), "GEO307")
    assert f.data["count"] == 16


def test_geo307_one_corner_tilted_past_the_limit() -> None:
    # One corner of a flat plane tilted 60 degrees (> 45) toward +x: exactly that corner.
    pts, counts, fvi = grid(4)
    normals = flat_grid_normals(fvi.shape[0])
    a = math.radians(60.0)
    normals[21] = (math.sin(a), 0.0, math.cos(a))
    c = checked(record(pts, counts, fvi, normals))
    assert c.smoothing_outliers.count == 1
    assert c.smoothing_outliers.first == (21,)
    assert c.max_smoothing_deg == pytest.approx(60.0, abs=1e-3)
    assert c.flipped_faces.count == 0


def test_geo307_corner_tilted_within_the_limit() -> None:
    pts, counts, fvi = grid(4)
    normals = flat_grid_normals(fvi.shape[0])
    a = math.radians(SMOOTHING_MAX_ANGLE_DEG - 5.0)
    normals[21] = (math.sin(a), 0.0, math.cos(a))
    assert checked(record(pts, counts, fvi, normals)).smoothing_outliers.count == 0


@pytest.mark.parametrize("triangles", [False, True])
@pytest.mark.parametrize("interpolation", ["vertex", "faceVarying"])
def test_geo307_smooth_sphere_is_clean(triangles: bool, interpolation: str) -> None:
    pts, counts, fvi = uv_sphere(triangles=triangles)
    normals = sphere_normals(pts)
    if interpolation == "faceVarying":
        normals = normals[fvi]
    assert_clean(checked(record(pts, counts, fvi, normals, interpolation)))


def test_geo307_fully_smoothed_cube_is_clean() -> None:
    # Every corner normal is the point's direction from the centre: 54.7 degrees from each
    # face, but exactly the average of the three faces around the point.
    pts, counts, fvi, _ = cube()
    normals = sphere_normals(pts - 0.5)
    c = checked(record(pts, counts, fvi, normals, "vertex"))
    assert_clean(c)


def test_geo307_cube_with_one_soft_edge_is_clean() -> None:
    # Hard edges everywhere except the +x / +z edge (x = 1, z = 1), whose corners on both
    # faces get (1, 0, 1)/sqrt(2): 45 degrees from each face, 35 from the 3-face average.
    pts, counts, fvi, normals = cube()
    soft = np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)
    for f in (0, 4):  # +x and +z
        for corner in range(4):
            p = CUBE_FACES[f][corner]
            if p in (_i(1, 0, 1), _i(1, 1, 1)):
                normals[4 * f + corner] = soft
    c = checked(record(pts, counts, fvi, normals))
    assert_clean(c)


def _weighting_fan() -> tuple[Floats, list[tuple[int, int, int]], Floats]:
    """Three faces around point 0 whose angle-weighted average normal is far (> 45 degrees)
    from the unweighted and the area-weighted ones, with faceVarying normals that are flat
    except at point 0 of faces 1 and 2, where they are the angle-weighted average.

    Face 0 lies in z = 0 (normal +z) with a 170 degree corner at point 0 and a small area;
    faces 1 and 2 both lie in the vertical plane through point 2 (normal nB, horizontal),
    with 10 degree corners at point 0 and long edges (areas 0.87 and 8.7). So the angle-
    weighted average is (170 z + 20 nB) normalized, 6.7 degrees from +z; the unweighted one
    (z + 2 nB), 63.4 degrees from +z; the area-weighted one nearly nB. The authored normal at
    point 0 of faces 1 and 2 is 83 degrees from their face (a candidate) but 0 from the
    angle-weighted average: not an outlier."""
    rad = math.radians
    z = np.array([0.0, 0.0, 1.0])
    a2 = np.array([math.cos(rad(170)), math.sin(rad(170)), 0.0])
    nb = np.array([math.sin(rad(10)), math.cos(rad(10)), 0.0])  # a2 x z, normalized

    def up(deg: float) -> Floats:
        out: Floats = 10.0 * (math.cos(rad(deg)) * a2 + math.sin(rad(deg)) * z)
        return out

    pts = np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), a2, up(10.0), up(20.0)])
    faces = [(0, 1, 2), (0, 2, 3), (0, 3, 4)]
    smooth = 170.0 * z + 20.0 * nb
    smooth /= np.linalg.norm(smooth)
    normals = np.array([smooth, z, z, smooth, nb, nb, smooth, nb, nb])
    return pts, faces, normals


def test_geo307_angle_weighted_smoothing_is_accepted() -> None:
    pts, faces, normals = _weighting_fan()
    c = checked(record(pts, [3, 3, 3], [p for f in faces for p in f], normals))
    assert c.smoothing_outliers.count == 0
    assert c.flipped_faces.count == 0


def test_geo307_angle_weighted_smoothing_is_accepted_left_handed() -> None:
    # The same surface as a leftHanded mesh: every face's corners (and their faceVarying
    # normals) in reverse order. Nothing about the shading changes.
    pts, faces, normals = _weighting_fan()
    fvi = [p for f in faces for p in reversed(f)]
    normals = np.concatenate([normals[3 * i : 3 * i + 3][::-1] for i in range(3)])
    c = checked(record(pts, [3, 3, 3], fvi, normals, orientation="leftHanded"))
    assert c.flipped_faces.count == 0
    assert c.smoothing_outliers.count == 0


# --------------------------------------------------------------------------------------------
# 10. GEO308: degenerate faces


TRI_PTS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)]


def test_geo308_face_with_two_vertices() -> None:
    c = checked(record(TRI_PTS, [3, 2, 3], [0, 1, 2, 1, 3, 1, 3, 2]))
    assert c.small_faces.count == 1
    assert c.small_faces.first == (1,)
    assert c.small_faces.total == 3
    assert c.counts_mismatch is None


def test_geo308_negative_and_zero_counts_are_small_faces() -> None:
    # counts (3, 0, -1): the corners add up to 3 with negative counts taken as 0.
    c = checked(record(TRI_PTS, [3, 0, -1], [0, 1, 2]))
    assert c.small_faces.count == 2
    assert c.small_faces.first == (1, 2)


def test_geo308_out_of_range_index() -> None:
    c = checked(record(TRI_PTS, [3, 3], [0, 1, 2, 1, 3, 7], [(0, 0, 1)] * 6))
    assert c.bad_indices.count == 1
    assert c.bad_indices.first == (5,)
    assert c.bad_indices.total == 6
    assert c.counts_mismatch is None


def test_geo308_negative_index() -> None:
    c = checked(record(TRI_PTS, [3, 3], [0, 1, 2, -1, 3, 2], [(0, 0, 1)] * 4, "vertex"))
    assert c.bad_indices.count == 1
    assert c.bad_indices.first == (3,)


def test_geo308_collinear_triangle() -> None:
    pts = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0)]
    c = checked(record(pts, [3, 3], [0, 1, 3, 0, 1, 2], [(0, 0, 1)] * 6))
    assert c.zero_area.count == 1
    assert c.zero_area.first == (1,)
    assert c.flipped_faces.count == 0


def test_geo308_repeated_vertex() -> None:
    # (1, 1, 3) visits point 1 twice in a row: a repeated vertex, not also a zero-area face
    c = checked(record(TRI_PTS, [3, 3], [0, 1, 2, 1, 1, 3], [(0, 0, 1)] * 6))
    assert c.repeated_vertex.count == 1
    assert c.repeated_vertex.first == (1,)
    assert c.zero_area.count == 0


def test_geo308_collinear_quad_among_quads() -> None:
    # Mixed sizes (general path): a quad whose 4 points lie on the x axis.
    pts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (2, 0, 0), (3, 0, 0)]
    c = checked(record(pts, [3, 4], [0, 1, 2, 0, 1, 3, 4], [(0, 0, 1)] * 7))
    assert c.zero_area.count == 1
    assert c.zero_area.first == (1,)


@pytest.mark.parametrize(("counts", "n_indices"), [([3, 3], 5), ([3, 3], 7), ([4], 0), ([], 3)])
def test_geo308_counts_do_not_add_up(counts: list[int], n_indices: int) -> None:
    c = checked(record(TRI_PTS, counts, list(range(n_indices)), [(0, 0, 1)] * 4, "vertex"))
    assert c.counts_mismatch is not None
    assert "\n" not in c.counts_mismatch


def test_geo308_counts_mismatch_through_lint(lint_text) -> None:
    result = lint_text(stage(usda_mesh(TRI_PTS, [3, 3], [0, 1, 2, 1, 3])))
    f = geo_finding(result, "GEO308")
    assert str(f.severity) == "error"


def test_geo308_zero_area_through_lint_is_a_warning(lint_text) -> None:
    pts = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0)]
    result = lint_text(stage(usda_mesh(pts, [3, 3], [0, 1, 3, 0, 1, 2])))
    f = geo_finding(result, "GEO308")
    assert str(f.severity) == "warning"
    assert f.data["zero_area_faces"]["count"] == 1


def test_geo308_empty_mesh() -> None:
    c = checked(record(np.zeros((0, 3)), [], [], np.zeros((0, 3)), "vertex"))
    assert_clean(c)


# --------------------------------------------------------------------------------------------
# 11. GEO309: non-manifold and winding

RANDOM_PTS = np.random.default_rng(1).random((16, 3))


def test_geo309_three_triangles_on_one_edge() -> None:
    c = checked(record(RANDOM_PTS[:5], [3, 3, 3], [0, 1, 2, 1, 0, 3, 0, 1, 4]))
    assert c.nonmanifold_edges.count == 1
    assert c.nonmanifold_edges.first == ((0, 1),)
    assert c.nonmanifold_edges.total == 7  # 01 12 02 03 13 14 04
    assert c.nonmanifold_vertices.count == 0  # points of the fin are the edge's finding
    assert c.winding_flips.count == 0


def test_geo309_bow_tie() -> None:
    c = checked(record(RANDOM_PTS[:5], [3, 3], [0, 1, 2, 0, 3, 4]))
    assert c.nonmanifold_vertices.count == 1
    assert c.nonmanifold_vertices.first == (0,)
    assert c.nonmanifold_edges.count == 0


def test_geo309_three_fans_at_one_point_is_one_vertex() -> None:
    c = checked(record(RANDOM_PTS[:7], [3, 3, 3], [0, 1, 2, 0, 3, 4, 0, 5, 6]))
    assert c.nonmanifold_vertices.count == 1
    assert c.nonmanifold_vertices.first == (0,)


def test_geo309_closed_tetrahedron_is_manifold() -> None:
    faces = tetra(0, (1, 2, 3))
    c = checked(record(RANDOM_PTS[:4], [3] * 4, [p for f in faces for p in f]))
    assert c.nonmanifold_edges.count == 0
    assert c.nonmanifold_vertices.count == 0
    assert c.winding_flips.count == 0
    assert c.nonmanifold_edges.total == 6


def test_geo309_two_tetrahedra_sharing_one_vertex() -> None:
    # Every edge has exactly two faces, wound opposite ways: two closed fans at point 0.
    faces = tetra(0, (1, 2, 3)) + tetra(0, (4, 5, 6))
    c = checked(record(RANDOM_PTS[:7], [3] * 8, [p for f in faces for p in f]))
    assert c.nonmanifold_edges.count == 0
    assert c.winding_flips.count == 0
    assert c.nonmanifold_vertices.count == 1
    assert c.nonmanifold_vertices.first == (0,)


def test_geo309_tetrahedron_touching_an_open_fan() -> None:
    faces = [*tetra(0, (1, 2, 3)), (0, 4, 5), (0, 5, 6)]
    c = checked(record(RANDOM_PTS[:7], [3] * 6, [p for f in faces for p in f]))
    assert c.nonmanifold_edges.count == 0
    assert c.nonmanifold_vertices.count == 1
    assert c.nonmanifold_vertices.first == (0,)


def test_geo309_two_tetrahedra_sharing_one_vertex_mixed_faces() -> None:
    # The same two shells plus a separate quad, which forces the general (mixed-size) path.
    faces: list[tuple[int, ...]] = [*tetra(0, (1, 2, 3)), *tetra(0, (4, 5, 6)), (7, 8, 9, 10)]
    c = checked(record(RANDOM_PTS[:11], [len(f) for f in faces], [p for f in faces for p in f]))
    assert c.nonmanifold_edges.count == 0
    assert c.nonmanifold_vertices.count == 1
    assert c.nonmanifold_vertices.first == (0,)


def test_geo309_cube_with_one_reversed_face() -> None:
    # +z reversed, its normals pointing inward with it: winding and normals agree on that
    # face (no flip), but all 4 of its edges are traversed the same way as by the neighbour.
    pts, counts, _, normals = cube()
    faces = [list(f) for f in CUBE_FACES]
    faces[4] = faces[4][::-1]
    normals[16:20] = (0.0, 0.0, -1.0)
    c = checked(record(pts, counts, [p for f in faces for p in f], normals))
    top = CUBE_FACES[4]  # points 1, 5, 7, 3
    expected = {tuple(sorted((top[i], top[(i + 1) % 4]))) for i in range(4)}
    assert c.winding_flips.count == 4
    assert set(c.winding_flips.first) == expected
    assert c.nonmanifold_edges.count == 0
    assert c.nonmanifold_vertices.count == 0
    assert c.flipped_faces.count == 0


def test_geo309_grid_with_one_reversed_interior_quad() -> None:
    # Quad 12 of a 5x5 grid is interior: 4 edges, each shared with a correctly wound quad.
    pts, counts, fvi = grid(5)
    faces = fvi.reshape(-1, 4).copy()
    faces[12] = faces[12][::-1]
    c = checked(record(pts, counts, faces.ravel()))
    assert c.winding_flips.count == 4
    assert c.nonmanifold_vertices.count == 0


FAN_PTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (-1, 1, 0)]


def test_geo309_open_fan_of_triangles_is_manifold() -> None:
    # Three triangles around boundary point 0: one open fan.
    c = checked(record(FAN_PTS, [3, 3, 3], [0, 1, 2, 0, 2, 3, 0, 3, 4]))
    assert c.nonmanifold_vertices.count == 0


def test_geo309_triangle_stored_as_quad_with_repeated_corner() -> None:
    # The middle triangle (0, 2, 3) written as the quad (0, 2, 2, 3), as some exporters
    # write triangles in quad meshes. Its area is the triangle's (0.5), so it is not a
    # zero-area face; the surface is the same open fan as above.
    c = checked(record(FAN_PTS, [3, 4, 3], [0, 1, 2, 0, 2, 2, 3, 0, 3, 4]))
    assert c.zero_area.count == 0
    assert c.nonmanifold_vertices.count == 0


def test_geo309_through_lint(lint_text) -> None:
    text = stage(usda_mesh(RANDOM_PTS[:5], [3, 3], [0, 1, 2, 0, 3, 4]))
    f = geo_finding(lint_text(text), "GEO309")
    assert f.location.prim == "/W/M"
    assert f.data["nonmanifold_vertices"]["count"] == 1


# --------------------------------------------------------------------------------------------
# 12. GEO310: unused points


def test_geo310_unused_points() -> None:
    pts, counts, fvi, normals = cube()
    extra = np.vstack([pts, [(5, 5, 5), (6, 6, 6), (7, 7, 7)]])
    c = checked(record(extra, counts, fvi, normals))
    assert c.unused_points.count == 3
    assert c.unused_points.first == (8, 9, 10)
    assert c.unused_points.total == 11


def test_geo310_unused_point_in_the_middle() -> None:
    # Point 2 of four is skipped by the only face.
    c = checked(record(TRI_PTS, [3], [0, 1, 3]))
    assert c.unused_points.count == 1
    assert c.unused_points.first == (2,)


def test_geo310_through_lint(lint_text) -> None:
    result = lint_text(stage(usda_mesh(TRI_PTS, [3], [0, 1, 3])))
    f = geo_finding(result, "GEO310")
    assert f.data["count"] == 1
    assert f.data["first_indices"] == [2]


# --------------------------------------------------------------------------------------------
# 13. numerics far from the origin


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("triangles", [False, True])
def test_cube_far_from_origin(dtype: type, triangles: bool) -> None:
    # 1e6 and 1e6 + 1 are exact in float32 (spacing 0.0625 there).
    pts, counts, fvi, normals = cube(triangles)
    far = (pts + 1e6).astype(dtype)
    assert np.array_equal(far.astype(np.float64) - 1e6, pts)
    assert_clean(checked(record(far, counts, fvi, normals)))


@pytest.mark.parametrize("triangles", [False, True])
def test_tiny_grid_far_from_origin(triangles: bool) -> None:
    pts, counts, fvi = grid(20, cell=1e-3, origin=(1e6, -1e6, 1e6), triangles=triangles)
    c = checked(record(pts, counts, fvi, flat_grid_normals(fvi.shape[0])))
    assert_clean(c)


def test_tiny_smooth_sphere_far_from_origin() -> None:
    pts, counts, fvi = uv_sphere()
    normals = sphere_normals(pts)
    far = pts * 1e-3 + 1e6
    assert_clean(checked(record(far, counts, fvi, normals, "vertex")))


# --------------------------------------------------------------------------------------------
# 14. cross-check with pymeshlab


def _pymeshlab_measures(pts: Floats, tris: Ints) -> dict:
    pymeshlab = pytest.importorskip("pymeshlab")
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(pts, dtype=np.float64),
                               face_matrix=np.asarray(tris, dtype=np.int32)))  # fmt: skip
    return ms.get_topological_measures()


def test_pymeshlab_definitions_on_tiny_examples() -> None:
    # What pymeshlab (MeshLab's "Compute Topological Measures", VCG's CountNonManifold*FF)
    # reports, found on these tiny meshes:
    # - one edge with 3, 4 or 5 faces: 1 non-manifold edge and 0 non-manifold vertices
    #   (like ours: the points of a non-manifold edge are that edge's finding);
    # - a bow-tie, two closed tetrahedra at a point, a tetrahedron touching an open fan:
    #   1 non-manifold vertex each (like ours);
    # - but "non_two_manifold_edges" is not a count of distinct edges once there are more:
    #   two fins sharing a triangle give 6, two separate 4-face fins give 8 (the walk around
    #   each edge's ring of faces over-counts); only "is there one" and
    #   "incident_faces_on_non_two_manifold_edges" (the faces touching such edges) match a
    #   plain count;
    # - it ignores winding (face-face adjacency has no direction), where we report the
    #   points of inconsistently wound edges as winding flips, not as non-manifold vertices.
    def m(faces: list[tuple[int, ...]], n: int = 16) -> tuple[int, int]:
        d = _pymeshlab_measures(RANDOM_PTS[:n], ints(faces))
        return d["non_two_manifold_edges"], d["non_two_manifold_vertices"]

    def fin(o: int, k: int = 3) -> list[tuple[int, ...]]:
        return [(o, o + 1, o + 2 + j) if j % 2 else (o + 1, o, o + 2 + j) for j in range(k)]

    # pymeshlab's edge count is not even stable from run to run (a single 3-face fin has been
    # seen as 1 and as 3), so only "there is one" is asserted for edges.
    for faces in (fin(0), fin(0, 4), fin(0, 5)):
        edges, vertices = m(faces)
        assert edges >= 1
        assert vertices == 0
    assert m([(0, 1, 2), (0, 3, 4)]) == (0, 1)
    assert m(tetra(0, (1, 2, 3)) + tetra(0, (4, 5, 6))) == (0, 1)
    assert m([*tetra(0, (1, 2, 3)), (0, 4, 5), (0, 5, 6)]) == (0, 1)
    # The over-counts: more than the 2 distinct edges there are
    assert m([(0, 1, 2), (1, 0, 3), (0, 1, 4), (2, 1, 5), (1, 2, 6)])[0] >= 2
    assert m(fin(0, 4) + fin(6, 4))[0] >= 2
    # ours on the same meshes: the number of distinct edges with 3+ faces
    two = [(0, 1, 2), (1, 0, 3), (0, 1, 4), (2, 1, 5), (1, 2, 6)]
    c = checked(record(RANDOM_PTS[:7], [3] * 5, [p for f in two for p in f]))
    assert c.nonmanifold_edges.count == 2
    assert set(c.nonmanifold_edges.first) == {(0, 1), (1, 2)}
    faces = fin(0, 4) + fin(6, 4)
    c = checked(record(RANDOM_PTS[:12], [3] * 8, [p for f in faces for p in f]))
    assert c.nonmanifold_edges.count == 2
    assert set(c.nonmanifold_edges.first) == {(0, 1), (6, 7)}


def _faces_of(tris: Ints) -> list[set[int]]:
    return [set(map(int, t)) for t in tris]


def _glued_grid(rng: np.random.Generator) -> tuple[Floats, Ints]:
    """A 4x4 triangulated grid with a few points glued together (bow-ties, closed fans
    meeting, doubled edges) and a few fins (extra triangles on existing edges)."""
    pts, _, fvi = grid(4, triangles=True)
    tris = fvi.reshape(-1, 3).astype(np.int64)
    for _ in range(int(rng.integers(1, 4))):
        faces = _faces_of(tris)
        for _attempt in range(20):
            a, b = (int(x) for x in rng.choice(pts.shape[0], 2, replace=False))
            if not any(a in f and b in f for f in faces):  # no face would collapse
                tris[tris == b] = a
                break
    for _ in range(int(rng.integers(0, 3))):
        t = tris[int(rng.integers(tris.shape[0]))]
        e = int(rng.integers(3))
        a, b = int(t[e]), int(t[(e + 1) % 3])
        c = int(rng.choice([p for p in range(pts.shape[0]) if p not in (a, b)]))
        tris = np.vstack([tris, [b, a, c] if rng.random() < 0.5 else [a, b, c]])
    return pts, tris.astype(np.int32)


def _random_triangles(rng: np.random.Generator) -> tuple[Floats, Ints]:
    """3..9 distinct triangles over 7 points, each wound at random."""
    n = 7
    triples = list(itertools.combinations(range(n), 3))
    pick = rng.choice(len(triples), int(rng.integers(3, 10)), replace=False)
    tris = [list(triples[int(i)]) for i in pick]
    for t in tris:
        if rng.random() < 0.5:
            t.reverse()
    return rng.random((n, 3)), ints(tris)


def _edge(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)


def _faces_on(tris: Ints, edges: set[tuple[int, int]]) -> int:
    return sum(any(_edge(int(t[i]), int(t[(i + 1) % 3])) in edges for i in range(3)) for t in tris)


@pytest.mark.parametrize("make", [_glued_grid, _random_triangles])
def test_nonmanifold_counts_agree_with_pymeshlab(
    make: Callable[[np.random.Generator], tuple[Floats, Ints]],
) -> None:
    rng = np.random.default_rng(2024)
    compared_vertices = nonzero_vertices = nonzero_edges = 0
    for _ in range(80):
        pts, tris = make(rng)
        ours = checked(record(pts, np.full(tris.shape[0], 3), tris.ravel()))
        theirs = _pymeshlab_measures(pts, tris)
        # Non-manifold edges. The count against a plain Python count of the faces on each
        # edge; against pymeshlab only whether there are any (its count over-counts, see
        # above) and, when ours lists them all, how many faces touch them.
        by_edge = Counter(_edge(int(t[i]), int(t[(i + 1) % 3])) for t in tris for i in range(3))
        plain = {e for e, n in by_edge.items() if n > 2}
        e = ours.nonmanifold_edges
        assert e.count == len(plain), tris.tolist()
        assert set(e.first) <= plain
        assert e.total == len(by_edge)
        assert (e.count > 0) == (theirs["non_two_manifold_edges"] > 0), tris.tolist()
        if e.count == len(e.first):
            on_ours = _faces_on(tris, set(e.first))
            assert on_ours == theirs["incident_faces_on_non_two_manifold_edges"], tris.tolist()
        nonzero_edges += e.count > 0
        # Non-manifold vertices: pymeshlab ignores winding and skips the points of
        # non-manifold edges; compare where neither applies.
        if e.count == 0 and ours.winding_flips.count == 0:
            got = ours.nonmanifold_vertices.count
            assert got == theirs["non_two_manifold_vertices"], tris.tolist()
            compared_vertices += 1
            nonzero_vertices += got > 0
    # The comparisons were not vacuous.
    assert compared_vertices >= 10
    assert nonzero_vertices >= 5
    assert nonzero_edges >= 10


# --------------------------------------------------------------------------------------------
# 15. a big mesh


def test_big_grid_completes_clean() -> None:
    # 317 x 317 quads as triangles: 200,978 faces, 102,400 points.
    pts, counts, fvi = grid(317, triangles=True)
    c = checked(record(pts, counts, fvi, flat_grid_normals(fvi.shape[0])))
    assert_clean(c)
    assert c.flipped_faces.total == 200_978


def test_big_grid_over_a_million_corners_finds_the_planted_defects() -> None:
    # 600 x 600 quads as triangles: 720,000 faces, 2,160,000 corners (over 2^20, so the
    # normals and edges are processed in several runs): one inward face in the last run, a
    # long normal and a zero one far apart.
    pts, counts, fvi = grid(600, triangles=True)
    normals = flat_grid_normals(fvi.shape[0])
    normals[3 * 700_000 : 3 * 700_001] *= -1.0
    normals[1_500_000] = 0.0
    normals[2_000_000] *= 2.0
    c = checked(record(pts, counts, fvi, normals))
    assert c.flipped_faces.count == 1
    assert c.flipped_faces.first == (700_000,)
    assert c.normals_zero.first == (1_500_000,)
    assert c.normals_not_unit.first == (2_000_000,)
    assert c.normals_zero.count == 1
    assert c.normals_not_unit.count == 1
    assert c.nonmanifold_vertices.count == 0
    assert c.winding_flips.count == 0


# --------------------------------------------------------------------------------------------
# 16. runs and layouts: the same facts however the work is cut


_TINY_RUNS = {
    "_CHUNK": 7,
    "_NORMALS_CHUNK": 5,
    "_FACE_CHUNK": 3,
    "_LINK_CHUNK": 4,
    "_WALK_CHUNK": 2,
    "_KEY_CHUNK": 6,
    "_THREAD_MIN_CORNERS": 0,
}
"""The driver's run sizes, tiny, and every mesh threaded (the meshes here are small enough to
be checked on one thread at the driver's own sizes: both ways are compared)."""


def _facts(c: MeshChecks) -> dict[str, object]:
    return {f.name: getattr(c, f.name) for f in dataclasses.fields(c) if f.name != "mesh"}


def _face_varying_normals(pts: Floats, counts: Ints, fvi: Ints, rng: np.random.Generator) -> Floats:
    """Each face's Newell normal at its corners, a few faces reversed, one normal long and
    one zero: something for every normals fact to find."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.zeros((fvi.shape[0], 3))
    for s, k in zip(starts, counts, strict=True):
        ring = pts[fvi[s : s + k]]
        nrm = np.cross(ring, np.roll(ring, -1, axis=0)).sum(axis=0)
        length = np.linalg.norm(nrm)
        out[s : s + k] = nrm / length if length > 0 else (0.0, 0.0, 1.0)
    for f in rng.choice(counts.shape[0], 2, replace=False):
        out[starts[f] : starts[f] + counts[f]] *= -1.0
    out[int(rng.integers(fvi.shape[0]))] *= 3.0
    out[int(rng.integers(fvi.shape[0]))] = 0.0
    return out


def _mixed_grid(rng: np.random.Generator) -> tuple[Floats, Ints, Ints]:
    """A quad grid with some quads split into two triangles (faces of unequal size), a few
    points glued together and one quad reversed."""
    pts, _, fvi = grid(5)
    quads = fvi.reshape(-1, 4).astype(np.int64)
    faces: list[list[int]] = []
    for q in quads:
        if rng.random() < 0.4:
            faces += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
        else:
            faces.append(list(q))
    faces[int(rng.integers(len(faces)))].reverse()
    flat = np.concatenate([np.asarray(f) for f in faces])
    a, b = (int(x) for x in rng.choice(pts.shape[0], 2, replace=False))
    if not any(a in f and b in f for f in faces):
        flat[flat == b] = a
    return pts, ints([len(f) for f in faces]), ints(flat)


@pytest.mark.parametrize("argsort", [False, True], ids=["packed-keys", "argsort"])
def test_facts_do_not_depend_on_runs_or_key_packing(
    monkeypatch: pytest.MonkeyPatch, argsort: bool
) -> None:
    """Every fact, counted over runs of a few elements (so that edge pairs, runs of three,
    fans and face blocks straddle run boundaries), and with the argsort path in place of the
    packed keys, equals the fact computed in one run. The one-run facts are those the tests
    above check by hand and against pymeshlab."""
    import usdlight.scene.mesh_checks.driver as mc
    import usdlight.scene.mesh_checks.topology as topology

    rng = np.random.default_rng(7)
    meshes: list[tuple[Floats, Ints, Ints]] = []
    for _ in range(25):
        pts, tris = _glued_grid(rng)
        meshes.append((pts, np.full(tris.shape[0], 3, dtype=np.int32), tris.ravel()))
        pts, tris = _random_triangles(rng)
        meshes.append((pts, np.full(tris.shape[0], 3, dtype=np.int32), tris.ravel()))
        meshes.append(_mixed_grid(rng))
    expected = []
    for pts, counts, fvi in meshes:
        normals = _face_varying_normals(pts, counts, fvi, rng)
        for orientation in ("rightHanded", "leftHanded"):
            mesh = record(pts, counts, fvi, normals, orientation=orientation)
            expected.append((mesh, _facts(checked(mesh))))
    found = sum(bool(f["nonmanifold_vertices"]) for _, f in expected)
    assert found >= 5  # the pinched points the glued grids make are among them
    assert sum(bool(f["winding_flips"]) for _, f in expected) >= 5
    assert sum(bool(f["flipped_faces"]) for _, f in expected) >= 50
    for name, value in _TINY_RUNS.items():
        monkeypatch.setattr(mc, name, value)
    if argsort:
        monkeypatch.setattr(topology, "_KEY_BITS", 1)
    for mesh, facts in expected:
        got = _facts(checked(mesh))
        # The worst unit-length error is found from squared lengths in a run whose normals
        # are all unit, from lengths otherwise: the two agree to a float32 rounding.
        assert got.pop("max_unit_error") == pytest.approx(facts["max_unit_error"], abs=1.2e-7)
        assert got == {k: v for k, v in facts.items() if k != "max_unit_error"}, (
            mesh.face_vertex_indices.tolist()
        )
