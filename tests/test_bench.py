"""`usdlight bench`: times, errors per mesh, the recommendation and the tessellation search.

The stage whose answer is known by construction: a cube with flat normals under a single
directional light and no specular term (its shading is constant on every face, so flat
shading is exact), beside a coarse UV sphere with a tight highlight (roughness 0.4: p = 19,
k_s x 10.5 energy-normalized) that Gouraud misses and Phong draws. The sphere's found
tessellation is checked again here without bench's code: subdivided, drawn, and its display
codes compared with the reference's in numpy.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import CORPUS, _vtk_renders, corpus_or_skip, validate

from usdlight.cli import main
from usdlight.render.compare import ImageError
from usdlight.report.bench import (
    BENCH_TIME_TIE,
    BenchResult,
    MeshBench,
    ModeBench,
    Tessellation,
    bench_document,
    qualifies,
    recommend,
    render_bench_text,
)

pytestmark = pytest.mark.render

SIZE = 64
"""Small enough for the file to run in well under a minute; the sphere still covers ~370
pixels, the cube ~420."""


@pytest.fixture
def vtk() -> None:
    """Skips the test where off-screen VTK rendering is not available."""
    if not _vtk_renders():
        pytest.skip("off-screen VTK rendering is not available")


def _floats(rows: Any) -> str:
    return ", ".join("(" + ", ".join(f"{v:.9g}" for v in r) + ")"
                     for r in np.asarray(rows, dtype=np.float64).reshape(-1, 3))  # fmt: skip


def _ints(values: Any) -> str:
    return ", ".join(str(int(i)) for i in values)


def _outward(points: np.ndarray, faces: list[list[int]]) -> list[list[int]]:
    """Faces wound counter-clockwise seen from outside (the solid is centred at 0)."""
    out = []
    for f in faces:
        p = points[f]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        out.append(f if np.dot(n, p.mean(axis=0)) > 0 else f[::-1])
    return out


def _mesh(name: str, points: Any, faces: list[list[int]], normals: Any, interp: str,
          extra: str) -> str:  # fmt: skip
    return f"""
    def Mesh "{name}"{extra}
        int[] faceVertexCounts = [{_ints(len(f) for f in faces)}]
        int[] faceVertexIndices = [{_ints(i for f in faces for i in f)}]
        point3f[] points = [{_floats(points)}]
        normal3f[] primvars:normals = [{_floats(normals)}] (
            interpolation = "{interp}"
        )
        uniform token subdivisionScheme = "none"
    }}
"""


def cube_and_sphere(segments: int = 16, rings: int = 8, roughness: float = 0.4) -> str:
    """A flat-shaded, unlit-by-specular cube at x = -1 and a smooth UV sphere at x = +1
    (`segments` x `rings`, radius 0.6, a glossy UsdPreviewSurface) under one DistantLight."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.5
    quads = _outward(corners, [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6],
                               [0, 2, 6, 4], [1, 5, 7, 3]])  # fmt: skip
    flat = []
    for q in quads:
        p = corners[q]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        flat += [n / np.linalg.norm(n)] * 4
    unit = [[0.0, 1.0, 0.0]]
    for i in range(1, rings):
        t = math.pi * i / rings
        unit += [[math.sin(t) * math.cos(u), math.cos(t), math.sin(t) * math.sin(u)]
                 for u in (2 * math.pi * j / segments for j in range(segments))]  # fmt: skip
    unit.append([0.0, -1.0, 0.0])
    sphere = np.array(unit)

    def ring(i: int, j: int) -> int:
        return 1 + (i - 1) * segments + j % segments

    faces = [[0, ring(1, j), ring(1, j + 1)] for j in range(segments)]
    faces += [[len(unit) - 1, ring(rings - 1, j + 1), ring(rings - 1, j)] for j in range(segments)]
    faces += [[ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)]
              for i in range(1, rings - 1) for j in range(segments)]  # fmt: skip
    faces = _outward(sphere, faces)
    cube_extra = ("\n    {\n        color3f[] primvars:displayColor = [(0.7, 0.4, 0.2)] (\n"
                  '            interpolation = "constant"\n        )')  # fmt: skip
    sphere_extra = ('(\n        prepend apiSchemas = ["MaterialBindingAPI"]\n    )\n    {\n'
                    "        rel material:binding = </World/Looks/Glossy>")  # fmt: skip
    x = np.array([1.0, 0.0, 0.0])
    cube = _mesh("Cube", corners - x, quads, flat, "faceVarying", cube_extra)
    ball = _mesh("Sphere", sphere * 0.6 + x, faces, sphere, "vertex", sphere_extra)
    return f"""#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)

def Xform "World"
{{
    def Scope "Looks"
    {{
        def Material "Glossy"
        {{
            token outputs:surface.connect = </World/Looks/Glossy/Surface.outputs:surface>

            def Shader "Surface"
            {{
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor = (0.1, 0.2, 0.6)
                int inputs:useSpecularWorkflow = 1
                color3f inputs:specularColor = (0.6, 0.6, 0.6)
                float inputs:roughness = {roughness}
                token outputs:surface
            }}
        }}
    }}
{cube}{ball}
    def DistantLight "Sun"
    {{
        float inputs:intensity = 3
        float3 xformOp:rotateXYZ = (-30, -20, 0)
        uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]
    }}
}}
"""


