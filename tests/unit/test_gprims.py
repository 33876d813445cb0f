"""scene/gprims.py: each gprim tessellated on its schema's surface, outward, unit, checkable.

Expected values come from elsewhere: extents from usd-core's own `ComputeExtentFromPlugins`,
volumes and surface equations from the closed-form geometry of each solid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from usdlight.scene import gprims
from usdlight.scene.mesh_checks import check_mesh
from usdlight.scene.model import MeshRecord, PrimvarData

CASES: list[tuple[str, dict[str, Any]]] = [
    ("Sphere", {}),
    ("Sphere", {"radius": 2.5}),
    ("Cube", {"size": 3.0}),
    ("Cylinder", {"radius": 0.5, "height": 3.0, "axis": "X"}),
    ("Cylinder", {"axis": "Y"}),
    ("Cone", {"radius": 0.7, "height": 1.5, "axis": "Y"}),
    ("Cone", {}),
    ("Capsule", {}),
    ("Capsule", {"radius": 0.3, "height": 2.0, "axis": "X"}),
    ("Plane", {"width": 3.0, "length": 1.0}),
    ("Plane", {"width": 3.0, "length": 1.0, "axis": "X"}),
    ("Plane", {"width": 3.0, "length": 1.0, "axis": "Y"}),
    ("Cylinder_1", {"radiusTop": 0.25, "radiusBottom": 1.0, "height": 2.0, "axis": "Y"}),
    ("Cylinder_1", {"radiusTop": 0.0}),
    ("Capsule_1", {"radiusTop": 0.2, "radiusBottom": 0.6, "height": 1.0}),
    ("Capsule_1", {"radiusTop": 0.5, "radiusBottom": 0.1, "height": 2.0, "axis": "X"}),
]


def _ids(case: tuple[str, dict[str, Any]]) -> str:
    return case[0] + "".join(f"-{k}{v}" for k, v in case[1].items())


def _usd_extent(type_name: str, params: dict[str, Any]) -> np.ndarray:
    stage = Usd.Stage.CreateInMemory()
    prim = getattr(UsdGeom, type_name).Define(stage, "/G")
    for name, value in params.items():
        prim.GetPrim().GetAttribute(name).Set(value)
    return np.array(UsdGeom.Boundable.ComputeExtentFromPlugins(prim, Usd.TimeCode.Default()))


def _record(mesh: gprims.Tessellation, left_handed: bool = False) -> MeshRecord:
    return MeshRecord(
        path="/G",
        layer=None,
        points=mesh.points,
        face_vertex_counts=mesh.face_vertex_counts,
        face_vertex_indices=mesh.face_vertex_indices,
        world_matrix=np.eye(4),
        orientation="leftHanded" if left_handed else "rightHanded",
        subdivision_scheme="none",
        normals=PrimvarData(values=mesh.normals, interpolation="faceVarying"),
    )


def _signed_volume(mesh: gprims.Tessellation) -> float:
    """Divergence theorem over a fan triangulation (right-handed winding positive)."""
    pts = mesh.points
    counts = mesh.face_vertex_counts
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    total = 0.0
    for k in range(1, int(counts.max()) - 1):  # fan triangle k of every face that has it
        has = counts > k + 1
        a = pts[mesh.face_vertex_indices[starts[has]]]
        b = pts[mesh.face_vertex_indices[starts[has] + k]]
        c = pts[mesh.face_vertex_indices[starts[has] + k + 1]]
        total += float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0
    return total


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_extent_is_usd_cores(case: tuple[str, dict[str, Any]]) -> None:
    type_name, params = case
    np.testing.assert_allclose(
        gprims.schema_extent(type_name, params), _usd_extent(type_name, params), atol=1e-6
    )


@pytest.mark.parametrize("case", CASES, ids=_ids)
def test_tessellation_fills_its_extent(case: tuple[str, dict[str, Any]]) -> None:
    type_name, params = case
    mesh = gprims.tessellate(type_name, params)
    box = _usd_extent(type_name, params)
    assert np.all(mesh.points >= box[0] - 1e-6)
    assert np.all(mesh.points <= box[1] + 1e-6)
    # the box is reached (on the axes the tessellation has points on): within 0.1 %
    size = float(np.max(box[1] - box[0]))
    np.testing.assert_allclose(mesh.points.min(axis=0), box[0], atol=1e-3 * size)
    np.testing.assert_allclose(mesh.points.max(axis=0), box[1], atol=1e-3 * size)


@pytest.mark.parametrize("case", CASES, ids=_ids)
@pytest.mark.parametrize("left_handed", [False, True])
def test_every_geo_check_passes(case: tuple[str, dict[str, Any]], left_handed: bool) -> None:
    type_name, params = case
    c = check_mesh(_record(gprims.tessellate(type_name, params, left_handed), left_handed))
    facts = {
        name: getattr(c, name)
        for name in (
            "small_faces",
            "bad_indices",
            "zero_area",
            "repeated_vertex",
            "nonmanifold_edges",
            "nonmanifold_vertices",
            "winding_flips",
            "unused_points",
            "normals_not_unit",
            "normals_zero",
            "flipped_faces",
            "smoothing_outliers",
        )
        if getattr(c, name)
    }
    assert facts == {}
    assert c.normals_count_error is None
    assert c.counts_mismatch is None


VOLUMES = {
    "Sphere": lambda d: 4.0 / 3.0 * math.pi * d["radius"] ** 3,
    "Cube": lambda d: d["size"] ** 3,
    "Cylinder": lambda d: math.pi * d["radius"] ** 2 * d["height"],
    "Cone": lambda d: math.pi * d["radius"] ** 2 * d["height"] / 3.0,
    "Capsule": lambda d: math.pi * d["radius"] ** 2 * d["height"]
    + 4.0 / 3.0 * math.pi * d["radius"] ** 3,
    "Cylinder_1": lambda d: math.pi * d["height"] / 3.0
    * (d["radiusTop"] ** 2 + d["radiusTop"] * d["radiusBottom"] + d["radiusBottom"] ** 2),
}  # fmt: skip
"""The closed solids' volumes, by hand."""


