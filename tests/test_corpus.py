"""Real stages written by others (../shared/corpus): every one loads, lints and normalizes.

Skipped with a reason when the corpus folder is absent (a user's clone); CI has it.
"""

from __future__ import annotations

import json
import subprocess
import sys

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


def test_known_corpus_findings() -> None:
    """Findings a TD would agree with, checked by reading the files (see MANIFEST.md)."""
    corpus = corpus_or_skip()
    expect = {
        # references a .mtlx document; usd-core has no MaterialX file format
        "OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLMaterialXBasic/"
        "mxLights.usda": ("STG004", "/Materials/MaterialX"),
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
