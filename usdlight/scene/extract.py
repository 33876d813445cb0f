"""Usd prims -> pxr-free records. The only scene module that imports pxr.

Arrays are converted with `numpy.asarray` on the Vt arrays (a buffer copy, no per-element
Python loop). Every record is read at one time code.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, UsdSkel

from usdlight.scene import gprims, mtlx
from usdlight.scene.model import (
    MAX_INSTANCER_DEPTH,
    AssetValue,
    BindingRecord,
    CameraRecord,
    Connection,
    Diagnostic,
    MeshRecord,
    PrimvarData,
    PrimvarMean,
    RawLight,
    RawMaterial,
    Scene,
    ShaderInput,
    ShaderNode,
    StageMeta,
    StageRecord,
    SubsetRecord,
    UndrawnGeometry,
    Value,
)
from usdlight.stage import (
    OpenedStage,
    layer_label,
    pxr_get,
    stage_folder,
    time_code,
    trapped_diagnostics,
)
from usdlight.usd_checks import validation_records

_GF_VECTORS = (
    Gf.Vec2f, Gf.Vec2d, Gf.Vec2h, Gf.Vec2i,
    Gf.Vec3f, Gf.Vec3d, Gf.Vec3h, Gf.Vec3i,
    Gf.Vec4f, Gf.Vec4d, Gf.Vec4h, Gf.Vec4i,
)  # fmt: skip
_GF_MATRICES = (Gf.Matrix2d, Gf.Matrix3d, Gf.Matrix4d, Gf.Matrix2f, Gf.Matrix3f, Gf.Matrix4f)
_GF_QUATS = (Gf.Quatf, Gf.Quatd, Gf.Quath)


def py_value(value: Any, anchor: Sdf.Layer | None = None) -> Value:
    """A USD attribute value as plain Python / numpy (see `scene.model.Value`).

    `anchor` is the layer that authors an asset value: a `<UDIM>` pattern's tiles are found
    relative to it (USD leaves such a path unresolved)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, Sdf.AssetPath):
        if anchor is not None and UsdShade.UdimUtils.IsUdimIdentifier(value.path):
            found = UsdShade.UdimUtils.ResolveUdimTilePaths(value.path, anchor)
            tiles = tuple(sorted((int(tile), str(path)) for path, tile in found))
            pattern = UsdShade.UdimUtils.ResolveUdimPath(value.path, anchor) or None
            return AssetValue(authored=value.path, resolved=pattern if tiles else None,
                              tiles=tiles)  # fmt: skip
        return AssetValue(authored=value.path, resolved=value.resolvedPath or None)
    if isinstance(value, Sdf.Path):
        return str(value)
    if isinstance(value, _GF_VECTORS):
        return tuple(float(x) for x in value)
    if isinstance(value, _GF_MATRICES):
        return np.array(value, dtype=np.float64)
    if isinstance(value, _GF_QUATS):
        return (float(value.GetReal()), *(float(x) for x in value.GetImaginary()))
    if hasattr(value, "__len__") and not isinstance(value, dict):
        arr = np.asarray(value)
        if arr.dtype != object:
            return arr
        return tuple(py_value(v) for v in value)
    if isinstance(value, dict):
        return {str(k): py_value(v) for k, v in value.items()}
    return str(value)


def _matrix(m: Gf.Matrix4d) -> np.ndarray[Any, Any]:
    return np.array(m, dtype=np.float64).reshape(4, 4)


def _ints(value: Any) -> np.ndarray[Any, Any]:
    """An int array attribute value as (n,) signed ints, int32 as USD holds it (no copy);
    anything else (None, wrong type) as empty."""
    arr = _vectors(value, None)
    if arr is None or arr.dtype.kind not in "iu":
        return np.zeros((0,), dtype=np.int32)
    if arr.dtype.kind == "u" or arr.dtype.itemsize > 8:
        return arr.astype(np.int64)
    return arr


class _Context:
    """What every extractor needs: the time, a transform cache, the stage's folder."""

    def __init__(self, stage: Usd.Stage, time: float | None, stage_dir: Path | None) -> None:
        self.stage = stage
        self.time = time_code(time)
        self.xforms = UsdGeom.XformCache(self.time)
        self.stage_dir = stage_dir
        self.skinning: _Skinning | None = None
        """Set by `scene_from_stage`: skinned meshes are posed."""

    def layer_of(self, prim: Usd.Prim) -> str | None:
        with contextlib.suppress(Exception):
            stack = prim.GetPrimStack()
            if stack:
                return layer_label(stack[0].layer, self.stage_dir)
        return None

    def world(self, prim: Usd.Prim) -> np.ndarray[Any, Any]:
        return _matrix(self.xforms.GetLocalToWorldTransform(prim))

    def visible(self, prim: Usd.Prim) -> bool:
        img = UsdGeom.Imageable(prim)
        if not img:
            return True
        return bool(img.ComputeVisibility(self.time) != UsdGeom.Tokens.invisible)


def _vectors(value: Any, width: int | None) -> np.ndarray[Any, Any] | None:
    """`value` as an (n, width) (or (n,)) numeric array, or None when it has another shape."""
    if value is None or isinstance(value, str | bytes):
        return None
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        return None
    if arr.dtype.kind not in "fiu":
        return None
    if width is None:
        return arr.reshape(-1) if arr.ndim == 1 else None
    return arr if arr.ndim == 2 and arr.shape[1] == width else None


def _array_data(
    attr: Usd.Attribute, t: Usd.TimeCode, width: int | None, interpolation: str, source: str
) -> PrimvarData | None:
    raw = attr.Get(t)
    if raw is None:
        return None
    stack = attr.GetPropertyStack()
    type_name = str(stack[0].typeName) if stack else str(attr.GetTypeName())
    arr = _vectors(raw, width)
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


def _primvar(pv: UsdGeom.Primvar, t: Usd.TimeCode, width: int | None) -> PrimvarData | None:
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


def _binding(prim: Usd.Prim) -> BindingRecord | None:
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


