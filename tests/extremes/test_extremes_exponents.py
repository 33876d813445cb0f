"""Issue 16's exponent extremes: `p` from 0 to 1e6, and roughness 0 and 1.

Over the shading model (`shade`, `specular_normalization`) and the material normalizer
(`usdlight.scene.materials`: `blinn_exponent`, `preview_to_phong`, `maya_blinn_exponent`,
`normalize_material` through a stage). The continuity bounds:

* the lobe `S(p) = b^p` for a base b in [0, 1]: `|dS/dp| = b^p |ln b| <= 1/(e p)` (the
  maximum over b, at b = e^(-1/p)), so `|S(p + d) − S(p)| <= d/(e p)` for d >= 0;
* the energy-normalized lobe `k(p) S(p)`, `k = (p + 2)/2`: `|d(kS)/dp| <= S/2 + k/(e p)`,
  so it moves by at most `d (1/2 + (p + d + 2)/(2 e p))`;
* the normalizer's `p_blinn + 2 = 2/r^4` below the 1e6 cap: roughness `r (1 + δ)` divides
  `p_blinn + 2` by exactly `(1 + δ)^4`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from extremes_support import (
    ROUND,
    assert_light,
    directional,
    examples,
    log_uniform,
    shade_points,
    unit_vectors,
)
from hypothesis import assume, given
from hypothesis import strategies as st

from usdlight.scene.materials import (
    MAX_BLINN_EXPONENT,
    ROUGHNESS_FLOOR,
    MaterialEnv,
    PreviewInputs,
    TextureSample,
    blinn_exponent,
    maya_blinn_exponent,
    normalize_material,
    preview_to_phong,
)
from usdlight.scene.model import Scene
from usdlight.shading.model import specular_normalization

pytestmark = pytest.mark.filterwarnings("error")

UP = np.array([0.0, 0.0, 1.0])
exponents = st.one_of(st.just(0.0), log_uniform(1e-9, 1e6), st.just(1e6))


def lobe(
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    eye: tuple[float, float, float],
    p: float,
    normalized: bool,
    spec: str = "phong",
) -> np.ndarray:
    """The specular lobe alone (k_d = 0, k_s = 1) of one point lit by one directional light."""
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (1.0, 1.0, 1.0), "p": p, "p_blinn": p, "specular": spec}
    return shade_points(
        [(0.0, 0.0, 0.0)],
        [normal],
        np.asarray(eye) * 4.0,
        [directional(toward)],
        energy_normalized=normalized,
        **kw,
    )


# --- p from 0 to 1e6 ----------------------------------------------------------------------------


@examples(200)
@given(
    normal=unit_vectors(min_z=0.5),
    toward=unit_vectors(min_z=0.1),
    eye=unit_vectors(min_z=0.1),
    p=exponents,
    spec=st.sampled_from(["phong", "blinn"]),
)
def test_exponent_p_0_to_1e6_finite_and_bounded(
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    eye: tuple[float, float, float],
    p: float,
    spec: str,
) -> None:
    """Every exponent from 0 to 1e6 gives a finite, non-negative lobe no larger than its
    energy factor `k(p)` (`(p + 2)/2` Phong, `(p + 8)/8` Blinn), since the base is at most
    1; lecture-exact, at most 1."""
    for normalized in (True, False):
        got = lobe(normal, toward, eye, p, normalized, spec)
        assert_light(got)
        cap = float(specular_normalization(p, spec)) if normalized else 1.0
        assert np.max(got) <= cap * (1.0 + 4 * ROUND)


@examples(200)
@given(
    normal=unit_vectors(min_z=0.5),
    toward=unit_vectors(min_z=0.1),
    eye=unit_vectors(min_z=0.1),
    p=log_uniform(1e-6, 1e6),
    rel=st.floats(0.0, 1e-3),
)
def test_exponent_p_0_to_1e6_continuous(
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    eye: tuple[float, float, float],
    p: float,
    rel: float,
) -> None:
    """The lobe is continuous and non-increasing in p: raising p by d = rel · p moves the
    lecture-exact lobe down by at most d/(e p) = rel/e, and the energy-normalized one by at
    most d (1/2 + (p + d + 2)/(2 e p)) (module docstring), plus rounding (a base within a
    few roundings of 1 raised to p errs by p times them)."""
    d = rel * p
    assume(p + d > p or d == 0.0)
    slack = 32 * ROUND * (1.0 + p)
    s0 = lobe(normal, toward, eye, p, False)[0, 0]
    s1 = lobe(normal, toward, eye, p + d, False)[0, 0]
    assert s1 <= s0 + slack
    assert s0 - s1 <= d / (math.e * p) + slack
    k0 = lobe(normal, toward, eye, p, True)[0, 0]
    k1 = lobe(normal, toward, eye, p + d, True)[0, 0]
    k = (p + d + 2.0) / 2.0
    assert abs(k1 - k0) <= d * (0.5 + (p + d + 2.0) / (2.0 * math.e * p)) + slack * k


@examples(100)
@given(normal=unit_vectors(min_z=0.5), toward=unit_vectors(min_z=0.1), eye=unit_vectors(0.1))
def test_exponent_p_0_is_the_limit_of_small_p(
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    eye: tuple[float, float, float],
) -> None:
    """p = 0 (roughness 1) is the limit of p -> 0+ wherever the base b is positive:
    `1 − b^p <= p |ln b|`; where b <= 0 both are exactly 0 (no 0^0 = 1 lobe)."""
    s0 = lobe(normal, toward, eye, 0.0, False)[0, 0]
    tiny = 1e-12
    s_tiny = lobe(normal, toward, eye, tiny, False)[0, 0]
    assert s0 in (0.0, 1.0)
    if s0 == 0.0:
        assert s_tiny == 0.0
    else:
        n, l_dir, e = np.asarray(normal), np.asarray(toward), np.asarray(eye)
        base = float((2.0 * (n @ l_dir) * n - l_dir) @ e)
        assert 1.0 - s_tiny <= tiny * abs(math.log(max(base, 1e-300))) + 4 * ROUND


def test_exponent_p_above_1e6_stays_finite() -> None:
    """Past 1e6, up to infinity (used as 1e300): finite, the peak is k(p) and everything off
    the peak vanishes. NaN and negative exponents count as 0 (a uniform lobe, as p = 0)."""
    on_peak = ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    off_peak = ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.6, 0.8))
    for p in (1e7, 1e100, 1e300, math.inf):
        peak = lobe(*on_peak, p, False)
        assert_light(peak)
        assert np.all(peak == 1.0)
        assert np.all(lobe(*off_peak, p, False) == 0.0)
        assert np.all(np.isfinite(lobe(*on_peak, p, True)))
    for p in (math.nan, -1.0, -math.inf):
        assert np.all(lobe(*off_peak, p, False) == 1.0)


# --- roughness 0 and 1 ---------------------------------------------------------------------------


@examples(200)
@given(r=st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, ROUGHNESS_FLOOR, 1.0])))
def test_roughness_0_and_1_exponents(r: float) -> None:
    """Roughness 0 gives the cap, p_blinn = 1e6 (p = 2.5e5), as does every roughness up to
    (2/(1e6 + 2))^(1/4) = 0.0376; roughness 1 gives exactly 0 (`2/1 − 2`), and so never a
    negative exponent just below 1 (1 − 1e-16 rounds 2/α² − 2 to ±4e-16). Between, the
    exponent is the formula's."""
    pb = blinn_exponent(r)
    terms = preview_to_phong(PreviewInputs(roughness=r))
    assert 0.0 <= pb <= MAX_BLINN_EXPONENT
    assert terms.p_blinn == pb
    assert terms.p == pb / 4.0
    if r >= 1.0:
        assert pb == 0.0
    cap_roughness = (2.0 / (MAX_BLINN_EXPONENT + 2.0)) ** 0.25
    if r <= cap_roughness * (1.0 - 1e-12):
        assert pb == MAX_BLINN_EXPONENT
    elif r >= cap_roughness * (1.0 + 1e-12):
        expected = 2.0 / (max(r, ROUGHNESS_FLOOR) ** 4) - 2.0
        assert pb == pytest.approx(max(expected, 0.0), rel=1e-12, abs=1e-12)


