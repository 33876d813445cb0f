"""VTK previews (usdlight.render.preview) against float64 evaluations.

Phong is compared with the exact reference renderer (`usdlight.render.reference`: the
model at every pixel centre's exact hit point); Gouraud with a numpy interpolation of
float64 corner colours at the hit points of a ray cast in this file (no VTK at all); flat
with the model at each polygon's centroid. The images, read back from the Float32
framebuffer (the default) and display-encoded as the PNGs are (`images.to_display`), agree
within 1 display LSB on at least 99.9 % of the pixels both cover
(`usdlight.render.compare`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pytest

from usdlight.render.camera import pixel_rays
from usdlight.render.compare import image_error
from usdlight.render.images import to_display
from usdlight.render.preview import (
    MODES,
    SHADER_MAX_LIGHTS,
    PreviewRenderer,
    flat_colours,
    gouraud_colours,
    render_preview,
    vtk_light_losses,
)
from usdlight.render.reference import render_reference
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.shading.model import light_illuminates, shade_material
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

pytestmark = pytest.mark.render

AGREE = 0.999
"""Fraction of commonly covered pixels that must agree within 1 display LSB."""


# --------------------------------------------------------------------------- scenes


def _mesh(
    path: str,
    tris: np.ndarray,
    normals: np.ndarray | None = None,
    face: np.ndarray | None = None,
    material: int = 0,
) -> RenderMesh:
    """A RenderMesh of unrolled triangles (t, 3, 3); flat normals when none are given.

    `face` maps triangles to source polygons (default: one polygon per triangle)."""
    tris = np.asarray(tris, dtype=np.float64)
    geo = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    fn = geo / np.linalg.norm(geo, axis=1, keepdims=True)
    if face is None:
        face = np.arange(len(tris))
    cent = np.zeros((len(tris), 3))
    face_n = np.zeros((len(tris), 3))
    for f in np.unique(face):
        sel = face == f
        cent[sel] = tris[sel].reshape(-1, 3).mean(axis=0)
        n = geo[sel].sum(axis=0)
        face_n[sel] = n / np.linalg.norm(n)
    if normals is None:
        normals = np.repeat(fn[:, None, :], 3, axis=1)
    return RenderMesh(
        path=path,
        positions=tris,
        normals=np.asarray(normals, dtype=np.float64),
        face_normals=face_n,
        face_centroids=cent,
        material=np.full(len(tris), material, dtype=np.int64),
        face=np.asarray(face, dtype=np.int64),
    )


def quad(size: float = 1.6, material: int = 0) -> RenderMesh:
    s = size / 2
    a, b, c, d = [(-s, -s, 0.0), (s, -s, 0.0), (s, s, 0.0), (-s, s, 0.0)]
    return _mesh(
        "/Quad", np.array([[a, b, c], [a, c, d]]), face=np.array([0, 0]), material=material
    )


def cube(half: float = 0.7, material: int = 0) -> RenderMesh:
    tris, face = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.roll(n, 1) if sign > 0 else np.roll(n, 2)
            v = np.cross(n, u)
            c = n * half
            corners = [
                c + half * (-u - v),
                c + half * (u - v),
                c + half * (u + v),
                c + half * (-u + v),
            ]
            tris += [[corners[0], corners[1], corners[2]], [corners[0], corners[2], corners[3]]]
            face += [len(face) // 2] * 2
    t = np.array(tris)
    geo = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    assert (np.einsum("ij,ij->i", geo, t.mean(axis=1)) > 0).all()  # outward, CCW
    return _mesh("/Cube", t, face=np.array(face), material=material)


def uv_sphere(
    nu: int = 32,
    nv: int = 16,
    radius: float = 1.0,
    path: str = "/Sphere",
    center: Sequence[float] = (0.0, 0.0, 0.0),
    material: int = 0,
) -> RenderMesh:
    """A UV sphere with smooth (analytic) normals; 2·nu·(nv − 1) triangles."""
    u = np.linspace(0.0, 2.0 * np.pi, nu + 1)
    v = np.linspace(0.0, np.pi, nv + 1)
    p = np.stack(
        [
            np.outer(np.sin(v), np.cos(u)),
            np.outer(np.sin(v), np.sin(u)),
            np.outer(np.cos(v), np.ones_like(u)),
        ],
        axis=-1,
    )
    tris = []
    for i in range(nv):
        for j in range(nu):
            a, b, c, d = p[i, j], p[i + 1, j], p[i + 1, j + 1], p[i, j + 1]
            if i > 0:
                tris.append([a, b, d])
            if i < nv - 1:
                tris.append([b, c, d])
    t = np.array(tris)
    geo = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    flip = np.einsum("ij,ij->i", geo, t.mean(axis=1)) < 0
    t[flip] = t[flip][:, ::-1]
    normals = t / np.linalg.norm(t, axis=2, keepdims=True)
    return _mesh(path, t * radius + np.asarray(center), normals, material=material)


MATERIAL = ShadingMaterial(
    "glossy",
    ka=(0.5, 0.4, 0.3),
    kd=(0.5, 0.4, 0.3),
    ks=(0.04, 0.04, 0.04),
    p=30.0,
    p_blinn=122.0,
    emission=(0.01, 0.0, 0.02),
)
MATTE = ShadingMaterial(
    "matte", ka=(0.2, 0.5, 0.2), kd=(0.2, 0.5, 0.2), ks=(0.0, 0.0, 0.0), p=0.0, p_blinn=0.0
)


def _unit(v: Sequence[float]) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64)
    a = a / np.linalg.norm(a)
    return (float(a[0]), float(a[1]), float(a[2]))


def directional(d: Sequence[float] = (-0.3, -0.5, -0.8), c: float = 0.6) -> NormalizedLight:
    return NormalizedLight("/Sun", 0, "DistantLight", "directional", (c, c, c), direction=_unit(d))


def point(pos: Sequence[float] = (2.0, 1.0, 2.0), floor: float = 0.01) -> NormalizedLight:
    return NormalizedLight(
        "/Bulb",
        0,
        "SphereLight",
        "point",
        (3.0, 2.0, 2.0),
        position=tuple(pos),
        falloff=Falloff(0.0, floor),
    )  # type: ignore[arg-type]


def spot(
    pos: Sequence[float] = (0.5, 2.5, 1.5),
    cone: float = 25.0,
    exponent: float = 2.0,
    path: str = "/Spot",
) -> NormalizedLight:
    return NormalizedLight(
        path,
        0,
        "SphereLight",
        "spot",
        (6.0, 6.0, 4.0),
        position=tuple(pos),
        direction=_unit(-np.asarray(pos)),  # type: ignore[arg-type]
        cone_angle_deg=cone,
        falloff_exponent=exponent,
        falloff=Falloff(0.0, 0.0),
    )


def disk(pos: Sequence[float] = (-1.5, 1.5, 1.5)) -> NormalizedLight:
    """A DiskLight: a 90° spot with exponent 1 and falloff d² + r² (not stock vtkLight)."""
    return NormalizedLight(
        "/Disk",
        0,
        "DiskLight",
        "spot",
        (2.0, 2.0, 3.0),
        position=tuple(pos),
        direction=_unit(-np.asarray(pos)),  # type: ignore[arg-type]
        cone_angle_deg=90.0,
        falloff_exponent=1.0,
        falloff=Falloff(0.25, 0.0),
    )


ALL_FORMS = (directional(), point(), spot(), disk())
STOCK_FORMS = (directional(), point(floor=0.0), spot())
AMBIENT = (0.05, 0.05, 0.06)


def camera(
    position: Sequence[float] = (1.2, 0.9, 3.6), *, orthographic: bool = False, angle: float = 40.0
) -> Camera:
    return Camera(
        position=tuple(position),
        focal_point=(0.0, 0.0, 0.0),  # type: ignore[arg-type]
        view_up=(0.0, 1.0, 0.0),
        view_angle_deg=angle,
        near=0.5,
        far=12.0,
        orthographic=orthographic,
        parallel_scale=1.3,
    )


def scene(
    meshes: Sequence[RenderMesh],
    lights: Sequence[NormalizedLight] = ALL_FORMS,
    *,
    width: int = 160,
    height: int = 120,
    materials: Sequence[ShadingMaterial] = (MATERIAL,),
    ambient: Sequence[float] = AMBIENT,
    cam: Camera | None = None,
) -> RenderScene:
    return RenderScene(
        "test",
        tuple(meshes),
        tuple(materials),
        tuple(lights),
        tuple(ambient),
        cam or camera(),
        width,
        height,
    )  # type: ignore[arg-type]


SHAPES = {"quad": quad, "cube": cube, "sphere": uv_sphere}


# --------------------------------------------------------------------------- exact hits


def raycast(rs: RenderScene) -> dict[str, np.ndarray]:
    """Nearest triangle hit at every pixel centre, float64 (Möller–Trumbore), no VTK.

    Returns tri (H, W) global triangle index or −1, bary (H, W, 3), point (H, W, 3),
    back (H, W) whether the hit triangle is seen from behind."""
    h, w = rs.height, rs.width
    origins, dirs = pixel_rays(rs.camera, w, h)
    o = origins.reshape(-1, 3)
    d = dirs.reshape(-1, 3)
    tris = (
        np.concatenate([m.positions for m in rs.meshes if m.n_triangles])
        if any(m.n_triangles for m in rs.meshes)
        else np.zeros((0, 3, 3))
    )
    n_pix = o.shape[0]
    best_t = np.full(n_pix, np.inf)
    best_i = np.full(n_pix, -1)
    best_uv = np.zeros((n_pix, 2))
    p0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    step = max(1, 2_000_000 // max(len(tris), 1))
    for s in range(0, n_pix, step):
        oc, dc = o[s : s + step], d[s : s + step]
        pv = np.cross(dc[:, None, :], e2[None])
        det = np.einsum("tk,ptk->pt", e1, pv)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = oc[:, None, :] - p0[None]
        u = np.einsum("ptk,ptk->pt", tv, pv) * inv
        qv = np.cross(tv, e1[None])
        v = np.einsum("pk,ptk->pt", dc, qv) * inv
        t = np.einsum("tk,ptk->pt", e2, qv) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        t = np.where(hit, t, np.inf)
        idx = np.argmin(t, axis=1)
        rows = np.arange(len(oc))
        tt = t[rows, idx]
        better = tt < best_t[s : s + step]
        best_t[s : s + step] = np.where(better, tt, best_t[s : s + step])
        best_i[s : s + step] = np.where(better, idx, best_i[s : s + step])
        uv = np.stack([u[rows, idx], v[rows, idx]], axis=1)
        best_uv[s : s + step] = np.where(better[:, None], uv, best_uv[s : s + step])
    bary = np.stack([1 - best_uv[:, 0] - best_uv[:, 1], best_uv[:, 0], best_uv[:, 1]], axis=1)
    point = o + d * np.where(np.isfinite(best_t), best_t, 0.0)[:, None]
    geo = np.cross(e1, e2)
    back = np.zeros(n_pix, bool)
    hit = best_i >= 0
    back[hit] = np.einsum("pk,pk->p", geo[best_i[hit]], d[hit]) > 0
    return {
        "tri": best_i.reshape(h, w),
        "bary": bary.reshape(h, w, 3),
        "point": point.reshape(h, w, 3),
        "back": back.reshape(h, w),
    }


def _concat(rs: RenderScene, name: str) -> np.ndarray:
    return np.concatenate([getattr(m, name) for m in rs.meshes if m.n_triangles])


def reference(
    rs: RenderScene, specular: str = "phong", energy_normalized: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The exact float64 reference image and its coverage (`usdlight.render.reference`)."""
    image, covered, _ = render_reference(
        rs,
        specular=specular,  # type: ignore[arg-type]
        energy_normalized=energy_normalized,
    )
    return image, covered


