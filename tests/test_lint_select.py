"""`lint --select`: a lint reads only what its selected rules need (issue 16).

`--select LUX` and `--select MAT` read no mesh point or normal array and run no mesh check;
`--select GEO` opens no texture and normalizes no material; OpenUSD's validators run only
for the USD4xx rules. Shown three ways: a `.usdc` whose arrays cannot be read (a count
header claims 2^40 elements: USD raises when the array is read, so a lint that reads it
says STG001 and one that does not never notices), readers patched to count their calls,
and, over every sample and corpus stage, a selected lint's findings equal to the full
lint's of the same codes (once, and over every time sample).
"""

from __future__ import annotations

import dataclasses
import struct
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import CORPUS, SAMPLES, corpus_entry_stages
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, Vt

from usdlight import engine
from usdlight.analysis import NotRead, stage_analysis
from usdlight.config import Config
from usdlight.engine import lint_file, reads_of, rule_reads, run_rules
from usdlight.findings import Finding
from usdlight.rules import all_rules, get
from usdlight.scene import extract
from usdlight.scene.model import READ_ALL, Scene
from usdlight.stage import open_stage

FAMILIES = ("STG", "LUX", "MAT", "GEO", "USD")
HEADER = """#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)
"""
MESH_ARRAYS = ("mesh_points", "mesh_normals", "mesh_topology")


def _select(*codes: str) -> Config:
    return dataclasses.replace(Config(), select=codes)


def _codes(findings: Any) -> list[tuple[str, str | None]]:
    return [(f.code, f.location.prim) for f in findings]


# --------------------------------------------------------------------------- what each reads


def test_each_family_reads_what_its_docs_say() -> None:
    """The engine's per-family statement (engine.py's module docs), rule by rule."""
    for rule in all_rules():
        reads = rule_reads(rule)
        if rule.family == "LUX":
            unread = (*MESH_ARRAYS, "mesh_primvars", "mesh_bindings", "materials")
            assert reads.lights, rule.code
        elif rule.family == "MAT":
            unread = ("mesh_points", "mesh_normals", "lights")
            assert reads.materials, rule.code
            assert reads.mesh_bindings, rule.code
            assert reads.mesh_topology, rule.code
        elif rule.family == "GEO":
            unread = ("mesh_primvars", "mesh_bindings", "lights", "materials", "cameras")
            if rule.code != "GEO313":  # the geometry not drawn: always read
                assert all(getattr(reads, f) for f in MESH_ARRAYS), rule.code
        else:
            unread = ()
        assert not [f for f in unread if getattr(reads, f)], rule.code
        # OpenUSD's validators run for the USD4xx rules, and only for them
        assert reads.usd_validation == (rule.family == "USD"), rule.code
    assert not reads_of(r for r in all_rules() if r.family != "USD").usd_validation


def test_every_record_type_says_what_it_needs_read() -> None:
    """A record type added to `_SOURCES` without a `_TARGET_READS` row would read nothing."""
    assert set(engine._SOURCES) - {Scene} <= set(engine._TARGET_READS)


def test_a_rule_may_declare_what_it_reads() -> None:
    rule = get("GEO313")
    assert rule is not None
    declared = dataclasses.replace(rule, reads=READ_ALL)
    assert rule_reads(declared) == READ_ALL
    assert rule_reads(rule) != READ_ALL


# --------------------------------------------------------------------------- unreadable arrays

INDICES, FACES, POINTS, NORMALS = 4098, 1366, 1031, 523
"""The mesh's array lengths: numbers no other uint64 of the small file equals, so each
array's count header is found by value."""
HUGE = 2**40


def _lying_crate(folder: Path, lying: tuple[int, ...]) -> Path:
    """A `.usdc`: one mesh (no material, no displayColor) with the arrays above, whose count
    headers in `lying` claim 2^40 elements, and a SphereLight of intensity -5."""
    path = folder / "arrays.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    mesh = UsdGeom.Mesh.Define(stage, "/World/Mesh")
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([i % POINTS for i in range(INDICES)]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * FACES))
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(i * 0.5, i % 7, 2.0) for i in range(POINTS)]))
    mesh.CreateNormalsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 1, 0)] * NORMALS))
    UsdLux.SphereLight.Define(stage, "/World/Key").CreateIntensityAttr(-5.0)
    stage.Save()
    data = bytearray(path.read_bytes())
    for count in lying:
        at = data.find(struct.pack("<Q", count))
        assert at > 0
        struct.pack_into("<Q", data, at, HUGE)
    out = folder / f"lying_{'_'.join(map(str, lying)) or 'none'}.usdc"
    out.write_bytes(bytes(data))
    return out


