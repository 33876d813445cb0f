"""UsdLux lights -> the lecture's directional / point / spot lights and an ambient term.

Pure Python and numpy over `RawLight` records: the formulas of docs/model.md §2-§3. Each light
is emitted in the simplest form that represents it exactly, and everything the conversion
loses is said in `approximations`, with the size of the error where it can be computed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usdlight.findings import Location
from usdlight.scene.arrays import FloatArray
from usdlight.scene.geometry import face_normals
from usdlight.scene.model import AssetValue, MeshRecord, RawLight, Scene

RGB = tuple[float, float, float]
Vec3 = tuple[float, float, float]

EXPOSURE_LIMIT = 50.0
"""docs/model.md §2: exposure is clamped to [-50, 50] (2^50 ~ 1e15 keeps every product finite)."""
BLACKBODY_RANGE = (1000.0, 10000.0)
"""The range `UsdLux.BlackbodyTemperatureAsRgb` clamps to."""
SINGULAR_SCALE = 1e-12
"""A transform whose 3x3 determinant (or emission-axis length) is below this has collapsed
an axis: the light has no direction or no size. float64 rounding of unit matrices is ~1e-16."""
SHEAR_TOLERANCE = 1e-6
"""|cos| between two transformed axes above this is a shear (rotations keep them at ~1e-16)."""
UNIFORM_SCALE_TOLERANCE = 1e-6
"""Relative spread of the three axis scales below which a scale counts as uniform."""
WIDE_DISTANT_DEG = 10.0
"""Half-angle above which a distant light's directional model is reported (LUX105): at 10 deg
a surface tilted 90 deg away still receives ~6 % of the facing irradiance."""
PHOTOMETRIC_MAX = 1e30
"""Largest base radiance kept as a number (more is treated as out of range, LUX104)."""

FALLBACKS: Mapping[str, Any] = {
    "intensity": 1.0,
    "exposure": 0.0,
    "color": (1.0, 1.0, 1.0),
    "normalize": False,
    "diffuse": 1.0,
    "specular": 1.0,
    "enableColorTemperature": False,
    "colorTemperature": 6500.0,
    "angle": 0.53,
    "radius": 0.5,
    "width": 1.0,
    "height": 1.0,
    "length": 1.0,
    "shaping:cone:angle": 90.0,
    "shaping:cone:softness": 0.0,
    "shaping:focus": 0.0,
    "shaping:focusTint": (0.0, 0.0, 0.0),
    "texture:file": None,
    "shaping:ies:file": None,
}
"""UsdLux schema fallbacks (pxr/usd/usdLux/schema.usda), used when a prim has no schema
fallback of its own (unknown types, ShapingAPI not applied)."""

RANGES: Mapping[str, tuple[float | None, float | None]] = {
    "intensity": (0.0, None),
    "exposure": (-EXPOSURE_LIMIT, EXPOSURE_LIMIT),
    "diffuse": (0.0, None),
    "specular": (0.0, None),
    "colorTemperature": (0.0, None),
    "angle": (0.0, 360.0),
    "radius": (0.0, None),
    "width": (0.0, None),
    "height": (0.0, None),
    "length": (0.0, None),
    "shaping:cone:angle": (0.0, 180.0),
    "shaping:cone:softness": (0.0, 1.0),
    "shaping:focus": (0.0, None),
}
"""The meaningful range of every numeric light input (None: unbounded on that side)."""

MODELED_TYPES = (
    "DistantLight",
    "SphereLight",
    "DiskLight",
    "RectLight",
    "CylinderLight",
    "DomeLight",
    "DomeLight_1",
    "GeometryLight",
)


@dataclass(frozen=True, slots=True)
class Falloff:
    """f(d²) = max(d² + d2_offset, d2_min)."""

    d2_offset: float
    d2_min: float

    def to_dict(self) -> dict[str, float]:
        return {"d2_offset": self.d2_offset, "d2_min": self.d2_min}


@dataclass(frozen=True, slots=True)
class NormalizedLight:
    """One light of the lecture's model (a UsdLux prim may become two: focusTint)."""

    path: str
    part: int
    source_type: str
    form: str
    """`directional`, `point`, `spot`, or `none` (dropped; the reason is in approximations)."""
    color: RGB
    diffuse_scale: float = 1.0
    specular_scale: float = 1.0
    position: Vec3 | None = None
    direction: Vec3 | None = None
    cone_angle_deg: float | None = None
    falloff_exponent: float | None = None
    falloff: Falloff | None = None
    approximations: tuple[str, ...] = ()
    light_link: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "path": self.path,
            "part": self.part,
            "source_type": self.source_type,
            "form": self.form,
            "color": list(self.color),
            "diffuse_scale": self.diffuse_scale,
            "specular_scale": self.specular_scale,
        }
        if self.position is not None:
            out["position"] = list(self.position)
        if self.direction is not None:
            out["direction"] = list(self.direction)
        if self.cone_angle_deg is not None:
            out["cone_angle_deg"] = self.cone_angle_deg
        if self.falloff_exponent is not None:
            out["falloff_exponent"] = self.falloff_exponent
        if self.falloff is not None:
            out["falloff"] = self.falloff.to_dict()
        out["approximations"] = list(self.approximations)
        if self.light_link is not None:
            out["light_link"] = dict(self.light_link)
        return out


