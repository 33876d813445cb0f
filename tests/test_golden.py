"""Golden reports: every sample stage lints to exactly what is committed beside it.

`sample_stages/generate.py` writes the stages; `pytest tests/test_golden.py --update-golden`
(or `USDLIGHT_UPDATE_GOLDEN=1`) rewrites the `bad_*.report.json` files from the current code.
Review their diff: the hand-written EXPECTED table below is what keeps a wrong golden from
passing just because it agrees with itself.

Every stage is linted with the working directory set to `sample_stages/` and its path given
relative to it, so the reports are the same on every machine.
"""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import REPO, SAMPLES, validate

from usdlight.engine import lint_paths
from usdlight.report.json import dumps
from usdlight.stage import STAGE_SUFFIXES

MANIFEST = SAMPLES / "manifest.json"
GENERATOR = SAMPLES / "generate.py"
GOLDEN_SUFFIX = ".report.json"


def _rel(path: Path) -> str:
    return path.relative_to(SAMPLES).as_posix()


def _stage_files() -> list[Path]:
    """Every stage file under sample_stages, sorted."""
    return sorted(
        p for p in SAMPLES.rglob("*") if p.is_file() and p.suffix.lower() in STAGE_SUFFIXES
    )


STAGES = _stage_files()
CLEAN = [p for p in STAGES if _rel(p).startswith("clean/")]
BAD = [p for p in STAGES if p.name.startswith("bad_")]

EXPECTED: dict[str, tuple[str, str, str | None]] = {
    # stage (relative to sample_stages): (code, severity, prim) of a finding its golden must hold
    "stg/bad_empty.usda": ("STG001", "error", None),
    "stg/bad_garbage.usda": ("STG001", "error", None),
    "stg/bad_truncated.usdc": ("STG001", "error", None),
    "stg/bad_missing_sublayer.usda": ("STG002", "error", None),
    "stg/bad_missing_reference.usda": ("STG002", "error", "/World/Chair"),
    "stg/bad_no_metadata.usda": ("STG003", "warning", None),
    "lux/bad_legacy_intensity.usda": ("LUX101", "warning", "/World/Key"),
    "lux/bad_portal.usda": ("LUX102", "warning", "/World/Window"),
    "lux/bad_soft_cone.usda": ("LUX103", "info", "/World/Spot"),
    "lux/bad_out_of_range.usda": ("LUX104", "warning", "/World/Spot"),
    "lux/bad_wide_distant.usda": ("LUX105", "warning", "/World/Sky"),
    "lux/bad_zero_scale.usda": ("LUX107", "error", "/World/Hidden"),
    "lux/bad_negligible_light.usda": ("LUX108", "info", "/World/Lights/Sun"),
    "mat/bad_no_material.usda": ("MAT201", "warning", "/World/Geo/Cube"),
    "mat/bad_arnold_only.usda": ("MAT202", "warning", "/World/Looks/Car/standard_surface1"),
    "mat/bad_missing_texture.usda": ("MAT203", "error", "/World/Looks/Wood/Diffuse"),
    "mat/bad_out_of_range.usda": ("MAT204", "warning", "/World/Looks/Broken/PreviewSurface"),
    "mat/bad_unconnected.usda": ("MAT205", "warning", "/World/Looks/Empty"),
    "mat/bad_transparent.usda": ("MAT206", "info", "/World/Looks/Glass"),
    "mat/bad_normal_map_srgb.usda": ("MAT207", "warning", "/World/Looks/Bumpy/Normal"),
    "mat/bad_unresolved_binding.usda": ("MAT208", "error", "/World/Geo/Cube"),
    "mat/bad_binding_api_missing.usda": ("MAT209", "warning", "/World/Geo/Cube"),
    "mat/bad_textured.usda": ("MAT210", "info", "/World/Looks/Checker"),
    "mat/bad_subset_family.usda": ("MAT211", "warning", "/World/Geo/Cube/Top"),
    "geo/bad_normals_scaled.usda": ("GEO301", "warning", "/World/Floor"),
    "geo/bad_normals_degenerate.usda": ("GEO302", "error", "/World/Floor"),
    "geo/bad_normals_count.usda": ("GEO303", "error", "/World/Floor"),
    "geo/bad_one_face_flipped.usda": ("GEO304", "error", "/World/Floor"),
    "geo/bad_subdiv_normals.usda": ("GEO305", "warning", "/World/Blob"),
    "geo/bad_no_normals.usda": ("GEO306", "info", "/World/Floor"),
    "geo/bad_stale_normals.usda": ("GEO307", "warning", "/World/Floor"),
    "geo/bad_degenerate_faces.usda": ("GEO308", "error", "/World/Floor"),
    "geo/bad_non_manifold.usda": ("GEO309", "warning", "/World/Fin"),
    "geo/bad_unused_points.usda": ("GEO310", "info", "/World/Floor"),
    "geo/bad_normals_wrong_type.usda": ("GEO311", "error", "/World/Floor"),
    # geometry sources (gprims, instancers, skinned meshes)
    "geo/bad_gprim_extent.usda": ("GEO314", "warning", "/World/Ball"),
    "geo/bad_curves_not_drawn.usda": ("GEO313", "info", "/World/Hair"),
    "geo/bad_instancer_indices.usda": ("GEO313", "warning", "/World/Scatter"),
    # production materials (UDIM, textures, .mtlx documents)
    "mat/bad_udim_missing_tile.usda": ("MAT212", "error", "/World/Looks/Udim/Diffuse"),
    "stg/bad_mtlx_unreadable.usda": ("STG004", "warning", "/World/Looks/MX"),
    # a fix that converges (winding, slivers)
    "geo/bad_winding_left_handed.usda": ("GEO304", "error", "/World/Terrain"),
    "geo/bad_zero_area_zero_normals.usda": ("GEO302", "error", "/World/Floor"),
    "geo/bad_few_faces_flipped.usda": ("GEO304", "error", "/World/Ball"),
    "geo/bad_inside_out_normals.usda": ("GEO304", "error", "/World/Ball"),
    "geo/bad_reversed_shell.usda": ("GEO304", "error", "/World/Crates"),
    "geo/bad_folded_sliver.usda": ("GEO315", "warning", "/World/Floor"),
    # previews (exposure, framing, up axis)
    # issue 13: day-one defects
    # issue 13: OpenUSD's own validators (usd/ folder, USD4xx)
    "usd/bad_light_under_mesh.usda": ("USD401", "error", "/World/Cube/Bulb"),
    "usd/bad_light_in_material.usda": ("USD404", "error", "/World/Looks/Clay/Panel"),
    "usd/bad_exposure_double.usda": ("USD423", "error", "/World/Sun"),
    "usd/bad_roughness_color.usda": ("USD415", "error", "/World/Looks/Clay/PreviewSurface"),
    "lux/bad_shaping_light_off.usda": ("LUX106", "info", "/World/Lamp"),
    # issue 13: every time sample
    "stg/bad_up_axis.usda": ("STG006", "warning", None),
}
"""Checked by hand against each stage: the finding its `bad_*` name promises."""


