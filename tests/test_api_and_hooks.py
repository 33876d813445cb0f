"""The Python API for publish hooks, the config schema, and the pre-commit hook."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, SAMPLES, validate

import usdlight
from usdlight.config import ConfigError, config_from_table, config_schema

SCHEMA = REPO / "schemas" / "config.schema.json"


def test_lint_stage_on_a_path_and_on_an_open_stage() -> None:
    from pxr import Usd

    path = SAMPLES / "mat/bad_out_of_range.usda"
    by_path = usdlight.lint_stage(str(path))
    by_stage = usdlight.lint_stage(Usd.Stage.Open(str(path)))
    assert [f.code for f in by_path.findings] == ["MAT204"] * 3
    assert [(f.code, f.location.prim) for f in by_stage.findings] == [
        (f.code, f.location.prim) for f in by_path.findings
    ]
    assert not by_path.fails(usdlight.Severity.ERROR)
    assert by_path.fails(usdlight.Severity.WARNING)
    assert by_path.to_dict()["stage"] == str(path)


def test_lint_stage_never_raises_for_a_bad_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.usda"
    bad.write_text("not usd")
    (finding,) = usdlight.lint_stage(bad).findings
    assert finding.code == "STG001"
    with pytest.raises(FileNotFoundError):
        usdlight.lint_stage(tmp_path / "missing.usda")
    with pytest.raises(TypeError):
        usdlight.lint_stage(42)


def test_lint_stage_reads_the_config_above_the_stage(tmp_path: Path) -> None:
    shutil.copy(SAMPLES / "geo/bad_no_normals.usda", tmp_path / "a.usda")
    assert [f.code for f in usdlight.lint_stage(tmp_path / "a.usda").findings] == ["GEO306"]
    (tmp_path / "pyproject.toml").write_text('[tool.usdlight]\nignore = ["GEO306"]\n')
    assert usdlight.lint_stage(tmp_path / "a.usda").findings == ()


def test_normalize_returns_typed_objects() -> None:
    scene = usdlight.normalize(SAMPLES / "clean/showcase.usda")
    assert {light.form for light in scene.lights} == {"spot", "point", "directional"}
    materials = {m.path: m for m in scene.materials}
    names = ("BluePlastic", "Floor", "RedPlastic")
    assert sorted(materials) == [f"/World/Looks/{n}" for n in names]
    # MODEL.md §4: a dielectric of ior 1.5 keeps (1 - 0.04) of its diffuse colour
    red = materials["/World/Looks/RedPlastic"]
    assert red.kd == pytest.approx((0.6 * 0.96, 0.08 * 0.96, 0.05 * 0.96), rel=1e-6)
    assert {m.path: m.material for m in scene.meshes}["/World/Geo/CoarseBall"] == red.path
    validate(scene.to_dict(), "scene")


def test_config_schema_is_in_sync(request: pytest.FixtureRequest) -> None:
    generated = json.dumps(config_schema(), indent=2) + "\n"
    if request.config.getoption("--update-golden"):
        SCHEMA.write_text(generated)
    assert SCHEMA.read_text() == generated, "run pytest --update-golden to regenerate it"


@pytest.mark.parametrize(
    "table",
    [
        {"select": ["STG", "lux104"], "fail-on": "warning", "max-findings": 10},
        {"severity": {"MAT206": "error"}, "per-path-ignores": {"legacy/**": ["STG"]}},
        {"rules": {"light-approximated": {"min-error": 0.05}}},
    ],
)
def test_valid_configs_pass_the_schema_and_the_loader(table: dict) -> None:
    validate(table, "config")
    config_from_table(table)


@pytest.mark.parametrize(
    "table",
    [
        {"colour": True},
        {"fail-on": "fatal"},
        {"max-findings": -1},
        {"rules": {"light-approximated": {"nonsense": 1}}},
        {"rules": {"not-a-rule": {}}},
    ],
)
def test_invalid_configs_fail_the_schema_and_the_loader(table: dict) -> None:
    from jsonschema import ValidationError

    with pytest.raises(ValidationError):
        validate(table, "config")
    with pytest.raises(ConfigError):
        config_from_table(table)


def test_pre_commit_hook_runs_on_usd_files_only(tmp_path: Path) -> None:
    """The manifest validates, and its entry and file pattern do what the README says in a
    real git repository (run as a local hook so no network install is needed)."""
    pytest.importorskip("pre_commit")
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    env = {**os.environ, "PRE_COMMIT_HOME": str(tmp_path / "cache")}
    pre_commit = [sys.executable, "-m", "pre_commit"]
    manifest = REPO / ".pre-commit-hooks.yaml"
    check = subprocess.run([*pre_commit, "validate-manifest", str(manifest)],
                           capture_output=True, text=True, env=env)  # fmt: skip
    assert check.returncode == 0, check.stdout + check.stderr

    import yaml

    (hook,) = yaml.safe_load(manifest.read_text())
    repo = tmp_path / "assets"
    repo.mkdir()
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    local = {**hook, "language": "system", "entry": f"{sys.executable} -m usdlight lint"}
    config = {"repos": [{"repo": "local", "hooks": [local]}]}
    (repo / ".pre-commit-config.yaml").write_text(yaml.safe_dump(config))
    shutil.copy(SAMPLES / "geo/bad_one_face_flipped.usda", repo / "bad.usda")
    (repo / "notes.txt").write_text("not a stage")
    subprocess.run(["git", "add", "."], cwd=repo, check=True)
    run = subprocess.run([*pre_commit, "run", "--all-files"], cwd=repo, capture_output=True,
                         text=True, env=env)  # fmt: skip
    assert run.returncode == 1, run.stdout + run.stderr  # GEO304 is an error
    assert "GEO304" in run.stdout
    assert "notes.txt" not in run.stdout


def test_lint_stage_on_an_open_stage_reads_every_time_sample() -> None:
    """An open pxr stage takes `time="all"` like a path does: the flip that happens only at
    frame 10 of the deforming sample is found there, and only there."""
    from pxr import Usd

    stage = Usd.Stage.Open(str(SAMPLES / "prod" / "flip_at_frame_10.usda"))
    default = usdlight.lint_stage(stage)
    assert "GEO304" not in {f.code for f in default.findings}
    every = usdlight.lint_stage(stage, time="all")
    (flip,) = [f for f in every.findings if f.code == "GEO304"]
    assert flip.data["times"] == [10.0]
