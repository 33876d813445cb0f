"""The small pure parts of `usdlight.scene.extract`: skinned normals, value conversion and the
one-line reason a failing USD call leaves in a record. Expected values are worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pxr import Gf, Sdf

from usdlight.scene.extract import py_value, skin_normals
from usdlight.scene.extract.context import failure_reason
from usdlight.scene.model import AssetValue

I3 = np.eye(3)


def _skin(
    normals: list[tuple[float, float, float]],
    joint_matrices: np.ndarray,
    joint_indices: list[list[int]],
    interpolation: str = "vertex",
    face_vertex_indices: list[int] | None = None,
    indices: np.ndarray | None = None,
) -> np.ndarray | None:
    n_points = len(joint_indices)
    return skin_normals(
        np.asarray(normals, dtype=np.float32),
        interpolation,
        indices,
        np.asarray(face_vertex_indices if face_vertex_indices is not None else [], dtype=np.int32),
        np.asarray(joint_indices, dtype=np.int64),
        np.ones((n_points, 1)),
        joint_matrices,
        I3,
    )


def test_skinned_normals_use_the_inverse_transpose_and_are_unit() -> None:
    # one joint scaling x by 2: a normal (1, 0, 1)/√2 maps by diag(1/2, 1, 1) to
    # (0.5, 0, 1)/√2, unit: (0.5, 0, 1)/√1.25 = (0.447214, 0, 0.894427)
    joints = np.diag([2.0, 1.0, 1.0])[None]
    s = 1 / math.sqrt(2)
    out = _skin([(s, 0.0, s)], joints, [[0]])
    assert out is not None
    assert out.dtype == np.float32
    assert out[0] == pytest.approx((0.447214, 0.0, 0.894427), abs=1e-6)


def test_skinned_normals_without_a_direction_are_kept_as_they_are() -> None:
    # a zero normal stays zero and a NaN normal stays NaN (GEO302 reports both): neither is
    # turned into a direction
    out = _skin([(0.0, 0.0, 0.0), (math.nan, 0.0, 1.0)], I3[None], [[0], [0]])
    assert out is not None
    assert out[0].tolist() == [0.0, 0.0, 0.0]
    assert math.isnan(out[1][0])


def test_face_varying_normals_follow_their_corners_points() -> None:
    # two points, joint 0 the identity, joint 1 a rotation by 90° about z (rows: x -> y);
    # corners (0, 1, 1): normals (1, 0, 0) at point 1 turn to (0, 1, 0)
    rot = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    joints = np.stack([I3, rot])
    out = _skin([(1.0, 0.0, 0.0)] * 3, joints, [[0], [1]], "faceVarying", [0, 1, 1])
    assert out is not None
    assert out.tolist() == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]


def test_uniform_normals_need_one_matrix_for_every_point() -> None:
    rot = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    # rigid: both points on the same joint -> skinned by it
    out = _skin([(1.0, 0.0, 0.0)], rot[None], [[0], [0]], "uniform")
    assert out is not None
    assert out.tolist() == [[0.0, 1.0, 0.0]]
    # two joints that differ: a per-face normal cannot be skinned
    assert _skin([(1.0, 0.0, 0.0)], np.stack([I3, rot]), [[0], [1]], "uniform") is None


def test_py_value_converts_gf_and_sdf_values() -> None:
    assert py_value(Gf.Vec3f(1, 2, 3)) == (1.0, 2.0, 3.0)
    assert py_value(Gf.Quatf(1, 0, 0, 0)) == (1.0, 0.0, 0.0, 0.0)
    assert py_value(Sdf.Path("/World/A")) == "/World/A"
    assert py_value(Sdf.AssetPath("tex.png")) == AssetValue(authored="tex.png", resolved=None)
    matrix = py_value(Gf.Matrix4d(1.0))
    assert isinstance(matrix, np.ndarray)
    assert matrix.tolist() == np.eye(4).tolist()
    assert py_value({"a": Gf.Vec2i(1, 2)}) == {"a": (1.0, 2.0)}
    assert py_value(None) is None
    assert py_value(True) is True


def test_failure_reason_is_one_short_line() -> None:
    assert failure_reason(RuntimeError("a\n  b\tc")) == "a b c"
    assert failure_reason(RuntimeError("")) == "RuntimeError"
    assert len(failure_reason(ValueError("x" * 500))) == 160
