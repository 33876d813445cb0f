"""The UsdValidation adapter: registered names, identifiers, sites, one lint per stage,
crashes as INT000, the generated plugInfo.json, the lazy plugin, the normals fixers."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import CORPUS, FIXABLE_SAMPLES, REPO, SAMPLES, corpus_entry_stages
from pxr import Sdf, Tf, Usd, UsdValidation

from usdlight import usd_validation as uv
from usdlight.config import load_config
from usdlight.engine import lint_file
from usdlight.fix import FIXABLE
from usdlight.rules import all_rules
from usdlight.rules import base as rules_base
from usdlight.scene.model import READ_ALL, Reads

PLUGIN_DIR = REPO / "validators" / uv.PLUGIN_NAME
BAD_SAMPLES = sorted(p.relative_to(SAMPLES).as_posix() for p in SAMPLES.rglob("bad_*.usda"))
CORPUS_STAGES = corpus_entry_stages()[::4]  # a spread of the corpus, every fourth entry
ONLY_FOR_UNREADABLE = {"STG001"}
"""Codes lint_file gives for files that do not open: UsdValidation never sees those."""

Triple = tuple[str, str | None, str | None]


@pytest.fixture(scope="module")
def names() -> list[str]:
    if UsdValidation.ValidationRegistry().GetValidatorMetadataForPlugin(uv.PLUGIN_NAME):
        pytest.skip("the usdlightValidators plugin is on PXR_PLUGINPATH_NAME in this process")
    return uv.register()


def _validator(code: str) -> Any:
    rule = next(r for r in all_rules() if r.code == code)
    validator = UsdValidation.ValidationRegistry().GetOrLoadValidatorByName(uv.validator_name(rule))
    assert validator is not None
    return validator


def _open(path: Path | str) -> Any:
    with Tf.DiagnosticTrap() as trap:
        stage = Usd.Stage.Open(str(path))
        trap.Clear()
    return stage


def _in_memory(sample: str) -> Any:
    """The sample's text in an anonymous layer: nothing the test does can reach the file."""
    layer = Sdf.Layer.CreateAnonymous(".usda")
    assert layer.ImportFromString((SAMPLES / sample).read_text())
    return Usd.Stage.Open(layer)


def _site_triple(name: str, error: Any) -> Triple:
    prim = prop = None
    for site in error.GetSites():
        if site.IsPrim():
            path = site.GetPrim().GetPath()
            prim = None if path == Sdf.Path.absoluteRootPath else str(path)
        else:
            path = site.GetProperty().GetPath()
            if path.IsPropertyPath():
                prim, prop = str(path.GetPrimPath()), path.name
    return (name, prim, prop)


def _validate_all(stage: Any) -> list[Any]:
    return list(UsdValidation.ValidationContext(keywords=[uv.KEYWORD]).Validate(stage))


def _triples(errors: list[Any]) -> set[Triple]:
    return {_site_triple(str(e.GetName()), e) for e in errors}


def _lint_triples(path: Path) -> set[Triple]:
    """lint's (code, prim, property) of every re-exported finding, as a site can name it: a
    prim the stage does not compose (a `.mtlx` document's material) is named by its nearest
    ancestor the stage has, without a property."""
    result = lint_file(str(path), load_config(start=path.resolve().parent))
    stage = _open(path)
    out: set[Triple] = set()
    for f in result.findings:
        if f.code in ONLY_FOR_UNREADABLE or f.code.startswith("USD"):  # not re-exported
            continue
        prim, prop = f.location.prim, f.location.property
        while prim and prim != "/" and not stage.GetPrimAtPath(prim):
            prim, prop = prim.rpartition("/")[0] or "/", None
        out.add((f.code, None if prim == "/" else prim, prop))
    return out


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------------------
# plugInfo.json and registration


