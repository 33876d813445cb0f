"""LUX rules on inline stages: each fires on a bad light and stays quiet on a good one."""

from __future__ import annotations

import json
import math

import pytest
from conftest import validate

from usdlight.config import config_from_table
from usdlight.report.json import dumps
from usdlight.scene.serialize import scene_to_dict

META = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'


def light(kind: str, body: str = "", schemas: str = "", name: str = "L") -> str:
    api = f" (\n    prepend apiSchemas = [{schemas}]\n)" if schemas else ""
    return META + f'def {kind} "{name}"{api}\n{{\n{body}}}\n'


def lux(result) -> list[tuple[str, str | None, str | None]]:
    return [
        (f.code, f.location.prim, f.location.property)
        for f in result.findings
        if f.code.startswith("LUX")
    ]


def test_clean_lights_give_no_findings(lint_text) -> None:
    text = light("SphereLight", "    float inputs:intensity = 10\n    float inputs:radius = 0.1\n")
    assert lint_text(text).findings == ()
    text = light("DistantLight", "    float inputs:angle = 0.53\n", name="Sun")
    assert lint_text(text).findings == ()


def test_lux101_flags_legacy_names(lint_text, make_scene) -> None:
    text = light("SphereLight", "    float intensity = 50\n    float radius = 2\n")
    assert lux(lint_text(text)) == [("LUX101", "/L", "intensity")]
    doc = scene_to_dict(make_scene(text))
    # read by hand: the legacy values are used, L r² = 50 · 4
    assert doc["lights"][0]["color"] == [200.0, 200.0, 200.0]


def test_lux101_quiet_when_prefixed_name_authored(lint_text) -> None:
    text = light("SphereLight", "    float inputs:intensity = 5\n    float intensity = 50\n")
    assert lux(lint_text(text)) == []


@pytest.mark.parametrize("kind", ["PortalLight", "PluginLight"])
def test_lux102_flags_dropped_light_types(lint_text, make_scene, kind: str) -> None:
    text = light(kind)
    result = lint_text(text)
    assert lux(result) == [("LUX102", "/L", None)]
    assert result.findings[0].severity == "warning"
    (entry,) = scene_to_dict(make_scene(text))["lights"]
    assert entry["form"] == "none"


def test_lux102_invisible_light_is_info(lint_text) -> None:
    result = lint_text(light("SphereLight", '    token visibility = "invisible"\n'))
    assert lux(result) == [("LUX102", "/L", None)]
    assert result.findings[0].severity == "info"


def test_lux102_flags_ies_profile(lint_text) -> None:
    text = light(
        "SphereLight", "    asset inputs:shaping:ies:file = @./spot.ies@\n", '"ShapingAPI"'
    )
    result = lint_text(text)
    assert lux(result) == [("LUX102", "/L", None)]
    assert "IES profile" in result.findings[0].message


def test_lux103_flags_softness_and_option(lint_text) -> None:
    body = (
        "    float inputs:shaping:cone:angle = 30\n    float inputs:shaping:cone:softness = 0.5\n"
    )
    text = light("SphereLight", body, '"ShapingAPI"')
    result = lint_text(text)
    assert lux(result) == [("LUX103", "/L", None)]
    # hand check: inner cone 15 deg; (cos15 - cos30) / (1 - cos30) = 0.0999 / 0.1340 = 0.7455
    assert result.findings[0].data["max_error"] == pytest.approx(0.7455, abs=1e-3)
    cfg = config_from_table({"rules": {"light-approximated": {"min_error": 0.9}}})
    assert lux(lint_text(text, cfg)) == []


def test_lux103_quiet_for_square_rect_at_one_percent(lint_text) -> None:
    # a 1 x 1 rect is 0.8 % off on axis at distance 1: under the default 1 % threshold
    assert lux(lint_text(light("RectLight"))) == []
    assert lux(lint_text(light("RectLight", "    float inputs:width = 8\n"))) == [
        ("LUX103", "/L", None)
    ]


@pytest.mark.parametrize(
    ("body", "attribute"),
    [
        ("    float inputs:intensity = -3\n", "inputs:intensity"),
        ("    float inputs:shaping:cone:angle = 200\n", "inputs:shaping:cone:angle"),
        ("    float inputs:shaping:cone:angle = -5\n", "inputs:shaping:cone:angle"),
        ("    float inputs:shaping:cone:softness = 1.5\n", "inputs:shaping:cone:softness"),
        ("    float inputs:shaping:focus = -1\n", "inputs:shaping:focus"),
        ("    float inputs:exposure = 80\n", "inputs:exposure"),
    ],
)
def test_lux104_flags_out_of_range(lint_text, body: str, attribute: str) -> None:
    result = lint_text(light("SphereLight", body, '"ShapingAPI"'))
    assert ("LUX104", "/L", attribute) in lux(result)
    found = next(f for f in result.findings if f.code == "LUX104")
    assert found.severity == "warning"