def to8(img: np.ndarray) -> np.ndarray:
    """Display code values (what the PNG holds, at 0 EV) of an (..., 3) linear image."""
    rgb = np.asarray(img, dtype=np.float64)
    return to_display(rgb.reshape(-1, 1, 3)).reshape(rgb.shape).astype(np.int16)


def agreement(
    a: np.ndarray, cov_a: np.ndarray, b: np.ndarray, cov_b: np.ndarray
) -> tuple[float, int, float]:
    """(fraction within 1 display LSB, max display LSB, coverage mismatch fraction)."""
    e = image_error(to_display(a), to_display(b), a, b, cov_a, cov_b)
    assert e.pixels > 0
    mismatch = float((cov_a ^ cov_b).sum()) / float((cov_a | cov_b).sum())
    return e.within_1lsb, int(e.max_lsb), mismatch


# --------------------------------------------------------------------------- phong
# (the `renderer` fixture, one PreviewRenderer per module, is in conftest.py)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_phong_shader_matches_reference(renderer: PreviewRenderer, shape: str) -> None:
    rs = scene([SHAPES[shape]()])
    img, cov, info = renderer.render(rs, "phong")
    assert info["route"] == "phong-shader"  # the 90° disk and the floor need the shader
    assert any("90° spot" in x for x in info["vtk_light_losses"])
    ref, ref_cov = reference(rs)
    frac, worst, mismatch = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)
    assert mismatch < 0.02


