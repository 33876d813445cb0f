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
from usdlight.scene.extract.context import Authored, Context, Inherited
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


_COLLECTION_BINDING = "material:binding:collection"
"""How a collection binding's relationship name starts (USD's own test of one)."""
_PURPOSES = ("preview", "full")
"""Binding purposes a relationship name can carry (the empty purpose is all-purpose)."""


def binding_of(
    prim: Usd.Prim, ctx: Context | None = None, path: Sdf.Path | None = None
) -> BindingRecord | None:
    """The binding `ComputeBoundMaterial` picks for `prim` (purpose preview, then all-purpose):
    the one `ctx` resolved already for it (`Context.prefetch_bindings`), else resolved now.
    `path`: the prim's path, when the caller has it.

    Collections, `bindMaterialAs` strength and bindings on prims without MaterialBindingAPI
    are all resolved by USD itself (it warns about the last; the warning is trapped).
    """
    found = None
    if ctx is not None:
        found = ctx.bound.get(prim.GetPath() if path is None else path)
    if found is None:
        api = UsdShade.MaterialBindingAPI(prim)
        found = api.ComputeBoundMaterial(UsdShade.Tokens.preview)
    material, rel = found
    if not rel:
        return None
    rel_path = rel.GetPath()
    name = str(rel_path.name)
    parts = name.split(":")
    # A bound material is the prim at the binding's target path: its path is the target.
    material_path = material.GetPath() if material else None
    if name.startswith(_COLLECTION_BINDING):  # CollectionBinding.IsCollectionBindingRel
        via = "collection"
        target_path = material_path or (
            UsdShade.MaterialBindingAPI.CollectionBinding(rel).GetMaterialPath()
        )
        purpose = parts[3] if len(parts) == 5 and parts[3] in _PURPOSES else ""
    else:
        via = "direct"
        target_path = material_path or (
            UsdShade.MaterialBindingAPI.DirectBinding(rel).GetMaterialPath()
        )
        purpose = parts[2] if len(parts) == 3 else ""
    holder_path = rel_path.GetPrimPath()
    holder = prim if holder_path == (prim.GetPath() if path is None else path) else rel.GetPrim()
    return BindingRecord(
        material=str(material_path) if material_path is not None else None,
        relationship=str(rel_path),
        holder=str(holder_path),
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


def _mesh_normals(
    mesh: UsdGeom.Mesh, t: Usd.TimeCode, authored: Authored | None = None
) -> PrimvarData | None:
    """`primvars:normals` (which wins) else the `normals` attribute, at `t`. `authored`:
    the prim's `Authored`, when the caller has it (a property it lacks is not asked for)."""
    normals = None
    if authored is None or "primvars:normals" in authored:
        normals = primvar_data(UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals"), t, 3)
    if normals is None and (authored is None or "normals" in authored):
        attr = mesh.GetNormalsAttr()
        if authored is not None or attr.HasAuthoredValue():  # (no value reads None)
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
    return _extent(attr.Get(t))


def _extent(value: Any) -> np.ndarray[Any, Any] | None:
    """An `extent` value as (2, 3) float64, or None when it is not two 3-vectors (an
    attribute without a value, or blocked, reads None)."""
    arr = numeric_array(value, 3)
    if arr is None or arr.shape[0] != 2:
        return None
    return arr.astype(np.float64)


def subsets_of(
    mesh: UsdGeom.Mesh,
    t: Usd.TimeCode,
    ctx: Context | None = None,
    path: Sdf.Path | None = None,
) -> tuple[SubsetRecord, ...]:
    """Every GeomSubset of the mesh with its binding, sorted by path (none, without asking
    USD, for a mesh the traversal found no GeomSubset under: `Context.subset_parents`).
    `path`: the mesh's path, when the caller has it."""
    if ctx is not None and ctx.subset_parents is not None:
        if path is None:
            path = mesh.GetPath()
        if path not in ctx.subset_parents:
            return ()
    subsets = []
    for subset in UsdGeom.Subset.GetAllGeomSubsets(mesh):
        sub_binding = binding_of(subset.GetPrim(), ctx)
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
    topology, normals, primvars, binding and subsets; the rest always (`Reads`).

    One schema object and one list of the prim's authored property names: an attribute
    with no opinion on the stage (not in the list) reads as its schema fallback, so it is
    not asked for (unless value clips, which give values without an opinion, apply)."""
    mesh = UsdGeom.Mesh(prim)
    sdf_path = prim.GetPath()
    t = ctx.time
    reads = ctx.mesh_reads(prim)
    inherited = ctx.inherited(prim, sdf_path)
    names = ctx.authored(prim, sdf_path, inherited.clipped)
    # Arrays and tokens (never splines) read the same at every time when nothing on the
    # stage is sampled and no clip applies: then read at the default time, USD's cheapest.
    may_vary = names.clipped or ctx.sampled
    ta = t if may_vary else Usd.TimeCode.Default()
    points_attr = mesh.GetPointsAttr()
    points = package._mesh_points(mesh, ta) if reads.mesh_points else _NO_POINTS
    counts, indices = _NO_INDICES, _NO_INDICES
    if reads.mesh_topology:
        counts = int_values(mesh.GetFaceVertexCountsAttr().Get(ta))
        indices = int_values(mesh.GetFaceVertexIndicesAttr().Get(ta))
    normals = package._mesh_normals(mesh, ta, names) if reads.mesh_normals else None
    binding = binding_of(prim, ctx, sdf_path) if reads.mesh_bindings else None
    subsets = () if not reads.mesh_bindings else subsets_of(mesh, t, ctx, sdf_path)
    primvars: dict[str, Any] = {}
    if reads.mesh_primvars:
        primvars = _primvars(prim, t, names)
    point_count = None
    if not reads.mesh_points and any(
        d.interpolation in ("vertex", "varying") for d in primvars.get("texcoords", {}).values()
    ):  # texture coordinates per point reach the corners through the points' count
        point_count = _point_count(mesh, t)
    world = ctx.world(prim)
    extent = _extent(mesh.GetExtentAttr().Get(ta)) if "extent" in names else None
    orientation = mesh.GetOrientationAttr().Get(ta) if "orientation" in names else None
    scheme = mesh.GetSubdivisionSchemeAttr().Get(ta) if "subdivisionScheme" in names else None
    return MeshRecord(
        path=str(sdf_path),
        layer=ctx.layer_of(prim, names.stack),
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=indices,
        world_matrix=world,
        orientation=str(orientation or UsdGeom.Tokens.rightHanded),
        subdivision_scheme=str(scheme or "catmullClark"),
        normals=normals,
        material=binding.material if binding else None,
        binding=binding,
        subsets=subsets,
        visible=_visible(mesh, ta, names, inherited),
        points_time_varying=may_vary
        and "points" in names
        and bool(points_attr.ValueMightBeTimeVarying()),
        purpose=_purpose(prim, names, inherited),
        authored_extent=extent,
        world_bounds=placed_box(extent, world[None]),
        point_count=point_count,
        **primvars,
    )


def _primvars(prim: Usd.Prim, t: Usd.TimeCode, names: Authored) -> dict[str, Any]:
    """The MeshRecord fields of the primvars (`Reads.mesh_primvars`)."""
    if not names.any_primvar():
        return {"display_color": None, "display_opacity": None, "primvar_means": {},
                "texcoords": {}}  # fmt: skip
    pv_api = UsdGeom.PrimvarsAPI(prim)
    authored = pv_api.GetAuthoredPrimvars()  # read once: the means and the texcoords
    return {
        "display_color": primvar_data(pv_api.GetPrimvar("displayColor"), t, 3),
        "display_opacity": primvar_data(pv_api.GetPrimvar("displayOpacity"), t, None),
        "primvar_means": primvar_means(prim, t, authored),
        "texcoords": texcoords_of(prim, t, authored),
    }


def _visible(mesh: UsdGeom.Mesh, t: Usd.TimeCode, names: Authored, inherited: Inherited) -> bool:
    """`Context.visible` of a mesh: not invisible, nor any ancestor (USD's own rule)."""
    if inherited.invisible:
        return False
    if "visibility" not in names:
        return True  # the fallback, `inherited`
    return bool(mesh.GetVisibilityAttr().Get(t) != UsdGeom.Tokens.invisible)


def _purpose(prim: Usd.Prim, names: Authored, inherited: Inherited) -> str:
    """`purpose_of` a mesh: its own purpose where authored, else an ancestor's that its
    children inherit, else `default` (USD's rule, `ComputePurposeInfo`)."""
    parent = inherited.purpose
    if "purpose" in names:
        return purpose_of(prim)
    return str(parent.purpose) if parent.isInheritable else "default"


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