def _primvar_means(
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
    points = _vectors(mesh.GetPointsAttr().Get(t), 3)
    if points is None:
        return np.zeros((0, 3), dtype=np.float32)
    return points if points.dtype.kind == "f" else points.astype(np.float64)


def _mesh_normals(mesh: UsdGeom.Mesh, t: Usd.TimeCode) -> PrimvarData | None:
    """`primvars:normals` (which wins) else the `normals` attribute, at `t`."""
    normals = _primvar(UsdGeom.PrimvarsAPI(mesh.GetPrim()).GetPrimvar("normals"), t, 3)
    if normals is None:
        attr = mesh.GetNormalsAttr()
        if attr.HasAuthoredValue():
            interp = str(mesh.GetNormalsInterpolation())
            normals = _array_data(attr, t, 3, interp, "attribute")
    return normals


def mesh_from_prim(prim: Usd.Prim, ctx: _Context) -> MeshRecord:
    """Read a UsdGeomMesh (points, topology, normals, binding, subsets) at `ctx.time`."""
    mesh = UsdGeom.Mesh(prim)
    t = ctx.time
    points_attr = mesh.GetPointsAttr()
    points = _mesh_points(mesh, t)
    counts = _ints(mesh.GetFaceVertexCountsAttr().Get(t))
    indices = _ints(mesh.GetFaceVertexIndicesAttr().Get(t))
    normals = _mesh_normals(mesh, t)

    binding = _binding(prim)
    subsets = []
    for subset in UsdGeom.Subset.GetAllGeomSubsets(mesh):
        sub_binding = _binding(subset.GetPrim())
        subsets.append(
            SubsetRecord(
                path=str(subset.GetPath()),
                element_type=str(subset.GetElementTypeAttr().Get() or "face"),
                family=str(subset.GetFamilyNameAttr().Get() or ""),
                indices=_ints(subset.GetIndicesAttr().Get(t)),
                material=sub_binding.material if sub_binding else None,
                binding=sub_binding,
            )
        )
    pv_api = UsdGeom.PrimvarsAPI(prim)
    authored = pv_api.GetAuthoredPrimvars()  # read once: the means and the texcoords
    return MeshRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        points=points,
        face_vertex_counts=counts,
        face_vertex_indices=indices,
        world_matrix=ctx.world(prim),
        orientation=str(mesh.GetOrientationAttr().Get(t) or UsdGeom.Tokens.rightHanded),
        subdivision_scheme=str(mesh.GetSubdivisionSchemeAttr().Get(t) or "catmullClark"),
        normals=normals,
        material=binding.material if binding else None,
        binding=binding,
        subsets=tuple(sorted(subsets, key=lambda s: s.path)),
        display_color=_primvar(pv_api.GetPrimvar("displayColor"), t, 3),
        display_opacity=_primvar(pv_api.GetPrimvar("displayOpacity"), t, None),
        visible=ctx.visible(prim),
        points_time_varying=bool(points_attr.ValueMightBeTimeVarying()),
        primvar_means=_primvar_means(prim, t, authored),
        texcoords=_texcoords(prim, t, authored),
        purpose=_purpose(prim),
    )


_TEXCOORD_SCALARS = frozenset(
    str(t)
    for t in (
        Sdf.ValueTypeNames.Float2, Sdf.ValueTypeNames.TexCoord2f, Sdf.ValueTypeNames.Double2,
        Sdf.ValueTypeNames.TexCoord2d, Sdf.ValueTypeNames.Half2, Sdf.ValueTypeNames.TexCoord2h,
    )
)  # fmt: skip
"""Scalar types of the 2-component float primvars read as texture coordinates."""


def _texcoords(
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
        data = _primvar(pv, t, 2)
        if data is not None and data.type_error is None:
            out[str(pv.GetPrimvarName())] = data
    return dict(sorted(out.items()))


# --- gprims, point instancers, native instances, skinning ----------------------------------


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


def _purpose(prim: Usd.Prim) -> str:
    """The prim's computed purpose (its own, else the nearest ancestor's)."""
    with contextlib.suppress(Exception):
        return str(UsdGeom.Imageable(prim).ComputePurpose()) or "default"
    return "default"


def _extent(prim: Usd.Prim, t: Usd.TimeCode) -> np.ndarray[Any, Any] | None:
    attr = UsdGeom.Boundable(prim).GetExtentAttr()
    if not attr or not attr.HasAuthoredValue():
        return None
    arr = _vectors(attr.Get(t), 3)
    if arr is None or arr.shape[0] != 2:
        return None
    return arr.astype(np.float64)


def gprim_from_prim(prim: Usd.Prim, ctx: _Context) -> MeshRecord | UndrawnGeometry:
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
    texcoords = _texcoords(prim, t)
    if "st" not in texcoords:
        texcoords = dict(sorted({**texcoords, "st": PrimvarData(
            values=mesh.st, interpolation="faceVarying", source="tessellated",
            type_name="texCoord2f[]")}.items()))  # fmt: skip
    binding = _binding(prim)
    pv_api = UsdGeom.PrimvarsAPI(prim)
    return MeshRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        points=mesh.points,
        face_vertex_counts=mesh.face_vertex_counts,
        face_vertex_indices=mesh.face_vertex_indices,
        world_matrix=ctx.world(prim),
        orientation=orientation,
        subdivision_scheme="none",
        normals=normals,
        material=binding.material if binding else None,
        binding=binding,
        display_color=_primvar(pv_api.GetPrimvar("displayColor"), t, 3),
        display_opacity=_primvar(pv_api.GetPrimvar("displayOpacity"), t, None),
        visible=ctx.visible(prim),
        points_time_varying=any(
            prim.GetAttribute(n).ValueMightBeTimeVarying()
            for n in gprims.DEFAULTS[type_name]
            if prim.GetAttribute(n)
        ),
        primvar_means=_primvar_means(prim, t),
        texcoords=texcoords,
        source_type=type_name,
        authored_extent=_extent(prim, t),
        schema_extent=box,
        purpose=_purpose(prim),
    )


def _drawable(prim: Usd.Prim) -> str | None:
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


def _undrawn(prim: Usd.Prim, ctx: _Context, reason: str | None = None) -> UndrawnGeometry:
    type_name = str(prim.GetTypeName())
    if reason is None:
        known = type_name in _CURVED_OR_POINTS
        reason = "not supported" if known else "an unknown Gprim type: not supported"
    return UndrawnGeometry(
        path=str(prim.GetPath()), layer=ctx.layer_of(prim), type_name=type_name,
        reason=reason, kind="unsupported" if reason.endswith("not supported") else "invalid",
    )  # fmt: skip


def _geometry_record(prim: Usd.Prim, ctx: _Context) -> MeshRecord | UndrawnGeometry:
    """A mesh (posed, when skinned) or a tessellated gprim."""
    if prim.IsA(UsdGeom.Mesh):
        record = mesh_from_prim(prim, ctx)
        return ctx.skinning.pose(record, prim, ctx) if ctx.skinning is not None else record
    return gprim_from_prim(prim, ctx)


def _file(
    made: MeshRecord | UndrawnGeometry, meshes: list[MeshRecord], undrawn: list[UndrawnGeometry]
) -> None:
    if isinstance(made, MeshRecord):
        meshes.append(made)
    else:
        undrawn.append(made)


def _under_instancer(prim: Usd.Prim, instancers: set[str]) -> bool:
    """Whether an ancestor of `prim` is one of the PointInstancers seen so far."""
    return bool(instancers) and any(
        str(a) in instancers for a in prim.GetPath().GetParentPath().GetAncestorsRange()
    )