def _update_requested(request: pytest.FixtureRequest) -> bool:
    env = os.environ.get("USDLIGHT_UPDATE_GOLDEN", "")
    return bool(request.config.getoption("--update-golden")) or env not in ("", "0")


def _golden_path(stage: Path) -> Path:
    return stage.with_name(stage.name + GOLDEN_SUFFIX)


def _without_version(document: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(document)
    del out["tool"]["version"]
    return out


def _with_version(document: dict[str, Any], version: str) -> dict[str, Any]:
    """The schema requires `tool.version`; the golden files leave it out on purpose."""
    out = copy.deepcopy(document)
    out["tool"]["version"] = version
    return out


def _lint_relative(stage: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    monkeypatch.chdir(SAMPLES)
    document: dict[str, Any] = lint_paths([_rel(stage)]).to_dict()
    return document


def _load_golden(stage: Path) -> dict[str, Any]:
    golden = _golden_path(stage)
    if not golden.is_file():
        pytest.fail(f"{_rel(golden)} is missing: run pytest tests/test_golden.py --update-golden")
    document: dict[str, Any] = json.loads(golden.read_text(encoding="utf-8"))
    return document


# --------------------------------------------------------------------------- manifest


def test_manifest_lists_existing_files() -> None:
    manifest = json.loads(MANIFEST.read_text(encoding="utf-8"))
    missing = [rel for rel in manifest if not (SAMPLES / rel).is_file()]
    assert missing == [], f"manifest.json lists files that do not exist: {missing}"


def test_manifest_lists_every_stage() -> None:
    manifest = json.loads(MANIFEST.read_text(encoding="utf-8"))
    unlisted = [_rel(p) for p in STAGES if _rel(p) not in manifest]
    assert unlisted == [], f"sample stages missing from manifest.json: {unlisted}"


def test_manifest_gives_one_sentence_each() -> None:
    manifest = json.loads(MANIFEST.read_text(encoding="utf-8"))
    for rel, sentence in manifest.items():
        assert isinstance(sentence, str), rel
        assert sentence.strip() == sentence, rel
        assert sentence[:1].isupper(), rel
        assert sentence.endswith("."), rel
        assert "\n" not in sentence, rel


def test_every_bad_stage_is_in_the_expected_table() -> None:
    assert sorted(_rel(p) for p in BAD) == sorted(EXPECTED)


# --------------------------------------------------------------------------- clean


def test_there_are_clean_stages() -> None:
    assert {_rel(p) for p in CLEAN} >= {"clean/showcase.usda", "clean/minimal_triangle.usda"}


@pytest.mark.parametrize("stage", CLEAN, ids=_rel)
def test_clean_stage_has_no_findings(stage: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    document = _lint_relative(stage, monkeypatch)
    validate(document, "report")
    findings = [f for s in document["stages"] for f in s["findings"]]
    summary = [(f["code"], f["location"]["prim"], f["message"]) for f in findings]
    assert summary == []
    assert document["summary"] == {"error": 0, "warning": 0, "info": 0, "stages": 1}


# --------------------------------------------------------------------------- bad: goldens


@pytest.mark.parametrize("stage", BAD, ids=_rel)
def test_bad_stage_matches_golden(
    stage: Path, monkeypatch: pytest.MonkeyPatch, request: pytest.FixtureRequest
) -> None:
    document = _lint_relative(stage, monkeypatch)
    validate(document, "report")
    actual = _without_version(document)
    text = dumps(actual)
    golden = _golden_path(stage)
    if _update_requested(request):
        golden.write_bytes(text.encode("utf-8"))
        return
    expected = _load_golden(stage)
    validate(_with_version(expected, document["tool"]["version"]), "report")
    assert actual == expected, f"{_rel(stage)} no longer lints to {_rel(golden)}"
    assert golden.read_text(encoding="utf-8") == text, f"{_rel(golden)} is not formatted by dumps"


@pytest.mark.parametrize("stage", BAD, ids=_rel)
def test_golden_holds_the_expected_finding(stage: Path) -> None:
    code, severity, prim = EXPECTED[_rel(stage)]
    family = stage.relative_to(SAMPLES).parts[0]
    assert code[:3].lower() == family, f"{code} does not belong in the {family}/ folder"
    golden = _load_golden(stage)
    assert "version" not in golden["tool"]
    assert [s["stage"] for s in golden["stages"]] == [_rel(stage)]
    found = [
        (f["code"], f["severity"], f["location"]["prim"])
        for s in golden["stages"]
        for f in s["findings"]
    ]
    assert (code, severity, prim) in found


_ABSOLUTE_ASSET = re.compile(r"@(/|[A-Za-z]:[\\/])")
"""An absolute asset path inside a USD message: `@/home/...@` or `@C:\\...@`."""


@pytest.mark.parametrize("stage", BAD, ids=_rel)
def test_golden_has_only_relative_paths(stage: Path) -> None:
    golden = _golden_path(stage)
    text = golden.read_text(encoding="utf-8")
    for machine_path in {str(REPO), str(REPO.resolve()), str(Path.home())}:
        assert machine_path not in text, f"{_rel(golden)} holds a path of this machine"
    assert not _ABSOLUTE_ASSET.search(text), f"{_rel(golden)} holds an absolute asset path"
    document = json.loads(text)
    for result in document["stages"]:
        assert not Path(result["stage"]).is_absolute()
        for finding in result["findings"]:
            layer = finding["location"]["layer"]
            assert layer is None or not Path(layer).is_absolute(), layer


# --------------------------------------------------------------------------- generator


def _generated_files(folder: Path) -> dict[str, bytes]:
    """What generate.py writes: every file but itself, the manifest and the goldens."""
    return {
        _rel_to(p, folder): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
        and p.name not in (GENERATOR.name, MANIFEST.name)
        and not p.name.endswith(GOLDEN_SUFFIX)
        and "__pycache__" not in p.parts
    }


def _rel_to(path: Path, folder: Path) -> str:
    return path.relative_to(folder).as_posix()


def test_generate_is_deterministic(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(GENERATOR), str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr == "", "generate.py should write the samples without USD warnings"
    fresh = _generated_files(tmp_path)
    committed = _generated_files(SAMPLES)
    assert sorted(fresh) == sorted(committed)
    differ = [rel for rel in committed if fresh[rel] != committed[rel]]
    assert differ == [], f"regenerated samples differ from the committed ones: {differ}"


def test_generate_does_not_import_usdlight() -> None:
    source = GENERATOR.read_text(encoding="utf-8")
    assert not re.search(r"^\s*(import|from)\s+usdlight\b", source, re.MULTILINE)
