"""usdlight.scene.mesh_checks.facts: each GEO fact's small function on hand-made values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usdlight.scene.mesh_checks import facts
from usdlight.scene.model import MeshRecord, PrimvarData
from usdlight.tolerances import NORMAL_UNIT_TOLERANCE, NORMAL_ZERO_LENGTH, SMOOTHING_MAX_ANGLE_DEG

pytestmark = pytest.mark.filterwarnings("error")


def test_normal_faults_geo301_geo302() -> None:
    length = np.array(
        [math.nan, 0.0, NORMAL_ZERO_LENGTH, 1e-5, 1.0, 1.0 + NORMAL_UNIT_TOLERANCE / 2, 1.01, 2.0],
        dtype=np.float32,
    )
    faults = facts.normal_faults(length)
    assert faults.nonfinite.tolist() == [True] + [False] * 7
    assert faults.zero.tolist() == [False, True, True] + [False] * 5
    assert faults.not_unit.tolist() == [False, False, False, True, False, False, True, True]
    assert facts.usable_normals(length).tolist() == [False, False, False] + [True] * 5


def test_normal_lengths_are_nan_where_not_finite_and_survive_float32_overflow() -> None:
    v = np.array([[0, 0, 2], [np.inf, 0, 0], [3e20, 4e20, 0], [3e38, 4e38, 0]])
    length = facts.normal_lengths(v)
    assert length[0] == 2.0
    assert math.isnan(float(length[1]))
    assert float(length[2]) == float(np.float32(5e20))  # its float32 square overflows
    assert float(length[3]) == float(np.finfo(np.float32).max)  # 5e38 is beyond float32


def test_flipped_geo304_is_a_judged_face_whose_cosines_sum_below_zero() -> None:
    score = np.array([-0.1, -0.1, 0.0, 2.5])
    judged = np.array([True, False, True, True])
    assert facts.flipped(score, judged).tolist() == [True, False, False, False]


def test_far_from_face_geo307_candidates() -> None:
    limit = math.cos(math.radians(SMOOTHING_MAX_ANGLE_DEG))
    assert limit == facts.SMOOTHING_COS
    cos = np.array([limit - 1e-6, limit + 1e-6, -1.0, 1.0])
    judged = np.array([True, True, False, True])
    assert facts.far_from_face(cos, judged).tolist() == [True, False, False, False]


def test_small_faces_and_zero_area_geo308() -> None:
    assert facts.small_faces(np.array([3, 2, 0, -1, 4])).tolist() == [False, True, True, True,
                                                                       False]  # fmt: skip
    face_ok = np.array([True, True, True, True, False])
    alive = np.array([True, False, False, False, False])
    no_repeat = np.array([True, True, False, True, True])
    nonfinite = np.array([False, False, False, True, False])
    assert facts.zero_area(face_ok, alive, no_repeat, None).tolist() == [False, True, False,
                                                                          True, False]  # fmt: skip
    assert facts.zero_area(face_ok, alive, no_repeat, nonfinite).tolist() == [
        False, True, False, False, False]  # fmt: skip


def test_nonfinite_points_geo312_and_unused_points_geo310() -> None:
    assert facts.nonfinite_points(np.zeros((3, 3), dtype=np.float32)) is None
    pts = np.array([[0, 0, 0], [math.nan, 0, 0], [0, math.inf, 0]])
    mask = facts.nonfinite_points(pts)
    assert mask is not None
    assert mask.tolist() == [False, True, True]
    huge = np.full((2, 3), 1e308)  # every coordinate finite, their sum is not
    mask = facts.nonfinite_points(huge)
    assert mask is not None
    assert not bool(mask.any())
    assert facts.unused_points(np.array([4, -1, 0])).tolist() == [False, True, False]


def _mesh(normals: PrimvarData | None) -> MeshRecord:
    return MeshRecord(
        path="/M", layer=None, points=np.zeros((4, 3)),
        face_vertex_counts=np.array([3, 3], dtype=np.int32),
        face_vertex_indices=np.array([0, 1, 2, 0, 2, 3], dtype=np.int32),
        world_matrix=np.eye(4), normals=normals,
    )  # fmt: skip


def test_normals_shape_error_geo303() -> None:
    ok = PrimvarData(np.zeros((4, 3), np.float32), "vertex")
    assert facts.normals_shape_error(_mesh(ok), 6) is None
    short = PrimvarData(np.zeros((1, 3), np.float32), "vertex")
    assert facts.normals_shape_error(_mesh(short), 6) == (
        "1 normals for vertex interpolation, which needs 4 (one per point)"
    )
    unknown = PrimvarData(np.zeros((1, 3), np.float32), "perPixel")
    assert facts.normals_shape_error(_mesh(unknown), 6) == "unknown interpolation 'perPixel'"
    indexed = PrimvarData(np.zeros((2, 3), np.float32), "uniform", indices=np.array([0, 2]))
    assert facts.normals_shape_error(_mesh(indexed), 6) == (
        "1 of 2 normal indices are outside [0, 2)"
    )


def test_corners_to_elements_names_the_interpolations_elements() -> None:
    counts = np.array([3, 3])
    fvi = np.array([0, 1, 2, 0, 2, 3])
    corners = np.array([False, False, False, False, True, False])
    assert facts.corners_to_elements("faceVarying", corners, counts, fvi, 4) is corners
    assert facts.corners_to_elements("vertex", corners, counts, fvi, 4).tolist() == [
        False, False, True, False]  # fmt: skip
    assert facts.corners_to_elements("uniform", corners, counts, fvi, 4).tolist() == [False, True]
    assert facts.corners_to_elements("constant", corners, counts, fvi, 4).tolist() == [True]