class _Instances:
    """Placements collected for the prims drawn through PointInstancers."""

    def __init__(self) -> None:
        self.placements: dict[str, list[np.ndarray[Any, Any]]] = {}
        self.prims: dict[str, Usd.Prim] = {}
        self.source: dict[str, str] = {}
        self.undrawn: list[UndrawnGeometry] = []

    def add(self, prim: Usd.Prim, matrices: np.ndarray[Any, Any], source: str) -> None:
        key = str(prim.GetPath())
        self.placements.setdefault(key, []).append(matrices)
        self.prims[key] = prim
        self.source.setdefault(key, source)


def _instancer_problem(pi: UsdGeom.PointInstancer, t: Usd.TimeCode, n_protos: int) -> str | None:
    """What makes a PointInstancer's arrays unusable at `t`, or None."""
    indices = _ints(pi.GetProtoIndicesAttr().Get(t))
    positions = _vectors(pi.GetPositionsAttr().Get(t), 3)
    n = int(indices.shape[0])
    if n == 0:
        return None  # an empty instancer draws nothing, and nothing is wrong with it
    if positions is None or positions.shape[0] != n:
        have = 0 if positions is None else positions.shape[0]
        return f"{have} positions for {n} protoIndices"
    for name, attr in (
        ("orientations", pi.GetOrientationsAttr()),
        ("orientationsf", pi.GetOrientationsfAttr()),
        ("scales", pi.GetScalesAttr()),
    ):
        if attr and attr.HasAuthoredValue():
            value = attr.Get(t)
            count = len(value) if value is not None else 0
            if count != n:
                return f"{count} {name} for {n} protoIndices"
    if n and (int(indices.min()) < 0 or int(indices.max()) >= n_protos):
        bad = int(np.count_nonzero((indices < 0) | (indices >= n_protos)))
        return (f"{bad} of {n} protoIndices are outside [0, {n_protos}) "
                f"(the instancer has {n_protos} prototype{'s' * (n_protos != 1)})")  # fmt: skip
    return None