@pytest.mark.parametrize("route", ["vtk", "shader"])
def test_phong_stock_lights_match_reference(renderer: PreviewRenderer, route: str) -> None:
    rs = scene([uv_sphere()], STOCK_FORMS)
    assert vtk_light_losses(rs) == []
    auto = renderer.render(rs, "phong")[2]
    assert auto["route"] == "phong-vtk"
    img, cov, info = renderer.render(rs, "phong", phong_route=route)  # type: ignore[arg-type]
    assert info["route"] == f"phong-{route}"
    ref, ref_cov = reference(rs)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)


def test_phong_vtk_route_reports_what_it_cannot_say(renderer: PreviewRenderer) -> None:
    rs = scene([uv_sphere()], (*ALL_FORMS, point(floor=9.0)))
    _, _, info = renderer.render(rs, "phong", phong_route="vtk")
    assert info["route"] == "phong-vtk"
    text = " ".join(info["losses"])
    assert "90° spot" in text
    assert "falloff floor" in text


@pytest.mark.parametrize(
    ("specular", "normalized"), [("blinn", True), ("phong", False), ("blinn", False)]
)
def test_phong_lobes_and_normalization(
    renderer: PreviewRenderer, specular: str, normalized: bool
) -> None:
    rs = scene([uv_sphere()], (directional(), point()))
    img, cov, info = renderer.render(
        rs,
        "phong",
        specular=specular,  # type: ignore[arg-type]
        energy_normalized=normalized,
    )
    assert info["route"] == ("phong-shader" if specular == "blinn" else info["route"])
    ref, ref_cov = reference(rs, specular, normalized)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)