@examples(200)
@given(r=st.floats(0.0, 1.0), rel=st.floats(0.0, 1e-3))
def test_roughness_0_and_1_exponent_is_continuous(r: float, rel: float) -> None:
    """The exponent is continuous and non-increasing in roughness; below the cap,
    `p_blinn + 2 = 2/r^4` exactly, so raising r to r (1 + rel) divides `p_blinn + 2` by
    (1 + rel)^4 (to rounding), and the ratio never exceeds it anywhere (the cap and the
    floor only flatten it)."""
    r1 = min(r * (1.0 + rel), 1.0)
    a, b = blinn_exponent(r), blinn_exponent(r1)
    assert b <= a
    ratio = (a + 2.0) / (b + 2.0)
    assert ratio <= (1.0 + rel) ** 4 * (1.0 + 16 * ROUND)


@examples(100)
@given(e=st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 1e-300, 1.0])))
def test_roughness_0_and_1_maya_eccentricity(e: float) -> None:
    """Maya blinn's eccentricity is its roughness: 0 gives the cap (no division by 0),
    1 gives exactly 0, and every value between a finite exponent in [0, 1e6]."""
    pb = maya_blinn_exponent(e)
    assert 0.0 <= pb <= MAX_BLINN_EXPONENT
    if e == 1.0:
        assert pb == 0.0
    if e <= 1e-3:
        assert pb == MAX_BLINN_EXPONENT