@dataclass(frozen=True, slots=True)
class AmbientSource:
    """A dome light's contribution to the scene ambient `c_a`."""

    path: str
    source_type: str
    color: RGB
    approximations: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path,
            "source_type": self.source_type,
            "color": list(self.color),
            "approximations": list(self.approximations),
        }


@dataclass(frozen=True, slots=True)
class Loss:
    """Something a conversion dropped, with its measured relative error where known."""

    text: str
    error: float | None = None
    """Relative error of the irradiance (0.21 = 21 %) where it can be computed."""
    significant: bool = False
    """A loss worth a finding although it has no single error figure (texture, mesh shape)."""


@dataclass(frozen=True, slots=True)
class OutOfRange:
    """An input outside its meaningful range (or non-finite), and what was used instead."""

    attribute: str
    value: Any
    reason: str
    used: Any


@dataclass(frozen=True, slots=True)
class LightNormalization:
    """Everything normalizing one light prim produced: the record the LUX rules read."""

    raw: RawLight
    lights: tuple[NormalizedLight, ...]
    ambient: AmbientSource | None
    legacy: tuple[str, ...] = ()
    """Attributes read under their pre-21.02 names (`intensity` for `inputs:intensity`)."""
    out_of_range: tuple[OutOfRange, ...] = ()
    dropped: str | None = None
    """Why the light contributes nothing, when it does not (invisible, portal, filter...)."""
    not_modeled: tuple[str, ...] = ()
    """Features the local model ignores on a light it still models (IES, filters...)."""
    losses: tuple[Loss, ...] = ()
    notes: tuple[str, ...] = ()
    """Facts about the transform or inputs a TD should know (shear, ShapingAPI ignored)."""
    singular: bool = False
    determinant: float = 1.0
    """Of the world matrix's 3x3 part (0 for a non-finite matrix)."""
    shaping_ignored: bool = False
    distant_half_angle_deg: float | None = None
    distant_tilt_leak: float | None = None
    """For a distant light: fraction of the facing irradiance that a surface tilted 90 deg
    away still receives from the light's cone (the directional model gives it 0)."""

    def location(self, prop: str | None = None) -> Location:
        return self.raw.location(prop)


# --------------------------------------------------------------------------- inputs


