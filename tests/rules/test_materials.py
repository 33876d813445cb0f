"""MAT2xx rules and binding resolution, on small stages written for each case."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from conftest import validate

from usdlight.engine import lint_file
from usdlight.scene.normalize import normalized_materials
from usdlight.scene.serialize import scene_to_dict

META = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n    defaultPrim = "W"\n)\n'


def _look(name: str, colour: str) -> str:
    return f"""    def Material "{name}"
    {{
        token outputs:surface.connect = </Looks/{name}/S.outputs:surface>
        def Shader "S"
        {{
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor = {colour}
            token outputs:surface
        }}
    }}
"""


LOOKS = (
    '\ndef Scope "Looks"\n{\n'
    + _look("A", "(1, 0, 0)")
    + _look("B", "(0, 1, 0)")
    + _look("C", "(0, 0, 1)")
    + "}\n"
)

QUAD = """        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
"""


def codes(result) -> list[tuple[str, str | None]]:
    return sorted((f.code, f.location.prim) for f in result.findings if f.code.startswith("MAT"))


def mesh(name: str, body: str = "", api: bool = True) -> str:
    schemas = '(\n        prepend apiSchemas = ["MaterialBindingAPI"]\n    )\n' if api else ""
    return f'    def Mesh "{name}" {schemas}    {{\n{QUAD}{body}    }}\n'


def world(children: str, body: str = "", schemas: str = '"MaterialBindingAPI"') -> str:
    api = f"(\n    prepend apiSchemas = [{schemas}]\n)\n" if schemas else ""
    head = f'{META}def Xform "W" {api}'
    return f"{head}{{\n{body}{children}}}\n{LOOKS}"


def bound(make_scene, text: str) -> dict[str, str | None]:
    shading = normalized_materials(make_scene(text))
    return {m.path: m.material for m in shading.meshes}


def test_preview_purpose_wins_over_all_purpose(make_scene) -> None:
    text = world(
        mesh(
            "M",
            "        rel material:binding = </Looks/A>\n"
            "        rel material:binding:preview = </Looks/B>\n",
        )
    )
    assert bound(make_scene, text) == {"/W/M": "/Looks/B"}


def test_full_purpose_is_not_the_preview(make_scene) -> None:
    text = world(
        mesh(
            "M",
            "        rel material:binding = </Looks/A>\n"
            "        rel material:binding:full = </Looks/B>\n",
        )
    )
    assert bound(make_scene, text) == {"/W/M": "/Looks/A"}


def test_ancestor_binding_is_inherited(make_scene) -> None:
    text = world(mesh("M"), body="    rel material:binding = </Looks/A>\n")
    assert bound(make_scene, text) == {"/W/M": "/Looks/A"}


def test_collection_binding(make_scene) -> None:
    text = world(
        mesh("M") + mesh("N"),
        body=(
            "    rel collection:sel:includes = </W/N>\n"
            "    rel material:binding:collection:Sel = [</W.collection:sel>, </Looks/C>]\n"
        ),
        schemas='"MaterialBindingAPI", "CollectionAPI:sel"',
    )
    assert bound(make_scene, text) == {"/W/M": None, "/W/N": "/Looks/C"}
    (n,) = [m for m in normalized_materials(make_scene(text)).meshes if m.path == "/W/N"]
    assert n.binding is not None
    assert n.binding.via == "collection"


def test_descendant_binding_is_stronger_by_default(make_scene) -> None:
    text = world(
        mesh("M", "        rel material:binding = </Looks/B>\n"),
        body="    rel material:binding = </Looks/A>\n",
    )
    assert bound(make_scene, text) == {"/W/M": "/Looks/B"}


def test_stronger_than_descendants_wins(make_scene) -> None:
    text = world(
        mesh("M", "        rel material:binding = </Looks/B>\n"),
        body=(
            "    rel material:binding = </Looks/A> (\n"
            '        bindMaterialAs = "strongerThanDescendants"\n'
            "    )\n"
        ),
    )
    assert bound(make_scene, text) == {"/W/M": "/Looks/A"}
    (m,) = normalized_materials(make_scene(text)).meshes
    assert m.binding is not None
    assert m.binding.strength == "strongerThanDescendants"


SUBSETS = """        def GeomSubset "Left" (
            prepend apiSchemas = ["MaterialBindingAPI"]
        )
        {{
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices = [0]
            rel material:binding = </Looks/B>
        }}
        def GeomSubset "Right" (
            prepend apiSchemas = ["MaterialBindingAPI"]
        )
        {{
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices = [{right}]
            rel material:binding = </Looks/C>
        }}
