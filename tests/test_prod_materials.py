"""Production materials: UDIM tiles, referenced .mtlx documents, MaterialX texture nodes,
unresolved-texture severity parity and per-pixel texture terms.

Every expected number is computed by hand in the comment next to it (MODEL.md §4 with
metallic 0 and ior 1.5: F0 = 0.04, so k_d = 0.96 · diffuseColor)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import SAMPLES, corpus_or_skip

import usdlight
from usdlight.findings import Severity
from usdlight.scene.extract import scene_from_stage
from usdlight.scene.materials import NormalizedMaterial, missing_tiles
from usdlight.scene.mtlx import remap, udim_tiles
from usdlight.scene.normalize import normalized_materials
from usdlight.stage import open_stage

PROD = SAMPLES / "prod"


def _material(stage: Path | str, path: str) -> NormalizedMaterial:
    scene = scene_from_stage(open_stage(stage))
    return normalized_materials(scene).materials[path].material


def _codes(stage: Path | str) -> list[tuple[str, str]]:
    result = usdlight.lint_stage(str(stage))
    return sorted((f.code, f.severity.value) for f in result.findings)


def _write_png(path: Path, rgb: tuple[int, int, int], size: int = 2) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.zeros((size, size, 3), dtype=np.uint8)
    pixels[...] = rgb
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(size, size, 3, oiio.UINT8))
    out.write_image(pixels)
    out.close()


# --------------------------------------------------------------------------- UDIM


def test_udim_mean_on_equal_tiles() -> None:
    # tiles 1001 red (2x2), 1002 green (4x4), 1011 blue (2x2), 8-bit sRGB 255/0 -> linear 1/0,
    # one quad of UV area 1 on each: mean (1/3, 1/3, 1/3), k_d = 0.96/3 = 0.32 (a texel-count
    # mean would give 0.96 · (4, 16, 4)/24 = (0.16, 0.64, 0.16)).
    m = _material(PROD / "udim_tiles.usda", "/World/Looks/Udim")
    assert m.kd == pytest.approx((0.32, 0.32, 0.32), abs=1e-12)
    assert any("weighted by the UV area" in a for a in m.approximations)
    assert m.textures[0].tiles == (1001, 1002, 1011)
    assert _codes(PROD / "udim_tiles.usda") == [("MAT210", "info")]


def _udim_text(folder: Path, st: str, counts: str, indices: str, points: str) -> Path:
    for tile, rgb in ((1001, (255, 0, 0)), (1002, (0, 255, 0)), (1011, (0, 0, 255))):
        _write_png(folder / f"t.{tile}.png", rgb)
    stage = folder / "s.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Mesh "Quads" (\n    prepend apiSchemas = ["MaterialBindingAPI"]\n)\n{\n'
        f"    int[] faceVertexCounts = {counts}\n    int[] faceVertexIndices = {indices}\n"
        f"    point3f[] points = {points}\n"
        f'    texCoord2f[] primvars:st = {st} (\n        interpolation = "vertex"\n    )\n'
        "    rel material:binding = </M>\n}\n"
        'def Material "M" {\n'
        "    token outputs:surface.connect = </M/S.outputs:surface>\n"
        '    def Shader "S" {\n        uniform token info:id = "UsdPreviewSurface"\n'
        "        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "UsdUVTexture"\n'
        "        asset inputs:file = @./t.<UDIM>.png@\n        float3 outputs:rgb\n    }\n"
        "}\n"
    )
    return stage


def test_udim_mean_is_weighted_by_uv_area(tmp_path: Path) -> None:
    # a quad of UV area 1 on tile 1001 (red) and one of area 0.5 on 1002 (green); 1011 (blue)
    # exists but no face uses it: mean (1 · R + 0.5 · G)/1.5 = (2/3, 1/3, 0), k_d = 0.96 · that
    # = (0.64, 0.32, 0) (tile-count weighting would give 0.32 everywhere).
    stage = _udim_text(
        tmp_path,
        "[(0, 0), (1, 0), (1, 1), (0, 1), (1, 0), (1.5, 0), (1.5, 1), (1, 1)]",
        "[4, 4]",
        "[0, 1, 2, 3, 4, 5, 6, 7]",
        "[(0, 0, 1), (1, 0, 1), (1, 0, 0), (0, 0, 0), (2, 0, 1), (3, 0, 1), (3, 0, 0), (2, 0, 0)]",
    )
    m = _material(stage, "/M")
    assert m.kd == pytest.approx((0.64, 0.32, 0.0), abs=1e-12)
    assert _codes(stage) == [("MAT210", "info")]


def test_udim_without_texcoords_is_tile_count_weighted(tmp_path: Path) -> None:
    stage = _udim_text(tmp_path, "[]", "[3]", "[0, 1, 2]", "[(0, 0, 1), (1, 0, 1), (1, 0, 0)]")
    m = _material(stage, "/M")
    assert m.kd == pytest.approx((0.32, 0.32, 0.32), abs=1e-12)
    assert any("tile-count weighting" in a for a in m.approximations)


def test_udim_missing_tile_is_mat212_not_mat203() -> None:
    stage = SAMPLES / "mat" / "bad_udim_missing_tile.usda"
    result = usdlight.lint_stage(str(stage))
    mat212 = [f for f in result.findings if f.code == "MAT212"]
    assert [f.data["missing"] for f in mat212] == [[1011]]
    assert mat212[0].severity is Severity.ERROR
    assert not any(f.code == "MAT203" for f in result.findings)
    # the two tiles present: (1, 0, 0) and (0, 1, 0) -> mean (0.5, 0.5, 0) · 0.96
    kd = _material(stage, "/World/Looks/Udim").kd
    assert kd == pytest.approx((0.48, 0.48, 0.0), abs=1e-12)


def test_udim_without_any_tile_is_mat203(tmp_path: Path) -> None:
    stage = tmp_path / "s.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Material "M" {\n'
        "    token outputs:surface.connect = </M/S.outputs:surface>\n"
        '    def Shader "S" {\n        uniform token info:id = "UsdPreviewSurface"\n'
        "        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "UsdUVTexture"\n'
        "        asset inputs:file = @./none.<UDIM>.png@\n        float3 outputs:rgb\n    }\n"
        "}\n"
    )
    result = usdlight.lint_stage(str(stage))
    mat203 = [f for f in result.findings if f.code == "MAT203"]
    assert len(mat203) == 1
    assert "no tile" in mat203[0].message


def test_missing_tiles_edge_rule() -> None:
    # [0, 1]^2 is tile 1001 alone; u = 1.5 reaches 1002; v = 1.25 reaches 1011; u < 0 none
    uv = np.array([[0.0, 0.0], [1.0, 1.0], [1.5, 0.5], [0.5, 1.25], [-0.5, 0.5]])
    assert missing_tiles([(1001, "a")], [uv]) == (1002, 1011)
    assert missing_tiles([(1001, "a")], [uv[:2]]) == ()


def test_udim_tiles_lists_existing_files(tmp_path: Path) -> None:
    for name in ("t.1001.png", "t.1012.png", "t.10x1.png", "u.1002.png"):
        (tmp_path / name).write_bytes(b"")
    tiles = udim_tiles(f"{tmp_path.as_posix()}/t.<UDIM>.png")
    assert [t for t, _ in tiles] == [1001, 1012]


# --------------------------------------------------------------------------- textured surface


def test_textured_transform_numbers_and_terms() -> None:
    # texels (1,1,1) (0,0,0) (1,0,0) (0,0,1): mean (0.5, 0.25, 0.5); scale 0.5, bias 0.1:
    # (0.35, 0.225, 0.35); k_d = 0.96 · that = (0.336, 0.216, 0.336); roughness = r = 0.35.
    m = _material(PROD / "textured_transform.usda", "/World/Looks/Textured")
    assert m.kd == pytest.approx((0.336, 0.216, 0.336), abs=1e-7)
    alpha = 0.35**2
    assert m.p_blinn == pytest.approx(2.0 / alpha**2 - 2.0, rel=1e-6)
    terms = {t.term: t for t in m.term_textures}
    assert sorted(terms) == ["kd", "roughness"]  # ks = F0 does not depend on diffuseColor
    kd, rough = terms["kd"], terms["roughness"]
    assert kd.lookup.output == "rgb"
    assert rough.lookup.output == "r"
    assert kd.gain == pytest.approx((0.96, 0.96, 0.96))
    assert kd.offset == pytest.approx((0, 0, 0))
    assert rough.gain[0] == pytest.approx(1.0)
    assert rough.offset[0] == pytest.approx(0.0)
    lk = kd.lookup
    assert (lk.primvar, lk.scale_st, lk.rotation_deg, lk.translation_st) == (
        "uv",
        (2.0, 2.0),
        90.0,
        (0.5, 0.0),
    )
    assert (lk.wrap_s, lk.wrap_t, lk.source_color_space) == ("mirror", "clamp", "sRGB")
    assert lk.scale == pytest.approx((0.5, 0.5, 0.5, 1.0))
    assert lk.bias == pytest.approx((0.1, 0.1, 0.1, 0.0))
    assert lk.file.endswith("quad.png")
    # the affine term at the texture's mean output is the normalized k_d
    mean = (0.35, 0.225, 0.35)
    assert tuple(o + g * v for o, g, v in zip(kd.offset, kd.gain, mean, strict=True)) == (
        pytest.approx(m.kd, abs=1e-7)
    )


def test_textured_metallic_has_no_kd_term(make_scene, tmp_path: Path) -> None:
    # k_d = d (1 − m)(1 − F0(m)) with F0 = mix(0.04, d, m): quadratic in a textured metallic
    tex = (tmp_path / "t.png").as_posix()
    _write_png(tmp_path / "t.png", (128, 128, 128))
    scene = make_scene(
        'def Material "M" {\n'
        "    token outputs:surface.connect = </M/S.outputs:surface>\n"
        '    def Shader "S" {\n        uniform token info:id = "UsdPreviewSurface"\n'
        "        color3f inputs:diffuseColor = (0.5, 0.5, 0.5)\n"
        "        float inputs:metallic.connect = </M/T.outputs:r>\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "UsdUVTexture"\n'
        f'        asset inputs:file = @{tex}@\n        token inputs:sourceColorSpace = "raw"\n'
        "        float outputs:r\n    }\n"
        "}\n"
    )
    m = normalized_materials(scene).materials["/M"].material
    terms = {t.term: t for t in m.term_textures}
    assert "kd" not in terms
    assert any("non-affinely" in a and a.startswith("kd") for a in m.approximations)
    # k_s = F0 = 0.04 (1 − m) + 0.5 m is affine in m: gain 0.46, offset 0.04
    assert terms["ks"].gain == pytest.approx((0.46, 0.46, 0.46))
    assert terms["ks"].offset == pytest.approx((0.04, 0.04, 0.04))


# --------------------------------------------------------------------------- MaterialX nodes


def test_mtlx_usduvtexture_23_and_gltf_image_are_evaluated(make_scene, tmp_path: Path) -> None:
    # one 50 % grey raw texture: UsdUVTexture_23 (scale 0.5) -> 0.25, gltf_image factor 0.5
    # -> 0.25; k_d = 0.96 · 0.25 = 0.24 for both (their old fallback gave emission 1).
    tex = (tmp_path / "t.png").as_posix()
    _write_png(tmp_path / "t.png", (255, 255, 255))
    scene = make_scene(
        'def Material "A" {\n'
        "    token outputs:mtlx:surface.connect = </A/S.outputs:surface>\n"
        '    def Shader "S" {\n'
        '        uniform token info:id = "ND_UsdPreviewSurface_surfaceshader"\n'
        "        color3f inputs:diffuseColor.connect = </A/T.outputs:rgb>\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "ND_UsdUVTexture_23"\n'
        f"        asset inputs:file = @{tex}@\n"
        "        float4 inputs:scale = (0.25, 0.25, 0.25, 1)\n        float3 outputs:rgb\n    }\n"
        "}\n"
        'def Material "B" {\n'
        "    token outputs:mtlx:surface.connect = </B/S.outputs:surface>\n"
        '    def Shader "S" {\n        uniform token info:id = "ND_gltf_pbr_surfaceshader"\n'
        "        color3f inputs:base_color.connect = </B/T.outputs:out>\n"
        "        float inputs:metallic = 0\n        float inputs:roughness = 0.5\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "ND_gltf_image_color3_color3_1_0"\n'
        f"        asset inputs:file = @{tex}@\n"
        "        color3f inputs:factor = (0.25, 0.25, 0.25)\n        color3f outputs:out\n    }\n"
        "}\n"
    )
    mats = normalized_materials(scene).materials
    for path in ("/A", "/B"):
        m = mats[path].material
        assert m.kd == pytest.approx((0.24, 0.24, 0.24), abs=1e-12), path
        assert m.emission == (0.0, 0.0, 0.0)
        assert not any("does not evaluate" in a for a in m.approximations)
    # glTF roughness 0.5: alpha 0.25, p_blinn = 2/0.0625 − 2 = 30
    assert mats["/B"].material.p_blinn == pytest.approx(30.0)


# --------------------------------------------------------------------------- .mtlx documents


def test_referenced_mtlx_document_normalizes() -> None:
    stage = PROD / "mtlx_reference.usda"
    # paint.png: (1,0,0) (0,1,0) (0,0,1) (1,1,1) in sRGB -> linear mean 0.5 per channel
    paint = _material(stage, "/World/Looks/MX/Materials/Paint")
    assert paint.shader_id == "ND_standard_surface_surfaceshader"
    assert paint.shader == "/World/Looks/MX/Materials/Paint/ND_standard_surface_surfaceshader"
    assert paint.kd == pytest.approx((0.48, 0.48, 0.48), abs=1e-12)
    gltf = _material(stage, "/World/Looks/Gltf")  # factor (0.5, 1, 1)
    assert gltf.shader_id == "ND_gltf_pbr_surfaceshader"
    assert gltf.kd == pytest.approx((0.24, 0.48, 0.48), abs=1e-12)
    scene = usdlight.normalize(str(stage)).to_dict()
    bound = {m["path"]: m["material"] for m in scene["meshes"]}
    assert bound == {
        "/World/GltfQuad": "/World/Looks/Gltf",
        "/World/PaintQuad": "/World/Looks/MX/Materials/Paint",
    }
    assert _codes(stage) == [("MAT210", "info")] * 3


def test_unreadable_mtlx_is_one_stg004_and_no_mat208() -> None:
    result = usdlight.lint_stage(str(SAMPLES / "stg" / "bad_mtlx_unreadable.usda"))
    assert [f.code for f in result.findings] == ["STG004"]
    assert "MaterialX cannot read it" in result.findings[0].message


def test_newer_mtlx_version_is_stg004(tmp_path: Path) -> None:
    (tmp_path / "new.mtlx").write_text('<?xml version="1.0"?>\n<materialx version="9.0"/>\n')
    stage = tmp_path / "s.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def "Looks" (\n    references = @./new.mtlx@</MaterialX>\n)\n{\n}\n'
    )
    result = usdlight.lint_stage(str(stage))
    assert [f.code for f in result.findings] == ["STG004"]
    assert "9.0 is newer" in result.findings[0].message


def test_remap_moves_one_material_onto_the_referencing_prim() -> None:
    from usdlight.scene.mtlx import read_document

    doc = read_document(str(PROD / "mtlx" / "looks.mtlx"))
    assert sorted(m.path for m in doc) == [
        "/MaterialX/Materials/Gltf",
        "/MaterialX/Materials/Paint",
    ]
    moved = remap(doc, "/MaterialX/Materials/Paint", "/Look")
    assert [m.path for m in moved] == ["/Look"]
    nodes = moved[0].nodes
    assert sorted(nodes) == [
        "/Look",
        "/Look/ND_standard_surface_surfaceshader",
        "/Look/NG_paint",
        "/Look/NG_paint/paint_image",
    ]
    shader = nodes["/Look/ND_standard_surface_surfaceshader"]
    assert shader.inputs["base_color"].connections[0].source == "/Look/NG_paint"
    assert moved[0].surface_outputs["mtlx"][0].source == shader.path


# --------------------------------------------------------------------------- severity parity


def test_unresolved_textures_are_errors_for_lights_and_materials(lint_text) -> None:
    dome = lint_text(
        'def DomeLight "Sky" {\n    asset inputs:texture:file = @./missing_sky.exr@\n}\n'
    )
    lux = [f for f in dome.findings if f.code == "LUX102"]
    assert [f.severity for f in lux] == [Severity.ERROR]
    mat = lint_text(
        'def Material "M" {\n'
        "    token outputs:surface.connect = </M/S.outputs:surface>\n"
        '    def Shader "S" {\n        uniform token info:id = "UsdPreviewSurface"\n'
        "        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n"
        "        token outputs:surface\n    }\n"
        '    def Shader "T" {\n        uniform token info:id = "UsdUVTexture"\n'
        "        asset inputs:file = @./missing.png@\n        float3 outputs:rgb\n    }\n"
        "}\n"
    )
    assert [f.severity for f in mat.findings if f.code == "MAT203"] == [Severity.ERROR]


# --------------------------------------------------------------------------- corpus


@pytest.mark.corpus
def test_corpus_mtlx_asset_reads_its_document() -> None:
    corpus = corpus_or_skip()
    stage = (
        corpus / "OpenUSD/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLMaterialXBasic"
        "/mxLights.usda"
    )
    codes = {f.code for f in usdlight.lint_stage(str(stage)).findings}
    assert not codes & {"STG004", "MAT208"}
    # Default_White: an empty standard_surface: base 1 · base_color 0.8, metalness 0,
    # specular_IOR 1.5 -> k_d = 0.8 · 0.96 = 0.768
    m = _material(stage, "/Materials/MaterialX/Materials/Default_White")
    assert m.kd == pytest.approx((0.768, 0.768, 0.768), abs=1e-12)
    bound = {m["path"]: m["material"] for m in usdlight.normalize(str(stage)).to_dict()["meshes"]}
    assert bound.get("/MaterialXSphere") == "/Materials/MaterialX/Materials/Default_White"


@pytest.mark.parametrize("arc", ["payload", "sublayer"])
def test_payloaded_and_sublayered_mtlx_documents_are_read(tmp_path: Path, arc: str) -> None:
    # SR: base_color (0.5, 0.25, 1) -> k_d = 0.96 · that (lin_rec709, no conversion)
    (tmp_path / "look.mtlx").write_text(
        '<?xml version="1.0"?>\n<materialx version="1.39" colorspace="lin_rec709">\n'
        '  <standard_surface name="SR" type="surfaceshader">\n'
        '    <input name="base_color" type="color3" value="0.5, 0.25, 1" />\n'
        "  </standard_surface>\n"
        '  <surfacematerial name="Look" type="material">\n'
        '    <input name="surfaceshader" type="surfaceshader" nodename="SR" />\n'
        "  </surfacematerial>\n</materialx>\n"
    )
    head = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n'
    if arc == "sublayer":
        head += "    subLayers = [@./look.mtlx@]\n"
        target, body = "/MaterialX/Materials/Look", ""
    else:
        target = "/Looks/Look"
        body = 'def "Looks" (\n    payload = @./look.mtlx@</MaterialX/Materials>\n)\n{\n}\n'
    stage = tmp_path / "s.usda"
    stage.write_text(
        head
        + ")\n"
        + body
        + 'def Mesh "Tri" (\n    prepend apiSchemas = ["MaterialBindingAPI"]\n)\n'
        "{\n    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
        "    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 0, -1)]\n"
        f"    rel material:binding = <{target}>\n}}\n"
    )
    codes = {f.code for f in usdlight.lint_stage(str(stage)).findings}
    assert not codes & {"STG004", "MAT208", "STG002"}
    assert _material(stage, target).kd == pytest.approx((0.48, 0.24, 0.96), abs=1e-12)


def test_tiledimage_placement_in_the_lookup(tmp_path: Path) -> None:
    # NG_tiledimage: st' = (st · uvtiling − uvoffset) / realworldimagesize · realworldtilesize;
    # tiling (2, 3), offset (0.5, 0.25), image size (1, 2), tile size (1, 1):
    # scale (2/1 · 1, 3/2 · 1) = (2, 1.5), translation (−0.5, −0.25/2) = (−0.5, −0.125)
    _write_png(tmp_path / "t.png", (255, 255, 255))
    (tmp_path / "look.mtlx").write_text(
        '<?xml version="1.0"?>\n<materialx version="1.39">\n'
        '  <tiledimage name="tiles" type="color3">\n'
        '    <input name="file" type="filename" value="t.png" />\n'
        '    <input name="uvtiling" type="vector2" value="2, 3" />\n'
        '    <input name="uvoffset" type="vector2" value="0.5, 0.25" />\n'
        '    <input name="realworldimagesize" type="vector2" value="1, 2" />\n'
        "  </tiledimage>\n"
        '  <standard_surface name="SR" type="surfaceshader">\n'
        '    <input name="base_color" type="color3" nodename="tiles" />\n'
        "  </standard_surface>\n"
        '  <surfacematerial name="Look" type="material">\n'
        '    <input name="surfaceshader" type="surfaceshader" nodename="SR" />\n'
        "  </surfacematerial>\n</materialx>\n"
    )
    stage = tmp_path / "s.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Material "Look" (\n    references = @./look.mtlx@</MaterialX/Materials/Look>\n)\n'
        "{\n}\n"
    )
    m = _material(stage, "/Look")
    # base 1, base_color = white texture (raw, 1) -> k_d = 0.96
    assert m.kd == pytest.approx((0.96, 0.96, 0.96), abs=1e-12)
    (term,) = m.term_textures
    assert term.lookup.scale_st == pytest.approx((2.0, 1.5))
    assert term.lookup.translation_st == pytest.approx((-0.5, -0.125))
    assert (term.lookup.wrap_s, term.lookup.wrap_t) == ("repeat", "repeat")


def test_mtlx_document_read_through_a_symlinked_folder(tmp_path: Path) -> None:
    """A stage opened through a symlinked folder (asset libraries often are): USD names the
    document by the link, usdlight's stage folder is the real one; the document read with
    MaterialX still explains USD's "cannot determine file format" (no STG004)."""
    from pxr import Usd

    from usdlight.stage import wrap_stage

    real = tmp_path / "real"
    real.mkdir()
    (real / "look.mtlx").write_text(
        '<?xml version="1.0"?>\n<materialx version="1.38">\n'
        '  <standard_surface name="SR" type="surfaceshader" />\n'
        '  <surfacematerial name="Look" type="material">\n'
        '    <input name="surfaceshader" type="surfaceshader" nodename="SR" />\n'
        "  </surfacematerial>\n</materialx>\n"
    )
    (real / "asset.usda").write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Scope "Looks" (\n    references = @./look.mtlx@</MaterialX>\n)\n{\n}\n'
    )
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    scene = scene_from_stage(wrap_stage(Usd.Stage.Open(str(link / "asset.usda"))))
    assert [d.message for d in scene.stage.diagnostics if "file format" in d.message] == []
    assert "/Looks/Materials/Look" in {m.path for m in scene.materials}
