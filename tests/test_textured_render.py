"""Textured terms in the reference and the previews (`usdlight.shading.texturing`).

Expected values are closed forms worked out here: a texture whose texels grow linearly along
s interpolates bilinearly to the same linear function, so the reference's `k_d` at a pixel is
known from the pixel's hit point alone; the mean-colour figures are recomputed from the two
images; the texture coordinates `render_mesh` carries are written out by hand. Phong is
held to the textured reference (1 LSB on >= 99 % of covered pixels). Tests that need
off-screen VTK are marked `render`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio
import pytest

from usdlight.render.camera import pixel_rays
from usdlight.render.prepare import render_mesh
from usdlight.render.preview import PreviewRenderer, flat_colours, gouraud_colours
from usdlight.render.reference import render_reference
from usdlight.scene.lights import NormalizedLight
from usdlight.scene.model import MeshRecord, PrimvarData
from usdlight.scene.texture_map import TermTexture, TextureLookup
from usdlight.shading.scene import (
    Camera,
    MeshTexcoords,
    RenderMesh,
    RenderScene,
    ShadingMaterial,
)

AGREE = 0.99
"""The brief: Phong within 1 LSB (8-bit) of the textured reference on >= 99 % of pixels."""
W_TEX = 16
"""Texels along s of the gradient texture."""

# --------------------------------------------------------------------------- textures


def write_image(path: Path, pixels: np.ndarray, fmt: str = "float", **attrs: str) -> str:
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    for k, v in attrs.items():
        spec.attribute(k, v)
    assert out.open(str(path), spec)
    assert out.write_image(np.ascontiguousarray(pixels))
    out.close()
    return str(path)


def gradient(tmp: Path) -> str:
    """A W_TEX x 4 float EXR: texel column i is i / (W_TEX - 1) in R, 1 - that in G, 0.5 B."""
    ramp = np.arange(W_TEX, dtype=np.float32) / (W_TEX - 1)
    px = np.zeros((4, W_TEX, 3), np.float32)
    px[..., 0] = ramp
    px[..., 1] = 1.0 - ramp
    px[..., 2] = 0.5
    return write_image(tmp / "gradient.exr", px)


def gradient_at(s: np.ndarray) -> np.ndarray:
    """The gradient texture's bilinear value at s (where no wrap is involved), by hand."""
    x = (s * W_TEX - 0.5) / (W_TEX - 1)
    return np.stack([x, 1.0 - x, np.full_like(x, 0.5)], axis=-1)


def smooth_colour(tmp: Path, name: str = "colour.png", seed: int = 1) -> str:
    """A 64 x 32 8-bit sRGB PNG of smooth colour waves (a texture with real detail)."""
    j, i = np.mgrid[0:32, 0:64]
    rng = np.random.default_rng(seed)
    ph = rng.random(3) * 6.0
    px = np.stack([0.5 + 0.45 * np.sin(i / 5.0 + ph[c] + c * j / 7.0) for c in range(3)], axis=-1)
    return write_image(tmp / name, np.round(px * 255).astype(np.uint8), "uint8")


def grey(tmp: Path, name: str, value_of: Any) -> str:
    j, i = np.mgrid[0:32, 0:64]
    px = np.clip(value_of(i / 64.0, j / 32.0), 0.0, 1.0)[..., None].astype(np.float32)
    return write_image(tmp / name, px)


# --------------------------------------------------------------------------- scenes


def quad_mesh(size: float = 2.0, path: str = "/Quad", with_st: bool = True) -> RenderMesh:
    """A quad in z = 0 from -size/2 to size/2, st = (x, y)/size + 1/2, two polygons."""
    s = size / 2
    a, b, c, d = (-s, -s, 0.0), (s, -s, 0.0), (s, s, 0.0), (-s, s, 0.0)
    tris = np.array([[a, b, c], [a, c, d]], dtype=np.float64)
    st = tris[:, :, :2] / size + 0.5
    n = np.zeros((2, 3, 3))
    n[..., 2] = 1.0
    coords = {"st": MeshTexcoords(st, st.mean(axis=1))} if with_st else {}
    return RenderMesh(
        path=path,
        positions=tris,
        normals=n,
        face_normals=n[:, 0],
        face_centroids=tris.mean(axis=1),
        material=np.zeros(2, np.int64),
        face=np.arange(2, dtype=np.int64),
        texcoords=coords,
    )


