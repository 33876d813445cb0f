"""MODEL.md §4 by hand: UsdPreviewSurface, MaterialX and the fallbacks as k_a, k_d, k_s, p.

Every expected value below is worked from the formulas of MODEL.md §4 on paper (the working
is in the comments), never taken from the code's own output.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from usdlight.scene.materials import (
    MAX_BLINN_EXPONENT,
    MaterialEnv,
    MaterialNormalization,
    PreviewInputs,
    TextureSample,
    blinn_exponent,
    fresnel_f0,
    normalize_material,
    preview_to_phong,
)
from usdlight.scene.model import PrimvarMean, Scene

APPROX = 1e-12
"""Float64 arithmetic on a handful of operations: agreement to 1e-12 relative."""
FLOAT32 = 1e-6
"""Values authored as float in usda pass through float32 (7 significant digits)."""


def identity(rgb: tuple[float, float, float], space: str) -> tuple[float, float, float]:
    return rgb


def no_texture(path: str, space: str) -> TextureSample | str:
    return f"cannot read texture {path}"


def env(
    read: Callable[[str, str], TextureSample | str] = no_texture,
    primvars: dict[str, PrimvarMean] | None = None,
) -> MaterialEnv:
    table = primvars or {}
    return MaterialEnv(read, identity, "lin_rec709_scene", table.get)


def material_text(body: str, shader_id: str = "UsdPreviewSurface", extra: str = "") -> str:
    context = "mtlx:" if shader_id.startswith("ND_") else ""
    output = "out" if shader_id.startswith("ND_") else "surface"
    return f"""#usda 1.0