def test_phong_orthographic(renderer: PreviewRenderer) -> None:
    stock = scene([uv_sphere()], STOCK_FORMS, cam=camera(orthographic=True))
    # VTK's stock lobe aims e at the camera position even in parallel projection
    assert any("orthographic" in x for x in vtk_light_losses(stock))
    rs = scene([uv_sphere(), quad(3.0)], ALL_FORMS, cam=camera(orthographic=True))
    img, cov, _ = renderer.render(rs, "phong")
    ref, ref_cov = reference(rs)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)


def test_phong_light_linking_and_two_materials(renderer: PreviewRenderer) -> None:
    linked = NormalizedLight(
        "/Red",
        0,
        "DistantLight",
        "directional",
        (0.8, 0.1, 0.1),
        direction=_unit((0.2, -0.3, -1.0)),
        light_link={"includes": ["/Left"], "excludes": [], "include_root": False},
    )
    left = uv_sphere(16, 10, 0.6, "/Left", (-0.7, 0.0, 0.0), material=0)
    right = uv_sphere(16, 10, 0.6, "/Right", (0.7, 0.0, 0.0), material=1)
    rs = scene([left, right], (directional(), linked), materials=(MATERIAL, MATTE))
    assert light_illuminates(linked, "/Left")
    assert not light_illuminates(linked, "/Right")
    img, cov, info = renderer.render(rs, "phong")
    assert info["route"] == "phong-shader"
    assert any("light linking" in x for x in info["vtk_light_losses"])
    ref, ref_cov = reference(rs)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)
    # flat and Gouraud honour the link too: only the left sphere changes without it
    unlinked = scene([left, right], (directional(),), materials=(MATERIAL, MATTE))
    n_left = left.n_triangles
    for colours in (flat_colours, gouraud_colours):
        with_link, without = colours(rs), colours(unlinked)
        assert np.array_equal(with_link[n_left:], without[n_left:])
        assert not np.allclose(with_link[:n_left], without[:n_left])


