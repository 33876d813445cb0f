"""LUX1xx: lights, read through their normalization into the lecture's model."""

from __future__ import annotations

import re
from collections.abc import Iterator

from usdlight.findings import Finding, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.lights import UNSHAPED_TYPES, LightNormalization, has_shaping
from usdlight.tolerances import DISTANT_MAX_HALF_ANGLE_DEG, LIGHT_MIN_ERROR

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
