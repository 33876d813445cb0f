"""UsdLux lights -> the lecture's directional / point / spot lights and an ambient term.

The conversion of docs/model.md §2-§3, one function per UsdLux type (`_distant`, `_sphere`,
`_disk_or_rect`, `_cylinder`, `_dome`, `_mesh_light`, and `_shaped_parts` for ShapingAPI),
driven by `normalize_light`. Each light is emitted in the simplest form that represents it
exactly, and everything the conversion loses is said in `approximations`, with the size of
the error (from `measures`) where it can be computed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usdlight.scene.geometry import face_normals
from usdlight.scene.lights.frame import LightFrame, light_frame, vec3
from usdlight.scene.lights.inputs import LightInputs
from usdlight.scene.lights.measures import (
    CYLINDER_BROADSIDE_LOSS,
    distant_tilt_leak,
    float32_cone_error,
    rect_as_disk_error,
    softness_affected_fraction,
    thomsen_ellipsoid_area,
)
from usdlight.scene.lights.records import (
    RGB,
    AmbientSource,
    Falloff,
    LightNormalization,
    Loss,
    NormalizedLight,
    OutOfRange,
    Vec3,
)
from usdlight.scene.model import BLACKBODY_RANGE, AssetValue, MeshRecord, RawLight, Scene
from usdlight.tolerances import LIGHT_UNIFORM_SCALE_REL, PREVIEW_CONE_MIN_DEG

PHOTOMETRIC_MAX = 1e30
"""Largest base radiance kept as a number (more is treated as out of range, LUX104, and the
light as dark: docs/model.md §2). A limit of the model, not a tolerance: it keeps every
product of the shading equation finite in float64, and the shading model caps a light's
arriving colour at the same 1e30."""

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

"""The UsdLux types the model converts (MeshLightAPI is recognised by its applied schema)."""

_RADIANCE_ABOVE = f"above the radiance limit {PHOTOMETRIC_MAX:g}"
"""Why an intensity (with its exposure and colour) is out of range."""
_SIZE_INPUTS = {
    "SphereLight": ("radius",),
    "DiskLight": ("radius",),
    "RectLight": ("width", "height"),
    "CylinderLight": ("radius", "length"),
}
"""The inputs that size each emitter: what is reported when its world-space size overflows."""

UNSHAPED_TYPES = ("DistantLight", "DomeLight", "DomeLight_1", "CylinderLight")
"""Light types on which ShapingAPI does nothing (renderers ignore it there): it is noted, and
LUX106 reports it."""


def _scale(v: RGB, k: float) -> RGB:
    return (v[0] * k, v[1] * k, v[2] * k)


def _mul(a: RGB, b: Sequence[float]) -> RGB:
    return (a[0] * float(b[0]), a[1] * float(b[1]), a[2] * float(b[2]))


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _pct(x: float) -> str:
    percent = 100.0 * x
    return f"{percent:.1f} %" if abs(percent) < 1e5 else f"{percent:.3g} %"


@dataclass
class _Builder:
    raw: RawLight
    inputs: LightInputs
    frame: LightFrame
    losses: list[Loss] = field(default_factory=list)
    not_modeled: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    too_bright: bool = False
    """The base radiance exceeded PHOTOMETRIC_MAX (and was replaced by 0)."""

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
                OutOfRange("inputs:intensity", intensity, _RADIANCE_ABOVE, 0.0)
            )
            self.too_bright = True
            return (0.0, 0.0, 0.0)
        return out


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


def has_shaping(raw: RawLight) -> bool:
    """ShapingAPI applied, or a shaping input authored (with or without `inputs:`)."""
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
    if kind == "spot" and cone_deg < PREVIEW_CONE_MIN_DEG:
        err = float32_cone_error(cone_deg)
        drawn = "draws no light at all" if err >= 1.0 else f"is off by up to {_pct(err)}"
        b.losses.append(
            Loss(
                f"cone {_fmt(cone_deg)} deg is narrower than the float32 Phong preview resolves "
                f"({PREVIEW_CONE_MIN_DEG:g} deg): its lit area {drawn} there (the reference "
                "is exact)",
                err,
            )
        )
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
    return total, vec3(centroid)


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
    inputs = LightInputs(raw)
    if raw.has_light_api:
        inputs.check_authored()
    frame = light_frame(raw.world_matrix)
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
        if b.too_bright:
            dropped = f"radiance out of range ({_RADIANCE_ABOVE})"
        elif all(c == 0 for c in L):
            dropped = "zero intensity" if inputs.number("intensity") == 0 else "zero colour"
        elif frame.singular and t not in ("DomeLight", "DomeLight_1"):
            dropped = "transform is singular (an axis scaled to zero): no direction or size"
        else:
            if frame.sheared:
                b.notes.append("sheared transform: direction taken as -Z of the world matrix")
            if t in UNSHAPED_TYPES and has_shaping(raw):
                b.notes.append(f"ShapingAPI has no effect on a {t}")
                extra["shaping_ignored"] = True
            # Sizes and scales far from 1 may overflow (1e200 squared): the numbers come
            # out infinite and the light is dropped below, so numpy need not warn.
            with np.errstate(over="ignore", invalid="ignore"):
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

    if dropped is None and not all(_finite_light(x) for x in lights):
        # a size whose world-space square or area leaves float64 (a radius of 1e155): no
        # finite colour or falloff says what the light delivers
        for name in _SIZE_INPUTS.get(t, ()):
            value, attr = inputs.lookup(name)
            inputs.out_of_range.append(OutOfRange(attr, value, "a size that overflows", 0.0))
        dropped = "its world-space size overflows float64 (no finite colour or falloff)"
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


def _finite_light(light: NormalizedLight) -> bool:
    """Whether every number the model reads from `light` (colour, falloff) is finite."""
    fo = light.falloff
    values = (*light.color, *((fo.d2_offset, fo.d2_min) if fo is not None else ()))
    return all(math.isfinite(v) for v in values)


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
        leak = distant_tilt_leak(half)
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
    if mean > 0 and (max(sx, sy, sz) - min(sx, sy, sz)) <= LIGHT_UNIFORM_SCALE_REL * mean:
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
    if has_shaping(b.raw):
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
    scale = b.frame.area_scale()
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
            err = rect_as_disk_error(sx, sy, wh)
            b.losses.append(
                Loss(
                    f"rect shape {_fmt(sx)} x {_fmt(sy)} dropped: on-axis irradiance off by "
                    f"{_pct(err)} at distance {_fmt(d)}",
                    err,
                )
            )
    cone = 90.0
    if has_shaping(b.raw):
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
            CYLINDER_BROADSIDE_LOSS,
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