@pytest.mark.parametrize(
    "attribute",
    [
        "inputs:intensity",
        "inputs:shaping:cone:angle",
        "inputs:shaping:cone:softness",
        "inputs:radius",
    ],
)
def test_lux104_nan_is_an_error_and_never_in_json(lint_text, make_scene, attribute) -> None:
    text = light("SphereLight", f"    float {attribute} = nan\n", '"ShapingAPI"')
    result = lint_text(text)
    found = next(f for f in result.findings if f.code == "LUX104")
    assert found.location.property == attribute
    assert found.severity == "error"
    doc = scene_to_dict(make_scene(text))
    json.loads(dumps(doc))  # dumps refuses NaN: this raises if any leaked
    validate(doc, "scene")
    numbers = [c for entry in doc["lights"] for c in entry["color"]]
    assert all(math.isfinite(c) for c in numbers)


def test_lux105_flags_wide_distant_light(lint_text) -> None:
    result = lint_text(light("DistantLight", "    float inputs:angle = 120\n"))
    assert lux(result) == [("LUX105", "/L", "inputs:angle")]
    # a 60 deg half-angle cone lights a perpendicular plane with a sizeable share
    assert 0.2 < result.findings[0].data["tilt_leak"] < 0.5
    assert lux(lint_text(light("DistantLight", "    float inputs:angle = 10\n"))) == []


def test_lux106_flags_shaping_on_distant(lint_text) -> None:
    text = light("DistantLight", "    float inputs:shaping:cone:angle = 20\n", '"ShapingAPI"')
    assert lux(lint_text(text)) == [("LUX106", "/L", None)]


def test_lux107_flags_zero_scale(lint_text, make_scene) -> None:
    body = (
        "    double3 xformOp:scale = (0, 0, 0)\n"
        '    uniform token[] xformOpOrder = ["xformOp:scale"]\n'
    )
    text = light("SphereLight", body)
    assert lux(lint_text(text)) == [("LUX107", "/L", "xformOpOrder")]
    (entry,) = scene_to_dict(make_scene(text))["lights"]
    assert entry["form"] == "none"


def test_normalize_dome_goes_to_ambient(make_scene) -> None:
    text = light("DomeLight", "    float inputs:intensity = 2\n    float inputs:diffuse = 0.5\n")
    doc = scene_to_dict(make_scene(text))
    validate(doc, "scene")
    assert doc["lights"] == []
    assert doc["ambient"] == [1.0, 1.0, 1.0]  # L · diffuse = 2 · 0.5
    assert doc["ambient_sources"][0]["path"] == "/L"


def test_normalize_focus_tint_splits_into_two_parts(make_scene) -> None:
    body = (
        "    float inputs:shaping:cone:angle = 40\n    float inputs:shaping:focus = 3\n"
        "    color3f inputs:shaping:focusTint = (0.25, 0.25, 0.25)\n"
        "    float inputs:radius = 1\n"
    )
    doc = scene_to_dict(make_scene(light("SphereLight", body, '"ShapingAPI"')))
    parts = [(e["part"], e["color"], e["falloff_exponent"]) for e in doc["lights"]]
    # c_src = L r² = 1; part 0: c·tint with f_base 0, part 1: c·(1 - tint) with f_base + focus
    assert parts == [(0, [0.25, 0.25, 0.25], 0.0), (1, [0.75, 0.75, 0.75], 3.0)]


def test_normalize_light_world_transform(make_scene) -> None:
    body = (
        "    double3 xformOp:translate = (1, 2, 3)\n"
        "    float xformOp:rotateX = 90\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]\n'
        "    float inputs:shaping:cone:angle = 30\n"
    )
    doc = scene_to_dict(make_scene(light("DiskLight", body, '"ShapingAPI"')))
    (entry,) = doc["lights"]
    assert entry["position"] == pytest.approx([1, 2, 3])
    # rotateX 90 maps local -Z to world +Y
    assert entry["direction"] == pytest.approx([0, 1, 0], abs=1e-12)
    assert entry["form"] == "spot"
    assert entry["cone_angle_deg"] == 30.0


def test_textured_dome_uses_solid_angle_weighted_mean(tmp_path, make_scene) -> None:
    import numpy as np
    import OpenImageIO as oiio

    # top half 2.0, bottom half 0: by symmetry the solid-angle-weighted mean is 1.0, while
    # a plain mean of a map whose top row alone is lit would differ (checked in textures).
    pixels = np.zeros((32, 64, 3), dtype=np.float32)
    pixels[:16] = 2.0
    tex = tmp_path / "sky.exr"
    out = oiio.ImageOutput.create(str(tex))
    out.open(str(tex), oiio.ImageSpec(64, 32, 3, oiio.FLOAT))
    out.write_image(pixels)
    out.close()
    text = light(
        "DomeLight", f"    asset inputs:texture:file = @{tex}@\n    float inputs:intensity = 3\n"
    )
    doc = scene_to_dict(make_scene(text))
    assert doc["ambient"] == pytest.approx([3.0, 3.0, 3.0], rel=1e-6)
    assert any("replaced by its mean" in a for a in doc["ambient_sources"][0]["approximations"])


def test_unreadable_dome_texture_is_lux102(lint_text) -> None:
    text = light("DomeLight", "    asset inputs:texture:file = @./missing_sky.exr@\n")
    result = lint_text(text)
    assert lux(result) == [("LUX102", "/L", None)]
    assert "could not be read" in result.findings[0].message
