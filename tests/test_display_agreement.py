"""Agreement measured where the user looks (issue 16).

`usdlight.render.compare` on images whose figures are worked out by hand; then the target:
Phong within 1 display LSB of the reference on >= 99.9 % of the covered pixels of every
sample stage and every corpus stage, measured on the display-encoded 8-bit images the PNGs
hold (auto exposure from the reference, the un-tone-mapped sRGB view: what `usdlight render`
writes by default); and the lit sphere of the issue, where an 8-bit *linear* read-back bands
the shadows and the Float32 one does not.

Size. The stages are drawn at `SIZE` x `SIZE`. A preview misses the reference in two ways:
float32 arithmetic rounding across a code-value boundary (a per-pixel property, the same
share of pixels at any size) and a pixel on a silhouette fold or a shared edge where the
preview's rasterizer and the G-buffer's pick different triangles (a share that falls as the
size grows: the edges scale with the size, the covered pixels with its square). So a small
image is the harder test of the share, as long as the smallest stage still covers enough
pixels for 0.1 % to be a pixel: at 256x256 every corpus and sample stage that draws anything
covers at least ~650 pixels (the issue's own measurement is at 256x256 too), and all of them
render in well under a minute on 2 cores.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import CORPUS, SAMPLES, corpus_entry_stages, corpus_or_skip

from usdlight.render.compare import RELATIVE_ERROR_FLOOR, ImageError, errors_by_id, image_error

SIZE = 256
"""Width and height of the agreement renders (see the module docs for why)."""
TARGET = 0.999
"""Issue 16: Phong within 1 display LSB of the reference on >= 99.9 % of covered pixels."""


def _pair() -> tuple[np.ndarray, ...]:
    """A 2x2 image against its reference: pixel (0, 0) exact, (0, 1) off by 1 code value in
    green, (1, 0) off by 3 in blue and (1, 1) not covered by the preview."""
    ref = np.full((2, 2, 3), 100, np.uint8)
    img = ref.copy()
    img[0, 1, 1] = 101
    img[1, 0, 2] = 97
    img[1, 1] = 0  # uncovered: must not count
    ref_lin = np.full((2, 2, 3), 0.5)
    lin = ref_lin.copy()
    lin[0, 1, 1] = 0.51
    lin[1, 0, 2] = 0.47
    lin[1, 1] = 9.0
    covered = np.array([[True, True], [True, False]])
    ref_covered = np.ones((2, 2), bool)
    return img, ref, lin, ref_lin, covered, ref_covered


def test_image_error_by_hand() -> None:
    e = image_error(*_pair())
    assert e.pixels == 3
    assert e.max_lsb == 3.0
    assert e.mean_lsb == pytest.approx((0 + 1 + 3) / 3)
    assert e.frac_over_1lsb == pytest.approx(1 / 3)  # only the 3-LSB pixel is beyond 1
    assert e.frac_over_tol == pytest.approx(1 / 3)
    # 9 channel values, two of them off by 0.01 and 0.03
    assert e.rmse_linear == pytest.approx(math.sqrt((0.01**2 + 0.03**2) / 9))
    assert e.max_rel_linear == pytest.approx(0.03 / 0.5)
    assert e.to_dict() == {
        "max_lsb": 3.0,
        "mean_lsb": e.mean_lsb,
        "frac_over_1lsb": e.frac_over_1lsb,
        "rmse_linear": e.rmse_linear,
        "max_rel_linear": e.max_rel_linear,
    }


def test_tolerance_and_mask() -> None:
    e = image_error(*_pair(), tolerance_lsb=3)
    assert e.frac_over_tol == 0.0
    assert e.within_tol == 1.0
    assert e.frac_over_1lsb == pytest.approx(1 / 3)  # the CONTRACT key keeps its meaning
    one = image_error(*_pair(), mask=np.array([[False, True], [False, False]]))
    assert (one.pixels, one.max_lsb, one.frac_over_1lsb) == (1, 1.0, 0.0)


def test_nothing_common_is_nan_never_a_success() -> None:
    img, ref, lin, ref_lin, covered, _ = _pair()
    e = image_error(img, ref, lin, ref_lin, covered, np.zeros((2, 2), bool))
    assert e.pixels == 0
    assert all(math.isnan(v) for v in e.to_dict().values())
    assert math.isnan(e.within_1lsb)


def test_relative_error_floor_near_black() -> None:
    ref = np.zeros((1, 2, 3), np.uint8)
    ref_lin = np.array([[[0.0, 0.0, 0.0], [0.2, 0.2, 0.2]]])
    lin = ref_lin + 1e-4  # an invisible gap at black, 0.05 % at 0.2
    e = image_error(ref, ref, lin, ref_lin, np.ones((1, 2), bool), np.ones((1, 2), bool))
    assert e.max_rel_linear == pytest.approx(1e-4 / RELATIVE_ERROR_FLOOR)
    assert pytest.approx(3.035e-4, rel=1e-3) == RELATIVE_ERROR_FLOOR  # sRGB code 1 at black


def test_errors_by_id_is_image_error_on_a_mask() -> None:
    pair = _pair()
    ids = np.array([[0, 1], [1, -1]])
    per = errors_by_id(*pair, ids)
    assert sorted(per) == [0, 1]
    assert per[0] == image_error(*pair, mask=ids == 0)
    assert (per[0].pixels, per[0].max_lsb) == (1, 0.0)
    assert (per[1].pixels, per[1].max_lsb, per[1].mean_lsb) == (2, 3.0, 2.0)
    absent = errors_by_id(*pair, ids, ids=[7])[7]
    assert isinstance(absent, ImageError)
    assert absent.pixels == 0


def test_shapes_and_types_are_checked() -> None:
    img, ref, lin, ref_lin, covered, ref_covered = _pair()
    with pytest.raises(ValueError, match="uint8"):
        image_error(img.astype(np.float64), ref, lin, ref_lin, covered, ref_covered)
    with pytest.raises(ValueError, match="shape"):
        image_error(img[:1], ref, lin, ref_lin, covered, ref_covered)


# --------------------------------------------------------------------------- every stage


def _sample_stages() -> list[str]:
    return sorted(str(p.relative_to(SAMPLES)) for p in SAMPLES.rglob("*.usd*")
                  if p.suffix in (".usd", ".usda", ".usdc", ".usdz"))  # fmt: skip


def phong_error(stage: str, renderer: Any, size: int = SIZE) -> tuple[ImageError, str]:
    """Phong against the reference as `usdlight render` measures it: the stage's camera,
    exposure from the reference, both encoded by `images.to_display` (the PNG's pixels).
    Skips a stage that does not open or draws nothing (there is nothing to agree on)."""
    from usdlight.render.images import apply_exposure, auto_exposure, to_display
    from usdlight.render.reference import render_reference
    from usdlight.render.run import prepare_stage
    from usdlight.stage import StageOpenError

    try:
        rs, _ = prepare_stage(stage, size, size)
    except StageOpenError as exc:
        pytest.skip(f"{stage} does not open as a stage ({exc.reason}): nothing to render")
    ref, ref_covered, _ = render_reference(rs, measure_mean=False)
    if not ref_covered.any():
        pytest.skip(f"{stage} draws nothing at {size}x{size}: nothing to agree on")
    ev, _ = auto_exposure(ref, ref_covered)
    image, covered, info = renderer.render(rs, "phong")
    a, r = apply_exposure(image, ev), apply_exposure(ref, ev)
    return image_error(to_display(a), to_display(r), a, r, covered, ref_covered), info["route"]


def _check(stage: str, renderer: Any) -> None:
    e, route = phong_error(stage, renderer)
    assert e.pixels > 0
    # the share beyond 1 display LSB, the worst pixel and the route, for whoever reads a miss
    assert e.within_1lsb >= TARGET, (stage, route, e.frac_over_1lsb, e.max_lsb, e.pixels)
    assert e.rmse_linear < 1e-2, (stage, route, e.rmse_linear)


@pytest.mark.render
@pytest.mark.parametrize("rel", _sample_stages())
def test_phong_agrees_on_every_sample_stage(rel: str, renderer: Any) -> None:
    _check(str(SAMPLES / rel), renderer)


@pytest.fixture(scope="module")
def corpus_stages() -> list[str]:
    corpus_or_skip()
    return corpus_entry_stages()


@pytest.mark.render
@pytest.mark.corpus
@pytest.mark.parametrize("k", range(len(corpus_entry_stages()) or 1))
def test_phong_agrees_on_every_corpus_stage(k: int, corpus_stages: list[str],
                                            renderer: Any) -> None:  # fmt: skip
    if k >= len(corpus_stages):
        pytest.skip("the corpus MANIFEST.md lists no stage")
    _check(str(CORPUS / corpus_stages[k]), renderer)


def test_every_sample_stage_is_listed() -> None:
    stages = _sample_stages()
    assert len(stages) > 50  # the parametrization above saw the sample tree
    assert "clean/showcase.usda" in stages


# --------------------------------------------------------------------------- the lit sphere


def lit_sphere(size: int) -> Any:
    """A smooth UV sphere (64 x 32 segments) under one directional light and a camera 6
    units away: the issue's lit sphere, its unlit half falling off to black."""
    from usdlight.scene.lights import NormalizedLight
    from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

    nu, nv = 64, 32
    u = np.linspace(0.0, 2.0 * np.pi, nu + 1)
    v = np.linspace(0.0, np.pi, nv + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    p = np.stack([np.sin(vv) * np.cos(uu), np.cos(vv), np.sin(vv) * np.sin(uu)], axis=-1)
    a, b, c, d = p[:-1, :-1], p[1:, :-1], p[1:, 1:], p[:-1, 1:]
    tris = np.concatenate([np.stack([a, c, b], 2), np.stack([a, d, c], 2)]).reshape(-1, 3, 3)
    edge = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    keep = np.linalg.norm(edge, axis=1) > 1e-12
    tris, edge = tris[keep], edge[keep]
    face_n = edge / np.linalg.norm(edge, axis=1)[:, None]
    m = tris.shape[0]
    mesh = RenderMesh("/Sphere", tris, tris.copy(), face_n, tris.mean(axis=1),
                      np.zeros(m, np.int64), np.arange(m))  # fmt: skip
    material = ShadingMaterial("/Clay", (0.6, 0.5, 0.4), (0.6, 0.5, 0.4), (0.3,) * 3, 20.0, 80.0)
    sun = NormalizedLight("/Sun", 0, "DistantLight", "directional", (0.9, 0.9, 0.9),
                          direction=(0.48, -0.57, -0.67))  # fmt: skip
    camera = Camera((0.0, 0.0, 6.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 23.7, 0.1, 100.0)
    return RenderScene("lit sphere", (mesh,), (material,), (sun,), (0.0, 0.0, 0.0), camera,
                       size, size)  # fmt: skip


@pytest.mark.render
def test_lit_sphere_float_readback_removes_the_banding(renderer: Any) -> None:
    from usdlight.render.images import to_display
    from usdlight.render.reference import render_reference

    rs = lit_sphere(256)
    ref, ref_covered, _ = render_reference(rs)
    assert ref_covered.sum() > 0.3 * 256 * 256
    figures = {}
    for float_output in (False, True):
        image, covered, _ = renderer.render(rs, "phong", float_output=float_output)
        figures[float_output] = image_error(to_display(image), to_display(ref), image, ref,
                                            covered, ref_covered)  # fmt: skip
    rgba8, flt = figures[False], figures[True]
    # 8-bit linear levels, encoded afterwards: dark tones jump several display steps, on
    # ten times the share of pixels the target allows
    assert rgba8.frac_over_1lsb > 10 * (1 - TARGET), rgba8
    assert rgba8.max_lsb >= 3, rgba8
    # the Float32 buffer, encoded once: within 1 display LSB everywhere it matters
    assert flt.within_1lsb >= TARGET, flt
    assert flt.max_lsb <= 1, flt
    assert flt.rmse_linear < 1e-4, flt
