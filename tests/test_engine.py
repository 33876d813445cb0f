"""The engine: crashes become INT000, policy is applied once, output is sorted."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import SAMPLES

from usdlight.config import Config, config_from_table
from usdlight.engine import finalize_result, lint_file, lint_paths, run_rules
from usdlight.findings import Finding, Location, Severity
from usdlight.rules.base import Rule, RuleContext
from usdlight.scene.model import MeshRecord

TWO_MESHES = """#usda 1.0
(
    upAxis = "Y"
    metersPerUnit = 1
)
def Mesh "B"
{
}
def Mesh "A"
{
}
"""


def _exploding(mesh: MeshRecord, ctx: RuleContext) -> Iterator[Finding]:
    if mesh.path == "/B":
        raise ValueError("boom\nsecond line")
    yield ctx.finding(mesh.location("points"), "fine")


EXPLODING = Rule(
    code="TST001", name="test-explodes", target=MeshRecord, severity=Severity.WARNING, fn=_exploding
)


def test_rule_exception_becomes_int000(make_scene) -> None:
    scene = make_scene(TWO_MESHES)
    findings = run_rules(scene, [EXPLODING], Config())
    by_code = {(f.code, f.location.prim) for f in findings}
    assert by_code == {("TST001", "/A"), ("INT000", "/B")}
    crash = next(f for f in findings if f.code == "INT000")
    assert crash.severity is Severity.ERROR
    assert crash.data == {"rule": "TST001", "error": "ValueError: boom second line"}


def _finding(code: str, prim: str | None, sev: Severity = Severity.WARNING) -> Finding:
    return Finding(code=code, name="x", severity=sev, message="m", location=Location(prim=prim))


def test_findings_sorted_and_severity_overridden() -> None:
    cfg = config_from_table({"severity": {"STG": "info", "STG002": "error"}})
    result = finalize_result(
        "s.usda",
        [_finding("STG003", "/B"), _finding("STG002", "/A"), _finding("STG003", None)],
        cfg,
    )
    assert [(f.code, f.location.prim, f.severity) for f in result.findings] == [
        ("STG003", None, Severity.INFO),
        ("STG002", "/A", Severity.ERROR),  # the longer pattern wins
        ("STG003", "/B", Severity.INFO),
    ]


def test_max_findings_truncates() -> None:
    cfg = config_from_table({"max-findings": 1})
    result = finalize_result("s.usda", [_finding("STG003", "/B"), _finding("STG002", "/A")], cfg)
    assert result.truncated
    assert [f.location.prim for f in result.findings] == ["/A"]


def test_per_path_ignores(tmp_path: Path, monkeypatch) -> None:
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    for folder in (tmp_path, legacy):
        (folder / "a.usda").write_text('#usda 1.0\ndef Xform "W"\n{\n}\n')
    monkeypatch.chdir(tmp_path)
    cfg = config_from_table({"per-path-ignores": {"legacy/**": ["STG003"]}})
    report = lint_paths(["."], cfg)
    got = {Path(r.stage).as_posix(): [f.code for f in r.findings] for r in report.stages}
    assert got == {"a.usda": ["STG003"], "legacy/a.usda": []}


def test_folder_batch_goes_on_past_bad_files(tmp_path: Path) -> None:
    (tmp_path / "a_bad.usda").write_text("not usd")
    (tmp_path / "b_empty.usdc").write_bytes(b"")
    (tmp_path / "c_good.usda").write_text(TWO_MESHES)
    (tmp_path / "notes.txt").write_text("ignored: not a stage suffix")
    report = lint_paths([str(tmp_path)])
    assert [Path(r.stage).name for r in report.stages] == [
        "a_bad.usda",
        "b_empty.usdc",
        "c_good.usda",
    ]
    assert [[f.code for f in r.findings] for r in report.stages] == [["STG001"], ["STG001"], []]


def test_stg001_cannot_be_ignored(tmp_path: Path) -> None:
    """An unreadable stage is never silent, like INT000: ignoring STG001 in the config still
    reports it (a garbage file must not pass CI)."""
    bad = tmp_path / "bad.usda"
    bad.write_text("junk")
    result = lint_file(str(bad), config_from_table({"ignore": ["STG001"]}))
    assert [f.code for f in result.findings] == ["STG001"]


def _tri_usdc(tmp_path: Path) -> Path:
    from pxr import Usd, UsdGeom

    path = tmp_path / "tri.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/Tri")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    return path


def _scenes() -> int:
    import gc

    from usdlight.scene.model import Scene

    gc.collect()
    return sum(isinstance(o, Scene) for o in gc.get_objects())


def test_no_scene_outlives_its_lint(tmp_path: Path) -> None:
    """A scene kept past its stage's closing keeps views into the `.usdc` file alive, which
    USD then copies out: nothing of a lint's scene is kept once it has returned."""
    path = _tri_usdc(tmp_path)
    before = _scenes()
    result = lint_file(str(path))
    assert result.findings  # it did lint (no material on the mesh, at least)
    assert _scenes() == before


