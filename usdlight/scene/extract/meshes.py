"""UsdGeomMesh prims -> `MeshRecord`: points, topology, normals, primvars (display colour
and opacity, texture coordinates, the means primvar readers average), the material binding
of the mesh and of each GeomSubset, the authored extent (and the world bounds it gives),
and the computed purpose. Each part only as the context's `Reads` asks
(`Context.mesh_reads`: a mesh a light emits from is read with its points and faces).

`mesh_from_prim` reads the points and normals through `_mesh_points` and `_mesh_normals`,
looked up on the package (`usdlight.scene.extract`) when called, as `TimeSampler` does: the
tests that count how often each array is read patch them there (tests/test_time_all.py,
tests/test_lint_select.py).
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdShade

import usdlight.scene.extract as package
from usdlight.scene.extract.context import Context
from usdlight.scene.extract.values import int_values, numeric_array, placed_box
from usdlight.scene.model import (
    BindingRecord,
    MeshRecord,
    PrimvarData,
    PrimvarMean,
    SubsetRecord,
)
from usdlight.stage import stage_folder


def _array_data(
    attr: Usd.Attribute, t: Usd.TimeCode, width: int | None, interpolation: str, source: str
) -> PrimvarData | None:
    raw = attr.Get(t)
    if raw is None:
        return None
    stack = attr.GetPropertyStack()
    type_name = str(stack[0].typeName) if stack else str(attr.GetTypeName())
    arr = numeric_array(raw, width)
    error = None
    if arr is None:
        error = f"authored as {type_name}, not an array of {width or 1}-component numbers"
        arr = np.zeros((0, width) if width else (0,), dtype=np.float32)
    return PrimvarData(
        values=arr,
        interpolation=interpolation,
        source=source,
        name=str(attr.GetName()),
        type_name=type_name,
        type_error=error,
    )


def primvar_data(pv: UsdGeom.Primvar, t: Usd.TimeCode, width: int | None) -> PrimvarData | None:
    if not pv or not pv.HasAuthoredValue():
        return None
    data = _array_data(pv.GetAttr(), t, width, str(pv.GetInterpolation()), "primvar")
    if data is None or not pv.IsIndexed():
        return data
    raw = pv.GetIndices(t)
    indices = np.asarray(raw, dtype=np.int64) if raw is not None else None
    return dataclasses.replace(data, indices=indices)


_PURPOSES = ("preview", "full")
"""Binding purposes a relationship name can carry (the empty purpose is all-purpose)."""


def binding_of(prim: Usd.Prim) -> BindingRecord | None:
    """The binding `ComputeBoundMaterial` picks for `prim` (purpose preview, then all-purpose).

    Collections, `bindMaterialAs` strength and bindings on prims without MaterialBindingAPI
    are all resolved by USD itself (it warns about the last; the warning is trapped).
    """
    material, rel = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial(UsdShade.Tokens.preview)
    if not rel:
        return None
    name = str(rel.GetName())
    parts = name.split(":")
    if UsdShade.MaterialBindingAPI.CollectionBinding.IsCollectionBindingRel(rel):
        via = "collection"
        target_path = UsdShade.MaterialBindingAPI.CollectionBinding(rel).GetMaterialPath()
        purpose = parts[3] if len(parts) == 5 and parts[3] in _PURPOSES else ""
    else:
        via = "direct"
        target_path = UsdShade.MaterialBindingAPI.DirectBinding(rel).GetMaterialPath()
        purpose = parts[2] if len(parts) == 3 else ""
    holder = rel.GetPrim()
    return BindingRecord(
        material=str(material.GetPath()) if material else None,
        relationship=str(rel.GetPath()),
        holder=str(holder.GetPath()),
        purpose=purpose or "allPurpose",
        via=via,
        api_applied=bool(holder.HasAPI(UsdShade.MaterialBindingAPI)),
        target=str(target_path) if target_path and not target_path.isEmpty else None,
        strength=str(UsdShade.MaterialBindingAPI.GetMaterialBindingStrength(rel)),
    )


def primvar_means(
    prim: Usd.Prim, t: Usd.TimeCode, authored: list[UsdGeom.Primvar] | None = None
) -> dict[str, PrimvarMean]:
    """The mean of every authored numeric primvar (normals excluded): what readers average."""
    out: dict[str, PrimvarMean] = {}
    if authored is None:
        authored = UsdGeom.PrimvarsAPI(prim).GetAuthoredPrimvars()
    for pv in authored:
        name = str(pv.GetPrimvarName())
        if name == "normals":
            continue
        raw = pv.Get(t)
        if raw is None or isinstance(raw, str | bytes | bool):
            continue
        if isinstance(raw, int | float):
            arr = np.asarray([raw], dtype=np.float64)
        else:
            try:
                arr = np.asarray(raw)
            except (TypeError, ValueError):
                continue
            if arr.dtype.kind not in "fiu" or arr.ndim > 2:
                continue
            if pv.IsIndexed():
                idx = np.asarray(pv.GetIndices(t) or [], dtype=np.int64)
                n = arr.shape[0]
                arr = arr[idx[(idx >= 0) & (idx < n)]]
        if arr.size == 0:
            out[name] = PrimvarMean(name=name, mean=(), count=0)
            continue
        values = arr.astype(np.float64, copy=False).reshape(arr.shape[0], -1)
        finite = values[np.isfinite(values).all(axis=1)]
        mean = tuple(float(x) for x in finite.mean(axis=0)) if finite.shape[0] else ()
        out[name] = PrimvarMean(name=name, mean=mean, count=int(finite.shape[0]))
    return dict(sorted(out.items()))


def _mesh_points(mesh: UsdGeom.Mesh, t: Usd.TimeCode) -> np.ndarray[Any, Any]:
    """The mesh's points at `t` as (n, 3) floats (empty when unreadable)."""
    points = numeric_array(mesh.GetPointsAttr().Get(t), 3)
    if points is None:
        return np.zeros((0, 3), dtype=np.float32)
    return points if points.dtype.kind == "f" else points.astype(np.float64)


