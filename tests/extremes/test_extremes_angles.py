"""Issue 16's angle extremes: `n·l` = ±1e-12, `R·e` slightly above 1 from rounding, `l = −e`.

Over the shading model (`usdlight.shading.model.shade`). Where the model is continuous the
bound is stated and asserted; where it is cut on purpose (the `n·l <= 0` guard on the
specular term, Blinn's undefined half vector) the cut itself is what is asserted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from extremes_support import (
    ROUND,
    assert_light,
    directional,
    examples,
    shade_points,
    unit_vectors,
)
from hypothesis import assume, given
from hypothesis import strategies as st

from usdlight.shading.model import specular_normalization
from usdlight.tolerances import HALF_VECTOR_MIN

pytestmark = pytest.mark.filterwarnings("error")

UP = np.array([0.0, 0.0, 1.0])
SUBNORMAL = 5e-324
"""float64's smallest step: products of tiny colours round by it, absolutely."""


def grazing(t: float, phi: float) -> np.ndarray:
    """The unit vector at azimuth `phi` whose dot product with +z is `t` (|t| <= 1)."""
    s = math.sqrt(1.0 - t * t)
    return np.array([s * math.cos(phi), s * math.sin(phi), t])


# --- n·l = ±1e-12 ---------------------------------------------------------------------------


@examples(150)
@given(
    t=st.floats(1e-13, 1e-11),
    phi=st.floats(0.0, 2.0 * math.pi),
    eye=unit_vectors(min_z=0.05),
    kd=st.floats(0.0, 1.0),
    c=st.floats(0.0, 1e3),
)
def test_n_dot_l_pm_1e12_diffuse_is_continuous(
    t: float, phi: float, eye: tuple[float, float, float], kd: float, c: float
) -> None:
    """Lambert's term `c k_d max(0, n·l)` is continuous across the terminator, with Lipschitz
    constant `c k_d` in n·l: at n·l = ±t (t around 1e-12) the two sides differ by at most
    `c k_d t` (plus rounding, absolute below 1e-308), and the side facing away gets exactly
    nothing."""
    above = directional(grazing(t, phi), (c, c, c))
    below = directional(grazing(-t, phi), (c, c, c))
    kw = {"kd": (kd, kd, kd), "ks": (0.0, 0.0, 0.0)}
    lit = shade_points([(0.0, 0.0, 0.0)], [UP], np.asarray(eye) * 5.0, [above], **kw)
    dark = shade_points([(0.0, 0.0, 0.0)], [UP], np.asarray(eye) * 5.0, [below], **kw)
    assert_light(lit)
    assert_light(dark)
    assert np.all(dark == 0.0)
    assert np.max(lit - dark) <= c * kd * t * (1.0 + 8 * ROUND) + 8 * SUBNORMAL


@examples(150)
@given(
    t=st.floats(1e-13, 1e-11),
    phi=st.floats(0.0, 2.0 * math.pi),
    eye=unit_vectors(min_z=0.0),
    p=st.sampled_from([0.0, 1e-3, 1.0, 30.0, 1e6]),
    spec=st.sampled_from(["phong", "blinn"]),
)
def test_n_dot_l_pm_1e12_specular_is_cut_at_the_terminator(
    t: float, phi: float, eye: tuple[float, float, float], p: float, spec: str
) -> None:
    """The specular term is cut where n·l <= 0 (the model's first guard: without it p = 0
    would light the back side). Just below the terminator (n·l = −t) it is exactly 0 for
    every exponent; just above, it is the lobe's value, at most `k_s'` (its base clamped
    to 1), and for Phong `k_s' (R·e)^p` with R·e -> −l·e as n·l -> 0 (within 2t + rounding
    of the base)."""
    l_above, l_below = grazing(t, phi), grazing(-t, phi)
    e = np.asarray(eye)
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (1.0, 1.0, 1.0), "p": p, "p_blinn": p, "specular": spec}
    dark = shade_points([(0.0, 0.0, 0.0)], [UP], e * 5.0, [directional(l_below)], **kw)
    lit = shade_points([(0.0, 0.0, 0.0)], [UP], e * 5.0, [directional(l_above)], **kw)
    assert_light(dark)
    assert_light(lit)
    assert np.all(dark == 0.0)
    ks_n = float(specular_normalization(p, spec))  # k_s = 1
    assert np.max(lit) <= ks_n * (1.0 + 8 * ROUND)
    if spec == "phong" and p >= 1.0:
        base = max(0.0, float(-(l_above @ e)))
        # b^p is p-Lipschitz on [0, 1]: the base is within 2t (+ rounding) of −l·e
        expected = ks_n * base**p
        assert abs(float(lit[0, 0]) - expected) <= ks_n * p * (2 * t + 16 * ROUND)


