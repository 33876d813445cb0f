"""The previews at scale: indexed meshes draw the pixels unrolled triangles drew, the
groups of a thousand materials, one VTK import, and a batch of stages in one window.

The indexed path (`RenderMesh.vertices` / `triangles`, `preview.triangles.patch`) is checked
against the same triangles given the old way, unrolled (every corner its own vertex): the
images must be equal to the last bit in every mode and route, since VTK rasterizes each
triangle from its three corners whatever shares them.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from usdlight.cli import main
from usdlight.render.preview import PreviewRenderer
from usdlight.render.preview.triangles import gather, groups, patch
from usdlight.render.run import render_stages, stage_folders
from usdlight.scene.lights import NormalizedLight
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

SAMPLES = Path(__file__).resolve().parent.parent / "sample_stages"


def _sphere(
    nu: int, nv: int, centre: tuple[float, float, float], path: str, material_index: int = -1
) -> RenderMesh:
    """An indexed UV sphere (smooth normals), two materials (the upper and the lower half;
    or `material` everywhere), and one point no triangle uses, far away (it must not reach
    VTK)."""
    u = np.linspace(0.0, 2.0 * np.pi, nu + 1)
    v = np.linspace(0.05, np.pi - 0.05, nv + 1)
    unit = np.stack(
        [
            np.outer(np.sin(v), np.cos(u)),
            np.outer(np.sin(v), np.sin(u)),
            np.outer(np.cos(v), 1 + 0 * u),
        ],
        axis=-1,
    ).reshape(-1, 3)
    row = nu + 1
    a = (np.arange(nv)[:, None] * row + np.arange(nu)).reshape(-1)
    tris = np.concatenate(
        [np.stack([a, a + row, a + row + 1], 1), np.stack([a, a + row + 1, a + 1], 1)]
    )
    tris = tris[np.argsort(tris[:, 0], kind="stable")]
    vertices = np.concatenate([unit + np.asarray(centre), [[50.0, -40.0, 30.0]]])
    normals = np.concatenate([unit, [[0.0, 0.0, 1.0]]])
    corners = vertices[tris]
    fn = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    material = (vertices[tris[:, 0], 2] < centre[2]).astype(np.int64)
    if material_index >= 0:
        material[:] = material_index
    return RenderMesh(
        path,
        vertices=vertices,
        vertex_normals=normals,
        triangles=tris.astype(np.int64),
        face_normals=fn,
        face_centroids=corners.mean(axis=1),
        material=material,
        face=np.arange(tris.shape[0], dtype=np.int64),
    )


def _unrolled(m: RenderMesh) -> RenderMesh:
    """The same triangles the old way: three corners each, nothing shared."""
    return RenderMesh(m.path, m.positions, m.normals, m.face_normals, m.face_centroids,
                      m.material, m.face)  # fmt: skip


def _scene(meshes: tuple[RenderMesh, ...], lights: tuple[NormalizedLight, ...]) -> RenderScene:
    red = ShadingMaterial("/Red", (0.1, 0.0, 0.0), (0.7, 0.1, 0.1), (0.3, 0.3, 0.3), 40.0, 160.0)
    blue = ShadingMaterial("/Blue", (0.0, 0.0, 0.1), (0.1, 0.2, 0.8), (0.2, 0.2, 0.2), 12.0, 48.0)
    camera = Camera((0.6, -4.5, 1.8), (0.6, 0.0, 0.0), (0.0, 0.0, 1.0), 40.0, 0.1, 100.0)
    return RenderScene("/s", meshes, (red, blue), lights, (0.05, 0.05, 0.05), camera, 96, 72)


SUN = NormalizedLight(path="/Sun", part=0, source_type="DistantLight", form="directional",
                      color=(2.0, 1.9, 1.7), direction=(-0.3, 0.8, -0.5))  # fmt: skip
LAMP = NormalizedLight(path="/Lamp", part=0, source_type="SphereLight", form="point",
                       color=(3.0, 3.0, 3.0), position=(2.0, -2.0, 2.0))  # fmt: skip


@pytest.mark.parametrize(
    ("mode", "route"),
    [("flat", "auto"), ("gouraud", "auto"), ("phong", "vtk"), ("phong", "shader")],
)
def test_indexed_meshes_draw_the_unrolled_pixels(
    renderer: PreviewRenderer, mode: str, route: str
) -> None:
    meshes = (_sphere(24, 12, (0.0, 0.0, 0.0), "/A"), _sphere(16, 8, (1.3, 0.5, 0.2), "/B"))
    indexed = _scene(meshes, (SUN, LAMP))
    unrolled = _scene(tuple(_unrolled(m) for m in meshes), (SUN, LAMP))
    assert indexed.meshes[0].vertices.shape[0] < unrolled.meshes[0].vertices.shape[0] / 5
    a, cov_a, info_a = renderer.render(indexed, mode, phong_route=route)  # type: ignore[arg-type]
    b, cov_b, info_b = renderer.render(unrolled, mode, phong_route=route)  # type: ignore[arg-type]
    assert info_a["route"] == info_b["route"]
    assert cov_a.sum() > 1000  # both spheres are in view
    assert np.array_equal(cov_a, cov_b)
    assert np.array_equal(a, b)


def test_gouraud_shares_vertices_only_where_the_triangles_agree(
    renderer: PreviewRenderer,
) -> None:
    """A fold seen from the camera: the crease's vertices belong to a front-facing and a
    back-facing triangle (normals flipped on the back), so their colours differ per side and
    the triangles cannot share them; the image is still the unrolled one's."""
    vertices = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 1.0], [0.5, -1.0, 0.4]])
    tris = np.array([[0, 1, 2], [1, 0, 3]])  # the second is wound away from the camera
    normals = np.tile([0.0, -1.0, 0.0], (4, 1))
    corners = vertices[tris]
    mesh = RenderMesh("/Fold", vertices=vertices, vertex_normals=normals, triangles=tris,
                      face_normals=np.array([[0.0, -1.0, 0.0], [0.0, 0.5, -0.8]]),
                      face_centroids=corners.mean(axis=1), material=np.zeros(2, np.int64),
                      face=np.arange(2))  # fmt: skip
    camera = Camera((0.5, -3.0, 0.8), (0.5, 0.0, 0.4), (0.0, 0.0, 1.0), 45.0, 0.1, 50.0)
    mat = ShadingMaterial("/M", (0.1, 0.1, 0.1), (0.8, 0.8, 0.8), (0.4, 0.4, 0.4), 20.0, 80.0)
    lights = (SUN,)
    indexed = RenderScene("/s", (mesh,), (mat,), lights, (0.0, 0.0, 0.0), camera, 64, 64)
    soup = RenderScene("/s", (_unrolled(mesh),), (mat,), lights, (0.0, 0.0, 0.0), camera, 64, 64)
    a, cov_a, _ = renderer.render(indexed, "gouraud")
    b, cov_b, _ = renderer.render(soup, "gouraud")
    assert cov_a.sum() > 100
    assert np.array_equal(cov_a, cov_b)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("lights", ["two", "many"])
