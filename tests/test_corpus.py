"""Real stages written by others (../shared/corpus): every one loads, lints and normalizes.

Skipped with a reason when the corpus folder is absent (a user's clone); CI has it.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import Counter
from typing import Any

import pytest
from conftest import CORPUS, corpus_entry_stages, corpus_or_skip, validate

from usdlight.engine import lint_file
from usdlight.scene.extract import scene_from_stage
from usdlight.scene.serialize import scene_to_dict
from usdlight.stage import open_stage

pytestmark = pytest.mark.corpus

ENTRY = corpus_entry_stages()


def test_manifest_lists_entry_stages() -> None:
    corpus_or_skip()
    assert len(ENTRY) >= 30, "MANIFEST.md should list the corpus entry stages"


@pytest.mark.parametrize("rel", ENTRY or ["<no corpus>"])
def test_entry_stage_lints_and_normalizes(rel: str) -> None:
    corpus = corpus_or_skip()
    path = str(corpus / rel)
    result = lint_file(path)
    crashes = [f for f in result.findings if f.code in ("INT000", "STG001")]
    assert crashes == [], crashes
    document = scene_to_dict(scene_from_stage(open_stage(path)))
    validate(document, "scene")
    validate(
        {
            "schema": "usdlight.report/1",
            "tool": {"name": "usdlight", "version": "0"},
            "summary": {"error": 0, "warning": 0, "info": 0, "stages": 1},
            "stages": [result.to_dict()],
        },
        "report",
    )


def test_whole_corpus_through_the_cli_without_traceback() -> None:
    corpus = corpus_or_skip()
    proc = subprocess.run(
        [sys.executable, "-m", "usdlight", "lint", str(corpus), "--format", "json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr == "", "USD diagnostics must be captured as findings, not printed"
    doc = json.loads(proc.stdout)
    validate(doc, "report")
    assert doc["summary"]["stages"] == len(list(CORPUS.rglob("*.usd*")))
    codes = {f["code"] for s in doc["stages"] for f in s["findings"]}
    assert "INT000" not in codes


def test_mtlx_document_is_read() -> None:
    """mxLights.usda references a .mtlx document usd-core cannot read: usdlight reads it with
    MaterialX, so no STG004, and the bound standard_surface (no inputs authored) normalizes to
    its defaults: base 0.8 x (1 - F0 0.04) = 0.768, roughness 0.2 -> p = (2/0.04^2 - 2)/4 = 312."""
    corpus = corpus_or_skip()
    from usdlight.scene.normalize import normalized_materials

    rel = "OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLMaterialXBasic/mxLights.usda"
    found = {f.code for f in lint_file(str(corpus / rel)).findings}
    assert "STG004" not in found
    assert "MAT208" not in found
    scene = scene_from_stage(open_stage(str(corpus / rel)))
    mats = normalized_materials(scene)
    white = mats.materials["/Materials/MaterialX/Materials/Default_White"].material
    assert white.kd == pytest.approx((0.768, 0.768, 0.768))
    assert white.p == pytest.approx(312.0)
    bound = {m.path: m.material for m in mats.meshes}
    assert bound["/MaterialXSphere"] == "/Materials/MaterialX/Materials/Default_White"


def test_known_corpus_findings() -> None:
    """Findings a TD would agree with, checked by reading the files (see MANIFEST.md)."""
    corpus = corpus_or_skip()
    expect = {
        # usdc 0.7.0 crate: USD warns that future versions will not read it
        "tinyusdz/models/suzanne.usdc": ("STG005", None),
        # the root layer authors neither upAxis nor metersPerUnit
        "OpenUSD/pxr/usd/usdLux/testenv/testUsdLuxLightListAPI/root.usda": ("STG003", None),
    }
    for rel, (code, prim) in expect.items():
        found = {(f.code, f.location.prim) for f in lint_file(str(corpus / rel)).findings}
        assert (code, prim) in found, (rel, found)


def test_known_corpus_light_findings() -> None:
    """LUX findings a lighting TD would agree with, checked against the files by hand."""
    corpus = corpus_or_skip()
    cases = [
        # torch lights authored with exposure/radius/colorTemperature without inputs:
        (
            "OpenUSD/pxr/usd/usdLux/testenv/testUsdLuxLightListAPI/root.usda",
            "LUX101",
            "/World/Geo/torch_1/light",
        ),
        # a typed "DirectionalLight" prim: no UsdLux schema behind it
        (
            "OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLDisplacement/"
            "testUsdImagingGLDisplacement.usda",
            "LUX102",
            "/Light",
        ),
        # two distant lights 50 degrees wide
        (
            "OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLMaterialXBasic/"
            "mxLights.usda",
            "LUX105",
            "/lights/DistantLight1",
        ),
        # one of every UsdLux type, including a portal and a plugin light
        ("maya-usd/test/testSamples/material/materialAssignment.usda", "LUX102", "/PortalLight1"),
        ("maya-usd/test/testSamples/material/materialAssignment.usda", "LUX103", "/CylinderLight1"),
        # a spot with an IES profile
        ("arnold-usd/testsuite/test_1316/data/test.usda", "LUX102", "/lights/IES_light"),
    ]
    for rel, code, prim in cases:
        found = {(f.code, f.location.prim) for f in lint_file(str(corpus / rel)).findings}
        assert (code, prim) in found, (rel, sorted(found))


def test_every_corpus_light_type_normalizes() -> None:
    corpus = corpus_or_skip()
    forms: dict[str, set[str]] = {}
    for rel in ENTRY:
        doc = scene_to_dict(scene_from_stage(open_stage(str(corpus / rel))))
        for light in doc["lights"]:
            forms.setdefault(light["source_type"], set()).add(light["form"])
        for dome in doc["ambient_sources"]:
            forms.setdefault(dome["source_type"], set()).add("ambient")
    # MANIFEST.md: the corpus holds every UsdLux type; each lands in the form MODEL.md names
    assert forms["DistantLight"] == {"directional"}
    assert forms["SphereLight"] <= {"point", "spot"}
    assert forms["DiskLight"] == {"spot"}
    assert forms["RectLight"] == {"spot"}
    assert forms["CylinderLight"] == {"point"}
    assert forms["DomeLight"] == {"ambient"}
    assert forms["DomeLight_1"] == {"ambient"}
    assert forms["MeshLightAPI"] == {"point"}
    assert forms["PortalLight"] == {"none"}
    assert forms["PluginLight"] == {"none"}


def _materials(rel: str) -> Any:
    from usdlight.scene.normalize import normalized_materials

    return normalized_materials(scene_from_stage(open_stage(str(CORPUS / rel))))


def test_every_corpus_material_normalizes() -> None:
    """MANIFEST.md: UsdPreviewSurface 76, MaterialX 18, Arnold 6, MDL 4, empty 1."""
    corpus_or_skip()
    sources: Counter[str] = Counter()
    statuses: Counter[str] = Counter()
    for rel in corpus_entry_stages():
        for m in _materials(rel).materials.values():
            sources[m.material.source] += 1
            statuses.update(t.status for t in m.textures)
            values = [*m.material.kd, *m.material.ks, *m.material.emission, m.material.p]
            assert all(math.isfinite(v) and v >= 0 for v in values), m.path
    assert sources["UsdPreviewSurface"] == 76
    # 17 of the 18 MaterialX surfaces authored in USD map; the 18th is a bare ND_surface over a
    # procedural BSDF graph (ramplr, fractal3d), MAT202. Three more come from mxLights' .mtlx
    # document. The other 11 are Arnold, MDL and the empty one.
    assert sources["MaterialX"] == 20
    assert sources["unsupported"] == 6 + 4 + 1 + 1
    # every texture the corpus uses is read, including those inside .usdz packages
    assert statuses == {"read": 79}


def test_cornell_box_materials_by_hand() -> None:
    """cornell-box: red diffuse (0.63, 0.065, 0.05), roughness 1; the light emits (17, 12, 4)
    with UsdPreviewSurface fallbacks otherwise. The MaterialX authoring must agree."""
    corpus_or_skip()
    for variant in ("usdpreviewsurface", "mtlx-usdshade"):
        mats = _materials(f"pablode_usd-assets/cornell-box/{variant}/cornell-box.usda").materials
        red = mats["/cornell_box/materials/red"].material
        assert red.kd == pytest.approx((0.63 * 0.96, 0.065 * 0.96, 0.05 * 0.96), rel=1e-6)
        assert red.ks == pytest.approx((0.04,) * 3, rel=1e-6)
        assert (red.p, red.p_blinn) == (0.0, 0.0)  # roughness 1
        light = mats["/cornell_box/materials/light"].material
        assert light.emission == pytest.approx((17.0, 12.0, 4.0))
        assert light.kd == pytest.approx((0.1728,) * 3, rel=1e-6)  # 0.18 * 0.96
        assert light.p == pytest.approx(7.5)  # roughness 0.5 fallback


def test_known_corpus_material_findings() -> None:
    """MAT findings a lookdev TD would agree with, checked against the files by hand."""
    corpus = corpus_or_skip()
    cases = [
        # the ground binds </scene/mtl/ground>; the material is called groundMat
        ("maya-usd/test/testSamples/UsdPreviewSurface/TestOpacityThreshold.usda", "MAT208",
         "/scene/geo/ground"),
        # kaolin writes bindings without MaterialBindingAPI
        ("kaolin/tests/samples/io/armchair.usdz", "MAT209", None),
        # Teapot's subsets bind Ceramic but have no familyName
        ("usd-wg_assets/full_assets/Teapot/Teapot.usd", "MAT211", "/Teapot/Geometry/Body"),
        # an Arnold-only material
        ("arnold-usd/testsuite/test_2145/data/test.usda", "MAT202", None),
        # /Material1 has an unconnected surface output
        ("maya-usd/test/testSamples/material/materialAssignment.usda", "MAT205", "/Material1"),
        # MDL only
        ("pablode_usd-assets/cornell-box/mdl/cornell-box.usda", "MAT202", None),
        # a mesh with no binding and no displayColor
        ("tinyusdz/models/suzanne.usdc", "MAT201", None),
    ]  # fmt: skip
    for rel, code, prim in cases:
        found = [f for f in lint_file(str(corpus / rel)).findings if f.code == code]
        assert found, (rel, code)
        if prim is not None:
            assert prim in {f.location.prim for f in found}, (rel, code, found)


def test_corpus_geo_errors_are_the_known_defects() -> None:
    """Every GEO error in the corpus, checked by reading the files: a cube with one constant
    normal (its bottom face opposes it), arnold's indexed normals whose 4 values serve the -X
    side with +X normals, and normalsTypes.usda's deliberately mistyped normals."""
    corpus = corpus_or_skip()
    expected = {
        ("OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLNormals/testNormals.usda",
         "GEO304", "/R/Cube_ConstantNormals/M"),
        ("arnold-usd/testsuite/test_1483/data/test.usda", "GEO304",
         "/Cubes/PrimvarsNormals/Indexed/PrimvarNormalsIndexedVertexReduced"),
    }  # fmt: skip
    found = set()
    for rel in corpus_entry_stages():
        for f in lint_file(str(corpus / rel)).findings:
            if f.code.startswith("GEO") and f.severity.value == "error":
                if rel.endswith("normalsTypes.usda"):
                    assert f.code == "GEO311", f
                    continue
                found.add((rel, f.code, f.location.prim))
    assert found == expected


