"""UsdLux light prims (and prims typed as lights by a schema UsdLux does not know) ->
`RawLight`: every authored attribute and relationship, the schema fallbacks, and B(T) for
the colour temperatures it may use. Nothing is interpreted here: `scene.lights` converts.
"""

from __future__ import annotations

import contextlib
import math

from pxr import Usd, UsdGeom, UsdLux

from usdlight.scene.extract.context import Context
from usdlight.scene.extract.values import py_value
from usdlight.scene.lights import FALLBACKS
from usdlight.scene.model import BLACKBODY_RANGE, RawLight, Value

_LIGHT_ATTRIBUTE_SKIP = ("points", "faceVertexCounts", "faceVertexIndices", "normals", "extent")


def is_light_prim(prim: Usd.Prim) -> bool:
    """A prim with LightAPI, a light filter, or a typed prim UsdLux does not know whose
    type name says it is a light (`typed_light`)."""
    return bool(prim.HasAPI(UsdLux.LightAPI)) or typed_light(prim)


def typed_light(prim: Usd.Prim) -> bool:
    """Whether `prim`'s type alone makes it a light prim (whatever its API schemas): a
    light filter, or a typed prim from an old or foreign schema (e.g. "DirectionalLight")
    that UsdLux does not recognise, kept so the light rules can say it is not modelled."""
    if prim.IsA(UsdLux.LightFilter):
        return True
    name = prim.GetTypeName()
    return bool(name) and name.endswith("Light") and not prim.IsA(UsdGeom.Gprim)


def light_from_prim(prim: Usd.Prim, ctx: Context) -> RawLight:
    """Read every attribute and relationship of a light (authored values and fallbacks)."""
    t = ctx.time
    authored: dict[str, Value] = {}
    fallbacks: dict[str, Value] = {}
    time_varying = False
    for attr in prim.GetAttributes():
        name = attr.GetName()
        if name in _LIGHT_ATTRIBUTE_SKIP or name.startswith("primvars:"):
            continue
        if attr.HasAuthoredValue():
            authored[name] = py_value(attr.Get(t))
            time_varying = time_varying or attr.ValueMightBeTimeVarying()
        elif attr.HasFallbackValue():
            fallbacks[name] = py_value(attr.Get(t))
    rels = {
        rel.GetName(): tuple(str(p) for p in rel.GetTargets())
        for rel in prim.GetRelationships()
        if rel.HasAuthoredTargets()
    }
    xform_varying = False
    with contextlib.suppress(Exception):
        xform_varying = bool(ctx.xforms.TransformMightBeTimeVarying(prim))
    lo, hi = BLACKBODY_RANGE  # B(T) is constant outside it: key by the clamped T
    temperatures = {
        min(max(float(v), lo), hi)
        for v in (
            authored.get("inputs:colorTemperature"),
            authored.get("colorTemperature"),
            fallbacks.get("inputs:colorTemperature", FALLBACKS["colorTemperature"]),
        )
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    }
    blackbody = {
        t: tuple(float(c) for c in UsdLux.BlackbodyTemperatureAsRgb(t)) for t in temperatures
    }
    return RawLight(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        type_name=str(prim.GetTypeName()),
        applied_schemas=tuple(str(s) for s in prim.GetAppliedSchemas()),
        world_matrix=ctx.world(prim),
        authored=authored,
        fallbacks=fallbacks,
        relationships=rels,
        visible=ctx.visible(prim),
        blackbody=blackbody,  # type: ignore[arg-type]
        has_light_api=bool(prim.HasAPI(UsdLux.LightAPI) or prim.IsA(UsdLux.LightFilter)),
        time_varying=time_varying or xform_varying,
    )