LIGHT_FINDINGS = [("LUX102", "/World/Key"), ("LUX104", "/World/Key")]
"""A negative intensity: out of range (LUX104, 0 used), and so a light switched off (LUX102)."""
UNREADABLE = [("STG001", None)]


@pytest.mark.parametrize(
    ("lying", "expected"),
    [
        ((), {"ALL": None, "LUX": LIGHT_FINDINGS, "MAT": [("MAT201", "/World/Mesh")]}),
        ((POINTS, NORMALS), {"ALL": UNREADABLE, "LUX": LIGHT_FINDINGS, "GEO": UNREADABLE,
                             "MAT": [("MAT201", "/World/Mesh")]}),
        ((INDICES, FACES, POINTS, NORMALS), {"ALL": UNREADABLE, "LUX": LIGHT_FINDINGS,
                                             "GEO": UNREADABLE, "MAT": UNREADABLE}),
    ],
)  # fmt: skip
def test_a_lint_that_does_not_read_an_array_never_meets_it(
    tmp_path: Path, lying: tuple[int, ...], expected: dict[str, Any]
) -> None:
    """Reading a lying array raises (the full lint's STG001): `--select LUX` reads neither
    points, normals nor faces; `--select MAT` reads the faces (how many a material covers)
    but no point or normal; `--select GEO` reads them all."""
    path = str(_lying_crate(tmp_path, lying))
    for selection, codes in expected.items():
        found = _codes(lint_file(path, _select(selection)).findings)
        if codes is None:  # the readable file: every family's findings, the light's among them
            assert set(LIGHT_FINDINGS) <= set(found)
            assert ("MAT201", "/World/Mesh") in found
            assert [c for c, _ in found if c.startswith("GEO")]
        else:
            assert found == codes, selection


# --------------------------------------------------------------------------- counted reads

TEXTURED = (
    HEADER
    + """def Xform "World"
{
    def Mesh "Cube" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        float3[] extent = [(-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)]
        int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]
        int[] faceVertexIndices = [4, 5, 6, 7, 1, 0, 3, 2, 5, 1, 2, 6,
                                   0, 4, 7, 3, 7, 6, 2, 3, 0, 1, 5, 4]
        rel material:binding = </World/Checker>
        point3f[] points = [(-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (0.5, 0.5, -0.5),
                            (-0.5, 0.5, -0.5), (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5),
                            (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5)]
        normal3f[] normals = [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)] (
            interpolation = "vertex"
        )
        texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1),
                                    (0, 0), (1, 0), (1, 1), (0, 1)] (interpolation = "vertex")
        uniform token subdivisionScheme = "none"
    }
    def Material "Checker"
    {
        token outputs:surface.connect = </World/Checker/Surface.outputs:surface>
        def Shader "Surface"
        {
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor.connect = </World/Checker/Diffuse.outputs:rgb>
            token outputs:surface
        }
        def Shader "Diffuse"
        {
            uniform token info:id = "UsdUVTexture"
            asset inputs:file = @TEXTURE@
            float3 outputs:rgb
        }
    }
    def SphereLight "Key"
    {
        float inputs:intensity = -5
    }
}
"""
)
"""A textured cube (its normals too few: GEO303) and a light out of range (LUX104)."""


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    """Every reader and deriver a lint may call, counted: mesh arrays, mesh checks, material
    networks and their normalization, texture opens, OpenUSD's validators."""
    from usdlight import imageio, textures
    from usdlight.scene import mesh_checks, normalize
    from usdlight.scene.extract import driver, meshes

    calls: Counter[str] = Counter()

    def count(owner: Any, name: str, label: str) -> None:
        real = getattr(owner, name)

        def wrapped(*args: Any, **kwargs: Any) -> Any:
            calls[label] += 1
            return real(*args, **kwargs)

        monkeypatch.setattr(owner, name, wrapped)

    count(extract, "mesh_from_prim", "mesh records")
    count(extract, "_mesh_points", "points")
    count(extract, "_mesh_normals", "normals")
    count(meshes, "int_values", "int arrays")  # faces, and GeomSubsets' indices
    count(meshes, "texcoords_of", "primvars")
    count(mesh_checks, "check_meshes", "mesh checks")
    count(driver, "material_from_prim", "material networks")
    count(normalize, "normalized_materials", "material normalization")
    count(normalize, "normalized_lights", "light normalization")
    count(textures, "open_image", "texture opens")
    count(imageio, "open_image", "image opens")
    count(imageio, "read_image", "image reads")
    count(driver, "validation_records", "OpenUSD validators")
    return calls