"""


def test_subsets_covering_every_face(make_scene, lint_text) -> None:
    text = world(mesh("M", SUBSETS.format(right="1")), schemas="")
    doc = scene_to_dict(make_scene(text))
    validate(doc, "scene")
    (m,) = doc["meshes"]
    assert m["material"] is None
    assert "uncovered_faces" not in m
    assert m["subsets"] == [
        {"path": "/W/M/Left", "material": "/Looks/B"},
        {"path": "/W/M/Right", "material": "/Looks/C"},
    ]
    assert [x["path"] for x in doc["materials"]] == ["/Looks/B", "/Looks/C"]
    assert codes(lint_text(text)) == []


def test_subsets_leaving_faces_uncovered(make_scene, lint_text) -> None:
    # nonOverlapping: subsets may leave faces out (OpenUSD's validator wants the type said)
    family = '        uniform token subsetFamily:materialBind:familyType = "nonOverlapping"\n'
    text = world(mesh("M", family + SUBSETS.format(right="")), schemas="")
    doc = scene_to_dict(make_scene(text))
    (m,) = doc["meshes"]
    assert m["uncovered_faces"] == 1
    fallback = next(x for x in doc["materials"] if x["path"] == "/W/M")
    assert fallback["source"] == "fallback"
    (finding,) = lint_text(text).findings
    assert (finding.code, finding.data["faces"], finding.data["total_faces"]) == ("MAT201", 1, 2)
    assert "1 of 2 faces" in finding.message


def test_binding_without_api_resolves_and_is_reported(make_scene, lint_text) -> None:
    text = world(mesh("M", "        rel material:binding = </Looks/A>\n", api=False), schemas="")
    assert bound(make_scene, text) == {"/W/M": "/Looks/A"}
    assert codes(lint_text(text)) == [("MAT209", "/W/M")]


def test_unresolved_binding(make_scene, lint_text) -> None:
    text = world(mesh("M", "        rel material:binding = </Looks/Gone>\n"), schemas="")
    doc = scene_to_dict(make_scene(text))
    (m,) = doc["meshes"]
    assert m["material"] is None
    assert m["bound_material"] is None
    assert codes(lint_text(text)) == [("MAT208", "/W/M")]


def test_binding_to_a_non_material(lint_text) -> None:
    text = world(mesh("M", "        rel material:binding = </W>\n"), schemas="")
    (finding,) = lint_text(text).findings
    assert finding.code == "MAT208"
    assert "/W" in finding.message


def test_display_color_fallback(make_scene, lint_text) -> None:
    body = "        color3f[] primvars:displayColor = [(0.2, 0.4, 0.6)]\n"
    text = world(mesh("M", body, api=False), schemas="")
    doc = scene_to_dict(make_scene(text))
    (entry,) = doc["materials"]
    assert entry["path"] == "/W/M"
    assert entry["source"] == "displayColor"
    assert entry["kd"] == pytest.approx([0.2, 0.4, 0.6], rel=1e-6)
    assert entry["ka"] == entry["kd"]
    assert entry["ks"] == [0, 0, 0]
    assert (entry["p"], entry["p_blinn"], entry["opacity"]) == (0, 0, 1)
    assert codes(lint_text(text)) == []


def test_display_color_mean_of_many(make_scene) -> None:
    body = (
        "        color3f[] primvars:displayColor = [(1, 0, 0), (0, 0, 1)] (\n"
        '            interpolation = "uniform"\n        )\n'
        "        float[] primvars:displayOpacity = [0.5]\n"
    )
    doc = scene_to_dict(make_scene(world(mesh("M", body, api=False), schemas="")))
    (entry,) = doc["materials"]
    assert entry["kd"] == pytest.approx([0.5, 0.0, 0.5])
    assert entry["opacity"] == 0.5
    assert any("mean of 2" in a for a in entry["approximations"])


def test_no_material_at_all(make_scene, lint_text) -> None:
    text = world(mesh("M", api=False), schemas="")
    (entry,) = scene_to_dict(make_scene(text))["materials"]
    assert entry["source"] == "fallback"
    assert entry["kd"] == [0.18, 0.18, 0.18]
    assert codes(lint_text(text)) == [("MAT201", "/W/M")]


def test_unsupported_shader_falls_back_to_display_color(make_scene, lint_text) -> None:
    looks = """