def test_stage_analysis_releases_the_scene_before_the_stage(tmp_path: Path) -> None:
    """`stage_analysis` computes each derived value once while the block runs, and leaves
    the analysis empty after it, however long the caller keeps the object."""
    from usdlight.analysis import stage_analysis
    from usdlight.stage import open_stage

    path = _tri_usdc(tmp_path)
    before = _scenes()
    opened = open_stage(str(path))
    with stage_analysis(opened, None) as analysis:
        assert analysis.scene.stage.path == str(path)
        assert analysis.mesh_checks is analysis.mesh_checks  # computed once, then kept
        assert [c.mesh.path for c in analysis.mesh_checks] == ["/Tri"]
    assert _scenes() == before  # released while `opened` still holds the stage
    with pytest.raises(RuntimeError, match="released"):
        analysis.scene  # noqa: B018
    assert "mesh_checks" not in vars(analysis)
    del opened


def test_stage_analysis_releases_when_the_block_raises(tmp_path: Path) -> None:
    from usdlight.analysis import stage_analysis
    from usdlight.stage import open_stage

    before = _scenes()
    opened = open_stage(str(_tri_usdc(tmp_path)))
    with pytest.raises(KeyError), stage_analysis(opened, None) as analysis:
        raise KeyError("inside the block")
    assert _scenes() == before
    with pytest.raises(RuntimeError):
        analysis.scene  # noqa: B018


def test_the_normalizers_keep_nothing(make_scene) -> None:
    """No hidden memo: each call computes afresh; an Analysis is what computes once."""
    from usdlight.analysis import Analysis
    from usdlight.scene.normalize import checked_meshes, normalized_materials

    scene = make_scene(TWO_MESHES)
    assert checked_meshes(scene) is not checked_meshes(scene)
    assert checked_meshes(scene) == checked_meshes(scene)
    assert normalized_materials(scene) is not normalized_materials(scene)
    analysis = Analysis(scene)
    assert analysis.materials is analysis.materials
    assert Analysis.of(analysis) is analysis
    assert Analysis.of(scene).scene is scene


def test_one_lint_normalizes_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every rule on normalized materials or mesh shading (two record types of one
    derived value) shares one normalization per lint; a second lint makes its own."""
    from usdlight.scene import normalize

    calls: list[str] = []
    real = normalize.normalized_materials

    def counting(scene: Any, target_space: str | None = None) -> Any:
        calls.append(scene.stage.path)
        return real(scene, target_space)

    monkeypatch.setattr(normalize, "normalized_materials", counting)
    path = str(SAMPLES / "mat/bad_out_of_range.usda")
    assert lint_file(path).findings
    assert calls == [path]
    lint_file(path)
    assert calls == [path, path]


def test_a_source_that_raises_is_one_int000(make_scene, monkeypatch: pytest.MonkeyPatch) -> None:
    """Derived records that cannot be computed are charged to the first rule needing them,
    once, on the stage; the rules on other record types still run."""
    from usdlight.rules import all_rules
    from usdlight.scene import normalize
    from usdlight.scene.mesh_checks import MeshChecks

    def broken(scene: Any) -> Any:
        raise RuntimeError("no checks\ntoday")

    monkeypatch.setattr(normalize, "checked_meshes", broken)
    on_checks = [r for r in all_rules() if r.target is MeshChecks]
    assert len(on_checks) > 1
    findings = run_rules(make_scene(TWO_MESHES), [*on_checks, EXPLODING], Config())
    crashes = [f for f in findings if f.code == "INT000" and f.data["rule"] != "TST001"]
    assert [(f.data["rule"], f.data["error"], f.location.prim) for f in crashes] == [
        (on_checks[0].code, "RuntimeError: no checks today", None)
    ]
    assert ("TST001", "/A") in {(f.code, f.location.prim) for f in findings}


def test_register_source_is_gone() -> None:
    from usdlight import engine

    assert not hasattr(engine, "register_source")
