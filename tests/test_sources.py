"""Geometry sources: gprims, PointInstancers, native instances and skinned meshes are checked
once, drawn everywhere they are, and what is not drawn is said (GEO313, GEO314).

Expected values are computed here by hand: instance matrices from positions, quaternions and
scales; pixel positions from the camera's pinhole model; skinned points from the linear blend
of the joint rotations.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import SAMPLES, corpus_entry_stages, corpus_or_skip, validate

from usdlight.engine import lint_file
from usdlight.scene.extract import scene_from_stage
from usdlight.scene.model import MeshRecord, Scene
from usdlight.scene.serialize import scene_to_dict
from usdlight.stage import open_stage

CLEAN = SAMPLES / "clean"


def _scene(path: Path, time: float | None = None) -> Scene:
    return scene_from_stage(open_stage(str(path)), time)


def _by_path(scene: Scene) -> dict[str, MeshRecord]:
    return {m.path: m for m in scene.meshes}


def _codes(result: Any) -> list[tuple[str, str | None]]:
    return sorted((f.code, f.location.prim) for f in result.findings)


# --------------------------------------------------------------------------- gprims


def test_every_gprim_is_a_mesh_listed_with_its_type() -> None:
    document = scene_to_dict(_scene(CLEAN / "gprims.usda"))
    validate(document, "scene")
    types = {m["path"].rsplit("/", 1)[1]: m["source_type"] for m in document["meshes"]}
    assert types == {
        "Ball": "Sphere", "Box": "Cube", "Drum": "Cylinder", "Spike": "Cone",
        "Pill": "Capsule", "Tile": "Plane", "Vase": "Cylinder_1", "Drop": "Capsule_1",
    }  # fmt: skip
    for m in document["meshes"]:
        assert m["normals"]["source"] == "tessellated"
        assert m["instances"] == 1
        assert m["faces"] > 0


def test_gprim_gets_its_material_and_orientation(make_scene: Any) -> None:
    scene = make_scene(
        """
def Material "Red"
{
}
def Sphere "Ball" (
    prepend apiSchemas = ["MaterialBindingAPI"]
)
{
    double radius = 3
    uniform token orientation = "leftHanded"
    rel material:binding = </Red>
}
"""
    )
    (ball,) = scene.meshes
    assert ball.material == "/Red"
    assert ball.orientation == "leftHanded"
    assert ball.subdivision_scheme == "none"
    np.testing.assert_allclose(np.linalg.norm(ball.points, axis=1), 3.0, atol=1e-9)
    assert "st" in ball.texcoords


def test_gprim_extent_mismatch_fires_past_its_tolerance(lint_text: Any) -> None:
    def stage(half: float) -> str:
        return f"""
def Cube "Box"
{{
    double size = 2
    float3[] extent = [(-{half}, -1, -1), (1, 1, 1)]
    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
}}
"""

    assert [f for f in lint_text(stage(1.0004)).findings if f.code == "GEO314"] == []
    (f,) = [f for f in lint_text(stage(1.01)).findings if f.code == "GEO314"]
    assert f.location.prim == "/Box"
    assert f.location.property == "extent"
    assert f.data["authored"] == [[pytest.approx(-1.01), -1.0, -1.0], [1.0, 1.0, 1.0]]
    assert f.data["schema"] == [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]]


def test_broken_gprim_is_said_not_drawn(lint_text: Any) -> None:
    result = lint_text(
        """
