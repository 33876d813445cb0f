"""LUX1xx: lights, read through their normalization into the lecture's model."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.findings import Finding, Location, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.arrays import FloatArray
from usdlight.scene.lights import (
    UNSHAPED_TYPES,
    LightNormalization,
    NormalizedLight,
    has_shaping,
)
from usdlight.scene.model import Scene
from usdlight.shading.model import MaterialArrays, light_illuminates, shade
from usdlight.tolerances import (
    DISTANT_MAX_HALF_ANGLE_DEG,
    LIGHT_MIN_ERROR,
    LIGHT_NEGLIGIBLE_SHARE,
)
from usdlight.vectors import unit_rows, unit_vector

_QUIET_DROPS = ("invisible", "zero intensity", "zero colour")
"""Dropped lights the author switched off on purpose: reported as info, not a warning."""
_TEXTURE_UNREADABLE = re.compile(r"^texture @.*@ could not be read")
"""How the light normalizer words a texture it cannot read (unresolved or not an image)."""


@rule(code="LUX101", name="light-legacy-attribute", target=LightNormalization, severity="warning")
def light_legacy_attribute(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A light attribute is authored only under its pre-21.02 name (no `inputs:` prefix).

    ## What it does
    Reports light inputs such as `intensity`, `exposure` or `radius` authored without the
    `inputs:` prefix UsdLux has required since USD 21.02, when the prefixed name is not
    authored. usdlight reads the old value (and models the light with it).

    ## Why it matters
    Current USD silently ignores the old names: the light renders at its schema defaults
    (intensity 1, white, radius 0.5) in every up-to-date DCC and renderer, not as authored.

    ## Example
    ```usda
    def SphereLight "Key"
    {
        float intensity = 50
    }
    ```

    ## Fix
    Rename the attributes (`inputs:intensity`), e.g. with `usdfixbrokenpixarschemas` or by
    re-exporting from a current DCC plugin.
    """
    if not n.legacy:
        return
    names = list(n.legacy)
    yield ctx.finding(
        n.location(names[0]),
        f"{len(names)} light input(s) authored under pre-21.02 names ({', '.join(names)}); "
        "current USD ignores them",
        data={"count": len(names), "attributes": names},
        fix="Rename them with the inputs: prefix (e.g. inputs:intensity).",
    )