@pytest.fixture(scope="module")
def stage(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bench") / "cube_and_sphere.usda"
    path.write_text(cube_and_sphere(), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def result(stage: Path) -> BenchResult:
    if not _vtk_renders():
        pytest.skip("off-screen VTK rendering is not available")
    from usdlight.render.bench import bench_stage

    return bench_stage(str(stage), width=SIZE, height=SIZE)


def _mesh_of(result: BenchResult, path: str) -> MeshBench:
    (mesh,) = (m for m in result.meshes if m.path == path)
    return mesh


# --- the stage whose answer is known ---------------------------------------------------------


def test_the_flat_cube_is_within_one_lsb_in_flat_shading(result: BenchResult) -> None:
    cube = _mesh_of(result, "/World/Cube")
    assert cube.triangles == 12
    assert cube.pixels > 300
    rec = recommend(cube.errors, result.seconds())
    assert rec.within == ("flat", "gouraud", "phong", "reference")
    # constant shading on every face: flat is exact up to float32 rounding
    assert cube.errors["flat"].max_lsb <= 1
    assert cube.tessellation is None  # a cheap mode suits it: no search


def test_only_phong_draws_the_coarse_sphere_s_highlight(result: BenchResult) -> None:
    sphere = _mesh_of(result, "/World/Sphere")
    assert sphere.triangles == 2 * 16 + 2 * 16 * 6  # the pole fans and the quads, split
    rec = recommend(sphere.errors, result.seconds())
    assert rec.within == ("phong", "reference")
    assert rec.mode == "phong" or rec.mode == "reference"
    assert sphere.errors["gouraud"].max_lsb > 10  # the missed highlight, not a rounding


def test_the_tessellation_search_finds_a_count_that_then_qualifies(
    result: BenchResult, stage: Path
) -> None:
    from usdlight.render.bench import midpoint_subdivision, subdivided_mesh
    from usdlight.render.gbuffer import gbuffer
    from usdlight.render.images import apply_exposure, to_display
    from usdlight.render.preview import render_preview
    from usdlight.render.reference import render_reference
    from usdlight.render.run import prepare_stage

    t = _mesh_of(result, "/World/Sphere").tessellation
    assert t is not None
    assert t.status == "found"
    assert t.triangles is not None
    assert t.triangles_now == 224
    steps = len(t.tried)
    assert t.tried == tuple(224 * 4**k for k in range(1, steps + 1))
    assert t.triangles == t.tried[-1]
    assert "Gouraud needs ~" in render_bench_text(result)

    # again, without bench: subdivide, draw Gouraud, compare the display codes in numpy
    rs, _ = prepare_stage(str(stage), SIZE, SIZE)
    ref, covered, _ = render_reference(rs)
    k = [m.path for m in rs.meshes].index("/World/Sphere")
    mine = (gbuffer(rs).mesh == k) & covered
    ref_code = to_display(apply_exposure(ref, result.exposure)).astype(int)

    def over(count_steps: int) -> int:
        mesh = subdivided_mesh(rs.meshes[k], midpoint_subdivision(224, count_steps))
        assert mesh.n_triangles == 224 * 4**count_steps
        scene = dataclasses.replace(rs, meshes=tuple(mesh if i == k else m
                                                     for i, m in enumerate(rs.meshes)))  # fmt: skip
        image, cov, _ = render_preview(scene, "gouraud", float_output=True)
        code = to_display(apply_exposure(image, result.exposure)).astype(int)
        diff = np.abs(code - ref_code).max(axis=2)[mine & cov]
        return int(np.count_nonzero(diff > 1))

    limit = 0.001 * np.count_nonzero(mine)
    assert over(steps) <= limit  # the count found qualifies
    assert over(steps - 1) > limit  # and it is the first that does


def test_the_reference_error_is_zero_and_modes_are_timed(result: BenchResult) -> None:
    ref = result.mode("reference")
    assert ref is not None
    assert ref.error.max_lsb == 0
    assert ref.error.rmse_linear == 0
    assert [m.mode for m in result.modes] == ["flat", "gouraud", "phong", "reference"]
    for m in result.modes:
        assert m.seconds > 0
        assert m.first_image_seconds > 0
        assert m.error.pixels == ref.error.pixels  # the same rasterizer covers the same pixels
    assert result.startup_seconds is not None
    assert result.startup_seconds > 0
    assert sum(m.pixels for m in result.meshes) == ref.error.pixels


# --- subdivision --------------------------------------------------------------------------


def test_subdivision_keeps_the_surface_and_interpolates_the_normals() -> None:
    pytest.importorskip("pymeshlab")
    from usdlight.render.bench import midpoint_subdivision, subdivided_mesh
    from usdlight.shading.scene import MeshTexcoords, RenderMesh

    p = np.array([[[0.0, 0.0, 1e7], [2.0, 0.0, 1e7], [0.0, 2.0, 1e7]]])  # far from the origin
    n = np.array([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    uv = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    mesh = RenderMesh("/T", p, n, np.array([[0.0, 0.0, 1.0]]), p.mean(axis=1),
                      np.array([3]), np.array([7]),
                      texcoords={"st": MeshTexcoords(uv, uv.mean(axis=1))})  # fmt: skip
    split = midpoint_subdivision(1, 2)
    fine = subdivided_mesh(mesh, split)
    assert fine.n_triangles == 16
    assert (fine.material == 3).all()
    assert (fine.face == 7).all()
    corners = fine.positions.reshape(-1, 3)
    assert np.all(corners[:, 2] == 1e7)  # on the parent's plane, exactly
    assert np.all(corners[:, :2] >= 0)
    assert np.all(corners[:, 0] + corners[:, 1] <= 2.0)
    e1 = fine.positions[:, 1] - fine.positions[:, 0]
    e2 = fine.positions[:, 2] - fine.positions[:, 0]
    z = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(z > 0)  # the parent's winding
    assert np.isclose(z.sum() / 2, 2.0, rtol=0, atol=1e-12)  # children tile the parent
    # the midpoint of the edge from corner 0 to corner 1 is at (1, 0): normal (n0 + n1)/|..|
    at = np.all(np.isclose(corners, [1.0, 0.0, 1e7], rtol=0, atol=0), axis=1)
    assert at.any()
    expected = np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)
    np.testing.assert_allclose(fine.normals.reshape(-1, 3)[at], np.tile(expected, (at.sum(), 1)),
                               rtol=0, atol=1e-15)  # fmt: skip
    # the quarter point (0.5, 0.5) of corner 1's weight 1/4, corner 2's 1/4: normal (2, 1, 1)
    at = np.all(np.isclose(corners, [0.5, 0.5, 1e7], rtol=0, atol=0), axis=1)
    np.testing.assert_allclose(fine.normals.reshape(-1, 3)[at][0],
                               np.array([1.0, 1.0, 2.0]) / math.sqrt(6.0), atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(fine.texcoords["st"].corners[at.reshape(-1, 3)][0], [0.25, 0.25])


# --- the pure decision ---------------------------------------------------------------------


def _err(over: int, pixels: int = 1000, max_lsb: float = 5.0) -> ImageError:
    frac = over / pixels
    return ImageError(max_lsb, 0.1, frac, 1.0, 1e-3, 1e-2, pixels, frac)


def test_qualifies_counts_pixels_at_the_share() -> None:
    assert qualifies(_err(0))
    assert qualifies(_err(1))
    assert not qualifies(_err(2))
    assert qualifies(_err(3, pixels=3000))
    assert not qualifies(_err(4, pixels=3000))
    assert not qualifies(ImageError(*(math.nan,) * 6, 0))  # no pixel: nothing to judge


def test_recommend_takes_the_cheapest_within_and_breaks_ties_by_work() -> None:
    good, bad = _err(0), _err(50)
    errors = {"flat": good, "gouraud": good, "phong": good, "reference": good}
    tie = {"flat": 0.0105, "gouraud": 0.0100, "phong": 0.020, "reference": 0.5}
    rec = recommend(errors, tie)  # flat within the tie margin of the fastest: the simpler wins
    assert rec.mode == "flat"
    assert math.isclose(rec.speedup_vs_phong or 0, 0.020 / 0.0105)
    slow_flat = {**tie, "flat": 0.0100 * (1 + BENCH_TIME_TIE) + 1e-4}
    assert recommend(errors, slow_flat).mode == "gouraud"
    dense = {"flat": bad, "gouraud": good, "phong": good, "reference": good}
    rec = recommend(dense, {"flat": 0.01, "gouraud": 0.09, "phong": 0.03, "reference": 0.5})
    assert rec.mode == "phong"
    assert rec.speedup_vs_phong == 1.0
    only_ref = {"flat": bad, "gouraud": bad, "phong": bad, "reference": good}
    rec = recommend(only_ref, tie)
    assert rec.mode == "reference"
    assert math.isclose(rec.speedup_vs_phong or 0, 0.04)
    nothing = {m: ImageError(*(math.nan,) * 6, 0) for m in errors}
    assert recommend(nothing, tie) == recommend({}, tie)
    assert recommend(nothing, tie).mode is None


def test_an_unseen_mesh_and_every_status_give_a_valid_document() -> None:
    none = ImageError(*(math.nan,) * 6, 0)
    modes = tuple(ModeBench(m, 0.01, 0.2, _err(0), m) for m in ("flat", "gouraud", "phong"))
    modes += (ModeBench("reference", 0.3, 0.4, _err(0, max_lsb=0), "reference"),)
    tess = [
        Tessellation("found", 10, 640, (40, 160, 640), _err(0), 0.05),
        Tessellation("over_budget", 10, None, (40,), _err(9), reason="the budget"),
        Tessellation("unavailable", 10, reason="no pymeshlab"),
    ]
    meshes = [MeshBench(f"/M{k}", 10, 100, dict.fromkeys(("flat", "gouraud", "phong",
                                                          "reference"), _err(0)), t)
              for k, t in enumerate(tess)]  # fmt: skip
    meshes.append(MeshBench("/Hidden", 4, 0, dict.fromkeys(("flat", "gouraud", "phong",
                                                             "reference"), none)))  # fmt: skip
    result = BenchResult("s.usda", 8, 8, "auto", 1.0, 0.5, "auto", modes, tuple(meshes),
                         budget={"max_triangles": 1e6, "max_seconds": 60.0})  # fmt: skip
    document = bench_document(result)
    validate(json.loads(json.dumps(document, allow_nan=False)), "bench")
    hidden = document["meshes"][-1]
    assert hidden["recommended"] is None
    assert hidden["errors"]["flat"]["max_lsb"] is None
    text = render_bench_text(result)
    assert "Gouraud needs ~640 triangles here (now 10)" in text
    assert "/M1: Gouraud not within budget (40 tried; now 10): the budget" in text
    assert "no pymeshlab" not in text.split("Gouraud on finer copies")[1]  # said once, in notes


# --- JSON, text and the command line -------------------------------------------------------


def test_the_document_validates_and_says_the_trade(result: BenchResult) -> None:
    document = bench_document(result)
    validate(document, "bench")
    assert document["schema"] == "usdlight.bench/1"
    assert document["size"] == [SIZE, SIZE]
    by_path = {m["path"]: m for m in document["meshes"]}
    assert by_path["/World/Sphere"]["tessellation"]["status"] == "found"
    assert by_path["/World/Cube"]["errors"]["flat"]["frac_over_1lsb"] == 0.0
    text = render_bench_text(result)
    for word in ("flat", "gouraud", "phong", "reference", "/World/Cube", "/World/Sphere"):
        assert word in text


def test_cli_prints_json_and_text(vtk: None, capsys: pytest.CaptureFixture[str]) -> None:
    triangle = str(Path(__file__).parent.parent / "sample_stages/clean/minimal_triangle.usda")
    assert main(["bench", triangle, "--size", "24x16", "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    validate(document, "bench")
    assert document["meshes"][0]["recommended"] in ("flat", "gouraud", "phong")
    assert main(["bench", triangle, "--size", "24x16", "--tolerance", "0"]) == 0
    out = capsys.readouterr().out
    assert "tolerance 0 LSB" in out
    assert "/World/Triangle" in out
    assert "--no-default-light" not in out  # a render flag; bench has none


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["missing.usda"], "missing.usda: no such file or folder"),
        (["STAGE", "--size", "0x5"], "--size 0x5: each side must be between 1 and 16384"),
        (["STAGE", "--size", "wide"], "--size wide: expected WIDTHxHEIGHT"),
        (["STAGE", "--tolerance", "-1"], "--tolerance: expected a finite number of LSB >= 0"),
        (["STAGE", "--tolerance", "nan"], "--tolerance: expected a finite number of LSB >= 0"),
        (["STAGE", "--tolerance", "one"], "--tolerance: expected a number of LSB, not 'one'"),
        (["STAGE", "--format", "html"], "--format: 'html' is not one of text, json"),
        (["GARBAGE"], "cannot be opened as a USD stage"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(vtk: None, argv: list[str], message: str,
                                          stage: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    garbage = tmp_path / "garbage.usda"
    garbage.write_text("not a stage", encoding="utf-8")
    subst = {"STAGE": str(stage), "GARBAGE": str(garbage)}
    argv = [subst.get(a, a) for a in argv]
    before = stage.read_bytes()
    assert main(["bench", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert message in captured.err
    assert captured.err.count("\n") == 1
    assert "Traceback" not in captured.err
    assert stage.read_bytes() == before  # bench never writes its input


def test_without_pymeshlab_only_the_search_is_skipped(
    vtk: None, stage: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from usdlight.render.bench import PYMESHLAB_MISSING, bench_stage

    monkeypatch.setitem(sys.modules, "pymeshlab", None)  # `import pymeshlab` raises
    result = bench_stage(str(stage), width=32, height=32)
    sphere = _mesh_of(result, "/World/Sphere")
    assert sphere.tessellation is not None
    assert sphere.tessellation.status == "unavailable"
    assert result.notes.count(PYMESHLAB_MISSING) == 1
    assert render_bench_text(result).count("pymeshlab is not installed") == 1
    assert all(m.error.pixels > 0 for m in result.modes)  # everything else measured


def test_an_empty_image_is_said_and_recommends_nothing(vtk: None, tmp_path: Path) -> None:
    from usdlight.render.bench import bench_stage

    text = cube_and_sphere(segments=6, rings=3)
    camera = (
        '\n    def Camera "Away"\n    {\n'
        "        float3 xformOp:translate = (0, 0, -10)\n"
        '        uniform token[] xformOpOrder = ["xformOp:translate"]\n'
        "    }\n}\n"
    )
    path = tmp_path / "away.usda"
    path.write_text(text.rstrip().removesuffix("}") + camera, encoding="utf-8")
    result = bench_stage(str(path), width=16, height=16)
    assert result.empty_reason is not None
    assert all(m.pixels == 0 for m in result.meshes)
    document = bench_document(result)
    validate(document, "bench")
    assert all(m["recommended"] is None for m in document["meshes"])
    assert "EMPTY IMAGE" in render_bench_text(result)


@pytest.mark.corpus
@pytest.mark.slow
def test_bench_over_a_corpus_stage(vtk: None, capsys: pytest.CaptureFixture[str],
                                   monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    import usdlight.render.bench as bench

    corpus_or_skip()
    teapot = CORPUS / "usd-wg_assets/full_assets/Teapot/Teapot.usd"
    if not teapot.is_file():
        pytest.skip(f"{teapot} is not in the corpus")
    monkeypatch.setattr(bench, "TESSELLATION_MAX_SECONDS", 8.0)  # the test's own budget
    assert main(["bench", str(teapot), "--size", "64x48", "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    validate(document, "bench")
    assert document["tessellation_budget"]["max_seconds"] == 8.0
    (mesh,) = document["meshes"]
    assert mesh["path"] == "/Teapot/Geometry"
    assert mesh["pixels"] > 0
    assert mesh["recommended"] in ("flat", "gouraud", "phong", "reference")
    if mesh["recommended"] not in ("flat", "gouraud"):
        assert mesh["tessellation"]["status"] in ("found", "over_budget")