def _mesh_normals(mesh: UsdGeom.Mesh, t: Usd.TimeCode) -> PrimvarData | None:
    """`primvars:normals` (which wins) else the `normals` attribute, at `t`."""
    normals = primvar_data(UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals"), t, 3)
    if normals is None:
        attr = mesh.GetNormalsAttr()
        if attr.HasAuthoredValue():
            interp = str(mesh.GetNormalsInterpolation())
            normals = _array_data(attr, t, 3, interp, "attribute")
    return normals


def _point_count(mesh: UsdGeom.Mesh, t: Usd.TimeCode) -> int:
    """How many points the mesh has, without reading their values (`len` of the array USD
    hands out: for a `.usdc` file a view of the mapped file that nothing touches)."""
    value = mesh.GetPointsAttr().Get(t)
    try:
        return len(value) if value is not None and not isinstance(value, str | bytes) else 0
    except TypeError:  # a scalar authored where an array belongs
        return 0


def authored_extent(prim: Usd.Prim, t: Usd.TimeCode) -> np.ndarray[Any, Any] | None:
    """The prim's authored `extent` as (2, 3) float64, or None when not authored or not
    two 3-vectors."""
    attr = UsdGeom.Boundable(prim).GetExtentAttr()
    if not attr or not attr.HasAuthoredValue():
        return None
    arr = numeric_array(attr.Get(t), 3)
    if arr is None or arr.shape[0] != 2:
        return None
    return arr.astype(np.float64)


def subsets_of(mesh: UsdGeom.Mesh, t: Usd.TimeCode) -> tuple[SubsetRecord, ...]:
    """Every GeomSubset of the mesh with its binding, sorted by path."""
    subsets = []
    for subset in UsdGeom.Subset.GetAllGeomSubsets(mesh):
        sub_binding = binding_of(subset.GetPrim())
        subsets.append(
            SubsetRecord(
                path=str(subset.GetPath()),
                element_type=str(subset.GetElementTypeAttr().Get() or "face"),
                family=str(subset.GetFamilyNameAttr().Get() or ""),
                indices=int_values(subset.GetIndicesAttr().Get(t)),
                material=sub_binding.material if sub_binding else None,
                binding=sub_binding,
            )
        )
    return tuple(sorted(subsets, key=lambda s: s.path))


_NO_POINTS = np.zeros((0, 3), dtype=np.float32)
_NO_INDICES = np.zeros((0,), dtype=np.int32)


def mesh_from_prim(prim: Usd.Prim, ctx: Context) -> MeshRecord:
    """Read a UsdGeomMesh at `ctx.time`: what `ctx.mesh_reads(prim)` asks of points,
    topology, normals, primvars, binding and subsets; the rest always (`Reads`)."""
    mesh = UsdGeom.Mesh(prim)
    t = ctx.time
    reads = ctx.mesh_reads(prim)
    points_attr = mesh.GetPointsAttr()
    points = package._mesh_points(mesh, t) if reads.mesh_points else _NO_POINTS
    counts, indices = _NO_INDICES, _NO_INDICES
    if reads.mesh_topology:
        counts = int_values(mesh.GetFaceVertexCountsAttr().Get(t))
        indices = int_values(mesh.GetFaceVertexIndicesAttr().Get(t))
    normals = package._mesh_normals(mesh, t) if reads.mesh_normals else None
    binding = binding_of(prim) if reads.mesh_bindings else None
    subsets = subsets_of(mesh, t) if reads.mesh_bindings else ()
    pv_api = UsdGeom.PrimvarsAPI(prim)
    primvars: dict[str, Any] = {}
    if reads.mesh_primvars:
        authored = pv_api.GetAuthoredPrimvars()  # read once: the means and the texcoords
        primvars = {
            "display_color": primvar_data(pv_api.GetPrimvar("displayColor"), t, 3),
            "display_opacity": primvar_data(pv_api.GetPrimvar("displayOpacity"), t, None),
            "primvar_means": primvar_means(prim, t, authored),
            "texcoords": texcoords_of(prim, t, authored),
        }
    point_count = None
    if not reads.mesh_points and any(
        d.interpolation in ("vertex", "varying") for d in primvars.get("texcoords", {}).values()
    ):  # texture coordinates per point reach the corners through the points' count
        point_count = _point_count(mesh, t)
    world = ctx.world(prim)
    extent = authored_extent(prim, t)
    return MeshRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=indices,
        world_matrix=world,
        orientation=str(mesh.GetOrientationAttr().Get(t) or UsdGeom.Tokens.rightHanded),
        subdivision_scheme=str(mesh.GetSubdivisionSchemeAttr().Get(t) or "catmullClark"),
        normals=normals,
        material=binding.material if binding else None,
        binding=binding,
        subsets=subsets,
        visible=ctx.visible(prim),
        points_time_varying=bool(points_attr.ValueMightBeTimeVarying()),
        purpose=purpose_of(prim),
        authored_extent=extent,
        world_bounds=placed_box(extent, world[None]),
        point_count=point_count,
        **primvars,
    )


