"""`lint --time all` / `time = "all"`: every authored time sample, each defect once."""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import pytest
from conftest import SAMPLES, validate
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

from usdlight.cli import main
from usdlight.config import Config, ConfigError, config_from_table
from usdlight.engine import lint_file, lint_opened, lint_paths
from usdlight.findings import Finding, Location, Severity
from usdlight.fix import fix_stage
from usdlight.scene import extract
from usdlight.stage import open_stage
from usdlight.timesamples import (
    MAX_LISTED_TIMES,
    due_records,
    merge_over_times,
    message_shape,
    record_times,
)

FLIP = SAMPLES / "prod" / "flip_at_frame_10.usda"
LIGHT_NAN = SAMPLES / "prod" / "light_nan_at_frame_5.usda"
FRAMES = [float(f) for f in range(1, 13)]
BALL_FACES = 24 + 10 * 24 + 24
"""The sample's UV sphere (12 rings, 24 segments): two fans of 24 triangles, 10 quad rings."""


def _codes(result: Any) -> list[tuple[str, str | None]]:
    return [(f.code, f.location.prim) for f in result.findings]


# --------------------------------------------------------------------------- sample stages


def test_flip_at_frame_10_passes_the_default_lint() -> None:
    assert lint_file(str(FLIP)).findings == ()
    assert lint_file(str(LIGHT_NAN)).findings == ()


def test_time_all_finds_the_flip_at_frame_10_once() -> None:
    result = lint_file(str(FLIP), time="all")
    assert _codes(result) == [("GEO304", "/World/Ball")]
    (flip,) = result.findings
    assert flip.data["times"] == [10.0]
    assert flip.data["time_count"] == 1
    assert flip.data["count"] == BALL_FACES  # every face at frame 10
    assert flip.message.startswith(f"{BALL_FACES} of {BALL_FACES} faces")
    assert flip.message.endswith(" (at time 10)")


def test_time_all_finds_the_nan_intensity_at_frame_5() -> None:
    result = lint_file(str(LIGHT_NAN), time="all")
    assert _codes(result) == [("LUX104", "/World/Key")]
    (nan,) = result.findings
    assert nan.severity is Severity.ERROR
    assert nan.location.property == "inputs:intensity"
    assert (nan.data["times"], nan.data["time_count"]) == ([5.0], 1)


def test_config_time_all_is_the_same_as_the_flag() -> None:
    config = config_from_table({"time": "all"})
    assert config.time == "all"
    by_config = lint_file(str(FLIP), config)
    assert by_config.to_dict() == lint_file(str(FLIP), time="all").to_dict()
    # --time T on the command line wins over the file's "all"
    assert lint_file(str(FLIP), config, time=1.0).findings == ()
    assert _codes(lint_file(str(FLIP), time=10.0)) == [("GEO304", "/World/Ball")]


@pytest.mark.parametrize("value", ["every", True, float("nan"), [1]])
def test_config_time_rejects_anything_else(value: Any) -> None:
    with pytest.raises(ConfigError, match=r"tool\.usdlight\.time"):
        config_from_table({"time": value})


def test_config_time_accepts_a_number() -> None:
    assert config_from_table({"time": 24}).time == 24.0
    assert Config().time is None