def test_one_actor_for_many_materials_draws_the_per_material_pixels(
    renderer: PreviewRenderer, monkeypatch: pytest.MonkeyPatch, lights: str
) -> None:
    """The shader route's one actor of every material (terms per vertex) against one actor
    per material (terms as uniforms): the same pixels covered, the colours equal to
    float32's rounding (llvmpipe compiles a uniform's and a varying's arithmetic apart: on
    the 2,000-mesh scale stage 6 % of the pixels differ, by at most 1.4e-6 relative, one
    pixel by one display LSB); with more lights than one shader pass holds too (the later
    passes without emission and ambient)."""
    import usdlight.render.preview.renderer as module

    spheres = tuple(
        _sphere(12, 6, (0.8 * k - 1.2, 0.3 * (k % 2), 0.1 * k), f"/S{k}", material_index=k % 2)
        for k in range(4)
    )
    many = tuple(
        NormalizedLight(path=f"/L{k}", part=0, source_type="SphereLight", form="point",
                        color=(0.02, 0.02, 0.02), position=(np.cos(k), -3.0, np.sin(k)))
        for k in range(module.SHADER_MAX_LIGHTS + 3)
    )  # fmt: skip
    rs = _scene(spheres, (SUN, LAMP) if lights == "two" else many)
    monkeypatch.setattr(module, "MERGE_MIN_ACTORS", 2)  # two materials: two actors, merged
    merged, cov_a, info = renderer.render(rs, "phong", phong_route="shader")
    assert info["passes"] == (1 if lights == "two" else 2)
    monkeypatch.setattr(module, "MERGE_MIN_ACTORS", 3)  # as the default: actors of their own
    separate, cov_b, _ = renderer.render(dataclasses.replace(rs), "phong", phong_route="shader")
    assert cov_a.sum() > 500
    assert np.array_equal(cov_a, cov_b)
    np.testing.assert_allclose(merged, separate, rtol=1e-5)  # a few float32 roundings