def _textured(tmp_path: Path) -> str:
    texture = (SAMPLES / "mat" / "textures" / "checker.png").resolve()
    path = tmp_path / "textured.usda"
    path.write_text(TEXTURED.replace("TEXTURE", str(texture)))
    return str(path)


def test_select_reads_only_what_the_family_needs(tmp_path: Path, counted: Counter[str]) -> None:
    path = _textured(tmp_path)
    full = lint_file(path).findings
    assert {"GEO303", "LUX104"} <= {f.code for f in full}
    assert all(counted[k] for k in ("points", "normals", "mesh checks", "texture opens",
                                    "material normalization", "OpenUSD validators"))  # fmt: skip

    counted.clear()
    lux = lint_file(path, _select("LUX")).findings
    assert lux == tuple(f for f in full if f.code.startswith("LUX"))
    assert counted["light normalization"] == 1
    for unread in ("points", "normals", "int arrays", "primvars", "mesh checks",
                   "material networks", "material normalization", "texture opens",
                   "OpenUSD validators"):  # fmt: skip
        assert counted[unread] == 0, unread

    counted.clear()
    mat = lint_file(path, _select("MAT")).findings
    assert mat == tuple(f for f in full if f.code.startswith("MAT"))
    assert counted["texture opens"] >= 1
    assert counted["material normalization"] == 1
    for unread in ("points", "normals", "mesh checks", "light normalization"):
        assert counted[unread] == 0, unread

    counted.clear()
    geo = lint_file(path, _select("GEO")).findings
    assert geo == tuple(f for f in full if f.code.startswith("GEO"))
    assert counted["points"] == counted["normals"] == counted["mesh checks"] == 1
    for unread in ("texture opens", "image opens", "image reads", "material networks",
                   "material normalization", "light normalization", "primvars",
                   "OpenUSD validators"):  # fmt: skip
        assert counted[unread] == 0, unread


def test_a_derived_value_a_scene_was_not_read_for_raises(tmp_path: Path) -> None:
    """A rule run on a scene read without what it needs crashes loudly (INT000), never
    computes from the empty part."""
    path = _textured(tmp_path)
    lux = reads_of(r for r in all_rules() if r.family == "LUX")
    geo301 = get("GEO301")
    assert geo301 is not None
    with stage_analysis(open_stage(path), None, lux) as analysis:
        assert analysis.scene.meshes[0].points.shape == (0, 3)
        with pytest.raises(NotRead, match="mesh_points"):
            _ = analysis.mesh_checks
        found = run_rules(analysis, [geo301], Config())
    assert [(f.code, f.data.get("rule")) for f in found] == [("INT000", "GEO301")]


# --------------------------------------------------------------------------- emitting meshes

EMITTERS = (
    HEADER
    + """def Xform "World"
{
    def Mesh "Panel" (prepend apiSchemas = ["MeshLightAPI"])
    {
        float3[] extent = [(-1, 0, -1), (1, 0, 1)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)]
        float inputs:intensity = 3
        uniform token subdivisionScheme = "none"
    }
    def Mesh "Target"
    {
        float3[] extent = [(0, 0, 0), (3, 0, 2)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(0, 0, 0), (0, 0, 2), (3, 0, 2), (3, 0, 0)]
        uniform token subdivisionScheme = "none"
    }
    def Mesh "Floor"
    {
        float3[] extent = [(-9, 0, -9), (9, 0, 9)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-9, 0, -9), (-9, 0, 9), (9, 0, 9), (9, 0, -9)]
        uniform token subdivisionScheme = "none"
    }
    def GeometryLight "Glow"
    {
        float inputs:intensity = 2
        rel geometry = </World/Target>
    }
}
"""
)
"""A MeshLightAPI panel (area 4), a GeometryLight on a 3 x 2 mesh (area 6), a floor."""


