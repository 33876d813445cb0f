"""Route ``phong-vtk``: what stock vtkLight / vtkProperty can say exactly, and their objects.

VTK's own per-fragment Phong (`stock_actor`, `stock_lights`) draws a scene exactly when
`vtk_light_losses` finds nothing it cannot say: the Phong lobe only, exponents within VTK's
limit, no stray lobe from VTK's floor, a perspective camera for glossy materials, normals VTK
can normalize, one colour per light, no light links, a falloff whose floor is never reached,
and cones VTK has. The `VTK_*` constants are facts of VTK 9.7's lights and properties.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final

import numpy as np

from usdlight.render.backend import load_vtk
from usdlight.render.preview.triangles import (
    KIND_DIRECTIONAL,
    KIND_SPOT,
    NO_CUT,
    DrawnLight,
    Gathered,
    SpecularLobe,
    base_colour,
    drawable_lights,
    energy_factor,
    finite,
    gather,
)
from usdlight.render.preview.vtk_objects import new_actor, polydata, vtk_array
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.shading.model import light_illuminates
from usdlight.shading.scene import RenderScene, ShadingMaterial
from usdlight.tolerances import NORMAL_MIN_LENGTH, VTK_FLOOR_LEVEL

__all__ = [
    "VTK_MAX_EXPONENT",
    "VTK_POINT_CONE_DEG",
    "VTK_SPECULAR_FLOOR",
    "VTK_SPOT_LIMIT_DEG",
    "stock_actor",
    "stock_lights",
    "vtk_light_losses",
]

VTK_MAX_EXPONENT: Final = 128.0
"""vtkProperty::SpecularPower and vtkLight::Exponent are clamped to [0, 128] (VTK 9.7)."""
VTK_SPOT_LIMIT_DEG: Final = 90.0
"""A positional vtkLight is a spot only below this ConeAngle (docs/rendering.md §3)."""
VTK_POINT_CONE_DEG: Final = 180.0
"""ConeAngle that makes a positional vtkLight a point light (the default, 30, is a spot)."""
VTK_SPECULAR_FLOOR: Final = 1e-5
"""VTK's lobe is pow(max(1e-5, R·e), p): where R·e <= 0 it still gives 1e-5^p, not 0. A fact
of VTK's shader (what it does), not a tolerance of ours (that is `VTK_FLOOR_LEVEL`)."""


def vtk_light_losses(
    rs: RenderScene,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    gathered: Gathered | None = None,
) -> list[str]:
    """Why stock vtkLight/vtkProperty cannot draw `rs` exactly (empty: they can).

    Checked: the lobe; per material the exponent limit, p = 0 and VTK's 1e-5 lobe floor;
    a glossy material under an orthographic camera; degenerate normals; per light split
    diffuse/specular scales, light links, a negative falloff offset, whether the falloff
    floor ``max(·, d2_min)`` can be reached inside the scene's bounds, 90°..180° cones,
    shaped 180° spots and spot exponents above 128. `gathered`: `gather(rs)` when the
    caller has it already."""
    losses: list[str] = []
    if specular == "blinn":
        losses.append("VTK's lobe is Phong (R·e)^p; Blinn (n·h)^p needs the shader")
    tris, materials, _ = gather(rs) if gathered is None else gathered
    lights = drawable_lights(rs.lights)
    brightest = max(
        (float(np.max(np.abs(lt.source.color))) * lt.source.specular_scale for lt in lights),
        default=0.0,
    )
    glossy = False
    for index in tris.used_materials:
        mat = materials[index]
        ks = max(abs(k) for k in mat.ks) * energy_factor(mat, "phong", energy_normalized)
        if ks <= 0.0 or not lights:
            continue
        glossy = True
        if mat.p > VTK_MAX_EXPONENT:
            losses.append(f"material {mat.name!r}: p = {mat.p:g} above VTK's limit 128")
        elif not mat.p > 0.0 or ks * brightest * VTK_SPECULAR_FLOOR**mat.p > VTK_FLOOR_LEVEL:
            losses.append(
                f"material {mat.name!r}: p = {mat.p:g}; VTK's pow(max(1e-5, R·e), p) lights "
                "where R·e <= 0"
            )
    if glossy and rs.camera.orthographic:
        losses.append(
            "orthographic camera: VTK's stock lobe takes e = normalize(−vertexVC), towards the "
            "camera position, not the parallel view direction"
        )
    if tris.count:
        drawn = tris.drawn()  # the normals of the vertices some triangle uses
        normals = tris.vertex_normals if bool(drawn.all()) else tris.vertex_normals[drawn]
        lengths = np.linalg.norm(normals, axis=1)
        if not bool(np.all(np.isfinite(lengths) & (lengths >= NORMAL_MIN_LENGTH))):
            losses.append("degenerate normals (VTK normalizes them to NaN)")
    lo, hi = rs.bounds()
    for light in lights:
        src = light.source
        name = f"{src.path}[{src.part}]"
        if src.diffuse_scale != src.specular_scale:
            losses.append(f"{name}: diffuse and specular scales differ (one colour in vtkLight)")
        if src.light_link is not None and not all(
            light_illuminates(src, path) for path in tris.paths
        ):
            losses.append(f"{name}: light linking (vtkLight lights every actor)")
        if light.kind == KIND_DIRECTIONAL:
            continue
        if light.d2_offset < 0.0:
            losses.append(f"{name}: negative falloff offset")
        gap = np.maximum(np.maximum(lo - light.position, light.position - hi), 0.0)
        if tris.count and float(gap @ gap) + light.d2_offset < light.d2_min:
            losses.append(
                f"{name}: falloff floor max(d² + {light.d2_offset:g}, {light.d2_min:g}) is "
                "reached inside the scene bounds; vtkLight attenuation is 1/(a0 + a1 d + a2 d²)"
            )
        if light.kind == KIND_SPOT:
            cone = finite(src.cone_angle_deg, 180.0)
            if VTK_SPOT_LIMIT_DEG <= cone < VTK_POINT_CONE_DEG:
                losses.append(f"{name}: a {cone:g}° spot (vtkLight spots are below 90°)")
            elif cone >= VTK_POINT_CONE_DEG and light.exponent > 0.0:
                losses.append(f"{name}: a 180° spot with exponent {light.exponent:g}")
            if light.exponent > VTK_MAX_EXPONENT:
                losses.append(f"{name}: spot exponent {light.exponent:g} above VTK's limit 128")
    return losses