def test_materials_sharing_a_vertex_are_not_merged() -> None:
    from usdlight.render.preview.renderer import _merged_materials

    shared = _sphere(8, 4, (0.0, 0.0, 0.0), "/A")  # two materials meet at the equator
    tris, _, _ = gather(_scene((shared,), ()))
    sels = [np.flatnonzero(tris.material == k) for k in (0, 1)]
    assert _merged_materials(tris, sels) is None
    apart = (_sphere(8, 4, (0.0, 0.0, 0.0), "/A", 0), _sphere(8, 4, (3.0, 0.0, 0.0), "/B", 1))
    tris, _, _ = gather(_scene(apart, ()))
    sels = [np.flatnonzero(tris.material == k) for k in (1, 0)]
    got = _merged_materials(tris, sels)
    assert got is not None
    p, of_point = got
    order = np.concatenate(sels)
    np.testing.assert_array_equal(tris.vertices[p.vertex][p.triangles], tris.positions[order])
    np.testing.assert_array_equal(of_point[p.triangles[:, 2]], tris.material[order])


def test_patch_keeps_only_used_vertices() -> None:
    mesh = _sphere(8, 4, (0.0, 0.0, 0.0), "/A")
    rs = _scene((mesh, _sphere(6, 3, (2.0, 0.0, 0.0), "/B")), ())
    tris, _, _ = gather(rs)
    np.testing.assert_array_equal(tris.positions, np.concatenate([m.positions for m in rs.meshes]))
    whole = patch(tris, np.arange(tris.count))
    far = tris.vertices.shape[0] - 1  # the second sphere's unused point
    assert far not in whole.vertex
    assert (mesh.vertices.shape[0] - 1) not in whole.vertex
    np.testing.assert_array_equal(tris.vertices[whole.vertex][whole.triangles], tris.positions)
    sel = np.flatnonzero(tris.material == 1)
    part = patch(tris, sel)
    np.testing.assert_array_equal(tris.vertices[part.vertex][part.triangles], tris.positions[sel])
    assert np.all(np.diff(part.vertex) > 0)  # each used vertex once, in order
    soup = patch(tris, sel, unrolled=True)
    assert soup.unrolled
    assert not part.unrolled
    np.testing.assert_array_equal(tris.vertices[soup.vertex].reshape(-1, 3, 3), tris.positions[sel])


def test_groups_match_a_pass_per_group() -> None:
    """One stable sort gives the groups the old code found with one pass per key."""
    rng = np.random.default_rng(7)
    for n_mat, n_mesh in ((1, 1), (3, 40), (1000, 2000)):
        meshes = tuple(_sphere(3, 2, (0.0, 0.0, 0.0), f"/M{k}") for k in range(2))
        tris, _, _ = gather(_scene(meshes, ()))
        count = 5000
        fake = type(tris)(
            vertices=tris.vertices, vertex_normals=tris.vertex_normals,
            triangles=np.zeros((count, 3), np.int64), face_normals=np.zeros((count, 3)),
            face_centroids=np.zeros((count, 3)),
            material=rng.integers(0, n_mat, count), mesh=rng.integers(0, n_mesh, count),
            paths=tuple(f"/M{k}" for k in range(n_mesh)),
        )  # fmt: skip
        for by_mesh in (False, True):
            key = fake.material * (n_mesh + 1) + (fake.mesh if by_mesh else 0)
            expected = [(int(fake.material[np.flatnonzero(key == k)[0]]), np.flatnonzero(key == k))
                        for k in np.unique(key)]  # fmt: skip
            got = list(groups(fake, by_mesh))
            assert len(got) == len(expected)
            for (mat, mesh, sel), (want_mat, want_sel) in zip(got, expected, strict=True):
                assert mat == want_mat
                np.testing.assert_array_equal(sel, want_sel)
                assert mesh == (int(fake.mesh[sel[0]]) if by_mesh else -1)