def test_the_meshes_lights_emit_from_are_read_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "emitters.usda"
    path.write_text(EMITTERS)
    read: list[str] = []
    real = extract._mesh_points

    def points(mesh: Any, t: Any) -> Any:
        read.append(str(mesh.GetPath()))
        return real(mesh, t)

    monkeypatch.setattr(extract, "_mesh_points", points)
    lux = reads_of(r for r in all_rules() if r.family == "LUX")
    with stage_analysis(open_stage(str(path)), None, lux) as analysis:
        # the GeometryLight's target is known once the light is read: a second read
        assert sorted(read) == ["/World/Panel", "/World/Panel", "/World/Target"]
        by_path = {n.raw.path: n for n in analysis.lights}
        floor = next(m for m in analysis.scene.meshes if m.path == "/World/Floor")
        assert floor.points.shape == (0, 3)
        assert floor.face_vertex_counts.size == 0
    # each emitting mesh becomes a point at its centroid, its falloff floor area / pi
    panel, glow = by_path["/World/Panel"].lights[0], by_path["/World/Glow"].lights[0]
    assert panel.falloff.d2_min == pytest.approx(4 / np.pi)
    assert glow.falloff.d2_min == pytest.approx(6 / np.pi)
    assert panel.position == pytest.approx((0.0, 0.0, 0.0))
    assert glow.position == pytest.approx((1.5, 0.0, 1.0))
    full = lint_file(str(path)).findings
    assert lint_file(str(path), _select("LUX")).findings == tuple(
        f for f in full if f.code.startswith("LUX")
    )


# --------------------------------------------------------------------------- world bounds

BOUNDS = (
    HEADER
    + """def Xform "World"
{
    def Mesh "Box" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        double3 xformOp:translate = (10, 0, 0)
        float3 xformOp:scale = (2, 2, 2)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]
        float3[] extent = [(-1, -1, -1), (1, 1, 1)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)]
    }
    def Mesh "NoExtent"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    }
    def Sphere "Ball"
    {
        double radius = 2
        double3 xformOp:translate = (0, 5, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def PointInstancer "Scatter"
    {
        point3f[] positions = [(0, 0, 0), (0, 0, 100)]
        int[] protoIndices = [0, 0]
        rel prototypes = </World/Scatter/Protos/Pebble>
        def Scope "Protos"
        {
            def Mesh "Pebble"
            {
                float3[] extent = [(0, 0, 0), (1, 1, 1)]
                int[] faceVertexCounts = [3]
                int[] faceVertexIndices = [0, 1, 2]
                point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 1)]
            }
        }
    }
}
"""
)


def test_world_bounds_come_from_the_extent_whatever_is_read(tmp_path: Path) -> None:
    """Worked by hand: the box [-1, 1]^3 scaled by 2 about its centre, then moved to x = 10;
    the sphere's schema extent [-2, 2]^3 moved up 5; the pebble's unit box at its two
    instances (z 0 and 100); no extent, no bounds."""
    path = tmp_path / "bounds.usda"
    path.write_text(BOUNDS)
    expected = {
        "/World/Box": [[8, -2, -2], [12, 2, 2]],
        "/World/Ball": [[-2, 3, -2], [2, 7, 2]],
        "/World/Scatter/Protos/Pebble": [[0, 0, 0], [1, 1, 101]],
        "/World/NoExtent": None,
    }
    lux = reads_of(r for r in all_rules() if r.family == "LUX")
    for reads in (READ_ALL, lux):
        scene = extract.scene_from_stage(open_stage(str(path)), None, reads)
        got = {m.path: m.world_bounds for m in scene.meshes}
        assert set(got) == set(expected)
        for mesh_path, box in expected.items():
            if box is None:
                assert got[mesh_path] is None
            else:
                np.testing.assert_allclose(got[mesh_path], box, atol=1e-9)


# --------------------------------------------------------------------------- every sample

LIGHT_AND_FLIP = SAMPLES / "prod" / "flip_at_frame_10.usda"