@pytest.mark.parametrize("case", [c for c in CASES if c[0] in VOLUMES], ids=_ids)
def test_closed_solids_enclose_their_volume_outward(case: tuple[str, dict[str, Any]]) -> None:
    type_name, params = case
    d = {**gprims.DEFAULTS[type_name], **params}
    exact = VOLUMES[type_name](d)
    right = _signed_volume(gprims.tessellate(type_name, params))
    left = _signed_volume(gprims.tessellate(type_name, params, left_handed=True))
    # inscribed polygons lose (1 - sin(2π/n)/(2π/n)) of a circle's area: 0.16 % at n = 64
    assert right == pytest.approx(exact, rel=5e-3)
    assert right <= exact * (1.0 + 1e-9)  # inscribed: never more
    assert left == pytest.approx(-right)  # leftHanded: every face reversed


def test_sphere_points_and_normals_are_on_the_sphere() -> None:
    mesh = gprims.tessellate("Sphere", {"radius": 2.0})
    np.testing.assert_allclose(np.linalg.norm(mesh.points, axis=1), 2.0, atol=1e-12)
    corner = mesh.points[mesh.face_vertex_indices]
    np.testing.assert_allclose(mesh.normals, corner / 2.0, atol=1e-6)


def test_cylinder_side_normals_are_radial_and_caps_flat() -> None:
    mesh = gprims.tessellate("Cylinder", {"radius": 1.0, "height": 2.0, "axis": "Z"})
    corner = mesh.points[mesh.face_vertex_indices]
    n = mesh.normals.astype(np.float64)
    cap = np.abs(n[:, 2]) > 0.5
    np.testing.assert_allclose(np.abs(n[cap, 2]), 1.0)
    np.testing.assert_allclose(np.sign(n[cap, 2]), np.sign(corner[cap, 2]))
    radial = corner[~cap, :2] / np.linalg.norm(corner[~cap, :2], axis=1, keepdims=True)
    np.testing.assert_allclose(n[~cap, :2], radial, atol=1e-6)
    np.testing.assert_allclose(n[~cap, 2], 0.0, atol=1e-7)