def test_cli_time_all(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(SAMPLES)
    code = main(["lint", "prod/flip_at_frame_10.usda", "--time", "all", "--format", "json"])
    document = json.loads(capsys.readouterr().out)
    validate(document, "report")
    assert code == 1
    (finding,) = document["stages"][0]["findings"]
    assert (finding["code"], finding["data"]["times"]) == ("GEO304", [10.0])
    assert main(["lint", "prod/flip_at_frame_10.usda"]) == 0
    capsys.readouterr()
    assert main(["lint", "prod/flip_at_frame_10.usda", "--time", "alll"]) == 2
    err = capsys.readouterr().err
    assert "--time" in err
    assert "all" in err
    assert len(err.strip().splitlines()) == 1


def test_a_stage_without_time_samples_lints_as_by_default() -> None:
    stage = SAMPLES / "geo" / "bad_few_faces_flipped.usda"
    default = lint_file(str(stage))
    assert default.findings
    assert lint_file(str(stage), time="all").to_dict() == default.to_dict()


def test_fix_output_lints_clean_at_every_sample(tmp_path: Path) -> None:
    out = tmp_path / "flip_fixed.usda"
    fix_stage(str(FLIP), str(out))
    assert lint_file(str(out), time="all").findings == ()


# --------------------------------------------------------------------------- reading once


def test_each_sample_is_read_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = {"scene": 0, "mesh": 0, "points": 0, "normals": 0}

    def counting(name: str, fn: Any) -> Any:
        def wrapped(*args: Any, **kwargs: Any) -> Any:
            calls[name] += 1
            return fn(*args, **kwargs)

        return wrapped

    monkeypatch.setattr(extract, "scene_from_stage", counting("scene", extract.scene_from_stage))
    monkeypatch.setattr(extract, "mesh_from_prim", counting("mesh", extract.mesh_from_prim))
    monkeypatch.setattr(extract, "_mesh_points", counting("points", extract._mesh_points))
    monkeypatch.setattr(extract, "_mesh_normals", counting("normals", extract._mesh_normals))
    lint_file(str(FLIP), time="all")
    # the whole stage once; then only the two varying arrays of the one mesh, once a sample
    assert calls == {"scene": 1, "mesh": 1, "points": 12, "normals": 12}


def test_sampler_names_the_varying_attributes() -> None:
    opened = open_stage(str(FLIP))
    sampler = extract.TimeSampler(opened)
    assert list(sampler.times) == FRAMES
    assert sampler.meshes == {"/World/Ball": frozenset({"points", "primvars:normals"})}
    assert sampler.lights == frozenset()
    assert sampler.materials == frozenset()
    light = extract.TimeSampler(open_stage(str(LIGHT_NAN)))
    assert (light.lights, dict(light.meshes)) == (frozenset({"/World/Key"}), {})


def _grid_stage(path: Path, flipped_at: dict[int, int], points_only: bool = False) -> None:
    """A 4 x 4 grid of quads facing +Z with faceVarying normals sampled at frames 1-6; at
    frame f the first `flipped_at[f]` faces' normals point down. With `points_only` a
    second grid has only its points sampled (its normals are a default value)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    n = 4
    pts = [Gf.Vec3f(x, y, 0) for y in range(n + 1) for x in range(n + 1)]
    idx = []
    for y in range(n):
        for x in range(n):
            a = y * (n + 1) + x
            idx += [a, a + 1, a + n + 2, a + n + 1]
    for name in ("Grid", "Wave") if points_only else ("Grid",):
        mesh = UsdGeom.Mesh.Define(stage, f"/World/{name}")
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * n * n))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(idx))
        mesh.CreateSubdivisionSchemeAttr("none")
        mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(
            Vt.Vec3fArray([Gf.Vec3f(0.5, 0.5, 0.5)])
        )
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying
        )
        for frame in range(1, 7):
            lift = Gf.Vec3f(0, 0, 0.1 * frame)
            mesh.GetPointsAttr().Set(Vt.Vec3fArray([p + lift for p in pts]), frame)
            if name == "Wave":
                continue
            flipped = flipped_at.get(frame, 0)
            normals = [Gf.Vec3f(0, 0, -1 if i // 4 < flipped else 1) for i in range(len(idx))]
            pv.Set(Vt.Vec3fArray(normals), frame)
        if name == "Wave":
            pv.Set(Vt.Vec3fArray([Gf.Vec3f(0, 0, 1)] * len(idx)))
    stage.GetRootLayer().Save()


def test_counts_merge_to_the_worst_time(tmp_path: Path) -> None:
    path = tmp_path / "grid.usda"
    _grid_stage(path, {2: 1, 4: 3, 5: 2})
    assert lint_file(str(path)).findings == ()
    result = lint_file(str(path), time="all")
    flips = [f for f in result.findings if f.code == "GEO304"]
    assert len(flips) == 1, [f.message for f in result.findings]
    assert flips[0].data["count"] == 3
    assert (flips[0].data["times"], flips[0].data["time_count"]) == ([2.0, 4.0, 5.0], 3)
    assert "3 of 16" in flips[0].message
    assert flips[0].message.endswith(" (at times 2, 4, 5)")


def test_a_points_only_mesh_rereads_its_points_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "wave.usda"
    _grid_stage(path, {3: 1}, points_only=True)
    sampler = extract.TimeSampler(open_stage(str(path)))
    assert sampler.meshes["/World/Wave"] == frozenset({"points"})
    read: list[str] = []
    real = extract._mesh_normals

    def normals(mesh: Any, t: Any, *hint: Any) -> Any:  # (the mesh reader's Authored)
        read.append(str(mesh.GetPath()))
        return real(mesh, t, *hint)

    monkeypatch.setattr(extract, "_mesh_normals", normals)
    result = lint_file(str(path), time="all")
    assert _codes(result) == [("GEO304", "/World/Grid")]
    # Wave's normals: read once (the base read); Grid's: once per sample (1-6)
    assert read.count("/World/Wave") == 1
    assert read.count("/World/Grid") == 6


# --------------------------------------------------------------------------- the merge rule


def _finding(code: str, message: str, count: int, prim: str = "/A") -> Finding:
    return Finding(
        code=code,
        name="x",
        severity=Severity.ERROR,
        message=message,
        location=Location(prim=prim, property="normals", layer="a.usda"),
        data={"count": count},
    )


def test_merge_rule_by_hand() -> None:
    per_time = [
        (3.0, [_finding("GEO304", "2 of 9 faces flipped", 2), _finding("GEO301", "x", 1, "/S")]),
        (1.0, [_finding("GEO304", "5 of 9 faces flipped", 5), _finding("GEO301", "x", 1, "/S")]),
        (2.0, [_finding("GEO304", "5 of 9 faces flipped", 5), _finding("GEO304", "other", 1)]),
    ]
    merged = merge_over_times(per_time, lambda f: f.location.prim == "/A")
    by = {(f.code, f.location.prim, f.message): f for f in merged}
    assert len(merged) == 3
    # worst count 5; tie: earliest (1.0)
    flip = by[("GEO304", "/A", "5 of 9 faces flipped (at times 1, 2, 3)")]
    assert dict(flip.data) == {"count": 5, "times": [1.0, 2.0, 3.0], "time_count": 3}
    assert dict(by[("GEO304", "/A", "other (at time 2)")].data) == {
        "count": 1, "times": [2.0], "time_count": 1
    }  # fmt: skip
    assert dict(by[("GEO301", "/S", "x")].data) == {"count": 1}  # static: no times
    shuffled = [(t, list(reversed(fs))) for t, fs in reversed(per_time)]
    assert merge_over_times(shuffled, lambda f: f.location.prim == "/A") == merged


def test_times_lists_the_first_few() -> None:
    times = list(range(20))
    random.Random(1).shuffle(times)
    per_time = [(float(t), [_finding("LUX104", f"value {t} bad", 1)]) for t in times]
    (merged,) = merge_over_times(per_time, lambda f: True)
    assert merged.data["times"] == [float(t) for t in range(MAX_LISTED_TIMES)]
    assert merged.data["time_count"] == 20
    # equal counts: the earliest time's message
    assert merged.message == "value 0 bad (at 20 times: 0, 1, 2, 3, 4, 5, 6, 7, ...)"


def test_message_shape_ignores_counts_and_grammatical_number() -> None:
    one = "1 face has normals opposing its winding (rightHanded)"
    many = "288 faces have normals opposing their winding (rightHanded)"
    assert message_shape(one) == message_shape(many)
    assert message_shape("2 vertices are unused") == message_shape("1 vertex is unused")
    assert message_shape("1 face is degenerate") != message_shape("1 point is degenerate")
    assert message_shape("intensity = nan") != message_shape("intensity = 3.5")


def test_each_record_is_checked_at_its_own_samples(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A grid sampled at frames 1-6 and a light sampled at 10 (NaN) and 20: the light's
    defect is at 10 (its first sample, although the stage's first is 1), and the grid is
    not read again at 10 or 20 (its last sample holds)."""
    path = tmp_path / "lit.usda"
    _grid_stage(path, {})
    stage = Usd.Stage.Open(str(path))
    light = UsdLux.SphereLight.Define(stage, "/World/Key")
    UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(0, 0, 3))
    light.CreateIntensityAttr().Set(float("nan"), 10)
    light.GetIntensityAttr().Set(5.0, 20)
    stage.GetRootLayer().Save()
    del stage
    calls: list[float] = []
    real = extract._mesh_points

    def points(mesh: Any, t: Any) -> Any:
        calls.append(t.GetValue() if not t.IsEarliestTime() else -1.0)
        return real(mesh, t)

    monkeypatch.setattr(extract, "_mesh_points", points)
    result = lint_file(str(path), time="all")
    assert _codes(result) == [("LUX104", "/World/Key")]
    assert (result.findings[0].data["times"], result.findings[0].data["time_count"]) == (
        [10.0], 1
    )  # fmt: skip
    assert sorted(calls) == FRAMES[:6]


