"""Issue 16's scale extremes: float32 positions 1e7 units from the origin, and a
metersPerUnit of 1e-9 and of 1e9.

Over the mesh checks (`check_mesh`), the face normals (`usdlight.scene.geometry`), the
shading model and the light normalizer, and a whole lint through a stage. The facts:

* float32 points 1e7 from the origin are spaced by 1 (2^23 < 1e7 < 2^24): what a file can
  hold there is points on that grid. Differences of nearby float32 numbers are exact
  (Sterbenz), and every computation here is relative to a face's first corner, so a mesh
  of grid points gives the same facts at 1e7 as at the origin, exactly;
* usdlight's decisions are free of scale (every mesh tolerance is relative to the face's
  own size, light singularity to the rows' lengths), and the lights that are not
  normalized deliver `L r²/max(d², r²)`, unchanged when every length is scaled by s: a
  stage authored in nanometres (metersPerUnit 1e-9, sizes 1e9) or in gigametres (1e9,
  sizes 1e-9) lints and shades as the same stage in metres does.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from extremes_support import (
    ROUND,
    assert_light,
    examples,
    log_uniform,
    point,
    raw_light,
    shade_points,
    unit_vectors,
)
from hypothesis import given
from hypothesis import strategies as st

from usdlight.findings import StageResult
from usdlight.scene.geometry import face_normals
from usdlight.scene.lights import Falloff, normalize_light
from usdlight.scene.mesh_checks import MeshChecks, check_mesh
from usdlight.scene.model import MeshRecord, PrimvarData, Scene
from usdlight.scene.serialize import scene_to_dict

pytestmark = pytest.mark.filterwarnings("error")

N = 5
"""Grid cells per side of the test meshes."""


def terrain(
    heights: list[int], flips: set[int], offset: tuple[int, int, int], dtype: Any
) -> MeshRecord:
    """An N x N grid of triangles on integer points (x, y, height) moved by `offset`,
    faceVarying normals from the float64 face normals at the origin, negated on the faces
    in `flips` (GEO304's flipped faces)."""
    i, j = np.meshgrid(np.arange(N + 1), np.arange(N + 1))
    h = np.asarray(heights, dtype=np.float64).reshape(N + 1, N + 1)
    local = np.stack([i.ravel(), j.ravel(), h.ravel()], axis=1).astype(np.float64)
    ci, cj = np.meshgrid(np.arange(N), np.arange(N))
    ci, cj = ci.ravel(), cj.ravel()
    w = N + 1
    a, b, c, d = cj * w + ci, cj * w + ci + 1, (cj + 1) * w + ci + 1, (cj + 1) * w + ci
    fvi = np.stack([a, b, c, a, c, d], axis=1).ravel().astype(np.int32)
    counts = np.full(2 * N * N, 3, dtype=np.int32)
    normals, _ = face_normals(local, counts, fvi)
    sign = np.where(np.isin(np.arange(counts.size), list(flips)), -1.0, 1.0)
    corner_normals = np.repeat(normals * sign[:, None], 3, axis=0)
    corner_normals[np.all(corner_normals == 0.0, axis=1)] = (0.0, 0.0, 1.0)
    return MeshRecord(
        path="/W/Terrain",
        layer="test.usda",
        points=(local + np.asarray(offset, dtype=np.float64)).astype(dtype),
        face_vertex_counts=counts,
        face_vertex_indices=fvi,
        world_matrix=np.eye(4),
        subdivision_scheme="none",
        normals=PrimvarData(
            values=corner_normals.astype(np.float32),
            interpolation="faceVarying",
            name="primvars:normals",
            type_name="normal3f[]",
        ),
    )


def facts(c: MeshChecks) -> tuple[Any, ...]:
    """Every GEO fact of `c` that geometry decides, comparable across meshes."""
    return (
        c.zero_area,
        c.flipped_faces,
        c.smoothing_outliers,
        c.folded_slivers,
        c.nonmanifold_edges,
        c.winding_flips,
        c.normals_not_unit,
        c.normals_zero,
    )


def checked(mesh: MeshRecord) -> MeshChecks:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return check_mesh(mesh)


heights = st.lists(st.integers(0, 3), min_size=(N + 1) ** 2, max_size=(N + 1) ** 2)
offsets = st.tuples(*[st.integers(-(10**7), 10**7)] * 3)


# --- float32 positions 1e7 units from the origin ---------------------------------------------


@examples(60)
@given(h=heights, flips=st.sets(st.integers(0, 2 * N * N - 1), max_size=6), offset=offsets)
def test_float32_positions_1e7_from_the_origin_mesh_checks(
    h: list[int], flips: set[int], offset: tuple[int, int, int]
) -> None:
    """A float32 mesh on integer points up to 1e7 from the origin has exactly the facts of
    the same mesh at the origin (flipped faces, zero-area faces, smoothing outliers, folds,
    non-manifold and winding edges): its differences are exact (module docstring). The
    flipped faces are the ones whose normals were negated, less those the terrain's own
    geometry makes unjudgeable."""
    here = checked(terrain(h, flips, (0, 0, 0), np.float32))
    far = checked(terrain(h, flips, offset, np.float32))
    assert facts(far) == facts(here)
    assert set(far.flipped_faces.first) <= flips


@examples(60)
@given(h=heights, offset=offsets)
def test_float32_positions_1e7_from_the_origin_face_normals(
    h: list[int], offset: tuple[int, int, int]
) -> None:
    """`geometry.face_normals` of float32 points at 1e7 equals the same faces' normals and
    areas at the origin, to the last bit (the Newell sums run relative to each face's
    first corner, in float64, on exact differences)."""
    mesh = terrain(h, set(), offset, np.float32)
    origin = terrain(h, set(), (0, 0, 0), np.float32)
    n_far, a_far = face_normals(mesh.points, mesh.face_vertex_counts, mesh.face_vertex_indices)
    n_here, a_here = face_normals(
        origin.points, origin.face_vertex_counts, origin.face_vertex_indices
    )
    assert np.array_equal(n_far, n_here)
    assert np.array_equal(a_far, a_here)


@examples(60)
@given(
    offset=offsets,
    jitter=st.lists(st.floats(-0.5, 0.5), min_size=3 * (N + 1) ** 2, max_size=3 * (N + 1) ** 2),
)
def test_float32_positions_1e7_from_the_origin_off_the_grid(
    offset: tuple[int, int, int], jitter: list[float]
) -> None:
    """Points authored off float32's grid at 1e7 (a unit grid plus up to half a unit of
    noise) are rounded by the file itself; the checks then judge the rounded points: no
    numpy warning, every count within its total, and each face normal the float64 normal of
    the same float32 points (to 8 · 2^-53)."""
    mesh = terrain([0] * (N + 1) ** 2, set(), offset, np.float64)
    pts = (mesh.points + np.asarray(jitter).reshape(-1, 3)).astype(np.float32)
    mesh = MeshRecord(
        path=mesh.path,
        layer=mesh.layer,
        points=pts,
        face_vertex_counts=mesh.face_vertex_counts,
        face_vertex_indices=mesh.face_vertex_indices,
        world_matrix=mesh.world_matrix,
        subdivision_scheme="none",
        normals=mesh.normals,
    )
    c = checked(mesh)
    for e in facts(c)[:4]:
        assert 0 <= e.count <= e.total
    got, _ = face_normals(pts, mesh.face_vertex_counts, mesh.face_vertex_indices)
    local = pts.astype(np.float64) - np.asarray(offset, dtype=np.float64)  # exact: Sterbenz
    exact, _ = face_normals(local, mesh.face_vertex_counts, mesh.face_vertex_indices)
    assert np.max(np.abs(got - exact)) <= 8 * ROUND


@examples(100)
@given(
    offset=offsets,
    x=st.tuples(*[st.integers(-8, 8)] * 3),
    normal=unit_vectors(min_z=0.0),
    light=st.tuples(*[st.integers(-8, 8)] * 3),
)
def test_float32_positions_1e7_from_the_origin_model(
    offset: tuple[int, int, int],
    x: tuple[int, int, int],
    normal: tuple[float, float, float],
    light: tuple[int, int, int],
) -> None:
    """Shading float32 points at 1e7 (the eye and a point light nearby, all on float32's
    grid there) gives the colours of the same scene at the origin, to 16 · 2^-53 relative:
    the model subtracts positions in float64, exactly for these."""
    o = np.asarray(offset, dtype=np.float64)
    xs = np.asarray(x, dtype=np.float64)
    lp = np.asarray(light, dtype=np.float64) + np.array([0.0, 0.0, 20.0])
    eye = np.array([3.0, -2.0, 30.0])
    kw = {"kd": (0.5, 0.5, 0.5), "ks": (0.5, 0.5, 0.5), "p": 40.0, "p_blinn": 160.0}
    far32 = (o + xs).astype(np.float32)
    far = shade_points([far32], [normal], o + eye, [point(o + lp, (400.0,) * 3)], **kw)
    here = shade_points([xs], [normal], eye, [point(lp, (400.0,) * 3)], **kw)
    assert_light(far)
    np.testing.assert_allclose(far, here, rtol=16 * ROUND, atol=0.0)


# --- metersPerUnit 1e-9 and 1e9 ----------------------------------------------------------------


def _stage(mpu: float, s: float) -> str:
    """A stage of metersPerUnit `mpu` whose sizes are s times those of a 1 m stage: a cube
    of side 2, a sphere light of radius 0.25 under a scale of s (a rig in metres referenced
    into the stage), 3 above it."""
    corners = [(x * s, y * s, z * s) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    points = ", ".join(f"({x!r}, {y!r}, {z!r})" for x, y, z in corners)
    indices = "0, 1, 3, 2, 4, 6, 7, 5, 0, 4, 5, 1, 2, 3, 7, 6, 0, 2, 6, 4, 1, 5, 7, 3"
    return f"""#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = {mpu!r}
    upAxis = "Y"
)
def Xform "World"
{{
    def Mesh "Box"
    {{
        int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]
        int[] faceVertexIndices = [{indices}]
        point3f[] points = [{points}]
        uniform token subdivisionScheme = "none"
        float3[] extent = [({-s!r}, {-s!r}, {-s!r}), ({s!r}, {s!r}, {s!r})]
    }}
    def SphereLight "Bulb" (
        prepend apiSchemas = ["ShapingAPI"]
    )
    {{
        float inputs:radius = 0.25
        float inputs:intensity = 10
        float inputs:shaping:cone:angle = 60
        double3 xformOp:translate = (0, {3.0 * s!r}, 0)
        float3 xformOp:scale = ({s!r}, {s!r}, {s!r})
        float3 xformOp:rotateXYZ = (-90, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ", "xformOp:scale"]
    }}
}}
"""


def _codes(result: StageResult) -> list[tuple[str, str | None]]:
    return sorted((f.code, f.location.prim) for f in result.findings)


@pytest.mark.parametrize("mpu", [1e-9, 1e9])
def test_meters_per_unit_1e_9_and_1e9_lint(
    lint_text: Callable[..., StageResult], make_scene: Callable[..., Scene], mpu: float
) -> None:
    """The stage in nanometres (metersPerUnit 1e-9, every size 1e9) and in gigametres (1e9,
    sizes 1e-9) lints to the same findings as in metres (none about scale, no INT000, the
    light not singular), normalizes with metersPerUnit kept exactly, and its light is the
    metre stage's scaled: radius 0.25 s, c_src = L r² s², the same colour arriving at the
    box's top face (4 times the radius away, in either unit)."""
    s = 1.0 / mpu
    metres = _codes(lint_text(_stage(1.0, 1.0)))
    scaled = _codes(lint_text(_stage(mpu, s)))
    assert scaled == metres
    assert "INT000" not in {c for c, _ in scaled}
    scene = make_scene(_stage(mpu, s))
    doc = scene_to_dict(scene)
    assert doc["meters_per_unit"] == mpu
    (raw,) = scene.lights
    n = normalize_light(raw)
    assert not n.singular
    (light,) = n.lights
    assert light.falloff is not None
    r = 0.25 * s
    assert light.falloff.d2_min == pytest.approx(r * r, rel=1e-6)
    (m_raw,) = make_scene(_stage(1.0, 1.0)).lights
    (m_light,) = normalize_light(m_raw).lights
    assert m_light.falloff is not None
    d, dm = 2.0 * s, 2.0
    here = max(light.color) / max(d * d, light.falloff.d2_min)
    there = max(m_light.color) / max(dm * dm, m_light.falloff.d2_min)
    assert here == pytest.approx(there, rel=1e-6)  # float32-authored scale and radius


@examples(100)
@given(
    s=st.one_of(st.sampled_from([1e-9, 1e9]), log_uniform(1e-9, 1e9)),
    normal=unit_vectors(min_z=0.0),
    radius=log_uniform(1e-3, 1.0),
    kind=st.sampled_from(["sphere", "disk"]),
)
def test_meters_per_unit_1e_9_and_1e9_model(
    s: float, normal: tuple[float, float, float], radius: float, kind: str
) -> None:
    """Every length scaled by s (1e-9 to 1e9: shading points, the eye, the light's position
    and radius) shades the same colours, to 16 · 2^-53 relative: the normalized sphere and
    disk lights (normalize off) deliver `L r²/max(d², r²)` and `L r²/(d² + r²)`, both free
    of scale, and every direction is a ratio of lengths."""
    authored = {"inputs:radius": radius, "inputs:intensity": 5.0}
    shaped = kind == "disk"

    def colour(k: float) -> np.ndarray:
        m = np.diag([k, k, k, 1.0])
        m[3, :3] = (0.3 * k, 2.0 * k, -0.1 * k)
        n = normalize_light(raw_light("DiskLight" if shaped else "SphereLight", authored, m))
        assert n.dropped is None
        x = np.array([[0.1, 0.0, 0.2], [-0.4, 0.1, 0.0]]) * k
        return shade_points(
            x,
            [normal, normal],
            np.array([0.0, 1.0, 5.0]) * k,
            n.lights,
            kd=(0.5, 0.5, 0.5),
            ks=(0.5, 0.5, 0.5),
            p=30.0,
            p_blinn=120.0,
        )

    here, scaled = colour(1.0), colour(s)
    assert_light(scaled)
    np.testing.assert_allclose(scaled, here, rtol=16 * ROUND * 30, atol=1e-300)


def test_meters_per_unit_1e_9_and_1e9_falloff_floor() -> None:
    """A point light with a falloff floor (d2_min) in a stage in nanometres: the floor is a
    squared length, 1e18 times the metre one, and the light arrives unchanged (by hand:
    c_src / max(d², r²) = 4 / 4 at d = 2, r = 0.5, in metres)."""
    for s in (1e-9, 1.0, 1e9):
        got = shade_points(
            [(0.0, 0.0, 0.0)],
            [(0.0, 0.0, 1.0)],
            (0.0, 0.0, 5.0 * s),
            [point((0.0, 0.0, 2.0 * s), (4.0 * s * s,) * 3, Falloff(0.0, 0.25 * s * s))],
            kd=(1.0, 1.0, 1.0),
        )
        assert math.isclose(float(got[0, 0]), 1.0, rel_tol=4 * ROUND)
