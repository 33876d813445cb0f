"""STG rules: each fires on a bad case and stays quiet on a good one."""

from __future__ import annotations

from pathlib import Path

from usdlight.config import config_from_table
from usdlight.engine import lint_file

GOOD_META = """#usda 1.0
(
    upAxis = "Z"
    metersPerUnit = 1
)
def Xform "World"
{
}
"""


def codes(result) -> list[tuple[str, str | None]]:
    """(code, prim) of the STG findings (other families judge the same stages too)."""
    return [(f.code, f.location.prim) for f in result.findings if f.code.startswith("STG")]


def test_stg001_flags_garbage(tmp_path: Path) -> None:
    bad = tmp_path / "notes.usda"
    bad.write_text("these are my notes, not a stage\n")
    result = lint_file(str(bad))
    assert codes(result) == [("STG001", None)]
    assert result.findings[0].severity == "error"
    assert "notes.usda" in result.findings[0].message


def test_stg001_flags_empty_and_truncated(tmp_path: Path) -> None:
    from pxr import Usd, UsdGeom

    empty = tmp_path / "empty.usdc"
    empty.write_bytes(b"")
    good = tmp_path / "good.usdc"
    stage = Usd.Stage.CreateNew(str(good))
    UsdGeom.Mesh.Define(stage, "/M")
    stage.GetRootLayer().Save()
    data = good.read_bytes()
    cut = tmp_path / "cut.usdc"
    cut.write_bytes(data[: len(data) // 2])
    for path in (empty, cut):
        assert [f.code for f in lint_file(str(path)).findings] == ["STG001"]


def test_stg002_flags_missing_sublayer_and_reference(tmp_path: Path) -> None:
    stage = tmp_path / "shot.usda"
    stage.write_text(
        '#usda 1.0\n(\n    subLayers = [@./lighting.usda@]\n    upAxis = "Y"\n'
        "    metersPerUnit = 1\n)\n"
        'def Xform "Set" (\n    references = @./set.usda@</Set>\n)\n{\n}\n'
    )
    result = lint_file(str(stage))
    assert codes(result) == [("STG002", None), ("STG002", "/Set")]
    assert "lighting.usda" in result.findings[0].message
    assert str(tmp_path) not in result.findings[1].message, "paths are written relative"


def test_stg002_quiet_on_good_stage(lint_text) -> None:
    assert lint_text(GOOD_META).findings == ()


def test_stg003_flags_missing_meta(lint_text) -> None:
    result = lint_text('def Xform "World"\n{\n}\n')
    assert codes(result) == [("STG003", None)]
    assert result.findings[0].data["missing"] == ["upAxis", "metersPerUnit"]


def test_stg003_option_required(lint_text) -> None:
    cfg = config_from_table(
        {
            "rules": {
                "stage-metadata-missing": {"required": ["upAxis", "metersPerUnit", "defaultPrim"]}
            }
        }
    )
    result = lint_text(GOOD_META, cfg)
    assert codes(result) == [("STG003", None)]
    assert result.findings[0].data["missing"] == ["defaultPrim"]


def test_stg003_flags_unusable_value(lint_text) -> None:
    result = lint_text('#usda 1.0\n(\n    upAxis = "X"\n    metersPerUnit = 1\n)\n')
    assert codes(result) == [("STG003", None)]
    assert "neither Y nor Z" in result.findings[0].message


def test_stg004_flags_mtlx_reference(tmp_path: Path) -> None:
    # a readable document is read with MaterialX (no finding); this one is not XML
    (tmp_path / "look.mtlx").write_text("not xml at all\n")
    stage = tmp_path / "asset.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Material "Look" (\n    references = @./look.mtlx@</MaterialX>\n)\n{\n}\n'
    )
    assert codes(lint_file(str(stage))) == [("STG004", "/Look")]


def test_stg005_reports_usd_warnings() -> None:
    from usdlight.config import Config
    from usdlight.engine import run_rules
    from usdlight.rules import get
    from usdlight.scene.model import Diagnostic, Scene, StageMeta, StageRecord

    meta = StageMeta("Y", True, 1.0, True, None, None, None, 24.0, None)
    diags = (
        Diagnostic("warning", "Asset @a.usdc@ has deprecated version 0.7.0."),
        Diagnostic("warning", "Found material bindings on prim at path (/M) but ..."),
    )
    scene = Scene(stage=StageRecord("a.usda", "a.usda", meta, diags), time=None)
    rule = get("STG005")
    assert rule is not None
    findings = run_rules(scene, [rule], Config())
    assert [f.code for f in findings] == ["STG005"]
    assert findings[0].message == "USD reported: Asset @a.usdc@ has deprecated version 0.7.0."
    assert findings[0].data["count"] == 1  # the binding warning is MAT209's


def test_missing_binding_api_is_mat209_not_stg005(lint_text) -> None:
    text = GOOD_META + (
        'def Mesh "M"\n{\n    rel material:binding = </Looks/L>\n}\n'
        'def Scope "Looks"\n{\n    def Material "L"\n    {\n    }\n}\n'
    )
    result = lint_text(text)
    # USD's warning about the missing MaterialBindingAPI is MAT209's, not STG005's
    found = {f.code: f for f in result.findings}
    assert "STG005" not in found
    assert "MaterialBindingAPI" in found["MAT209"].message