def _expand_instancer(
    prim: Usd.Prim,
    to_world: np.ndarray[Any, Any],
    ctx: _Context,
    out: _Instances,
    source: str,
    depth: int,
) -> None:
    """Place every mesh and gprim of `prim`'s prototypes at each of its instances.

    `to_world` is (k, 4, 4): the instancer's local space to world for each of the k places
    the instancer itself is drawn at (one, unless nested in another instancer's prototype).
    An instance's world matrix is prim-to-prototype-root (without the root's own transform,
    which UsdGeom's instance transform includes) @ instance transform @ to_world.
    """
    pi = UsdGeom.PointInstancer(prim)
    t = ctx.time
    if depth > MAX_INSTANCER_DEPTH:
        out.undrawn.append(_undrawn(prim, ctx, f"nested more than {MAX_INSTANCER_DEPTH} "
                                               "instancers deep: not expanded"))  # fmt: skip
        return
    protos = [ctx.stage.GetPrimAtPath(p) for p in pi.GetPrototypesRel().GetForwardedTargets()]
    missing = [i for i, p in enumerate(protos) if not p]
    if missing:
        out.undrawn.append(_undrawn(prim, ctx, f"prototype {missing[0]} of {len(protos)} is "
                                               "not a prim of the stage"))  # fmt: skip
        return
    problem = _instancer_problem(pi, t, len(protos))
    if problem is not None:
        out.undrawn.append(_undrawn(prim, ctx, problem))
        return
    indices = _ints(pi.GetProtoIndicesAttr().Get(t)).astype(np.int64)
    if indices.size == 0:
        return
    mask = np.asarray(pi.ComputeMaskAtTime(t), dtype=bool)
    if mask.size:
        indices = indices[mask]
    xforms = pi.ComputeInstanceTransformsAtTime(t, t)
    rows = np.asarray(xforms, dtype=np.float64).reshape(-1, 4, 4)
    if rows.shape[0] != indices.shape[0]:
        out.undrawn.append(_undrawn(prim, ctx, "UsdGeom could not compute its instance "
                                               "transforms"))  # fmt: skip
        return
    for p, root in enumerate(protos):
        chosen = rows[indices == p]
        # (m instances) x (k places of the instancer): instance @ to_world
        placed = np.einsum("mij,kjl->mkil", chosen, to_world).reshape(-1, 4, 4)
        it = iter(Usd.PrimRange(root, Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
        for sub in it:
            kind = _drawable(sub)
            if kind is None:
                continue
            rel = _matrix(ctx.xforms.ComputeRelativeTransform(sub, root)[0])
            here = np.einsum("ij,mjl->mil", rel, placed)
            if kind == "instancer":
                it.PruneChildren()
                _expand_instancer(sub, here, ctx, out, source, depth + 1)
            elif kind == "undrawn":
                out.undrawn.append(_undrawn(sub, ctx))
            else:
                out.add(sub, here, source)


def _instanced_records(out: _Instances, ctx: _Context) -> list[MeshRecord | UndrawnGeometry]:
    """One record per prim drawn through instancers, with every world matrix it is drawn at
    (an instancer whose instances are all hidden leaves its prototypes checked, drawn 0 times)."""
    records: list[MeshRecord | UndrawnGeometry] = []
    for key in sorted(out.placements):
        record = _geometry_record(out.prims[key], ctx)
        if isinstance(record, MeshRecord):
            matrices = np.concatenate(out.placements[key]).reshape(-1, 4, 4)
            record = dataclasses.replace(
                record,
                world_matrix=matrices[0] if matrices.shape[0] else record.world_matrix,
                instance_matrices=np.ascontiguousarray(matrices),
                instance_source=out.source[key],
            )
        records.append(record)
    return records


def _drawn_once_each(meshes: list[MeshRecord]) -> list[MeshRecord]:
    """One record per path: a PointInstancer's prototype defined outside the instancer is
    drawn at its own place too, and that place joins the instanced record's matrices (a
    hidden prototype adds none) so the mesh is still checked once."""
    by_path: dict[str, list[MeshRecord]] = {}
    for m in meshes:
        by_path.setdefault(m.path, []).append(m)
    out: list[MeshRecord] = []
    for group in by_path.values():
        instanced = [m for m in group if m.instance_source is not None]
        if len(group) == 1 or not instanced:
            out.extend(group)
            continue
        base = instanced[0]
        own = [m.world_matrix for m in group if m.instance_source is None and m.visible]
        matrices = np.concatenate([base.placements, np.asarray(own).reshape(-1, 4, 4)])
        out.append(dataclasses.replace(
            base,
            world_matrix=matrices[0] if matrices.shape[0] else base.world_matrix,
            instance_matrices=matrices,
        ))  # fmt: skip
    return out


def _native_key(prim: Usd.Prim, ctx: _Context) -> tuple[Any, ...]:
    """What instance proxies of one prototype prim must share to be checked and drawn as one
    record: the prototype prim, the bindings (of the prim and its subsets), visibility."""
    def key(b: BindingRecord | None) -> tuple[Any, ...] | None:
        return (b.material, b.target, b.purpose, b.via, b.api_applied) if b else None

    subsets = tuple(
        (str(s.GetPath().name), key(_binding(s.GetPrim())))
        for s in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(prim))
    )
    return (str(prim.GetPrimInPrototype().GetPath()), key(_binding(prim)), subsets,
            ctx.visible(prim))  # fmt: skip


def _native_records(
    groups: dict[tuple[Any, ...], list[Usd.Prim]], ctx: _Context
) -> list[MeshRecord | UndrawnGeometry]:
    """One record per group of instance proxies, at the first proxy's path in sorted order,
    with every proxy's world matrix (in that order)."""
    records: list[MeshRecord | UndrawnGeometry] = []
    for members in groups.values():
        members = sorted(members, key=lambda p: str(p.GetPath()))
        record = _geometry_record(members[0], ctx)
        if isinstance(record, MeshRecord):
            matrices = np.stack([ctx.world(p) for p in members])
            record = dataclasses.replace(
                record, instance_matrices=matrices, instance_source="native"
            )
        records.append(record)
    return records


class _Skinning:
    """UsdSkel's skinning of every skinned mesh of the stage at the context's time."""

    def __init__(self, stage: Usd.Stage, ctx: _Context) -> None:
        self.targets: dict[str, tuple[Any, Any, np.ndarray[Any, Any] | None, str | None]] = {}
        predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
        roots = [p for p in stage.Traverse(predicate) if p.IsA(UsdSkel.Root)]
        if not roots:
            return
        cache = UsdSkel.Cache()
        for root in roots:
            skel_root = UsdSkel.Root(root)
            try:
                cache.Populate(skel_root, predicate)
                bindings = list(cache.ComputeSkelBindings(skel_root, predicate))
            except Exception:  # Tf.ErrorException from a malformed skeleton
                for p in Usd.PrimRange(root, predicate):
                    if p.HasAPI(UsdSkel.BindingAPI) and p.IsA(UsdGeom.Mesh):
                        self.targets[str(p.GetPath())] = (
                            None, None, None, "UsdSkel could not read the skeleton binding"
                        )
                continue
            for binding in bindings:
                skel = binding.GetSkeleton()
                query = cache.GetSkelQuery(skel)
                xforms = query.ComputeSkinningTransforms(ctx.time) if query else None
                why = None
                if not query or xforms is None or len(xforms) == 0:
                    why = "the skeleton's joint transforms could not be computed"
                world = ctx.world(skel.GetPrim())
                for target in binding.GetSkinningTargets():
                    self.targets[str(target.GetPrim().GetPath())] = (
                        target, xforms, world, why
                    )

    def pose(self, record: MeshRecord, prim: Usd.Prim, ctx: _Context) -> MeshRecord:
        """`record` posed at the context's time (points, and normals where authored, in the
        skeleton's space), or as it was with `skinning` saying why it stays unposed."""
        entry = self.targets.get(str(prim.GetPath()))
        if entry is None:
            if prim.HasAPI(UsdSkel.BindingAPI) and (
                UsdSkel.BindingAPI(prim).GetJointIndicesPrimvar().HasAuthoredValue()
            ):
                return dataclasses.replace(
                    record,
                    skinning="unposed: joint influences but no skeleton UsdSkel resolves "
                    "(skel:skeleton, under a SkelRoot)",
                )
            return record
        target, xforms, skel_world, why = entry
        try:
            return self._pose(record, prim, ctx, target, xforms, skel_world, why)
        except Exception as exc:  # a Tf.ErrorException: keep the bind pose, say why
            reason = " ".join(str(exc).split())[:160] or type(exc).__name__
            return dataclasses.replace(record, skinning=f"unposed: UsdSkel failed ({reason})")

    def _pose(
        self,
        record: MeshRecord,
        prim: Usd.Prim,
        ctx: _Context,
        target: Any,
        xforms: Any,
        skel_world: np.ndarray[Any, Any] | None,
        why: str | None,
    ) -> MeshRecord:
        if why is None and target.HasBlendShapes():
            why = "blend shapes are not evaluated"
        if why is None and not target.HasJointInfluences():
            why = "no joint influences (skel:jointIndices, skel:jointWeights)"
        if why is not None:
            return dataclasses.replace(record, skinning=f"unposed: {why}")
        t = ctx.time
        points = UsdGeom.Mesh(prim).GetPointsAttr().Get(t)
        if points is None or not target.ComputeSkinnedPoints(xforms, points, t):
            return dataclasses.replace(record, skinning="unposed: UsdSkel could not skin it")
        posed = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        normals = record.normals
        if normals is not None and normals.type_error is None and normals.values.size:
            skinned = _skinned_normals(record, target, xforms, t)
            if skinned is None:
                return dataclasses.replace(
                    record, skinning="unposed: its normals' interpolation cannot be skinned"
                )
            normals = dataclasses.replace(normals, values=skinned)
        return dataclasses.replace(
            record,
            points=posed,
            normals=normals,
            world_matrix=skel_world if skel_world is not None else record.world_matrix,
            skinning="posed",
        )


def _skinned_normals(
    record: MeshRecord, target: Any, xforms: Any, t: Usd.TimeCode
) -> np.ndarray[Any, Any] | None:
    """The record's normals skinned like its points (linear blend of the joints' 3x3
    transforms, applied to normals by the inverse transpose), or None when influences and
    normals do not line up (normals per face with per-point influences)."""
    n_points = record.n_points
    influences = target.ComputeVaryingJointInfluences(n_points, t)
    if not influences:
        return None
    joint_idx = np.asarray(influences[0], dtype=np.int64).reshape(n_points, -1)
    weights = np.asarray(influences[1], dtype=np.float64).reshape(n_points, -1)
    mats = np.asarray(xforms, dtype=np.float64).reshape(-1, 4, 4)[:, :3, :3]
    if joint_idx.size and (int(joint_idx.min()) < 0 or int(joint_idx.max()) >= mats.shape[0]):
        return None
    bind = _matrix(target.GetGeomBindTransform(t))[:3, :3]
    return skin_normals(
        record.normals.values if record.normals is not None else np.zeros((0, 3)),
        record.normals.interpolation if record.normals is not None else "vertex",
        record.normals.indices if record.normals is not None else None,
        record.face_vertex_indices,
        joint_idx,
        weights,
        mats,
        bind,
    )


def skin_normals(
    normals: np.ndarray[Any, Any],
    interpolation: str,
    indices: np.ndarray[Any, Any] | None,
    face_vertex_indices: np.ndarray[Any, Any],
    joint_indices: np.ndarray[Any, Any],
    joint_weights: np.ndarray[Any, Any],
    joint_matrices: np.ndarray[Any, Any],
    bind: np.ndarray[Any, Any],
) -> np.ndarray[Any, Any] | None:
    """Linear-blend-skinned normals (pure numpy).

    normals : (n, 3) as authored; interpolation and indices as authored.
    face_vertex_indices : (c,) the mesh's corners' points.
    joint_indices, joint_weights : (n_points, k) influences per point.
    joint_matrices : (j, 3, 3) skinning transforms' linear parts (row vectors).
    bind : (3, 3) the geomBindTransform's linear part.

    Each point's blended matrix A = bind @ Σ w_i J_i maps rows p -> p A; a normal maps by
    the inverse transpose, n -> n (A⁻¹)ᵀ, renormalized. faceVarying normals use their
    corner's point, vertex/varying their point; uniform and constant normals, and indexed
    normals, are skinned only when one matrix serves every point (rigid skinning); else None.
    """
    blended = bind @ np.einsum("pk,pkij->pij", joint_weights, joint_matrices[joint_indices])
    with np.errstate(all="ignore"):
        inv_t = np.transpose(np.linalg.pinv(blended), (0, 2, 1))
    values = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n_points = blended.shape[0]
    if interpolation in ("vertex", "varying") and indices is None and values.shape[0] == n_points:
        per = inv_t
    elif interpolation == "faceVarying" and indices is None and (
        values.shape[0] == face_vertex_indices.shape[0]
    ):
        fvi = np.asarray(face_vertex_indices, dtype=np.int64)
        if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points):
            return None
        per = inv_t[fvi]
    elif n_points and np.allclose(blended, blended[:1]):
        per = np.broadcast_to(inv_t[:1], (values.shape[0], 3, 3))
    else:
        return None
    out = np.einsum("ni,nij->nj", values, per)
    with np.errstate(all="ignore"):
        length = np.linalg.norm(out, axis=1, keepdims=True)
        out = np.where(length > 0, out / np.where(length > 0, length, 1.0), out)
    dtype = np.asarray(normals).dtype
    skinned: np.ndarray[Any, Any] = out.astype(dtype if dtype.kind == "f" else np.float32)
    return skinned


