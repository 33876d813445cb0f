"""The command line in-process: exit codes, output formats, one-line errors."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import validate

from usdlight.cli import main

CLEAN = """#usda 1.0
(
    upAxis = "Y"
    metersPerUnit = 1
)
def Xform "World"
{
}
"""
NO_META = '#usda 1.0\ndef Xform "World"\n{\n}\n'


@pytest.fixture
def stages(tmp_path: Path) -> Path:
    (tmp_path / "clean.usda").write_text(CLEAN)
    (tmp_path / "nometa.usda").write_text(NO_META)
    return tmp_path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_clean_stage_exits_0(capsys, stages: Path) -> None:
    code, out, _ = run(capsys, "lint", str(stages / "clean.usda"))
    assert code == 0
    assert out.strip() == "0 errors, 0 warnings, 0 info in 1 stage"


def test_warning_exits_0_unless_fail_on_warning(capsys, stages: Path) -> None:
    path = str(stages / "nometa.usda")
    assert run(capsys, "lint", path)[0] == 0
    code, out, _ = run(capsys, "lint", path, "--fail-on", "warning")
    assert code == 1
    assert "warning STG003 <stage>: upAxis and metersPerUnit not authored" in out
    assert out.rstrip().endswith("0 errors, 1 warning, 0 info in 1 stage")


def test_error_exits_1(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "bad.usda"
    bad.write_text("garbage")
    code, out, _ = run(capsys, "lint", str(bad))
    assert code == 1
    assert "STG001" in out


def test_select_and_ignore(capsys, stages: Path) -> None:
    path = str(stages / "nometa.usda")
    code, out, _ = run(capsys, "lint", path, "--ignore", "STG003", "--fail-on", "info")
    assert code == 0
    assert "STG003" not in out
    code, out, _ = run(capsys, "lint", path, "--select", "STG001,STG002", "--fail-on", "info")
    assert code == 0
    assert "STG003" not in out
    code, _, err = run(capsys, "lint", path, "--select", "NOPE01")
    assert code == 2
    assert "unknown rule code or prefix 'NOPE01'" in err


def test_json_report_validates(capsys, stages: Path) -> None:
    code, out, _ = run(capsys, "lint", str(stages), "--format", "json")
    assert code == 0
    doc = json.loads(out)
    validate(doc, "report")
    assert doc["summary"] == {"error": 0, "warning": 1, "info": 0, "stages": 2}
    assert [s["stage"] for s in doc["stages"]] == sorted(s["stage"] for s in doc["stages"])


def test_missing_path_is_exit_2_one_line(capsys, tmp_path: Path) -> None:
    code, out, err = run(capsys, "lint", str(tmp_path / "nope.usda"))
    assert code == 2
    assert out == ""
    assert err.strip().count("\n") == 0
    assert "nope.usda: no such file or folder" in err


def test_unknown_option_is_exit_2(capsys, stages: Path) -> None:
    code, _, err = run(capsys, "lint", str(stages), "--frobnicate")
    assert code == 2
    assert "unrecognized arguments: --frobnicate" in err
    assert "Traceback" not in err


def test_output_file_and_unwritable_output(capsys, stages: Path, tmp_path: Path) -> None:
    target = tmp_path / "report.json"
    code, out, _ = run(
        capsys, "lint", str(stages / "clean.usda"), "--format", "json", "--output", str(target)
    )
    assert code == 0
    assert out == ""
    validate(json.loads(target.read_text()), "report")
    code, _, err = run(capsys, "lint", str(stages), "--output", str(tmp_path / "no" / "r.txt"))
    assert code == 2
    assert "cannot write" in err


def test_output_never_overwrites_an_input(capsys, stages: Path) -> None:
    victim = stages / "clean.usda"
    before = victim.read_bytes()
    code, _, err = run(capsys, "lint", str(victim), "--output", str(victim))
    assert code == 2
    assert "would overwrite an input" in err
    assert victim.read_bytes() == before


def _tree_hash(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_lint_and_normalize_write_nothing_next_to_inputs(capsys, stages: Path) -> None:
    (stages / "bad.usda").write_text("garbage")
    before = _tree_hash(stages)
    run(capsys, "lint", str(stages), "--format", "json")
    run(capsys, "normalize", str(stages / "clean.usda"))
    assert _tree_hash(stages) == before


def test_config_error_is_exit_2(capsys, stages: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "usdlight.toml"
    cfg.write_text('slect = ["STG"]\n')
    code, _, err = run(capsys, "lint", str(stages), "--config", str(cfg))
    assert code == 2
    assert "tool.usdlight.slect: unknown key" in err


def test_rules_and_rule(capsys) -> None:
    code, out, _ = run(capsys, "rules")
    assert code == 0
    assert any(line.startswith("STG001  stage-unreadable") for line in out.splitlines())
    code, out, _ = run(capsys, "rule", "stg002")
    assert code == 0
    assert out.startswith("# STG002 composition-error")
    assert "## Why it matters" in out
    code, _, err = run(capsys, "rule", "XYZ123")
    assert code == 2
    assert "unknown rule code" in err


def test_normalize_json_validates(capsys, stages: Path) -> None:
    code, out, _ = run(capsys, "normalize", str(stages / "clean.usda"))
    assert code == 0
    doc = json.loads(out)
    validate(doc, "scene")
    assert doc["up_axis"] == "Y"
    assert doc["meters_per_unit"] == 1.0
    assert doc["time"] is None
    assert doc["meshes"] == []


def test_normalize_bad_stage_is_exit_2(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "bad.usda"
    bad.write_text("garbage")
    code, out, err = run(capsys, "normalize", str(bad))
    assert code == 2
    assert out == ""
    assert "bad.usda: cannot be opened as a USD stage" in err
    assert len(err.strip().splitlines()) == 1


def test_python_dash_m_entry_point(stages: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "usdlight", "lint", str(stages / "clean.usda")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "in 1 stage" in proc.stdout


# --- issue 13, day-one defects ----------------------------------------------------------


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("usdlight: "), err
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "wanted"),
    [
        (["lint", ".", "--format", "bogus"],
         "usdlight: error: --format: 'bogus' is not one of text, json, sarif, junit, github"),
        (["lint", ".", "--fail-on", "fatal"],
         "usdlight: error: --fail-on: 'fatal' is not one of error, warning, info"),
        (["render", "x.usda", "--output", "o", "--mode", "toon"],
         "usdlight: error: --mode: 'toon' is not one of flat, gouraud, phong, reference, all"),
        (["lint", ".", "--jobs", "many"], "usdlight: error: --jobs: 'many' is not a whole number"),
        (["frobnicate"], "usdlight: error: COMMAND: 'frobnicate' is not one of "),
    ],
)  # fmt: skip
def test_argument_errors_are_one_line_naming_flag_and_values(
    capsys, argv: list[str], wanted: str
) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert _one_error_line(err).startswith(wanted)


def test_time_error_is_one_line_naming_the_flag(capsys) -> None:
    code, _, err = run(capsys, "lint", ".", "--time", "abc")
    assert code == 2
    line = _one_error_line(err)
    assert line.startswith("usdlight: error: --time: ")
    assert "'abc'" in line


def test_size_with_a_leading_minus_is_read_as_the_size(capsys, stages: Path, tmp_path) -> None:
    out_dir = tmp_path / "img"
    code, _, err = run(capsys, "render", str(stages / "clean.usda"), "--output", str(out_dir),
                       "--size", "-5x10")  # fmt: skip
    assert code == 2
    line = _one_error_line(err)
    assert "expected one argument" not in line
    assert line == "usdlight: error: --size -5x10: each side must be between 1 and 16384"
    assert not out_dir.exists()


def test_render_output_naming_a_file_is_a_usage_error(capsys, stages: Path, tmp_path) -> None:
    existing = tmp_path / "taken.txt"  # not .png/.exr: those name the one image to write
    existing.write_bytes(b"x")
    code, _, err = run(capsys, "render", str(stages / "clean.usda"), "--output", str(existing))
    assert code == 2
    line = _one_error_line(err)
    assert str(existing) in line
    assert "internal error" not in line
    assert existing.read_bytes() == b"x"


def test_a_folder_without_stages_is_exit_2(capsys, tmp_path: Path) -> None:
    empty = tmp_path / "empty_dir"
    empty.mkdir()
    (empty / "notes.txt").write_text("not a stage")
    code, out, err = run(capsys, "lint", str(empty))
    assert code == 2
    assert out == ""
    assert _one_error_line(err) == f"usdlight: error: no stage found under {empty}"
    code, _, err = run(capsys, "lint", str(empty), "--jobs", "2")
    assert code == 2


@pytest.mark.parametrize(
    "flags", [["--ignore", "STG001"], ["--ignore", "STG"], ["--select", "GEO"],
              ["--select", "GEO", "--ignore", "ALL"]],
)  # fmt: skip
def test_an_unreadable_stage_cannot_be_switched_off(capsys, tmp_path: Path, flags) -> None:
    bad = tmp_path / "garbage.usda"
    bad.write_text("this is not USD")
    code, out, _ = run(capsys, "lint", str(bad), *flags)
    assert code == 1
    assert "error   STG001" in out


def test_an_unreadable_stage_cannot_be_switched_off_by_config(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "garbage.usda"
    bad.write_text("this is not USD")
    cfg = tmp_path / "usdlight.toml"
    cfg.write_text('select = ["MAT"]\nignore = ["STG001"]\n'
                   '[per-path-ignores]\n"*.usda" = ["STG"]\n')  # fmt: skip
    code, out, _ = run(capsys, "lint", str(bad), "--config", str(cfg))
    assert code == 1
    assert "STG001" in out


@pytest.mark.parametrize(
    ("command", "patched"),
    [
        ("lint", "usdlight.engine.lint_file"),
        ("normalize", "usdlight.stage.open_stage"),
        ("fix", "usdlight.fix.fix_stage"),
    ],
)
def test_outputs_are_checked_before_any_work(
    capsys, monkeypatch, stages: Path, tmp_path: Path, command: str, patched: str
) -> None:
    def forbidden(*args, **kwargs):
        raise AssertionError(f"{patched} ran before --output was checked")

    monkeypatch.setattr(patched, forbidden)
    missing = tmp_path / "no" / "such" / "dir" / "r.usda"
    code, _, err = run(capsys, command, str(stages / "clean.usda"), "--output", str(missing))
    assert code == 2
    line = _one_error_line(err)
    assert line.startswith(f"usdlight: error: cannot write {missing}: ")
    a_folder = tmp_path / "a_folder"
    a_folder.mkdir()
    code, _, err = run(capsys, command, str(stages / "clean.usda"), "--output", str(a_folder))
    assert code == 2
    assert _one_error_line(err) == f"usdlight: error: cannot write {a_folder}: it is a folder"


def test_render_output_is_checked_before_any_work(capsys, monkeypatch, stages, tmp_path) -> None:
    def forbidden(*args, **kwargs):
        raise AssertionError("rendered before --output was checked")

    monkeypatch.setattr("usdlight.render.run.render_stage", forbidden)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "render", str(stages / "clean.usda"), "--output",
                       str(blocker / "sub"))  # fmt: skip
    assert code == 2
    assert _one_error_line(err).startswith(f"usdlight: error: cannot write {blocker / 'sub'}: ")


def test_rule_accepts_its_name(capsys) -> None:
    code, by_name, _ = run(capsys, "rule", "stage-unreadable")
    assert code == 0
    assert by_name.startswith("# STG001 stage-unreadable")
    _, by_code, _ = run(capsys, "rule", "STG001")
    assert by_name == by_code
    code, _, err = run(capsys, "rule", "no-such-rule")
    assert code == 2
    assert "unknown rule code or name 'no-such-rule'" in _one_error_line(err)


GRID_ONE_BAD_POINT = """#usda 1.0
(
    upAxis = "Z"
    metersPerUnit = 1
)
def Mesh "Grid"
{
    int[] faceVertexCounts = [4, 4, 4, 4]
    int[] faceVertexIndices = [0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7]
    point3f[] points = [(0,0,0), (1,0,0), (2,0,0), (0,1,0), (1,1,0), (2,1,0), (0,2,0), (1,2,0),
        (2,2,0)]
    normal3f[] normals = [(0,0,1), (0,0,1), (0,0,1), (0,0,1), (1,0,0), (0,0,1), (0,0,1),
        (0,0,1), (0,0,1)] (
        interpolation = "vertex"
    )
    float3[] extent = [(0, 0, 0), (2, 2, 0)]
    uniform token subdivisionScheme = "none"
}
"""
"""A flat 2x2-quad grid facing +Z whose centre point (index 4, a corner of all four quads)
has a normal along +X: one bad point of 9, i.e. 4 bad face-vertices of 16."""


def test_geo307_counts_the_points_of_vertex_normals(capsys, tmp_path: Path) -> None:
    stage = tmp_path / "grid.usda"
    stage.write_text(GRID_ONE_BAD_POINT)
    code, out, _ = run(capsys, "lint", str(stage), "--format", "json", "--select", "GEO307")
    assert code == 0
    (finding,) = json.loads(out)["stages"][0]["findings"]
    assert finding["code"] == "GEO307"
    data = finding["data"]
    assert (data["count"], data["total"], data["element"]) == (1, 9, "point")
    assert data["first_indices"] == [4]
    assert finding["message"].startswith("1 of 9 points has a normal more than 45°")


NORMALIZE_TEXT_STAGE = """#usda 1.0
(
    upAxis = "Y"
    metersPerUnit = 1
)
def Xform "World"
{
    def SphereLight "Off"
    {
        float inputs:intensity = 0
    }
    def Mesh "Red"
    {
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        color3f[] primvars:displayColor = [(1, 0, 0)] (interpolation = "constant")
        uniform token subdivisionScheme = "none"
    }
    def Mesh "Plain"
    {
        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
        point3f[] points = [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
        uniform token subdivisionScheme = "none"
    }
}
"""


def test_normalize_text_names_fallbacks_and_dropped_lights(capsys, tmp_path: Path) -> None:
    stage = tmp_path / "n.usda"
    stage.write_text(NORMALIZE_TEXT_STAGE)
    code, out, _ = run(capsys, "normalize", str(stage), "--format", "text")
    assert code == 0
    lines = out.splitlines()
    light = lines.index(next(line for line in lines if line.startswith("  light /World/Off")))
    assert "none" in lines[light]
    assert lines[light + 1] == "      ~ zero intensity"  # why the light has form none
    red = next(line for line in lines if line.startswith("  mesh /World/Red"))
    assert red.startswith("  mesh /World/Red: 3 points, 1 face, ")
    assert red.endswith("material displayColor")
    plain = next(line for line in lines if line.startswith("  mesh /World/Plain"))
    assert plain.startswith("  mesh /World/Plain: 4 points, 2 faces, ")
    assert plain.endswith("material fallback grey")
    assert "None" not in out


def test_default_jobs_lint_a_small_batch_in_process(
    capsys, monkeypatch, stages: Path, tmp_path: Path
) -> None:
    """Starting workers costs more than it saves below batch.MIN_BATCH_STAGES small stages;
    at or above it (or with --jobs N > 1 given) the batch goes to workers."""
    from usdlight import batch
    from usdlight.engine import lint_paths

    calls: list[int] = []

    def fake_batch(paths, config, time, **kwargs):
        calls.append(len(paths))
        return lint_paths(paths, config)

    monkeypatch.setattr(batch, "lint_batch", fake_batch)
    monkeypatch.setattr(batch, "default_jobs", lambda: 2)
    few = tmp_path / "few"
    few.mkdir()
    for i in range(3):
        (few / f"s{i}.usda").write_text(CLEAN)
    assert run(capsys, "lint", str(few))[0] == 0
    assert calls == []  # in-process
    many = tmp_path / "many"
    many.mkdir()
    for i in range(batch.MIN_BATCH_STAGES):
        (many / f"s{i:03d}.usda").write_text(CLEAN)
    assert run(capsys, "lint", str(many))[0] == 0
    assert calls == [batch.MIN_BATCH_STAGES]
    assert run(capsys, "lint", str(few), "--jobs", "2")[0] == 0  # asked for: workers
    assert calls == [batch.MIN_BATCH_STAGES, 3]
    big = few / "big.usda"
    big.write_text(CLEAN + "#" * batch.MIN_BATCH_BYTES)
    assert run(capsys, "lint", str(few))[0] == 0  # few stages, but big ones
    assert calls == [batch.MIN_BATCH_STAGES, 3, 4]