def uv_sphere(nu: int = 48, nv: int = 24, path: str = "/Sphere") -> RenderMesh:
    """A UV sphere, smooth normals, st = (longitude / 2π, 1 − latitude / π) per corner."""
    tris, uvs = [], []
    for i in range(nv):
        for j in range(nu):
            quad = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
            for tri in ([0, 1, 3], [1, 2, 3]):
                corners = [quad[k] for k in tri]
                uvs.append([(cj / nu, 1.0 - ci / nv) for ci, cj in corners])
                tris.append(
                    [
                        (
                            math.sin(math.pi * ci / nv) * math.cos(2 * math.pi * cj / nu),
                            math.sin(math.pi * ci / nv) * math.sin(2 * math.pi * cj / nu),
                            math.cos(math.pi * ci / nv),
                        )
                        for ci, cj in corners
                    ]
                )
    t = np.array(tris)
    st = np.array(uvs)
    geo = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    area = np.linalg.norm(geo, axis=1)
    keep = area > 1e-12  # the pole triangles of zero area
    t, st, geo = t[keep], st[keep], geo[keep]
    flip = np.einsum("ij,ij->i", geo, t.mean(axis=1)) < 0
    t[flip] = t[flip][:, ::-1]
    st[flip] = st[flip][:, ::-1]
    fn = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    m = t.shape[0]
    return RenderMesh(
        path=path,
        positions=t,
        normals=t / np.linalg.norm(t, axis=2, keepdims=True),
        face_normals=fn,
        face_centroids=t.mean(axis=1),
        material=np.zeros(m, np.int64),
        face=np.arange(m, dtype=np.int64),
        texcoords={"st": MeshTexcoords(st, st.mean(axis=1))},
    )


def directional(d: Sequence[float] = (-0.4, -0.5, -0.75), c: float = 0.8) -> NormalizedLight:
    v = np.asarray(d, float)
    v = v / np.linalg.norm(v)
    return NormalizedLight(
        path="/Sun",
        part=0,
        source_type="DistantLight",
        form="directional",
        color=(c, c, c),
        direction=tuple(float(x) for x in v),  # type: ignore[arg-type]
    )


def camera(position: Sequence[float] = (0.0, 0.0, 3.2), angle: float = 45.0) -> Camera:
    return Camera(
        position=tuple(position),  # type: ignore[arg-type]
        focal_point=(0.0, 0.0, 0.0),
        view_up=(0.0, 1.0, 0.0),
        view_angle_deg=angle,
        near=0.5,
        far=12.0,
    )


def scene(
    meshes: Sequence[RenderMesh],
    materials: Sequence[ShadingMaterial],
    lights: Sequence[NormalizedLight] = (),
    ambient: Sequence[float] = (0.0, 0.0, 0.0),
    size: tuple[int, int] = (96, 96),
    cam: Camera | None = None,
) -> RenderScene:
    return RenderScene(
        "test",
        tuple(meshes),
        tuple(materials),
        tuple(lights),
        tuple(ambient),  # type: ignore[arg-type]
        cam or camera(),
        size[0],
        size[1],
    )


def material(name: str, textures: Sequence[TermTexture], **kw: Any) -> ShadingMaterial:
    terms: dict[str, Any] = {
        "ka": (0.3, 0.3, 0.3),
        "kd": (0.3, 0.3, 0.3),
        "ks": (0.0,) * 3,
        "p": 0.0,
        "p_blinn": 0.0,
    }
    terms.update(kw)
    return ShadingMaterial(name, textures=tuple(textures), **terms)


def kd_term(file: str, **kw: Any) -> TermTexture:
    return TermTexture("kd", TextureLookup(node="/M/tex", file=file, **kw))


def to8(img: np.ndarray) -> np.ndarray:
    return np.round(np.clip(img, 0.0, 1.0) * 255.0).astype(np.int16)


