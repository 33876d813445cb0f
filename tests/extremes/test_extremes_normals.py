"""Issue 16's first extreme: normals of length 1 ± 1e-7, near zero, and non-finite.

Over the shading model (`usdlight.shading.model.shade`), the mesh checks
(`usdlight.scene.mesh_checks`), the face normals (`usdlight.scene.geometry`) and the one
unit-vector helper (`usdlight.vectors`); and the float32 normal path (authored `normal3f`
normals against float64 ones) within `extremes_support.F32_NORMAL_ERROR` times the stated
Lipschitz bound. Bounds are derived in `extremes_support` and in each docstring.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from extremes_support import (
    F32_NORMAL_ERROR,
    ROUND,
    assert_light,
    directional,
    examples,
    log_uniform,
    normal_lipschitz,
    point,
    shade_points,
    unit_vectors,
)
from hypothesis import assume, given
from hypothesis import strategies as st

from usdlight.scene.geometry import face_normals
from usdlight.scene.mesh_checks import MeshChecks, check_mesh
from usdlight.scene.mesh_checks.facts import normal_lengths
from usdlight.scene.model import MeshRecord, PrimvarData
from usdlight.shading.model import specular_normalization
from usdlight.tolerances import NORMAL_MIN_LENGTH, NORMAL_ZERO_LENGTH
from usdlight.vectors import unit_rows

pytestmark = pytest.mark.filterwarnings("error")

EYE = (0.3, -0.2, 4.0)
LIT = {"kd": (0.6, 0.5, 0.4), "ks": (0.3, 0.3, 0.3), "p": 20.0, "p_blinn": 80.0}
"""A glossy material: k_d 0.6 at most, k_s 0.3, p 20 (k_s' = 0.3 · 11 = 3.3)."""
AMBIENT = (0.1, 0.2, 0.3)
EMISSION = (0.01, 0.02, 0.03)


def grid_mesh(normals: np.ndarray, n: int = 4) -> MeshRecord:
    """An n x n grid of triangles in z = 0 (+z up), float32, with faceVarying `normals`
    ((6 n², 3), one per corner)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    pts = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], axis=1).astype(np.float32)
    ci, cj = np.meshgrid(np.arange(n), np.arange(n))
    ci, cj = ci.ravel(), cj.ravel()
    w = n + 1
    a, b, c, d = cj * w + ci, cj * w + ci + 1, (cj + 1) * w + ci + 1, (cj + 1) * w + ci
    fvi = np.stack([a, b, c, a, c, d], axis=1).ravel().astype(np.int32)
    return MeshRecord(
        path="/W/Grid",
        layer="test.usda",
        points=pts,
        face_vertex_counts=np.full(2 * n * n, 3, dtype=np.int32),
        face_vertex_indices=fvi,
        world_matrix=np.eye(4),
        subdivision_scheme="none",
        normals=PrimvarData(
            values=np.asarray(normals, dtype=np.float32).reshape(-1, 3),
            interpolation="faceVarying",
            name="primvars:normals",
            type_name="normal3f[]",
        ),
    )


def checked(mesh: MeshRecord) -> MeshChecks:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return check_mesh(mesh)


N_CORNERS = 6 * 4 * 4
F32_SQUARE_MIN = math.sqrt(float(np.finfo(np.float32).tiny))
"""The shortest float32 vector whose squared length is a normal float32 (1.08e-19)."""


# --- normals of length 1 ± 1e-7 --------------------------------------------------------------


@examples(150)
@given(
    normal=unit_vectors(),
    toward=unit_vectors(),
    eps=st.floats(-1e-7, 1e-7),
    spec=st.sampled_from(["phong", "blinn"]),
)
def test_normals_length_1_pm_1e7_model(
    normal: tuple[float, float, float], toward: tuple[float, float, float], eps: float, spec: str
) -> None:
    """A normal of length 1 ± 1e-7 shades as its direction does: normalizing moves it by a
    few roundings (|dn| <= 8 · 2^-53), so the colour moves by at most
    `normal_lipschitz · 8 · 2^-53` plus the rounding of the colour itself (16 · 2^-53 of it)."""
    n = np.asarray(normal)
    lights = [directional(toward, (2.0, 1.0, 0.5)), point((0.5, 1.0, 2.0), (1.0, 1.0, 1.0))]
    assume(abs(float(n @ np.asarray(toward))) > 1e-9)  # away from the n·l = 0 cut
    kw = dict(LIT, emission=EMISSION, specular=spec)
    exact = shade_points([(0.0, 0.0, 0.0)], [n], EYE, lights, AMBIENT, **kw)
    off = shade_points([(0.0, 0.0, 0.0)], [n * (1.0 + eps)], EYE, lights, AMBIENT, **kw)
    assert_light(off)
    ks_n = 0.3 * float(specular_normalization(LIT["p"] if spec == "phong" else 80.0, spec))
    p = LIT["p"] if spec == "phong" else 80.0
    # the point light is 2.3 away at least: its colour at the point is below 1 / 1.5²
    bound = normal_lipschitz([(2.0, 1.0, 0.5), (1.0, 1.0, 1.0)], 0.6, ks_n, p) * 8 * ROUND
    assert np.max(np.abs(off - exact)) <= bound + 16 * ROUND * float(np.max(exact))


@examples(60)
@given(eps=st.floats(-1e-7, 1e-7), tilt=st.floats(0.0, 0.5))
def test_normals_length_1_pm_1e7_mesh_checks(eps: float, tilt: float) -> None:
    """Authored float32 normals of length 1 ± 1e-7 are unit for GEO301 (1e-7, with float32's
    own 1.2e-7 spacing above 1, is far inside NORMAL_UNIT_TOLERANCE = 1e-3): no GEO301 or
    GEO302 fact, and the same flipped faces and smoothing outliers as the exact unit
    normals (none: every normal is within 30° of +z, the grid's face normal)."""
    direction = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    exact = checked(grid_mesh(np.tile(direction, (N_CORNERS, 1))))
    scaled = checked(grid_mesh(np.tile(direction * (1.0 + eps), (N_CORNERS, 1))))
    for c in (exact, scaled):
        assert c.normals_not_unit.count == 0
        assert c.normals_zero.count == 0
        assert c.normals_nonfinite.count == 0
        assert c.flipped_faces.count == 0
        assert c.smoothing_outliers.count == 0
    # float32 length of a float32 vector: within its own rounding of the exact 1 + eps
    assert scaled.max_unit_error <= abs(eps) + 2.0**-22


@examples(100)
@given(normal=unit_vectors(), eps=st.floats(-1e-7, 1e-7))
def test_normals_length_1_pm_1e7_vectors(normal: tuple[float, float, float], eps: float) -> None:
    """`unit_rows` returns the exact direction of a vector of length 1 ± 1e-7, to the
    rounding of one division per component (|du| <= 2 · 2^-53 each), and its length to
    two roundings."""
    n = np.asarray([normal])
    unit, length, ok = unit_rows(n * (1.0 + eps))
    assert ok.tolist() == [True]
    assert np.max(np.abs(unit - n)) <= 4 * ROUND
    assert abs(float(length[0]) - (1.0 + eps)) <= 4 * ROUND


# --- normals near zero -----------------------------------------------------------------------


@examples(120)
@given(normal=unit_vectors(), toward=unit_vectors(min_z=0.1), length=log_uniform(1e-320, 1e3))
def test_normals_near_zero_model(
    normal: tuple[float, float, float], toward: tuple[float, float, float], length: float
) -> None:
    """A normal shorter than NORMAL_MIN_LENGTH (1e-12) receives no light: exactly emission
    plus c_a k_a. A longer one, however short, is its direction: the colour is that of the
    unit normal to `normal_lipschitz · 8 · 2^-53` (the lengths between, down to 1e-320, are
    a subnormal's worth of bits only below 1e-308, where the guard already cuts)."""
    n = np.asarray(normal)
    lights = [directional(toward)]
    assume(abs(float(n @ np.asarray(toward))) > 1e-9)
    kw = dict(LIT, emission=EMISSION)
    got = shade_points([(0.0, 0.0, 0.0)], [n * length], EYE, lights, AMBIENT, **kw)
    assert_light(got)
    constant = np.asarray(EMISSION) + np.asarray(AMBIENT) * np.asarray(LIT["kd"])
    if np.linalg.norm(n * length) <= NORMAL_MIN_LENGTH:
        assert np.array_equal(got[0], constant)
        return
    unit = shade_points([(0.0, 0.0, 0.0)], [n], EYE, lights, AMBIENT, **kw)
    ks_n = 0.3 * 11.0  # (p + 2)/2 at p = 20
    bound = normal_lipschitz([(1.0, 1.0, 1.0)], 0.6, ks_n, 20.0) * 8 * ROUND
    assert np.max(np.abs(got - unit)) <= bound + 16 * ROUND * float(np.max(unit))


@examples(80)
@given(length=log_uniform(1e-45, 0.999e-6), k=st.integers(0, N_CORNERS - 1))
def test_normals_near_zero_mesh_checks(length: float, k: int) -> None:
    """A float32 normal no longer than NORMAL_ZERO_LENGTH (1e-6), down to float32's smallest
    subnormal and 0, is GEO302's zero-length normal (never "not unit", never non-finite),
    and no numpy warning escapes; the other corners stay clean."""
    values = np.tile([0.0, 0.0, 1.0], (N_CORNERS, 1))
    values[k] = np.array([0.6, 0.0, 0.8]) * length
    c = checked(grid_mesh(values))
    assert c.normals_zero.count == 1
    assert c.normals_zero.first == (k,)
    assert c.normals_not_unit.count == 0
    assert c.normals_nonfinite.count == 0
    assert c.flipped_faces.count == 0


@examples(80)
@given(
    normal=unit_vectors(),
    scale=st.one_of(log_uniform(1e-300, 1e-150), log_uniform(1e150, 1e300)),
)
def test_normals_near_zero_vectors(normal: tuple[float, float, float], scale: float) -> None:
    """`unit_rows` keeps the direction of vectors of length 1e-300 to 1e300, whose squared
    length under- or overflows float64: rescaled by their largest component first, they
    come out within 8 · 2^-53 of the unit vector (components below 1e-300 of the largest
    are lost, which moves the direction by less than that)."""
    n = np.asarray([normal])
    unit, length, ok = unit_rows(n * scale)
    assert ok.tolist() == [True]
    assert np.max(np.abs(unit - n)) <= 8 * ROUND + 1e-300
    assert abs(float(length[0]) / scale - 1.0) <= 8 * ROUND


@examples(60)
@given(scale=log_uniform(1e-140, 1e140), normal=unit_vectors())
def test_normals_near_zero_face_normals(scale: float, normal: tuple[float, float, float]) -> None:
    """A triangle's Newell normal is scale-free: the right triangle (0, e1, e2) in the plane
    of `normal`, scaled by 1e-140 to 1e140 (squared sizes 1e±280, inside float64), has that
    unit normal (to 16 · 2^-53) and area scale² / 2 (to 16 · 2^-53 relative)."""
    n = np.asarray(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)  # (e1, e2, n) right-handed: e1 x e2 = n
    pts = np.stack([np.zeros(3), e1, e2]) * scale
    normals, areas = face_normals(pts, np.array([3]), np.array([0, 1, 2]))
    assert np.max(np.abs(normals[0] - n)) <= 16 * ROUND
    assert abs(float(areas[0]) / (0.5 * scale * scale) - 1.0) <= 16 * ROUND


# --- non-finite normals ----------------------------------------------------------------------


@examples(80)
@given(
    bad=st.sampled_from([math.nan, math.inf, -math.inf]),
    axis=st.integers(0, 2),
    normal=unit_vectors(),
)
def test_normals_non_finite_model(
    bad: float, axis: int, normal: tuple[float, float, float]
) -> None:
    """A normal with a NaN or infinite component receives no light (exactly emission plus
    c_a k_a), never a NaN pixel; the points shaded beside it in the same call are shaded as
    if it were not there (to 4 (1 + p) roundings: numpy's vector loops may round a lone point
    differently, and the lobe's power multiplies a base's rounding by p)."""
    n = np.array([normal, normal])
    n[0, axis] = bad
    lights = [directional((0.2, 0.1, 1.0)), point((0.0, 0.0, 2.0))]
    kw = dict(LIT, emission=EMISSION)
    got = shade_points([(0.0, 0.0, 0.0)] * 2, n, EYE, lights, AMBIENT, **kw)
    assert_light(got)
    constant = np.asarray(EMISSION) + np.asarray(AMBIENT) * np.asarray(LIT["kd"])
    assert np.array_equal(got[0], constant)
    alone = shade_points([(0.0, 0.0, 0.0)], n[1:], EYE, lights, AMBIENT, **kw)
    np.testing.assert_allclose(got[1], alone[0], rtol=4 * (1.0 + LIT["p"]) * ROUND, atol=0.0)


@examples(60)
@given(
    bad=st.sampled_from([math.nan, math.inf, -math.inf]),
    rows=st.sets(st.integers(0, N_CORNERS - 1), min_size=1, max_size=12),
    axis=st.integers(0, 2),
)
def test_normals_non_finite_mesh_checks(bad: float, rows: set[int], axis: int) -> None:
    """Each float32 normal with a NaN or infinite component is one GEO302 non-finite
    normal, counted once and listed in order; none is also "zero" or "not unit", and the
    faces they belong to are not judged flipped (a corner without a direction counts 0)."""
    values = np.tile([0.0, 0.0, 1.0], (N_CORNERS, 1))
    for r in rows:
        values[r, axis] = bad
    c = checked(grid_mesh(values))
    assert c.normals_nonfinite.count == len(rows)
    assert c.normals_nonfinite.first == tuple(sorted(rows))[:8]
    assert c.normals_zero.count == 0
    assert c.normals_not_unit.count == 0
    assert c.flipped_faces.count == 0


@examples(40)
@given(bad=st.sampled_from([math.nan, math.inf, -math.inf]), axis=st.integers(0, 2))
def test_normals_non_finite_vectors(bad: float, axis: int) -> None:
    """`unit_rows` flags a vector with a NaN or infinite component (zero unit, length 0)
    and leaves its neighbours exactly as they would be alone."""
    v = np.array([[0.0, 3.0, 4.0], [0.0, 3.0, 4.0]])
    v[0, axis] = bad
    unit, length, ok = unit_rows(v)
    assert ok.tolist() == [False, True]
    assert unit[0].tolist() == [0.0, 0.0, 0.0]
    assert float(length[0]) == 0.0
    alone = unit_rows(v[1:])
    assert np.array_equal(unit[1], alone.unit[0])


# --- the float32 normal path ---------------------------------------------------------------


@examples(150)
@given(
    normal=unit_vectors(min_z=0.0),
    toward=unit_vectors(min_z=0.0),
    p=log_uniform(1.0, 1e3),
    spec=st.sampled_from(["phong", "blinn"]),
)
def test_float32_normals_within_bound_of_float64(
    normal: tuple[float, float, float], toward: tuple[float, float, float], p: float, spec: str
) -> None:
    """Authored float32 normals (`normal3f[]`) shade within `normal_lipschitz ·
    F32_NORMAL_ERROR` of the float64 normals they round (F32_NORMAL_ERROR = 2^-23; p >= 1,
    and n·l kept above that error so rounding cannot move a point across the n·l = 0 cut,
    where the model's specular term is cut by design)."""
    n = np.asarray(normal)
    assume(float(n @ np.asarray(toward)) > 4 * F32_NORMAL_ERROR)
    lights = [directional(toward, (1.5, 1.0, 0.5))]
    kw = {"kd": (0.5, 0.5, 0.5), "ks": (0.5, 0.5, 0.5), "p": p, "p_blinn": p, "specular": spec}
    exact = shade_points([(0.0, 0.0, 0.0)], [n], EYE, lights, **kw)
    rounded = shade_points([(0.0, 0.0, 0.0)], [n.astype(np.float32)], EYE, lights, **kw)
    assert_light(rounded)
    ks_n = 0.5 * float(specular_normalization(p, spec))
    bound = normal_lipschitz([(1.5, 1.0, 0.5)], 0.5, ks_n, p) * F32_NORMAL_ERROR
    assert np.max(np.abs(rounded - exact)) <= bound + 16 * ROUND * float(np.max(exact))


@examples(100)
@given(direction=unit_vectors(), length=log_uniform(1e-44, 3e38))
def test_float32_lengths_within_bound_of_float64(
    direction: tuple[float, float, float], length: float
) -> None:
    """GEO301/302 measure normal lengths in float32 (`facts.normal_lengths`): within 2^-21
    relative of the float64 length of the same float32 values (three products, two sums and
    a square root, each rounding by 2^-24) wherever the float32 square is a normal number
    (lengths above F32_SQUARE_MIN); values whose float32 square overflows (lengths beyond
    ~1.8e19) are measured in float64 instead, never as infinite. Shorter lengths square to
    float32 subnormals and lose bits, but stay far below NORMAL_ZERO_LENGTH (1e-6), where
    every one of them is GEO302's zero-length normal either way."""
    v = (np.asarray([direction]) * length).astype(np.float32)
    got = float(normal_lengths(v)[0])
    exact = float(np.linalg.norm(v.astype(np.float64)))
    assert math.isfinite(got)
    assert got >= 0.0
    if exact >= F32_SQUARE_MIN:
        assert abs(got - exact) <= 2.0**-21 * exact
    else:
        assert got <= NORMAL_ZERO_LENGTH
        assert exact <= NORMAL_ZERO_LENGTH


def test_float32_lengths_of_non_finite_values_are_nan() -> None:
    """A float32 normal with an infinite or NaN component (a value beyond float32's range is
    read as infinite) has no length: NaN, GEO302's non-finite normal."""
    v = np.array([[np.inf, 0, 0], [0, -np.inf, 1], [np.nan, 0, 0], [0, 0, 1]], dtype=np.float32)
    got = normal_lengths(v)
    assert np.isnan(got[:3]).all()
    assert float(got[3]) == 1.0
