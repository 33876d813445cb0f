"""`usdlight render`: every mode writes an image, previews agree with the reference."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from conftest import CORPUS, SAMPLES, corpus_entry_stages, corpus_or_skip

from usdlight.cli import main
from usdlight.render.run import MODES, render_stage

pytestmark = pytest.mark.render


def _digest(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_render_all_modes_of_the_showcase(tmp_path: Path) -> None:
    from usdlight.render.images import read_image

    result = render_stage(str(SAMPLES / "clean/showcase.usda"), str(tmp_path), MODES,
                          width=96, height=64, exr=True)  # fmt: skip
    assert result.camera == "/World/Camera"  # the stage's own camera by default
    assert set(result.files) == set(MODES)
    for mode, files in result.files.items():
        png, exr = (Path(f) for f in files)
        pixels, meta = read_image(png)
        assert pixels.shape == (64, 96, 3)
        assert meta["usdlight:mode"] == mode
        linear, exr_meta = read_image(exr)
        assert exr_meta["usdlight:camera"] == "/World/Camera"
        assert linear.shape[:2] == (64, 96)
    # MODEL.md §5 on the GPU, per fragment: within 1 display LSB of the float64 reference,
    # measured on the PNGs themselves
    phong = result.agreement["phong"]
    assert phong.pixels > 0
    assert phong.within_1lsb >= 0.999
    png = {m: read_image(result.files[m][0])[0].astype(int) for m in ("phong", "reference")}
    alpha = {m: read_image(result.files[m][1])[0][..., 3] > 0 for m in ("phong", "reference")}
    both = alpha["phong"] & alpha["reference"]
    assert phong.pixels == int(both.sum())
    assert phong.max_lsb == np.abs(png["phong"] - png["reference"]).max(axis=2)[both].max()
    # timings: a warm and a first-image figure per preview, the start-up once
    assert result.startup_seconds is not None
    assert set(result.first_image_seconds) == set(MODES)
    assert all(result.seconds[m] > 0.0 for m in MODES)


def test_render_is_deterministic(tmp_path: Path) -> None:
    stage = str(SAMPLES / "clean/showcase.usda")
    a = render_stage(stage, str(tmp_path / "a"), MODES, width=48, height=48)
    b = render_stage(stage, str(tmp_path / "b"), MODES, width=48, height=48)
    for mode in MODES:
        assert _digest(a.files[mode][0]) == _digest(b.files[mode][0]), mode


def test_render_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stage = str(SAMPLES / "clean/minimal_triangle.usda")
    argv = ["render", stage, "--output", str(tmp_path), "--size", "32x24", "--mode", "phong"]
    assert main(argv) == 0
    assert (tmp_path / "minimal_triangle.phong.png").is_file()
    assert "phong" in capsys.readouterr().out
    assert main(["render", stage, "--output", str(tmp_path), "--size", "0x5"]) == 2
    assert main(["render", stage, "--output", str(tmp_path), "--camera", "/Nope"]) == 2


def test_render_an_empty_stage(tmp_path: Path) -> None:
    empty = tmp_path / "empty.usda"
    empty.write_text('#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n')
    result = render_stage(str(empty), str(tmp_path / "out"), MODES, width=8, height=8)
    assert set(result.files) == set(MODES)


def test_mesh_with_nan_points_is_excluded(tmp_path: Path) -> None:
    stage = tmp_path / "nan.usda"
    stage.write_text(
        '#usda 1.0\n(\n    upAxis = "Y"\n    metersPerUnit = 1\n)\n'
        'def Mesh "Bad"\n{\n    uniform token subdivisionScheme = "none"\n'
        "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0, 1, 2]\n"
        "    point3f[] points = [(0, 0, 0), (nan, 0, 0), (0, 1, 0)]\n}\n"
    )
    result = render_stage(str(stage), str(tmp_path / "out"), ("reference", "phong"),
                          width=8, height=8)  # fmt: skip
    assert any("/Bad" in e for e in result.excluded)


@pytest.mark.corpus
@pytest.mark.slow
def test_every_corpus_stage_renders(tmp_path: Path) -> None:
    corpus_or_skip()
    for i, rel in enumerate(corpus_entry_stages()):
        result = render_stage(str(CORPUS / rel), str(tmp_path / str(i)), MODES,
                              width=48, height=32)  # fmt: skip
        assert set(result.files) == set(MODES), rel