def Material "Arnold"
{
    token outputs:arnold:surface.connect = </Arnold/S.outputs:out>
    def Shader "S"
    {
        uniform token info:id = "arnold:standard_surface"
        token outputs:out
    }
}
"""
    body = (
        "        rel material:binding = </Arnold>\n"
        "        color3f[] primvars:displayColor = [(0.1, 0.2, 0.3)]\n"
    )
    text = world(mesh("M", body), schemas="") + looks
    doc = scene_to_dict(make_scene(text))
    (m,) = doc["meshes"]
    assert m["material"] is None
    assert m["bound_material"] == "/Arnold"
    by_path = {x["path"]: x for x in doc["materials"]}
    assert by_path["/Arnold"]["source"] == "unsupported"
    assert by_path["/W/M"]["source"] == "displayColor"
    assert codes(lint_text(text)) == [("MAT202", "/Arnold/S")]


def test_nan_input_is_an_error(lint_text) -> None:
    text = world(mesh("M", "        rel material:binding = </Looks/N>\n"), schemas="") + (
        'def Material "Looks_N"\n{\n}\n'
    )
    text = text.replace("</Looks/N>", "</N>") + (
        'def Material "N"\n{\n    token outputs:surface.connect = </N/S.outputs:surface>\n'
        '    def Shader "S"\n    {\n        uniform token info:id = "UsdPreviewSurface"\n'
        "        float inputs:metallic = nan\n        token outputs:surface\n    }\n}\n"
    )
    found = [f for f in lint_text(text).findings if f.code == "MAT204"]
    assert [(f.severity.value, f.location.property) for f in found] == [
        ("error", "inputs:metallic")
    ]


def test_normal_map_raw_is_fine_and_srgb_is_not(tmp_path: Path) -> None:
    (tmp_path / "n.png").write_bytes(b"")  # exists but unreadable: MAT203, judged by token
    template = (
        world(mesh("M", "        rel material:binding = </Bump>\n"), schemas="")
        + """
def Material "Bump"
{
    token outputs:surface.connect = </Bump/S.outputs:surface>
    def Shader "S"
    {
        uniform token info:id = "UsdPreviewSurface"
        normal3f inputs:normal.connect = </Bump/T.outputs:rgb>
        token outputs:surface
    }
    def Shader "T"
    {
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @./n.png@
        token inputs:sourceColorSpace = "SPACE"
        float3 outputs:rgb
    }
}
"""
    )
    results = {}
    for space in ("raw", "sRGB"):
        stage = tmp_path / f"{space}.usda"
        stage.write_text(template.replace("SPACE", space))
        results[space] = codes(lint_file(str(stage)))
    assert ("MAT207", "/Bump/T") not in results["raw"]
    assert ("MAT207", "/Bump/T") in results["sRGB"]
    assert ("MAT203", "/Bump/T") in results["raw"]


def _write_image(path: Path, pixels: Any, fmt: str) -> None:
    import OpenImageIO as oiio

    h, w, c = pixels.shape
    out = oiio.ImageOutput.create(str(path))
    assert out is not None
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # store colour and alpha as given
    assert out.open(str(path), spec)
    assert out.write_image(pixels)
    out.close()


TEXTURED = """#usda 1.0
(
    upAxis = "Y"
    metersPerUnit = 1
)
def Mesh "M" (
    prepend apiSchemas = ["MaterialBindingAPI"]
)
{
QUAD    rel material:binding = </T>
}
def Material "T"
{
    token outputs:surface.connect = </T/S.outputs:surface>
    def Shader "S"
    {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor.connect = </T/Tex.outputs:rgb>
        float inputs:opacity.connect = </T/Tex.outputs:a>
        token outputs:surface
    }
    def Shader "Tex"
    {
        uniform token info:id = "UsdUVTexture"
        asset inputs:file = @FILE@
        float3 outputs:rgb
        float outputs:a
    }
}
""".replace("QUAD", QUAD)


def _textured_material(stage_path: Path) -> Any:
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    shading = normalized_materials(scene_from_stage(open_stage(str(stage_path))))
    return shading.materials["/T"]


def test_8bit_texture_is_linearized_per_texel(tmp_path: Path) -> None:
    import numpy as np

    _write_image(tmp_path / "grey.png", np.full((4, 4, 4), 128, dtype=np.uint8), "uint8")
    stage = tmp_path / "s.usda"
    stage.write_text(TEXTURED.replace("FILE", "./grey.png"))
    m = _textured_material(stage)
    srgb = 128 / 255
    linear = ((srgb + 0.055) / 1.055) ** 2.4  # IEC 61966-2-1, 0.2158
    assert m.material.kd == pytest.approx((linear * 0.96,) * 3, rel=1e-5)
    assert m.material.opacity == pytest.approx(srgb, rel=1e-6)  # alpha is never decoded
    (use,) = m.textures
    assert use.color_space is not None
    assert "sRGB" in use.color_space


def test_float_exr_is_not_decoded(tmp_path: Path) -> None:
    import numpy as np

    pixels = np.zeros((2, 2, 3), dtype=np.float32)
    pixels[..., 0] = 0.5
    pixels[0, 0, 1] = 4.0  # HDR values survive: green mean 1, clamped to 1 by MAT204's range
    _write_image(tmp_path / "lin.exr", pixels, "float")
    stage = tmp_path / "s.usda"
    stage.write_text(TEXTURED.replace("FILE", "./lin.exr"))
    m = _textured_material(stage)
    assert m.material.kd[0] == pytest.approx(0.5 * 0.96, rel=1e-6)
    assert m.material.kd[1] == pytest.approx(0.96, rel=1e-6)
    assert m.material.opacity == 1.0  # no alpha channel


def test_texture_inside_a_usdz_package(tmp_path: Path) -> None:
    import numpy as np
    from pxr import UsdUtils

    _write_image(tmp_path / "grey.png", np.full((4, 4, 3), 255, dtype=np.uint8), "uint8")
    src = tmp_path / "asset.usda"
    src.write_text(TEXTURED.replace("FILE", "./grey.png"))
    package = tmp_path / "asset.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(src), str(package))
    (tmp_path / "grey.png").unlink()  # only the packaged copy is left
    m = _textured_material(package)
    (use,) = m.textures
    assert use.status == "read", use
    assert use.resolved is not None
    assert "[" in use.resolved
    assert m.material.kd == pytest.approx((0.96,) * 3, rel=1e-6)


def test_guide_meshes_need_no_material(lint_text) -> None:
    """MAT201 is about what renderers shade: a guide (a collider) is never drawn, a default
    purpose cube beside it is."""
    text = (
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Xform "W"\n{\n'
        '    def Cube "Collider"\n    {\n        uniform token purpose = "guide"\n    }\n'
        '    def Cube "Visible"\n    {\n    }\n}\n'
    )
    assert [c for c in codes(lint_text(text)) if c[0] == "MAT201"] == [("MAT201", "/W/Visible")]


# --- MAT213: highlights sharper than the float32 preview resolves ----------------------------


def _glossy(roughness: str, extra: str = "") -> str:
    """A mesh bound to /Looks/G, a UsdPreviewSurface of the given roughness."""
    look = f"""
