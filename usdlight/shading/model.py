"""The reference shading equation of docs/model.md §5: pure numpy, float64, vectorized.

    c = emission + c_a k_a + Σ_i [ c_i,diff k_d max(0, n·l_i) + c_i,spec k_s S_i ]
    S_i = max(0, R_i·e)^p  (Phong)   or   max(0, n·h_i)^p_blinn  (Blinn)

`c_i = c_src / f(d²)` times the spot factor; `c_i,diff` and `c_i,spec` are `c_i` times the
light's `diffuse_scale` and `specular_scale`. The energy-normalized evaluation (the default)
multiplies `k_s` by `(p + 2)/2` (Phong) or `(p_blinn + 8)/8` (Blinn); the lecture-exact one
(`energy_normalized=False`) uses `k_s` as it is.

This is the one implementation of the equation: the reference renderer evaluates it per
pixel, the previews per vertex or per face, and the benchmark compares them all against it.
Every guard of docs/model.md §5 is here, each with a test in `tests/unit/test_shading_model.py`:

* `S_i = 0` wherever `n·l_i <= 0` or the base of the power is `<= 0`, so `0^0` (roughness 1)
  never lights the back side;
* dot products are clamped to [-1, 1] before `pow`; Blinn's `h` is undefined when
  `l = -e`, and `S_i = 0` there (`|l + e|²` summed from `l + e`, not as `2 + 2 l·e`, which
  cancels to rounding noise there);
* zero-length or non-finite normals (or positions) get no light from any light (`emission`
  and `c_a k_a`, which do not depend on the normal, remain) and are reported by
  `bad_normal_mask`;
* the falloff floor `f(d²) = max(d² + d2_offset, d2_min)` bounds `d -> 0`; a light exactly
  at the shading point (`d = 0`, no direction) or with `f <= 0` gives nothing;
* a spot cone `θ_max <= 0` gives no light; `θ_max >= 180°` has no cut (a point light, still
  shaped by its exponent when that is > 0); inside the cone the factor is
  `max(0, −l·d)^f`, cut hard at `−l·d <= cos θ_max` (below 90° by the sine,
  `|l × d|² >= sin² θ_max` or `−l·d <= 0`, which places a 1e-6° cone's edge);
* exponents up to 1e6 (and beyond) stay finite; no input makes numpy warn or return NaN.

Only what a scene uses is evaluated. `ShadingNeeds` says which parts of the equation that
is (the light forms present and how many lights of each, any specular lobe, any ambient,
any light link, the lobe); `scene_needs` computes it once from a RenderScene and both this
model and the Phong preview's shader generator (`render.preview.glsl`) read it. `shade`
then leaves out the lobe (no eye vector, no `R·e`, no power) when no material has a `k_s`
or no light a specular scale, `c_a k_a` when `c_a` is 0, and a directional light's
attenuation; each light is evaluated by its form's own arrival (`_directional_arrival`,
`_point_arrival`, `_spot_arrival`: no distance for the first, no cone for the second).
`ShadingNeeds.general` forces every part on: the same pixels, bit for bit, which the tests
check per part (`tests/test_specialised_shading.py`). One input tells them apart: a
non-finite `k_a` under `c_a = 0`, where the general `0 · inf` is NaN and its guard zeroes
the channel, while the specialised evaluation has no `c_a k_a` to be NaN (the normalizers
never give such a `k_a`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.lights import PHOTOMETRIC_MAX, NormalizedLight
from usdlight.shading.scene import RenderScene, ShadingMaterial
from usdlight.tolerances import HALF_VECTOR_MIN, NORMAL_MIN_LENGTH
from usdlight.vectors import unit_columns

__all__ = [
    "FORMS",
    "HALF_VECTOR_MIN",
    "LIGHT_COLOR_MAX",
    "NORMAL_MIN_LENGTH",
    "LightForm",
    "MaterialArrays",
    "ShadingNeeds",
    "Specular",
    "bad_normal_mask",
    "light_form",
    "light_illuminates",
    "scene_needs",
    "shade",
    "shade_material",
    "shading_needs",
    "specular_normalization",
]

Specular = Literal["phong", "blinn"]
LightForm = Literal["directional", "point", "spot"]
FORMS: Final[tuple[LightForm, ...]] = ("directional", "point", "spot")
"""The forms a light lights with, in the order the Phong shader's light table keeps them."""

