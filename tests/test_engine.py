"""The engine: crashes become INT000, policy is applied once, output is sorted."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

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


def test_no_scene_outlives_its_lint(tmp_path: Path) -> None:
    """The memo of normalized results holds its scene weakly: a scene kept past its stage's
    closing keeps views into the `.usdc` file alive, which USD then copies out (measured:
    0.3-0.5 s for a 4M-triangle mesh)."""
    import gc

    from pxr import Usd, UsdGeom

    from usdlight.scene.model import Scene
    from usdlight.scene.normalize import checked_meshes

    path = tmp_path / "tri.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/Tri")
    mesh.CreatePointsAttr([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([3])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2])
    stage.GetRootLayer().Save()
    del stage, mesh

    def scenes() -> int:
        gc.collect()
        return sum(isinstance(o, Scene) for o in gc.get_objects())

    before = scenes()
    result = lint_file(str(path))
    assert result.findings  # it did lint (no material on the mesh, at least)
    assert scenes() == before

    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    scene = scene_from_stage(open_stage(str(path)), None)
    assert checked_meshes(scene) is checked_meshes(scene)  # still memoized while alive
    del scene
    assert scenes() == before