_LIGHT_ATTRIBUTE_SKIP = ("points", "faceVertexCounts", "faceVertexIndices", "normals", "extent")


def _is_light_prim(prim: Usd.Prim) -> bool:
    if prim.HasAPI(UsdLux.LightAPI) or prim.IsA(UsdLux.LightFilter):
        return True
    # A typed prim from an old or foreign schema (e.g. "DirectionalLight") that UsdLux
    # does not recognise: kept so the light rules can say it is not modelled.
    name = prim.GetTypeName()
    return bool(name) and name.endswith("Light") and not prim.IsA(UsdGeom.Gprim)


def light_from_prim(prim: Usd.Prim, ctx: _Context) -> RawLight:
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
    temperatures = {  # B(T) is constant outside USD's [1000, 10000] K: key by the clamped T
        min(max(float(v), 1000.0), 10000.0)
        for v in (
            authored.get("inputs:colorTemperature"),
            authored.get("colorTemperature"),
            fallbacks.get("inputs:colorTemperature", 6500.0),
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


def _connections(attr: UsdShade.Input | UsdShade.Output) -> tuple[Connection, ...]:
    out = []
    sources, _invalid = attr.GetConnectedSources()
    for src in sources:
        kind = "input" if src.sourceType == UsdShade.AttributeType.Input else "output"
        source = str(src.source.GetPath())
        out.append(Connection(source=source, name=str(src.sourceName), kind=kind))
    return tuple(out)


def _shader_id(prim: Usd.Prim) -> str | None:
    shader = UsdShade.Shader(prim)
    if not shader:
        return None
    ident = shader.GetShaderId()
    if ident:
        return str(ident)
    for attr in prim.GetAttributes():
        name = attr.GetName()
        if name.startswith("info:") and name.endswith(":sourceAsset"):
            source_type = name.split(":")[1]
            asset = attr.Get()
            sub = prim.GetAttribute(f"info:{source_type}:sourceAsset:subIdentifier")
            sub_id = sub.Get() if sub else None
            path = asset.path if isinstance(asset, Sdf.AssetPath) else str(asset)
            return f"{source_type}:{path}" + (f"#{sub_id}" if sub_id else "")
    return None


def _node(prim: Usd.Prim, t: Usd.TimeCode) -> ShaderNode:
    api = UsdShade.ConnectableAPI(prim)
    inputs: dict[str, ShaderInput] = {}
    for inp in api.GetInputs():
        attr = inp.GetAttr()
        authored = attr.HasAuthoredValue()
        stack = attr.GetPropertyStack(t) if authored else []
        value = py_value(pxr_get(attr, t), stack[0].layer if stack else None) if authored else None
        inputs[inp.GetBaseName()] = ShaderInput(
            name=str(inp.GetBaseName()),
            type_name=str(inp.GetTypeName()),
            value=value,
            connections=_connections(inp),
            color_space=Usd.ColorSpaceAPI.ComputeColorSpaceName(attr, None) or None,
        )
    outputs = {str(o.GetBaseName()): _connections(o) for o in api.GetOutputs()}
    kind = "Material" if prim.IsA(UsdShade.Material) else str(prim.GetTypeName() or "Shader")
    return ShaderNode(
        path=str(prim.GetPath()),
        kind=kind,
        shader_id=_shader_id(prim),
        inputs=inputs,
        outputs=outputs,
    )


_MAX_NETWORK_NODES = 4096
"""A material network larger than this is cut (a cycle guard; real networks have < 100)."""


def material_from_prim(prim: Usd.Prim, ctx: _Context) -> RawMaterial:
    """Read a Material's whole network: its own subtree plus any node it connects to."""
    stage = prim.GetStage()
    nodes: dict[str, ShaderNode] = {}
    pending: list[Usd.Prim] = [p for p in Usd.PrimRange(prim) if UsdShade.ConnectableAPI(p)]
    while pending and len(nodes) < _MAX_NETWORK_NODES:
        p = pending.pop()
        key = str(p.GetPath())
        if key in nodes:
            continue
        node = _node(p, ctx.time)
        nodes[key] = node
        for conns in [i.connections for i in node.inputs.values()] + list(node.outputs.values()):
            for c in conns:
                if c.source not in nodes:
                    src = stage.GetPrimAtPath(c.source)
                    if src and UsdShade.ConnectableAPI(src):
                        pending.append(src)
    material = UsdShade.Material(prim)
    surface: dict[str, tuple[Connection, ...]] = {}
    for out in material.GetSurfaceOutputs():
        base = str(out.GetBaseName())  # "surface" or "mtlx:surface"
        context = base.rpartition(":")[0]
        surface[context] = _connections(out)
    return RawMaterial(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        nodes=dict(sorted(nodes.items())),
        surface_outputs=dict(sorted(surface.items())),
    )


def camera_from_prim(prim: Usd.Prim, ctx: _Context) -> CameraRecord:
    """Read a UsdGeomCamera's projection parameters and world transform."""
    cam = UsdGeom.Camera(prim)
    t = ctx.time

    def get(attr: Usd.Attribute, default: float) -> float:
        v = attr.Get(t)
        return float(v) if v is not None else default

    clip = cam.GetClippingRangeAttr().Get(t) or Gf.Vec2f(1.0, 1e6)
    return CameraRecord(
        path=str(prim.GetPath()),
        layer=ctx.layer_of(prim),
        world_matrix=ctx.world(prim),
        projection=str(cam.GetProjectionAttr().Get(t) or "perspective"),
        focal_length=get(cam.GetFocalLengthAttr(), 50.0),
        horizontal_aperture=get(cam.GetHorizontalApertureAttr(), 20.955),
        vertical_aperture=get(cam.GetVerticalApertureAttr(), 15.2908),
        horizontal_aperture_offset=get(cam.GetHorizontalApertureOffsetAttr(), 0.0),
        vertical_aperture_offset=get(cam.GetVerticalApertureOffsetAttr(), 0.0),
        clipping_range=(float(clip[0]), float(clip[1])),
    )


def _meters_per_unit(stage: Usd.Stage) -> tuple[float, str | None]:
    """UsdGeom's metersPerUnit, and an error when it is authored with a type USD rejects.

    usd-core raises on a metersPerUnit authored as `float` instead of `double`; the value is
    then read from the root layer so the scene still has a scale.
    """
    try:
        return float(UsdGeom.GetStageMetersPerUnit(stage)), None
    except Exception:  # Tf.ErrorException: "Requested type double for metersPerUnit ..."
        raw = stage.GetRootLayer().pseudoRoot.GetInfo("metersPerUnit")
        message = "metersPerUnit is authored with a type USD rejects (it must be a double)"
        try:
            return float(raw), message
        except (TypeError, ValueError):
            return float(UsdGeom.LinearUnits.centimeters), message


def stage_meta(stage: Usd.Stage) -> StageMeta:
    """upAxis, metersPerUnit (and whether authored), default prim, time range, colour space."""
    default_prim = stage.GetDefaultPrim()
    color_space = None
    if default_prim:
        attr = Usd.ColorSpaceAPI(default_prim).GetColorSpaceNameAttr()
        if attr and attr.HasAuthoredValue():
            color_space = str(attr.Get())
    has_range = stage.HasAuthoredTimeCodeRange()
    meters_per_unit, mpu_error = _meters_per_unit(stage)
    errors = [mpu_error] if mpu_error else []
    if not (math.isfinite(meters_per_unit) and meters_per_unit > 0):
        errors.append(f"metersPerUnit {meters_per_unit} is not a positive number")
        meters_per_unit = float(UsdGeom.LinearUnits.centimeters)
    up_axis = str(UsdGeom.GetStageUpAxis(stage))
    if up_axis not in ("Y", "Z"):
        errors.append(f"upAxis {up_axis!r} is neither Y nor Z")
    return StageMeta(
        up_axis=up_axis,
        up_axis_authored=bool(stage.HasAuthoredMetadata("upAxis")),
        meters_per_unit=meters_per_unit,
        meters_per_unit_authored=bool(stage.HasAuthoredMetadata("metersPerUnit")),
        default_prim=str(default_prim.GetPath()) if default_prim else None,
        start_time_code=float(stage.GetStartTimeCode()) if has_range else None,
        end_time_code=float(stage.GetEndTimeCode()) if has_range else None,
        time_codes_per_second=float(stage.GetTimeCodesPerSecond()),
        color_space=color_space,
        metadata_errors=tuple(errors),
    )


def _prims(stage: Usd.Stage) -> Iterable[Usd.Prim]:
    prims: Iterable[Usd.Prim] = stage.Traverse(
        Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    )
    return prims


def mesh_at(prim: Usd.Prim, time: float | None = None) -> MeshRecord:
    """Read one UsdGeomMesh prim at `time`, as `scene_from_stage` reads each mesh."""
    stage = prim.GetStage()
    return mesh_from_prim(prim, _Context(stage, time, stage_folder(stage)))


# --- every time sample (`lint --time all`) -------------------------------------------------

_MESH_READS = frozenset({
    "points", "faceVertexCounts", "faceVertexIndices", "normals", "orientation",
    "subdivisionScheme", "visibility", "purpose", "extent",
})  # fmt: skip
"""Mesh attributes a MeshRecord reads (besides `primvars:*`): their samples are the mesh's."""

_MESH_ARRAYS = frozenset({"points", "normals", "primvars:normals", "primvars:normals:indices"})
"""Varying attributes re-read on their own: anything else re-reads the whole mesh record."""


_SKINNED = "<skinned>"
"""The pseudo attribute name of a skinned mesh: its skeleton's animation varies, so the
whole record is read and posed again."""


def _skinned_times(stage: Usd.Stage) -> dict[str, set[float]]:
    """Skinned mesh path -> the time samples of its skeleton's animation (joint transforms
    and blend shape weights), for the meshes UsdSkel binds to an animated skeleton."""
    out: dict[str, set[float]] = {}
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    roots = [p for p in stage.Traverse(predicate) if p.IsA(UsdSkel.Root)]
    if not roots:
        return out
    cache = UsdSkel.Cache()
    for root in roots:
        try:
            cache.Populate(UsdSkel.Root(root), predicate)
            bindings = list(cache.ComputeSkelBindings(UsdSkel.Root(root), predicate))
        except Exception:  # Tf.ErrorException: the base read says why it stays unposed
            continue
        for binding in bindings:
            query = cache.GetSkelQuery(binding.GetSkeleton())
            anim = query.GetAnimQuery() if query else None
            if not anim:
                continue
            times = {float(t) for t in anim.GetJointTransformTimeSamples()}
            times |= {float(t) for t in anim.GetBlendShapeWeightTimeSamples()}
            if times:
                for target in binding.GetSkinningTargets():
                    out.setdefault(str(target.GetPrim().GetPath()), set()).update(times)
    return out


def _ancestor_xform_times(prim: Usd.Prim, seen: dict[str, frozenset[float]]) -> set[float]:
    """The transform ops' time samples of every ancestor of `prim` (its world transform
    varies at them); `seen` caches them per ancestor."""
    out: set[float] = set()
    parent = prim.GetParent()
    while parent and not parent.IsPseudoRoot():
        key = str(parent.GetPath())
        if key not in seen:
            xf = UsdGeom.Xformable(parent)
            seen[key] = frozenset(float(t) for t in xf.GetTimeSamples()) if xf else frozenset()
        out |= seen[key]
        parent = parent.GetParent()
    return out


def _mesh_reads(name: str) -> bool:
    return name in _MESH_READS or name.startswith("primvars:")


def _sample_times(attrs: Iterable[Usd.Attribute]) -> tuple[set[str], set[float]]:
    """The names of the attributes with time samples, and the union of their sample times
    (times only: no value is read here)."""
    names: set[str] = set()
    times: set[float] = set()
    for attr in attrs:
        samples = attr.GetTimeSamples()
        if samples:
            names.add(str(attr.GetName()))
            times.update(float(t) for t in samples)
    return names, times


class TimeSampler:
    """Which records of an opened stage vary over time, at which authored samples, and the
    scene at one of those samples with only the varying records re-read.

    Covered: Mesh prims (not instance proxies; a skinned mesh at its skeleton animation's
    samples too, posed again), lights (their attributes, their own and their ancestors'
    transform ops) and materials (the inputs of the shaders under them). A mesh whose only
    varying attributes are `points` and its normals has just those arrays re-read.
    """

    def __init__(self, opened: OpenedStage) -> None:
        stage = opened.stage
        self._stage = stage
        self._dir = stage_folder(stage)
        meshes: dict[str, frozenset[str]] = {}
        lights: set[str] = set()
        materials: set[str] = set()
        times: set[float] = set()
        own: dict[str, set[float]] = {}
        xform_times: dict[str, frozenset[float]] = {}
        with trapped_diagnostics():
            skinned = _skinned_times(stage)
            for path, found in skinned.items():
                meshes[path] = frozenset({_SKINNED})
                own.setdefault(path, set()).update(found)
            for prim in _prims(stage):
                if prim.IsInstanceProxy():
                    continue
                path = str(prim.GetPath())
                if prim.IsA(UsdGeom.Mesh) and prim.HasAPI(UsdSkel.BindingAPI):
                    if path in skinned:
                        attrs = [a for a in prim.GetAttributes() if _mesh_reads(a.GetName())]
                        own[path].update(_sample_times(attrs)[1])
                elif prim.IsA(UsdGeom.Mesh):
                    attrs = [a for a in prim.GetAttributes() if _mesh_reads(a.GetName())]
                    names, found = _sample_times(attrs)
                    if names:
                        meshes[path] = frozenset(names)
                        own.setdefault(path, set()).update(found)
                elif prim.IsA(UsdShade.Material):
                    attrs = [a for p in Usd.PrimRange(prim) for a in p.GetAttributes()
                             if a.GetName().startswith("inputs:")]  # fmt: skip
                    names, found = _sample_times(attrs)
                    if names:
                        materials.add(path)
                        own.setdefault(path, set()).update(found)
                if _is_light_prim(prim):
                    names, found = _sample_times(prim.GetAttributes())
                    found |= _ancestor_xform_times(prim, xform_times)
                    if found:
                        lights.add(path)
                        own.setdefault(path, set()).update(found)
        self.meshes = meshes
        """Mesh path -> its time-sampled attributes."""
        self.lights = frozenset(lights)
        self.materials = frozenset(materials)
        self.paths = frozenset(meshes) | self.lights | self.materials
        """Every prim whose record varies."""
        self.record_times = {path: tuple(sorted(ts)) for path, ts in sorted(own.items())}
        """Varying prim -> the authored sample times of the attributes its record reads."""
        self.times = tuple(sorted(times.union(*own.values())))
        """The union of the authored sample times of every covered attribute, ascending."""

    def at(self, base: Scene, time: float, only: Iterable[str] | None = None) -> Scene:
        """`base` with each varying record (of `only`, when given) re-read at `time`; the
        other records are `base`'s."""
        stage = self._stage
        ctx = _Context(stage, time, self._dir)
        due = self.paths if only is None else self.paths.intersection(only)
        with trapped_diagnostics():  # the base read reported the stage's diagnostics
            if any(_SKINNED in self.meshes.get(p, ()) for p in due):
                ctx.skinning = _Skinning(stage, ctx)
            meshes = tuple(
                self._mesh(stage.GetPrimAtPath(m.path), m, ctx) if m.path in due else m
                for m in base.meshes
            )
            lights = tuple(
                light_from_prim(stage.GetPrimAtPath(light.path), ctx)
                if light.path in due and light.path in self.lights else light
                for light in base.lights
            )  # fmt: skip
            materials = tuple(
                material_from_prim(stage.GetPrimAtPath(m.path), ctx)
                if m.path in due and m.path in self.materials else m
                for m in base.materials
            )  # fmt: skip
        return dataclasses.replace(
            base, time=time, meshes=meshes, lights=lights, materials=materials
        )

    def _mesh(self, prim: Usd.Prim, base: MeshRecord, ctx: _Context) -> MeshRecord:
        names = self.meshes.get(base.path)
        if names is None:  # not a varying mesh (a light or material path shared by a record)
            return base
        if _SKINNED in names and ctx.skinning is not None:
            posed = ctx.skinning.pose(mesh_from_prim(prim, ctx), prim, ctx)
            return dataclasses.replace(posed, material=base.material, binding=base.binding,
                                       subsets=base.subsets)  # fmt: skip
        mesh = UsdGeom.Mesh(prim)
        if names == {"points"}:
            return dataclasses.replace(base, points=_mesh_points(mesh, ctx.time))
        if names <= _MESH_ARRAYS:
            return dataclasses.replace(
                base, points=_mesh_points(mesh, ctx.time), normals=_mesh_normals(mesh, ctx.time)
            )
        record = mesh_from_prim(prim, ctx)
        return dataclasses.replace(record, material=base.material, binding=base.binding,
                                   subsets=base.subsets)  # fmt: skip


_MTLX_SUFFIX = ".mtlx"


def _mtlx_arcs(stage: Usd.Stage) -> list[tuple[str, str, str]]:
    """Every reference, payload and sublayer naming a `.mtlx` document: (document's absolute
    path, path inside the document, stage prim it lands on)."""
    arcs: list[tuple[str, str, str]] = []
    if not any(
        dep.lower().endswith(_MTLX_SUFFIX)
        for layer in stage.GetUsedLayers()
        for dep in layer.GetCompositionAssetDependencies()
    ):
        return arcs  # no layer names a document: no prim walk
    for layer in stage.GetLayerStack(includeSessionLayers=False):
        for sub in layer.subLayerPaths:
            if sub.lower().endswith(_MTLX_SUFFIX):
                arcs.append((layer.ComputeAbsolutePath(sub), mtlx.MTLX_ROOT, mtlx.MTLX_ROOT))
    for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
        for spec in prim.GetPrimStack():
            items = list(spec.referenceList.GetAddedOrExplicitItems())
            items += list(spec.payloadList.GetAddedOrExplicitItems())
            for item in items:
                if item.assetPath.lower().endswith(_MTLX_SUFFIX):
                    inside = str(item.primPath) if not item.primPath.isEmpty else mtlx.MTLX_ROOT
                    where = spec.layer.ComputeAbsolutePath(item.assetPath)
                    arcs.append((where, inside, str(prim.GetPath())))
    return sorted(set(arcs))


def _mtlx_documents(
    stage: Usd.Stage,
    ctx: _Context,
    record: StageRecord,
    meshes: list[MeshRecord],
    materials: list[RawMaterial],
) -> tuple[StageRecord, list[MeshRecord], list[RawMaterial]]:
    """Materials of the `.mtlx` documents the stage references (usd-core composes them as
    empty), read with MaterialX and re-rooted on the referencing prims; bindings to them
    resolved; the composition diagnostic of a document read is dropped, that of a document
    MaterialX cannot read either says why (STG004)."""
    arcs = _mtlx_arcs(stage)
    if not arcs:
        return record, meshes, materials
    read: dict[str, tuple[RawMaterial, ...] | str] = {}
    found: dict[str, RawMaterial] = {}
    for doc, inside, target in arcs:
        if doc not in read:
            label = os.path.relpath(doc, ctx.stage_dir) if ctx.stage_dir is not None else None
            try:
                read[doc] = mtlx.read_document(doc, label)
            except mtlx.MtlxError as exc:
                read[doc] = str(exc)
        result = read[doc]
        if not isinstance(result, str):
            for m in mtlx.remap(result, inside, target):
                found[m.path] = m
    diagnostics = []
    for d in record.diagnostics:
        docs = [a for a in arcs if _names_document(d, a[0])]
        errors = sorted({r for a in docs for r in [read.get(a[0])] if isinstance(r, str)})
        if docs and not errors:
            continue  # read with MaterialX: nothing missing
        if errors:
            d = dataclasses.replace(d, message=d.message + mtlx.MTLX_UNREADABLE + errors[0])
        diagnostics.append(d)
    record = dataclasses.replace(record, diagnostics=tuple(diagnostics))
    materials = [m for m in materials if m.path not in found] + sorted(
        found.values(), key=lambda m: m.path
    )

    def bound(b: BindingRecord | None) -> BindingRecord | None:
        if b is not None and b.material is None and b.target in found:
            return dataclasses.replace(b, material=b.target)
        return b

    fixed = []
    for mesh in meshes:
        binding = bound(mesh.binding)
        subsets = tuple(_rebound(s, bound(s.binding)) for s in mesh.subsets)
        if binding is not mesh.binding or subsets != mesh.subsets:
            mat = binding.material if binding is not None else mesh.material
            mesh = dataclasses.replace(mesh, binding=binding, material=mat, subsets=subsets)
        fixed.append(mesh)
    return record, fixed, materials


def _rebound(subset: SubsetRecord, binding: BindingRecord | None) -> SubsetRecord:
    if binding is subset.binding or binding is None:
        return subset
    return dataclasses.replace(subset, binding=binding, material=binding.material)


def _names_document(diag: Diagnostic, doc: str) -> bool:
    """Whether a composition diagnostic is the "cannot determine file format" of `doc`."""
    if diag.kind != "composition" or "Cannot determine file format" not in diag.message:
        return False
    # The message names the asset as authored (`@./looks/a.mtlx@`, `@a.mtlx@`, ...), and the
    # stage's folder may be reached through a symlink that `doc` is not: match the file name
    # ending an asset path (a same-named document elsewhere is named by its folders too).
    name = Path(doc).name
    return f"@{name}@" in diag.message or f"/{name}@" in diag.message


def scene_from_stage(opened: OpenedStage, time: float | None = None) -> Scene:
    """Extract every mesh, light, material and camera of an opened stage at `time`.

    USD diagnostics raised while reading are appended to the stage record's diagnostics.
    """
    stage = opened.stage
    ctx = _Context(stage, time, stage_folder(stage))
    meshes: list[MeshRecord] = []
    lights: list[RawLight] = []
    materials: list[RawMaterial] = []
    cameras: list[CameraRecord] = []
    undrawn: list[UndrawnGeometry] = []
    instanced = _Instances()
    native: dict[tuple[Any, ...], list[Usd.Prim]] = {}
    instancers: set[str] = set()
    with trapped_diagnostics() as diags:
        ctx.skinning = _Skinning(stage, ctx)
        for prim in _prims(stage):
            kind = _drawable(prim)
            if kind is None or _under_instancer(prim, instancers):
                pass  # not geometry, or drawn only through its instancer
            elif kind == "instancer":
                path = str(prim.GetPath())
                instancers.add(path)
                try:
                    _expand_instancer(prim, ctx.world(prim)[None], ctx, instanced, path, 0)
                except Exception as exc:  # a Tf.ErrorException from malformed data
                    reason = " ".join(str(exc).split())[:160] or type(exc).__name__
                    instanced.undrawn.append(_undrawn(prim, ctx, f"UsdGeom failed: {reason}"))
            elif kind == "undrawn":
                undrawn.append(_undrawn(prim, ctx))
            elif prim.IsInstanceProxy():
                native.setdefault(_native_key(prim, ctx), []).append(prim)
            else:
                _file(_geometry_record(prim, ctx), meshes, undrawn)
            if prim.IsA(UsdShade.Material):
                materials.append(material_from_prim(prim, ctx))
            elif prim.IsA(UsdGeom.Camera):
                cameras.append(camera_from_prim(prim, ctx))
            if _is_light_prim(prim):
                lights.append(light_from_prim(prim, ctx))
        for made in _instanced_records(instanced, ctx) + _native_records(native, ctx):
            _file(made, meshes, undrawn)
        undrawn += instanced.undrawn
        meshes = _drawn_once_each(meshes)
        meta = stage_meta(stage)
    record = StageRecord(
        path=opened.path,
        root_layer=layer_label(stage.GetRootLayer(), ctx.stage_dir) or opened.path,
        meta=meta,
        diagnostics=opened.diagnostics + tuple(diags),
    )
    record, meshes, materials = _mtlx_documents(stage, ctx, record, meshes, materials)
    return Scene(
        stage=record,
        time=time,
        meshes=tuple(meshes),
        lights=tuple(lights),
        materials=tuple(materials),
        cameras=tuple(cameras),
        undrawn=tuple(sorted(undrawn, key=lambda u: (u.path, u.reason))),
        usd_validation=validation_records(stage, ctx.stage_dir),
    )