def Material "M"
{{
    token outputs:{context}surface.connect = </M/S.outputs:{output}>
    def Shader "S"
    {{
        uniform token info:id = "{shader_id}"
{body}
        token outputs:{output}
    }}
{extra}
}}
"""


def normalize(
    make_scene: Callable[..., Scene], text: str, environment: MaterialEnv | None = None
) -> MaterialNormalization:
    scene = make_scene(text)
    (raw,) = scene.materials
    return normalize_material(raw, environment or env())


# --- the pure formulas -------------------------------------------------------------------


def test_fresnel_f0_by_hand() -> None:
    assert fresnel_f0(1.5) == pytest.approx(0.04, rel=APPROX)  # (0.5/2.5)^2
    assert fresnel_f0(1.0) == 0.0
    assert fresnel_f0(2.0) == pytest.approx(1 / 9, rel=APPROX)  # (1/3)^2
    assert fresnel_f0(0.5) == pytest.approx(1 / 9, rel=APPROX)  # (-0.5/1.5)^2: f0(n) = f0(1/n)
    huge = fresnel_f0(1e12)
    assert math.isfinite(huge)
    assert 0.999 < huge < 1.0


@pytest.mark.parametrize(
    ("roughness", "p_blinn"),
    [
        (0.5, 30.0),  # a = 0.25, a^2 = 0.0625, 2/0.0625 - 2 = 30
        (0.2, 1248.0),  # a = 0.04, a^2 = 0.0016, 2/0.0016 - 2 = 1248
        (1.0, 0.0),  # a = 1: 2 - 2 = 0 exactly
        (0.0, MAX_BLINN_EXPONENT),  # clamped to 0.001: 2/1e-12 - 2 = 2e12, capped at 1e6
        (0.001, MAX_BLINN_EXPONENT),
        (0.1, 19998.0),  # a = 0.01, a^2 = 1e-4, 2e4 - 2
    ],
)
def test_blinn_exponent_by_hand(roughness: float, p_blinn: float) -> None:
    assert blinn_exponent(roughness) == pytest.approx(p_blinn, rel=1e-9)


def test_roughness_extremes_stay_finite() -> None:
    assert blinn_exponent(-5.0) == MAX_BLINN_EXPONENT
    assert blinn_exponent(7.0) == 0.0
    terms = preview_to_phong(PreviewInputs(roughness=0.0))
    assert terms.p_blinn == MAX_BLINN_EXPONENT
    assert terms.p == MAX_BLINN_EXPONENT / 4


def test_default_preview_surface() -> None:
    # diffuse 0.18, metallic 0, ior 1.5 -> F0 = 0.04; kd = 0.18 * 0.96 = 0.1728; ks = 0.04
    t = preview_to_phong(PreviewInputs())
    assert t.kd == pytest.approx((0.1728,) * 3, rel=APPROX)
    assert t.ka == t.kd
    assert t.ks == pytest.approx((0.04,) * 3, rel=APPROX)
    assert (t.p_blinn, t.p) == pytest.approx((30.0, 7.5), rel=APPROX)
    assert t.emission == (0.0, 0.0, 0.0)
    assert t.opacity == 1.0


def test_metallic_one_is_all_specular() -> None:
    t = preview_to_phong(PreviewInputs(diffuse_color=(0.9, 0.6, 0.2), metallic=1.0))
    assert t.kd == (0.0, 0.0, 0.0)
    assert t.ks == pytest.approx((0.9, 0.6, 0.2), rel=APPROX)  # F0 = diffuseColor


def test_half_metallic_by_hand() -> None:
    # F0 = 0.04 + (d - 0.04) * 0.5 = (0.52, 0.02, 0.02)
    # kd = d * (1 - 0.5) * (1 - F0) = (1 * 0.5 * 0.48, 0, 0) = (0.24, 0, 0)
    t = preview_to_phong(PreviewInputs(diffuse_color=(1.0, 0.0, 0.0), metallic=0.5))
    assert t.ks == pytest.approx((0.52, 0.02, 0.02), rel=APPROX)
    assert t.kd == pytest.approx((0.24, 0.0, 0.0), rel=APPROX)


def test_ior_one_has_no_specular() -> None:
    t = preview_to_phong(PreviewInputs(diffuse_color=(0.5, 0.4, 0.3), ior=1.0))
    assert t.ks == (0.0, 0.0, 0.0)
    assert t.kd == pytest.approx((0.5, 0.4, 0.3), rel=APPROX)


def test_specular_workflow_by_hand() -> None:
    # F0 = specularColor, metallic ignored; kd = 0.5 * (1 - F0); occlusion 0.5 scales both
    t = preview_to_phong(
        PreviewInputs(
            diffuse_color=(0.5, 0.5, 0.5),
            use_specular_workflow=True,
            specular_color=(0.2, 0.3, 0.4),
            metallic=1.0,
            occlusion=0.5,
        )
    )
    assert t.ks == pytest.approx((0.1, 0.15, 0.2), rel=APPROX)
    assert t.kd == pytest.approx((0.2, 0.175, 0.15), rel=APPROX)  # 0.5 * 0.8 * 0.5, ...


# --- networks read from usda ---------------------------------------------------------------


def test_authored_preview_surface(make_scene) -> None:
    m = normalize(
        make_scene,
        material_text(
            "        color3f inputs:diffuseColor = (0.5, 0, 0)\n"
            "        float inputs:roughness = 0.5\n"
            "        color3f inputs:emissiveColor = (2, 1, 0)\n"
            "        float inputs:opacity = 0.25\n"
        ),
    )
    mat = m.material
    assert mat.source == "UsdPreviewSurface"
    assert mat.workflow == "metallic"
    assert mat.kd == pytest.approx((0.48, 0.0, 0.0), rel=FLOAT32)  # 0.5 * 0.96
    assert mat.ks == pytest.approx((0.04,) * 3, rel=FLOAT32)
    assert (mat.p, mat.p_blinn) == pytest.approx((7.5, 30.0), rel=FLOAT32)
    assert mat.emission == pytest.approx((2.0, 1.0, 0.0))
    assert mat.opacity == 0.25
    assert m.problems == ()
    assert mat.approximations == ()


@pytest.mark.parametrize(
    ("line", "name", "used"),
    [
        ("float inputs:roughness = 2", "roughness", (1.0,)),
        ("float inputs:metallic = -1", "metallic", (0.0,)),
        ("float inputs:opacity = 1.5", "opacity", (1.0,)),
        ("color3f inputs:diffuseColor = (1.2, -0.1, 0.5)", "diffuseColor", (1.0, 0.0, 0.5)),
        ("float inputs:ior = 0", "ior", (1.5,)),  # ior must be > 0: the fallback
        ("float inputs:ior = -1", "ior", (1.5,)),  # (n-1)/(n+1) divides by zero here
    ],
)
def test_out_of_range_inputs_are_clamped_and_reported(
    make_scene, line: str, name: str, used: tuple[float, ...]
) -> None:
    m = normalize(make_scene, material_text(f"        {line}\n"))
    (problem,) = m.problems
    assert (problem.input, problem.nonfinite) == (name, False)
    assert problem.used == pytest.approx(used, rel=FLOAT32)
    assert all(math.isfinite(v) for v in (*m.material.kd, *m.material.ks, m.material.p))


def test_nan_roughness_uses_the_fallback(make_scene) -> None:
    m = normalize(make_scene, material_text("        float inputs:roughness = nan\n"))
    (problem,) = m.problems
    assert problem.nonfinite
    assert problem.used == (0.5,)
    assert m.material.p_blinn == pytest.approx(30.0)  # roughness 0.5


def test_huge_and_below_one_ior(make_scene) -> None:
    huge = normalize(make_scene, material_text("        float inputs:ior = 1e30\n"))
    assert huge.problems == ()
    assert 0.999 < huge.material.ks[0] <= 1.0  # F0 -> 1 (exactly 1 in float64 at 1e30)
    assert 0.0 <= huge.material.kd[0] < 1e-3
    low = normalize(make_scene, material_text("        float inputs:ior = 0.5\n"))
    assert low.problems == ()
    assert low.material.ks[0] == pytest.approx(1 / 9, rel=FLOAT32)


def test_roughness_one_has_no_exponent(make_scene) -> None:
    m = normalize(make_scene, material_text("        float inputs:roughness = 1\n"))
    assert (m.material.p, m.material.p_blinn) == (0.0, 0.0)


def test_texture_mean_with_scale_and_bias(make_scene) -> None:
    def read(path: str, space: str) -> TextureSample:
        assert space == "sRGB"
        return TextureSample((0.5, 0.25, 1.0), None, 16, 8, "uint8", "srgb_rec709_scene")

    extra = """    def Shader "T"
    {
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @/abs/tex.png@
        token inputs:sourceColorSpace = "sRGB"
        float4 inputs:scale = (0.5, 0.5, 0.5, 1)
        float4 inputs:bias = (0.1, 0.1, 0, 0)
        float3 outputs:rgb
        float outputs:a
    }