def test_float_output_keeps_values_above_one(renderer: PreviewRenderer) -> None:
    hot = NormalizedLight(
        "/Hot", 0, "DistantLight", "directional", (4.0, 4.0, 4.0), direction=_unit((0.0, 0.0, -1.0))
    )
    rs = scene([uv_sphere()], (hot, disk()))
    img, cov, _ = renderer.render(rs, "phong", float_output=True)
    ref, ref_cov = reference(rs)
    both = cov & ref_cov
    assert img.max() > 1.5
    rel = np.abs(img - ref)[both] / np.maximum(np.abs(ref[both]), 1.0)
    assert float(np.quantile(rel, AGREE)) < 1e-3
    assert renderer.render(rs, "phong")[0].tobytes() == img.tobytes()  # float is the default
    img8, _, _ = renderer.render(rs, "phong", float_output=False)
    assert img8.max() <= 1.0
    levels = img8 * 255.0
    assert np.abs(levels - np.rint(levels)).max() < 1e-9  # the RGBA8 buffer's levels
    for mode in ("flat", "gouraud"):  # colours travel as floats, not RGBA8 scalars
        flt, _, _ = renderer.render(rs, mode, float_output=True)
        assert flt.max() > 1.5, mode
    stock = scene([uv_sphere()], (hot, *STOCK_FORMS))
    a, _, info_a = renderer.render(stock, "phong", float_output=True)
    b, _, info_b = renderer.render(stock, "phong", float_output=True, phong_route="shader")
    assert (info_a["route"], info_b["route"]) == ("phong-vtk", "phong-shader")
    assert float(np.quantile(np.abs(a - b), AGREE)) < 1e-3


# --------------------------------------------------------------------------- gouraud / flat


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_gouraud_matches_float64_interpolation(renderer: PreviewRenderer, shape: str) -> None:
    rs = scene([SHAPES[shape]()])
    img, cov, info = renderer.render(rs, "gouraud")
    assert info["route"] == "gouraud"
    hits = raycast(rs)
    tri = hits["tri"]
    hit = tri >= 0
    # corner colours in float64 with the normals flipped on back faces, interpolated with
    # the hit's (perspective-correct) barycentrics
    tris = _concat(rs, "positions")
    geo = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    back = np.einsum("tk,tk->t", geo, np.asarray(rs.camera.position) - tris[:, 0]) < 0
    normals = _concat(rs, "normals") * np.where(back, -1.0, 1.0)[:, None, None]
    corner = shade_material(
        tris.reshape(-1, 3),
        normals.reshape(-1, 3),
        rs.camera.position,
        rs.materials,
        np.repeat(_concat(rs, "material"), 3),
        rs.lights,
        rs.ambient,
    ).reshape(-1, 3, 3)
    np.testing.assert_allclose(gouraud_colours(rs), corner, rtol=1e-12, atol=1e-12)
    expect = np.zeros((rs.height, rs.width, 3))
    expect[hit] = np.einsum("pc,pck->pk", hits["bary"][hit], corner[tri[hit]])
    frac, worst, _ = agreement(img, cov, expect, hit)
    assert frac >= AGREE, (frac, worst)


