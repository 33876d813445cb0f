"""Previews a person can see: exposure, tight framing of the automatic camera, empty images.

Expected values are computed here by hand or by an independent method: the projection of
the framing tests is a pinhole written out below (not `usdlight.render.camera.project`), the
exposures are worked out from the pixel values, and clipping is read back from the PNG files.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import CORPUS, SAMPLES, corpus_entry_stages, corpus_or_skip

from usdlight.cli import main
from usdlight.render.camera import FRAME_MARGIN, auto_camera
from usdlight.render.images import (
    apply_exposure,
    auto_exposure,
    read_image,
    to_display,
)
from usdlight.render.run import EMPTY_COVERED_SHARE, MODES, agreement, render_stage
from usdlight.shading.scene import Camera

BRIGHT = str(SAMPLES / "clean/bright_lights.usda")
CLIP_LIMIT = 0.05
"""The issue's bar: no preview more than 5 % clipped white (all three channels 255)."""

HEADER = '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
TRIANGLE = (
    '    uniform token subdivisionScheme = "none"\n'
    "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
)


def _clipped(png: str) -> float:
    pixels, _ = read_image(png)
    return float(np.mean(np.all(pixels[..., :3] == 255, axis=2)))


def _lit_share(png: str) -> float:
    """Share of pixels brighter than code value 16 in some channel: not a black image."""
    pixels, _ = read_image(png)
    return float(np.mean(pixels[..., :3].max(axis=2) > 16))


# --------------------------------------------------------------------------- exposure


def test_auto_exposure_is_the_key_on_the_geometric_mean() -> None:
    # Two grey pixels of luminance 0.5 and 2 (R = G = B, so Y is the value), one uncovered
    # pixel of 1000 that must not count: geometric mean sqrt(0.5 * 2) = 1 -> EV log2(0.18).
    img = np.zeros((1, 3, 3))
    img[0, 0], img[0, 1], img[0, 2] = 0.5, 2.0, 1000.0
    covered = np.array([[True, True, False]])
    # The highlight guard would allow log2(0.8 / 1.985) = -1.31 EV (1.985: the 99th
    # percentile of 0.5 and 2); the key's log2(0.18) = -2.47 EV is darker, so the key wins.
    ev, note = auto_exposure(img, covered)
    assert note is None
    assert ev == pytest.approx(math.log2(0.18), abs=1e-12)


def test_auto_exposure_never_clips_more_than_the_highlights() -> None:
    # 90 pixels at 0.001 and 10 at 100: geometric mean 0.001^0.9 * 100^0.1 = 10^-2.5, so the
    # key alone gives log2(0.18 / 10^-2.5) = +9.15 EV and burns the bright tenth out. The 99th
    # percentile is 100 -> the exposure is held at log2(0.8 / 100), 100 landing on 0.8.
    img = np.zeros((10, 10, 3))
    img.reshape(-1, 3)[:90] = 0.001
    img.reshape(-1, 3)[90:] = 100.0
    ev, _ = auto_exposure(img, np.ones((10, 10), bool))
    assert ev == pytest.approx(math.log2(0.8 / 100.0), abs=1e-9)


def test_auto_exposure_leaves_black_pixels_out_of_the_mean() -> None:
    # Half the covered pixels are black (back sides, no ambient): they are below the epsilon
    # and do not drag the mean; the other half are 0.36, so EV = log2(0.18 / 0.36) = -1.
    img = np.zeros((2, 2, 3))
    img[0] = 0.36
    ev, _ = auto_exposure(img, np.ones((2, 2), bool))
    assert ev == pytest.approx(-1.0, abs=1e-12)


@pytest.mark.parametrize("covered", [np.zeros((4, 4), bool), np.ones((4, 4), bool)])
def test_auto_exposure_of_nothing_or_black_is_zero_with_a_note(covered: np.ndarray) -> None:
    ev, note = auto_exposure(np.zeros((4, 4, 3)), covered)
    assert ev == 0.0
    assert note is not None
    assert "0 EV" in note


def test_apply_exposure_is_a_power_of_two() -> None:
    img = np.array([[[0.25, 1.0, 3.0]]])
    assert np.array_equal(apply_exposure(img, 2.0), img * 4.0)
    assert np.array_equal(apply_exposure(img, 0.0), img)