class _Inputs:
    """Reads `inputs:X` (or the legacy `X`), sanitizing non-finite and out-of-range values."""

    def __init__(self, raw: RawLight) -> None:
        self.raw = raw
        self.legacy: list[str] = []
        self.out_of_range: list[OutOfRange] = []

    def check_authored(self) -> None:
        """Range-check every authored numeric and colour input, used by the light or not."""
        for name in RANGES:
            if f"inputs:{name}" in self.raw.authored or name in self.raw.authored:
                self.number(name)
        for name in ("color", "shaping:focusTint"):
            if f"inputs:{name}" in self.raw.authored or name in self.raw.authored:
                self.color(name)

    def _report(self, entry: OutOfRange) -> None:
        if all(o.attribute != entry.attribute for o in self.out_of_range):
            self.out_of_range.append(entry)

    def lookup(self, name: str) -> tuple[Any, str]:
        raw = self.raw
        full = f"inputs:{name}"
        if full in raw.authored:
            return raw.authored[full], full
        if name in raw.authored and raw.authored[name] is not None:
            if name not in self.legacy:
                self.legacy.append(name)
            return raw.authored[name], name
        if full in raw.fallbacks:
            return raw.fallbacks[full], full
        return FALLBACKS.get(name), full

    def number(self, name: str) -> float:
        """The input's value, clamped to its RANGES entry (a non-number: the fallback)."""
        low, high = RANGES.get(name, (None, None))
        value, attr = self.lookup(name)
        default = float(FALLBACKS[name])
        try:
            x = float(value)
        except (TypeError, ValueError):
            self._report(OutOfRange(attr, repr(value), "not a number", default))
            return default
        if not math.isfinite(x):
            self._report(OutOfRange(attr, str(x), "not finite", default))
            return default
        clamped = x
        if low is not None:
            clamped = max(clamped, low)
        if high is not None:
            clamped = min(clamped, high)
        if clamped != x:
            if low == 0.0 and high is None:
                why = "negative"
            elif high is None:
                why = f"below {low:g}"
            elif low is None:
                why = f"above {high:g}"
            else:
                why = f"outside [{low:g}, {high:g}]"
            self._report(OutOfRange(attr, x, why, clamped))
        return clamped

    def color(self, name: str) -> RGB:
        value, attr = self.lookup(name)
        fb = FALLBACKS[name]
        default: RGB = (float(fb[0]), float(fb[1]), float(fb[2]))
        try:
            rgb = tuple(float(c) for c in value)
        except (TypeError, ValueError):
            self._report(OutOfRange(attr, repr(value), "not a colour", list(default)))
            return default
        if len(rgb) != 3 or not all(math.isfinite(c) for c in rgb):
            self._report(OutOfRange(attr, [str(c) for c in rgb], "not finite", list(default)))
            return default
        if any(c < 0 for c in rgb):
            used = (max(rgb[0], 0.0), max(rgb[1], 0.0), max(rgb[2], 0.0))
            self._report(OutOfRange(attr, list(rgb), "negative", list(used)))
            return used
        return (rgb[0], rgb[1], rgb[2])

    def flag(self, name: str) -> bool:
        value, _ = self.lookup(name)
        return bool(value) if isinstance(value, bool | int | float) else False

    def asset(self, name: str) -> AssetValue | None:
        value, _ = self.lookup(name)
        if isinstance(value, AssetValue) and value.authored:
            return value
        return None


# ------------------------------------------------------------------------ transform


@dataclass(frozen=True, slots=True)
class _Frame:
    position: Vec3
    direction: Vec3 | None
    x: FloatArray
    y: FloatArray
    z: FloatArray
    singular: bool
    sheared: bool
    determinant: float
    """Of the 3x3 part; 0 for a non-finite matrix."""


def _frame(matrix: FloatArray) -> _Frame:
    m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
    x, y, z = m[0, :3], m[1, :3], m[2, :3]
    det = float(np.linalg.det(m[:3, :3])) if np.isfinite(m).all() else 0.0
    z_len = float(np.linalg.norm(z)) if np.isfinite(z).all() else 0.0
    singular = abs(det) < SINGULAR_SCALE or z_len < SINGULAR_SCALE
    direction = None if z_len < SINGULAR_SCALE else _vec(-z / z_len)
    sheared = False
    if not singular:
        units = [v / np.linalg.norm(v) for v in (x, y, z)]
        sheared = any(
            abs(float(np.dot(units[i], units[j]))) > SHEAR_TOLERANCE
            for i, j in ((0, 1), (0, 2), (1, 2))
        )
    position = _vec(m[3, :3]) if np.isfinite(m[3, :3]).all() else (0.0, 0.0, 0.0)
    return _Frame(position, direction, x, y, z, singular, sheared, det)