_TEXCOORD_SCALARS = frozenset(
    str(t)
    for t in (
        Sdf.ValueTypeNames.Float2, Sdf.ValueTypeNames.TexCoord2f, Sdf.ValueTypeNames.Double2,
        Sdf.ValueTypeNames.TexCoord2d, Sdf.ValueTypeNames.Half2, Sdf.ValueTypeNames.TexCoord2h,
    )
)  # fmt: skip
"""Scalar types of the 2-component float primvars read as texture coordinates."""


def texcoords_of(
    prim: Usd.Prim, t: Usd.TimeCode, authored: list[UsdGeom.Primvar] | None = None
) -> dict[str, PrimvarData]:
    """Every authored 2-component float array primvar by name without `primvars:`."""
    out: dict[str, PrimvarData] = {}
    if authored is None:
        authored = UsdGeom.PrimvarsAPI(prim).GetAuthoredPrimvars()
    for pv in authored:
        type_name = pv.GetTypeName()
        if not type_name.isArray or str(type_name.scalarType) not in _TEXCOORD_SCALARS:
            continue
        data = primvar_data(pv, t, 2)
        if data is not None and data.type_error is None:
            out[str(pv.GetPrimvarName())] = data
    return dict(sorted(out.items()))


def purpose_of(prim: Usd.Prim) -> str:
    """The prim's computed purpose (its own, else the nearest ancestor's)."""
    with contextlib.suppress(Exception):
        return str(UsdGeom.Imageable(prim).ComputePurpose()) or "default"
    return "default"


def mesh_at(prim: Usd.Prim, time: float | None = None) -> MeshRecord:
    """Read one UsdGeomMesh prim at `time`, as `scene_from_stage` reads each mesh."""
    stage = prim.GetStage()
    return mesh_from_prim(prim, Context(stage, time, stage_folder(stage)))
