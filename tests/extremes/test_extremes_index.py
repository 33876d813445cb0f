"""Issue 16's list of extremes, ticked off against the tests of this folder.

Each entry is one bullet of the issue ("Numerical stability at the extremes") and the
prefix every test of that bullet's name starts with; a bullet without a test, or a test
that belongs to no bullet, fails here. The subjects each bullet is checked on are in the
test names' suffixes (`_model`, `_normalizer`, `_mesh_checks`, `_vectors`, ...).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

FOLDER = Path(__file__).resolve().parent

ISSUE_16: dict[str, tuple[str, ...]] = {
    "normals of length 1 ± 1e-7": ("test_normals_length_1_pm_1e7",),
    "normals near zero": ("test_normals_near_zero",),
    "normals non-finite": ("test_normals_non_finite",),
    "n·l = ±1e-12": ("test_n_dot_l_pm_1e12",),
    "R·e slightly above 1 from rounding": ("test_r_dot_e_above_1_from_rounding",),
    "l = −e": ("test_l_equals_minus_e",),
    "p from 0 to 1e6": ("test_exponent_p_",),
    "roughness 0 and 1": ("test_roughness_0_and_1",),
    "light distance 1e-9 and 1e9": ("test_light_distance_1e_9_and_1e9", "test_light_sizes_"),
    "float32 positions at 1e7 units from the origin": (
        "test_float32_positions_1e7_from_the_origin",
    ),
    "cone 1e-6° and 179.999°": ("test_cone_1e_6",),
    "colours 0 and 1e30": ("test_colours_0_and_1e30",),
    "exposure ±50": ("test_exposure_pm_50",),
    "metersPerUnit 1e-9 and 1e9": ("test_meters_per_unit_1e_9_and_1e9",),
    "float32 path: float32 normals": ("test_float32_normals_", "test_float32_lengths_"),
    "float32 path: the GLSL shader": ("test_float32_glsl_", "test_float32_cone_limit_"),
}
"""Bullet -> the name prefixes of its tests."""


def _tests() -> list[str]:
    names = []
    for path in sorted(FOLDER.glob("test_extremes_*.py")):
        if path.name == Path(__file__).name:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names += [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    return [n for n in names if n.startswith("test_")]


@pytest.mark.parametrize("bullet", list(ISSUE_16))
def test_every_extreme_of_issue_16_has_a_test(bullet: str) -> None:
    found = [t for t in _tests() if t.startswith(ISSUE_16[bullet])]
    assert found, f"no test covers {bullet!r}"


def test_every_test_covers_an_extreme_of_issue_16() -> None:
    prefixes = tuple(p for group in ISSUE_16.values() for p in group)
    stray = [t for t in _tests() if not t.startswith(prefixes)]
    assert stray == [], "name these after the issue's extreme they cover"
