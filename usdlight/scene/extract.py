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
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from usdlight.scene import mtlx
from usdlight.scene.model import (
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
    Value,
)
from usdlight.stage import (
    OpenedStage,
    layer_label,
    stage_folder,
    time_code,
    trapped_diagnostics,
)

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


def _primvar_means(prim: Usd.Prim, t: Usd.TimeCode) -> dict[str, PrimvarMean]:
    """The mean of every authored numeric primvar (normals excluded): what readers average."""
    out: dict[str, PrimvarMean] = {}
    for pv in UsdGeom.PrimvarsAPI(prim).GetAuthoredPrimvars():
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


def mesh_from_prim(prim: Usd.Prim, ctx: _Context) -> MeshRecord:
    """Read a UsdGeomMesh (points, topology, normals, binding, subsets) at `ctx.time`."""
    mesh = UsdGeom.Mesh(prim)
    t = ctx.time
    points_attr = mesh.GetPointsAttr()
    points = _vectors(points_attr.Get(t), 3)
    if points is None:
        points = np.zeros((0, 3), dtype=np.float32)
    elif points.dtype.kind != "f":
        points = points.astype(np.float64)
    counts = _ints(mesh.GetFaceVertexCountsAttr().Get(t))
    indices = _ints(mesh.GetFaceVertexIndicesAttr().Get(t))

    normals = _primvar(UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals"), t, 3)
    if normals is None:
        attr = mesh.GetNormalsAttr()
        if attr.HasAuthoredValue():
            interp = str(mesh.GetNormalsInterpolation())
            normals = _array_data(attr, t, 3, interp, "attribute")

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
        primvar_means=_primvar_means(prim, t),
    )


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
        value = py_value(attr.Get(t), stack[0].layer if stack else None) if authored else None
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


_MTLX_SUFFIX = ".mtlx"


def _mtlx_arcs(stage: Usd.Stage) -> list[tuple[str, str, str]]:
    """Every reference, payload and sublayer naming a `.mtlx` document: (document's absolute
    path, path inside the document, stage prim it lands on)."""
    arcs: list[tuple[str, str, str]] = []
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
        docs = [a for a in arcs if _names_document(d, a[0], ctx.stage_dir)]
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


def _names_document(diag: Diagnostic, doc: str, stage_dir: Path | None) -> bool:
    """Whether a composition diagnostic is the "cannot determine file format" of `doc`."""
    if diag.kind != "composition" or "Cannot determine file format" not in diag.message:
        return False
    names = {Path(doc).name}
    if stage_dir is not None:
        names.add(os.path.relpath(doc, stage_dir))
    return any(f"@{n}@" in diag.message or f"@./{n}@" in diag.message for n in names)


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
    with trapped_diagnostics() as diags:
        for prim in _prims(stage):
            if prim.IsA(UsdGeom.Mesh):
                meshes.append(mesh_from_prim(prim, ctx))
            if prim.IsA(UsdShade.Material):
                materials.append(material_from_prim(prim, ctx))
            elif prim.IsA(UsdGeom.Camera):
                cameras.append(camera_from_prim(prim, ctx))
            if _is_light_prim(prim):
                lights.append(light_from_prim(prim, ctx))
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
    )