def stock_actor(
    points: FloatArray,
    triangles: IntArray | None,
    normals: FloatArray,
    material: ShadingMaterial,
    rs: RenderScene,
    energy_normalized: bool,
    lit: bool,
) -> Any:
    """Triangles of one material (`polydata`'s `points` and `triangles`, `normals` (n, 3)
    per point) drawn by VTK's own per-fragment Phong."""
    poly = polydata(points, triangles)
    poly.GetPointData().SetNormals(vtk_array(normals.reshape(-1, 3), "Normals"))
    actor, _ = new_actor(poly)
    prop = actor.GetProperty()
    prop.SetInterpolationToPhong()
    prop.SetAmbient(1.0)
    prop.SetAmbientColor(*(float(x) for x in base_colour(material, rs.ambient)))
    prop.SetDiffuse(1.0)
    prop.SetDiffuseColor(*(float(x) for x in material.kd))
    ks = np.asarray(material.ks, float) * energy_factor(material, "phong", energy_normalized)
    prop.SetSpecular(1.0)
    prop.SetSpecularColor(*(float(x) for x in ks))
    prop.SetSpecularPower(float(min(max(material.p, 0.0), VTK_MAX_EXPONENT)))
    if not lit:
        # no light switched on: VTK's unlit colour is ambient + diffuse; keep the ambient
        prop.SetDiffuse(0.0)
        prop.LightingOff()
    return actor


def stock_lights(lights: Sequence[DrawnLight]) -> list[Any]:
    """Scene vtkLights, the nearest VTK can say (`vtk_light_losses` lists what differs).

    Colour = DiffuseColor × Intensity (c × diffuse_scale); positional attenuation
    1/(d2_offset + d²); a 90°..180° cone becomes just under 90°; exponents cap at 128."""
    vtk = load_vtk()
    out = []
    for light in lights:
        c = np.nan_to_num(np.asarray(light.source.color, float)) * light.source.diffuse_scale
        scale = float(np.max(c))
        if not scale > 0.0:
            continue
        lt = vtk.vtkLight()
        lt.SetLightTypeToSceneLight()
        lt.SetDiffuseColor(*(float(x) for x in c / scale))
        lt.SetSpecularColor(*(float(x) for x in c / scale))
        lt.SetIntensity(scale)
        if light.kind == KIND_DIRECTIONAL:
            lt.SetPositional(False)
            lt.SetPosition(*(float(x) for x in -light.direction))
            lt.SetFocalPoint(0.0, 0.0, 0.0)
        else:
            axis = light.direction if light.kind == KIND_SPOT else np.array([0.0, 0.0, -1.0])
            lt.SetPositional(True)
            lt.SetPosition(*(float(x) for x in light.position))
            lt.SetFocalPoint(*(float(x) for x in light.position + axis))
            lt.SetAttenuationValues(max(light.d2_offset, 0.0), 0.0, 1.0)
            cone = VTK_POINT_CONE_DEG
            if light.kind == KIND_SPOT and light.cos_max != NO_CUT:
                cone = min(finite(light.source.cone_angle_deg, 180.0), VTK_POINT_CONE_DEG)
                if cone >= VTK_SPOT_LIMIT_DEG:
                    cone = math.nextafter(VTK_SPOT_LIMIT_DEG, 0.0)
            lt.SetConeAngle(cone)
            lt.SetExponent(min(light.exponent, VTK_MAX_EXPONENT))
        out.append(lt)
    return out
