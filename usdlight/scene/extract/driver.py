"""The stage -> `Scene` driver: one traversal of an opened stage that hands each prim to
its extractor (meshes and gprims, instancers and native instances, lights, materials,
cameras), then files the instanced records, reads the `.mtlx` documents the stage
references, and the stage's metadata (`stage_meta`); OpenUSD's validators last. What is
read is what the `Reads` given asks (see `scene.model.Reads` for what is always read).
"""

from __future__ import annotations

import math
from typing import Any

from pxr import Usd, UsdGeom, UsdLux, UsdShade, UsdSkel

from usdlight.progress import progress
from usdlight.scene.extract.cameras import camera_from_prim
from usdlight.scene.extract.context import Context, failure_reason, stage_prims
from usdlight.scene.extract.instancing import (
    Instances,
    drawn_once_each,
    expand_instancer,
    instanced_records,
    native_key,
    native_records,
    under_instancer,
)
from usdlight.scene.extract.lights import light_from_prim, typed_light
from usdlight.scene.extract.materials import material_from_prim, mtlx_documents
from usdlight.scene.extract.shapes import drawable, file_record, geometry_record, undrawn_record
from usdlight.scene.extract.skinning import Skinning
from usdlight.scene.model import (
    READ_ALL,
    READ_EMITTER,
    CameraRecord,
    MeshRecord,
    RawLight,
    RawMaterial,
    Reads,
    Scene,
    StageMeta,
    StageRecord,
    UndrawnGeometry,
)
from usdlight.stage import OpenedStage, layer_label, stage_folder, trapped_diagnostics
from usdlight.usd_checks import validation_records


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


def scene_from_stage(
    opened: OpenedStage, time: float | None = None, reads: Reads = READ_ALL
) -> Scene:
    """Extract the meshes, lights, materials and cameras of an opened stage at `time`, as
    much of them as `reads` asks (`Scene.reads` says it).

    USD diagnostics raised while reading are appended to the stage record's diagnostics.
    A GeometryLight's mesh is read whole when lights are read: when one names a mesh that
    was not (its target is known only once the light is read), the stage is read again
    with that mesh named (GeometryLight is rare, and deprecated in UsdLux).
    """
    scene = _read(opened, time, reads, frozenset())
    if reads.lights and reads.lacks(READ_EMITTER):
        named = frozenset(p for light in scene.lights if light.type_name == "GeometryLight"
                          for p in light.emits_from)  # fmt: skip
        if named:
            scene = _read(opened, time, reads, named)
    return scene


class _TypeFacts:
    """What a prim's type says about it, asked of USD once per type name (a prim's schema
    type, so `IsA`, is its type name's within one stage)."""

    __slots__ = ("camera", "drawable", "light", "material", "skel_root", "subset")

    def __init__(self, prim: Usd.Prim) -> None:
        self.drawable = drawable(prim)
        self.material = bool(prim.IsA(UsdShade.Material))
        self.camera = bool(prim.IsA(UsdGeom.Camera))
        self.subset = bool(prim.IsA(UsdGeom.Subset))
        self.skel_root = bool(prim.IsA(UsdSkel.Root))
        self.light = typed_light(prim)
        """A light by its type alone (`is_light_prim` also asks for LightAPI)."""


def _classified(
    stage: Usd.Stage, prims: list[Usd.Prim]
) -> list[tuple[Usd.Prim, _TypeFacts, str | None]]:
    """Every prim with its type's facts and how the traversal reads it: `instancer`,
    `undrawn`, `native` (an instance proxy), `geometry`, or None (not geometry, or drawn
    only through a PointInstancer above it)."""
    facts: dict[str, _TypeFacts] = {}
    instancers: set[str] = set()
    proxies = bool(stage.GetPrototypes())  # else no prim is an instance proxy
    out = []
    for prim in prims:
        type_name = str(prim.GetTypeName())
        fact = facts.get(type_name)
        if fact is None:
            fact = facts[type_name] = _TypeFacts(prim)
        kind = fact.drawable
        role: str | None
        if kind is None or under_instancer(prim, instancers):
            role = None
        elif kind == "instancer":
            instancers.add(str(prim.GetPath()))
            role = "instancer"
        elif kind == "undrawn":
            role = "undrawn"
        elif proxies and prim.IsInstanceProxy():
            role = "native"
        else:
            role = "geometry"
        out.append((prim, fact, role))
    return out