# The model's limits (facts of the equation's guards, not tolerances of a measurement):
LIGHT_COLOR_MAX: Final = PHOTOMETRIC_MAX
"""`c_i` is capped so that its largest channel is at most this (the light normalizer's
`PHOTOMETRIC_MAX`, the same limit; the hue is kept): near the floor of a falloff with
`d2_min = 0` the ratio `c_src / d²` could overflow, and `inf · 0` would then make NaN. A
limit of the model (where the guard cuts), not a tolerance: no comparison of two numbers
depends on it."""
EXPONENT_MAX: Final = 1e300
"""An infinite exponent is used as this: `base^1e300` is 0 for every base below 1. A limit
of the model, like `LIGHT_COLOR_MAX`."""

# Tuning:
CHUNK: Final = 1 << 17
"""Points shaded at once: (2^17, 3) float64 temporaries are 3 MiB, so a 4M-pixel image never
holds dozens of 100 MB arrays."""
_FINITE_MAX: Final = float(np.finfo(np.float64).max)


@dataclass(frozen=True, slots=True)
class MaterialArrays:
    """The material terms of N shading points (docs/model.md §4), float64.

    Why a type of its own, beside `ShadingMaterial` (one material's constants): the equation
    is evaluated on arrays, one row per shading point, so the terms are held as columns
    (struct of arrays) that a point's material (`from_materials`) or a texture looked up at
    that point (`shading.texturing.material_arrays`: `k_d`, `k_s`, `p` per pixel) fill in.

    Attributes
    ----------
    kd, ks, ka, emission : (N, 3)
    p, p_blinn : (N,)
        Phong exponent for `(R·e)^p` and Blinn exponent for `(n·h)^p_blinn`.
    """

    kd: FloatArray
    ks: FloatArray
    ka: FloatArray
    p: FloatArray
    p_blinn: FloatArray
    emission: FloatArray

    @classmethod
    def from_materials(
        cls,
        materials: Sequence[ShadingMaterial],
        index: npt.ArrayLike,
        needs: ShadingNeeds | None = None,
    ) -> MaterialArrays:
        """Per-point arrays of `materials[index[k]]` for every point k.

        Parameters
        ----------
        materials : the distinct materials (e.g. `RenderScene.materials`).
        index : (N,) int, each in `[0, len(materials))`.
        needs : the parts of the model these points are shaded with; the terms they leave
            out are not gathered but read-only zeros: `k_s` and the exponents without a
            lobe, the other lobe's exponent, `k_a` without an ambient, `k_d` without a
            light. None: every term.

        Raises
        ------
        IndexError
            An index is out of range.
        """
        idx = np.asarray(index, dtype=np.int64).reshape(-1)
        if idx.size and (len(materials) == 0 or idx.min() < 0 or idx.max() >= len(materials)):
            raise IndexError(f"material index out of range for {len(materials)} materials")

        def table(get: Any, width: int, needed: bool = True) -> FloatArray:
            shape = (len(materials), width) if width > 1 else (len(materials),)
            if not needed:
                return np.broadcast_to(np.zeros(()), (idx.size, *shape[1:]))
            rows = np.array([get(m) for m in materials], dtype=np.float64).reshape(shape)
            out: FloatArray = np.take(rows, idx, axis=0)  # a gather ~10x faster than rows[idx]
            return out

        if needs is None:
            lit = lobe = ambient = phong = blinn = True
        else:
            lit, lobe, ambient = needs.light_count != 0, needs.specular, needs.ambient
            phong, blinn = lobe and needs.lobe == "phong", lobe and needs.lobe == "blinn"
        return cls(
            kd=table(lambda m: m.kd, 3, lit),
            ks=table(lambda m: m.ks, 3, lobe),
            ka=table(lambda m: m.ka, 3, ambient),
            p=table(lambda m: m.p, 1, phong),
            p_blinn=table(lambda m: m.p_blinn, 1, blinn),
            emission=table(lambda m: m.emission, 3),
        )

    @classmethod
    def uniform(
        cls,
        n: int,
        *,
        kd: Sequence[float] = (0.0, 0.0, 0.0),
        ks: Sequence[float] = (0.0, 0.0, 0.0),
        ka: Sequence[float] | None = None,
        p: float = 0.0,
        p_blinn: float = 0.0,
        emission: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> MaterialArrays:
        """One material repeated over `n` points (`ka` defaults to `kd`, as docs/model.md §4)."""

        def rgb(v: Sequence[float]) -> FloatArray:
            return np.tile(np.asarray(v, dtype=np.float64).reshape(1, 3), (n, 1))

        return cls(
            kd=rgb(kd),
            ks=rgb(ks),
            ka=rgb(kd if ka is None else ka),
            p=np.full(n, float(p)),
            p_blinn=np.full(n, float(p_blinn)),
            emission=rgb(emission),
        )

    def take(self, sel: IntArray | slice) -> MaterialArrays:
        """The arrays of the points `sel` (an index array or a slice)."""
        return MaterialArrays(
            kd=self.kd[sel],
            ks=self.ks[sel],
            ka=self.ka[sel],
            p=self.p[sel],
            p_blinn=self.p_blinn[sel],
            emission=self.emission[sel],
        )


def specular_normalization(exponent: FloatArray | float, specular: Specular) -> FloatArray:
    """Energy-normalization factor of docs/model.md §4: `(p + 2)/2` Phong, `(p + 8)/8` Blinn.

    NaN or negative exponents count as 0, +inf as `EXPONENT_MAX` (as in `shade`)."""
    p = _exponent(np.asarray(exponent, dtype=np.float64))
    if specular == "phong":
        out: FloatArray = (p + 2.0) / 2.0
    elif specular == "blinn":
        out = (p + 8.0) / 8.0
    else:
        raise ValueError(f"unknown specular model {specular!r}; expected 'phong' or 'blinn'")
    return out


def bad_normal_mask(normals: npt.ArrayLike) -> BoolArray:
    """Which normals give no light: non-finite or shorter than `NORMAL_MIN_LENGTH`.

    Parameters
    ----------
    normals : (N, 3) float

    Returns
    -------
    bad : (N,) bool
    """
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    ok: BoolArray = unit_columns(n.T, NORMAL_MIN_LENGTH).ok
    return ~ok


def light_illuminates(light: NormalizedLight, mesh_path: str | None) -> bool:
    """Whether `light`'s light link (`collection:lightLink`) includes the prim `mesh_path`.

    A light without a link lights everything. With one, UsdCollectionAPI's membership rule
    (expansion `expandPrims`) decides: the nearest of the prim and its ancestors that is
    listed in `includes` or `excludes` decides; when none is, `include_root` does. Targets
    that are not prim paths (other collections, `/A.collection:x`) cannot be resolved here
    and match nothing. A `mesh_path` of None (the caller does not know the prim) is lit.
    """
    link: Mapping[str, Any] | None = light.light_link
    if link is None or mesh_path is None:
        return True
    includes = {str(p).rstrip("/") or "/" for p in link.get("includes", ())}
    excludes = {str(p).rstrip("/") or "/" for p in link.get("excludes", ())}
    path = mesh_path.rstrip("/") or "/"
    while True:
        if path in excludes:
            return False
        if path in includes:
            return True
        if path == "/":
            return bool(link.get("include_root", True))
        parent = path.rsplit("/", 1)[0]
        path = parent or "/"


@dataclass(frozen=True, slots=True)
class ShadingNeeds:
    """What one scene's evaluation must compute: the parts of docs/model.md §5 it uses.

    Computed once, by `scene_needs` (a RenderScene) or `shading_needs` (lights, `k_s` values
    and `c_a`), and read by `shade` and by the Phong preview's shader generator
    (`render.preview.glsl.fragment_lighting`). `general` asks for every part, every light
    through one dispatch over the forms: the path the specialised one must equal.

    Attributes
    ----------
    lobe : "phong" or "blinn", the lobe `shade` is asked for.
    by_form : the number of lights that light something (`light_form` is not None), per form
        in `FORMS` order; None for the general evaluation (any lights, every form).
    specular : some material has a `k_s` (or a `k_s` texture) and some light a specular scale.
    ambient : the ambient `c_a` is not 0.
    linked : some light has a light link (whether it reaches a point is then tested).
    """

    lobe: Specular
    by_form: tuple[int, int, int] | None
    specular: bool
    ambient: bool
    linked: bool

    @classmethod
    def general(cls, lobe: Specular = "phong") -> ShadingNeeds:
        """Everything on: the unspecialised evaluation."""
        return cls(lobe=lobe, by_form=None, specular=True, ambient=True, linked=True)

    @property
    def forms(self) -> tuple[LightForm, ...]:
        """The forms evaluated (all three for the general evaluation)."""
        if self.by_form is None:
            return FORMS
        return tuple(f for f, n in zip(FORMS, self.by_form, strict=True) if n)

    @property
    def light_count(self) -> int | None:
        """How many lights light something; None for the general evaluation."""
        return None if self.by_form is None else sum(self.by_form)

    @property
    def attenuation(self) -> bool:
        """Whether any light's arrival depends on the distance (a point or spot light)."""
        return "point" in self.forms or "spot" in self.forms

    @property
    def cone(self) -> bool:
        """Whether any light has a cone and a spot exponent (a spot)."""
        return "spot" in self.forms

    def covers(self, other: ShadingNeeds) -> bool:
        """Whether evaluating with these needs computes everything `other` needs."""
        return (
            self.lobe == other.lobe
            and (self.by_form is None or self.by_form == other.by_form)
            and (self.specular or not other.specular)
            and (self.ambient or not other.ambient)
            and (self.linked or not other.linked)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the lobe, the lights per form (None: general) and the three flags."""
        return {
            "lobe": self.lobe,
            "lights": None if self.by_form is None else dict(zip(FORMS, self.by_form, strict=True)),
            "specular": self.specular,
            "ambient": self.ambient,
            "linked": self.linked,
        }


def light_form(light: NormalizedLight) -> LightForm | None:
    """The form `light` lights with, or None when it lights nothing anywhere.

    None for form ``none``, a colour without a finite non-zero channel, a directional light
    without a direction, a point or spot light without a finite position, and a spot whose
    cone is <= 0 or that has no axis: the lights `shade` skips (and the previews drop)."""
    src = _source(light)
    return None if src is None else src.form


def shading_needs(
    lights: Sequence[NormalizedLight],
    ks: npt.ArrayLike,
    ambient: Sequence[float] | npt.ArrayLike,
    lobe: Specular = "phong",
    *,
    textured_ks: bool = False,
) -> ShadingNeeds:
    """What the evaluation of `lights` on materials whose specular colours are `ks` (any
    shape, e.g. (m, 3) or (N, 3)) under the ambient `c_a` needs: the one place that decides.

    `textured_ks`: some material's `k_s` comes from a texture whose values are not in `ks`
    (the lobe is then needed wherever a light has a specular scale)."""
    return _needs(_sources(lights), ks, ambient, lobe, textured_ks)


def scene_needs(rs: RenderScene, lobe: Specular = "phong") -> ShadingNeeds:
    """`shading_needs` of a RenderScene: its lights, its materials' `k_s` (a `k_s` texture
    counts as specular) and its ambient. The needs the reference, the flat and Gouraud
    colours and the Phong shader of that scene are evaluated with."""
    return shading_needs(
        rs.lights,
        [m.ks for m in rs.materials],
        rs.ambient,
        lobe,
        textured_ks=any(t.term == "ks" for m in rs.materials for t in m.textures),
    )


# --------------------------------------------------------------------------- internals


def _exponent(p: FloatArray) -> FloatArray:
    """NaN and negative exponents -> 0; +inf -> EXPONENT_MAX (a mirror: 0 off the peak)."""
    with np.errstate(all="ignore"):
        out: FloatArray = np.where(np.isnan(p) | (p <= 0.0), 0.0, np.minimum(p, EXPONENT_MAX))
    return out


def _rgb(value: Sequence[float] | npt.ArrayLike) -> FloatArray:
    out = np.asarray(value, dtype=np.float64).reshape(3)
    return np.where(np.isfinite(out), out, 0.0)


def _finite(x: float | None, default: float = 0.0) -> float:
    return float(x) if x is not None and math.isfinite(x) else default


def _points(a: npt.ArrayLike, n: int, what: str) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape == (3,):
        return np.broadcast_to(arr, (n, 3))
    arr = arr.reshape(-1, 3) if arr.size == 3 * n else arr
    if arr.shape != (n, 3):
        raise ValueError(f"{what} must have shape (3,) or ({n}, 3), not {arr.shape}")
    return arr


def _dot3(a: FloatArray, b: FloatArray) -> FloatArray:
    """Column-wise dot product of (3, n) (or broadcastable (3, 1)) planar arrays."""
    out: FloatArray = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return out


def _direction(value: Sequence[float] | None) -> FloatArray | None:
    """A light's unit axis as a (3, 1) column, or None when it has no direction."""
    if value is None:
        return None
    d, _, ok = unit_columns(np.asarray(value, dtype=np.float64).reshape(3, 1), NORMAL_MIN_LENGTH)
    return d if ok[0] else None


@dataclass(frozen=True, slots=True)
class _Source:
    """One light that lights something, its constants read once for every chunk."""

    light: NormalizedLight
    form: LightForm
    color: FloatArray
    """(3,) finite `c_src`, at least one channel non-zero."""
    cap: float
    """`LIGHT_COLOR_MAX / peak`: the attenuation's upper bound (the colour cap)."""
    scale_d: float
    scale_s: float
    axis: FloatArray
    """(3, 1) unit: the way a directional light travels, a spot's axis (zeros for a point)."""
    position: FloatArray
    """(3, 1) finite (zeros for a directional light)."""
    d2_offset: float = 0.0
    d2_min: float = 0.0
    cos_cut: float | None = None
    """A spot's cos θ_max, None for no cut (θ_max >= 180°)."""
    exponent: float = 0.0
    """A spot's exponent (0: no factor)."""
    sin2_cut: float | None = None
    """sin² θ_max of a spot whose cone is below 90°, None otherwise."""


def _source(light: NormalizedLight) -> _Source | None:
    """`light`'s constants, or None when it lights nothing anywhere (see `light_form`)."""
    color = _rgb(light.color)
    peak = float(np.max(np.abs(color)))
    if peak == 0.0 or light.form not in FORMS:
        return None
    scale_d, scale_s = _finite(light.diffuse_scale), _finite(light.specular_scale)
    cap = LIGHT_COLOR_MAX / peak
    none = np.zeros((3, 1))
    if light.form == "directional":
        d = _direction(light.direction)
        if d is None:
            return None
        return _Source(light, "directional", color, cap, scale_d, scale_s, d, none)
    if light.position is None:
        return None
    pos = np.asarray(light.position, dtype=np.float64).reshape(3, 1)
    if not np.all(np.isfinite(pos)):
        return None
    fo = light.falloff
    offset = _finite(fo.d2_offset) if fo is not None else 0.0
    floor = _finite(fo.d2_min) if fo is not None else 0.0
    if light.form == "point":
        return _Source(light, "point", color, cap, scale_d, scale_s, none, pos, offset, floor)
    cone = _finite(light.cone_angle_deg, 180.0)
    axis = _direction(light.direction)
    if cone <= 0.0 or axis is None:
        return None
    cos_cut = math.cos(math.radians(cone)) if cone < 180.0 else None
    sin2_cut = math.sin(math.radians(cone)) ** 2 if cone < 90.0 else None
    exponent = _finite(light.falloff_exponent)
    return _Source(
        light,
        "spot",
        color,
        cap,
        scale_d,
        scale_s,
        axis,
        pos,
        offset,
        floor,
        cos_cut,
        exponent,
        sin2_cut,
    )


def _sources(lights: Sequence[NormalizedLight]) -> list[_Source]:
    """The lights that light something, in order."""
    return [s for s in (_source(light) for light in lights) if s is not None]


def _needs(
    sources: Sequence[_Source],
    ks: npt.ArrayLike,
    ambient: Sequence[float] | npt.ArrayLike,
    lobe: Specular,
    textured_ks: bool,
) -> ShadingNeeds:
    """`shading_needs` of lights already read (`_sources`)."""
    glossy = textured_ks or bool(np.any(np.asarray(ks, dtype=np.float64) != 0.0))
    return ShadingNeeds(
        lobe=lobe,
        by_form=(
            sum(s.form == "directional" for s in sources),
            sum(s.form == "point" for s in sources),
            sum(s.form == "spot" for s in sources),
        ),
        specular=glossy and any(s.scale_s != 0.0 for s in sources),
        ambient=bool(np.any(_rgb(ambient) != 0.0)),
        linked=any(s.light.light_link is not None for s in sources),
    )


_Arrival = tuple[FloatArray, FloatArray | None, BoolArray | None]
"""Unit `l` towards the light ((3, n) or (3, 1)), the attenuation `c_i / c_src` ((n,), None
for 1) and where the light arrives ((n,) bool, None for everywhere)."""


def _directional_arrival(src: _Source, x: FloatArray) -> _Arrival:
    """A directional light: the same `l` everywhere, no distance, no cone."""
    return -src.axis, None, None


def _point_arrival(src: _Source, x: FloatArray) -> _Arrival:
    """A point light at the (3, n) planar points `x`: `1 / f(d²)`, no cone."""
    return _positional(src, x)


def _positional(src: _Source, x: FloatArray) -> tuple[FloatArray, FloatArray, BoolArray]:
    """`l`, `1 / f(d²)` and where `f` is usable, for a light at `src.position`."""
    # d² underflowing to 0 (|v| < 1e-154) is the light at the point: no direction, no light;
    # d² overflowing is a light infinitely far away: its attenuation is 0 anyway.
    v = src.position - x
    d2 = _dot3(v, v)
    f = np.maximum(d2 + src.d2_offset, src.d2_min)
    ok = (d2 > 0.0) & np.isfinite(d2) & (f > 0.0) & np.isfinite(f)
    l_dir = unit_columns(v).unit  # where `ok`: v / |v| (d² alone decides the light's reach)
    atten = np.where(ok, 1.0 / np.where(ok, f, 1.0), 0.0)
    return l_dir, atten, ok


def _spot_arrival(src: _Source, x: FloatArray) -> _Arrival:
    """A spot: the point light's arrival, cut by the cone and shaped by the exponent."""
    l_dir, atten, ok = _positional(src, x)
    cos_to_axis = np.clip(-_dot3(l_dir, src.axis), -1.0, 1.0)
    if src.sin2_cut is not None:  # a cone below 90°: by the sine, which resolves small angles
        across = np.cross(l_dir, src.axis, axis=0)
        ok &= (cos_to_axis > 0.0) & (_dot3(across, across) < src.sin2_cut)
    elif src.cos_cut is not None:
        ok &= cos_to_axis > src.cos_cut
    if src.exponent > 0.0:
        atten = atten * np.power(np.maximum(cos_to_axis, 0.0), src.exponent)
    return l_dir, atten, ok


_ARRIVALS: Final = {
    "directional": _directional_arrival,
    "point": _point_arrival,
    "spot": _spot_arrival,
}


def _general_arrival(src: _Source, x: FloatArray) -> _Arrival:
    """Every form through one dispatch, a directional light's attenuation a 1 that the
    general evaluation multiplies by (the path `ShadingNeeds.general` forces)."""
    l_dir, atten, arrives = _ARRIVALS[src.form](src, x)
    return l_dir, np.ones(1) if atten is None else atten, arrives


def _shade_chunk(
    xt: FloatArray,
    nrm_t: FloatArray,
    et: FloatArray | None,
    e_ok: BoolArray | None,
    mat: MaterialArrays,
    sources: Sequence[_Source],
    lit_by: Sequence[BoolArray | None],
    ambient: FloatArray,
    needs: ShadingNeeds,
    energy_normalized: bool,
) -> FloatArray:
    """`shade` on one chunk: `xt`, `nrm_t`, `et` (unit, towards the eye; None without a
    lobe) are planar (3, n); the result is planar too. Planar columns make every dot product
    three contiguous multiply-adds, much cheaper than row-wise reductions over (n, 3) rows.
    Only the parts `needs` asks for are evaluated."""
    specular = needs.lobe
    arrival = _general_arrival if needs.by_form is None else None
    with np.errstate(all="ignore"):
        nt, _, n_ok = unit_columns(nrm_t, NORMAL_MIN_LENGTH)
        ok_pt = n_ok & np.isfinite(xt[0]) & np.isfinite(xt[1]) & np.isfinite(xt[2])
        kd = np.ascontiguousarray(mat.kd.T)
        if needs.ambient:
            out = np.ascontiguousarray((mat.emission + ambient[None, :] * mat.ka).T)
        else:  # c_a = 0: the emission alone (a copy: `out` is accumulated into)
            out = np.array(mat.emission.T, order="C")
        lobe = None
        if needs.specular and et is not None and e_ok is not None:
            exponent = _exponent(mat.p if specular == "phong" else mat.p_blinn)
            ks = np.ascontiguousarray(mat.ks.T)
            if energy_normalized:
                ks = ks * specular_normalization(exponent, specular)[None, :]
            lobe = (exponent, ks, np.any(ks != 0.0, axis=0) & e_ok, _dot3(nt, et), et)
        for src, linked in zip(sources, lit_by, strict=True):
            l_dir, atten, arrives = (arrival or _ARRIVALS[src.form])(src, xt)
            lit = ok_pt if arrives is None else ok_pt & arrives
            if linked is not None:
                lit = lit & linked
            if not lit.any():
                continue
            color = src.color
            if atten is not None:
                atten = np.minimum(atten, src.cap)
            elif src.cap < 1.0:  # a directional light brighter than the cap
                atten = np.full(xt.shape[1], src.cap)
            ndl = np.clip(_dot3(nt, l_dir), -1.0, 1.0)
            front = lit & (ndl > 0.0)
            if src.scale_d != 0.0:
                w = src.scale_d * ndl if atten is None else (src.scale_d * ndl) * atten
                out += kd * (color[:, None] * np.where(front, w, 0.0)[None, :])
            if lobe is None or src.scale_s == 0.0:
                continue
            exponent, ks, has_spec, ne, e_t = lobe
            spec_pts = front & has_spec
            if not spec_pts.any():
                continue
            if specular == "phong":
                # R·e with R = 2(n·l)n − l
                base = np.clip(2.0 * ndl * ne - _dot3(l_dir, e_t), -1.0, 1.0)
                valid = spec_pts & (base > 0.0)
            else:
                # n·h with h = (l + e)/|l + e|; |l + e|² summed from l + e itself (as
                # 2 + 2 l·e it cancels to rounding noise where l ≈ −e)
                h = l_dir + e_t
                h2 = _dot3(h, h)
                defined = h2 > HALF_VECTOR_MIN * HALF_VECTOR_MIN
                base = np.clip((ndl + ne) / np.sqrt(np.where(defined, h2, 1.0)), -1.0, 1.0)
                valid = spec_pts & defined & (base > 0.0)
            s = np.zeros_like(base)
            np.power(base, exponent, out=s, where=valid)
            s = src.scale_s * s if atten is None else (src.scale_s * s) * atten
            out += ks * (color[:, None] * s[None, :])
        out[np.isnan(out)] = 0.0
        np.clip(out, -_FINITE_MAX, _FINITE_MAX, out=out)
    return out


def _link_masks(
    lights: Sequence[NormalizedLight],
    n: int,
    mesh_paths: Sequence[str | None] | npt.ArrayLike | None,
    mesh_path: str | None,
) -> list[BoolArray | None]:
    """Per light: None (lights every point) or the (n,) mask of points its link includes."""
    masks: list[BoolArray | None] = []
    if mesh_paths is not None:
        paths = np.asarray(mesh_paths, dtype=object).reshape(-1)
        if paths.shape[0] != n:
            raise ValueError(f"mesh_paths has {paths.shape[0]} entries for {n} points")
        uniq, inverse = np.unique(paths.astype(str), return_inverse=True)
        none_mask = np.array([p is None for p in paths], dtype=np.bool_)
    for light in lights:
        if light.light_link is None:
            masks.append(None)
        elif mesh_paths is not None:
            table = np.array([light_illuminates(light, str(u)) for u in uniq], dtype=np.bool_)
            masks.append(table[inverse.reshape(-1)] | none_mask)
        elif mesh_path is not None and not light_illuminates(light, mesh_path):
            masks.append(np.zeros(n, dtype=np.bool_))
        else:
            masks.append(None)
    return masks


def shade(
    positions: npt.ArrayLike,
    normals: npt.ArrayLike,
    eye: npt.ArrayLike,
    materials: MaterialArrays,
    lights: Sequence[NormalizedLight],
    ambient: Sequence[float] | npt.ArrayLike,
    *,
    specular: Specular = "phong",
    energy_normalized: bool = True,
    eye_is_direction: bool = False,
    mesh_paths: Sequence[str | None] | npt.ArrayLike | None = None,
    mesh_path: str | None = None,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    """docs/model.md §5 at N shading points: linear RGB radiance, float64.

    Parameters
    ----------
    positions : (N, 3) float
        World-space shading points.
    normals : (N, 3) float
        Surface normals (normalized here; see `bad_normal_mask` for the ones that give no
        light). They are used as given: flip back-facing normals before calling.
    eye : (3,) or (N, 3) float
        The eye position(s); with `eye_is_direction`, unit vector(s) towards the eye
        instead (an orthographic camera's `−view direction`).
    materials : MaterialArrays of N points.
    lights : the normalized lights (form `none` is skipped).
    ambient : (3,) the scene ambient `c_a`.
    specular : "phong" `(R·e)^p` (default) or "blinn" `(n·h)^p_blinn`.
    energy_normalized : multiply `k_s` by `(p+2)/2` (Phong) / `(p_blinn+8)/8` (Blinn); False
        is the lecture-exact evaluation.
    eye_is_direction : see `eye`.
    mesh_paths : (N,) str, optional
        The prim path of each point's mesh, for light linking.
    mesh_path : str, optional
        One prim path for all N points (when `mesh_paths` is not given). Without either,
        linked lights light every point.
    needs : ShadingNeeds, optional
        The parts of the equation to evaluate: `scene_needs` of the scene the points belong
        to, or `ShadingNeeds.general(specular)` for the general path (the same pixels).
        None: `shading_needs` of these arguments.

    Returns
    -------
    color : (N, 3) float64
        Finite everywhere (never NaN, never ±inf); no numpy warning is raised.

    Raises
    ------
    ValueError
        Shapes disagree, or `needs` leaves out a part these arguments use (a lobe, the
        ambient, a light link, a light of some form).
    """
    x_all = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = x_all.shape[0]
    n_all = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if n_all.shape[0] != n:
        raise ValueError(f"{n_all.shape[0]} normals for {n} positions")
    eye_all = _points(eye, n, "eye")
    if specular not in ("phong", "blinn"):
        raise ValueError(f"unknown specular model {specular!r}; expected 'phong' or 'blinn'")
    for name in ("kd", "ks", "ka", "emission"):
        if getattr(materials, name).shape != (n, 3):
            raise ValueError(f"materials.{name} must have shape ({n}, 3)")
    for name in ("p", "p_blinn"):
        if getattr(materials, name).shape != (n,):
            raise ValueError(f"materials.{name} must have shape ({n},)")
    amb = _rgb(ambient)
    sources = _sources(lights)
    used = _needs(sources, materials.ks, amb, specular, False)
    if needs is None:
        needs = used
    elif not needs.covers(used):
        raise ValueError(
            f"shading needs {needs.to_dict()} leave out parts these points use: {used.to_dict()}"
        )
    links = _link_masks([s.light for s in sources], n, mesh_paths, mesh_path)
    out = np.zeros((n, 3), dtype=np.float64)
    for start in range(0, n, CHUNK):
        sl = slice(start, min(start + CHUNK, n))
        xt = np.ascontiguousarray(x_all[sl].T)
        et = e_ok = None
        if needs.specular:  # the eye is only in the lobe
            with np.errstate(all="ignore"):
                eye_t = np.ascontiguousarray(eye_all[sl].T)
                toward = eye_t if eye_is_direction else eye_t - xt
            et, _, e_ok = unit_columns(toward, NORMAL_MIN_LENGTH)
        out[sl] = _shade_chunk(
            xt,
            np.ascontiguousarray(n_all[sl].T),
            et,
            e_ok,
            materials.take(sl),
            sources,
            [None if m is None else m[sl] for m in links],
            amb,
            needs,
            energy_normalized,
        ).T
    return out


def shade_material(
    positions: npt.ArrayLike,
    normals: npt.ArrayLike,
    eye: npt.ArrayLike,
    materials: Sequence[ShadingMaterial],
    material_index: npt.ArrayLike,
    lights: Sequence[NormalizedLight],
    ambient: Sequence[float] | npt.ArrayLike,
    *,
    specular: Specular = "phong",
    energy_normalized: bool = True,
    eye_is_direction: bool = False,
    mesh_paths: Sequence[str | None] | npt.ArrayLike | None = None,
    mesh_path: str | None = None,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    """`shade` with the material of point k being `materials[material_index[k]]`.

    Parameters
    ----------
    materials : the distinct ShadingMaterials (e.g. `RenderScene.materials`).
    material_index : (N,) int.
    Other parameters and the result: as `shade`.
    """
    arrays = MaterialArrays.from_materials(materials, material_index)
    return shade(
        positions,
        normals,
        eye,
        arrays,
        lights,
        ambient,
        specular=specular,
        energy_normalized=energy_normalized,
        eye_is_direction=eye_is_direction,
        mesh_paths=mesh_paths,
        mesh_path=mesh_path,
        needs=needs,
    )