def _vec(v: Sequence[float] | FloatArray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _scale(v: RGB, k: float) -> RGB:
    return (v[0] * k, v[1] * k, v[2] * k)


def _mul(a: RGB, b: Sequence[float]) -> RGB:
    return (a[0] * float(b[0]), a[1] * float(b[1]), a[2] * float(b[2]))


def thomsen_ellipsoid_area(a: float, b: float, c: float) -> float:
    """Surface area of an ellipsoid with semi-axes a, b, c (Thomsen, p = 1.6, <= 1.06 % error)."""
    p = 1.6
    mean = ((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3.0
    return float(4.0 * math.pi * mean ** (1.0 / p))


# --------------------------------------------------------------------- error measures


def cone_irradiance(half_angle_deg: float, tilt_deg: float, n: int = 256) -> float:
    """Irradiance (per unit radiance) on a plane tilted `tilt_deg` from a uniform cone.

    Midpoint quadrature over the cone in polar coordinates: E = ∫ max(0, n·ω) dω.
    Exact closed forms exist only piecewise; this is within 1e-4 relative at n = 256.
    """
    alpha = math.radians(min(max(half_angle_deg, 0.0), 180.0))
    beta = math.radians(tilt_deg)
    theta = (np.arange(n) + 0.5) / n * alpha
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2.0 * math.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    cos_n = np.sin(beta) * np.sin(t) * np.cos(p) + np.cos(beta) * np.cos(t)
    d_omega = np.sin(t) * (alpha / n) * (2.0 * math.pi / (2 * n))
    return float(np.sum(np.maximum(cos_n, 0.0) * d_omega))


def rect_on_axis_irradiance(width: float, height: float, distance: float) -> float:
    """Exact irradiance (per unit radiance) on axis at `distance` from a Lambertian rectangle.

    Sum of four corner form factors (Howell's catalogue, C-11): with X = w/2d, Y = h/2d,
    E = 2 [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))].
    """
    x, y = width / (2.0 * distance), height / (2.0 * distance)
    sx, sy = math.sqrt(1.0 + x * x), math.sqrt(1.0 + y * y)
    return 2.0 * (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy))


def softness_affected_fraction(cone_deg: float, softness: float) -> float:
    """Fraction of a cone's solid angle whose intensity the dropped softness would change.

    UsdLux smooths the edge over the outer `softness` fraction of the cone angle.
    """
    outer = math.radians(min(cone_deg, 180.0))
    inner = outer * (1.0 - min(max(softness, 0.0), 1.0))
    total = 1.0 - math.cos(outer)
    return (math.cos(inner) - math.cos(outer)) / total if total > 0 else 0.0


# ------------------------------------------------------------------------- normalize


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


@dataclass
class _Builder:
    raw: RawLight
    inputs: _Inputs
    frame: _Frame
    losses: list[Loss] = field(default_factory=list)
    not_modeled: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def base_radiance(self) -> RGB:
        """L = intensity · 2^clamp(exposure) · color ⊙ B(T) (docs/model.md §2)."""
        i = self.inputs
        intensity = i.number("intensity")
        exposure = i.number("exposure")
        rgb = i.color("color")
        if i.flag("enableColorTemperature"):
            t = i.number("colorTemperature")
            lo, hi = BLACKBODY_RANGE
            if not lo <= t <= hi:
                used = min(max(t, lo), hi)
                self.notes.append(
                    f"colour temperature {_fmt(t)} K is outside USD's {lo:.0f}-{hi:.0f} K "
                    f"range: {used:.0f} K used"
                )
            authored, _ = i.lookup("colorTemperature")
            keys = [min(max(t, lo), hi), t]
            if isinstance(authored, int | float) and not isinstance(authored, bool):
                keys.append(float(authored))
            found = [self.raw.blackbody[k] for k in keys if k in self.raw.blackbody]
            bb = found[0] if found else (1.0, 1.0, 1.0)
            rgb = _mul(rgb, bb)
        k = intensity * 2.0**exposure
        out = _scale(rgb, k)
        if not all(math.isfinite(c) and c <= PHOTOMETRIC_MAX for c in out):
            self.inputs.out_of_range.append(
                OutOfRange("inputs:intensity", intensity, "radiance overflows", 0.0)
            )
            return (0.0, 0.0, 0.0)
        return out

    def area_scale(self) -> float:
        """|X × Y|: how the transform scales areas of the light's local XY plane."""
        return float(np.linalg.norm(np.cross(self.frame.x, self.frame.y)))


def _light(b: _Builder, form: str, color: RGB, **kw: Any) -> NormalizedLight:
    """A normalized light of `b.raw` with its diffuse/specular scales and light link."""
    return NormalizedLight(
        path=b.raw.path,
        part=kw.pop("part", 0),
        source_type=kw.pop("source_type", b.raw.type_name),
        form=form,
        color=color,
        diffuse_scale=b.inputs.number("diffuse"),
        specular_scale=b.inputs.number("specular"),
        light_link=_light_link(b.raw),
        **kw,
    )


def _light_link(raw: RawLight) -> Mapping[str, Any] | None:
    includes = raw.relationships.get("collection:lightLink:includes", ())
    excludes = raw.relationships.get("collection:lightLink:excludes", ())
    include_root = raw.value("collection:lightLink:includeRoot", True)
    if include_root is not False and not includes and not excludes:
        return None
    return {
        "include_root": bool(include_root),
        "includes": sorted(includes),
        "excludes": sorted(excludes),
    }


def _dropped(raw: RawLight, reason: str) -> NormalizedLight:
    return NormalizedLight(
        path=raw.path,
        part=0,
        source_type=raw.type_name or "(untyped)",
        form="none",
        color=(0.0, 0.0, 0.0),
        diffuse_scale=0.0,
        specular_scale=0.0,
        approximations=(reason,),
    )


def _has_shaping(raw: RawLight) -> bool:
    return "ShapingAPI" in raw.applied_schemas or any(
        k.startswith(("inputs:shaping:", "shaping:")) for k in raw.authored
    )


def _shaped_parts(
    b: _Builder,
    color: RGB,
    f_base: float,
    cone_deg: float,
    point_if_wide: bool,
    falloff: Falloff,
) -> list[NormalizedLight]:
    """Spot (or point) parts of a shaped light, with the focusTint split of docs/model.md §3."""
    i, frame = b.inputs, b.frame
    focus = i.number("shaping:focus")
    softness = i.number("shaping:cone:softness")
    tint = i.color("shaping:focusTint")
    ies = i.asset("shaping:ies:file")
    if ies is not None:
        b.not_modeled.append(f"IES profile @{ies.authored}@ ignored")
    is_point = point_if_wide and cone_deg >= 180.0
    if softness > 0 and not is_point:
        frac = softness_affected_fraction(cone_deg, softness)
        b.losses.append(
            Loss(
                f"cone softness {_fmt(softness)} dropped (hard cone edge; "
                f"{_pct(frac)} of the cone's solid angle changes)",
                frac,
            )
        )
    shares: list[tuple[RGB, float]]
    if focus > 0 and any(c != 0 for c in tint):
        shares = [
            (_mul(color, tint), f_base),
            (_mul(color, tuple(1.0 - c for c in tint)), f_base + focus),
        ]
    else:
        shares = [(color, f_base + focus)]
    # A cone of 180 degrees or more is no cone; with focus it still shapes the emission.
    kind = "point" if is_point and focus == 0 else "spot"
    parts = []
    for n, (rgb, exponent) in enumerate(shares):
        if kind == "point":
            parts.append(_light(b, "point", rgb, part=n, position=frame.position, falloff=falloff))
        else:
            parts.append(
                _light(
                    b,
                    "spot",
                    rgb,
                    part=n,
                    position=frame.position,
                    direction=frame.direction,
                    cone_angle_deg=min(cone_deg, 180.0),
                    falloff_exponent=exponent,
                    falloff=falloff,
                )
            )
    return parts


def _texture_mean(
    asset: AssetValue | None,
    texture_mean: Callable[[str, str], RGB | None] | None,
    weighting: str,
    b: _Builder,
) -> RGB:
    if asset is None:
        return (1.0, 1.0, 1.0)
    if asset.resolved is None or texture_mean is None:
        b.not_modeled.append(f"texture @{asset.authored}@ could not be read: white used")
        return (1.0, 1.0, 1.0)
    mean = texture_mean(asset.resolved, weighting)
    if mean is None:
        b.not_modeled.append(f"texture @{asset.authored}@ could not be read: white used")
        return (1.0, 1.0, 1.0)
    shown = ", ".join(f"{c:.4g}" for c in mean)
    b.losses.append(
        Loss(f"texture @{asset.authored}@ replaced by its mean ({shown})", significant=True)
    )
    return mean


def _mesh_area_centroid(mesh: MeshRecord) -> tuple[float, Vec3] | None:
    """World-space surface area and area-weighted centroid of a mesh."""
    if mesh.n_points == 0 or mesh.n_faces == 0:
        return None
    idx = mesh.face_vertex_indices
    if idx.size == 0 or idx.min() < 0 or idx.max() >= mesh.n_points:
        return None
    if int(mesh.face_vertex_counts.sum()) != idx.size:
        return None
    pts = np.asarray(mesh.points, dtype=np.float64)
    world = pts @ mesh.world_matrix[:3, :3] + mesh.world_matrix[3, :3]
    _, areas = face_normals(world, mesh.face_vertex_counts, idx)
    total = float(areas.sum())
    if not (total > 0 and math.isfinite(total)):
        return None
    counts = mesh.face_vertex_counts
    face_of = np.repeat(np.arange(counts.size), counts)
    sums = np.zeros((counts.size, 3))
    np.add.at(sums, face_of, world[idx])
    centres = sums / np.maximum(counts, 1)[:, None]
    centroid = (centres * areas[:, None]).sum(axis=0) / total
    return total, _vec(centroid)


def normalize_light(
    raw: RawLight,
    meshes: Mapping[str, MeshRecord] | None = None,
    texture_mean: Callable[[str, str], RGB | None] | None = None,
) -> LightNormalization:
    """Convert one light prim with docs/model.md §3 (see module docs).

    Parameters
    ----------
    raw : the light as extracted.
    meshes : mesh records by path (for MeshLightAPI / GeometryLight area and centroid).
    texture_mean : `(resolved_path, weighting) -> mean RGB or None`, weighting `uniform` or
        `latlong-solid-angle`; None means textures cannot be read (white is used, and said).
    """
    inputs = _Inputs(raw)
    if raw.has_light_api:
        inputs.check_authored()
    frame = _frame(raw.world_matrix)
    b = _Builder(raw, inputs, frame)
    meshes = meshes or {}
    t = raw.type_name
    lights: list[NormalizedLight] = []
    ambient: AmbientSource | None = None
    dropped: str | None = None
    extra: dict[str, Any] = {}

    if "MeshLightAPI" in raw.applied_schemas and raw.type_name not in MODELED_TYPES:
        t = "MeshLightAPI"
    if not raw.has_light_api:
        dropped = f"{raw.type_name or 'untyped'} prim is not a UsdLux light (no LightAPI)"
    elif t in ("PortalLight", "PluginLight") or "LightFilter" in t or t == "PluginLightFilter":
        dropped = f"{t} is not modelled by local illumination"
    elif t not in (*MODELED_TYPES, "MeshLightAPI"):
        dropped = f"{t or 'untyped'} light type is unknown to usdlight"
    elif not raw.visible:
        dropped = "invisible"

    for rel in sorted(raw.relationships.get("light:filters", ())):
        b.not_modeled.append(f"light filter {rel} ignored")
    if "ShadowAPI" in raw.applied_schemas and raw.authored.get("inputs:shadow:enable") is False:
        b.notes.append("shadows are disabled; local illumination casts none anyway")

    if dropped is None:
        L = b.base_radiance()
        normalize = inputs.flag("normalize")
        if all(c == 0 for c in L):
            dropped = "zero intensity" if inputs.number("intensity") == 0 else "zero colour"
        elif frame.singular and t not in ("DomeLight", "DomeLight_1"):
            dropped = "transform is singular (an axis scaled to zero): no direction or size"
        else:
            if frame.sheared:
                b.notes.append("sheared transform: direction taken as -Z of the world matrix")
            if t in ("DomeLight", "DomeLight_1", "DistantLight", "CylinderLight") and _has_shaping(
                raw
            ):
                b.notes.append(f"ShapingAPI has no effect on a {t}")
                extra["shaping_ignored"] = True
            if t in ("DomeLight", "DomeLight_1"):
                ambient = _dome(b, L, texture_mean)
            elif t == "DistantLight":
                lights, distant = _distant(b, L, normalize)
                extra.update(distant)
            elif t == "SphereLight":
                lights = _sphere(b, L, normalize)
            elif t in ("DiskLight", "RectLight"):
                lights = _disk_or_rect(b, L, normalize, t, texture_mean)
            elif t == "CylinderLight":
                lights = _cylinder(b, L, normalize)
            else:  # GeometryLight or MeshLightAPI
                lights, why = _mesh_light(b, L, normalize, meshes)
                dropped = why

    if dropped is not None:
        lights = [_dropped(raw, dropped)]
        ambient = None
    approximations = tuple(
        [x.text for x in b.losses]
        + b.not_modeled
        + b.notes
        + [f"{o.attribute} {o.value} {o.reason}: {o.used} used" for o in inputs.out_of_range]
    )
    if dropped is None:
        lights = [dataclasses.replace(x, approximations=approximations) for x in lights]
        if ambient is not None:
            ambient = dataclasses.replace(ambient, approximations=approximations)
    return LightNormalization(
        raw=raw,
        lights=tuple(lights),
        ambient=ambient,
        legacy=tuple(dict.fromkeys(inputs.legacy)),
        out_of_range=tuple(inputs.out_of_range),
        dropped=dropped,
        not_modeled=tuple(b.not_modeled),
        losses=tuple(b.losses),
        notes=tuple(b.notes),
        singular=frame.singular,
        determinant=frame.determinant,
        shaping_ignored=bool(extra.get("shaping_ignored", False)),
        distant_half_angle_deg=extra.get("half_angle"),
        distant_tilt_leak=extra.get("tilt_leak"),
    )


def _dome(
    b: _Builder, L: RGB, texture_mean: Callable[[str, str], RGB | None] | None
) -> AmbientSource:
    tex = _texture_mean(b.inputs.asset("texture:file"), texture_mean, "latlong-solid-angle", b)
    diffuse = b.inputs.number("diffuse")
    b.losses.append(Loss("all directionality of the dome dropped (uniform ambient)"))
    color = _scale(_mul(L, tex), diffuse)
    return AmbientSource(b.raw.path, b.raw.type_name, color)


def _distant(b: _Builder, L: RGB, normalize: bool) -> tuple[list[NormalizedLight], dict[str, Any]]:
    angle = b.inputs.number("angle")
    half = min(max(angle / 2.0, 0.0), 180.0)
    s2 = math.sin(math.radians(min(half, 90.0))) ** 2
    if normalize:
        k = (
            1.0 / math.pi
            if half <= 90.0
            else 1.0 / (math.pi * (2.0 - math.sin(math.radians(half)) ** 2))
        )
    else:
        k = 1.0 / math.pi if half == 0.0 else (s2 if half <= 90.0 else 1.0)
    extra: dict[str, Any] = {"half_angle": half}
    if half > 0:
        facing = cone_irradiance(half, 0.0)
        leak = cone_irradiance(half, 90.0) / facing if facing > 0 else 0.0
        extra["tilt_leak"] = leak
        b.losses.append(
            Loss(
                f"angular size {_fmt(angle)} deg dropped: one direction; a surface at 90 deg "
                f"still gets {_pct(leak)} of the facing irradiance, modelled as 0",
                leak,
            )
        )
    light = _light(b, "directional", _scale(L, k), direction=b.frame.direction)
    return [light], extra


def _sphere(b: _Builder, L: RGB, normalize: bool) -> list[NormalizedLight]:
    r = b.inputs.number("radius")
    # The unit sphere maps to an ellipsoid whose semi-axes are the singular values of the 3x3
    # (row lengths are not: a shear keeps them at 1 while squashing the sphere).
    sx, sy, sz = (
        float(s)
        for s in np.linalg.svd(np.stack([b.frame.x, b.frame.y, b.frame.z]), compute_uv=False)
    )
    mean = (sx + sy + sz) / 3.0
    if mean > 0 and (max(sx, sy, sz) - min(sx, sy, sz)) <= UNIFORM_SCALE_TOLERANCE * mean:
        r_world = r * mean
    else:
        area = thomsen_ellipsoid_area(r * sx, r * sy, r * sz)
        r_world = math.sqrt(area / (4.0 * math.pi))
        b.losses.append(
            Loss(
                f"non-uniform scale ({_fmt(sx)}, {_fmt(sy)}, {_fmt(sz)}): ellipsoid treated as a "
                f"sphere of equal area, radius {_fmt(r_world)} (Thomsen's approximation)",
                significant=True,
            )
        )
    color = _scale(L, 1.0 / (4.0 * math.pi)) if normalize else _scale(L, r_world * r_world)
    falloff = Falloff(0.0, r_world * r_world)
    if r_world == 0 and not normalize:
        b.notes.append("radius 0 with normalize off emits no light")
    if _has_shaping(b.raw):
        cone = b.inputs.number("shaping:cone:angle")
        parts = _shaped_parts(b, color, 0.0, cone, True, falloff)
        return parts
    return [_light(b, "point", color, position=b.frame.position, falloff=falloff)]


def _disk_or_rect(
    b: _Builder,
    L: RGB,
    normalize: bool,
    kind: str,
    texture_mean: Callable[[str, str], RGB | None] | None,
) -> list[NormalizedLight]:
    scale = b.area_scale()
    if kind == "DiskLight":
        r = b.inputs.number("radius")
        r2 = r * r * scale
        color = _scale(L, 1.0 / math.pi) if normalize else _scale(L, r2)
        falloff = Falloff(r2, 0.0)
        b.losses.append(Loss("disk near field: exact on the axis, approximate off it"))
    else:
        w = b.inputs.number("width")
        h = b.inputs.number("height")
        wh = w * h * scale
        tex = _texture_mean(b.inputs.asset("texture:file"), texture_mean, "uniform", b)
        L = _mul(L, tex)
        color = _scale(L, 1.0 / math.pi) if normalize else _scale(L, wh / math.pi)
        falloff = Falloff(wh / math.pi, 0.0)
        if wh > 0:
            sx = float(np.linalg.norm(b.frame.x)) * w
            sy = float(np.linalg.norm(b.frame.y)) * h
            d = math.sqrt(wh)
            exact = rect_on_axis_irradiance(sx, sy, d)
            model = math.pi * (wh / math.pi) / (d * d + wh / math.pi)
            err = abs(model - exact) / exact if exact > 0 else 0.0
            b.losses.append(
                Loss(
                    f"rect shape {_fmt(sx)} x {_fmt(sy)} dropped: on-axis irradiance off by "
                    f"{_pct(err)} at distance {_fmt(d)}",
                    err,
                )
            )
    cone = 90.0
    if _has_shaping(b.raw):
        cone = min(b.inputs.number("shaping:cone:angle"), 90.0)
    parts = _shaped_parts(b, color, 1.0, cone, False, falloff)
    return parts


def _cylinder(b: _Builder, L: RGB, normalize: bool) -> list[NormalizedLight]:
    length = b.inputs.number("length") * float(np.linalg.norm(b.frame.x))
    r = b.inputs.number("radius") * math.sqrt(float(np.linalg.norm(np.cross(b.frame.y, b.frame.z))))
    color = _scale(L, 1.0 / (4.0 * math.pi)) if normalize else _scale(L, r * length / 2.0)
    b.losses.append(
        Loss(
            "cylinder treated as an isotropic point of equal power: broadside irradiance "
            "-21.5 % (π/4), along the axis more than the real light",
            1.0 - math.pi / 4.0,
        )
    )
    return [
        _light(
            b,
            "point",
            color,
            position=b.frame.position,
            falloff=Falloff(0.0, r * r),
        )
    ]


def _mesh_light(
    b: _Builder, L: RGB, normalize: bool, meshes: Mapping[str, MeshRecord]
) -> tuple[list[NormalizedLight], str | None]:
    raw = b.raw
    is_geometry_light = raw.type_name == "GeometryLight"
    targets = raw.relationships.get("geometry", ()) if is_geometry_light else ()
    if is_geometry_light and not targets:
        return [], "GeometryLight has no geometry target"
    path = targets[0] if targets else raw.path
    mesh = meshes.get(path)
    if mesh is None:
        return [], f"emitting geometry {path} is not a readable mesh"
    found = _mesh_area_centroid(mesh)
    if found is None:
        return [], f"emitting mesh {path} has no area"
    area, centroid = found
    color = _scale(L, 1.0 / (4.0 * math.pi)) if normalize else _scale(L, area / (4.0 * math.pi))
    b.losses.append(
        Loss(
            f"emitting mesh shape (area {_fmt(area)}) replaced by a point at its centroid",
            significant=True,
        )
    )
    light = _light(
        b,
        "point",
        color,
        source_type="GeometryLight" if is_geometry_light else "MeshLightAPI",
        position=centroid,
        falloff=Falloff(0.0, area / math.pi),
    )
    return [light], None


def normalize_scene_lights(
    scene: Scene, texture_mean: Callable[[str, str], RGB | None] | None = None
) -> tuple[LightNormalization, ...]:
    """Every light of the scene normalized, sorted by path."""
    meshes = {m.path: m for m in scene.meshes}
    return tuple(
        normalize_light(raw, meshes, texture_mean)
        for raw in sorted(scene.lights, key=lambda r: r.path)
    )


def scene_ambient(normalized: Sequence[LightNormalization]) -> RGB:
    """c_a: the sum of every dome light's ambient (0 without one: UsdLux has no ambient)."""
    total = [0.0, 0.0, 0.0]
    for n in normalized:
        if n.ambient is not None:
            for k in range(3):
                total[k] += n.ambient.color[k]
    return (total[0], total[1], total[2])