@rule(code="LUX102", name="light-not-modeled", target=LightNormalization, severity="warning")
def light_not_modeled(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A light (or a filter, IES profile or portal) that local illumination drops.

    ## What it does
    Reports a light prim that contributes nothing to the normalized scene (portal, plugin,
    filter, unknown type, a prim without LightAPI, an emitting mesh without area), and
    features of a modelled light that are ignored (light filters, IES profiles, textures
    that cannot be read). Lights that are invisible or have zero intensity are reported as
    info: the author switched them off.

    A light texture (a dome's or a rect's `texture:file`) that does not resolve or cannot
    be read is its own finding, an **error**, the same policy as MAT203 for material
    textures: a file the asset names and does not ship is a broken publish, not an
    approximation. Every renderer shows something other than what was authored (usdlight
    and most renderers light with white instead of the environment).

    ## Why it matters
    Previews and the reference render show the scene without them; a TD comparing with the
    production render needs to know which lights are missing and why.

    ## Example
    ```usda
    def PortalLight "Window"
    {
    }
    ```

    ## Fix
    Nothing to fix if the light is meant for the production renderer only. Otherwise give
    the light a modelled type (a RectLight for a window), or bake the filter into the light.
    """
    if n.dropped is not None and n.singular:
        return  # LUX107 says why
    if n.dropped is not None:
        quiet = n.dropped in _QUIET_DROPS
        yield ctx.finding(
            n.location(),
            f"not modelled: {n.dropped}",
            data={"reason": n.dropped, "type": n.raw.type_name},
            severity=Severity.INFO if quiet else None,
            fix="Use a modelled light type, or accept that previews leave it out.",
        )
    elif n.not_modeled:
        missing = [f for f in n.not_modeled if _TEXTURE_UNREADABLE.match(f)]
        others = [f for f in n.not_modeled if f not in missing]
        for feature in missing:
            yield ctx.finding(
                n.location(),
                feature,
                data={"count": 1, "features": [feature]},
                severity=Severity.ERROR,
                fix="Ship the texture with the asset or correct the path.",
            )
        if others:
            yield ctx.finding(
                n.location(),
                f"{len(others)} feature(s) ignored: {'; '.join(others)}",
                data={"count": len(others), "features": others},
                fix="Accept that previews leave them out, or bake them into the light.",
            )


@rule(
    code="LUX103",
    name="light-approximated",
    target=LightNormalization,
    severity="info",
    options={"min_error": LIGHT_MIN_ERROR},
)
def light_approximated(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A light whose normalized form loses something measurable.

    ## What it does
    Reports a light whose conversion to a directional, point or spot light drops something
    with a measured irradiance error of at least `min_error` (cone softness, a rect's shape,
    a cylinder's anisotropy), or a loss without one figure that still changes the picture
    (a texture replaced by its mean, an emitting mesh replaced by a point, an ellipsoid by
    a sphere). `data.losses` lists each with its error.

    ## Why it matters
    The previews, the reference render and `bench` are exact for the normalized light; this
    says how far that light is from the one authored, so a TD knows what to trust.

    ## Example
    A `CylinderLight`: modelled as an isotropic point of equal power, its broadside
    irradiance is 21.5 % low.

    ## Fix
    Usually none: the finding documents the approximation. Prefer sphere, disk or distant
    lights where the preview must match exactly.

    ## Options
    - `min_error` (float, default 0.01): the smallest relative irradiance error reported.
    """
    if n.dropped is not None or n.distant_half_angle_deg is not None:
        return  # a distant light's one loss, its angular size, is LUX105's
    limit = ctx.option("min_error")
    losses = [x for x in n.losses if x.significant or (x.error is not None and x.error >= limit)]
    if not losses:
        return
    errors = [x.error for x in losses if x.error is not None]
    yield ctx.finding(
        n.location(),
        "; ".join(x.text for x in losses),
        data={
            "count": len(losses),
            "max_error": max(errors) if errors else None,
            "losses": [{"text": x.text, "error": x.error} for x in losses],
        },
        fix="Nothing to change unless previews must match: prefer sphere, disk or distant lights.",
    )


@rule(
    code="LUX104",
    name="light-parameter-out-of-range",
    target=LightNormalization,
    severity="warning",
)
def light_parameter_out_of_range(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A light input outside its meaningful range, or not a finite number.

    ## What it does
    Reports negative intensity, exposure beyond ±50, cone angles outside [0, 180], softness
    outside [0, 1], negative focus, negative colours or sizes, and NaN or infinite values,
    with the value usdlight used instead. Non-finite values are errors.

    ## Why it matters
    Renderers disagree on such values: some clamp, some light the scene negative, some turn
    every pixel NaN. The asset does not mean what its author intended anywhere.

    ## Example
    ```usda
    def SphereLight "Key" (
        prepend apiSchemas = ["ShapingAPI"]
    )
    {
        float inputs:shaping:cone:angle = 200
        float inputs:intensity = nan
    }
    ```

    ## Fix
    Author values in range: intensity >= 0, cone angle in [0, 180], softness in [0, 1],
    focus >= 0.
    """
    if not n.out_of_range:
        return
    items = list(n.out_of_range)
    nonfinite = any(o.reason in ("not finite", "not a number", "not a colour") for o in items)
    yield ctx.finding(
        n.location(items[0].attribute),
        "; ".join(f"{o.attribute} = {o.value} is {o.reason} ({o.used} used)" for o in items),
        data={
            "count": len(items),
            "values": [
                {
                    "attribute": o.attribute,
                    "value": str(o.value),
                    "reason": o.reason,
                    "used": o.used,
                }
                for o in items
            ],
        },
        severity=Severity.ERROR if nonfinite else None,
        fix="Author a finite value in the input's range.",
    )


@rule(
    code="LUX105",
    name="distant-light-too-wide",
    target=LightNormalization,
    severity="warning",
    options={"max_half_angle_deg": DISTANT_MAX_HALF_ANGLE_DEG},
)
def distant_light_too_wide(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A distant light so wide that a single direction models it poorly.

    ## What it does
    Reports a DistantLight whose `inputs:angle` gives a half-angle above
    `max_half_angle_deg`, with `data.tilt_leak`: the fraction of the facing irradiance that
    a surface turned 90 degrees away still receives from the real light, where the
    directional model gives nothing.

    ## Why it matters
    A sun is 0.53 degrees wide. A distant light tens of degrees wide is a sky: the
    terminator of every object moves and shadowed sides brighten in a real renderer, which
    a directional preview cannot show.

    ## Example
    ```usda
    def DistantLight "Sky"
    {
        float inputs:angle = 120
    }
    ```

    ## Fix
    Use a DomeLight for sky light and keep the distant light sun-sized.

    ## Options
    - `max_half_angle_deg` (float, default 10.0): the widest half-angle accepted.
    """
    half = n.distant_half_angle_deg
    if half is None or n.dropped is not None or half <= ctx.option("max_half_angle_deg"):
        return
    leak = n.distant_tilt_leak or 0.0
    yield ctx.finding(
        n.location("inputs:angle"),
        f"angle {2 * half:.4g} deg: a surface at 90 deg still receives {100 * leak:.1f} % "
        "of the facing irradiance, which a single direction models as 0",
        data={"half_angle_deg": half, "tilt_leak": leak},
        fix="Use a DomeLight for sky light; keep distant lights sun-sized.",
    )


@rule(code="LUX106", name="light-shaping-ignored", target=LightNormalization, severity="info")
def light_shaping_ignored(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """ShapingAPI is applied to a light type on which it does nothing.

    ## What it does
    Reports ShapingAPI (cone, focus, IES) on a DistantLight, DomeLight or CylinderLight.
    A light switched off by its intensity or colour (intensity <= 0, reported by LUX102 /
    LUX104) is reported too, and the message says the light is off: its shaping would still
    do nothing once it is turned on.

    ## Why it matters
    The author expected a shaped light; renderers ignore the shaping on these types, so the
    light is wider than intended. Often an exporter applies ShapingAPI to every light.

    ## Example
    ```usda
    def DistantLight "Sun" (
        prepend apiSchemas = ["ShapingAPI"]
    )
    {
        float inputs:shaping:cone:angle = 20
    }
    ```

    ## Fix
    Remove ShapingAPI, or use a SphereLight, DiskLight or RectLight for a shaped light.
    """
    fix = "Remove ShapingAPI, or use a sphere, disk or rect light for a shaped light."
    if n.shaping_ignored and n.dropped is None:
        yield ctx.finding(
            n.location(),
            f"ShapingAPI has no effect on a {n.raw.type_name}",
            data={"type": n.raw.type_name},
            fix=fix,
        )
    elif n.dropped in _OFF_BY_VALUE and n.raw.type_name in UNSHAPED_TYPES and has_shaping(n.raw):
        yield ctx.finding(
            n.location(),
            f"ShapingAPI has no effect on a {n.raw.type_name} (the light is off now, "
            f"{n.dropped}; the shaping is still ignored once it is turned on)",
            data={"type": n.raw.type_name, "off": n.dropped},
            fix=fix,
        )


_OFF_BY_VALUE = ("zero intensity", "zero colour")
"""Drop reasons of a light switched off by its values (intensity <= 0, black colour): the
normalizer stops before its shaping check, so LUX106 looks at the raw light itself."""


@rule(code="LUX107", name="light-transform-singular", target=LightNormalization, severity="error")
def light_transform_singular(n: LightNormalization, ctx: RuleContext) -> Iterator[Finding]:
    """A light's world transform collapses an axis (zero scale): no direction or no size.

    ## What it does
    Reports a light whose world matrix is not invertible (determinant 0, or a zero or
    non-finite emission axis). The light is dropped from the normalized scene.

    ## Why it matters
    Renderers give such a light no direction and no area: it emits nothing, or NaN where
    `normalize` divides by its area. Usually an animation keyed to scale 0 to hide it.

    ## Example
    ```usda
    def SphereLight "Key"
    {
        double3 xformOp:scale = (0, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:scale"]
    }
    ```

    ## Fix
    Hide lights with `visibility = "invisible"` instead of a zero scale.
    """
    if n.singular and n.raw.type_name not in ("DomeLight", "DomeLight_1"):
        yield ctx.finding(
            n.location("xformOpOrder"),
            "world transform is singular (an axis scaled to zero): the light is dropped",
            data={"determinant": n.determinant},
            fix='Hide lights with visibility = "invisible" instead of a zero scale.',
        )


# --------------------------------------------------------------------------- LUX108


@dataclass(frozen=True, slots=True)
class SceneLighting:
    """Every light of one scene, normalized, with the scene's meshes: what LUX108 reads.

    A light's share of the light at a point depends on every other light there, so the rule
    sees them all at once; of the meshes it reads only what extraction always reads
    (`MeshRecord.world_bounds`, visibility, purpose, path), never a point array.
    """

    scene: Scene
    lights: tuple[LightNormalization, ...]

    def location(self) -> Location:
        return self.scene.stage.location()


SAMPLED_BOXES_MAX: Final = 256
"""Tuning: at most this many meshes' boxes give their corners and centre to LUX108 (9
points each, so at most 2,304 points whatever the stage: the cost is lights x points); a
stage with more takes every k-th box in path order (k = ceil(count / this)). The points
nearest each light and where each spot's axis enters the geometry are still taken over
every box, so the near field of each light is always sampled."""


def box_samples(boxes: FloatArray) -> FloatArray:
    """The 8 corners and the centre of each box.

    Parameters
    ----------
    boxes : (m, 2, 3) float, (min, max) rows.

    Returns
    -------
    points : (m, 9, 3) float64
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
    pick = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])  # (8, 3) of 0 / 1
    corners = np.where(pick[None, :, :] == 1, b[:, 1:2, :], b[:, 0:1, :])
    centre = b.mean(axis=1, keepdims=True)
    out: FloatArray = np.concatenate([corners, centre], axis=1)
    return out


def nearest_box_points(boxes: FloatArray, point: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The point of each box nearest to `point`, and its distance.

    Parameters
    ----------
    boxes : (m, 2, 3) float
    point : (3,) float

    Returns
    -------
    nearest : (m, 3) float64 (`point` clamped into each box)
    distance : (m,) float64
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
    p = np.asarray(point, dtype=np.float64).reshape(1, 3)
    nearest: FloatArray = np.clip(p, b[:, 0, :], b[:, 1, :])
    distance: FloatArray = np.linalg.norm(nearest - p, axis=1)
    return nearest, distance


def ray_box_entry(
    boxes: FloatArray, origin: npt.ArrayLike, direction: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Where the ray `origin + t direction` (t >= 0) first meets each box (the slab method).

    Parameters
    ----------
    boxes : (m, 2, 3) float
    origin, direction : (3,) float (`direction` need not be unit)

    Returns
    -------
    entry : (m, 3) float64: the first point of the ray inside the box (the origin itself
        when it is inside); NaN rows where the ray misses the box
    t : (m,) float64: the ray parameter there; +inf where it misses
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 2, 3)
    o = np.asarray(origin, dtype=np.float64).reshape(1, 3)
    d = np.asarray(direction, dtype=np.float64).reshape(1, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (b[:, 0, :] - o) / d
        t1 = (b[:, 1, :] - o) / d
    # an axis the ray runs parallel to: inside that slab for every t, or never
    parallel = d == 0.0
    inside = (o >= b[:, 0, :]) & (o <= b[:, 1, :])
    lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1))
    hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1))
    t_in = np.maximum(lo.max(axis=1), 0.0)
    t_out = hi.min(axis=1)
    hit = t_in <= t_out
    t: FloatArray = np.where(hit, t_in, np.inf)
    entry: FloatArray = np.where(hit[:, None], o + np.where(hit, t_in, 0.0)[:, None] * d, np.nan)
    return entry, t


def _toward(light: NormalizedLight, points: FloatArray) -> FloatArray:
    """(n, 3) unit vectors from each point towards `light` (zero where it has no direction)."""
    if light.form == "directional":
        axis = unit_vector(light.direction or (0.0, 0.0, 0.0))
        toward = np.zeros(3) if axis is None else -axis
        return np.broadcast_to(toward, points.shape).copy()
    position = np.asarray(light.position or (0.0, 0.0, 0.0), dtype=np.float64)
    out: FloatArray = unit_rows(position[None, :] - points).unit
    return out


def arriving_light(
    light: NormalizedLight, points: npt.ArrayLike, mesh_paths: Sequence[str | None]
) -> FloatArray:
    """The light `light` delivers at each point: the radiance of a white Lambertian surface
    there facing it (`c_i`, docs/model.md §2's E⊥/π), times the larger of its diffuse and
    specular scales; 0 where it does not reach (outside a spot's cone, unlinked meshes).

    The model itself (`shading.model.shade`) evaluates it, with the normal turned to the
    light, so the falloff, the cone, the light link and every guard are the model's own.

    Parameters
    ----------
    light : a directional, point or spot light (other forms give 0).
    points : (n, 3) float, world space.
    mesh_paths : (n,) the mesh each point belongs to (for light links).

    Returns
    -------
    color : (n, 3) float64, finite, >= 0
    """
    x = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = x.shape[0]
    if light.form not in ("directional", "point", "spot") or n == 0:
        return np.zeros((n, 3), dtype=np.float64)
    scale = max(light.diffuse_scale, light.specular_scale, 0.0)
    lit = dataclasses.replace(light, diffuse_scale=scale, specular_scale=0.0)
    face = _toward(light, x)
    white = MaterialArrays.uniform(n, kd=(1.0, 1.0, 1.0), ka=(0.0, 0.0, 0.0))
    paths = None if light.light_link is None else list(mesh_paths)  # no link: lights all
    return shade(x, face, face, white, [lit], (0.0, 0.0, 0.0), eye_is_direction=True,
                 mesh_paths=paths)  # fmt: skip


SHARE_CHUNK: Final = 4096
"""Tuning: points whose shares `light_shares` computes at once ((points x lights x lights)
float64 temporaries: 8 MiB for 16 lights)."""


def light_shares(
    lights: Sequence[LightNormalization], points: npt.ArrayLike, mesh_paths: Sequence[str | None]
) -> FloatArray:
    """Each light's largest share of the light falling on a surface at each point.

    A surface at point x turned to the unit normal n receives from each light what the
    light delivers at x (`arriving_light`, every part of a light prim together) times
    max(0, n·l), plus the domes' ambient whatever its orientation (docs/model.md §5 with
    a white Lambertian material). A light's share there is its part of the sum, in the
    colour channel where its part is largest. The orientations tried at each point: facing
    the light itself, and facing away from the lights' mean direction (weighted by what
    each delivers), where the direct light is least and a dome's or a back light's share
    largest. Where that mean has no direction (lights that balance, such as two opposite
    suns), only the first is tried, so a dome is judged there by no orientation at all: the
    surfaces between balanced lights may be lit by it alone.

    Parameters
    ----------
    lights : the scene's normalized lights (dropped ones contribute nothing).
    points : (n, 3) float
    mesh_paths : (n,)

    Returns
    -------
    share : (len(lights), n) float64 in [0, 1]: the largest share over the orientations;
        0 where the light does not reach
    """
    x = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n_lights, n = len(lights), x.shape[0]
    parts = [(i, part) for i, norm in enumerate(lights) if norm.dropped is None
             for part in norm.lights if part.form in ("directional", "point", "spot")]  # fmt: skip
    ambient = np.zeros((n_lights, 3), dtype=np.float64)
    for i, norm in enumerate(lights):
        if norm.dropped is None and norm.ambient is not None:
            ambient[i] = np.maximum(np.asarray(norm.ambient.color, dtype=np.float64), 0.0)
    share = np.zeros((n_lights, n), dtype=np.float64)
    if not parts:  # domes alone: each one's share of their sum, everywhere
        share[:] = _largest_ratio(ambient, ambient.sum(axis=0))[:, None]
        return share
    arrive = np.stack([arriving_light(p, x, mesh_paths) for _, p in parts])  # (P, n, 3)
    toward = np.stack([_toward(p, x) for _, p in parts])  # (P, n, 3)
    owners = np.array([i for i, _ in parts], dtype=np.int64)  # sorted: parts light by light
    lit, first = np.unique(owners, return_index=True)  # each lit light's first part
    group = (owners[None, :] == lit[:, None]).astype(np.float64)  # (L, P)
    for lo in range(0, n, SHARE_CHUNK):
        sl = slice(lo, min(lo + SHARE_CHUNK, n))
        c = np.ascontiguousarray(arrive[:, sl].transpose(1, 0, 2))  # (m, P, 3)
        t = np.ascontiguousarray(toward[:, sl].transpose(1, 0, 2))  # (m, P, 3)
        # facing away from the lights' mean direction (where it has one): every light's
        # part of the sum
        away, _, has_away = unit_rows(np.matmul(c.sum(axis=2)[:, None, :], t)[:, 0])
        cos_away = np.clip(np.matmul(t, -away[:, :, None]), 0.0, 1.0)  # (m, P, 1)
        each = ambient[None, :, :] + np.zeros((c.shape[0], 1, 1))  # (m, lights, 3)
        each[:, lit] += np.matmul(group, cos_away * c)
        ratio = _largest_ratio(each, each.sum(axis=1, keepdims=True))  # (m, lights)
        share[:, sl] = np.where(has_away[:, None], ratio, 0.0).T
        # facing each lit light (its first part's direction): its own part of the sum
        cos = np.clip(np.matmul(t[:, first], t.transpose(0, 2, 1)), 0.0, 1.0)  # (m, L, P)
        total = ambient.sum(axis=0) + np.matmul(cos, c)  # (m, L, 3)
        own = ambient[lit] + np.matmul(group * cos, c)
        share[lit, sl] = np.maximum(share[lit, sl], _largest_ratio(own, total).T)
    out: FloatArray = np.clip(share, 0.0, 1.0)
    return out


def _largest_ratio(part: FloatArray, total: FloatArray) -> FloatArray:
    """max over the colour channel of part / total where part > 0 (else 0): (..., 3) ->
    (...)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(part > 0.0, part / np.where(total > 0.0, total, 1.0), 0.0)
    out: FloatArray = ratio.max(axis=-1)
    return out


def lighting_samples(sl: SceneLighting) -> tuple[FloatArray, list[str]]:
    """Where LUX108 measures: points of the drawn meshes' world boxes, and each one's mesh.

    The 8 corners and centre of each box (at most `SAMPLED_BOXES_MAX` boxes); for each
    point or spot light, the point of the boxes nearest to it; for each spot, where its
    axis first enters a box. Only boxes of meshes the light lights count for its own two
    points. No box (no drawn mesh with an extent): no points.
    """
    drawn = [m for m in sl.scene.meshes
             if m.visible and m.purpose != "guide" and m.world_bounds is not None]  # fmt: skip
    if not drawn:
        return np.zeros((0, 3), dtype=np.float64), []
    boxes = np.array([m.world_bounds for m in drawn], dtype=np.float64).reshape(-1, 2, 3)
    finite = np.isfinite(boxes).all(axis=(1, 2))
    if not finite.all():
        drawn = [drawn[k] for k in np.flatnonzero(finite).tolist()]
        boxes = boxes[finite]
        if not drawn:
            return np.zeros((0, 3), dtype=np.float64), []
    stride = -(-len(drawn) // SAMPLED_BOXES_MAX)
    picked = np.arange(0, len(drawn), stride)
    chunks = [box_samples(boxes[picked]).reshape(-1, 3)]
    paths = [drawn[k].path for k in picked for _ in range(9)]
    for norm in sl.lights:
        if norm.dropped is not None:
            continue
        for part in norm.lights:
            if part.form not in ("point", "spot") or part.position is None:
                continue
            lit = np.ones(len(drawn), dtype=bool)
            if part.light_link is not None:
                lit = np.array([light_illuminates(part, m.path) for m in drawn], dtype=bool)
            if not lit.any():
                continue
            nearest, distance = nearest_box_points(boxes, part.position)
            k = int(np.argmin(np.where(lit, distance, np.inf)))
            chunks.append(nearest[k : k + 1])
            paths.append(drawn[k].path)
            if part.form == "spot" and part.direction is not None:
                entry, t = ray_box_entry(boxes, part.position, part.direction)
                t = np.where(lit, t, np.inf)
                k = int(np.argmin(t))
                if np.isfinite(t[k]):
                    chunks.append(entry[k : k + 1])
                    paths.append(drawn[k].path)
    return np.concatenate(chunks, axis=0), paths


@rule(
    code="LUX108",
    name="light-negligible",
    target=SceneLighting,
    severity="info",
    options={"min_share": LIGHT_NEGLIGIBLE_SHARE},
)
def light_negligible(sl: SceneLighting, ctx: RuleContext) -> Iterator[Finding]:
    """A light that contributes almost nothing of the light wherever it reaches the geometry.

    ## What it does
    Measures, at sample points of the scene's geometry, each light's share of the light
    falling on a white matte surface there (docs/model.md §5): what the light delivers at
    the point (`c_i` of §2, with its falloff, cone and light link) times the cosine to the
    surface, against the sum of every light's and the domes' ambient, in the colour channel
    where its share is largest. Two orientations are tried at each point: the surface
    facing the light, and facing away from where most of the light comes from (where a
    dome's or a back light's share is largest). A light whose share stays below
    `min_share` everywhere it reaches is reported, with its largest share
    (`data.max_share`, at the point `data.at`).

    The geometry is sampled through its bounds, never its point arrays (so `lint --select
    LUX` reads no mesh array): each drawn mesh's world box (its authored `extent` at every
    place it is drawn, `MeshRecord.world_bounds`) gives its 8 corners and its centre (for at
    most 256 boxes; more are thinned to every k-th in path order), plus, for each point
    or spot light, the point of the boxes nearest to it, and for each spot, where its axis
    enters the first box. Meshes without an authored extent are not sampled; a light that
    reaches no sample point is not judged (the samples cannot tell "lights nothing" from
    "lights something between them"). The rule compares the lights with each other, not
    with an exposure: a light that is the only one reaching surfaces turned some way is
    never reported, however dim.

    ## Why it matters
    Removing a light whose share of a pixel's light is below 1/255 changes that pixel of an
    8-bit sRGB image by less than half a display step, whatever the exposure: a light below
    it everywhere is effectively off, though the asset says it is there. Usually a unit
    mistake: a DistantLight's `intensity` is a radiance (with `angle` 0.53 a sun of
    intensity 1 delivers 2.1e-5 of what its intensity suggests) unless `inputs:normalize` is
    on, or a light authored for another stage scale. A very glossy material may still show a
    faint highlight of the light: the rule measures the light shed, not its reflection.

    ## Example
    ```usda
    def DistantLight "Sun"
    {
        float inputs:angle = 0.53
        float inputs:intensity = 1
    }
    def DomeLight "Sky"
    {
        float inputs:intensity = 0.2
    }
    ```

    ## Fix
    Give the light the intensity it is meant to have (for a sun, turn `inputs:normalize` on
    and author the irradiance), or remove it.

    ## Options
    - `min_share` (float, default 1/255 ≈ 0.0039): the share of the light below which a
      light is reported.
    """
    limit = float(ctx.option("min_share"))
    judged = [i for i, n in enumerate(sl.lights)
              if n.dropped is None and (n.ambient is not None or n.lights)]  # fmt: skip
    if not judged:
        return
    points, paths = lighting_samples(sl)
    if not paths:
        return
    shares = light_shares(sl.lights, points, paths)
    for i in judged:
        reached = shares[i] > 0.0
        if not reached.any():
            continue
        k = int(np.argmax(shares[i]))
        best = float(shares[i][k])
        if best >= limit:
            continue
        norm = sl.lights[i]
        yield ctx.finding(
            norm.location(),
            f"contributes at most {100 * best:.2g} % of the light at any point it reaches "
            f"({int(reached.sum())} of {len(paths)} points sampled on the geometry's bounds)",
            data={
                "max_share": best,
                "min_share": limit,
                "at": [float(v) for v in points[k]],
                "reached": int(reached.sum()),
                "samples": len(paths),
            },
            fix="Give the light the intensity it is meant to have (a sun: turn inputs:normalize "
            "on and author its irradiance), or remove it.",
        )