# --- R·e slightly above 1 from rounding ----------------------------------------------------


@examples(200)
@given(
    normal=unit_vectors(min_z=0.2),
    toward=unit_vectors(min_z=0.2),
    p=st.sampled_from([1.0, 1e3, 1e5, 1e6, 1e300, math.inf]),
)
def test_r_dot_e_above_1_from_rounding(
    normal: tuple[float, float, float], toward: tuple[float, float, float], p: float
) -> None:
    """With the eye exactly on the mirror direction R = 2(n·l)n − l, the computed base R·e
    comes out within a few roundings of 1, often above it. The model clamps it to 1, so the
    lobe never exceeds `k_s'` (an unclamped 1 + 4e-16 to the power 1e300 would be infinite);
    and it stays within `p · 16 · 2^-53` of `k_s'` (b^p is p-Lipschitz on [0, 1]), so a
    finite exponent is continuous at the peak."""
    n, l_dir = np.asarray(normal), np.asarray(toward)
    ndl = float(n @ l_dir)
    assume(ndl > 0.05)
    r = 2.0 * ndl * n - l_dir
    eye = r / math.sqrt(float(r @ r)) * 3.0
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (0.25, 0.25, 0.25), "p": p, "p_blinn": p}
    got = shade_points([(0.0, 0.0, 0.0)], [n], eye, [directional(l_dir)], **kw)
    assert_light(got)
    peak = 0.25 * float(specular_normalization(p, "phong"))
    assert np.max(got) <= peak * (1.0 + 4 * ROUND)
    if math.isfinite(p) and p <= 1e6:
        assert np.min(got) >= peak * (1.0 - p * 16 * ROUND) - peak * 4 * ROUND


@examples(100)
@given(normal=unit_vectors(min_z=0.2), p=st.sampled_from([1.0, 1e6, 1e300]))
def test_r_dot_e_above_1_from_rounding_blinn(normal: tuple[float, float, float], p: float) -> None:
    """Blinn's base n·h at its peak (the eye and the light on either side of n, mirror
    images, so h = n up to rounding) is clamped to 1 as well: never above `k_s'`."""
    n = np.asarray(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    side = np.cross(n, helper)
    side /= np.linalg.norm(side)
    l_dir = 0.6 * side + 0.8 * n
    e_dir = -0.6 * side + 0.8 * n
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (1.0, 1.0, 1.0), "p": p, "p_blinn": p, "specular": "blinn"}
    got = shade_points([(0.0, 0.0, 0.0)], [n], e_dir * 3.0, [directional(l_dir)], **kw)
    assert_light(got)
    peak = float(specular_normalization(p, "blinn"))
    assert np.max(got) <= peak * (1.0 + 4 * ROUND)


# --- l = -e ------------------------------------------------------------------------------------