MESH_PROGRESS = "reading meshes"
"""The progress line's label while the traversal reads the stage's geometry."""


def _read(opened: OpenedStage, time: float | None, reads: Reads, emitters: frozenset[str]) -> Scene:
    stage = opened.stage
    ctx = Context(stage, time, stage_folder(stage), reads, emitters)
    meshes: list[MeshRecord] = []
    lights: list[RawLight] = []
    materials: list[RawMaterial] = []
    cameras: list[CameraRecord] = []
    undrawn: list[UndrawnGeometry] = []
    instanced = Instances()
    native: dict[tuple[Any, ...], list[Usd.Prim]] = {}
    with trapped_diagnostics() as diags:
        prims = _classified(stage, list(stage_prims(stage)))
        if reads.mesh_points or reads.lights:  # posing needs the points (emitters' too)
            ctx.skinning = Skinning(stage, ctx, [p for p, f, _ in prims if f.skel_root])
        ctx.subset_parents = frozenset(p.GetPath().GetParentPath() for p, f, _ in prims if f.subset)
        if reads.mesh_bindings:  # every binding the traversal resolves, in one USD call
            ctx.prefetch_bindings(
                [p for p, f, role in prims if role in ("geometry", "native")
                 or (f.subset and p.GetPath().GetParentPath() in ctx.subset_parents)]
            )  # fmt: skip
        n_geometry = sum(role == "geometry" for _, _, role in prims)
        with progress(MESH_PROGRESS, total=n_geometry) as tick:
            for prim, fact, role in prims:
                if role == "instancer":
                    path = str(prim.GetPath())
                    try:
                        expand_instancer(prim, ctx.world(prim)[None], ctx, instanced, path, 0)
                    except Exception as exc:  # a Tf.ErrorException from malformed data
                        reason = failure_reason(exc)
                        instanced.undrawn.append(
                            undrawn_record(prim, ctx, f"UsdGeom failed: {reason}")
                        )
                elif role == "undrawn":
                    undrawn.append(undrawn_record(prim, ctx))
                elif role == "native":
                    native.setdefault(native_key(prim, ctx), []).append(prim)
                elif role == "geometry":
                    file_record(geometry_record(prim, ctx, fact.drawable), meshes, undrawn)
                    tick()
                if reads.materials and fact.material:
                    materials.append(material_from_prim(prim, ctx))
                elif reads.cameras and fact.camera:
                    cameras.append(camera_from_prim(prim, ctx))
                if reads.lights and (fact.light or prim.HasAPI(UsdLux.LightAPI)):
                    lights.append(light_from_prim(prim, ctx))
        for made in instanced_records(instanced, ctx) + native_records(native, ctx):
            file_record(made, meshes, undrawn)
        undrawn += instanced.undrawn
        meshes = drawn_once_each(meshes)
        meta = stage_meta(stage)
    record = StageRecord(
        path=opened.path,
        root_layer=layer_label(stage.GetRootLayer(), ctx.stage_dir) or opened.path,
        meta=meta,
        diagnostics=opened.diagnostics + tuple(ctx.diagnostics) + tuple(diags),
    )
    if reads.materials:
        record, meshes, materials = mtlx_documents(stage, ctx, record, meshes, materials)
    return Scene(
        stage=record,
        time=time,
        meshes=tuple(meshes),
        lights=tuple(lights),
        materials=tuple(materials),
        cameras=tuple(cameras),
        undrawn=tuple(sorted(undrawn, key=lambda u: (u.path, u.reason))),
        usd_validation=validation_records(stage, ctx.stage_dir) if reads.usd_validation else (),
        reads=reads,
    )