"""
    text = material_text(
        "        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n"
        "        float inputs:opacity.connect = </M/T.outputs:a>\n",
        extra=extra,
    )
    scene = make_scene(text)
    (raw,) = scene.materials
    # the stage is anonymous, so the asset does not resolve: pretend it did
    node = raw.nodes["/M/T"]
    from dataclasses import replace

    from usdlight.scene.model import AssetValue

    file_input = replace(node.inputs["file"], value=AssetValue("/abs/tex.png", "/abs/tex.png"))
    nodes = dict(raw.nodes)
    nodes["/M/T"] = replace(node, inputs={**node.inputs, "file": file_input})
    m = normalize_material(replace(raw, nodes=nodes), env(read))
    # diffuse = mean * scale + bias = (0.35, 0.225, 0.5); kd = diffuse * 0.96
    assert m.material.kd == pytest.approx((0.336, 0.216, 0.48), rel=FLOAT32)
    assert m.material.opacity == 1.0  # no alpha channel: alpha 1, scale 1, bias 0
    (use,) = m.textures
    assert use.status == "read"
    assert set(use.feeds) == {"diffuseColor", "opacity"}
    assert any("read as its mean" in a for a in m.material.approximations)


def test_unreadable_texture_uses_fallback_without_scale_and_bias(make_scene) -> None:
    extra = """    def Shader "T"
    {
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @missing.png@
        float4 inputs:fallback = (0.2, 0.4, 0.6, 1)
        float4 inputs:scale = (2, 2, 2, 1)
        float3 outputs:rgb
    }