@pytest.mark.render
def test_bright_stage_is_visible_at_the_default_exposure(tmp_path: Path) -> None:
    result = render_stage(BRIGHT, str(tmp_path), MODES, width=96, height=72)
    assert result.exposure_source == "auto from the reference"
    assert result.exposure < -10.0  # c = 750,000: about 2^-15 brings it to a display range
    exposures = set()
    for mode in MODES:
        png = result.files[mode][0]
        assert _clipped(png) <= CLIP_LIMIT, mode
        assert _lit_share(png) > 0.2, mode  # neither blank nor black
        exposures.add(read_image(png)[1]["usdlight:exposure"])
    assert exposures == {repr(result.exposure)}  # one exposure for every mode
    summary = result.summary()
    assert f"exposure {result.exposure:+.2f} EV" in summary


@pytest.mark.render
def test_exposure_zero_reproduces_the_unexposed_image(tmp_path: Path) -> None:
    from usdlight.render.prepare import render_scene
    from usdlight.render.preview import render_preview
    from usdlight.render.reference import render_reference
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    result = render_stage(BRIGHT, str(tmp_path), ("reference", "phong"), width=64, height=48,
                          exposure=0.0)  # fmt: skip
    assert result.exposure == 0.0
    assert result.exposure_source == "given"
    rs = render_scene(scene_from_stage(open_stage(BRIGHT)), 64, 48)
    ref, _, _ = render_reference(rs)
    phong, _, _ = render_preview(rs, "phong", float_output=True)
    assert np.array_equal(read_image(result.files["reference"][0])[0], to_display(ref))
    assert np.array_equal(read_image(result.files["phong"][0])[0], to_display(phong))
    # ... and that image is the white silhouette the issue describes
    assert _clipped(result.files["reference"][0]) > CLIP_LIMIT


@pytest.mark.render
def test_exr_holds_the_exposed_values_and_says_so(tmp_path: Path) -> None:
    from usdlight.render.prepare import render_scene
    from usdlight.render.reference import render_reference
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    result = render_stage(BRIGHT, str(tmp_path), ("reference",), width=32, height=24,
                          exr=True, exposure=-15.0)  # fmt: skip
    linear, meta = read_image(result.files["reference"][1])
    assert float(meta["usdlight:exposure"]) == -15.0
    assert meta["usdlight:pixel_values"].startswith("exposed")
    ref, _, _ = render_reference(render_scene(scene_from_stage(open_stage(BRIGHT)), 32, 24))
    np.testing.assert_allclose(linear[..., :3], ref * 2.0**-15, rtol=2e-3, atol=1e-6)


@pytest.mark.render
def test_preview_only_run_takes_its_exposure_from_a_small_reference(tmp_path: Path) -> None:
    full = render_stage(BRIGHT, str(tmp_path / "a"), ("reference",), width=256, height=192)
    alone = render_stage(BRIGHT, str(tmp_path / "b"), ("gouraud",), width=256, height=192)
    assert alone.exposure_source == "auto from a 128x96 reference"
    assert "reference" not in alone.files
    assert alone.exposure == pytest.approx(full.exposure, abs=0.25)


@pytest.mark.render
def test_black_stage_gets_zero_ev_and_a_note(tmp_path: Path) -> None:
    stage = tmp_path / "dark.usda"
    stage.write_text(HEADER + 'def Mesh "Tri"\n{\n' + TRIANGLE
                     + "    point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]\n}\n")  # fmt: skip
    result = render_stage(str(stage), str(tmp_path / "out"), ("reference", "flat"),
                          width=16, height=16, default_light=False)  # fmt: skip
    assert result.exposure == 0.0
    assert any("black wherever something is drawn" in n for n in result.notes)
    assert result.empty_reason is None  # drawn, only dark


def test_exposure_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stage = str(SAMPLES / "clean/minimal_triangle.usda")
    out = str(tmp_path)
    assert main(["render", stage, "--output", out, "--size", "16x12", "--mode", "flat",
                 "--exposure", "-2.5"]) == 0  # fmt: skip
    assert "exposure -2.50 EV (given)" in capsys.readouterr().out
    assert main(["render", stage, "--output", out, "--size", "16x12", "--mode", "flat",
                 "--exposure", "auto"]) == 0  # fmt: skip
    assert "EV (auto from a 16x12 reference)" in capsys.readouterr().out
    for bad in ("nan", "bright"):
        assert main(["render", stage, "--output", out, "--exposure", bad]) == 2