def _identity(rgb: tuple[float, float, float], space: str) -> tuple[float, float, float]:
    return rgb


def _no_texture(path: str, space: str) -> TextureSample | str:
    return f"cannot read texture {path}"


@pytest.mark.parametrize(
    ("authored", "p_blinn", "problem"),
    [
        ("0", MAX_BLINN_EXPONENT, False),
        ("1", 0.0, False),
        ("-1", MAX_BLINN_EXPONENT, True),  # clamped to 0, reported (MAT204)
        ("2", 0.0, True),  # clamped to 1, reported
        ("nan", 0.5, True),  # the fallback roughness 0.5, reported as an error
        ("inf", 0.5, True),
    ],
)
def test_roughness_0_and_1_through_a_stage(
    make_scene: Callable[..., Scene], authored: str, p_blinn: float, problem: bool
) -> None:
    """Authored roughness 0 and 1 (and beyond, and not finite) through the evaluator: the
    exponents by hand (0 -> floor 0.001 -> cap 1e6; 1 -> 0; NaN/inf -> the fallback 0.5,
    α = 0.25, 2/0.0625 − 2 = 30), finite, and an out-of-range input reported."""
    text = f"""#usda 1.0
def Material "M"
{{
    token outputs:surface.connect = </M/S.outputs:surface>
    def Shader "S"
    {{
        uniform token info:id = "UsdPreviewSurface"
        float inputs:roughness = {authored}
        token outputs:surface
    }}
}}
"""
    (raw,) = make_scene(text).materials
    result = normalize_material(raw, MaterialEnv(_no_texture, _identity, "lin_rec709_scene"))
    m = result.material
    expected = 30.0 if p_blinn == 0.5 else p_blinn
    assert m.p_blinn == pytest.approx(expected, rel=1e-12)
    assert m.p == pytest.approx(expected / 4.0, rel=1e-12)
    assert bool(result.problems) == problem
    values = [*m.ka, *m.kd, *m.ks, m.p, m.p_blinn, *m.emission, m.opacity]
    assert all(math.isfinite(v) for v in values)


@examples(100)
@given(
    normal=unit_vectors(min_z=0.05),
    toward=unit_vectors(),
    eye=unit_vectors(),
    r=st.sampled_from([0.0, 1.0]),
    spec=st.sampled_from(["phong", "blinn"]),
)
def test_roughness_0_and_1_shaded(
    normal: tuple[float, float, float],
    toward: tuple[float, float, float],
    eye: tuple[float, float, float],
    r: float,
    spec: str,
) -> None:
    """Materials of roughness 0 and 1 shade finite and non-negative everywhere; roughness 1
    (p = 0, a lobe of 1 wherever it is defined) still never lights the side facing away
    from the light, nor a point whose base is <= 0."""
    terms = preview_to_phong(PreviewInputs(roughness=r, diffuse_color=(0.5, 0.5, 0.5)))
    kw = {"kd": terms.kd, "ks": terms.ks, "p": terms.p, "p_blinn": terms.p_blinn, "specular": spec}
    got = shade_points(
        [(0.0, 0.0, 0.0)], [normal], np.asarray(eye) * 3.0, [directional(toward)], **kw
    )
    assert_light(got)
    if float(np.asarray(normal) @ np.asarray(toward)) <= 0.0:
        assert np.all(got == 0.0)
