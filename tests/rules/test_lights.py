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


# --------------------------------------------------------------------------- LUX108


def _box(name: str, lo: tuple[float, ...], hi: tuple[float, ...]) -> str:
    """A mesh whose only use here is its authored extent (LUX108 reads no point array)."""
    return (
        f'def Mesh "{name}"\n{{\n'
        "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
        f"    point3f[] points = [{lo}, {hi}, ({lo[0]}, {hi[1]}, {lo[2]})]\n"
        f"    float3[] extent = [{lo}, {hi}]\n}}\n"
    )


SUN_DOWN = (
    'def DistantLight "Sun"\n{\n    float inputs:angle = 0.53\n    float inputs:intensity = 1\n'
    '    float xformOp:rotateX = -90\n    uniform token[] xformOpOrder = ["xformOp:rotateX"]\n}\n'
)
SKY = 'def DomeLight "Sky"\n{\n    float inputs:intensity = 0.2\n}\n'


def lux108(result):
    (finding,) = (f for f in result.findings if f.code == "LUX108")
    return finding


def test_lux108_flags_a_sun_authored_as_a_radiance(lint_text) -> None:
    """The old showcase's sun: intensity 1 with angle 0.53 and normalize off is a radiance,
    c = sin²(0.265°) (MODEL.md §3), beside a dome of 0.2. Facing the sun (straight down) a
    surface gets c + 0.2; facing away, the dome alone: the sun's largest share is
    c / (c + 0.2) at every sample point, the dome's is 1."""
    text = META + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)) + SUN_DOWN + SKY
    result = lint_text(text)
    assert lux(result) == [("LUX108", "/Sun", None)]
    finding = lux108(result)
    assert finding.severity == "info"
    c = math.sin(math.radians(0.265)) ** 2
    assert finding.data["max_share"] == pytest.approx(c / (c + 0.2), rel=1e-6)
    assert finding.data["samples"] == 9  # the cube's 8 corners and its centre
    assert finding.data["reached"] == 9
    assert "contributes at most 0.011 % of the light" in finding.message


def test_lux108_quiet_for_a_sun_that_lights_the_scene(lint_text) -> None:
    """The same sun with normalize on delivers c = 1/π (MODEL.md §3): 61 % of the light
    on a surface facing it, against the dome's 0.2."""
    sun = SUN_DOWN.replace(
        "float inputs:angle", "bool inputs:normalize = 1\n    float inputs:angle"
    )
    text = META + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)) + sun + SKY
    assert lux(lint_text(text)) == []


def test_lux108_min_share_option(lint_text) -> None:
    text = META + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)) + SUN_DOWN + SKY
    cfg = config_from_table({"rules": {"light-negligible": {"min_share": 1e-4}}})
    assert lux(lint_text(text, cfg)) == []  # its share, 1.07e-4, is above 1e-4
    cfg = config_from_table({"rules": {"light-negligible": {"min_share": 2e-4}}})
    assert lux(lint_text(text, cfg)) == [("LUX108", "/Sun", None)]


def test_lux108_a_dome_lights_what_faces_away_from_the_lights(lint_text) -> None:
    """A dome 1,000 times dimmer than a sun from above: facing the sun it is 0.1 % of the
    light, but a surface facing down gets the dome alone (share 1), so it is not reported."""
    sun = SUN_DOWN.replace("float inputs:intensity = 1", "float inputs:intensity = 628.3")
    sky = SKY.replace("0.2", "0.2")  # c_sun = 628.3 / π ~ 200 = 1,000 x the dome
    text = (
        META
        + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
        + sun.replace("float inputs:angle", "bool inputs:normalize = 1\n    float inputs:angle")
        + sky
    )
    assert lux(lint_text(text)) == []


def _sun_towards(name: str, toward: tuple[float, float, float], intensity: float) -> str:
    """A normalized DistantLight (c = intensity / π) whose light comes from `toward`: its
    world matrix's third row is the unit `toward` (MODEL.md §2: d = -M[2])."""
    import numpy as np

    z = np.array(toward, dtype=float) / np.linalg.norm(toward)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    rows = ", ".join(f"({a:.17g}, {b:.17g}, {c:.17g}, 0)" for a, b, c in (x, y, z))
    return (
        f'def DistantLight "{name}"\n{{\n    bool inputs:normalize = 1\n'
        f"    float inputs:angle = 0.53\n    float inputs:intensity = {intensity}\n"
        f"    matrix4d xformOp:transform = ({rows}, (0, 0, 0, 1))\n"
        '    uniform token[] xformOpOrder = ["xformOp:transform"]\n}\n'
    )


