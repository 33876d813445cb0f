"""What every test of tests/extremes shares: hypothesis settings, scene builders, bounds.

**Seeds.** `examples(n)` is the settings of every property here: `n` examples (times
`USDLIGHT_EXTREMES_SCALE`, default 1), no deadline
(two cores shared by a whole team), and, when the environment sets `CI`, hypothesis'
`derandomize=True` with no example database, so CI runs the same examples every time. Off
CI the examples are random (and hypothesis keeps the failing ones in its database).

**Bounds.** The continuity bounds the properties assert, each derived by hand:

* `normal_lipschitz`: how far the shaded colour can move when a unit normal moves by
  `|dn|` (away from the `n·l = 0` cut): diffuse `c k_d max(0, n·l)` moves by at most
  `c k_d |dn|`; the Phong base `R·e`, `R = 2(n·l)n − l`, by at most `|dR| <= 4 |dn|`
  (first order: `2|d(n·l)| + 2|n·l| |dn|`), and `b^p` by at most `p |db|` for `b` in
  [0, 1] and `p >= 1`; so `|dc| <= Σ_i c_i (k_d + 4 p k_s') |dn|`.
* `F32_NORMAL_ERROR`: a unit normal stored as float32 (`normal3f`) and renormalized is at
  most this far from the float64 one: each component rounds by at most half a float32
  spacing of [0.5, 1) (2^-25), so the vector by `sqrt(3) 2^-25`, and renormalizing can
  double it: `2 sqrt(3) 2^-25 < 2^-23`.
* `ROUND`: float64's unit roundoff 2^-53; a handful of them bounds what rounding alone
  changes in the equation's few products and sums.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, Final

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.shading.model import MaterialArrays, shade

IN_CI: Final = bool(os.environ.get("CI"))
"""Whether the environment says this is CI (GitHub, GitLab and most CI services set `CI`)."""

ROUND: Final = 2.0**-53
"""float64's unit roundoff."""

F32_NORMAL_ERROR: Final = 2.0**-23
"""A float32-stored, renormalized unit normal's largest distance from the float64 one."""


SCALE: Final = float(os.environ.get("USDLIGHT_EXTREMES_SCALE", "1"))
"""Multiplies every property's number of examples: `USDLIGHT_EXTREMES_SCALE=20` for a deep
run (the defaults keep the folder near a minute on two cores)."""


def examples(n: int) -> settings:
    """Settings for a property of `n` examples (fixed examples under CI; see the module)."""
    return settings(
        max_examples=max(1, round(n * SCALE)),
        deadline=None,
        derandomize=IN_CI,
        database=None if IN_CI else settings.default.database,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


# --- strategies ----------------------------------------------------------------------------


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats spread evenly in log10 between `lo` and `hi` (both > 0)."""
    a, b = math.log10(lo), math.log10(hi)
    return st.floats(a, b, allow_nan=False, allow_infinity=False).map(lambda e: 10.0**e)


def unit_vectors(min_z: float = -1.0) -> st.SearchStrategy[tuple[float, float, float]]:
    """Unit vectors (float64) with z >= `min_z`, uniform in the polar and azimuth angles."""

    def make(angles: tuple[float, float]) -> tuple[float, float, float]:
        cos_t, phi = angles
        sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
        return (sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t)

    return st.tuples(st.floats(min_z, 1.0), st.floats(0.0, 2.0 * math.pi)).map(make)


colours = st.tuples(*[st.floats(0.0, 1.0)] * 3)
"""Reflectances in [0, 1]."""


# --- lights and materials ----------------------------------------------------------------------


def vec(v: Sequence[float]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def directional(
    toward: Sequence[float], color: Sequence[float] = (1.0, 1.0, 1.0)
) -> NormalizedLight:
    """A directional light whose `l` (towards the light) is `toward` (so d = −toward)."""
    t = np.asarray(toward, dtype=np.float64)
    t = t / math.sqrt(float(t @ t))
    return NormalizedLight(
        path="/Sun",
        part=0,
        source_type="DistantLight",
        form="directional",
        color=vec(color),
        direction=vec(-t),
    )


def point(
    position: Sequence[float],
    color: Sequence[float] = (1.0, 1.0, 1.0),
    falloff: Falloff | None = None,
) -> NormalizedLight:
    return NormalizedLight(
        path="/Bulb",
        part=0,
        source_type="SphereLight",
        form="point",
        color=vec(color),
        position=vec(position),
        falloff=Falloff(0.0, 0.0) if falloff is None else falloff,
    )


def spot(
    position: Sequence[float],
    axis: Sequence[float],
    cone_deg: float,
    exponent: float = 0.0,
    color: Sequence[float] = (1.0, 1.0, 1.0),
) -> NormalizedLight:
    return NormalizedLight(
        path="/Spot",
        part=0,
        source_type="SphereLight",
        form="spot",
        color=vec(color),
        position=vec(position),
        direction=vec(axis),
        cone_angle_deg=cone_deg,
        falloff_exponent=exponent,
        falloff=Falloff(0.0, 0.0),
    )


def material(n: int = 1, **terms: Any) -> MaterialArrays:
    """`MaterialArrays.uniform` of `n` points (k_a defaults to k_d, as in the model)."""
    return MaterialArrays.uniform(n, **terms)


def shade_points(
    positions: Any,
    normals: Any,
    eye: Any,
    lights: Sequence[NormalizedLight],
    ambient: Sequence[float] = (0.0, 0.0, 0.0),
    **kw: Any,
) -> np.ndarray:
    """`shade` of N points sharing one material (`kw`: the material's terms and `specular`,
    `energy_normalized`, `eye_is_direction`)."""
    opts = {k: kw.pop(k) for k in ("specular", "energy_normalized", "eye_is_direction") if k in kw}
    x = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    out: np.ndarray = shade(x, normals, eye, material(x.shape[0], **kw), lights, ambient, **opts)
    return out


def assert_light(c: np.ndarray) -> None:
    """The three properties every extreme must keep: no NaN, no infinity, no negative light."""
    assert c.dtype == np.float64
    assert np.all(np.isfinite(c)), c
    assert np.all(c >= 0.0), c


def normal_lipschitz(
    colours_in: Sequence[Sequence[float]], kd: float, ks_normalized: float, p: float
) -> float:
    """Σ_i max(c_i) (k_d + 4 max(p, 1) k_s'): the module's bound on |dc| / |dn|."""
    return sum(max(c) for c in colours_in) * (kd + 4.0 * max(p, 1.0) * ks_normalized)


def raw_light(
    type_name: str,
    authored: dict[str, Any] | None = None,
    matrix: Any = None,
    schemas: Sequence[str] = (),
) -> Any:
    """A hand-built `RawLight` (no stage): `authored` inputs, a world `matrix` (row vectors;
    identity by default)."""
    from usdlight.scene.model import RawLight

    return RawLight(
        path="/L",
        layer=None,
        type_name=type_name,
        applied_schemas=tuple(schemas),
        world_matrix=np.eye(4) if matrix is None else np.asarray(matrix, dtype=np.float64),
        authored=dict(authored or {}),
        fallbacks={},
        relationships={},
        visible=True,
        blackbody={},
        has_light_api=True,
    )


def numbers(obj: Any) -> list[float]:
    """Every number in a `to_dict()` tree (booleans and strings skipped)."""
    out: list[float] = []
    if isinstance(obj, bool):
        return out
    if isinstance(obj, int | float):
        out.append(float(obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            out.extend(numbers(v))
    elif isinstance(obj, list | tuple):
        for v in obj:
            out.extend(numbers(v))
    return out