# --------------------------------------------------------------------------- framing


def _pinhole(cam: Camera, width: int, height: int, pts: np.ndarray) -> np.ndarray:
    """Pixel x (from the left) and y (from the top) of world points: a look-at frame
    (forward, right = forward x up, up' = right x forward) and the vertical angle, or the
    parallel scale. Written independently of usdlight.render.camera."""
    pos, fp = np.asarray(cam.position), np.asarray(cam.focal_point)
    f = (fp - pos) / np.linalg.norm(fp - pos)
    r = np.cross(f, cam.view_up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = pts - pos
    x, y, z = d @ r, d @ u, d @ f
    assert np.all(z > cam.near)
    assert np.all(z < cam.far)
    aspect = width / height
    if cam.orthographic:
        nx, ny = x / (cam.parallel_scale * aspect), y / cam.parallel_scale
    else:
        t = math.tan(math.radians(cam.view_angle_deg) / 2)
        nx, ny = x / z / (t * aspect), y / z / t
    return np.stack([(nx + 1) / 2 * width, (1 - ny) / 2 * height], axis=1)


def _corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])
                     for c in (lo[2], hi[2])])  # fmt: skip


BOXES = [
    ((-3.0, 10.0, -1.0), (5.0, 12.0, 0.5)),  # wide and off-centre
    ((0.0, 0.0, 0.0), (0.2, 6.0, 0.3)),  # a tall post
    ((-5.0, 0.0, -5.0), (5.0, 0.0, 5.0)),  # a flat plane (edge-on for a level camera)
    ((-5.0, -5.0, 0.0), (5.0, 5.0, 0.0)),  # the same plane for Z-up
    ((0.0, 0.0, 0.0), (0.0, 0.0, 3.0)),  # a line
    ((1e5, 2e5, -3e5), (1e5 + 1e-3, 2e5 + 2e-3, -3e5 + 5e-4)),  # tiny and far away
]


@pytest.mark.parametrize("orthographic", [False, True])
@pytest.mark.parametrize("up_axis", ["Y", "Z"])
@pytest.mark.parametrize("size", [(320, 200), (200, 320), (64, 64)])
@pytest.mark.parametrize("box", BOXES)
def test_auto_camera_fills_the_frame_to_the_margin(
    box: tuple[tuple[float, ...], tuple[float, ...]], size: tuple[int, int], up_axis: str,
    orthographic: bool,
) -> None:  # fmt: skip
    lo, hi = np.array(box[0]), np.array(box[1])
    w, h = size
    cam = auto_camera(lo, hi, up_axis, w, h, orthographic=orthographic)
    xy = _pinhole(cam, w, h, _corners(lo, hi))
    left, right = xy[:, 0].min() / w, 1 - xy[:, 0].max() / w
    top, bottom = xy[:, 1].min() / h, 1 - xy[:, 1].max() / h
    tol = 1e-6
    assert min(left, right, top, bottom) >= FRAME_MARGIN - tol  # inside, margin kept
    # tight: on one axis both sides sit exactly at the margin
    fits_x = abs(left - FRAME_MARGIN) < tol and abs(right - FRAME_MARGIN) < tol
    fits_y = abs(top - FRAME_MARGIN) < tol and abs(bottom - FRAME_MARGIN) < tol
    assert fits_x or fits_y
    up = np.array([0.0, 1.0, 0.0] if up_axis == "Y" else [0.0, 0.0, 1.0])
    assert float(np.dot(cam.view_up, up)) > 0.9