def test_corpus_non_manifold_counts_match_pymeshlab() -> None:
    """The car kit's triangle meshes: non-manifold edges and vertices counted exactly as
    pymeshlab's topological measures count them (an independent implementation)."""
    import numpy as np
    import pymeshlab

    from usdlight.scene.mesh_checks import check_mesh

    corpus = corpus_or_skip()
    kit = "usd-wg_assets/full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles"
    for rel in ("sedan/geo/sedanGeo.usda", "4wd/geo/4wdGeo.usd", "formula/geo/formulaGeo.usda",
                "truckFlat/geo/flatTruckGeo.usd"):  # fmt: skip
        for mesh in scene_from_stage(open_stage(str(corpus / kit / rel))).meshes:
            if not bool(np.all(mesh.face_vertex_counts == 3)):
                continue
            ours = check_mesh(mesh)
            ms = pymeshlab.MeshSet()
            tri = np.asarray(mesh.face_vertex_indices, dtype=np.int32).reshape(-1, 3)
            ms.add_mesh(pymeshlab.Mesh(np.asarray(mesh.points, dtype=np.float64), tri))
            theirs = ms.get_topological_measures()
            # pymeshlab's edge count over-counts (see test_mesh_checks): compare "any"
            assert bool(ours.nonmanifold_edges) == bool(theirs["non_two_manifold_edges"]), rel
            assert ours.nonmanifold_vertices.count == theirs["non_two_manifold_vertices"], rel