def Sphere "Ball"
{
    double radius = -1
}
"""
    )
    (f,) = [f for f in result.findings if f.code == "GEO313"]
    assert (f.location.prim, str(f.severity)) == ("/Ball", "warning")
    assert "radius" in f.data["reason"]


@pytest.mark.parametrize(
    "type_name", ["BasisCurves", "NurbsCurves", "HermiteCurves", "Points", "NurbsPatch", "TetMesh"]
)
def test_each_undrawn_type_is_one_info_finding(lint_text: Any, type_name: str) -> None:
    result = lint_text(f'def {type_name} "Thing"\n{{\n}}\n')
    found = [
        (f.code, f.location.prim, str(f.severity), f.data["type"])
        for f in result.findings
        if f.code.startswith("GEO")
    ]
    assert found == [("GEO313", "/Thing", "info", type_name)]


# --------------------------------------------------------------------------- point instancers


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """A unit quaternion's rotation as a row-vector 3x3 (p' = p @ R), by hand."""
    col = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip
    return col.T


def _trs(t: Any = (0, 0, 0), r: np.ndarray | None = None, s: Any = (1, 1, 1)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = np.diag(np.asarray(s, dtype=float)) @ (np.eye(3) if r is None else r)
    m[3, :3] = t
    return m


INSTANCER = """
def Xform "World"
{
    double3 xformOp:translate = (10, 0, 0)
    float xformOp:rotateY = 90
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateY"]

    def PointInstancer "Scatter"
    {
        rel prototypes = </World/Scatter/Protos/Rock>
        int[] protoIndices = [0, 0, 0, 0]
        point3f[] positions = [(1, 0, 0), (2, 0, 0), (3, 0, 0), (4, 0, 0)]
        quath[] orientations = [(1, 0, 0, 0), (0.70710677, 0, 0, 0.70710677),
                                (1, 0, 0, 0), (0, 1, 0, 0)]
        float3[] scales = [(1, 1, 1), (2, 2, 2), (1, 1, 1), (0.5, 1, 3)]
        int64[] invisibleIds = [2]

        def Xform "Protos"
        {
            def Xform "Rock"
            {
                double3 xformOp:translate = (0, 1, 0)
                uniform token[] xformOpOrder = ["xformOp:translate"]

                def Cube "Stone"
                {
                    double size = 0.5
                    double3 xformOp:translate = (0, 0, 2)
                    uniform token[] xformOpOrder = ["xformOp:translate"]
                    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
                }
            }
        }
    }
}
"""


def test_instance_matrices_compose_as_the_schema_says(make_scene: Any) -> None:
    scene = make_scene(INSTANCER)
    (stone,) = scene.meshes
    assert stone.path == "/World/Scatter/Protos/Rock/Stone"
    assert stone.instance_source == "/World/Scatter"
    assert stone.instances == 3  # id 2 is invisible
    world = _trs((10, 0, 0), np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]))  # rotateY 90
    half = math.sqrt(0.5)
    quats = [(1, 0, 0, 0), (half, 0, 0, half), (0, 1, 0, 0)]
    positions = [(1, 0, 0), (2, 0, 0), (4, 0, 0)]
    scales = [(1, 1, 1), (2, 2, 2), (0.5, 1, 3)]
    local = _trs((0, 0, 2))  # the Stone under the prototype root
    root = _trs((0, 1, 0))  # the prototype root's own transform (UsdGeom includes it)
    expected = [
        local @ root @ _trs(p, _quat_matrix(*q), s) @ world
        for p, q, s in zip(positions, quats, scales, strict=True)
    ]
    # orientations are quath: half floats carry 11 bits (1e-3 relative)
    np.testing.assert_allclose(stone.instance_matrices, np.stack(expected), atol=2e-3)
    np.testing.assert_allclose(stone.world_matrix, expected[0], atol=1e-6)


def test_inactive_ids_are_left_out(make_scene: Any) -> None:
    text = INSTANCER.replace(
        'def PointInstancer "Scatter"', 'def PointInstancer "Scatter" (\n    inactiveIds = [0]\n)'
    )
    (stone,) = make_scene(text).meshes
    assert stone.instances == 2  # 0 inactive, 2 invisible


def test_nested_instancers_multiply(make_scene: Any) -> None:
    scene = make_scene(
        """