def _opposite(l_dir: np.ndarray, offset: float, phi: float) -> np.ndarray:
    """−l moved by `offset` in the direction `phi` about it (not renormalized)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(l_dir[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(l_dir, helper)
    a /= np.linalg.norm(a)
    b = np.cross(l_dir, a)
    out: np.ndarray = -l_dir + offset * (math.cos(phi) * a + math.sin(phi) * b)
    return out


def _blinn_lobe(l_dir: np.ndarray, e_dir: np.ndarray, p: float) -> np.ndarray:
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (1.0, 1.0, 1.0), "p": p, "p_blinn": p, "specular": "blinn"}
    return shade_points(
        [(0.0, 0.0, 0.0)], [UP], e_dir, [directional(l_dir)], eye_is_direction=True, **kw
    )


@examples(150)
@given(
    toward=unit_vectors(min_z=0.05),
    p=st.sampled_from([0.0, 1.0, 50.0, 1e6]),
    offset=st.sampled_from([0.0, 1e-14, 1e-13, 1e-11, 1e-8, 1e-6]),
    phi=st.floats(0.0, 2.0 * math.pi),
)
def test_l_equals_minus_e_blinn(
    toward: tuple[float, float, float], p: float, offset: float, phi: float
) -> None:
    """Blinn's half vector h = (l + e)/|l + e| has no direction when l = −e; near it h is
    defined but turns through every direction as e passes −l, so the model is
    discontinuous by nature and only boundedness can hold: finite, never negative, at most
    `k_s'`, for every exponent (0^0 included). (That the lobe is 0 at and within 1e-12 of
    l = −e, as docs/model.md §5 says, is `test_l_equals_minus_e_blinn_guard_band`.)"""
    l_dir = np.asarray(toward)
    got = _blinn_lobe(l_dir, _opposite(l_dir, offset, phi), p)
    assert_light(got)
    assert np.max(got) <= float(specular_normalization(p, "blinn")) * (1.0 + 4 * ROUND)


@pytest.mark.parametrize(
    ("cos_t", "phi", "offset", "turn"),
    [
        (0.05, 1.2707136952645046, 0.0, 0.0),  # e = −l exactly (before the model's e/|e|)
        (0.2861503717365023, 3.2107869396900877, 1e-13, 3.53125),  # |l + e| = 1e-13
    ],
)
def test_l_equals_minus_e_blinn_guard_band(
    cos_t: float, phi: float, offset: float, turn: float
) -> None:
    """docs/model.md §5: when l = −e (|l + e| below HALF_VECTOR_MIN, 1e-12) the Blinn term
    is 0. With p = 0 any base above 0 would give the full lobe k_s' = 1: the guard must
    give 0, at e = −l exactly and at |l + e| = 1e-13 (both found by the property above)."""
    s = math.sqrt(1.0 - cos_t * cos_t)
    l_dir = np.array([s * math.cos(phi), s * math.sin(phi), cos_t])
    e_dir = _opposite(l_dir, offset, turn)
    assert float(np.linalg.norm(l_dir + e_dir / np.linalg.norm(e_dir))) < HALF_VECTOR_MIN
    assert np.all(_blinn_lobe(l_dir, e_dir, 0.0) == 0.0)


@examples(150)
@given(
    toward=unit_vectors(min_z=0.05),
    p=st.sampled_from([1.0, 50.0, 1e4]),
    delta=st.tuples(st.floats(-1e-6, 1e-6), st.floats(-1e-6, 1e-6), st.floats(-1e-6, 1e-6)),
)
def test_l_equals_minus_e_phong_is_continuous(
    toward: tuple[float, float, float], p: float, delta: tuple[float, float, float]
) -> None:
    """Phong's base R·e is a polynomial in e, so l = −e is no special point: there
    R·e = 1 − 2(n·l)², and moving e by |de| moves the base by at most |R| |de| = |de| and
    the lobe by at most `k_s' p |de|` (p >= 1), plus rounding."""
    l_dir = np.asarray(toward)
    e0 = -l_dir
    d = np.asarray(delta)
    e1 = e0 + d
    e1 = e1 / np.linalg.norm(e1)
    de = float(np.linalg.norm(e1 - e0))
    kw = {"kd": (0.0, 0.0, 0.0), "ks": (1.0, 1.0, 1.0), "p": p, "p_blinn": p}
    light = [directional(l_dir)]
    at = shade_points([(0.0, 0.0, 0.0)], [UP], e0, light, eye_is_direction=True, **kw)
    near = shade_points([(0.0, 0.0, 0.0)], [UP], e1, light, eye_is_direction=True, **kw)
    assert_light(at)
    assert_light(near)
    ks_n = float(specular_normalization(p, "phong"))
    ndl = float(l_dir @ UP)
    expected = ks_n * max(0.0, 1.0 - 2.0 * ndl * ndl) ** p
    assert abs(float(at[0, 0]) - expected) <= ks_n * p * 16 * ROUND
    assert np.max(np.abs(near - at)) <= ks_n * p * (de + 16 * ROUND)