def _animated_light(tmp_path: Path) -> Path:
    """The flip sample (a sphere whose points and normals are sampled at frames 1-12) with a
    light whose intensity goes negative at frame 4."""
    stage = Usd.Stage.Open(str(LIGHT_AND_FLIP))
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.TransferContent(stage.GetRootLayer())
    out = Usd.Stage.Open(layer)
    light = UsdLux.SphereLight.Define(out, "/World/Key")
    attr = light.CreateIntensityAttr()
    for frame, value in ((1, 5.0), (4, -1.0), (6, 5.0)):
        attr.Set(value, Usd.TimeCode(frame))
    path = tmp_path / "flip_and_light.usda"
    layer.Export(str(path))
    return path


def test_time_all_with_select_lux_reads_no_mesh_sample(
    tmp_path: Path, counted: Counter[str]
) -> None:
    path = str(_animated_light(tmp_path))
    full = lint_file(path, time="all").findings
    assert counted["points"] == counted["normals"] == 12  # the base read, then frames 2-12
    assert ("GEO304", "/World/Ball") in _codes(full)
    counted.clear()
    lux = lint_file(path, _select("LUX"), time="all").findings
    assert counted["points"] == counted["normals"] == counted["mesh checks"] == 0
    assert counted["mesh records"] == 1  # the base read only, without its arrays
    assert lux == tuple(f for f in full if f.code.startswith("LUX"))
    negative = next(f for f in lux if f.code == "LUX104")
    assert negative.data["times"] == [4.0]


GEOMETRY_LIGHT = (
    HEADER
    + """def Xform "World"
{
    def Mesh "Panel"
    {
        float3[] extent = [(-1, 0, -1), (1, 0, 1)]
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)]
        normal3f[] normals = [(0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0)] (interpolation = "vertex")
        uniform token subdivisionScheme = "none"
        color3f[] primvars:displayColor = [(0.5, 0.5, 0.5)]
    }
    def GeometryLight "Glow"
    {
        float inputs:intensity.timeSamples = {1: 10, 2: 20}
        rel geometry = </World/Panel>
    }
}
"""
)


def test_time_all_keeps_the_mesh_a_varying_light_emits_from(tmp_path: Path) -> None:
    """At frame 2 only the light varies; its (static) mesh is still there for it: the light
    is approximated at both samples (LUX103), never 'not a readable mesh' (LUX102)."""
    path = tmp_path / "glow.usda"
    path.write_text(GEOMETRY_LIGHT)
    for config in (Config(), _select("LUX")):
        found = lint_file(str(path), config, time="all").findings
        assert _codes(found) == [("LUX103", "/World/Glow")]
        assert found[0].data["times"] == [1.0, 2.0]


def _family_findings(findings: tuple[Finding, ...], family: str) -> tuple[Finding, ...]:
    """The full lint's findings a `--select family` lint must give: the family's, a crash of
    one of its rules (INT000 names the rule), and STG001 (never ignored)."""
    return tuple(
        f
        for f in findings
        if f.code.startswith(family)
        or f.code == "STG001"
        or (f.code == "INT000" and str(f.data.get("rule", "")).startswith(family))
    )


def _stages() -> list[str]:
    samples = sorted(str(p.relative_to(SAMPLES)) for p in SAMPLES.rglob("*.usd*"))
    corpus = [f"corpus/{rel}" for rel in corpus_entry_stages()]
    return [f"samples/{s}" for s in samples if not s.endswith(".json")] + corpus


def _path(stage: str) -> str:
    kind, _, rel = stage.partition("/")
    return str((SAMPLES if kind == "samples" else CORPUS) / rel)


@pytest.mark.parametrize("stage", _stages())
def test_a_selected_lint_equals_the_full_lint_filtered(stage: str) -> None:
    path = _path(stage)
    full = lint_file(path).findings
    for family in FAMILIES:
        assert lint_file(path, _select(family)).findings == _family_findings(full, family), family


def test_over_every_sample_a_selected_lint_equals_the_full_lint_filtered() -> None:
    """`--time all` on every sample and corpus stage that has time samples (the others
    lint once, as above)."""
    checked = []
    for stage in _stages():
        path = _path(stage)
        try:
            sampled = bool(extract.TimeSampler(open_stage(path)).times)
        except Exception:  # a stage that does not open: the test above covers it
            continue
        if not sampled:
            continue
        checked.append(stage)
        full = lint_file(path, time="all").findings
        for family in FAMILIES:
            found = lint_file(path, _select(family), time="all").findings
            assert found == _family_findings(full, family), (stage, family)
    assert "samples/prod/flip_at_frame_10.usda" in checked
    assert len(checked) >= 4, checked
