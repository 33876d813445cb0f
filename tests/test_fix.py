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


_SAMPLED = """#usda 1.0
(
    upAxis = "Z"
    metersPerUnit = 1
    startTimeCode = 1
    endTimeCode = 3
    timeCodesPerSecond = 30
)
def Mesh "M"
{
    uniform token subdivisionScheme = "none"
    int[] faceVertexCounts = [3, 3]
    int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
    point3f[] points.timeSamples = {
        1: [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
        2: [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
        3: [(0, 0, 2), (2, 0, 2), (2, 2, 2), (0, 2, 2)]
    }
    normal3f[] primvars:normals.timeSamples = {
        1: [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)],
        2: [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, -1), (0, 0, -1), (0, 0, -1)],
        3: [(0, 0, 3), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)]
    }
    normal3f[] primvars:normals DEFAULT(
        interpolation = "faceVarying"
    )
}
"""


def test_time_sampled_normals_are_repaired_sample_by_sample(tmp_path: Path) -> None:
    """Sample 2 has its second face flipped, sample 3 one normal three long: each is
    repaired against the mesh at its own time, sample 1 is written as authored."""
    from pxr import Usd, UsdGeom

    source = tmp_path / "asset" / "anim.usda"
    source.parent.mkdir()
    source.write_text(_SAMPLED.replace("DEFAULT", ""))
    before = _digest(source.parent)
    assert "GEO304" in {f.code for f in lint_file(str(source), time=2.0).findings}

    output = tmp_path / "fix.usda"
    result = fix_stage(str(source), str(output))
    assert set(result.repaired["/M"].codes) == {"GEO301", "GEO304"}
    assert result.sampled["/M"] == (1.0, 2.0, 3.0)
    assert _digest(source.parent) == before
    # the override keeps the source's time frame (else its samples would be retimed)
    assert "timeCodesPerSecond = 30" in output.read_text()
    for t in (1.0, 2.0, 3.0):  # every sample lints clean for what was fixed
        codes = {f.code for f in lint_file(str(output), time=t).findings}
        assert not codes & {"GEO301", "GEO302", "GEO304"}, (t, codes)
    fixed = Usd.Stage.Open(str(output))
    attr = UsdGeom.PrimvarsAPI(fixed.GetPrimAtPath("/M")).GetPrimvar("normals").GetAttr()
    up = np.tile([0.0, 0.0, 1.0], (6, 1))
    for t in (1.0, 2.0, 3.0):  # a flat plane facing +Z: the only right answer is +Z
        np.testing.assert_allclose(np.asarray(attr.Get(t), dtype=np.float64), up, atol=1e-7)


def test_time_sampled_normals_with_a_default_are_skipped(tmp_path: Path) -> None:
    source = tmp_path / "anim.usda"
    default = "= [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)] "
    source.write_text(_SAMPLED.replace("DEFAULT", default))
    result = fix_stage(str(source), str(tmp_path / "fix.usda"))
    assert result.repaired == {}
    assert "default value and time samples" in result.skipped["/M"]


def test_gprims_and_instances_are_never_a_crash(tmp_path: Path) -> None:
    """Gprims (tessellated with analytic normals) and instanced meshes need no repair; the
    override is empty and lints clean."""
    for name in ("gprims.usda", "native_instances.usda", "chess_instancers.usda"):
        source = tmp_path / name
        shutil.copy(SAMPLES / "clean" / name, source)
        result = fix_stage(str(source), str(tmp_path / f"fix_{name}"))
        assert result.repaired == {}, name
        assert lint_file(str(tmp_path / f"fix_{name}")).findings == (), name


def test_flip_orientation_only_answers_geo304(tmp_path: Path) -> None:
    source = tmp_path / "a.usda"
    shutil.copy(SAMPLES / "geo/bad_winding_left_handed.usda", source)
    out = tmp_path / "fix.usda"
    result = fix_stage(str(source), str(out), codes=("GEO301",), flip_orientation=True)
    assert result.repaired == {}
    assert "orientation" not in out.read_text()


_SAMPLED_LEFT = """#usda 1.0
(
    upAxis = "Z"
    metersPerUnit = 1
)
def Mesh "M"
{
    uniform token subdivisionScheme = "none"
    uniform token orientation = "leftHanded"
    int[] faceVertexCounts = [4, 4]
    int[] faceVertexIndices = [0, 1, 4, 3, 1, 2, 5, 4]
    point3f[] points = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (1, 1, 0), (2, 1, 0)]
    normal3f[] primvars:normals.timeSamples = {
        1: [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1)],
        2: [(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 0)]
    }
    normal3f[] primvars:normals (
        interpolation = "vertex"
    )
}
"""


def test_time_sampled_normals_of_a_mesh_wound_against_them(tmp_path: Path) -> None:
    """Both quads are wound counter-clockwise seen from their +Z normals under leftHanded
    (the winding is at fault): the zero normal of sample 2 is repaired, in the authored
    normals' side (+Z), the others are kept, and orientation is not flipped for sampled
    normals (said in a note)."""
    from pxr import Usd, UsdGeom

    source = tmp_path / "a.usda"
    source.write_text(_SAMPLED_LEFT)
    out = tmp_path / "fix.usda"
    result = fix_stage(str(source), str(out), flip_orientation=True)
    assert result.repaired["/M"].codes == ("GEO302",)
    assert any("time-sampled" in note for note in result.notes["/M"])
    assert "orientation" not in out.read_text()
    stage = Usd.Stage.Open(str(out))
    attr = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/M")).GetPrimvar("normals").GetAttr()
    np.testing.assert_allclose(np.asarray(attr.Get(2.0), dtype=float), np.tile([0, 0, 1.0], (6, 1)),
                               atol=1e-7)  # fmt: skip
