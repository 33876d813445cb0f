"""Only what the scene needs: `ShadingNeeds`, and the specialised evaluations against the general.

`shading.model.scene_needs` says which parts of docs/model.md §5 a scene uses; the float64
model (`shade`, hence the reference and the flat / Gouraud colours) and the Phong preview's
shader (`render.preview.glsl.fragment_lighting`) leave the others out. Each specialisation
is checked twice: its needs are the facts of a scene built by hand (expected values written
here, not computed by the code under test), and the specialised evaluation gives the same
pixels as the general one forced on (`ShadingNeeds.general`), bit for bit. The shader tests
draw both shader variants in VTK (marked `render`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

from usdlight.render.preview import colours, flat_colours, gouraud_colours
from usdlight.render.preview import renderer as renderer_module
from usdlight.render.preview.glsl import fragment_lighting, textured_terms
from usdlight.render.preview.triangles import (
    KIND_DIRECTIONAL,
    KIND_POINT,
    KIND_SPOT,
    drawable_lights,
    view_of,
)
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.scene.texture_map import TermTexture, TextureLookup
from usdlight.shading import model
from usdlight.shading.model import (
    MaterialArrays,
    ShadingNeeds,
    light_form,
    scene_needs,
    shade,
    shading_needs,
)
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial
from usdlight.shading.texturing import TextureCache

pytestmark = pytest.mark.filterwarnings("error")

FALLOFF = Falloff(0.0, 1e-4)


# --------------------------------------------------------------------------- scenes


def directional(name: str, toward: Sequence[float], colour: float = 1.0) -> NormalizedLight:
    t = np.asarray(toward, dtype=float) / np.linalg.norm(toward)
    return NormalizedLight(
        name, 0, "DistantLight", "directional", (colour, 0.9 * colour, 0.8 * colour),
        direction=(float(-t[0]), float(-t[1]), float(-t[2])),
    )  # fmt: skip


def point(name: str, at: Sequence[float], colour: float = 3.0, **kw: Any) -> NormalizedLight:
    return NormalizedLight(
        name, 0, "SphereLight", "point", (colour, colour, 0.9 * colour),
        position=(float(at[0]), float(at[1]), float(at[2])), falloff=FALLOFF, **kw,
    )  # fmt: skip


def spot(
    name: str, at: Sequence[float], cone: float = 35.0, exponent: float = 3.0
) -> NormalizedLight:
    axis = -np.asarray(at, dtype=float) / np.linalg.norm(at)  # aimed at the origin
    return NormalizedLight(
        name, 0, "SphereLight", "spot", (6.0, 5.5, 5.0),
        position=(float(at[0]), float(at[1]), float(at[2])),
        direction=(float(axis[0]), float(axis[1]), float(axis[2])),
        cone_angle_deg=cone, falloff_exponent=exponent, falloff=FALLOFF,
    )  # fmt: skip


def sphere(n_lon: int = 24, n_lat: int = 12) -> RenderMesh:
    """A unit UV sphere, counter-clockwise seen from outside, with its exact normals."""
    u = np.linspace(0.0, 2.0 * np.pi, n_lon + 1)
    v = np.linspace(0.0, np.pi, n_lat + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    p = np.stack([np.sin(vv) * np.cos(uu), np.sin(vv) * np.sin(uu), np.cos(vv)], axis=-1)
    a, b, c, d = p[:-1, :-1], p[1:, :-1], p[1:, 1:], p[:-1, 1:]
    tris = np.concatenate([np.stack([a, c, b], 2), np.stack([a, d, c], 2)]).reshape(-1, 3, 3)
    edge = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    keep = np.linalg.norm(edge, axis=1) > 1e-12  # the poles' collapsed triangles
    tris, edge = tris[keep], edge[keep]
    m = len(tris)
    return RenderMesh(
        "/Ball", tris, tris / np.linalg.norm(tris, axis=2, keepdims=True),
        edge / np.linalg.norm(edge, axis=1, keepdims=True), tris.mean(axis=1),
        np.zeros(m, np.int64), np.arange(m),
    )  # fmt: skip


def floor() -> RenderMesh:
    """A 6 x 6 quad at z = -1 facing +z (material 1)."""
    c = np.array([[-3, -3, -1], [3, -3, -1], [3, 3, -1], [-3, 3, -1]], dtype=float)
    tris = np.stack([c[[0, 1, 2]], c[[0, 2, 3]]])
    up = np.array([0.0, 0.0, 1.0])
    return RenderMesh(
        "/Floor", tris, np.tile(up, (2, 3, 1)), np.tile(up, (2, 1)), np.zeros((2, 3)),
        np.ones(2, np.int64), np.zeros(2, np.int64),
    )  # fmt: skip


def scene(
    lights: Sequence[NormalizedLight],
    ks: float = 0.4,
    ambient: Sequence[float] = (0.05, 0.05, 0.06),
    size: int = 48,
    orthographic: bool = False,
) -> RenderScene:
    glossy = ShadingMaterial("/Glossy", (0.3, 0.1, 0.1), (0.6, 0.2, 0.2), (ks,) * 3, 40.0, 160.0)
    matte = ShadingMaterial("/Matte", (0.4, 0.4, 0.4), (0.5, 0.5, 0.5), (0.0,) * 3, 1.0, 1.0)
    camera = Camera(
        (1.5, -4.0, 3.0), (0.0, 0.0, -0.3), (0.0, 0.0, 1.0), 40.0, 0.1, 50.0,
        orthographic=orthographic, parallel_scale=2.2,
    )  # fmt: skip
    return RenderScene(
        "specialise", (sphere(), floor()), (glossy, matte), tuple(lights),
        (float(ambient[0]), float(ambient[1]), float(ambient[2])), camera, size, size,
    )  # fmt: skip


SUN = directional("/Sun", (0.3, -0.5, 0.8))
SUN2 = directional("/Rim", (-0.7, 0.6, 0.4), 0.5)
BULB = point("/Bulb", (2.0, -2.0, 2.5))
KEY = spot("/Key", (-1.0, -2.5, 3.5))
EVERY_FORM = (KEY, SUN, BULB, SUN2)
"""Out of form order on purpose: the previews sort the light table by form."""

CASES: dict[str, tuple[tuple[NormalizedLight, ...], float, tuple[float, float, float]]] = {
    # name: (lights, k_s, ambient)
    "lambert-directional": ((SUN, SUN2), 0.0, (0.0, 0.0, 0.0)),
    "directional": ((SUN, SUN2), 0.4, (0.05, 0.05, 0.06)),
    "point": ((BULB,), 0.4, (0.05, 0.05, 0.06)),
    "spot": ((KEY,), 0.4, (0.05, 0.05, 0.06)),
    "no-specular": (EVERY_FORM, 0.0, (0.05, 0.05, 0.06)),
    "no-ambient": (EVERY_FORM, 0.4, (0.0, 0.0, 0.0)),
    "linked": ((SUN, point("/Linked", (0.0, -2.0, 2.0), light_link={"excludes": ["/Floor"]})),
               0.4, (0.05, 0.05, 0.06)),
    "everything": (EVERY_FORM, 0.4, (0.05, 0.05, 0.06)),
}  # fmt: skip
EXPECTED_NEEDS = {
    # name: (lights per form (directional, point, spot), specular, ambient, linked)
    "lambert-directional": ((2, 0, 0), False, False, False),
    "directional": ((2, 0, 0), True, True, False),
    "point": ((0, 1, 0), True, True, False),
    "spot": ((0, 0, 1), True, True, False),
    "no-specular": ((2, 1, 1), False, True, False),
    "no-ambient": ((2, 1, 1), True, False, False),
    "linked": ((1, 1, 0), True, True, True),
    "everything": ((2, 1, 1), True, True, False),
}


def case_scene(name: str, **kw: Any) -> RenderScene:
    lights, ks, ambient = CASES[name]
    return scene(lights, ks, ambient, **kw)


# --------------------------------------------------------------------------- the needs


@pytest.mark.parametrize("name", sorted(CASES))
def test_scene_needs_are_the_scene_facts(name: str) -> None:
    by_form, specular, ambient, linked = EXPECTED_NEEDS[name]
    for lobe in ("phong", "blinn"):
        needs = scene_needs(case_scene(name), lobe)
        assert needs == ShadingNeeds(lobe, by_form, specular, ambient, linked)
        assert needs.light_count == sum(by_form)
        assert needs.attenuation == (by_form[1] + by_form[2] > 0)
        assert needs.cone == (by_form[2] > 0)


def test_lights_that_light_nothing_are_not_counted() -> None:
    dead = [
        NormalizedLight("/Dome", 0, "DomeLight", "none", (1.0, 1.0, 1.0)),
        directional("/Black", (0.0, 0.0, 1.0), 0.0),
        NormalizedLight("/NoAxis", 0, "DistantLight", "directional", (1.0, 1.0, 1.0)),
        NormalizedLight("/Nowhere", 0, "SphereLight", "point", (1.0, 1.0, 1.0)),
        point("/Far", (math.inf, 0.0, 0.0)),
        spot("/Shut", (0.0, 0.0, 3.0), cone=0.0),
        NormalizedLight("/NaN", 0, "DistantLight", "directional", (math.nan, 0.0, 0.0),
                        direction=(0.0, 0.0, -1.0)),
    ]  # fmt: skip
    assert [light_form(light) for light in dead] == [None] * len(dead)
    alive = [spot("/Wide", (0.0, 0.0, 3.0), cone=200.0), SUN, BULB]
    assert [light_form(light) for light in alive] == ["spot", "directional", "point"]
    needs = shading_needs([*dead, *alive], [(1.0, 1.0, 1.0)], (0.0, 0.0, 0.0))
    assert needs.by_form == (1, 1, 1)
    # the previews draw exactly those, ordered by form (the shader's light table)
    drawn = drawable_lights([*dead, *alive])
    assert [lt.source.path for lt in drawn] == ["/Sun", "/Bulb", "/Wide"]
    assert [lt.kind for lt in drawn] == [KIND_DIRECTIONAL, KIND_POINT, KIND_SPOT]


def test_specular_needs_a_glossy_material_and_a_specular_light() -> None:
    glossy, matte = [(0.0, 0.2, 0.0)], [(0.0, 0.0, 0.0)]
    assert shading_needs([SUN], glossy, (0, 0, 0)).specular
    assert not shading_needs([SUN], matte, (0, 0, 0)).specular
    assert shading_needs([SUN], matte, (0, 0, 0), textured_ks=True).specular
    diffuse_only = NormalizedLight(
        "/Fill", 0, "DistantLight", "directional", (1.0, 1.0, 1.0),
        specular_scale=0.0, direction=(0.0, 0.0, -1.0),
    )  # fmt: skip
    assert not shading_needs([diffuse_only], glossy, (0, 0, 0)).specular
    assert not shading_needs([], glossy, (0, 0, 0)).specular
    # NaN k_s is "not 0": the general path's lobe (and its NaN guard) stays
    assert shading_needs([SUN], [(math.nan, 0.0, 0.0)], (0, 0, 0)).specular
    assert not shading_needs([SUN], matte, (math.nan, 0.0, 0.0)).ambient
    # a k_s texture on a material whose mean k_s is 0
    lookup = TextureLookup(node="/Looks/T/Spec", file="spec.png")
    textured = ShadingMaterial(
        "/T", (0.1,) * 3, (0.5,) * 3, (0.0,) * 3, 10.0, 40.0,
        textures=(TermTexture("ks", lookup),),
    )  # fmt: skip
    rs = scene([SUN])
    rs = RenderScene(rs.stage, rs.meshes, (textured, textured), rs.lights, (0, 0, 0),
                     rs.camera, 8, 8)  # fmt: skip
    assert scene_needs(rs).specular


def test_general_covers_everything_and_specialised_needs_only_themselves() -> None:
    general = ShadingNeeds.general("phong")
    assert general.by_form is None
    assert general.light_count is None
    assert general.forms == ("directional", "point", "spot")
    lambert = scene_needs(case_scene("lambert-directional"))
    assert lambert.forms == ("directional",)
    assert general.covers(lambert)
    assert not lambert.covers(general)
    assert not ShadingNeeds.general("blinn").covers(lambert)
    assert lambert.to_dict() == {
        "lobe": "phong",
        "lights": {"directional": 2, "point": 0, "spot": 0},
        "specular": False,
        "ambient": False,
        "linked": False,
    }


# --------------------------------------------------------------------------- the float64 model


def random_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points around the origin, normals in every direction (some degenerate), materials."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    normals = rng.normal(size=(n, 3))
    normals[:3] = 0.0
    normals[3] = np.nan
    x[4] = np.inf
    return x, normals, rng.uniform(0.0, 1.0, size=(n, 3))


def arrays(n: int, ks: float, colours: np.ndarray) -> MaterialArrays:
    rng = np.random.default_rng(7)
    return MaterialArrays(
        kd=colours, ks=ks * colours[:, ::-1], ka=0.5 * colours,
        p=rng.choice([0.0, 1.0, 40.0, 1e6], n), p_blinn=rng.uniform(0.0, 400.0, n),
        emission=0.01 * colours,
    )  # fmt: skip


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("lobe", ["phong", "blinn"])
@pytest.mark.parametrize("eye_is_direction", [False, True])
def test_specialised_model_is_the_general_model_bit_for_bit(
    name: str, lobe: model.Specular, eye_is_direction: bool
) -> None:
    lights, ks, ambient = CASES[name]
    n = 2000
    x, normals, colours = random_points(n, seed=len(name))
    mat = arrays(n, ks, colours)
    paths = np.array(["/Ball", "/Floor"], dtype=object)[np.arange(n) % 2]
    eye = np.array([0.6, -0.48, 0.64]) if eye_is_direction else np.array([1.5, -4.0, 3.0])
    kw: dict[str, Any] = {"specular": lobe, "eye_is_direction": eye_is_direction}
    needs = shading_needs(lights, mat.ks, ambient, lobe)
    assert needs.by_form == EXPECTED_NEEDS[name][0]
    specialised = shade(x, normals, eye, mat, lights, ambient, mesh_paths=paths, **kw)
    general = shade(x, normals, eye, mat, lights, ambient, mesh_paths=paths,
                    needs=ShadingNeeds.general(lobe), **kw)  # fmt: skip
    np.testing.assert_array_equal(specialised, general)
    assert np.all(np.isfinite(specialised))
    assert specialised[5:].max() > 0.0  # lit: the comparison is not of two black images


def test_the_parts_left_out_are_not_evaluated(monkeypatch: pytest.MonkeyPatch) -> None:
    """Spies on the lobe's energy factor, the distance and the cone: called by the general
    path, never by the specialised one on a Lambert-only directional scene."""
    calls: dict[str, int] = {"lobe": 0, "distance": 0, "cone": 0}

    def spy(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapped(*a: Any, **k: Any) -> Any:
            calls[name] += 1
            return fn(*a, **k)

        return wrapped

    monkeypatch.setattr(model, "specular_normalization", spy("lobe", model.specular_normalization))
    monkeypatch.setattr(model, "_positional", spy("distance", model._positional))
    monkeypatch.setitem(model._ARRIVALS, "spot", spy("cone", model._spot_arrival))
    n = 100
    x, normals, colours = random_points(n, seed=1)
    lights, ks, ambient = CASES["lambert-directional"]
    shade(x, normals, (0.0, 0.0, 5.0), arrays(n, ks, colours), lights, ambient)
    assert calls == {"lobe": 0, "distance": 0, "cone": 0}
    lights, ks, ambient = CASES["everything"]
    mat = arrays(n, ks, colours)
    shade(x, normals, (0.0, 0.0, 5.0), mat, lights, ambient)
    assert calls == {"lobe": 1, "distance": 2, "cone": 1}  # one chunk; the bulb and the key


def test_needs_that_leave_out_a_used_part_are_refused() -> None:
    n = 10
    x, normals, colours = random_points(n, seed=3)
    lights, ks, ambient = CASES["everything"]
    mat = arrays(n, ks, colours)
    lambert = scene_needs(case_scene("lambert-directional"))
    with pytest.raises(ValueError, match="leave out parts"):
        shade(x, normals, (0, 0, 5), mat, lights, ambient, needs=lambert)
    with pytest.raises(ValueError, match="leave out parts"):  # the lobe differs
        shade(x, normals, (0, 0, 5), mat, lights, ambient, needs=ShadingNeeds.general("blinn"))


def test_material_terms_the_needs_leave_out_are_not_gathered() -> None:
    red = ShadingMaterial("/Red", (0.1, 0.0, 0.0), (0.8, 0.0, 0.0), (0.5,) * 3, 20.0, 80.0,
                          emission=(0.0, 0.0, 0.25))  # fmt: skip
    grey = ShadingMaterial("/Grey", (0.2,) * 3, (0.4,) * 3, (0.25,) * 3, 5.0, 20.0)
    index = [1, 0, 1]
    kd = [(0.4, 0.4, 0.4), (0.8, 0.0, 0.0), (0.4, 0.4, 0.4)]
    emission = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.25), (0.0, 0.0, 0.0)]
    lambert = ShadingNeeds("phong", (1, 0, 0), specular=False, ambient=False, linked=False)
    terms = MaterialArrays.from_materials([red, grey], index, lambert)
    np.testing.assert_array_equal(terms.kd, kd)
    np.testing.assert_array_equal(terms.emission, emission)
    for left_out in (terms.ks, terms.ka):
        assert left_out.shape == (3, 3)
        assert not left_out.any()
        assert not left_out.flags.writeable
    assert terms.p.shape == terms.p_blinn.shape == (3,)
    assert not terms.p.any()
    assert not terms.p_blinn.any()
    blinn = ShadingNeeds("blinn", (0, 1, 0), specular=True, ambient=True, linked=False)
    terms = MaterialArrays.from_materials([red, grey], index, blinn)
    np.testing.assert_array_equal(terms.p_blinn, [20.0, 80.0, 20.0])
    assert not terms.p.any()
    np.testing.assert_array_equal(terms.ks, [(0.25,) * 3, (0.5,) * 3, (0.25,) * 3])
    np.testing.assert_array_equal(terms.ka, [(0.2,) * 3, (0.1, 0.0, 0.0), (0.2,) * 3])
    every = MaterialArrays.from_materials([red, grey], index)
    np.testing.assert_array_equal(every.p, [5.0, 20.0, 5.0])
    np.testing.assert_array_equal(every.p_blinn, [20.0, 80.0, 20.0])
    dark = ShadingNeeds("phong", (0, 0, 0), specular=False, ambient=True, linked=False)
    assert not MaterialArrays.from_materials([red, grey], index, dark).kd.any()


@pytest.mark.parametrize("name", ["lambert-directional", "no-specular", "linked", "everything"])
def test_flat_and_gouraud_colours_equal_the_general_ones(name: str) -> None:
    rs = case_scene(name)
    for lobe in ("phong", "blinn"):
        general = ShadingNeeds.general(lobe)
        for fn in (flat_colours, gouraud_colours):
            specialised = fn(rs, specular=lobe)
            np.testing.assert_array_equal(specialised, fn(rs, specular=lobe, needs=general))
            assert specialised.max() > 0.0


def test_flat_colours_read_the_scene_needs(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[ShadingNeeds | None] = []
    real = colours.shade

    def spy(*a: Any, **k: Any) -> Any:
        seen.append(k.get("needs"))
        return real(*a, **k)

    monkeypatch.setattr(colours, "shade", spy)
    rs = case_scene("lambert-directional")
    flat_colours(rs)
    assert seen == [scene_needs(rs)]


@pytest.mark.render
@pytest.mark.usefixtures("renderer")
@pytest.mark.parametrize("name", ["lambert-directional", "spot", "linked", "everything"])
def test_reference_equals_the_general_reference(name: str) -> None:
    from usdlight.render.reference import render_reference

    rs = case_scene(name, size=40)
    image, covered, _ = render_reference(rs)
    general, covered_g, _ = render_reference(rs, needs=ShadingNeeds.general())
    np.testing.assert_array_equal(covered, covered_g)
    np.testing.assert_array_equal(image, general)
    assert covered.sum() > 300
    assert image.max() > 0.0


# --------------------------------------------------------------------------- the shader text


def shader(name: str, lobe: model.Specular = "phong", count: int | None = None) -> str:
    rs = case_scene(name)
    needs = scene_needs(rs, lobe)
    n = len(drawable_lights(rs.lights)) if count is None else count
    return fragment_lighting(n, view_of(rs.camera), lobe, needs)[1]


def loops(body: str) -> list[tuple[int, int]]:
    return [
        (int(a), int(b)) for a, b in re.findall(r"for \(int i = (\d+); i < (\d+); \+\+i\)", body)
    ]


def test_general_shader_has_every_part() -> None:
    rs = case_scene("lambert-directional")
    body = fragment_lighting(2, view_of(rs.camera), "phong")[1]
    assert loops(body) == [(0, 2)]
    for part in ("kind", "inversesqrt", "pow(", "vec3 e =", "ulL[b + 19]", "att"):
        assert part in body, part


def test_lambert_directional_shader_has_only_the_diffuse_term() -> None:
    body = shader("lambert-directional")
    assert loops(body) == [(0, 2)]
    for part in ("kind", "inversesqrt", "pow(", "vec3 e =", "ulL[b + 19]", "att", "ulKs"):
        assert part not in body, part
    assert "ulCol += (nl) * vec3(ulL[b + 8], ulL[b + 9], ulL[b + 10]) * ulKd;" in body


def test_one_loop_per_form_over_exactly_its_lights() -> None:
    # EVERY_FORM drawn: 2 directional (rows 0-1), 1 point (row 2), 1 spot (row 3)
    body = shader("everything")
    assert loops(body) == [(0, 2), (2, 3), (3, 4)]
    directional_loop, point_loop, spot_loop = body.split("for (int i")[1:]
    assert "inversesqrt" not in directional_loop
    assert "att" not in directional_loop
    assert "inversesqrt" in point_loop
    assert "cd" not in point_loop
    assert "clamp(dot(-l, axis)" in spot_loop
    assert "kind" not in body
    assert body.count("pow(sb, ulP)") == 3
    assert "ulL[b + 19]" not in body  # no light links


def test_shader_parts_follow_the_needs() -> None:
    assert "pow(" not in shader("no-specular").replace("pow(cd, ex)", "")
    assert "vec3 e =" not in shader("no-specular")
    assert "vec3 h = l + e;" in shader("no-ambient", "blinn")
    assert shader("linked").count("ulL[b + 19]") == 2  # each form's loop tests its rows
    assert loops(shader("spot")) == [(0, 1)]
    assert loops(shader("point")) == [(0, 1)]


def test_shader_drawn_in_passes_keeps_one_loop_with_the_row_test() -> None:
    # more lights than one pass (count < the scene's lights): rows of any form, padding off
    body = shader("everything", count=3)
    assert loops(body) == [(0, 3)]
    assert "kind" in body
    assert "ulL[b + 19]" in body
    single_form = shader("directional", count=1)
    assert loops(single_form) == [(0, 1)]
    assert "kind" not in single_form
    assert "ulL[b + 19]" in single_form


def test_textured_base_leaves_the_ambient_out_when_it_is_zero() -> None:
    lobe: model.Specular = "phong"
    for ambient, expected in (((0.0, 0.0, 0.0), "vec3 ulBase = vec3(0.01, 0.0, 0.0);"),
                              ((0.5, 0.5, 0.5), "* ulKa;")):  # fmt: skip
        rs = scene([SUN], ambient=ambient)
        material = ShadingMaterial("/T", (0.2,) * 3, (0.4,) * 3, (0.0,) * 3, 1.0, 1.0,
                                   emission=(0.01, 0.0, 0.0))  # fmt: skip
        cache = TextureCache(rs.rendering_space)
        terms = textured_terms(
            material, rs.meshes[0], np.arange(2), cache, rs, lobe, True, True, []
        )
        assert expected in terms.prologue


# --------------------------------------------------------------------------- the shader drawn


@pytest.fixture
def shader_needs(monkeypatch: pytest.MonkeyPatch) -> Callable[[ShadingNeeds], None]:
    """Which needs the renderer's Phong shader is generated with (the renderer's own
    `fragment_lighting` call replaced, whatever it passes)."""

    def use(needs: ShadingNeeds) -> None:
        def generate(count: int, view: Any, lobe: Any, *_: Any, **__: Any) -> tuple[str, str]:
            return fragment_lighting(count, view, lobe, needs)

        monkeypatch.setattr(renderer_module, "fragment_lighting", generate)

    return use


@pytest.mark.render
@pytest.mark.parametrize("name", sorted(CASES))
def test_specialised_shader_draws_the_general_shaders_pixels(
    name: str, renderer: Any, shader_needs: Callable[[ShadingNeeds], None]
) -> None:
    for lobe, orthographic in (("phong", False), ("blinn", True)):
        rs = case_scene(name, orthographic=orthographic)
        images = []
        for needs in (scene_needs(rs, lobe), ShadingNeeds.general(lobe)):
            shader_needs(needs)
            image, covered, info = renderer.render(
                rs, "phong", specular=lobe, phong_route="shader", float_output=True
            )
            assert info["route"] == "phong-shader"
            images.append((image, covered))
        (spec, spec_cov), (gen, gen_cov) = images
        np.testing.assert_array_equal(spec_cov, gen_cov)
        # observed: bit-identical float32 framebuffers (llvmpipe), so no bound is needed
        np.testing.assert_array_equal(spec, gen)
        assert spec_cov.sum() > 500
        assert spec.max() > 0.05


@pytest.mark.render
def test_the_renderer_generates_its_shader_for_the_scene_needs(
    renderer: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[Any] = []
    real = renderer_module.fragment_lighting

    def spy(*a: Any, **k: Any) -> tuple[str, str]:
        seen.append(a[3] if len(a) > 3 else k.get("needs"))
        return real(*a, **k)

    monkeypatch.setattr(renderer_module, "fragment_lighting", spy)
    rs = case_scene("lambert-directional")
    renderer.render(rs, "phong", phong_route="shader")
    assert seen == [scene_needs(rs)]
