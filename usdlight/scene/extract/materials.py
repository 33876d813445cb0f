"""Shading networks -> `RawMaterial`: a Material's nodes (its subtree and every node it
connects to), their inputs and connections, and its surface outputs per render context;
and the materials of the `.mtlx` documents a stage references (read with MaterialX by
`scene.mtlx`), with the bindings to them resolved.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from pxr import Sdf, Usd, UsdShade

from usdlight.scene import mtlx
from usdlight.scene.extract.context import Context
from usdlight.scene.extract.values import py_value
from usdlight.scene.model import (
    BindingRecord,
    Connection,
    Diagnostic,
    MeshRecord,
    RawMaterial,
    ShaderInput,
    ShaderNode,
    StageRecord,
    SubsetRecord,
    Value,
)
from usdlight.stage import pxr_get


def _connections(attr: UsdShade.Input | UsdShade.Output) -> tuple[Connection, ...]:
    out = []
    sources, _invalid = attr.GetConnectedSources()
    for src in sources:
        kind = "input" if src.sourceType == UsdShade.AttributeType.Input else "output"
        source = str(src.source.GetPath())
        out.append(Connection(source=source, name=str(src.sourceName), kind=kind))
    return tuple(out)


def _shader_id(prim: Usd.Prim) -> str | None:
    """A Shader's `info:id` (or source asset); None for any other prim."""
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


_TEXT_TYPES = frozenset(
    (Sdf.ValueTypeNames.String, Sdf.ValueTypeNames.Token, Sdf.ValueTypeNames.Asset)
)
"""Scalar types whose values pxr decodes as UTF-8 (read through `stage.pxr_get`)."""


def _input_value(attr: Usd.Attribute, type_name: Sdf.ValueTypeName, t: Usd.TimeCode) -> Value:
    """An authored input's value as plain Python; an asset path anchored at the layer that
    authors it (a `<UDIM>` pattern's tiles are found from there)."""
    raw = pxr_get(attr, t) if type_name.scalarType in _TEXT_TYPES else attr.Get(t)
    anchor = None
    if isinstance(raw, Sdf.AssetPath):
        stack = attr.GetPropertyStack(t)
        anchor = stack[0].layer if stack else None
    return py_value(raw, anchor)


def _node(prim: Usd.Prim, t: Usd.TimeCode, types: dict[str, tuple[bool, bool]]) -> ShaderNode:
    """A shading node; `types`: (a Material, a Shader) by type name, filled as met (a
    prim's schema type is its type name's)."""
    prim_type = str(prim.GetTypeName())
    found = types.get(prim_type)
    if found is None:
        found = types[prim_type] = (bool(prim.IsA(UsdShade.Material)), bool(UsdShade.Shader(prim)))
    is_material, is_shader = found
    api = UsdShade.ConnectableAPI(prim)
    inputs: dict[str, ShaderInput] = {}
    for inp in api.GetInputs():
        attr = inp.GetAttr()
        base = inp.GetBaseName()
        type_name = inp.GetTypeName()
        value = _input_value(attr, type_name, t) if attr.HasAuthoredValue() else None
        inputs[base] = ShaderInput(
            name=str(base),
            type_name=str(type_name),
            value=value,
            connections=_connections(inp),
            color_space=Usd.ColorSpaceAPI.ComputeColorSpaceName(attr, None) or None,
        )
    outputs = {str(o.GetBaseName()): _connections(o) for o in api.GetOutputs()}
    kind = "Material" if is_material else (prim_type or "Shader")
    return ShaderNode(
        path=str(prim.GetPath()),
        kind=kind,
        shader_id=_shader_id(prim) if is_shader else None,
        inputs=inputs,
        outputs=outputs,
    )


_MAX_NETWORK_NODES = 4096
"""A material network larger than this is cut (a cycle guard; real networks have < 100)."""


def material_from_prim(prim: Usd.Prim, ctx: Context) -> RawMaterial:
    """Read a Material's whole network: its own subtree plus any node it connects to."""
    stage = prim.GetStage()
    nodes: dict[str, ShaderNode] = {}
    pending: list[Usd.Prim] = [p for p in Usd.PrimRange(prim) if UsdShade.ConnectableAPI(p)]
    while pending and len(nodes) < _MAX_NETWORK_NODES:
        p = pending.pop()
        key = str(p.GetPath())
        if key in nodes:
            continue
        node = ctx.nodes.get(key)
        if node is None:  # a node two materials share (a NodeGraph) is read once
            node = ctx.nodes[key] = _node(p, ctx.time, ctx.node_types)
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


def mtlx_documents(
    stage: Usd.Stage,
    ctx: Context,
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