def test_gouraud_is_not_phong(renderer: PreviewRenderer) -> None:
    rs = scene([uv_sphere(12, 6)], (point((0.3, 0.4, 1.6)),))
    g, cov, _ = renderer.render(rs, "gouraud")
    p, _, _ = renderer.render(rs, "phong")
    assert np.abs(to8(g) - to8(p))[cov].max() > 10  # a coarse sphere: visibly different


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_flat_one_colour_per_face(renderer: PreviewRenderer, shape: str) -> None:
    rs = scene([SHAPES[shape]()])
    img, cov, info = renderer.render(rs, "flat")
    assert info["route"] == "flat"
    mesh = rs.meshes[0]
    fn = mesh.face_normals.copy()
    side = np.einsum("tk,tk->t", fn, np.asarray(rs.camera.position) - mesh.face_centroids)
    fn[side < 0] *= -1
    expect = shade_material(
        mesh.face_centroids,
        fn,
        rs.camera.position,
        rs.materials,
        mesh.material,
        rs.lights,
        rs.ambient,
    )
    np.testing.assert_allclose(flat_colours(rs), expect, rtol=1e-12, atol=1e-12)
    faces = mesh.face
    for f in np.unique(faces):  # one polygon, one colour
        assert np.ptp(expect[faces == f], axis=0).max() == 0.0
    got = to8(img)  # the float32 colour passes a flat varying and the float buffer exactly
    want = to8(expect)
    # every drawn pixel has exactly the colour of some face ...
    palette = {tuple(c) for c in want}
    assert all(tuple(px) in palette for px in got[cov])
    # ... and, away from polygon borders, exactly the colour of the face the ray hits
    hits = raycast(rs)
    face_img = np.where(hits["tri"] >= 0, faces[np.maximum(hits["tri"], 0)], -1)
    pad = np.pad(face_img, 1, constant_values=-2)
    same = np.ones_like(face_img, dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= (
                pad[1 + dy : 1 + dy + face_img.shape[0], 1 + dx : 1 + dx + face_img.shape[1]]
                == face_img
            )
    inner = same & (face_img >= 0) & cov
    assert inner.sum() > 0.05 * cov.sum()
    by_face = {int(f): want[np.flatnonzero(faces == f)[0]] for f in np.unique(faces)}
    expected_px = np.array([by_face[int(f)] for f in face_img[inner]])
    assert (got[inner] == expected_px).all()


# --------------------------------------------------------------------------- edge cases


def test_deterministic_bytes_across_windows() -> None:
    rs = scene([uv_sphere()], ALL_FORMS, width=96, height=72)
    for mode in MODES:
        a, ca, _ = render_preview(rs, mode)
        b, cb, _ = render_preview(rs, mode)
        assert a.tobytes() == b.tobytes(), mode
        assert (ca == cb).all(), mode
    with PreviewRenderer() as r:
        c, _, _ = r.render(rs, "phong")
        d, _, _ = r.render(rs, "phong")
    assert c.tobytes() == d.tobytes() == render_preview(rs, "phong")[0].tobytes()


def test_one_pixel_and_large_images(renderer: PreviewRenderer) -> None:
    """A 1x1 image is the centre ray; an odd-sized large image has the same centre pixel."""
    for mode in MODES:
        one, cov1, _ = renderer.render(scene([uv_sphere()], width=1, height=1), mode)
        big, covb, _ = renderer.render(scene([uv_sphere()], width=1601, height=1201), mode)
        assert one.shape == (1, 1, 3)
        assert big.shape == (1201, 1601, 3)
        assert cov1[0, 0]
        assert covb[600, 800]
        assert np.abs(to8(one[0, 0]) - to8(big[600, 800])).max() <= 1, mode
    ref, _ref_cov = reference(scene([uv_sphere()], width=1, height=1))
    assert np.abs(to8(one[0, 0]) - to8(ref[0, 0])).max() <= 1


def test_ambient_only_no_lights(renderer: PreviewRenderer) -> None:
    rs = scene([cube()], ())
    base = np.asarray(MATERIAL.emission) + np.asarray(AMBIENT) * np.asarray(MATERIAL.ka)
    for mode, route in [
        ("flat", "auto"),
        ("gouraud", "auto"),
        ("phong", "auto"),
        ("phong", "vtk"),
        ("phong", "shader"),
    ]:
        img, cov, info = renderer.render(rs, mode, phong_route=route)  # type: ignore[arg-type]
        assert info["lights"] == 0
        assert cov.sum() > 100
        assert (to8(img)[cov] == to8(base)).all(), (mode, route)
        assert (img[~cov] == 0).all()


def test_sixty_four_lights(renderer: PreviewRenderer) -> None:
    rng = np.random.default_rng(7)
    lights = []
    for i in range(64):
        pos = rng.normal(size=3)
        pos = 2.5 * pos / np.linalg.norm(pos) + np.array([0.0, 0.0, 1.0])
        kind = i % 4
        if kind == 0:
            lights.append(
                NormalizedLight(
                    f"/L{i}",
                    0,
                    "DistantLight",
                    "directional",
                    (0.05, 0.04, 0.03),
                    direction=_unit(-pos),
                )
            )
        elif kind == 1:
            lights.append(
                NormalizedLight(
                    f"/L{i}",
                    0,
                    "SphereLight",
                    "point",
                    (0.2, 0.2, 0.3),
                    position=tuple(pos),
                    falloff=Falloff(0.0, 0.04),
                )
            )  # type: ignore[arg-type]
        elif kind == 2:
            lights.append(spot(pos, cone=35.0, exponent=4.0, path=f"/L{i}"))
        else:
            lights.append(disk(pos))
    rs = scene([uv_sphere()], lights)
    t0 = time.perf_counter()
    img, cov, info = renderer.render(rs, "phong")
    elapsed = time.perf_counter() - t0
    assert info["lights"] == 64
    assert info["route"] == "phong-shader"
    ref, ref_cov = reference(rs)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst, elapsed)