@pytest.mark.parametrize("up_axis", ["Y", "Z"])
@pytest.mark.parametrize("box", [((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                                 ((2.0, -1.0, 7.0), (2.0, -1.0, 7.0)),
                                 ((np.nan, 0.0, 0.0), (1.0, 1.0, 1.0))])  # fmt: skip
def test_auto_camera_of_degenerate_bounds_frames_a_unit_cube(
    box: tuple[tuple[float, ...], tuple[float, ...]], up_axis: str
) -> None:
    lo, hi = np.array(box[0]), np.array(box[1])
    cam = auto_camera(lo, hi, up_axis, 40, 30)
    centre = np.nan_to_num((lo + hi) / 2) if np.all(np.isfinite(lo)) else np.zeros(3)
    xy = _pinhole(cam, 40, 30, _corners(centre - 0.5, centre + 0.5))
    assert xy[:, 1].min() == pytest.approx(30 * FRAME_MARGIN, abs=1e-6) or \
        xy[:, 0].min() == pytest.approx(40 * FRAME_MARGIN, abs=1e-6)  # fmt: skip
    assert cam.far > cam.near > 0


@pytest.mark.render
def test_framing_sample_fills_the_frame(tmp_path: Path) -> None:
    """The rendered asset spans the frame where its corners project (~40 % before the fix)."""
    from usdlight.render.prepare import render_scene
    from usdlight.scene.extract import scene_from_stage
    from usdlight.stage import open_stage

    stage = str(SAMPLES / "clean/framing_wide.usda")
    w, h = 160, 120
    result = render_stage(stage, str(tmp_path), ("reference",), width=w, height=h, exr=True)
    pixels, _ = read_image(result.files["reference"][1])
    drawn = pixels[..., 3] > 0  # the EXR's coverage
    cols, rows = np.flatnonzero(drawn.any(axis=0)), np.flatnonzero(drawn.any(axis=1))
    cam = render_scene(scene_from_stage(open_stage(stage)), w, h).camera
    bench = _corners(np.array([96.0, 49.5, 0.0]), np.array([104.0, 50.5, 0.5]))
    post = _corners(np.array([103.6, 49.9, 0.5]), np.array([103.8, 50.1, 3.5]))
    xy = _pinhole(cam, w, h, np.concatenate([bench, post]))
    # pixel centres inside the silhouette: within a pixel of the projected extremes
    assert cols[0] == pytest.approx(xy[:, 0].min(), abs=1.0)
    assert cols[-1] + 1 == pytest.approx(xy[:, 0].max(), abs=1.0)
    assert rows[0] == pytest.approx(xy[:, 1].min(), abs=1.0)
    assert rows[-1] + 1 == pytest.approx(xy[:, 1].max(), abs=1.0)
    assert (cols[-1] - cols[0] + 1) / w >= 0.8  # the long bench fills the width


# --------------------------------------------------------------------------- empty images


def test_agreement_of_nothing_is_not_a_success() -> None:
    a = agreement(np.zeros((2, 2, 3)), np.zeros((2, 2), bool), np.zeros((2, 2, 3)),
                  np.zeros((2, 2), bool))  # fmt: skip
    assert a["pixels"] == 0
    assert math.isnan(a["within_1_lsb"])


def _mesh(name: str, points: str, extra: str = "") -> str:
    return f'def Mesh "{name}"\n{{\n{TRIANGLE}    point3f[] points = [{points}]\n{extra}}}\n'


CAM_AWAY = (
    'def Camera "Cam"\n{\n    float2 clippingRange = (0.1, 100)\n'
    "    double3 xformOp:translate = (0, 0, 5)\n"
    '    float xformOp:rotateY = 180\n    uniform token[] xformOpOrder = ["xformOp:translate", '
    '"xformOp:rotateY"]\n}\n'
)
CAM_ASIDE = (
    'def Camera "Cam"\n{\n    float2 clippingRange = (0.1, 100)\n'
    "    double3 xformOp:translate = (10, 0, 5)\n    uniform token[] xformOpOrder = "
    '["xformOp:translate"]\n}\n'
)
CAM_NEAR = (
    'def Camera "Cam"\n{\n    float2 clippingRange = (10, 100)\n'
    "    double3 xformOp:translate = (0.3, 0.3, 5)\n    uniform token[] xformOpOrder = "
    '["xformOp:translate"]\n}\n'
)
TRI = "(0, 0, 0), (1, 0, 0), (0, 1, 0)"
EMPTY_CASES = {
    "no-geometry": ("", "no geometry"),
    "excluded": (_mesh("Bad", "(0, 0, 0), (nan, 0, 0), (0, 1, 0)"),
                 "every mesh is excluded: /Bad: non-finite points"),
    "invisible": (_mesh("Hidden", TRI, '    token visibility = "invisible"\n'),
                  "everything is invisible"),
    "behind": (_mesh("Tri", TRI) + CAM_AWAY, "everything is behind the camera"),
    "outside-view": (_mesh("Tri", TRI) + CAM_ASIDE, "outside the camera's view"),
    "outside-clipping": (_mesh("Tri", TRI) + CAM_NEAR, "outside the camera's clipping range"),
    "too-small": (_mesh("Tri", "(0, 0, 0), (1, 0, 0), (0, 1, 0)")
                  + _mesh("Speck", "(0, 0, -1e6), (1e-3, 0, -1e6), (0, 1e-3, -1e6)"),
                  None),
}  # fmt: skip


@pytest.mark.render
@pytest.mark.parametrize("case", sorted(EMPTY_CASES))
def test_empty_image_says_why(tmp_path: Path, case: str,
                              capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    body, reason = EMPTY_CASES[case]
    stage = tmp_path / f"{case}.usda"
    stage.write_text(HEADER + body)
    if case == "too-small":
        # a speck far behind a visible triangle: the auto camera frames both, so the
        # triangle shrinks below the share; the reason names the pixels
        reason = "fewer than"
    assert main(["render", str(stage), "--output", str(tmp_path / "out"), "--size", "48x48",
                 "--mode", "reference", "--mode", "phong"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "EMPTY IMAGE" in out, out
    assert reason in out, out
    assert "within 1 display LSB" not in out
    assert "no agreement figure" in out


@pytest.mark.render
def test_a_drawn_image_is_not_empty(tmp_path: Path) -> None:
    result = render_stage(str(SAMPLES / "clean/minimal_triangle.usda"), str(tmp_path),
                          ("reference", "flat"), width=32, height=32)  # fmt: skip
    assert result.empty_reason is None
    assert result.covered_pixels["reference"] >= EMPTY_COVERED_SHARE * 32 * 32
    assert "EMPTY" not in result.summary()


# --------------------------------------------------------------------------- corpus

CORPUS_SIZE = 96
CORPUS_BUDGET_S = 90.0
"""The issue's budget for the whole corpus at 96x96, reference and one preview mode."""


EMPTY_BY_DESIGN = {
    "usd-wg_assets/test_assets/schemaTests/usdGeom/meshes/empty_mesh/empty.usda":
        "every mesh is excluded: /mesh: no faces",
    "arnold-usd/testsuite/test_1939/data/scene.usda":
        "the stage has no geometry usdlight draws (no mesh)",
}  # fmt: skip
"""Corpus stages with nothing to draw, read by hand: a schema test of a mesh with no faces,
and an Arnold test of one light of each UsdLux type and no geometry. They must say so."""
BLACK_BY_DESIGN = {
    "arnold-usd/testsuite/test_0317/data/test.usda":
        "every covered pixel sees the back of a surface",
}  # fmt: skip
"""Corpus stages drawn but black, read by hand: the camera is under the ground plane (y =
-6.2, looking up at it), and the rect light faces away from the two cards it sees. The
black image must carry the note that says why."""


@pytest.mark.corpus
@pytest.mark.render
def test_no_corpus_preview_is_blank_or_clipped(tmp_path: Path) -> None:
    corpus_or_skip()
    bad: list[str] = []
    start = time.perf_counter()
    for k, rel in enumerate(corpus_entry_stages()):
        result = render_stage(str(CORPUS / rel), str(tmp_path / str(k)), ("reference", "phong"),
                              width=CORPUS_SIZE, height=CORPUS_SIZE)  # fmt: skip
        if rel in EMPTY_BY_DESIGN:
            if result.empty_reason != EMPTY_BY_DESIGN[rel]:
                bad.append(f"{rel}: expected empty ({EMPTY_BY_DESIGN[rel]}), "
                           f"got {result.empty_reason}")  # fmt: skip
            continue
        if result.empty_reason is not None:
            bad.append(f"{rel}: blank ({result.empty_reason})")
            continue
        for mode in ("reference", "phong"):
            png = result.files[mode][0]
            if _clipped(png) > CLIP_LIMIT:
                bad.append(f"{rel}: {mode} {_clipped(png):.1%} clipped white")
            elif _lit_share(png) == 0.0 and not (
                rel in BLACK_BY_DESIGN and any(BLACK_BY_DESIGN[rel] in n for n in result.notes)
            ):
                bad.append(f"{rel}: {mode} black")
    elapsed = time.perf_counter() - start
    assert not bad, "\n".join(bad)
    assert elapsed < CORPUS_BUDGET_S