def test_plugin_info_is_in_sync_with_the_rules() -> None:
    text = (PLUGIN_DIR / "plugInfo.json").read_text(encoding="utf-8")
    assert text == uv.plugin_info_text(), "run: python -m usdlight.usd_validation"
    assert json.loads(text) == uv.plugin_info()
    assert uv.main(["--check"]) == 0
    plugin = uv.plugin_info()["Plugins"][0]
    assert (plugin["Name"], plugin["Type"]) == (uv.PLUGIN_NAME, "python")
    declared = set(plugin["Info"]["Validators"]) - {"keywords"}
    assert declared == {r.pascal_name for r in uv.validated_rules()}


def test_plugin_module_registers_the_plugin_validators() -> None:
    code = (PLUGIN_DIR / "__init__.py").read_text(encoding="utf-8")
    assert "import usdlight.usd_validation" in code
    assert "usdlight.usd_validation.register_plugin_validators()" in code


def test_main_writes_and_checks(tmp_path: Path) -> None:
    out = tmp_path / "plugInfo.json"
    assert uv.main(["--output", str(out), "--check"]) == 1
    assert uv.main(["--output", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == uv.plugin_info_text()
    assert uv.main(["--output", str(out), "--check"]) == 0


def test_every_rule_but_stg001_int000_and_usd4xx_has_a_validator(names: list[str]) -> None:
    rules = uv.validated_rules()
    # STG001 needs a stage that does not open, INT000 is every validator's own; the USD4xx
    # family reports OpenUSD's validators, which UsdValidation runs itself
    left_out = {r.code for r in all_rules()} - {r.code for r in rules}
    assert {c for c in left_out if not c.startswith("USD")} == {"STG001", "INT000"}
    assert any(c.startswith("USD") for c in left_out)
    assert names == [f"usdlight:{r.pascal_name}" for r in rules]
    assert uv.register() == names  # idempotent
    registry = UsdValidation.ValidationRegistry()
    by_keyword = {str(m.name) for m in registry.GetValidatorMetadataForKeyword("usdlight")}
    assert by_keyword == set(names)
    for rule in rules:
        name = f"usdlight:{rule.pascal_name}"
        assert registry.HasValidator(name)
        meta = registry.GetOrLoadValidatorByName(name).GetMetadata()
        assert meta.name == name
        assert list(meta.GetKeywords()) == ["usdlight", f"usdlight:{rule.family}"]
        assert meta.doc == rule.summary
        assert list(meta.GetSchemaTypes()) == []  # stage validators cannot have schemaTypes
        assert not meta.isSuite
        assert not meta.isTimeDependent
    geo = {str(m.name) for m in registry.GetValidatorMetadataForKeyword("usdlight:GEO")}
    assert geo == {f"usdlight:{r.pascal_name}" for r in rules if r.family == "GEO"}


def test_fixers_are_attached_to_the_codes_usdlight_fix_repairs(names: list[str]) -> None:
    for rule in uv.validated_rules():
        fixers = _validator(rule.code).GetFixers()
        if rule.code in FIXABLE:
            assert [(f.name, f.errorName) for f in fixers] == [(uv.FIXER_NAME, rule.code)]
            assert fixers[0].HasKeyword("usdlight")
        else:
            assert list(fixers) == []


# --------------------------------------------------------------------------------------
# errors


def test_error_identifier_type_message_and_property_site(names: list[str]) -> None:
    stage = _open(SAMPLES / "geo/bad_normals_scaled.usda")
    errors = _validator("GEO301").Validate(stage)
    assert len(errors) == 1
    error = errors[0]
    assert error.GetName() == "GEO301"
    assert error.GetIdentifier() == "usdlight:MeshNormalsNotUnit.GEO301"
    assert error.GetType() == UsdValidation.ValidationErrorType.Warn
    finding = next(f for f in lint_file(str(SAMPLES / "geo/bad_normals_scaled.usda")).findings)
    assert error.GetMessage() == finding.message
    (site,) = error.GetSites()
    assert site.IsValid()
    assert site.IsProperty()
    assert site.GetProperty().GetPath() == Sdf.Path("/World/Floor.primvars:normals")
    assert site.GetLayer() == stage.GetRootLayer()  # the finding's layer


def test_stage_level_finding_has_the_stage_as_site(names: list[str]) -> None:
    stage = _open(SAMPLES / "stg/bad_no_metadata.usda")
    errors = [e for e in _validate_all(stage) if e.GetName() == "STG003"]
    assert errors
    for error in errors:
        (site,) = error.GetSites()
        assert site.IsPrim()
        assert site.GetPrim().GetPath() == Sdf.Path.absoluteRootPath


@pytest.mark.parametrize("sample", BAD_SAMPLES)
def test_same_findings_as_lint_on_samples(names: list[str], sample: str) -> None:
    path = SAMPLES / sample
    try:
        stage = _open(path)
    except Tf.ErrorException:
        assert "STG001" in {f.code for f in lint_file(str(path)).findings}
        return  # a file that does not open never reaches UsdValidation
    assert _triples(_validate_all(stage)) == _lint_triples(path)


@pytest.mark.corpus
@pytest.mark.parametrize("rel", CORPUS_STAGES or ["<no corpus>"])
def test_same_findings_as_lint_on_corpus(names: list[str], rel: str) -> None:
    if not CORPUS.is_dir() or not CORPUS_STAGES:
        pytest.skip(f"the shared corpus is not at {CORPUS}")
    path = CORPUS / rel
    assert _triples(_validate_all(_open(path))) == _lint_triples(path)


def test_a_finding_on_a_materialx_document_is_sited_on_the_stage(
    names: list[str], tmp_path: Path
) -> None:
    """The clean MaterialX sample with a base colour above 1 (MAT204): the finding is on the
    document's shader, a prim usd-core does not compose (it has no `.mtlx` file format), so
    the error's site is the prim that references the document, and the message says where."""
    document = (SAMPLES / "clean" / "standard_surface.mtlx").read_text()
    (tmp_path / "standard_surface.mtlx").write_text(
        document.replace("0.8, 0.1, 0.1", "3, 0.1, 0.1")
    )
    stage_file = tmp_path / "mtlx_reference.usda"
    stage_file.write_text((SAMPLES / "clean" / "mtlx_reference.usda").read_text())
    (finding,) = [f for f in lint_file(str(stage_file)).findings if f.code == "MAT204"]
    prim = str(finding.location.prim)
    assert prim.startswith("/World/Looks/MaterialX/")  # in the document, re-rooted there
    stage = _open(stage_file)
    assert not stage.GetPrimAtPath(prim)
    (error,) = [e for e in _validate_all(stage) if e.GetName() == "MAT204"]
    assert _site_triple("MAT204", error) == ("MAT204", "/World/Looks/MaterialX", None)
    assert error.GetMessage() == f"{finding.message} (at {prim})"


def test_each_validator_on_its_own_gives_its_rules_findings(names: list[str]) -> None:
    path = SAMPLES / "mat/bad_out_of_range.usda"
    stage = _open(path)
    expected = _lint_triples(path)
    codes = {code for code, _, _ in expected}
    for code in codes:
        got = _triples(list(_validator(code).Validate(stage)))
        assert got == {t for t in expected if t[0] == code}


def test_a_time_range_of_one_time_lints_at_that_time(names: list[str], lint_text) -> None:
    text = textwrap.dedent(
        """\
        #usda 1.0
        (
            upAxis = "Y"
            metersPerUnit = 1
        )
        def Mesh "Tri"
        {
            int[] faceVertexCounts = [3]
            int[] faceVertexIndices = [0, 1, 2]
            point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
            normal3f[] normals.timeSamples = {
                1: [(0, 0, 1), (0, 0, 1), (0, 0, 1)],
                2: [(0, 0, 2), (0, 0, 2), (0, 0, 2)],
            }
            uniform token subdivisionScheme = "none"
        }
        """
    )
    layer = Sdf.Layer.CreateAnonymous(".usda")
    assert layer.ImportFromString(text)
    stage = Usd.Stage.Open(layer)
    validator = _validator("GEO301")
    at_1 = validator.Validate(stage, UsdValidation.ValidationTimeRange(Usd.TimeCode(1)))
    at_2 = validator.Validate(stage, UsdValidation.ValidationTimeRange(Usd.TimeCode(2)))
    assert [e.GetName() for e in at_1] == []
    assert [e.GetName() for e in at_2] == ["GEO301"]
    assert [e.GetName() for e in validator.Validate(stage)] == []  # the default: first sample


# --------------------------------------------------------------------------------------
# one lint per stage and run


@pytest.fixture
def extractions(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, Reads]]:
    """Count the stage extractions (`scene_from_stage` calls) the adapter makes, with what
    each reads."""
    from usdlight.scene import extract

    calls: list[tuple[str, Reads]] = []
    real = extract.scene_from_stage

    def counting(opened: Any, time: float | None = None, reads: Reads = READ_ALL) -> Any:
        calls.append((opened.path, reads))
        return real(opened, time, reads)

    monkeypatch.setattr(extract, "scene_from_stage", counting)
    return calls


def test_a_validation_run_runs_no_openusd_validator(
    names: list[str], extractions: list[tuple[str, Reads]], monkeypatch: pytest.MonkeyPatch
) -> None:
    """No USD4xx rule is a validator, so the adapter's read of the stage asks for no
    OpenUSD validator (`Reads.usd_validation`): none runs inside the validation run, while
    a plain lint of the same stage runs them (a validator there is counted)."""
    from usdlight.scene.extract import driver

    ran: list[int] = []
    real = driver.validation_records

    def counting(*args: Any) -> Any:
        ran.append(1)
        return real(*args)

    monkeypatch.setattr(driver, "validation_records", counting)
    stage = _in_memory("geo/bad_normals_scaled.usda")
    assert "GEO301" in {e.GetName() for e in _validate_all(stage)}
    assert [reads.usd_validation for _, reads in extractions] == [False]
    assert all(reads.mesh_points and reads.lights for _, reads in extractions)
    assert ran == []
    lint_file(str(SAMPLES / "geo/bad_normals_scaled.usda"))
    assert ran == [1]


def test_one_extraction_per_stage_and_run(names: list[str], extractions: list[str]) -> None:
    stage = _in_memory("geo/bad_normals_scaled.usda")
    assert "GEO301" in {e.GetName() for e in _validate_all(stage)}
    assert len(extractions) == 1  # len(names) validators, one extraction
    _validate_all(stage)
    assert len(extractions) == 2  # a new run reads the stage again


def test_a_change_to_the_stage_ends_the_run(names: list[str], extractions: list[str]) -> None:
    stage = _in_memory("geo/bad_normals_scaled.usda")
    assert [e.GetName() for e in _validator("GEO306").Validate(stage)] == []
    assert len(extractions) == 1
    attr = stage.GetPrimAtPath("/World/Floor").GetAttribute("primvars:normals")
    attr.Set([(0.0, 0.0, 1.0)] * len(attr.Get()))
    assert [e.GetName() for e in _validator("GEO301").Validate(stage)] == []
    assert len(extractions) == 2


def test_a_new_stage_never_gets_an_old_stages_findings(names: list[str]) -> None:
    # Anonymous layers are named by address: a stage made after another one died often
    # has the very same identifiers. Partial runs must not leak from one to the other.
    for _ in range(20):
        scaled = _in_memory("geo/bad_normals_scaled.usda")
        assert [e.GetName() for e in _validator("GEO306").Validate(scaled)] == []
        del scaled
        missing = _in_memory("geo/bad_no_normals.usda")
        assert [e.GetName() for e in _validator("GEO301").Validate(missing)] == []
        assert [e.GetName() for e in _validator("GEO306").Validate(missing)] == ["GEO306"]
        del missing


def test_an_unfinished_run_does_not_keep_its_stage_open(names: list[str], tmp_path: Path) -> None:
    """A run that not every validator has answered holds findings, not the stage: once the
    caller lets the stage go, its layers close (a re-opened file is read afresh)."""
    import gc

    path = tmp_path / "asset.usda"
    path.write_text((SAMPLES / "geo/bad_normals_scaled.usda").read_text())
    stage = _open(path)
    assert [e.GetName() for e in _validator("GEO306").Validate(stage)] == []
    del stage
    gc.collect()
    assert not Sdf.Layer.Find(str(path))


# --------------------------------------------------------------------------------------
# never silent


@contextlib.contextmanager
def _raising_rule(monkeypatch: pytest.MonkeyPatch, code: str) -> Iterator[None]:
    def boom(record: Any, ctx: Any) -> Iterator[Any]:
        raise ValueError("boom")
        yield  # pragma: no cover

    rule = rules_base._REGISTRY[code]
    monkeypatch.setitem(rules_base._REGISTRY, code, dataclasses.replace(rule, fn=boom))
    yield


def test_a_rule_that_raises_gives_int000(names: list[str], monkeypatch) -> None:
    stage = _in_memory("geo/bad_normals_scaled.usda")
    with _raising_rule(monkeypatch, "GEO301"):
        errors = _validate_all(stage)  # the context does not raise
    crashes = [e for e in errors if e.GetName() == "INT000"]
    assert [e.GetIdentifier() for e in crashes] == ["usdlight:MeshNormalsNotUnit.INT000"]
    assert crashes[0].GetType() == UsdValidation.ValidationErrorType.Error
    assert "rule GEO301 raised ValueError: boom" in crashes[0].GetMessage()
    assert _site_triple("INT000", crashes[0])[1] == "/World/Floor"
    assert "GEO301" not in {e.GetName() for e in errors}


def test_a_stage_that_cannot_be_read_gives_int000_from_every_validator(
    names: list[str], monkeypatch
) -> None:
    from usdlight.scene import extract

    def broken(opened: Any, time: float | None = None, reads: Reads = READ_ALL) -> Any:
        raise RuntimeError("cannot read")

    monkeypatch.setattr(extract, "scene_from_stage", broken)
    errors = _validate_all(_in_memory("geo/bad_normals_scaled.usda"))
    assert sorted(str(e.GetIdentifier()) for e in errors) == sorted(f"{n}.INT000" for n in names)
    assert all("reading the stage raised RuntimeError" in e.GetMessage() for e in errors)


def test_an_invalid_config_is_reported_not_swallowed(names: list[str], tmp_path: Path) -> None:
    (tmp_path / "pyproject.toml").write_text("[tool.usdlight]\nno-such-key = 1\n")
    stage_file = tmp_path / "asset.usda"
    stage_file.write_text((SAMPLES / "geo/bad_normals_scaled.usda").read_text())
    errors = _validator("GEO301").Validate(_open(stage_file))
    assert [e.GetName() for e in errors] == [uv.CONFIG_ERROR]
    assert errors[0].GetType() == UsdValidation.ValidationErrorType.Error


# --------------------------------------------------------------------------------------
# fixers


def _fixer_for(error: Any) -> Any:
    (fixer,) = error.GetFixersByErrorName()
    assert fixer.name == uv.FIXER_NAME
    return fixer


@pytest.mark.parametrize(("sample", "code"), sorted(FIXABLE_SAMPLES.items()))
def test_fixer_repairs_into_an_override_layer(
    names: list[str], tmp_path: Path, sample: str, code: str
) -> None:
    source = SAMPLES / sample
    before = _digest(source)
    override = Sdf.Layer.CreateNew(str(tmp_path / "fix.usda"))
    override.subLayerPaths.append(str(source))
    override.Save()
    stage = _open(tmp_path / "fix.usda")
    (error,) = [e for e in _validator(code).Validate(stage) if e.GetName() == code]
    fixer = _fixer_for(error)
    target = stage.GetEditTarget()
    assert target.GetLayer() == override
    assert fixer.CanApplyFix(error, target)
    assert fixer.ApplyFix(error, target)  # UsdValidation saves fix.usda, never the sample

    assert _digest(source) == before
    assert "primvars:normals" in (tmp_path / "fix.usda").read_text()
    assert code not in {e.GetName() for e in _validate_all(stage)}
    reopened = _triples(_validate_all(_open(tmp_path / "fix.usda")))
    assert not {c for c, _, _ in reopened} & set(FIXABLE)


def test_geo301_fixer_on_a_stage_in_memory(names: list[str]) -> None:
    before = _digest(SAMPLES / "geo/bad_normals_scaled.usda")
    stage = _in_memory("geo/bad_normals_scaled.usda")
    (error,) = _validator("GEO301").Validate(stage)
    fixer = _fixer_for(error)
    target = stage.GetEditTarget()
    assert fixer.CanApplyFix(error, target)
    # 26.11 saves the edit target's layer after the fix; an anonymous layer cannot be saved,
    # so ApplyFix may raise after the repair has been authored in memory.
    with contextlib.suppress(Tf.ErrorException):
        fixer.ApplyFix(error, target)
    assert "GEO301" not in {e.GetName() for e in _validate_all(stage)}
    assert _digest(SAMPLES / "geo/bad_normals_scaled.usda") == before


def test_fixer_refuses_an_edit_target_weaker_than_the_normals(
    names: list[str], tmp_path: Path
) -> None:
    root = Sdf.Layer.CreateNew(str(tmp_path / "root.usda"))
    weak = Sdf.Layer.CreateNew(str(tmp_path / "weak.usda"))
    root.subLayerPaths.append(str(SAMPLES / "geo/bad_normals_scaled.usda"))
    root.subLayerPaths.insert(1, weak.identifier)  # weaker than the sample
    root.Save()
    stage = _open(tmp_path / "root.usda")
    (error,) = _validator("GEO301").Validate(stage)
    fixer = _fixer_for(error)
    assert not fixer.CanApplyFix(error, Usd.EditTarget(weak))
    assert fixer.CanApplyFix(error, Usd.EditTarget(stage.GetRootLayer()))


# --------------------------------------------------------------------------------------
# the lazy plugin


LAZY_SCRIPT = """
import json, sys
from pxr import Usd, UsdValidation

assert "usdlight" not in sys.modules
registry = UsdValidation.ValidationRegistry()
name = "usdlightValidators:MeshNormalsNotUnit"
meta = registry.GetValidatorMetadata(name)
before = {"keywords": list(meta.GetKeywords()), "loaded": "usdlight" in sys.modules}
validator = registry.GetOrLoadValidatorByName(name)
stage = Usd.Stage.Open(sys.argv[1])
errors = [str(e.GetIdentifier()) for e in validator.Validate(stage)]
context = UsdValidation.ValidationContext(keywords=["usdlight"])
everything = sorted(str(e.GetIdentifier()) for e in context.Validate(stage))
import usdlight.usd_validation as uv
registered = uv.register()
explicit = [n for n in registered if not n.startswith("usdlightValidators:")]
print(json.dumps({"before": before, "errors": errors, "all": everything,
                  "explicit": explicit, "count": len(registered)}))
"""


def test_lazy_plugin_without_importing_usdlight_first(tmp_path: Path) -> None:
    script = tmp_path / "lazy.py"
    script.write_text(LAZY_SCRIPT)
    env = dict(os.environ)
    env["PXR_PLUGINPATH_NAME"] = str(PLUGIN_DIR)
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # leave validators/ as checked in
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO / "validators"), str(REPO), env.get("PYTHONPATH", "")]
    )
    proc = subprocess.run(
        [sys.executable, str(script), str(SAMPLES / "geo/bad_normals_scaled.usda")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["before"]["loaded"] is False  # metadata comes from plugInfo.json alone
    assert out["before"]["keywords"] == ["usdlight", "usdlight:GEO"]
    assert out["errors"] == ["usdlightValidators:MeshNormalsNotUnit.GEO301"]
    assert out["all"] == ["usdlightValidators:MeshNormalsNotUnit.GEO301"]
    assert out["explicit"] == []  # register() reuses the plugin's names: no duplicates
    assert out["count"] == len(uv.validated_rules())