def test_lux108_flags_a_dome_under_suns_from_every_side(lint_text) -> None:
    """Four suns from the corners of a tetrahedron (c = 1/π, 1/π, 1/π, 2/π) light every
    surface, whatever its orientation: facing away from their mean direction (away from
    the strong one) a surface still gets 1/3 of each of the other three, c = 1/π. A dome of
    1e-4 is then at most 1e-4 / (1/π + 1e-4) = 0.031 % of the light anywhere: reported.
    The same dome under the strong sun alone lights what faces away from it by itself; and
    between two opposite suns, which balance (no mean direction), the sides they leave
    dark are the dome's alone: not judged."""
    corners = ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))
    suns = "".join(
        _sun_towards(f"Sun{k}", v, 2.0 if k == 3 else 1.0) for k, v in enumerate(corners)
    )
    dome = 'def DomeLight "Sky"\n{\n    float inputs:intensity = 1e-4\n}\n'
    box = _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    result = lint_text(META + box + suns + dome)
    assert lux(result) == [("LUX108", "/Sky", None)]
    share = 1e-4 / (1.0 / math.pi + 1e-4)
    assert lux108(result).data["max_share"] == pytest.approx(share, rel=1e-5)
    alone = _sun_towards("Sun", corners[3], 2.0)
    assert lux(lint_text(META + box + alone + dome)) == []
    opposite = _sun_towards("Up", (0, 1, 0), 1.0) + _sun_towards("Down", (0, -1, 0), 1.0)
    assert lux(lint_text(META + box + opposite + dome)) == []


def test_lux108_samples_the_ground_under_a_lamp(lint_text) -> None:
    """A lamp 0.5 above a corner of a 100 x 100 ground lit by a normalized sun (c = 1/π):
    right under it the lamp delivers L r² / 0.25 = 4 · 0.01 / 0.25 = 0.16, half the sun's,
    but at the ground's corners and centre (the box samples) under 1/255 of it. The point
    of the ground nearest to the lamp is sampled, so the lamp is not reported."""
    lamp = (
        'def SphereLight "Lamp"\n{\n    float inputs:intensity = 4\n    float inputs:radius = 0.1\n'
        "    double3 xformOp:translate = (30, 0.5, 30)\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n'
    )
    sun = SUN_DOWN.replace(
        "float inputs:angle", "bool inputs:normalize = 1\n    float inputs:angle"
    )
    text = META + _box("Ground", (-50.0, 0.0, -50.0), (50.0, 0.0, 50.0)) + sun + lamp
    assert lux(lint_text(text)) == []
    # the same lamp 20 above the ground: 0.04 / 400 = 1e-4 there, 0.03 % of the sun's
    far = lamp.replace("(30, 0.5, 30)", "(30, 20, 30)")
    result = lint_text(META + _box("Ground", (-50.0, 0.0, -50.0), (50.0, 0.0, 50.0)) + sun + far)
    assert lux(result) == [("LUX108", "/Lamp", None)]
    c_sun, c_lamp = 1.0 / math.pi, 0.04 / 400.0
    assert lux108(result).data["max_share"] == pytest.approx(c_lamp / (c_sun + c_lamp), rel=1e-6)
    assert lux108(result).data["at"] == pytest.approx([30.0, 0.0, 30.0])


def test_lux108_does_not_judge_a_light_that_reaches_no_sample(lint_text) -> None:
    """A 10 degree spot above the cube aimed straight up reaches none of the samples: not
    reported (the samples cannot tell it lights nothing); nor is a scene without extents."""
    spot = (
        'def SphereLight "Up" (\n    prepend apiSchemas = ["ShapingAPI"]\n)\n{\n'
        "    float inputs:intensity = 1e-6\n    float inputs:shaping:cone:angle = 10\n"
        "    double3 xformOp:translate = (0, 3, 0)\n    float xformOp:rotateX = 90\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]\n}\n'
    )
    text = META + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)) + spot + SKY
    assert lux(lint_text(text)) == []
    no_extent = _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)).replace(
        "    float3[] extent", "    float3[] unused"
    )
    assert lux(lint_text(META + no_extent + SUN_DOWN + SKY)) == []