def PointInstancer "Outer"
{
    rel prototypes = </Outer/Protos/Row>
    int[] protoIndices = [0, 0]
    point3f[] positions = [(0, 0, 0), (0, 0, 10)]

    def Xform "Protos"
    {
        def PointInstancer "Row"
        {
            rel prototypes = </Outer/Protos/Row/Protos/Pebble>
            int[] protoIndices = [0, 0, 0]
            point3f[] positions = [(1, 0, 0), (2, 0, 0), (3, 0, 0)]

            def Xform "Protos"
            {
                def Sphere "Pebble"
                {
                    double radius = 0.1
                    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
                }
            }
        }
    }
}
"""
    )
    (pebble,) = scene.meshes
    assert pebble.instances == 6
    assert pebble.instance_source == "/Outer"
    origins = {tuple(np.round(m[3, :3], 6)) for m in pebble.instance_matrices}
    assert origins == {(float(x), 0.0, float(z)) for x in (1, 2, 3) for z in (0, 10)}


@pytest.mark.parametrize(
    ("edit", "reason"),
    [
        (("int[] protoIndices = [0, 0, 0, 0]", "int[] protoIndices = [0, 0, 0, 1]"), "outside"),
        (("(3, 0, 0), (4, 0, 0)]", "(3, 0, 0)]"), "positions"),
        (("float3[] scales = [(1, 1, 1), ", "float3[] scales = ["), "scales"),
    ],
)
def test_broken_instancer_is_one_warning(
    lint_text: Any, edit: tuple[str, str], reason: str
) -> None:
    assert edit[0] in INSTANCER
    result = lint_text(INSTANCER.replace(*edit))
    found = [f for f in result.findings if f.code == "GEO313"]
    assert [(f.location.prim, str(f.severity)) for f in found] == [("/World/Scatter", "warning")]
    assert reason in found[0].data["reason"]


def test_prototype_checked_once_and_findings_count_instances(lint_text: Any) -> None:
    text = INSTANCER.replace(
        "color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]",
        "color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]\n"
        "                    float3[] extent = [(-1, -1, -1), (1, 1, 1)]",
    )
    result = lint_text(text)
    (f,) = [f for f in result.findings if f.code == "GEO314"]  # one, not three
    assert f.location.prim == "/World/Scatter/Protos/Rock/Stone"


def _stage_file(tmp_path: Path, text: str) -> str:
    path = tmp_path / "stage.usda"
    path.write_text("#usda 1.0\n" + text, encoding="utf-8")
    return str(path)


NATIVE = """
def Xform "World"
{
    def Material "Red"
    {
    }
    def Material "Blue"
    {
    }
    class "_Stool"
    {
        def Mesh "Seat"
        {
            int[] faceVertexCounts = [4]
            int[] faceVertexIndices = [0, 1, 2, 3]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
            normal3f[] primvars:normals = [(0, 0, 2), (0, 0, 2), (0, 0, 2), (0, 0, 2)] (
                interpolation = "vertex"
            )
            uniform token subdivisionScheme = "none"
        }
    }
"""
for _k in range(4):
    NATIVE += f"""
    def Xform "Stool_{_k}" (
        instanceable = true
        prepend references = </World/_Stool>
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {{
        double3 xformOp:translate = ({2 * _k}, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
        rel material:binding = </World/{"Red" if _k < 2 else "Blue"}>
    }}
"""
NATIVE += "}\n"


def test_native_instances_are_grouped_by_binding(tmp_path: Path) -> None:
    scene = _scene(Path(_stage_file(tmp_path, NATIVE)))
    meshes = _by_path(scene)
    assert sorted(meshes) == ["/World/Stool_0/Seat", "/World/Stool_2/Seat"]
    red, blue = meshes["/World/Stool_0/Seat"], meshes["/World/Stool_2/Seat"]
    assert (red.material, blue.material) == ("/World/Red", "/World/Blue")
    assert (red.instances, blue.instances, red.instance_source) == (2, 2, "native")
    assert [m[3, 0] for m in red.instance_matrices] == [0.0, 2.0]
    assert [m[3, 0] for m in blue.instance_matrices] == [4.0, 6.0]


def test_native_findings_at_a_user_path_with_the_instance_count(tmp_path: Path) -> None:
    result = lint_file(_stage_file(tmp_path, NATIVE))
    found = [f for f in result.findings if f.code == "GEO301"]
    assert sorted(f.location.prim for f in found) == ["/World/Stool_0/Seat", "/World/Stool_2/Seat"]
    for f in found:
        assert f.data["instances"] == 2
        assert f.data["instance_source"] == "native"
        assert "2 instances" in f.message
    assert not any("__Prototype" in (f.location.prim or "") for f in result.findings)


def test_normalize_counts_instances() -> None:
    document = scene_to_dict(_scene(CLEAN / "chess_instancers.usda"))
    validate(document, "scene")
    counts = {m["path"]: (m["instances"], m["instance_source"]) for m in document["meshes"]}
    assert counts["/World/WhitePawns/Prototypes/Pawn/Head"] == (8, "/World/WhitePawns")
    assert counts["/World/BlackPawns/Prototypes/Pawn/Body"] == (7, "/World/BlackPawns")
    assert counts["/World/Board"] == (1, None)


# --------------------------------------------------------------------------- rendering

SIZE = 256


def _pixel(point: tuple[float, float, float]) -> tuple[int, int]:
    """Where the top camera of chess_instancers.usda sees a world point (row, column).

    The camera sits at (0, 12, 0) turned -90° about x: it looks down -y, its image x is world
    x and its image up is world -z; focal length 35 over a 36 x 36 aperture.
    """
    x, y, z = point
    depth = 12.0 - y
    scale = 35.0 / 18.0  # focal length over half the aperture
    col = SIZE / 2 * (1.0 + scale * x / depth)
    row = SIZE / 2 * (1.0 + scale * z / depth)
    return int(row), int(col)


@pytest.mark.render
def test_pawns_cover_the_sixteen_squares_but_the_hidden_one() -> None:
    from usdlight.render.gbuffer import gbuffer
    from usdlight.render.prepare import render_scene

    rs = render_scene(_scene(CLEAN / "chess_instancers.usda"), SIZE, SIZE, "/World/TopCamera")
    gb = gbuffer(rs)
    paths = np.array([m.path for m in rs.meshes] + [""], dtype=object)
    seen = paths[gb.mesh]  # -1 -> ""
    heads, bases, radii = [], [], []
    for row, z in enumerate((-2.5, 2.5)):
        for file in range(8):
            s = 1.0 + 0.05 * file
            where = _pixel((file - 3.5, 0.82 * s, z))  # the centre of the pawn's head
            owner = "/World/WhitePawns/" if row == 0 else "/World/BlackPawns/"
            if row == 1 and file == 5:  # invisibleIds = [5]
                assert seen[where] == "/World/Board"
                continue
            assert str(seen[where]).startswith(owner), (row, file, seen[where])
            heads.append(where)
            bases.append(_pixel((file - 3.5, 0.0, z)))
            radii.append(SIZE / 2 * (35.0 / 18.0) * 0.3 * s / 12.0)  # the base, seen from 12
    # nothing of a pawn is drawn anywhere else: every pawn pixel is within the base's radius
    # of the segment from its base's centre to its head's centre (perspective leans it)
    pawn = np.array([str(p).startswith(("/World/WhitePawns", "/World/BlackPawns")) for p in
                     seen.reshape(-1)]).reshape(seen.shape)  # fmt: skip
    pix = np.stack(np.nonzero(pawn), axis=1).astype(float)[:, None, :]
    a, b = np.array(bases, float)[None], np.array(heads, float)[None]
    t = np.clip(((pix - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1).clip(1e-9), 0.0, 1.0)
    d = np.linalg.norm(pix - (a + t[..., None] * (b - a)), axis=-1) - np.array(radii)[None]
    assert float(d.min(axis=1).max()) <= 1.5
    # and each of the 15 places is covered (no pawn drawn once at the instancer's origin)
    assert len(np.unique(d.argmin(axis=1))) == 15


@pytest.mark.render
def test_native_instances_are_drawn_at_every_instance(tmp_path: Path) -> None:
    from usdlight.render.prepare import render_scene

    rs = render_scene(_scene(Path(_stage_file(tmp_path, NATIVE))), 64, 64)
    xs = sorted(round(float(m.positions[..., 0].min()), 6) for m in rs.meshes)
    assert xs == [0.0, 2.0, 4.0, 6.0]  # the quad's x starts at each instance's translation


@pytest.mark.render
def test_instances_past_the_cap_are_excluded_and_said(monkeypatch: pytest.MonkeyPatch) -> None:
    from usdlight.render import prepare

    monkeypatch.setattr(prepare, "MAX_DRAWN_INSTANCE_TRIANGLES", 5000)
    rs = prepare.render_scene(_scene(CLEAN / "chess_instancers.usda"), 32, 32, "/World/TopCamera")
    assert any("instances not drawn" in e for e in rs.excluded)
    drawn = sum(m.n_triangles for m in rs.meshes)
    assert drawn < 5000 + 3 * 4096  # the cap plus each record's first instance


# --------------------------------------------------------------------------- skinning


def _lbs(points: np.ndarray, weights: np.ndarray, degrees: float) -> np.ndarray:
    """Hand linear-blend skin of clean/skinned.usda: joint 1 turns about +x around (0, 2, 0)."""
    a = math.radians(degrees)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    pivot = np.array([0.0, 2.0, 0.0])
    turned = (points - pivot) @ rot.T + pivot
    return weights[:, :1] * points + weights[:, 1:] * turned


def _strip() -> tuple[np.ndarray, np.ndarray]:
    points = np.array([(x, float(y), 0.0) for y in range(5) for x in (-0.5, 0.5)])
    w1 = np.array([{0: 0.0, 1: 0.0, 2: 0.5, 3: 1.0, 4: 1.0}[int(p[1])] for p in points])
    return points, np.stack([1.0 - w1, w1], axis=1)


def test_skinned_points_are_the_linear_blend_at_the_time_code() -> None:
    points, weights = _strip()
    at0 = _scene(CLEAN / "skinned.usda", 0.0).meshes[0]
    at10 = _scene(CLEAN / "skinned.usda", 10.0).meshes[0]
    at5 = _scene(CLEAN / "skinned.usda", 5.0).meshes[0]
    assert at10.skinning == "posed"
    np.testing.assert_allclose(at0.points, points, atol=1e-6)
    np.testing.assert_allclose(at10.points, _lbs(points, weights, 60.0), atol=1e-5)
    # USD interpolates the joint's quaternion: 30° half way
    np.testing.assert_allclose(at5.points, _lbs(points, weights, 30.0), atol=1e-5)


def test_skinned_normals_turn_with_the_inverse_transpose() -> None:
    _points, weights = _strip()
    mesh = _scene(CLEAN / "skinned.usda", 10.0).meshes[0]
    a = math.radians(60.0)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    expected = []
    for w0, w1 in weights:
        blended = w0 * np.eye(3) + w1 * rot  # column-vector map of the point's blend
        n = np.linalg.inv(blended).T @ np.array([0.0, 0.0, 1.0])
        expected.append(n / np.linalg.norm(n))
    np.testing.assert_allclose(mesh.normals.values, np.array(expected), atol=1e-6)


SKINNED = """
def SkelRoot "Root"
{
    double3 xformOp:translate = (5, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]

    def Skeleton "Skel" (
        prepend apiSchemas = ["SkelBindingAPI"]
    )
    {
        uniform token[] joints = ["A"]
        uniform matrix4d[] bindTransforms = [
            ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1))]
        uniform matrix4d[] restTransforms = [
            ((1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 3, 0, 1))]
    }

    def Mesh "Box" (
        prepend apiSchemas = ["SkelBindingAPI"]
    )
    {
        double3 xformOp:translate = (100, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        uniform token subdivisionScheme = "none"
        color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
        int[] primvars:skel:jointIndices = [0, 0, 0] (
            interpolation = "vertex"
            elementSize = 1
        )
        float[] primvars:skel:jointWeights = [1, 1, 1] (
            interpolation = "vertex"
            elementSize = 1
        )
        rel skel:skeleton = </Root/Skel>
    }
}
"""


def test_skinned_mesh_is_placed_by_its_skeleton_not_its_own_transform(make_scene: Any) -> None:
    (box,) = make_scene(SKINNED).meshes
    assert box.skinning == "posed"
    world = np.c_[box.points, np.ones(3)] @ box.world_matrix
    # rest pose moves the joint up 3 from its bind; the skeleton sits at x = 5; the mesh's
    # own translate (100) is ignored, as UsdSkel defines
    np.testing.assert_allclose(world[:, :3], [(5, 3, 0), (6, 3, 0), (5, 4, 0)], atol=1e-6)


def test_blend_shapes_keep_the_bind_pose_and_say_so(make_scene: Any) -> None:
    text = SKINNED.replace(
        "rel skel:skeleton = </Root/Skel>",
        "rel skel:skeleton = </Root/Skel>\n"
        '        uniform token[] skel:blendShapes = ["Smile"]\n'
        "        rel skel:blendShapeTargets = </Root/Box/Smile>\n"
        '        def BlendShape "Smile"\n        {\n'
        "            uniform vector3f[] offsets = [(0, 1, 0)]\n"
        "            uniform int[] pointIndices = [0]\n        }",
    )
    (box,) = make_scene(text).meshes
    assert box.skinning == "unposed: blend shapes are not evaluated"
    np.testing.assert_allclose(box.points, [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    document = scene_to_dict(make_scene(text))
    validate(document, "scene")
    assert document["meshes"][0]["skinning"] == box.skinning


@pytest.mark.render
def test_render_says_a_skinned_mesh_is_drawn_unposed(tmp_path: Path) -> None:
    from usdlight.render.run import render_stage

    text = SKINNED.replace(
        "rel skel:skeleton = </Root/Skel>",
        "rel skel:skeleton = </Root/Skel>\n"
        '        uniform token[] skel:blendShapes = ["Smile"]\n'
        "        rel skel:blendShapeTargets = </Root/Box/Smile>\n"
        '        def BlendShape "Smile"\n        {\n'
        "            uniform vector3f[] offsets = [(0, 1, 0)]\n"
        "            uniform int[] pointIndices = [0]\n        }",
    )
    stage = tmp_path / "blend.usda"
    stage.write_text(text if text.startswith("#usda") else "#usda 1.0\n" + text)
    result = render_stage(str(stage), str(tmp_path / "out"), ("reference",), width=32, height=32)
    assert "/Root/Box: drawn in its bind pose (unposed: blend shapes are not evaluated)" in (
        result.summary()
    )


# --------------------------------------------------------------------------- texcoords


def test_every_two_component_float_primvar_is_a_texcoord(make_scene: Any) -> None:
    (mesh,) = make_scene(
        """
def Mesh "Quad"
{
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    texCoord2f[] primvars:st = [(0, 0), (1, 1)] (
        interpolation = "faceVarying"
    )
    int[] primvars:st:indices = [0, 1, 1, 0]
    float2[] primvars:uv2 = [(0, 0), (1, 0), (1, 1), (0, 1)] (
        interpolation = "vertex"
    )
    texCoord2d[] primvars:uv3 = [(0.5, 0.5)] (
        interpolation = "constant"
    )
    float3[] primvars:notUv = [(0, 0, 0)] (
        interpolation = "constant"
    )
    int2[] primvars:ints = [(0, 0)] (
        interpolation = "constant"
    )
}
"""
    ).meshes
    assert sorted(mesh.texcoords) == ["st", "uv2", "uv3"]
    st = mesh.texcoords["st"]
    assert st.interpolation == "faceVarying"
    assert st.indices.tolist() == [0, 1, 1, 0]
    assert st.values.tolist() == [[0.0, 0.0], [1.0, 1.0]]
    assert mesh.texcoords["uv2"].interpolation == "vertex"
    assert mesh.texcoords["uv3"].values.dtype == np.float64


def test_guides_are_checked_not_drawn_and_empty_instancers_are_fine(make_scene: Any) -> None:
    from usdlight.render.prepare import render_scene

    scene = make_scene(
        """
def Sphere "Collider"
{
    uniform token purpose = "guide"
    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
}
def Cube "Body"
{
    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
}
def PointInstancer "Empty"
{
}
"""
    )
    assert sorted((m.path, m.purpose) for m in scene.meshes) == [
        ("/Body", "default"), ("/Collider", "guide")
    ]  # fmt: skip
    assert scene.undrawn == ()  # an instancer without instances is not broken
    rs = render_scene(scene, 32, 32)
    assert [m.path for m in rs.meshes] == ["/Body"]
    assert any(e.startswith("/Collider: guide purpose") for e in rs.excluded)


def test_moved_instances_equal_instances_rebuilt_from_the_record() -> None:
    from usdlight.render.prepare import _moved, render_mesh

    scene = _scene(CLEAN / "chess_instancers.usda")
    head = _by_path(scene)["/World/WhitePawns/Prototypes/Pawn/Head"]
    fm = np.zeros(head.n_faces, dtype=np.int64)
    m0 = head.instance_matrices[0]
    # exact similarities after the first instance (the file's quath orientations are not)
    turns = [_trs((k, 0.5 * k, -k), _quat_matrix(math.cos(0.3 * k), 0, math.sin(0.3 * k), 0),
                  (1.0 + 0.1 * k,) * 3) for k in range(1, 5)]  # fmt: skip
    m = np.stack([m0] + [m0 @ t for t in turns])
    first = render_mesh(dataclasses.replace(head, world_matrix=m[0]), fm)
    for k in range(1, m.shape[0]):
        rebuilt = render_mesh(dataclasses.replace(head, world_matrix=m[k]), fm)
        moved = _moved(first, m[0], m[k])
        assert moved is not None  # turned and uniformly scaled: a similarity
        for name in ("positions", "normals", "face_normals", "face_centroids"):
            np.testing.assert_allclose(getattr(moved, name), getattr(rebuilt, name), atol=1e-6)
    sheared = m[1].copy()
    sheared[0, 1] += 0.5
    assert _moved(first, m[0], sheared) is None
    mirrored = m[1] @ np.diag([-1.0, 1.0, 1.0, 1.0])
    assert _moved(first, m[0], mirrored) is None


@pytest.mark.render
def test_every_gprim_is_seen_in_the_reference() -> None:
    from usdlight.render.gbuffer import gbuffer
    from usdlight.render.prepare import render_scene

    rs = render_scene(_scene(CLEAN / "gprims.usda"), 384, 128)
    gb = gbuffer(rs)
    seen = {rs.meshes[int(k)].path for k in np.unique(gb.mesh[gb.mesh >= 0])}
    assert seen == {m.path for m in _scene(CLEAN / "gprims.usda").meshes}
    assert rs.excluded == ()


@pytest.mark.corpus
def test_corpus_gprims_are_drawn_or_said() -> None:
    """Every gprim of every corpus entry stage is a mesh record or a GEO313 finding, and the
    corpus (valid published assets) has no broken instancer or wrong gprim extent."""
    from pxr import Usd, UsdGeom

    corpus = corpus_or_skip()
    checked = 0
    for rel in corpus_entry_stages():
        path = str(corpus / rel)
        stage = Usd.Stage.Open(path)
        gprim_paths = {
            str(p.GetPath())
            for p in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate))
            if p.IsA(UsdGeom.Gprim) and not p.IsInstanceProxy()
        }
        del stage
        scene = _scene(Path(path))
        result = lint_file(path)
        said = {f.location.prim for f in result.findings if f.code == "GEO313"}
        drawn = {m.path for m in scene.meshes}
        assert gprim_paths <= drawn | said, (rel, sorted(gprim_paths - drawn - said)[:5])
        checked += len(gprim_paths)
        bad = [
            (f.code, f.location.prim)
            for f in result.findings
            if f.code == "GEO314" or (f.code == "GEO313" and str(f.severity) != "info")
        ]
        assert bad == [], rel
    assert checked > 0


@pytest.mark.parametrize(
    ("edit", "why"),
    [
        (("jointIndices = [0, 0, 0]", "jointIndices = [0, 7, 0]"), "could not skin"),
        (("jointWeights = [1, 1, 1]", "jointWeights = [1]"), "could not skin"),
        (('joints = ["A"]', "joints = []"), "joint transforms"),
        (("skel:skeleton = </Root/Skel>", "skel:skeleton = </Root/Nope>"), "no skeleton"),
    ],
)
def test_broken_skinning_keeps_the_bind_pose_and_says_why(
    make_scene: Any, edit: tuple[str, str], why: str
) -> None:
    assert edit[0] in SKINNED
    (box,) = make_scene(SKINNED.replace(*edit)).meshes
    assert box.skinning is not None
    assert box.skinning.startswith("unposed: ")
    assert why in box.skinning
    np.testing.assert_allclose(box.points, [(0, 0, 0), (1, 0, 0), (0, 1, 0)])


def test_a_prototype_outside_its_instancer_is_one_record_drawn_there_too(make_scene: Any) -> None:
    (rock,) = make_scene(
        """
def Cube "Rock"
{
    double size = 0.5
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
    color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
}
def PointInstancer "Scatter"
{
    rel prototypes = </Rock>
    int[] protoIndices = [0, 0]
    point3f[] positions = [(1, 0, 0), (2, 0, 0)]
}
"""
    ).meshes
    assert rock.instances == 3
    origins = sorted(tuple(np.round(m[3, :3], 6)) for m in rock.instance_matrices)
    # the instance transforms include the prototype root's own translate (0, 0, 5)
    assert origins == [(0.0, 0.0, 5.0), (1.0, 0.0, 5.0), (2.0, 0.0, 5.0)]