"""
    text = material_text(
        "        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n", extra=extra
    )
    m = normalize(make_scene, text)
    (use,) = m.textures
    assert use.status == "unresolved"
    assert m.material.kd == pytest.approx((0.2 * 0.96, 0.4 * 0.96, 0.6 * 0.96), rel=FLOAT32)


def test_primvar_reader_uses_the_mean(make_scene) -> None:
    extra = """    def Shader "P"
    {
        uniform token info:id = "UsdPrimvarReader_float3"
        string inputs:varname = "tint"
        float3 inputs:fallback = (1, 0, 1)
        float3 outputs:result
    }
"""
    text = material_text(
        "        color3f inputs:diffuseColor.connect = </M/P.outputs:result>\n", extra=extra
    )
    found = normalize(make_scene, text, env(primvars={"tint": PrimvarMean("tint", (0.5,) * 3, 4)}))
    assert found.material.kd == pytest.approx((0.48,) * 3, rel=APPROX)
    missing = normalize(make_scene, text)
    assert missing.material.kd == pytest.approx((0.96, 0.0, 0.96), rel=APPROX)  # fallback
    assert any("not found" in a for a in missing.material.approximations)


def test_connections_through_node_graph_and_interface(make_scene) -> None:
    text = """#usda 1.0
def Material "M"
{
    color3f inputs:tint = (0.25, 0.5, 0.75)
    token outputs:surface.connect = </M/S.outputs:surface>
    def Shader "S"
    {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor.connect = </M/G.outputs:colour>
        token outputs:surface
    }
    def NodeGraph "G"
    {
        color3f inputs:c.connect = </M.inputs:tint>
        color3f outputs:colour.connect = </M/G.inputs:c>
    }
}
"""
    m = normalize(make_scene, text)
    assert m.material.kd == pytest.approx((0.24, 0.48, 0.72), rel=FLOAT32)


def test_colour_space_conversion_of_constants(make_scene) -> None:
    calls: list[str] = []

    def convert(rgb: tuple[float, float, float], space: str) -> tuple[float, float, float]:
        calls.append(space)
        return (rgb[0] * 0.5, rgb[1] * 0.5, rgb[2] * 0.5)

    text = material_text(
        '        color3f inputs:diffuseColor = (0.8, 0.8, 0.8) (colorSpace = "lin_ap1_scene")\n'
    )
    scene = make_scene(text)
    m = normalize_material(scene.materials[0], MaterialEnv(no_texture, convert))
    assert calls == ["lin_ap1_scene"]
    assert m.material.kd == pytest.approx((0.4 * 0.96,) * 3, rel=FLOAT32)


def test_out_of_gamut_after_conversion_is_not_an_authoring_error(make_scene) -> None:
    def convert(rgb: tuple[float, float, float], space: str) -> tuple[float, float, float]:
        return (1.7, -0.13, -0.02)  # ACEScg red in Rec.709

    text = material_text(
        '        color3f inputs:diffuseColor = (1, 0, 0) (colorSpace = "lin_ap1_scene")\n'
    )
    m = normalize_material(make_scene(text).materials[0], MaterialEnv(no_texture, convert))
    assert m.problems == ()
    assert m.material.kd == pytest.approx((0.96, 0.0, 0.0), rel=APPROX)  # clamped to gamut
    assert any("gamut" in a for a in m.material.approximations)


def test_standard_surface_defaults(make_scene) -> None:
    # base 1 * base_color 0.8 -> diffuse 0.8, kd = 0.768; roughness 0.2 -> p_blinn 1248
    m = normalize(make_scene, material_text("", "ND_standard_surface_surfaceshader"))
    assert m.material.source == "MaterialX"
    assert m.material.render_context == "mtlx"
    assert m.material.kd == pytest.approx((0.768,) * 3, rel=APPROX)
    assert m.material.ks == pytest.approx((0.04,) * 3, rel=APPROX)
    assert m.material.p_blinn == pytest.approx(1248.0, rel=1e-9)


def test_standard_surface_coat_tints_the_base(make_scene) -> None:
    body = (
        "        float inputs:coat = 1\n"
        "        color3f inputs:coat_color = (0.5, 0.5, 0.5)\n"
        "        float inputs:metalness = 1\n"
        "        float inputs:emission = 2\n"
        "        color3f inputs:emission_color = (1, 0.5, 0)\n"
    )
    m = normalize(make_scene, material_text(body, "ND_standard_surface_surfaceshader"))
    # diffuse = 0.8 * 1 * mix(1, 0.5, 1) = 0.4; metalness 1 -> ks = F0 = 0.4, kd = 0
    assert m.material.ks == pytest.approx((0.4,) * 3, rel=APPROX)
    assert m.material.kd == (0.0, 0.0, 0.0)
    assert m.material.emission == pytest.approx((2.0, 1.0, 0.0), rel=APPROX)
    assert any("coat" in a for a in m.material.approximations)


def test_open_pbr_defaults(make_scene) -> None:
    # base 0.8, roughness 0.3: a = 0.09, a^2 = 0.0081, p_blinn = 2/0.0081 - 2
    m = normalize(make_scene, material_text("", "ND_open_pbr_surface_surfaceshader"))
    assert m.material.kd == pytest.approx((0.768,) * 3, rel=APPROX)
    assert m.material.p_blinn == pytest.approx(2 / 0.0081 - 2, rel=1e-9)


def test_mtlx_preview_surface_node(make_scene) -> None:
    body = "        color3f inputs:diffuseColor = (0.5, 0, 0)\n"
    m = normalize(make_scene, material_text(body, "ND_UsdPreviewSurface_surfaceshader"))
    assert m.material.kd == pytest.approx((0.48, 0.0, 0.0), rel=FLOAT32)


def test_unknown_shader_is_unsupported(make_scene) -> None:
    text = """#usda 1.0