def test_light_batches_beyond_one_shader_pass(renderer: PreviewRenderer) -> None:
    """More lights than one pass holds: passes summed in float, rounded once."""
    rng = np.random.default_rng(11)
    lights = [
        NormalizedLight(
            f"/L{i}",
            0,
            "DiskLight",
            "spot",
            (0.02, 0.02, 0.015),
            position=tuple(2.5 * v / np.linalg.norm(v)),
            direction=_unit(-v),
            cone_angle_deg=90.0,
            falloff_exponent=1.0,
            falloff=Falloff(0.1, 0.0),
        )
        for i, v in enumerate(rng.normal(size=(SHADER_MAX_LIGHTS + 44, 3)))
    ]
    rs = scene([uv_sphere()], lights, width=96, height=72)
    img, cov, info = renderer.render(rs, "phong")
    assert info["passes"] == 2
    ref, ref_cov = reference(rs)
    frac, worst, _ = agreement(img, cov, ref, ref_cov)
    assert frac >= AGREE, (frac, worst)
    flt, _, _ = renderer.render(rs, "phong", float_output=True)
    assert float(np.abs(flt - ref)[cov & ref_cov].max()) < 1e-4


def test_empty_scene(renderer: PreviewRenderer) -> None:
    z3, z, zi = np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros(0, np.int64)
    nothing = RenderMesh("/Nothing", z3, z3, z, z, zi, zi)
    for meshes in ([], [nothing]):
        rs = scene(meshes, width=7, height=5)
        for mode in MODES:
            img, cov, info = renderer.render(rs, mode)
            assert img.shape == (5, 7, 3)
            assert cov.shape == (5, 7)
            assert not cov.any()
            assert not img.any()
            assert info["route"] == "empty"


def test_bad_arguments(renderer: PreviewRenderer) -> None:
    rs = scene([quad()])
    with pytest.raises(ValueError, match="shading mode"):
        renderer.render(rs, "wireframe")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="specular"):
        renderer.render(rs, "phong", specular="cook")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="1x1"):
        renderer.render(scene([quad()], width=0, height=3), "flat")