def Scope "Looks"
{{
    def Material "G"
    {{
        token outputs:surface.connect = </Looks/G/S.outputs:surface>
        def Shader "S"
        {{
            uniform token info:id = "UsdPreviewSurface"
            float inputs:roughness = {roughness}
{extra}            token outputs:surface
        }}
    }}
}}
"""
    body = mesh("M", "        rel material:binding = </Looks/G>\n")
    return f'{META}def Xform "W"\n{{\n{body}}}\n{look}'


def _mat213(result: Any) -> list[Any]:
    return [f for f in result.findings if f.code == "MAT213"]


def test_mat213_flags_a_mirror(lint_text) -> None:
    """Roughness 0 -> the floor 0.001, α = 1e-6, 2/α² − 2 = 2e12 capped at 1e6: p = 2.5e5,
    above PREVIEW_MAX_EXPONENT (1.7e4); the preview's lobe is off by expm1(2.5e5 · 5.2e-7)
    = expm1(0.13) = 13.9 %."""
    (finding,) = _mat213(lint_text(_glossy("0")))
    assert (finding.location.prim, finding.severity.value) == ("/Looks/G", "info")
    assert finding.data["p"] == 2.5e5
    assert finding.data["max_exponent"] == 1.7e4
    assert finding.data["preview_error"] == pytest.approx(0.13883, rel=1e-4)


def test_mat213_threshold_by_hand(lint_text) -> None:
    """Roughness 0.07: α = 0.0049, 2/α² − 2 = 83298, p = 20824 > 1.7e4: reported.
    Roughness 0.08: α = 0.0064, 2/α² − 2 = 48826, p = 12207: not."""
    (finding,) = _mat213(lint_text(_glossy("0.07")))
    assert finding.data["p"] == pytest.approx(20824.4, rel=1e-4)  # float32 roughness
    assert _mat213(lint_text(_glossy("0.08"))) == []


def test_mat213_ignores_a_surface_without_a_highlight(lint_text) -> None:
    """Roughness 0 but no specular term (specular workflow, specularColor 0: k_s = 0)."""
    extra = (
        "            int inputs:useSpecularWorkflow = 1\n"
        "            color3f inputs:specularColor = (0, 0, 0)\n"
    )
    assert _mat213(lint_text(_glossy("0", extra))) == []


def test_mat213_max_exponent_option(lint_text) -> None:
    from usdlight.config import config_from_table

    def cfg(limit: float) -> Any:
        return config_from_table(
            {"rules": {"material-highlight-beyond-preview": {"max_exponent": limit}}}
        )

    assert _mat213(lint_text(_glossy("0"), cfg(3e5))) == []
    assert len(_mat213(lint_text(_glossy("0.08"), cfg(1e4)))) == 1