def test_a_material_input_that_goes_nan_at_one_sample(tmp_path: Path) -> None:
    path = tmp_path / "shaded.usda"
    _grid_stage(path, {})
    stage = Usd.Stage.Open(str(path))
    material = UsdShade.Material.Define(stage, "/World/Looks/Paint")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Paint/Surface")
    shader.CreateIdAttr("UsdPreviewSurface")
    rough = shader.CreateInput("roughness", Sdf.ValueTypeNames.Float)
    for frame, value in ((1, 0.5), (2, 0.4), (3, float("nan")), (4, 0.3)):
        rough.Set(value, frame)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    grid = stage.GetPrimAtPath("/World/Grid")
    UsdShade.MaterialBindingAPI.Apply(grid).Bind(material)
    stage.GetRootLayer().Save()
    del stage
    assert [f.code for f in lint_file(str(path)).findings if f.severity is Severity.ERROR] == []
    result = lint_file(str(path), time="all")
    nan = [f for f in result.findings if f.code == "MAT204"]
    assert len(nan) == 1, [(f.code, f.message) for f in result.findings]
    assert nan[0].location.prim.startswith("/World/Looks/Paint")
    assert (nan[0].data["times"], nan[0].data["time_count"]) == ([3.0], 1)


class _Mesh:
    def __init__(self, path: str, material: str | None) -> None:
        self.path, self.material = path, material


