"""The reference at scale: bands, indexed meshes and the seen triangles only.

`render_reference` builds its G-buffer and shades it band by band (`gbuffer.BAND_PIXELS`);
every pixel is computed alone, so the bands must not change a bit of the image, whatever
their size (checked on a scene with textures, every light form and a light link). The
G-buffer's VTK pass draws the meshes indexed (`mesh_triangle_ids`); it must see exactly the
triangles the unrolled soup (`triangle_ids`, the path before) sees, also when a mesh holds
points no triangle uses. A second implementation checks the hits: the plane of a quad hit by
hand, per band.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_textured_render import (
    camera,
    directional,
    hit_points,
    kd_term,
    material,
    quad_mesh,
    scene,
    smooth_colour,
    uv_sphere,
)

from usdlight.render.gbuffer import (
    gbuffer,
    gbuffer_bands,
    mesh_triangle_ids,
    scene_triangles,
    triangle_ids,
)
from usdlight.render.reference import render_reference
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.scene.texture_map import TermTexture, TextureLookup
from usdlight.shading.scene import RenderMesh, RenderScene

pytestmark = pytest.mark.render


@pytest.fixture(autouse=True)
def _needs_offscreen(renderer: Any) -> None:
    """Every test here draws with VTK (conftest's `renderer` skips without off-screen
    OpenGL)."""


def _point(position: tuple[float, float, float], c: float) -> NormalizedLight:
    return NormalizedLight(
        path="/Lamp",
        part=0,
        source_type="SphereLight",
        form="point",
        color=(c, 0.8 * c, 0.6 * c),
        position=position,
        falloff=Falloff(0.0, 1e-4),
    )


def _spot(position: tuple[float, float, float], cone: float, c: float) -> NormalizedLight:
    d = -np.asarray(position, dtype=np.float64)
    d /= np.linalg.norm(d)
    return NormalizedLight(
        path="/Spot",
        part=0,
        source_type="SphereLight",
        form="spot",
        color=(0.5 * c, c, 0.7 * c),
        position=position,
        direction=(float(d[0]), float(d[1]), float(d[2])),
        cone_angle_deg=cone,
        falloff_exponent=3.0,
        falloff=Falloff(0.0, 1e-4),
        light_link={"includes": ["/Sphere"], "excludes": [], "include_root": False},
    )


def _every_form_scene(tmp: Path, size: tuple[int, int]) -> RenderScene:
    """A textured quad behind a textured, glossy sphere, under a sun, a point light and a
    spot linked to the sphere alone, with an ambient term."""
    colour = smooth_colour(tmp)
    rough = TermTexture(
        "roughness",
        TextureLookup(node="/M/r", file=colour, source_color_space="raw", output="g"),
    )
    glossy = material("/Glossy", [kd_term(colour), rough], ks=(0.3, 0.3, 0.3), p=20.0,
                      p_blinn=80.0)  # fmt: skip
    matte = material("/Matte", [kd_term(colour, wrap_s="mirror", wrap_t="repeat")])
    sphere = uv_sphere(24, 12)
    sphere = _with_material(sphere, np.zeros(sphere.n_triangles, np.int64))
    back = quad_mesh(6.0, path="/Back")
    back = _moved(back, (0.0, 0.0, -1.5), np.ones(back.n_triangles, np.int64))
    lights = [
        directional((-0.3, -0.4, -0.85), 0.7),
        _point((1.5, 1.0, 1.5), 2.0),
        _spot((-1.0, 1.5, 2.0), 25.0, 3.0),
    ]
    return scene([sphere, back], [glossy, matte], lights, ambient=(0.02, 0.02, 0.03),
                 size=size, cam=camera((0.3, 0.2, 4.0), 50.0))  # fmt: skip


def _with_material(mesh: RenderMesh, material_index: Any) -> RenderMesh:
    return RenderMesh(
        mesh.path,
        mesh.positions,
        mesh.normals,
        mesh.face_normals,
        mesh.face_centroids,
        material_index,
        mesh.face,
        mesh.texcoords,
    )


def _moved(mesh: RenderMesh, offset: tuple[float, float, float], material_index: Any) -> RenderMesh:
    shift = np.asarray(offset, dtype=np.float64)
    return RenderMesh(
        mesh.path,
        mesh.positions + shift,
        mesh.normals,
        mesh.face_normals,
        mesh.face_centroids + shift,
        material_index,
        mesh.face,
        mesh.texcoords,
    )


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_bands_change_no_bit_of_the_reference(tmp_path: Path, specular: Any) -> None:
    rs = _every_form_scene(tmp_path, (61, 47))
    whole, cov, report = render_reference(rs, specular=specular, band_pixels=1 << 30)
    # 1 pixel (a row a band), 100 (a row: 61 pixels), 500 (8 rows, the last band short)
    for band in (1, 100, 500):
        image, covered, banded = render_reference(rs, specular=specular, band_pixels=band)
        assert np.array_equal(_bits(image), _bits(whole)), band
        assert np.array_equal(covered, cov)
        for key in report:
            if key != "seconds":
                assert banded[key] == report[key], (band, key)
    # the scene is what it says: lit, textured, every light reaching something
    assert report["covered_pixels"] > 0.5 * 61 * 47
    assert report["texture_mean_cost"]["worst_lsb"] > 0.0
    assert len(np.unique(whole[cov].round(6), axis=0)) > 500


def test_bands_are_the_rows_of_the_whole_gbuffer(tmp_path: Path) -> None:
    rs = _every_form_scene(tmp_path, (40, 33))
    whole = gbuffer(rs)
    bands = list(gbuffer_bands(rs, band_pixels=150))  # 3 rows a band, 11 bands
    assert [b.row0 for b in bands] == list(range(0, 33, 3))
    for b in bands:
        rows = slice(b.row0, b.row0 + b.height)
        for name in ("covered", "triangle", "mesh", "material", "back_facing", "local_triangle"):
            assert np.array_equal(getattr(b, name), getattr(whole, name)[rows]), name
        for name in ("position", "normal", "barycentric", "distance", "ray_direction"):
            assert np.array_equal(_bits(getattr(b, name)), _bits(getattr(whole, name)[rows]))


def test_quad_hits_by_hand_in_every_band() -> None:
    # The quad z = 0 seen from (0, 0, 3.2): every covered pixel's hit is the ray's own hit on
    # the plane, computed here from the rays alone.
    rs = scene([quad_mesh(2.0)], [material("/M", [])], [directional()], size=(50, 37))
    expected = hit_points(rs)
    seen = 0
    for b in gbuffer_bands(rs, band_pixels=200):
        rows = slice(b.row0, b.row0 + b.height)
        cov = b.covered
        seen += int(np.count_nonzero(cov))
        np.testing.assert_allclose(b.position[cov], expected[rows][cov], rtol=0, atol=1e-12)
        assert np.all(b.normal[cov] == [0.0, 0.0, 1.0])
        assert np.all(b.local_triangle[cov] == b.triangle[cov])  # one mesh
    # the quad spans 2 of the view's 2·3.2·tan(22.5°) = 2.65 units: ~57 % of the rows
    assert 0.4 * 50 * 37 < seen < 0.75 * 50 * 37


def test_indexed_meshes_draw_the_soups_pixels() -> None:
    # Two meshes; the second holds points no triangle uses, far outside the drawn ones: VTK
    # shifts and scales float32 vertices by their range, so they must not reach it.
    sphere = uv_sphere(20, 10)
    verts = sphere.positions.reshape(-1, 3)
    n = sphere.n_triangles
    far = np.array([[500.0, -800.0, 90.0], [-700.0, 300.0, -4000.0]])
    padded = RenderMesh(
        "/Padded",
        face_normals=sphere.face_normals,
        face_centroids=sphere.face_centroids,
        material=np.zeros(n, np.int64),
        face=np.arange(n),
        vertices=np.concatenate([far[:1], verts * 0.5 + 0.9, far[1:]]),
        vertex_normals=np.concatenate(
            [np.zeros((1, 3)), sphere.normals.reshape(-1, 3), np.zeros((1, 3))]
        ),
        triangles=np.arange(3 * n, dtype=np.int64).reshape(n, 3) + 1,
    )
    rs = scene([quad_mesh(3.0), padded], [material("/M", [])], [directional()], size=(90, 70))
    soup, _, _, mesh_of = scene_triangles(rs)
    ids_soup = triangle_ids(soup, rs.camera, 90, 70)
    ids_indexed = mesh_triangle_ids(rs.meshes, rs.camera, 90, 70)
    assert np.array_equal(ids_soup, ids_indexed)
    seen = ids_indexed[ids_indexed >= 0]
    assert set(np.unique(mesh_of[seen])) == {0, 1}  # both meshes are drawn


def test_ids_above_one_pass_are_assembled_from_several(monkeypatch: pytest.MonkeyPatch) -> None:
    # 2 bits an id pass: a sphere of 440 triangles needs 5 passes; the pixels must see the
    # same triangles as one 24-bit pass does.
    import usdlight.render.gbuffer as gbuffer_module

    rs = scene([uv_sphere(20, 12)], [material("/M", [])], [directional()], size=(64, 48))
    one = mesh_triangle_ids(rs.meshes, rs.camera, 64, 48)
    monkeypatch.setattr(gbuffer_module, "ID_BITS", 2)
    several = mesh_triangle_ids(rs.meshes, rs.camera, 64, 48)
    assert np.array_equal(one, several)
    assert len(np.unique(one[one >= 0])) > 100  # many triangles seen, ids far above 2 bits
