"""What each geometry prim becomes: a mesh record (a Mesh, posed when skinned, or one of
the implicit gprims tessellated by `scene.gprims`), or an `UndrawnGeometry` saying why not
(curves, points, volumes, invalid parameters: GEO313).

`geometry_record` calls `mesh_from_prim` through the package, like `TimeSampler` (see
`extract.meshes`).
"""

from __future__ import annotations

from typing import Any

from pxr import Usd, UsdGeom

import usdlight.scene.extract as package
from usdlight.scene import gprims
from usdlight.scene.extract.context import Context
from usdlight.scene.extract.meshes import (
    authored_extent,
    binding_of,
    primvar_data,
    primvar_means,
    purpose_of,
    texcoords_of,
)
from usdlight.scene.extract.values import placed_box
from usdlight.scene.model import MeshRecord, PrimvarData, UndrawnGeometry

_CURVED_OR_POINTS = ("BasisCurves", "NurbsCurves", "HermiteCurves", "Points", "NurbsPatch",
                     "TetMesh", "Volume")  # fmt: skip
"""Gprim types usdlight neither tessellates nor draws (GEO313 says so, one per prim)."""


def _gprim_params(prim: Usd.Prim, type_name: str, t: Usd.TimeCode) -> dict[str, float | str]:
    params: dict[str, float | str] = {}
    for name in gprims.DEFAULTS[type_name]:
        attr = prim.GetAttribute(name)
        value = attr.Get(t) if attr else None
        if isinstance(value, bool) or value is None:
            continue
        params[name] = float(value) if isinstance(value, int | float) else str(value)
    return params


def gprim_from_prim(prim: Usd.Prim, ctx: Context) -> MeshRecord | UndrawnGeometry:
    """A Sphere, Cube, Cylinder, Cone, Capsule, Plane, Cylinder_1 or Capsule_1 tessellated by
    `scene.gprims` as a mesh record (subdivisionScheme none, faceVarying analytic normals, an
    `st` primvar unless one is authored), or why it cannot be (GEO313)."""
    t = ctx.time
    type_name = str(prim.GetTypeName())
    gprim = UsdGeom.Gprim(prim)
    orientation = str(gprim.GetOrientationAttr().Get(t) or UsdGeom.Tokens.rightHanded)
    params = _gprim_params(prim, type_name, t)
    try:
        mesh = gprims.tessellate(type_name, params, left_handed=orientation == "leftHanded")
        box = gprims.schema_extent(type_name, params)
    except gprims.GprimError as exc:
        return UndrawnGeometry(
            path=str(prim.GetPath()), layer=ctx.layer_of(prim), type_name=type_name,
            reason=str(exc), kind="invalid",
        )  # fmt: skip
    normals = PrimvarData(values=mesh.normals, interpolation="faceVarying", source="tessellated",
                          type_name="normal3f[]")  # fmt: skip
    reads = ctx.reads
    primvars: dict[str, Any] = {}
    if reads.mesh_primvars:
        texcoords = texcoords_of(prim, t)
        if "st" not in texcoords:
            texcoords = dict(sorted({**texcoords, "st": PrimvarData(
                values=mesh.st, interpolation="faceVarying", source="tessellated",
                type_name="texCoord2f[]")}.items()))  # fmt: skip
        pv_api = UsdGeom.PrimvarsAPI(prim)
        primvars = {
            "display_color": primvar_data(pv_api.GetPrimvar("displayColor"), t, 3),
            "display_opacity": primvar_data(pv_api.GetPrimvar("displayOpacity"), t, None),
            "primvar_means": primvar_means(prim, t),
            "texcoords": texcoords,
        }
    binding = binding_of(prim) if reads.mesh_bindings else None
    extent = authored_extent(prim, t)
    world = ctx.world(prim)
    return MeshRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        points=mesh.points,
        face_vertex_counts=mesh.face_vertex_counts,
        face_vertex_indices=mesh.face_vertex_indices,
        world_matrix=world,
        orientation=orientation,
        subdivision_scheme="none",
        normals=normals,
        material=binding.material if binding else None,
        binding=binding,
        visible=ctx.visible(prim),
        points_time_varying=any(
            prim.GetAttribute(n).ValueMightBeTimeVarying()
            for n in gprims.DEFAULTS[type_name]
            if prim.GetAttribute(n)
        ),
        source_type=type_name,
        authored_extent=extent,
        schema_extent=box,
        purpose=purpose_of(prim),
        world_bounds=placed_box(extent if extent is not None else box, world[None]),
        **primvars,
    )


def drawable(prim: Usd.Prim) -> str | None:
    """`mesh`, `gprim`, `instancer`, `undrawn` (a geometry type not drawn) or None."""
    if prim.IsA(UsdGeom.Mesh):
        return "mesh"
    if prim.IsA(UsdGeom.PointInstancer):
        return "instancer"
    if not prim.IsA(UsdGeom.Gprim):
        return None
    if str(prim.GetTypeName()) in gprims.GPRIM_TYPES:
        return "gprim"
    return "undrawn"


def undrawn_record(prim: Usd.Prim, ctx: Context, reason: str | None = None) -> UndrawnGeometry:
    type_name = str(prim.GetTypeName())
    if reason is None:
        known = type_name in _CURVED_OR_POINTS
        reason = "not supported" if known else "an unknown Gprim type: not supported"
    return UndrawnGeometry(
        path=str(prim.GetPath()), layer=ctx.layer_of(prim), type_name=type_name,
        reason=reason, kind="unsupported" if reason.endswith("not supported") else "invalid",
    )  # fmt: skip


def geometry_record(
    prim: Usd.Prim, ctx: Context, kind: str | None = None
) -> MeshRecord | UndrawnGeometry:
    """A mesh (posed, when skinned and its points are read) or a tessellated gprim (`kind`:
    the prim's `drawable`, when the caller knows it)."""
    if kind == "mesh" if kind is not None else prim.IsA(UsdGeom.Mesh):
        record = package.mesh_from_prim(prim, ctx)
        if ctx.skinning is None or not ctx.mesh_reads(prim).mesh_points:
            return record  # posing reads the points
        return ctx.skinning.pose(record, prim, ctx)
    return gprim_from_prim(prim, ctx)


def file_record(
    made: MeshRecord | UndrawnGeometry, meshes: list[MeshRecord], undrawn: list[UndrawnGeometry]
) -> None:
    if isinstance(made, MeshRecord):
        meshes.append(made)
    else:
        undrawn.append(made)