def test_record_times_and_due_records_by_hand() -> None:
    own = {"/M": (3.0, 1.0), "/Looks/A": (2.0, 5.0), "/L": (10.0,)}
    meshes = [_Mesh("/M", "/Looks/A"), _Mesh("/N", "/Looks/A"), _Mesh("/O", None)]
    times = record_times(own, meshes, ["/Looks/A"])
    assert times == {
        "/L": (10.0,), "/Looks/A": (2.0, 5.0), "/M": (1.0, 2.0, 3.0, 5.0), "/N": (2.0, 5.0)
    }  # fmt: skip
    assert due_records(times) == [
        (2.0, frozenset({"/M"})),
        (3.0, frozenset({"/M"})),
        (5.0, frozenset({"/M", "/N", "/Looks/A"})),
    ]


def test_an_opened_stage_and_a_batch_of_workers_lint_every_sample() -> None:
    assert _codes(lint_opened(open_stage(str(FLIP)), time="all")) == [("GEO304", "/World/Ball")]
    from usdlight.batch import lint_batch

    config = config_from_table({"time": "all"})
    paths = [str(FLIP), str(LIGHT_NAN)]
    in_workers = lint_batch(paths, config, jobs=2)
    assert in_workers.to_dict() == lint_paths(paths, time="all").to_dict()
    assert [_codes(s) for s in in_workers.stages] == [
        [("GEO304", "/World/Ball")],
        [("LUX104", "/World/Key")],
    ]


@pytest.mark.parametrize("stage", [FLIP, SAMPLES / "clean" / "skinned.usda"], ids=lambda p: p.name)
def test_a_reread_record_is_the_record_read_at_that_time(stage: Path) -> None:
    """Each record re-read by the sampler equals the one a whole extraction at that time
    reads (a skinned mesh posed again; a cache's arrays swapped)."""
    import numpy as np

    opened = open_stage(str(stage))
    sampler = extract.TimeSampler(opened)
    assert len(sampler.times) >= 2
    base = extract.scene_from_stage(opened, sampler.times[0])
    for t in sampler.times[1:]:
        whole = {m.path: m for m in extract.scene_from_stage(opened, t).meshes}
        for mesh in sampler.at(base, t).meshes:
            np.testing.assert_array_equal(mesh.points, whole[mesh.path].points)
            assert mesh.normals is not None
            assert whole[mesh.path].normals is not None
            np.testing.assert_array_equal(mesh.normals.values, whole[mesh.path].normals.values)
    moved = sampler.at(base, sampler.times[-1]).meshes[0].points
    assert not np.array_equal(moved, base.meshes[0].points)  # the pose or cache did change


def test_a_light_whose_parent_scales_to_zero_at_one_frame(tmp_path: Path) -> None:
    path = tmp_path / "rig.usda"
    _grid_stage(path, {})
    stage = Usd.Stage.Open(str(path))
    rig = UsdGeom.Xform.Define(stage, "/World/Rig")
    scale = rig.AddScaleOp()
    for frame in (1, 2, 3, 4):
        scale.Set(Gf.Vec3f(0.0 if frame == 3 else 1.0), frame)
    light = UsdLux.SphereLight.Define(stage, "/World/Rig/Key")
    UsdGeom.Xformable(light).AddTranslateOp().Set(Gf.Vec3d(0, 0, 3))
    light.CreateIntensityAttr(5.0)
    stage.GetRootLayer().Save()
    del stage
    assert lint_file(str(path)).findings == ()
    result = lint_file(str(path), time="all")
    assert _codes(result) == [("LUX107", "/World/Rig/Key")]
    assert (result.findings[0].data["times"], result.findings[0].data["time_count"]) == (
        [3.0], 1
    )  # fmt: skip
