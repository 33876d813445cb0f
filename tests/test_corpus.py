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
