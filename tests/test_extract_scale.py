"""Extraction's shortcuts at scale read the same facts as USD's one-prim-at-a-time calls.

`scene_from_stage` skips the reads of attributes a prim does not author (unless value
clips apply), reads arrays at the default time when no layer holds a time sample, takes
visibility and purpose from a per-parent cache, resolves every binding in one
`ComputeBoundMaterials` call and places an extent by one matrix in Python floats. Each test
builds the case a shortcut could get wrong and checks the record against values worked out
by hand, or against USD's own uncached call (an independent computation).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from usdlight.scene.extract import scene_from_stage
from usdlight.scene.extract.meshes import binding_of
from usdlight.scene.extract.values import _BOX_CORNERS, _placed_box_one, placed_box
from usdlight.stage import open_stage


def _scene(tmp_path: Path, text: str, name: str = "s.usda", time: float | None = None) -> Any:
    path = tmp_path / name
    path.write_text(text)
    return scene_from_stage(open_stage(str(path)), time)


def _mesh(scene: Any, path: str) -> Any:
    return next(m for m in scene.meshes if m.path == path)


def _einsum_box(extent: np.ndarray, matrix: np.ndarray) -> np.ndarray | None:
    """The general (k matrices) formula of `placed_box`, written out again here."""
    lo, hi = np.asarray(extent, dtype=np.float64).reshape(2, 3)
    corners = np.where(_BOX_CORNERS, hi, lo)
    m = np.asarray(matrix, dtype=np.float64).reshape(-1, 4, 4)
    world = np.einsum("cj,kjl->kcl", corners, m[:, :3, :3]) + m[:, None, 3, :3]
    box = np.stack([world.min(axis=(0, 1)), world.max(axis=(0, 1))])
    return box if bool(np.isfinite(box).all()) else None


def test_one_matrix_box_by_hand() -> None:
    # a quarter turn about z (row vectors: x -> y, y -> -x), then a move by (10, 0, 0)
    m = np.array([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, 0], [10, 0, 0, 1]], dtype=np.float64)
    extent = np.array([[0, 0, 0], [1, 2, 3]], dtype=np.float32)
    box = placed_box(extent, m[None])
    assert box is not None
    # x' = -y + 10 in [8, 10], y' = x in [0, 1], z' = z in [0, 3]
    np.testing.assert_array_equal(box, [[8, 0, 0], [10, 1, 3]])
    assert placed_box(None, m[None]) is None
    assert placed_box(extent, np.zeros((0, 4, 4))) is None


def test_one_matrix_box_has_the_bits_of_the_general_formula() -> None:
    rng = np.random.default_rng(17)
    specials = np.array([0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 1e308, 5e-324])
    for i in range(3000):
        extent = rng.normal(size=(2, 3)) * 10.0 ** rng.uniform(-6, 6)
        m = rng.normal(size=(4, 4)) * 10.0 ** rng.uniform(-3, 3)
        if i % 3 == 0:  # signed zeros: 0 * -1 is -0, and einsum's sums start from +0
            m[:3, :3] = rng.choice([0.0, -0.0, 1.0, -1.0], size=(3, 3))
            extent = rng.choice([0.0, -0.0, 1.0, -1.0], size=(2, 3))
        if i % 7 == 0:
            m.flat[rng.integers(16)] = rng.choice(specials)
        if i % 11 == 0:
            extent.flat[rng.integers(6)] = rng.choice(specials)
        with np.errstate(all="ignore"):
            if i % 2:
                extent = extent.astype(np.float32)
            want = _einsum_box(extent, m)
            got = _placed_box_one(extent, m)
        assert (want is None) == (got is None), (extent, m)
        if want is not None and got is not None:
            assert want.tobytes() == got.tobytes(), (extent, m)  # -0.0 and 0.0 differ here


CLIPPED = """#usda 1.0
def Xform "World" (
    clips = {
        dictionary default = {
            asset[] assetPaths = [@./clip.usda@]
            asset manifestAssetPath = @./manifest.usda@
            string primPath = "/World"
            double2[] active = [(0, 0)]
        }
    }
)
{
    def Mesh "M"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
}
"""
CLIP = """#usda 1.0
def Xform "World"
{
    def Mesh "M"
    {
        float3[] extent.timeSamples = { 0: [(0, 0, 0), (1, 1, 0)] }
        token visibility.timeSamples = { 0: "invisible" }
        uniform token orientation = "leftHanded"
    }
}
"""
MANIFEST = """#usda 1.0
over "World"
{
    over "M"
    {
        float3[] extent
        token visibility
    }
}
"""


def test_values_a_clip_gives_are_read(tmp_path: Path) -> None:
    """Value clips on an ancestor give the mesh an extent and a visibility that no layer of
    its stage authors: they are read, not taken for the fallbacks."""
    (tmp_path / "clip.usda").write_text(CLIP)
    (tmp_path / "manifest.usda").write_text(MANIFEST)
    mesh = _mesh(_scene(tmp_path, CLIPPED), "/World/M")
    np.testing.assert_array_equal(mesh.authored_extent, [[0, 0, 0], [1, 1, 0]])
    assert mesh.visible is False
    assert mesh.orientation == "rightHanded"  # uniform: clips give time samples only
    assert mesh.points_time_varying is False


HIERARCHY = """#usda 1.0
def Xform "Hidden" (
)
{
    token visibility = "invisible"
    def "Typeless"
    {
        def Mesh "M" {}
    }
}
def Xform "Proxy"
{
    uniform token purpose = "proxy"
    def "Typeless"
    {
        def Mesh "M" {}
        def Mesh "Guide"
        {
            uniform token purpose = "guide"
        }
    }
}
def Scope "Plain"
{
    def Mesh "M"
    {
        token visibility = "invisible"
    }
    def Mesh "N" {}
}
def Mesh "Root" {}
"""


def test_visibility_and_purpose_through_parents_and_typeless_prims(tmp_path: Path) -> None:
    scene = _scene(tmp_path, HIERARCHY)
    stage = Usd.Stage.Open(str(tmp_path / "s.usda"))
    want = {  # by hand: USD's rules (an invisible ancestor hides; purpose is inherited)
        "/Hidden/Typeless/M": (False, "default"),
        "/Proxy/Typeless/M": (True, "proxy"),
        "/Proxy/Typeless/Guide": (True, "guide"),
        "/Plain/M": (False, "default"),
        "/Plain/N": (True, "default"),
        "/Root": (True, "default"),
    }
    got = {m.path: (m.visible, m.purpose) for m in scene.meshes}
    assert got == want
    for path, (visible, purpose) in want.items():  # and USD's own uncached calls agree
        img = UsdGeom.Imageable(stage.GetPrimAtPath(path))
        assert (img.ComputeVisibility() != UsdGeom.Tokens.invisible) == visible
        assert str(img.ComputePurpose()) == purpose


SAMPLED = """#usda 1.0
def Mesh "Static"
{
    float3[] extent = [(0, 0, 0), (1, 1, 1)]
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}
def Mesh "OneSample"
{
    float3[] extent.timeSamples = { 5: [(0, 0, 0), (2, 2, 2)] }
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points.timeSamples = { 5: [(0, 0, 0), (2, 0, 0), (0, 2, 0)] }
}
def Mesh "Moving"
{
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points.timeSamples = {
        1: [(0, 0, 0), (3, 0, 0), (0, 3, 0)],
        2: [(0, 0, 0), (4, 0, 0), (0, 4, 0)],
    }
}
"""


@pytest.mark.parametrize("time", [None, 2.0])
def test_sampled_values_are_read_at_the_time(tmp_path: Path, time: float | None) -> None:
    """A stage with time samples is read at the time asked: one sample (which USD does not
    call time-varying) still gives its value, not the (absent) default one."""
    scene = _scene(tmp_path, SAMPLED, time=time)
    one = _mesh(scene, "/OneSample")
    np.testing.assert_array_equal(one.authored_extent, [[0, 0, 0], [2, 2, 2]])
    np.testing.assert_array_equal(one.points[1], [2, 0, 0])
    assert one.points_time_varying is False
    moving = _mesh(scene, "/Moving")
    np.testing.assert_array_equal(moving.points[1], [3, 0, 0] if time is None else [4, 0, 0])
    assert moving.points_time_varying is True
    static = _mesh(scene, "/Static")
    np.testing.assert_array_equal(static.authored_extent, [[0, 0, 0], [1, 1, 1]])
    assert static.points_time_varying is False


UNAUTHORED = """#usda 1.0
def Mesh "Fallbacks"
{
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}
def Mesh "Authored"
{
    uniform token orientation = "leftHanded"
    uniform token subdivisionScheme = "none"
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    normal3f[] normals = None
    float3[] primvars:normals = [(0, 0, 1)] (interpolation = "constant")
    color3f[] primvars:displayColor = [(1, 0, 0)]
    texCoord2f[] primvars:st = [(0, 0), (1, 0), (0, 1)] (interpolation = "vertex")
}
def Mesh "Blocked"
{
    normal3f[] normals = None
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
}
"""


def test_unauthored_attributes_read_as_their_fallbacks(tmp_path: Path) -> None:
    scene = _scene(tmp_path, UNAUTHORED)
    plain = _mesh(scene, "/Fallbacks")
    assert (plain.orientation, plain.subdivision_scheme) == ("rightHanded", "catmullClark")
    assert plain.normals is None
    assert plain.display_color is None
    assert plain.authored_extent is None
    assert plain.world_bounds is None
    assert dict(plain.texcoords) == {}
    assert dict(plain.primvar_means) == {}
    authored = _mesh(scene, "/Authored")
    assert (authored.orientation, authored.subdivision_scheme) == ("leftHanded", "none")
    normals = authored.normals
    assert normals is not None
    assert (normals.name, normals.type_name, normals.interpolation) == (
        "primvars:normals",
        "float3[]",
        "constant",
    )
    assert authored.display_color is not None
    np.testing.assert_array_equal(authored.display_color.values, [[1, 0, 0]])
    assert list(authored.texcoords) == ["st"]
    assert _mesh(scene, "/Blocked").normals is None  # a blocked value is no value


BINDINGS = """#usda 1.0
def Xform "World" (
    prepend apiSchemas = ["MaterialBindingAPI", "CollectionAPI:set"]
)
{
    rel material:binding = </World/Looks/Parent>
    rel material:binding:collection:preview:Set = [</World.collection:set>, </World/Looks/Coll>]
    uniform token collection:set:expansionRule = "expandPrims"
    rel collection:set:includes = </World/InSet>
    def Scope "Looks"
    {
        def Material "Parent" {}
        def Material "Own" {}
        def Material "Coll" {}
        def Material "Preview" {}
        def Material "Part" {}
    }
    def Mesh "Inherits" {}
    def Mesh "InSet" {}
    def Mesh "Own" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        rel material:binding = </World/Looks/Own> (bindMaterialAs = "strongerThanDescendants")
        rel material:binding:preview = </World/Looks/Preview>
    }
    def Mesh "NoApi"
    {
        rel material:binding = </World/Looks/Own>
    }
    def Mesh "Dangling" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        rel material:binding = </World/Looks/Missing>
    }
    def Mesh "Split"
    {
        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        def GeomSubset "Half" (prepend apiSchemas = ["MaterialBindingAPI"])
        {
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices = [1]
            rel material:binding = </World/Looks/Part>
        }
    }
}
"""


def test_bindings_resolved_together_are_those_resolved_alone(tmp_path: Path) -> None:
    scene = _scene(tmp_path, BINDINGS)
    stage = Usd.Stage.Open(str(tmp_path / "s.usda"))
    by_path = {m.path: m for m in scene.meshes}
    for path, mesh in by_path.items():
        assert mesh.binding == binding_of(stage.GetPrimAtPath(path)), path
        for subset in mesh.subsets:
            assert subset.binding == binding_of(stage.GetPrimAtPath(subset.path)), subset.path
    # and by hand
    assert by_path["/World/Inherits"].material == "/World/Looks/Parent"
    coll = by_path["/World/InSet"].binding
    assert coll is not None
    assert (coll.material, coll.via, coll.purpose) == ("/World/Looks/Coll", "collection", "preview")
    assert coll.holder == "/World"
    own = by_path["/World/Own"].binding
    assert own is not None
    assert (own.material, own.purpose, own.api_applied) == ("/World/Looks/Preview", "preview", True)
    no_api = by_path["/World/NoApi"].binding
    assert no_api is not None
    assert no_api.api_applied is False
    dangling = by_path["/World/Dangling"].binding
    assert dangling is not None
    assert (dangling.material, dangling.target) == (None, "/World/Looks/Missing")
    (half,) = by_path["/World/Split"].subsets
    assert half.material == "/World/Looks/Part"
    assert by_path["/World/Split"].material == "/World/Looks/Parent"


def test_binding_warnings_are_kept_in_a_stable_order(tmp_path: Path) -> None:
    """USD warns about each binding without MaterialBindingAPI from its worker threads; the
    stage record keeps those warnings sorted, so two reads of a stage are equal."""
    meshes = "\n".join(
        f'    def Mesh "M{i:03d}"\n    {{\n        rel material:binding = </World/Look>\n    }}'
        for i in range(64)
    )
    text = f'#usda 1.0\ndef Xform "World"\n{{\n    def Material "Look" {{}}\n{meshes}\n}}\n'
    first = _scene(tmp_path, text).stage.diagnostics
    second = _scene(tmp_path, text).stage.diagnostics
    warned = [d.message for d in first if "MaterialBindingAPI is not applied" in d.message]
    assert len(warned) == 64
    assert warned == sorted(warned)
    assert first == second


def test_a_deep_hierarchy_is_read_in_one_step_per_level(tmp_path: Path) -> None:
    """1,500 levels (past Python's recursion limit): an ancestor's purpose and another's
    visibility reach the leaf mesh, through a typeless prim, as USD computes them."""
    levels = []
    for i in range(1500):
        kind = "" if i == 800 else "Xform "
        body = ""
        if i == 10:
            body = '    uniform token purpose = "render"\n'
        if i == 700:
            body = '    token visibility = "invisible"\n'
        levels.append(f'def {kind}"L{i}"\n{{\n{body}')
    leaf = 'def Mesh "Leaf"\n{\n}\n'
    text = "#usda 1.0\n" + "".join(levels) + leaf + "}\n" * len(levels)
    scene = _scene(tmp_path, text)
    (mesh,) = scene.meshes
    assert (mesh.visible, mesh.purpose) == (False, "render")
    stage = Usd.Stage.Open(str(tmp_path / "s.usda"))
    img = UsdGeom.Imageable(stage.GetPrimAtPath(mesh.path))
    assert img.ComputeVisibility() == UsdGeom.Tokens.invisible
    assert img.ComputePurpose() == "render"
