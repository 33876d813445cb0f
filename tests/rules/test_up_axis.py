"""STG006 up-axis-suspect: the ground the geometry stands on disagrees with `upAxis`.

Areas and shares are worked out by hand from the boxes and planes written here."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from conftest import CORPUS, corpus_entry_stages, corpus_or_skip

import usdlight.rules.stage as stage_rules
from usdlight.engine import lint_file
from usdlight.findings import StageResult

Lint = Callable[..., StageResult]

# Unit cube corners, faces counter-clockwise seen from outside (rightHanded, outward).
CUBE_POINTS = [(x, y, z) for z in (0, 1) for y in (0, 1) for x in (0, 1)]
CUBE_FACES = [
    (0, 2, 3, 1),  # -Z
    (4, 5, 7, 6),  # +Z
    (0, 1, 5, 4),  # -Y
    (2, 6, 7, 3),  # +Y
    (0, 4, 6, 2),  # -X
    (1, 3, 7, 5),  # +X
]


def _fmt(points: list[tuple[float, float, float]]) -> str:
    return ", ".join(f"({x:g}, {y:g}, {z:g})" for x, y, z in points)


def _mesh(name: str, points: list[tuple[float, float, float]], faces: list[tuple[int, ...]],
          extra: str = "") -> str:  # fmt: skip
    counts = ", ".join(str(len(f)) for f in faces)
    indices = ", ".join(str(i) for f in faces for i in f)
    return (
        f'def Mesh "{name}"\n{{\n    uniform token subdivisionScheme = "none"\n'
        f"    int[] faceVertexCounts = [{counts}]\n    int[] faceVertexIndices = [{indices}]\n"
        f"    point3f[] points = [{_fmt(points)}]\n{extra}}}\n"
    )


def _box(name: str, lo: tuple[float, float, float], size: tuple[float, float, float]) -> str:
    pts = [(lo[0] + x * size[0], lo[1] + y * size[1], lo[2] + z * size[2])
           for x, y, z in CUBE_POINTS]  # fmt: skip
    return _mesh(name, pts, CUBE_FACES)


def _ground(name: str, half: float, up: str, extra: str = "", flip: bool = False) -> str:
    if up == "Y":
        pts = [(-half, 0, half), (half, 0, half), (half, 0, -half), (-half, 0, -half)]
    else:
        pts = [(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)]
    face = (3, 2, 1, 0) if flip else (0, 1, 2, 3)
    return _mesh(name, pts, [face], extra)


def _stage(up_axis: str, body: str) -> str:
    return f'#usda 1.0\n(\n    upAxis = "{up_axis}"\n    metersPerUnit = 1\n)\n{body}'


# A Y-up town: water 20 x 20 (area 400) at y = 0 facing +Y, a 2 x 6 x 2 tower (area 56) and a
# 4 x 2 x 4 hall (area 64) standing on it. Ground along +Y: the water only (box bottoms face
# -Y), 400 / 520 = 0.7692. Along +Z no face lies in the lowest tenth of z facing +Z.
Y_TOWN = (_ground("Water", 10.0, "Y") + _box("Tower", (-4.0, 0.0, -4.0), (2.0, 6.0, 2.0))
          + _box("Hall", (1.0, 0.0, 1.0), (4.0, 2.0, 4.0)))  # fmt: skip
# The same town built Z-up.
Z_TOWN = (_ground("Water", 10.0, "Z") + _box("Tower", (-4.0, -4.0, 0.0), (2.0, 2.0, 6.0))
          + _box("Hall", (1.0, 1.0, 0.0), (4.0, 4.0, 2.0)))  # fmt: skip


def _stg006(result: StageResult) -> list[Any]:
    return [f for f in result.findings if f.code == "STG006"]


@pytest.mark.parametrize(("tagged", "town"), [("Y", Y_TOWN), ("Z", Z_TOWN)])
def test_a_correctly_tagged_town_is_quiet(lint_text: Lint, tagged: str, town: str) -> None:
    assert _stg006(lint_text(_stage(tagged, town))) == []


def test_a_y_up_town_tagged_z_is_reported_with_its_evidence(lint_text: Lint) -> None:
    (finding,) = _stg006(lint_text(_stage("Z", Y_TOWN)))
    assert finding.severity.value == "warning"
    data = finding.data
    assert data["tagged_axis"] == "Z"
    assert data["suggested_axis"] == "Y"
    assert data["ground_share"] == {"X": 0.0, "Y": round(400 / 520, 4), "Z": 0.0}
    assert data["bounds"] == {"lo": [-10.0, 0.0, -10.0], "hi": [10.0, 6.0, 10.0]}
    assert data["extent"] == [20.0, 6.0, 20.0]
    assert data["faces_examined"] == 13
    assert 'upAxis = "Y"' in (finding.fix or "")


def test_a_z_up_town_tagged_y_is_reported(lint_text: Lint) -> None:
    (finding,) = _stg006(lint_text(_stage("Y", Z_TOWN)))
    assert finding.data["suggested_axis"] == "Z"
    assert finding.data["ground_share"]["Z"] == round(400 / 520, 4)


def test_a_lone_plane_proves_nothing(lint_text: Lint) -> None:
    # A plane facing +Y tagged Z: could be a floor or a wall; nothing rises from it.
    assert _stg006(lint_text(_stage("Z", _ground("Card", 5.0, "Y")))) == []


def test_a_small_floor_with_a_tall_fin_is_not_judged(lint_text: Lint) -> None:
    # Floor 2 x 2 facing +Y, a 0.1 x 3 x 0.1 post: the bounds are 3 tall and 2 wide along Z,
    # not flat along Y (3 > 0.5 * 2), so either reading is plausible.
    body = _ground("Floor", 1.0, "Y") + _box("Post", (0.0, 0.0, 0.0), (0.1, 3.0, 0.1))
    assert _stg006(lint_text(_stage("Z", body))) == []


def test_winding_and_orientation_decide_what_faces_up(lint_text: Lint) -> None:
    # The water wound clockwise seen from +Y faces down: not a ground, so no finding ...
    down = _ground("Water", 10.0, "Y", flip=True) + _box("Tower", (-4.0, 0.0, -4.0),
                                                          (2.0, 6.0, 2.0))  # fmt: skip
    assert _stg006(lint_text(_stage("Z", down))) == []
    # ... but the same winding under orientation = leftHanded faces up again.
    left = _ground("Water", 10.0, "Y", '    uniform token orientation = "leftHanded"\n',
                   flip=True) + _box("Tower", (-4.0, 0.0, -4.0), (2.0, 6.0, 2.0))  # fmt: skip
    (finding,) = _stg006(lint_text(_stage("Z", left)))
    assert finding.data["ground_share"]["Y"] == round(400 / 456, 4)


def test_large_meshes_are_sampled_evenly(lint_text: Lint, monkeypatch: pytest.MonkeyPatch) -> None:
    # A 10 x 10 grid of unit quads (area 100) at y = 0 facing +Y and a 2 x 3 x 2 box (area 32).
    # With at most 10 faces examined per mesh the grid is strided by 10: 10 faces stand for
    # 100, the box's 6 faces are all examined: share 100 / 132 exactly as without sampling.
    n = 10
    pts = [(float(x), 0.0, float(-z)) for z in range(n + 1) for x in range(n + 1)]
    quads = [(z * (n + 1) + x, z * (n + 1) + x + 1, (z + 1) * (n + 1) + x + 1,
              (z + 1) * (n + 1) + x) for z in range(n) for x in range(n)]  # fmt: skip
    body = _mesh("Grid", pts, quads) + _box("Box", (1.0, 0.0, -3.0), (2.0, 3.0, 2.0))
    monkeypatch.setattr(stage_rules, "UP_AXIS_MAX_FACES", 10)
    (finding,) = _stg006(lint_text(_stage("Z", body)))
    assert finding.data["faces_examined"] == 10 + 6
    assert finding.data["ground_share"]["Y"] == round(100 / 132, 4)


@pytest.mark.corpus
def test_no_correctly_tagged_corpus_stage_is_reported() -> None:
    """Every corpus stage was read by hand: their upAxis matches their geometry (the Y-up
    cards of TextureTransformTest and all_files face +Z, but nothing stands on them)."""
    corpus_or_skip()
    fired = [rel for rel in corpus_entry_stages()
             if any(f.code == "STG006" for f in lint_file(str(CORPUS / rel)).findings)]  # fmt: skip
    assert fired == []
