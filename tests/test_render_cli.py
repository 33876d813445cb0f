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
    # timings: a first-image figure per preview (the warm re-renders are opt-in), the
    # start-up once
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


def test_render_one_image_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from usdlight.render.images import read_image

    stage = str(SAMPLES / "clean/minimal_triangle.usda")
    png, exr = tmp_path / "one.png", tmp_path / "sub" / "tri.exr"
    assert main(["render", stage, "--output", str(png), "--size", "32x24"]) == 0
    out = capsys.readouterr().out
    assert "phong" in out  # the default mode of a file output
    pixels, meta = read_image(png)
    assert pixels.shape == (24, 32, 3)
    assert meta["usdlight:mode"] == "phong"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.png"]  # that one file only
    exr.parent.mkdir()
    assert main(["render", stage, "--output", str(exr), "--size", "32x24",
                 "--mode", "reference"]) == 0  # fmt: skip
    linear, meta = read_image(exr)
    assert linear.shape == (24, 32, 4)  # RGB and the coverage as alpha
    assert meta["usdlight:mode"] == "reference"
    assert [p.name for p in exr.parent.iterdir()] == ["tri.exr"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--mode", "all"], "give one --mode"),
        (["--mode", "flat", "--mode", "phong"], "give one --mode"),
        (["--exr"], "--exr needs a folder"),
    ],
)
def test_render_one_image_file_refuses_what_it_cannot_write(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    stage = str(SAMPLES / "clean/minimal_triangle.usda")
    assert main(["render", stage, "--output", str(tmp_path / "x.png"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1
    assert not (tmp_path / "x.png").exists()
    assert main(["render", stage, "--output", str(tmp_path / "no" / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_render_summary_reads_well(tmp_path: Path) -> None:
    result = render_stage(str(SAMPLES / "clean/showcase.usda"), str(tmp_path), MODES,
                          width=64, height=48)  # fmt: skip
    lines = result.summary().splitlines()
    assert lines[1].startswith("  VTK start-up ")
    phong = next(line for line in lines if line.startswith("  phong "))
    e = result.agreement["phong"]
    assert " ms first image " in phong
    assert " ms warm" not in phong
    # the agreement in the user's units: display LSB, then the linear figures
    assert f"% within 1 display LSB, worst {e.max_lsb:.0f}; linear RMSE " in phong
    assert f"max rel {e.max_rel_linear:.1e}" in phong
    ref = next(line for line in lines if line.startswith("  reference "))
    assert "one render" in ref
    assert ref.index(str(tmp_path)) == phong.index(str(tmp_path))  # the paths line up
    warm = render_stage(str(SAMPLES / "clean/showcase.usda"), str(tmp_path / "warm"),
                        ("phong", "reference"), width=64, height=48, warm=True)  # fmt: skip
    assert warm.warm
    assert not result.warm
    lines = warm.summary().splitlines()
    phong = next(line for line in lines if line.startswith("  phong "))
    assert " ms warm, " in phong
    assert " ms first " in phong
    ref = next(line for line in lines if line.startswith("  reference "))
    assert ref.index(str(tmp_path)) == phong.index(str(tmp_path))  # still lined up


def test_agreement_text_never_rounds_up_to_all() -> None:
    from usdlight.render.compare import ImageError
    from usdlight.render.run import agreement_text

    almost = ImageError(2.0, 0.01, 4e-5, 1.0, 2.1e-4, 3e-3, 100_000, 4e-5)
    assert agreement_text(almost) == (
        "99.99 % within 1 display LSB, worst 2; linear RMSE 2.1e-04, max rel 3.0e-03"
    )
    every = ImageError(1.0, 0.5, 0.0, 1.0, 1e-6, 1e-5, 10, 0.0)
    assert agreement_text(every).startswith("100.00 % within 1 display LSB, worst 1;")