def test_cone_side_normal_is_the_slant_normal() -> None:
    r, h = 1.0, 2.0
    mesh = gprims.tessellate("Cone", {"radius": r, "height": h})
    n = mesh.normals.astype(np.float64)
    side = n[:, 2] > -0.5  # the base's normals are (0, 0, -1)
    # the slant's normal makes atan(r / h) with the xy plane
    np.testing.assert_allclose(n[side, 2], math.sin(math.atan2(r, h)), atol=1e-6)


def test_plane_axes_follow_the_schema() -> None:
    # width along x for axis Z and Y, along z for axis X; length along y for Z and X, z for Y
    for axis, width_axis, length_axis in (("Z", 0, 1), ("X", 2, 1), ("Y", 0, 2)):
        mesh = gprims.tessellate("Plane", {"width": 3.0, "length": 1.0, "axis": axis})
        span = mesh.points.max(axis=0) - mesh.points.min(axis=0)
        assert span[width_axis] == pytest.approx(3.0)
        assert span[length_axis] == pytest.approx(1.0)
        normal = np.zeros(3)
        normal["XYZ".index(axis)] = 1.0
        np.testing.assert_allclose(mesh.normals, np.tile(normal, (4, 1)))


def test_capsule_1_is_tangent_continuous() -> None:
    """The side meets each cap with the same normal (C1), so no corner is a hard edge."""
    mesh = gprims.tessellate("Capsule_1", {"radiusTop": 0.2, "radiusBottom": 0.6, "height": 1})
    corner_point = mesh.face_vertex_indices
    n = mesh.normals.astype(np.float64)
    # every point's corner normals agree (smooth everywhere but the poles' own fans)
    for p in np.unique(corner_point)[:200]:
        at = n[corner_point == p]
        if at.shape[0] > 1 and np.linalg.norm(mesh.points[p, :2]) > 1e-9:
            np.testing.assert_allclose(at, at[:1].repeat(at.shape[0], 0), atol=1e-6)


def test_silhouette_resolution_is_below_half_a_pixel_at_512() -> None:
    radius_px = 256.0  # an object filling a 512 px preview
    assert radius_px * (1.0 - math.cos(math.pi / gprims.SEGMENTS)) < 0.5


def test_st_is_per_corner_in_the_unit_square() -> None:
    for type_name, params in CASES:
        mesh = gprims.tessellate(type_name, params)
        assert mesh.st.shape == (mesh.face_vertex_indices.shape[0], 2)
        assert float(mesh.st.min()) >= 0.0
        assert float(mesh.st.max()) <= 1.0


@pytest.mark.parametrize(
    ("type_name", "params"),
    [
        ("Sphere", {"radius": -1.0}),
        ("Sphere", {"radius": 0.0}),
        ("Cube", {"size": float("nan")}),
        ("Cylinder", {"axis": "W"}),
        ("Cone", {"height": 0.0}),
        ("Capsule_1", {"radiusTop": 0.0, "radiusBottom": 0.0}),
        ("Plane", {"width": "wide"}),
        ("Torus", {}),
    ],
)
def test_parameters_that_describe_no_surface_are_refused(
    type_name: str, params: dict[str, Any]
) -> None:
    with pytest.raises(gprims.GprimError):
        gprims.tessellate(type_name, params)


def test_reverse_winding_reverses_each_face() -> None:
    counts = np.array([3, 4], dtype=np.int32)
    order = gprims.reverse_winding(counts, np.arange(7, dtype=np.int32))
    assert order.tolist() == [2, 1, 0, 6, 5, 4, 3]