def hit_points(rs: RenderScene) -> np.ndarray:
    """Every pixel ray's hit on the plane z = 0, by hand."""
    origins, dirs = pixel_rays(rs.camera, rs.width, rs.height)
    t = -origins[..., 2] / dirs[..., 2]
    out: np.ndarray = origins + dirs * t[..., None]
    return out


# --------------------------------------------------------------------------- render_mesh


def test_render_mesh_expands_texcoords_of_every_interpolation() -> None:
    # a unit quad (one polygon, fanned into 0-1-2 and 0-2-3) and a triangle
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]], np.float32)
    counts = np.array([4, 3])
    fvi = np.array([0, 1, 2, 3, 1, 4, 2])
    vertex = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [2, 0]], np.float32)
    face_varying = np.array([[0.0, 0.0], [0.5, 0.5], [0.9, 0.1]], np.float32)
    fv_idx = np.array([0, 1, 2, 0, 2, 1, 0])
    mesh = MeshRecord(
        path="/M",
        layer=None,
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=fvi,
        world_matrix=np.eye(4),
        subdivision_scheme="none",
        texcoords={
            "st": PrimvarData(vertex, "vertex"),
            "fv": PrimvarData(face_varying, "faceVarying", fv_idx),
            "uni": PrimvarData(np.array([[0.25, 0.75], [0.5, 0.5]], np.float32), "uniform"),
            "const": PrimvarData(np.array([[0.1, 0.2]], np.float32), "constant"),
            "bad": PrimvarData(np.zeros((3, 2), np.float32), "vertex"),
        },
    )
    rm = render_mesh(mesh, [0, 0])
    assert rm.face.tolist() == [0, 0, 1]
    # triangles' corners as points: (0,1,2), (0,2,3), (1,4,2)
    corner_points = [[0, 1, 2], [0, 2, 3], [1, 4, 2]]
    assert rm.texcoords["st"].corners == pytest.approx(vertex[corner_points].astype(float))
    corner_fv = [[0, 1, 2], [0, 2, 0], [2, 1, 0]]  # face-vertex 0,1,2 / 0,2,3 / 4,5,6
    assert rm.texcoords["fv"].corners == pytest.approx(face_varying[corner_fv].astype(float))
    assert rm.texcoords["uni"].corners[2] == pytest.approx(np.array([[0.5, 0.5]] * 3))
    assert rm.texcoords["const"].corners[1] == pytest.approx(np.array([[0.1, 0.2]] * 3))
    # the centroid st of the source polygon: the quad's mean corner
    assert rm.texcoords["st"].centroids[0] == pytest.approx([0.5, 0.5])
    assert rm.texcoords["st"].centroids[1] == pytest.approx([0.5, 0.5])
    assert rm.texcoords["st"].centroids[2] == pytest.approx([4 / 3, 1 / 3])
    assert "bad" not in rm.texcoords
    assert "3 vertex values" in rm.texcoord_problems["bad"]
    only = render_mesh(mesh, [0, 0], texcoords=["fv"])
    assert set(only.texcoords) == {"fv"}


# --------------------------------------------------------------------------- reference