def test_modes_of_one_scene_gather_once(monkeypatch: pytest.MonkeyPatch) -> None:
    import usdlight.render.preview.renderer as module

    calls: list[int] = []
    real = module.gather

    def counting(rs: RenderScene) -> object:
        calls.append(1)
        return real(rs)

    monkeypatch.setattr(module, "gather", counting)
    rs = _scene((_sphere(8, 4, (0.0, 0.0, 0.0), "/A"),), (SUN,))
    with PreviewRenderer() as r:
        for mode in ("flat", "gouraud", "phong"):
            r.render(rs, mode)  # type: ignore[arg-type]
        assert len(calls) == 1
        r.forget()
        r.render(rs, "phong")
    assert len(calls) == 2


def test_load_vtk_imports_only_what_the_renderers_use() -> None:
    """The four modules and what they need (about 20 of VTK's ~150 modules), not all."""
    code = (
        "import sys\nfrom usdlight.render.backend import load_vtk\nvtk = load_vtk()\n"
        "vtk.vtkRenderWindow, vtk.vtkValuePass, vtk.VTK_FLOAT\n"
        "print('vtkmodules.all' in sys.modules, 'vtkmodules.vtkIOXML' in sys.modules,\n"
        "      sum(m.startswith('vtkmodules.vtk') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    all_loaded, xml_loaded, count = out.stdout.split()
    assert all_loaded == "False"
    assert xml_loaded == "False"
    assert int(count) < 40


def test_stage_folders_keep_every_stage() -> None:
    got = stage_folders(["a/x.usda", "b/x.usdc", "y.usd", "c/x.usda", "x-2.usda"], "out")
    assert [p.as_posix() for p in got] == ["out/x", "out/x-2", "out/y", "out/x-3", "out/x-2-2"]


def test_batch_renders_each_stage_into_its_folder(tmp_path: Path) -> None:
    good = str(SAMPLES / "clean/minimal_triangle.usda")
    bad = tmp_path / "broken.usda"
    bad.write_text("#usda 1.0\nthis is not a stage\n")
    other = str(SAMPLES / "clean/showcase.usda")
    out = tmp_path / "out"
    results = list(
        render_stages([good, str(bad), other], str(out), ("phong",), width=32, height=24)
    )
    assert [p for p, _ in results] == [good, str(bad), other]
    assert isinstance(results[1][1], Exception)
    first, third = results[0][1], results[2][1]
    assert not isinstance(first, Exception)
    assert not isinstance(third, Exception)
    assert first.startup_seconds is not None
    assert first.startup_seconds > 0.0
    assert third.startup_seconds == 0.0  # the batch's window, already open
    assert (out / "minimal_triangle" / "minimal_triangle.phong.png").is_file()
    assert (out / "showcase" / "showcase.phong.png").is_file()
    assert not (out / "broken").exists() or not any((out / "broken").iterdir())


def test_batch_images_are_the_single_stage_images(tmp_path: Path) -> None:
    stages = [str(SAMPLES / "clean/showcase.usda"), str(SAMPLES / "clean/minimal_triangle.usda")]
    for stage in stages:
        assert main(["render", stage, "--output", str(tmp_path / "one" / Path(stage).stem),
                     "--size", "40x30", "--mode", "flat", "--mode", "phong"]) == 0  # fmt: skip
    assert main(["render", *stages, "--output", str(tmp_path / "batch"), "--size", "40x30",
                 "--mode", "flat", "--mode", "phong"]) == 0  # fmt: skip
    for stage in stages:
        stem = Path(stage).stem
        for mode in ("flat", "phong"):
            one = (tmp_path / "one" / stem / f"{stem}.{mode}.png").read_bytes()
            assert (tmp_path / "batch" / stem / f"{stem}.{mode}.png").read_bytes() == one


def test_batch_cli_reports_a_failed_stage_and_goes_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = str(SAMPLES / "clean/minimal_triangle.usda")
    missing = str(tmp_path / "nowhere.usda")
    argv = ["render", missing, good, "--output", str(tmp_path / "o"), "--size", "16x16",
            "--mode", "phong"]  # fmt: skip
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = [line for line in captured.err.splitlines() if line.startswith("usdlight:")]
    assert len(err) == 2
    assert "nowhere.usda" in err[0]
    assert err[1].endswith("1 of 2 stages not rendered")
    assert "minimal_triangle" in captured.out
    assert (tmp_path / "o" / "minimal_triangle" / "minimal_triangle.phong.png").is_file()
    # one image file takes one stage
    assert main(["render", good, good, "--output", str(tmp_path / "x.png")]) == 2
    assert "give one stage" in capsys.readouterr().err


def _mesh_prim(name: str, xform: str, extra: str, points: str, counts: str, indices: str,
               normals: str) -> str:  # fmt: skip
    return f"""
def Mesh "{name}" {{
    {xform}
    {extra}
    uniform token subdivisionScheme = "none"
    point3f[] points = {points}
    int[] faceVertexCounts = {counts}
    int[] faceVertexIndices = {indices}
    normal3f[] normals = {normals} (interpolation = "vertex")
}}"""


def test_small_meshes_prepared_in_batches_equal_each_alone(make_scene: Any) -> None:
    """`_small_meshes` (one triangulation, Newell pass and normalization per batch) against
    `render_mesh` of each mesh alone, the per-mesh implementation: every array equal to the
    last bit, for moved, rotated, scaled, mirrored and left-handed meshes, a concave
    pentagon, a degenerate face among good ones, a mesh of degenerate faces only (left to
    render_mesh, which excludes it) and a mesh with a point no face uses."""
    from usdlight.render.prepare import _batchable, _small_meshes, render_mesh

    quad = ("[(0, 0, 0), (1, 0, 0), (1, 1, 0.2), (0, 1, 0), (5, 5, 5)]", "[4]", "[0, 1, 2, 3]",
            "[(0, 0, 1), (0, 0.1, 1), (0.1, 0, 1), (0, 0, 1), (1, 0, 0)]")  # fmt: skip
    pentagon = ("[(0, 0, 0), (2, 0, 0), (2, 2, 0), (1, 0.5, 0), (0, 2, 0)]", "[5, 3]",
                "[0, 1, 2, 3, 4, 0, 1, 1]", "[(0, 0, 1), (0, 0, 1), (0, 0, 1), (0, 0, 1), "
                "(0, 0, 1)]")  # fmt: skip
    flat = ("[(0, 0, 0), (1, 0, 0), (2, 0, 0)]", "[3]", "[0, 1, 2]",
            "[(0, 0, 1), (0, 0, 1), (0, 0, 1)]")  # fmt: skip
    moves = [
        ("A", "", "", quad),
        ("B", 'double3 xformOp:translate = (3, -2, 1)\n    uniform token[] xformOpOrder = '
              '["xformOp:translate"]', "", quad),
        ("C", 'float3 xformOp:rotateXYZ = (30, 45, 10)\n    float3 xformOp:scale = (2, 0.5, 3)'
              '\n    uniform token[] xformOpOrder = ["xformOp:rotateXYZ", "xformOp:scale"]', "",
         pentagon),
        ("D", 'float3 xformOp:scale = (-1, 1, 1)\n    uniform token[] xformOpOrder = '
              '["xformOp:scale"]', "", quad),
        ("E", "", 'uniform token orientation = "leftHanded"', pentagon),
        ("F", 'float3 xformOp:scale = (1, -2, 1)\n    uniform token[] xformOpOrder = '
              '["xformOp:scale"]', 'uniform token orientation = "leftHanded"', quad),
        ("G", "", "", flat),
    ]  # fmt: skip
    text = "".join(_mesh_prim(name, xf, extra, *arrays) for name, xf, extra, arrays in moves)
    scene = make_scene(text)
    meshes = sorted(scene.meshes, key=lambda m: m.path)
    assert all(_batchable(m) for m in meshes)
    batched = _small_meshes(meshes)
    assert set(batched) == {f"/{name}" for name, *_ in moves} - {"/G"}  # G: no area
    for mesh in meshes:
        if mesh.path not in batched:
            continue
        alone = render_mesh(dataclasses.replace(mesh, world_matrix=mesh.placements[0]),
                            np.zeros(mesh.n_faces, dtype=np.int64))  # fmt: skip
        got = batched[mesh.path]
        for name in ("vertices", "vertex_normals", "triangles", "face_normals",
                     "face_centroids", "material", "face"):  # fmt: skip
            a, b = np.asarray(getattr(got, name)), np.asarray(getattr(alone, name))
            assert a.shape == b.shape, (mesh.path, name)
            assert np.array_equal(a, b), (mesh.path, name)


def test_a_scene_prepared_without_faces_draws_the_same_phong(
    renderer: PreviewRenderer, make_scene: Any
) -> None:
    """`faces=False` (no flat preview asked for) skips the polygons' normals and centroids
    of a mesh with authored normals (too big to be batched): zeros that hold no memory, and
    every other array and the phong and gouraud images as with them."""
    from usdlight.render.prepare import SMALL_MESH_CORNERS, render_scene

    n = 40  # n x n quads: 6,400 corners, above SMALL_MESH_CORNERS
    assert 4 * n * n > SMALL_MESH_CORNERS
    x, y = np.meshgrid(np.linspace(-1, 1, n + 1), np.linspace(-1, 1, n + 1))
    z = 0.2 * np.sin(3 * x) * np.cos(2 * y)
    pts = np.stack([x, y, z], -1).reshape(-1, 3)
    nrm = np.stack([-0.6 * np.cos(3 * x) * np.cos(2 * y), 0.4 * np.sin(3 * x) * np.sin(2 * y),
                    np.ones_like(x)], -1).reshape(-1, 3)  # fmt: skip
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).reshape(-1)
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], 1).reshape(-1)

    def arr(v: np.ndarray) -> str:
        return "[" + ", ".join("(" + ", ".join(f"{c:.6f}" for c in row) + ")" for row in v) + "]"

    scene = make_scene(f"""
def DistantLight "Sun" {{
    float inputs:intensity = 2
}}
def Mesh "Grid" {{
    uniform token subdivisionScheme = "none"
    point3f[] points = {arr(pts)}
    int[] faceVertexCounts = [{", ".join(["4"] * (n * n))}]
    int[] faceVertexIndices = [{", ".join(str(i) for i in quads)}]
    normal3f[] normals = {arr(nrm)} (interpolation = "vertex")
}}""")
    full = render_scene(scene, 64, 48)
    lean = render_scene(scene, 64, 48, faces=False)
    (f,), (m,) = full.meshes, lean.meshes
    assert np.array_equal(f.vertices, m.vertices)
    assert np.array_equal(f.vertex_normals, m.vertex_normals)
    assert np.array_equal(f.triangles, m.triangles)
    assert f.face_normals.any()
    for zeros in (m.face_normals, m.face_centroids):
        assert zeros.shape == f.face_normals.shape
        assert not zeros.any()
        assert not zeros.flags.writeable
        assert zeros.strides[0] == 0  # a broadcast: no memory per triangle
    for mode in ("gouraud", "phong"):
        image, covered, _ = renderer.render(full, mode)  # type: ignore[arg-type]
        again, covered_again, _ = renderer.render(lean, mode)  # type: ignore[arg-type]
        assert covered.sum() > 100
        assert np.array_equal(covered, covered_again)
        assert np.array_equal(image, again)


def test_shading_in_chunks_gives_the_same_colours(monkeypatch: pytest.MonkeyPatch) -> None:
    """Flat and Gouraud colours shaded a few points at a time (chunks that split the
    corners of a triangle) equal those shaded at once."""
    import usdlight.render.preview.colours as colours

    rs = _scene((_sphere(10, 5, (0.0, 0.0, 0.0), "/A"), _sphere(6, 3, (1.5, 0.0, 0.0), "/B")),
                (SUN, LAMP))  # fmt: skip
    whole = (colours.flat_colours(rs), colours.gouraud_colours(rs))
    monkeypatch.setattr(colours, "SHADE_CHUNK", 7)
    parts = (colours.flat_colours(rs), colours.gouraud_colours(rs))
    assert whole[0].shape == (sum(m.n_triangles for m in rs.meshes), 3)
    for a, b in zip(whole, parts, strict=True):
        assert np.array_equal(a, b)
