"""Issue 12's sample stages render what their geometry covers.

For each stage the covered pixels of the exact reference are compared with an independent
answer: USD's own world bounds (`UsdGeom.BBoxCache`, computed from the schema's extents, not
from usdlight's tessellation) projected with a pinhole model written in the tests. Where a
stage has parts of known colours (UDIM tiles), the pixel at each part's projected centre has
that part's colour.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import SAMPLES
from pxr import Usd, UsdGeom
from test_exposure_framing import _corners, _pinhole

from usdlight.render.images import read_image
from usdlight.render.prepare import render_scene
from usdlight.render.run import render_stage
from usdlight.scene.extract import scene_from_stage
from usdlight.stage import open_stage

pytestmark = pytest.mark.render

SIZE = (160, 120)
EDGE_PX = 1.5
"""Covered pixels (centres inside a silhouette) may stop up to a pixel and a half short of the
projected extremes: half a pixel for the sampling, one for a tessellated curve's chord."""

STAGES = {
    # stage: whether its drawing reaches its box's projected extremes (true of flat and
    # box-shaped assets; a row of round gprims ends inside its box's corners). Skinned meshes
    # are left out: USD's bounds are the bind pose's (tests/test_sources.py checks the pose).
    "clean/gprims.usda": False,
    "clean/chess_instancers.usda": True,
    "clean/native_instances.usda": True,
    "clean/mtlx_reference.usda": True,
    "prod/udim_tiles.usda": True,
    "prod/textured_transform.usda": True,
    "prod/mtlx_reference.usda": True,
    "stg/bad_up_axis.usda": False,  # a town: the plane and the towers peak at other depths
}


def _render(rel: str, tmp_path: Path) -> tuple[np.ndarray, np.ndarray, object]:
    stage = str(SAMPLES / rel)
    w, h = SIZE
    result = render_stage(stage, str(tmp_path), ("reference",), width=w, height=h, exr=True)
    assert result.empty_reason is None, result.summary()
    pixels, _ = read_image(result.files["reference"][1])
    scene = scene_from_stage(open_stage(stage))
    camera = render_scene(scene, w, h, sorted(c.path for c in scene.cameras)[0]
                          if scene.cameras else None).camera  # fmt: skip
    return pixels[..., :3], pixels[..., 3] > 0, camera


def _usd_bounds(rel: str) -> tuple[np.ndarray, np.ndarray]:
    stage = Usd.Stage.Open(str(SAMPLES / rel))
    cache = UsdGeom.BBoxCache(Usd.TimeCode.EarliestTime(), [UsdGeom.Tokens.default_])
    box = cache.ComputeWorldBound(stage.GetPseudoRoot()).ComputeAlignedRange()
    return np.array(box.GetMin(), dtype=float), np.array(box.GetMax(), dtype=float)


@pytest.mark.parametrize("rel", sorted(STAGES))
def test_covered_pixels_lie_in_the_projected_usd_bounds(rel: str, tmp_path: Path) -> None:
    _, covered, camera = _render(rel, tmp_path)
    lo, hi = _usd_bounds(rel)
    xy = _pinhole(camera, *SIZE, _corners(lo, hi))  # type: ignore[arg-type]
    x0, x1 = max(xy[:, 0].min(), 0.0), min(xy[:, 0].max(), SIZE[0])
    y0, y1 = max(xy[:, 1].min(), 0.0), min(xy[:, 1].max(), SIZE[1])
    cols, rows = np.flatnonzero(covered.any(axis=0)), np.flatnonzero(covered.any(axis=1))
    assert cols.size > 0
    # nothing is drawn outside USD's bounds (pixel centres, half a pixel of sampling) ...
    assert cols[0] + 0.5 >= x0 - 0.5
    assert cols[-1] + 0.5 <= x1 + 0.5
    assert rows[0] + 0.5 >= y0 - 0.5
    assert rows[-1] + 0.5 <= y1 + 0.5
    # ... and the drawing reaches them on the axis the automatic camera fits (a stage camera
    # frames as its author chose: there the bounds' far side may lie off screen)
    if camera.source == "auto" and STAGES[rel]:
        reach_x = cols[0] - x0 <= EDGE_PX and x1 - (cols[-1] + 1) <= EDGE_PX
        reach_y = rows[0] - y0 <= EDGE_PX and y1 - (rows[-1] + 1) <= EDGE_PX
        assert reach_x or reach_y, (cols[[0, -1]], rows[[0, -1]], (x0, x1, y0, y1))


def _colour_at(rgb: np.ndarray, camera: object, point: tuple[float, float, float]) -> np.ndarray:
    x, y = _pinhole(camera, *SIZE, np.array([point]))[0]  # type: ignore[arg-type]
    return rgb[int(y), int(x)]


def test_udim_tiles_show_their_own_colours(tmp_path: Path) -> None:
    """Quad i spans x in [i, i + 1] at y = 0 and reads tile (1001, 1002, 1011)[i], coloured
    red, green and blue (sample_stages/generate.py)."""
    rgb, _, camera = _render("prod/udim_tiles.usda", tmp_path)
    for i, channel in enumerate((0, 1, 2)):
        c = _colour_at(rgb, camera, (i + 0.5, 0.0, 0.5))
        assert int(np.argmax(c)) == channel, (i, c)
        assert c[channel] > 10 * max(np.delete(c, channel).max(), 1e-6), (i, c)


def test_render_says_what_the_texture_means_cost(tmp_path: Path) -> None:
    """The textured stage's texture runs from white through black, red and blue: its mean
    colour cannot match most pixels, and the summary says how far it is. An untextured stage
    says nothing about it."""
    stage = str(SAMPLES / "prod/textured_transform.usda")
    result = render_stage(stage, str(tmp_path / "t"), ("reference",), width=64, height=48)
    cost = result.texture_mean_cost
    assert cost is not None
    assert cost["pixels"] == result.covered_pixels["reference"]
    assert cost["within_1_lsb"] < 0.5
    assert cost["worst_lsb"] >= 20
    assert "textures read as their means" in result.summary()
    plain = render_stage(str(SAMPLES / "clean/showcase.usda"), str(tmp_path / "p"),
                         ("reference",), width=32, height=32)  # fmt: skip
    assert plain.texture_mean_cost is None
    assert "textures read as their means" not in plain.summary()
