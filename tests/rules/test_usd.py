"""USD4xx: OpenUSD's own validators run as part of lint (usdlight.usd_checks, rules/usd.py),
and LUX106 on a light switched off by its intensity.

Expected codes, sites and severities are read off the stages built here by hand (which
validator checks what is OpenUSD's documented behaviour), never from the code under test.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdValidation, Vt

from usdlight import usd_checks
from usdlight import usd_validation as uv
from usdlight.config import Config, config_from_table
from usdlight.engine import lint_file, lint_scene, reads_of
from usdlight.findings import Finding, Severity
from usdlight.rules import all_rules, get
from usdlight.rules.usd import CATCH_ALL, CODES, COVERED
from usdlight.scene.extract import scene_from_stage
from usdlight.stage import open_stage

MARK = "usdlightUsdChecksTest"
"""customLayerData key: the test validators below report only on stages that carry it, so
that registering them (the registry is process-wide) changes nothing for other tests."""
TEST_VALIDATOR = "usdChecksTest:MarkedStage"
RAISING_VALIDATOR = "usdChecksTest:Raises"


def _write(tmp_path: Path, name: str, build: Any) -> Path:
    path = tmp_path / name
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World").GetPrim()
    stage.SetDefaultPrim(world)
    build(stage)
    stage.GetRootLayer().Save()
    return path


def _quad(stage: Usd.Stage, path: str) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    corners = [(-1, 0, -1), (-1, 0, 1), (1, 0, 1), (1, 0, -1)]
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*c) for c in corners]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-1, 0, -1), Gf.Vec3f(1, 0, 1)]))
    mesh.CreateSubdivisionSchemeAttr("none")
    mesh.CreateNormalsAttr(Vt.Vec3fArray([Gf.Vec3f(0, 1, 0)] * 4))
    mesh.SetNormalsInterpolation("vertex")
    mesh.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.5, 0.5, 0.5)]))
    return mesh


def _lint(path: Path, config: Config | None = None) -> list[Finding]:
    scene = scene_from_stage(open_stage(str(path)))
    return list(lint_scene(scene, config or Config()).findings)


def _usd(findings: list[Finding]) -> set[tuple[str, str | None, str | None, str]]:
    return {
        (f.code, f.location.prim, f.location.property, str(f.data.get("validator")))
        for f in findings
        if f.code.startswith("USD")
    }


# --------------------------------------------------------------------------- the four situations


def test_light_under_a_mesh(tmp_path: Path) -> None:
    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        UsdLux.SphereLight.Define(stage, "/World/Ground/Bulb").CreateIntensityAttr(5.0)

    findings = _lint(_write(tmp_path, "a.usda", build))
    assert _usd(findings) == {
        ("USD401", "/World/Ground/Bulb", None, "usdGeomValidators:EncapsulationChecker")
    }
    (f,) = [f for f in findings if f.code == "USD401"]
    assert f.severity.value == "error"
    assert f.location.layer == "a.usda"
    assert f.data["error"] == "InvalidNestedGprims"


def test_light_inside_a_material(tmp_path: Path) -> None:
    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        UsdShade.Material.Define(stage, "/World/Mat")
        UsdLux.RectLight.Define(stage, "/World/Mat/Panel")

    found = _usd(_lint(_write(tmp_path, "b.usda", build)))
    lux = ("USD404", "/World/Mat/Panel", None, "usdLuxValidators:EncapsulationRulesValidator")
    material = "usdShadeValidators:EncapsulationMaterialValidator"
    shade = ("USD411", "/World/Mat/Panel", None, material)
    assert found == {lux, shade}


def test_light_input_authored_with_the_wrong_type(tmp_path: Path) -> None:
    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        UsdLux.DistantLight.Define(stage, "/World/Sun")
        spec = stage.GetRootLayer().GetPrimAtPath("/World/Sun")
        Sdf.AttributeSpec(spec, "inputs:exposure", Sdf.ValueTypeNames.Double).default = 1.0

    findings = _lint(_write(tmp_path, "c.usda", build))
    assert _usd(findings) == {
        ("USD423", "/World/Sun", "inputs:exposure", "usdValidation:AttributeTypeMismatch")
    }
    (f,) = [f for f in findings if f.code == "USD423"]
    assert f.location.layer == "c.usda"
    assert str(tmp_path) not in f.message  # the layer is named relative to the stage


def test_shader_input_authored_with_the_wrong_type(tmp_path: Path) -> None:
    def build(stage: Usd.Stage) -> None:
        ground = _quad(stage, "/World/Ground")
        material = UsdShade.Material.Define(stage, "/World/Mat")
        shader = UsdShade.Shader.Define(stage, "/World/Mat/PS")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.5, 0.5, 0.5))
        material.CreateSurfaceOutput().ConnectToSource(
            shader.CreateOutput("surface", Sdf.ValueTypeNames.Token)
        )
        UsdShade.MaterialBindingAPI.Apply(ground.GetPrim()).Bind(material)

    assert _usd(_lint(_write(tmp_path, "d.usda", build))) == {
        ("USD415", "/World/Mat/PS", "inputs:roughness", "usdShadeValidators:ShaderSdrCompliance")
    }


# --------------------------------------------------------------------------- no double reports


@pytest.mark.parametrize(
    ("sample", "own_code"),
    [
        ("mat/bad_binding_api_missing.usda", "MAT209"),  # MaterialBindingApiAppliedValidator
        ("geo/bad_normals_wrong_type.usda", "GEO311"),  # AttributeTypeMismatch on normals
        ("mat/bad_arnold_only.usda", "MAT202"),  # ShaderSdrCompliance: shader id not in Sdr
        ("mat/bad_unresolved_binding.usda", "MAT208"),  # binding to a non-material
        ("stg/bad_no_metadata.usda", "STG003"),  # both StageMetadataCheckers
        ("mat/bad_normal_map_srgb.usda", "MAT207"),  # NormalMapTextureValidator
    ],
)
def test_what_usdlight_reports_is_not_reported_twice(sample: str, own_code: str) -> None:
    samples = Path(__file__).resolve().parents[2] / "sample_stages"
    findings = _lint(samples / sample)
    assert own_code in {f.code for f in findings}
    assert _usd(findings) == set()


def test_covered_validators_are_not_run() -> None:
    names = usd_checks.validator_names()
    assert not set(COVERED) & set(names)
    assert not [n for n in names if n.startswith(("usdlight:", "usdlightValidators:"))]


# --------------------------------------------------------------------------- discovery, codes


def test_every_validator_of_this_usd_core_has_a_code() -> None:
    registry = UsdValidation.ValidationRegistry()
    shipped = {
        str(m.name)
        for m in registry.GetAllValidatorMetadata()
        if str(m.plugin.name if m.plugin else "").startswith(("usd", "Usd"))
        and not m.isSuite
        and not str(m.name).startswith("usdlight")
    }
    assert shipped, "usd-core registers validators"
    missing = sorted(shipped - set(CODES) - set(COVERED))
    assert missing == [], f"give these a USD4xx code in rules/usd.py: {missing}"


def test_codes_are_numbered_in_the_sorted_order_of_the_names() -> None:
    names = sorted(CODES)
    codes = [CODES[n] for n in names]
    assert codes == [f"USD{401 + i}" for i in range(len(names))]
    for code in [*codes, CATCH_ALL]:
        rule = get(code)
        assert rule is not None
        assert rule.family == "USD"


def test_usd_rules_are_not_reexported_as_usdlight_validators() -> None:
    assert not [r for r in uv.validated_rules() if r.family == "USD"]
    declared = json.loads(uv.plugin_info_text())["Plugins"][0]["Info"]["Validators"]
    usd_names = {r.pascal_name for r in all_rules() if r.family == "USD"}
    assert not usd_names & set(declared)


def _marked(stage: Any) -> bool:
    return bool(stage.GetRootLayer().customLayerData.get(MARK))


def _register_test_validators() -> None:
    registry = UsdValidation.ValidationRegistry()
    if not registry.HasValidator(TEST_VALIDATOR):

        def report(stage: Any, time_range: Any = None) -> list[Any]:
            if not _marked(stage):
                return []
            site = UsdValidation.ValidationErrorSite(stage, Sdf.Path("/World"))
            return [
                UsdValidation.ValidationError(
                    "Marked", UsdValidation.ValidationErrorType.Warn, [site], "marked stage"
                ),
                UsdValidation.ValidationError(
                    "Noted", UsdValidation.ValidationErrorType.Info, [site], "noted stage"
                ),
            ]

        metadata = UsdValidation.ValidatorMetadata(
            name=TEST_VALIDATOR, keywords=["usdChecksTest"], doc="Reports marked stages."
        )
        registry.RegisterStageValidator(metadata, report)
    if not registry.HasValidator(RAISING_VALIDATOR):

        def boom(stage: Any, time_range: Any = None) -> list[Any]:
            if _marked(stage):
                raise RuntimeError("boom")
            return []

        metadata = UsdValidation.ValidatorMetadata(
            name=RAISING_VALIDATOR, keywords=["usdChecksTest"], doc="Raises on marked stages."
        )
        registry.RegisterStageValidator(metadata, boom)


def _marked_stage(tmp_path: Path) -> Path:
    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        UsdLux.SphereLight.Define(stage, "/World/Ground/Bulb")  # USD401 as well
        stage.GetRootLayer().customLayerData = {MARK: True}

    return _write(tmp_path, "marked.usda", build)


def test_a_new_validator_is_run_and_reported_under_the_catch_all(tmp_path: Path) -> None:
    _register_test_validators()
    assert TEST_VALIDATOR in usd_checks.validator_names()  # found, not listed by hand
    findings = _lint(_marked_stage(tmp_path))
    caught = [f for f in findings if f.code == CATCH_ALL]
    got = {(f.data["validator"], f.data["error"], f.severity.value) for f in caught}
    assert got == {
        (TEST_VALIDATOR, "Marked", "warning"),  # Warn -> warning
        (TEST_VALIDATOR, "Noted", "info"),  # Info -> info
        (RAISING_VALIDATOR, usd_checks.FAILED, "error"),  # a raising one: a finding
    }
    assert {f.location.prim for f in caught if f.data["validator"] == TEST_VALIDATOR} == {"/World"}
    # the raising validator did not lose the others' errors
    assert "USD401" in {f.code for f in findings}


def test_usd_codes_are_selectable_and_configurable(tmp_path: Path) -> None:
    _register_test_validators()
    path = _marked_stage(tmp_path)
    codes = {f.code for f in _lint(path, Config(ignore=("USD401",)))}
    assert "USD401" not in codes
    assert CATCH_ALL in codes
    only = {f.code for f in _lint(path, Config(select=("USD",)))}
    assert only == {"USD401", CATCH_ALL}
    severities = {
        f.severity.value
        for f in _lint(path, Config(severity={"USD401": Severity.INFO}))
        if f.code == "USD401"
    }
    assert severities == {"info"}


# --------------------------------------------------------------------------- LUX106


def _shaped_distant(tmp_path: Path, intensity: float, type_: type = UsdLux.DistantLight) -> Path:
    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        light = type_.Define(stage, "/World/Lamp")
        light.CreateIntensityAttr(intensity)
        UsdLux.ShapingAPI.Apply(light.GetPrim()).CreateShapingConeAngleAttr(20.0)

    return _write(tmp_path, f"lamp_{intensity}.usda", build)


@pytest.mark.parametrize("intensity", [0.0, -5.0])
def test_lux106_on_a_light_switched_off(tmp_path: Path, intensity: float) -> None:
    findings = [f for f in _lint(_shaped_distant(tmp_path, intensity)) if f.code == "LUX106"]
    assert [(f.location.prim, f.data["off"]) for f in findings] == [
        ("/World/Lamp", "zero intensity")
    ]
    assert "still ignored" in findings[0].message


def test_lux106_on_a_lit_light_is_unchanged(tmp_path: Path) -> None:
    findings = [f for f in _lint(_shaped_distant(tmp_path, 3.0)) if f.code == "LUX106"]
    assert [(f.message, dict(f.data)) for f in findings] == [
        ("ShapingAPI has no effect on a DistantLight", {"type": "DistantLight"})
    ]


def test_lux106_not_on_a_sphere_light_switched_off(tmp_path: Path) -> None:
    path = _shaped_distant(tmp_path, 0.0, UsdLux.SphereLight)  # shaping works on spheres
    assert "LUX106" not in {f.code for f in _lint(path)}


def test_an_unbinding_is_not_a_defect_but_a_one_target_collection_binding_is(
    tmp_path: Path,
) -> None:
    # the validator gives both the same error name (InvalidMaterialCollection)
    def build(stage: Usd.Stage) -> None:
        UsdShade.Material.Define(stage, "/World/A")
        cleared = _quad(stage, "/World/Cleared").GetPrim()
        UsdShade.MaterialBindingAPI.Apply(cleared).UnbindDirectBinding()  # `= None`
        half = _quad(stage, "/World/Half").GetPrim()
        UsdShade.MaterialBindingAPI.Apply(half)
        half.CreateRelationship("material:binding:collection:X").SetTargets(["/World/A"])

    found = _usd(_lint(_write(tmp_path, "unbind.usda", build)))
    validator = "usdShadeValidators:MaterialBindingCollectionValidator"
    assert found == {("USD413", "/World/Half", "material:binding:collection:X", validator)}


def test_openusd_validators_run_only_when_a_usd4xx_rule_is_linted(tmp_path: Path) -> None:
    """A light under a mesh is an EncapsulationChecker error (a gprim with a child prim): the
    records are there when the stage is read for the USD4xx rules (everything, or `--select
    USD`), and absent when it is read for the others (`Reads.usd_validation` False), where
    no USD4xx finding can come out either."""

    def build(stage: Usd.Stage) -> None:
        _quad(stage, "/World/Ground")
        UsdLux.SphereLight.Define(stage, "/World/Ground/Bulb")

    path = _write(tmp_path, "s.usda", build)
    expected = [("usdGeomValidators:EncapsulationChecker", "/World/Ground/Bulb")]
    scene = scene_from_stage(open_stage(str(path)))
    assert [(r.validator, r.prim) for r in scene.usd_validation] == expected
    usd_only = reads_of(r for r in all_rules() if r.family == "USD")
    assert usd_only.usd_validation
    assert not usd_only.mesh_points
    assert not usd_only.lights
    only = scene_from_stage(open_stage(str(path)), None, usd_only)
    assert [(r.validator, r.prim) for r in only.usd_validation] == expected
    assert only.lights == ()  # the light under the mesh is not read for USD4xx
    others = reads_of(r for r in all_rules() if r.family != "USD")
    assert not others.usd_validation
    assert scene_from_stage(open_stage(str(path)), None, others).usd_validation == ()
    stage = Usd.Stage.Open(str(path))  # the records' function itself runs them every call
    assert [(r.validator, r.prim) for r in usd_checks.validation_records(stage, tmp_path)] == (
        expected
    )
    found = lint_file(str(path), config_from_table({"select": ["USD"]})).findings
    assert [(f.code, f.location.prim) for f in found] == [("USD401", "/World/Ground/Bulb")]
    ignored = lint_file(str(path), config_from_table({"ignore": ["USD"]})).findings
    assert not [f for f in ignored if f.code.startswith("USD")]
