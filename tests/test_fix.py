"""`usdlight fix`: an override layer that repairs normals, never touching the source."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import FIXABLE_SAMPLES, SAMPLES

from usdlight.cli import main
from usdlight.engine import lint_file
from usdlight.fix import FixError, fix_stage


def _digest(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()
    }


@pytest.mark.parametrize(("sample", "code"), sorted(FIXABLE_SAMPLES.items()))
def test_fix_repairs_without_touching_the_source(tmp_path: Path, sample: str, code: str) -> None:
    source = tmp_path / "asset" / Path(sample).name
    source.parent.mkdir()
    shutil.copy(SAMPLES / sample, source)
    before = _digest(source.parent)
    assert code in {f.code for f in lint_file(str(source)).findings}

    output = tmp_path / "fixes" / "fix.usda"
    result = fix_stage(str(source), str(output))
    assert code in result.repaired["/World/Floor"].codes

    assert _digest(source.parent) == before  # the source folder is byte-identical
    text = output.read_text()
    assert "@../asset/" in text  # the override sublayers the stage by a relative path
    after = lint_file(str(output))
    codes = {f.code for f in after.findings}
    assert not codes & {"GEO301", "GEO302", "GEO303", "GEO304", "GEO311", "STG001", "STG002"}


def test_fixed_normals_are_unit_and_face_up(tmp_path: Path) -> None:
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_one_face_flipped.usda", source)
    fix_stage(str(source), str(tmp_path / "fix.usda"))
    (mesh,) = scene_from_stage(open_stage(str(tmp_path / "fix.usda"))).meshes
    assert mesh.normals is not None
    values = np.asarray(mesh.normals.values, dtype=np.float64)
    # the grid is flat and faces +Z: every repaired normal is exactly +Z (flat, unit)
    np.testing.assert_allclose(values, np.tile([0.0, 0.0, 1.0], (values.shape[0], 1)))


def test_indexed_normals_are_expanded_and_their_indices_blocked(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    source.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Mesh "M"\n{\n    uniform token subdivisionScheme = "none"\n'
        "    int[] faceVertexCounts = [3, 3]\n    int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]\n"
        "    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]\n"
        "    normal3f[] primvars:normals = [(0, 0, 3), (0, 0, 1)] (\n"
        '        interpolation = "vertex"\n    )\n'
        "    int[] primvars:normals:indices = [0, 1, 1, 1]\n}\n"
    )
    fix_stage(str(source), str(tmp_path / "fix.usda"))
    text = (tmp_path / "fix.usda").read_text()
    assert "primvars:normals:indices = None" in text  # blocked
    remaining = {f.code for f in lint_file(str(tmp_path / "fix.usda")).findings}
    assert not {c for c in remaining if c.startswith("GEO")}


def test_fix_refuses_to_overwrite_the_stage(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_normals_scaled.usda", source)
    with pytest.raises(FixError):
        fix_stage(str(source), str(source))
    assert main(["fix", str(source), "--output", str(source)]) == 2


def test_fix_cli_prints_what_it_did(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_normals_scaled.usda", source)
    assert main(["fix", str(source), "--output", str(tmp_path / "fix.usda")]) == 0
    out = capsys.readouterr().out
    assert "1 mesh(es) repaired" in out
    assert "renormalized 4 normals" in out


def test_fix_select_limits_the_repairs(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_normals_scaled.usda", source)
    result = fix_stage(str(source), str(tmp_path / "fix.usda"), codes=("GEO304",))
    assert result.repaired == {}
    assert (
        main(["fix", str(source), "--output", str(tmp_path / "f.usda"), "--select", "MAT201"]) == 2
    )


def test_fix_leaves_subdivision_surfaces_alone(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_subdiv_normals.usda", source)
    result = fix_stage(str(source), str(tmp_path / "fix.usda"))
    assert result.repaired == {}


def test_clean_stage_gets_an_empty_override(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "clean/showcase.usda", source)
    result = fix_stage(str(source), str(tmp_path / "fix.usda"))
    assert result.repaired == {}
    assert lint_file(str(tmp_path / "fix.usda")).findings == ()