@pytest.mark.render
def test_reference_looks_kd_up_per_pixel(tmp_path: Path) -> None:
    # Lit by ambient only: colour = c_a · k_a(st), k_a following the textured k_d.
    tex = gradient(tmp_path)
    m = material("/M", [kd_term(tex, source_color_space="raw", wrap_s="clamp", wrap_t="clamp")])
    rs = scene([quad_mesh()], [m], ambient=(1.0, 0.5, 2.0))
    image, cov, report = render_reference(rs)
    hits = hit_points(rs)
    s = hits[..., 0] / 2.0 + 0.5
    inner = cov & (s > 0.5 / W_TEX) & (s < 1 - 0.5 / W_TEX)
    assert inner.sum() > 1000
    expect = gradient_at(s) * np.array([1.0, 0.5, 2.0])
    assert image[inner] == pytest.approx(expect[inner], rel=1e-6)  # float32 texels
    assert report["texture_notes"] == []
    # beyond the texel centres of the edges, clamp holds the edge texel
    edge = cov & (s < 0.5 / W_TEX)
    assert edge.any()
    assert image[edge][:, 0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.render
def test_reference_mean_cost_and_textures_off(tmp_path: Path) -> None:
    tex = gradient(tmp_path)
    m = material(
        "/M",
        [kd_term(tex, source_color_space="raw", wrap_s="clamp")],
        kd=(0.5, 0.5, 0.5),
        ka=(0.5, 0.5, 0.5),
    )
    rs = scene([quad_mesh()], [m], lights=[directional((0, 0, -1), 1.0)])
    image, cov, report = render_reference(rs)
    mean_image, mean_cov, mean_report = render_reference(rs, textures=False)
    assert (mean_cov == cov).all()
    assert "texture_mean_cost" not in mean_report
    # textures off: the mean k_d = 0.5 everywhere, lit head-on by c = 1: 0.5 + 0.5 ambient 0
    assert mean_image[cov] == pytest.approx(np.full((int(cov.sum()), 3), 0.5))
    cost = report["texture_mean_cost"]
    diff = np.abs(to8(image) - to8(mean_image)).max(axis=2)[cov]
    assert cost["within_1_lsb"] == pytest.approx(float(np.mean(diff <= 1)))
    assert cost["worst_lsb"] == float(diff.max())
    assert cost["rmse"] == pytest.approx(float(np.sqrt(np.mean((image[cov] - 0.5) ** 2))))
    assert cost["pixels"] == float(cov.sum())
    assert cost["within_1_lsb"] < 0.2  # a full-range gradient is far from its mean
    _, _, kept = render_reference(rs, keep_mean_image=True)
    assert kept["mean_image"] == pytest.approx(mean_image)
    assert "mean_image" not in report


@pytest.mark.render
def test_mesh_without_the_primvar_uses_the_mean_and_says_so(tmp_path: Path) -> None:
    tex = gradient(tmp_path)
    m = material("/M", [kd_term(tex, source_color_space="raw")])
    rs = scene([quad_mesh(with_st=False, path="/Bare")], [m], ambient=(1.0, 1.0, 1.0))
    image, cov, report = render_reference(rs)
    assert image[cov] == pytest.approx(np.full((int(cov.sum()), 3), 0.3))
    assert len(report["texture_notes"]) == 1
    assert "/Bare" in report["texture_notes"][0]
    assert "'st'" in report["texture_notes"][0]


@pytest.mark.render
def test_roughness_texture_sets_the_exponent_per_pixel(tmp_path: Path) -> None:
    # Two halves of constant roughness: 1 (p = 0: S = 1 wherever lit) and 0.5 (p = 7.5).
    tex = write_image(
        tmp_path / "rough.exr",
        np.concatenate([np.ones((4, 8, 1)), np.full((4, 8, 1), 0.5)], axis=1).astype(np.float32),
    )
    rough = TermTexture(
        "roughness",
        TextureLookup(
            node="/M/r",
            file=tex,
            source_color_space="raw",
            output="r",
            wrap_s="clamp",
            wrap_t="clamp",
        ),
    )
    m = material("/M", [rough], kd=(0.0,) * 3, ka=(0.0,) * 3, ks=(0.1,) * 3, p=1.0, p_blinn=4.0)
    rs = scene([quad_mesh()], [m], lights=[directional((0, 0, -1), 1.0)])
    image, cov, _ = render_reference(rs, energy_normalized=False)
    hits = hit_points(rs)
    s = hits[..., 0] / 2.0 + 0.5
    # l = (0, 0, 1), n = (0, 0, 1): R = l; e towards the camera at (0, 0, 3.2)
    e = np.array([0.0, 0.0, 3.2]) - hits
    re = e[..., 2] / np.linalg.norm(e, axis=-1)
    left = cov & (s < 0.5 - 1.0 / 16)
    right = cov & (s > 0.5 + 1.0 / 16)
    assert image[left][:, 0] == pytest.approx(0.1)
    assert image[right][:, 0] == pytest.approx(0.1 * re[right] ** 7.5)


# --------------------------------------------------------------------------- previews


@pytest.mark.render
def test_flat_and_gouraud_look_up_per_polygon_and_per_vertex(tmp_path: Path) -> None:
    tex = gradient(tmp_path)
    m = material("/M", [kd_term(tex, source_color_space="raw", wrap_s="clamp", wrap_t="clamp")])
    rs = scene([quad_mesh()], [m], ambient=(1.0, 1.0, 1.0))
    flat = flat_colours(rs)
    # triangle 0 = (a, b, c): mean st (2/3, 1/3); triangle 1 = (a, c, d): (1/3, 2/3)
    assert flat == pytest.approx(gradient_at(np.array([2 / 3, 1 / 3])))
    gouraud = gouraud_colours(rs)
    # corners at s = 0 or 1 sit beyond the edge texel centres: clamped to texel 0 or 15
    edge = np.array([[0.0, 1.0, 0.5], [1.0, 0.0, 0.5]])
    assert gouraud[0] == pytest.approx(edge[[0, 1, 1]])
    assert gouraud[1] == pytest.approx(edge[[0, 1, 0]])
    assert flat_colours(rs, textures=False) == pytest.approx(np.full((2, 3), 0.3))


def _phong_case(tmp: Path, case: str) -> RenderScene:
    sun = directional()
    if case == "srgb":
        m = material(
            "/M",
            [
                kd_term(
                    smooth_colour(tmp), source_color_space="sRGB", wrap_s="repeat", wrap_t="clamp"
                )
            ],
            ks=(0.04,) * 3,
            p=20.0,
            p_blinn=80.0,
        )
        return scene([uv_sphere()], [m], [sun], ambient=(0.05, 0.05, 0.05), size=(192, 160))
    if case == "transform-mirror":
        look = dict(
            source_color_space="sRGB",
            wrap_s="mirror",
            wrap_t="repeat",
            scale_st=(2.5, 1.5),
            rotation_deg=30.0,
            translation_st=(0.2, -0.3),
            scale=(0.8, 0.9, 1.0, 1.0),
            bias=(0.05, 0.0, 0.02, 0.0),
        )
        m = material("/M", [kd_term(smooth_colour(tmp), **look)])
        return scene([uv_sphere()], [m], [sun], ambient=(0.1, 0.1, 0.1), size=(160, 160))
    if case == "udim":
        # four of the six tiles st' = (3 s, 2 t) reaches (1003 and 1012 missing: fallback),
        # laid out on a 2 x 2 grid in the atlas
        tiles = {n: smooth_colour(tmp, f"t{n}.png", n) for n in (1001, 1002, 1011, 1013)}
        look = TextureLookup(
            node="/M/udim",
            file="t<UDIM>.png",
            tiles=tiles,
            scale_st=(3.0, 2.0),
            fallback=(1.0, 0.0, 1.0, 1.0),
            source_color_space="sRGB",
        )
        m = material("/M", [TermTexture("kd", look)])
        return scene([uv_sphere()], [m], [sun], ambient=(0.05, 0.05, 0.05), size=(160, 160))
    if case.startswith("ks-roughness"):
        ks = TermTexture(
            "ks",
            TextureLookup(
                node="/M/ks",
                file=grey(tmp, "ks.exr", lambda u, v: 0.02 + 0.3 * u),
                source_color_space="raw",
                output="r",
                wrap_s="clamp",
                wrap_t="clamp",
            ),
        )
        rough = TermTexture(
            "roughness",
            TextureLookup(
                node="/M/r",
                file=grey(tmp, "r.exr", lambda u, v: 0.25 + 0.5 * v),
                source_color_space="raw",
                output="g",
                wrap_s="clamp",
                wrap_t="clamp",
            ),
            offset=(0.05, 0, 0),
            gain=(0.9, 1, 1),
        )
        kd = kd_term(smooth_colour(tmp), source_color_space="sRGB", wrap_s="repeat")
        m = material("/M", [kd, ks, rough], ks=(0.1,) * 3, p=10.0, p_blinn=40.0)
        return scene([uv_sphere()], [m], [sun], ambient=(0.05, 0.05, 0.05), size=(160, 160))
    raise AssertionError(case)


@pytest.mark.render
@pytest.mark.parametrize(
    "case", ["srgb", "transform-mirror", "udim", "ks-roughness-phong", "ks-roughness-blinn"]
)
def test_phong_matches_the_textured_reference(
    renderer: PreviewRenderer, tmp_path: Path, case: str
) -> None:
    rs = _phong_case(tmp_path, case)
    lobe: Any = "blinn" if "blinn" in case else "phong"
    ref, ref_cov, report = render_reference(rs, specular=lobe)
    img, cov, info = renderer.render(rs, "phong", specular=lobe)
    assert info["route"] == "phong-shader"
    both = cov & ref_cov
    assert both.sum() > 0.3 * rs.width * rs.height
    diff = np.abs(to8(img) - to8(ref)).max(axis=2)[both]
    assert float(np.mean(diff <= 1)) >= AGREE, (case, float(np.mean(diff <= 1)), diff.max())
    # and the texture matters: the mean-colour image is far from it
    assert report["texture_mean_cost"]["within_1_lsb"] < 0.9
    mean_img, _, _ = renderer.render(rs, "phong", specular=lobe, textures=False)
    far = np.abs(to8(mean_img) - to8(ref)).max(axis=2)[both]
    assert float(np.mean(far <= 1)) < 0.9


@pytest.mark.render
def test_gouraud_and_flat_previews_draw_the_textured_colours(
    renderer: PreviewRenderer, tmp_path: Path
) -> None:
    rs = _phong_case(tmp_path, "srgb")
    ref, ref_cov, _ = render_reference(rs)
    out = {}
    for mode in ("flat", "gouraud", "phong"):
        img, cov, info = renderer.render(rs, mode)  # type: ignore[arg-type]
        both = cov & ref_cov
        out[mode] = float(np.mean(np.abs(to8(img) - to8(ref)).max(axis=2)[both] <= 1))
        assert info["texture_notes"] == []
    # the lecture's order holds with textures too
    assert out["flat"] < out["gouraud"] < out["phong"]
    assert out["phong"] >= AGREE


@pytest.mark.render
def test_stock_route_draws_means_and_says_so(renderer: PreviewRenderer, tmp_path: Path) -> None:
    rs = _phong_case(tmp_path, "srgb")
    _, _, info = renderer.render(rs, "phong", phong_route="vtk")
    assert info["route"] == "phong-vtk"
    assert any("textures drawn as their means" in loss for loss in info["losses"])


# --------------------------------------------------------------------------- a whole stage

STAGE = """#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)

def Xform "World"
{
    def DistantLight "Sun"
    {
        float inputs:intensity = 40000
        float3 xformOp:rotateXYZ = (-30, 20, 0)
        uniform token[] xformOpOrder = ["xformOp:rotateXYZ"]
    }

    def Mesh "Card" (
        prepend apiSchemas = ["MaterialBindingAPI"]
    )
    {
        int[] faceVertexCounts = [4, 4]
        int[] faceVertexIndices = [0, 1, 4, 3, 1, 2, 5, 4]
        rel material:binding = </World/Looks/Paint>
        point3f[] points = [(-1, -1, 0), (0, -1, 0), (1, -1, 0), (-1, 1, 0), (0, 1, 0), (1, 1, 0)]
        texCoord2f[] primvars:st = [(0, 0), (0.5, 0), (1, 0), (0, 1), (0.5, 1), (1, 1)] (
            interpolation = "faceVarying"
        )
        int[] primvars:st:indices = [0, 1, 4, 3, 1, 2, 5, 4]
        uniform token subdivisionScheme = "none"
    }

    def "Looks"
    {
        def Material "Paint"
        {
            token outputs:surface.connect = </World/Looks/Paint/Surface.outputs:surface>

            def Shader "Surface"
            {
                uniform token info:id = "UsdPreviewSurface"
                color3f inputs:diffuseColor.connect = </World/Looks/Paint/Tex.outputs:rgb>
                float inputs:roughness = 0.4
                token outputs:surface
            }

            def Shader "Reader"
            {
                uniform token info:id = "UsdPrimvarReader_float2"
                token inputs:varname = "st"
                float2 outputs:result
            }

            def Shader "Tex"
            {
                uniform token info:id = "UsdUVTexture"
                asset inputs:file = @./colour.png@
                token inputs:sourceColorSpace = "sRGB"
                float2 inputs:st.connect = </World/Looks/Paint/Reader.outputs:result>
                token inputs:wrapS = "repeat"
                token inputs:wrapT = "repeat"
                float3 outputs:rgb
            }
        }
    }
}
"""


@pytest.mark.render
def test_a_textured_stage_end_to_end(renderer: PreviewRenderer, tmp_path: Path) -> None:
    from usdlight.render.prepare import render_scene
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    smooth_colour(tmp_path)
    path = tmp_path / "card.usda"
    path.write_text(STAGE)
    rs = render_scene(scene_from_stage(open_stage(str(path)), None), 128, 96)
    (paint,) = rs.materials
    assert [t.term for t in paint.textures] == ["kd"]
    (card,) = rs.meshes
    # the indexed faceVarying st, expanded: st = ((x + 1) / 2, (y + 1) / 2) at every corner
    corners = card.texcoords["st"].corners
    assert corners == pytest.approx((card.positions[..., :2] + 1.0) / 2.0)
    ref, ref_cov, report = render_reference(rs)
    assert report["texture_notes"] == []
    assert report["texture_mean_cost"]["within_1_lsb"] < 0.5
    img, cov, info = renderer.render(rs, "phong")
    assert info["route"] == "phong-shader"
    both = cov & ref_cov
    diff = np.abs(to8(img) - to8(ref)).max(axis=2)[both]
    assert float(np.mean(diff <= 1)) >= AGREE


# --------------------------------------------------------------------------- real stages

CORPUS_TEXTURED = [
    "usd-wg_assets/test_assets/TextureFileFormatTests/all_files.usda",
    "kaolin/tests/samples/io/armchair.usdz",
]


@pytest.mark.corpus
@pytest.mark.render
@pytest.mark.parametrize("rel", CORPUS_TEXTURED)
def test_corpus_textured_stages_phong_matches_the_reference(
    renderer: PreviewRenderer, rel: str
) -> None:
    import dataclasses

    from conftest import corpus_or_skip

    from usdlight.render.prepare import render_scene
    from usdlight.render.run import _camera_light
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    path = corpus_or_skip() / rel
    rs = render_scene(scene_from_stage(open_stage(str(path)), None), 160, 160)
    assert rs.textured
    if not rs.lights:
        rs = dataclasses.replace(rs, lights=(_camera_light(rs),))
    ref, ref_cov, report = render_reference(rs)
    img, cov, info = renderer.render(rs, "phong")
    both = cov & ref_cov
    assert both.sum() > 500
    diff = np.abs(to8(img) - to8(ref)).max(axis=2)[both]
    assert float(np.mean(diff <= 1)) >= AGREE
    assert report["texture_mean_cost"]["within_1_lsb"] < 0.9
    if "armchair" in rel:
        # the legs' material reads `st1`, which the legs mesh does not author
        assert any("Sides_LP" in n and "'st1'" in n for n in report["texture_notes"])
        assert info["texture_notes"] == report["texture_notes"]


@pytest.mark.render
def test_one_texture_cache_serves_a_whole_run(renderer: PreviewRenderer, tmp_path: Path) -> None:
    from usdlight.shading.texturing import TextureCache

    rs = _phong_case(tmp_path, "srgb")
    cache = TextureCache(rs.rendering_space)
    ref, ref_cov, _ = render_reference(rs, texture_cache=cache)
    for file in tmp_path.glob("*.png"):
        file.unlink()  # read once: the previews must not need the file again
    img, cov, info = renderer.render(rs, "phong", texture_cache=cache)
    assert info["texture_notes"] == []
    both = cov & ref_cov
    assert float(np.mean(np.abs(to8(img) - to8(ref)).max(axis=2)[both] <= 1)) >= AGREE
    # without the shared cache the file is gone: the fallback is drawn, and said
    _, _, fresh = renderer.render(rs, "phong")
    assert any("fallback" in n for n in fresh["texture_notes"])