def Material "M"
{
    token outputs:arnold:surface.connect = </M/S.outputs:out>
    def Shader "S"
    {
        uniform token info:id = "arnold:standard_surface"
        token outputs:out
    }
}
"""
    m = normalize(make_scene, text)
    assert not m.usable
    assert m.material.source == "unsupported"
    assert [(u.context, u.shader_id) for u in m.unsupported] == [
        ("arnold", "arnold:standard_surface")
    ]
    assert m.material.kd == (0.18, 0.18, 0.18)
    assert m.material.ks == (0.0, 0.0, 0.0)


def test_unconnected_surface(make_scene) -> None:
    m = normalize(make_scene, '#usda 1.0\ndef Material "M"\n{\n}\n')
    assert m.unconnected
    assert not m.usable
    assert m.unsupported == ()


def test_maya_phong_is_the_lecture_model(make_scene) -> None:
    # Maya defaults: color 0.5, diffuse 0.8 -> kd 0.4; cosinePower is the Phong exponent itself
    body = (
        "        float inputs:cosinePower = 35\n        color3f inputs:specularColor = (1, 0, 1)\n"
    )
    m = normalize(make_scene, material_text(body, "MayaND_phong_surfaceshader"))
    assert m.material.kd == pytest.approx((0.4,) * 3, rel=APPROX)
    assert m.material.ks == (1.0, 0.0, 1.0)  # no Fresnel: Maya's specular colour as is
    assert (m.material.p, m.material.p_blinn) == (35.0, 140.0)


def test_maya_lambert_and_blinn(make_scene) -> None:
    lambert = normalize(make_scene, material_text("", "MayaND_lambert_surfaceshader"))
    assert lambert.material.ks == (0.0, 0.0, 0.0)
    assert lambert.material.p == 0.0
    body = "        color3f inputs:transparency = (0.5, 0.5, 0.5)\n"
    blinn = normalize(make_scene, material_text(body, "MayaND_blinn_surfaceshader"))
    # eccentricity 0.3: 4 (1 - 0.09) / 0.09 = 40.444...
    assert blinn.material.p_blinn == pytest.approx(4 * 0.91 / 0.09, rel=1e-12)
    assert blinn.material.ks == (0.5, 0.5, 0.5)
    assert blinn.material.opacity == 0.5