def test_lux108_a_spot_is_sampled_where_its_axis_meets_the_geometry(lint_text) -> None:
    """A 1 degree spot 10 above the middle of a 100 x 100 ground, off-centre at (20, 10, 20):
    its pool (0.17 wide) holds no box sample, but the point where its axis meets the ground
    is sampled: c = L r² / 100 = 400 · 0.01 / 100 = 0.04 there, 11 % of the light."""
    spot = (
        'def SphereLight "Pin" (\n    prepend apiSchemas = ["ShapingAPI"]\n)\n{\n'
        "    float inputs:intensity = 400\n    float inputs:radius = 0.1\n"
        "    float inputs:shaping:cone:angle = 1\n"
        "    double3 xformOp:translate = (20, 10, 20)\n    float xformOp:rotateX = -90\n"
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]\n}\n'
    )
    sun = SUN_DOWN.replace(
        "float inputs:angle", "bool inputs:normalize = 1\n    float inputs:angle"
    )
    ground = _box("Ground", (-50.0, 0.0, -50.0), (50.0, 0.0, 50.0))
    assert lux(lint_text(META + ground + sun + spot)) == []
    dim = spot.replace("float inputs:intensity = 400", "float inputs:intensity = 0.4")
    result = lint_text(META + ground + sun + dim)
    assert lux(result) == [("LUX108", "/Pin", None)]
    assert lux108(result).data["reached"] == 2  # the nearest point and the axis' entry
    c_sun, c_pin = 1.0 / math.pi, 0.4 * 0.01 / 100.0
    assert lux108(result).data["max_share"] == pytest.approx(c_pin / (c_sun + c_pin), rel=1e-6)


def test_lux108_reads_bounds_not_points(make_scene) -> None:
    """The rule's record with every mesh's points, normals and faces emptied (what `lint
    --select LUX` reads) gives the same finding."""
    import dataclasses

    import numpy as np

    from usdlight.analysis import Analysis
    from usdlight.rules import get
    from usdlight.rules.base import RuleContext
    from usdlight.rules.lights import SceneLighting

    scene = make_scene(META + _box("Cube", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)) + SUN_DOWN + SKY)
    bare = dataclasses.replace(scene, meshes=tuple(
        dataclasses.replace(m, points=np.zeros((0, 3), np.float32), normals=None,
                            face_vertex_counts=np.zeros(0, np.int32),
                            face_vertex_indices=np.zeros(0, np.int32))
        for m in scene.meshes
    ))  # fmt: skip
    rule = get("LUX108")
    assert rule is not None
    found = [
        [
            (f.location.prim, f.data["max_share"])
            for f in rule.fn(SceneLighting(s, Analysis(s).lights), RuleContext(rule, {}))
        ]
        for s in (scene, bare)
    ]
    assert found[0] == found[1] != []


def test_box_helpers_by_hand() -> None:
    import numpy as np

    from usdlight.rules.lights import box_samples, nearest_box_points, ray_box_entry

    box = np.array([[[0.0, 0.0, 0.0], [2.0, 1.0, 4.0]]])
    samples = box_samples(box)[0]
    assert samples.shape == (9, 3)
    assert {tuple(p) for p in samples[:8]} == {
        (x, y, z) for x in (0, 2) for y in (0, 1) for z in (0, 4)
    }
    assert samples[8].tolist() == [1.0, 0.5, 2.0]
    nearest, distance = nearest_box_points(box, (5.0, 0.5, -4.0))
    assert nearest[0].tolist() == [2.0, 0.5, 0.0]
    assert distance[0] == pytest.approx(5.0)  # the (3, 0, -4) triangle
    entry, t = ray_box_entry(box, (1.0, 5.0, 1.0), (0.0, -2.0, 0.0))  # straight down
    assert entry[0].tolist() == [1.0, 1.0, 1.0]
    assert t[0] == pytest.approx(2.0)  # 4 units at 2 per unit of t
    entry, t = ray_box_entry(box, (1.0, 5.0, 1.0), (0.0, 1.0, 0.0))  # away from it
    assert np.isnan(entry[0]).all()
    assert np.isinf(t[0])
    entry, t = ray_box_entry(box, (1.0, 0.5, 1.0), (1.0, 0.0, 0.0))  # from inside
    assert entry[0].tolist() == [1.0, 0.5, 1.0]
    assert t[0] == 0.0
