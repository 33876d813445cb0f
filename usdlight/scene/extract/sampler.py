"""Every time sample (`lint --time all`): which records of an opened stage vary over time,
at which authored samples, and the scene at one of those samples with only the varying
records re-read (`TimeSampler`).

The mesh arrays are re-read through `_mesh_points`, `_mesh_normals` and `mesh_from_prim`
looked up on the package (`usdlight.scene.extract`) when called: the tests that count the
reads patch them there (see `extract.meshes`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

from pxr import Usd, UsdGeom, UsdShade, UsdSkel

import usdlight.scene.extract as package
from usdlight.scene.extract.context import Context, stage_prims
from usdlight.scene.extract.lights import is_light_prim, light_from_prim
from usdlight.scene.extract.materials import material_from_prim
from usdlight.scene.extract.skinning import Skinning, skinned_times
from usdlight.scene.model import MeshRecord, Scene
from usdlight.stage import OpenedStage, stage_folder, trapped_diagnostics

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
            skinned = skinned_times(stage)
            for path, found in skinned.items():
                meshes[path] = frozenset({_SKINNED})
                own.setdefault(path, set()).update(found)
            for prim in stage_prims(stage):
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
                if is_light_prim(prim):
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
        ctx = Context(stage, time, self._dir)
        due = self.paths if only is None else self.paths.intersection(only)
        with trapped_diagnostics():  # the base read reported the stage's diagnostics
            if any(_SKINNED in self.meshes.get(p, ()) for p in due):
                ctx.skinning = Skinning(stage, ctx)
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

    def _mesh(self, prim: Usd.Prim, base: MeshRecord, ctx: Context) -> MeshRecord:
        names = self.meshes.get(base.path)
        if names is None:  # not a varying mesh (a light or material path shared by a record)
            return base
        if _SKINNED in names and ctx.skinning is not None:
            posed = ctx.skinning.pose(package.mesh_from_prim(prim, ctx), prim, ctx)
            return dataclasses.replace(posed, material=base.material, binding=base.binding,
                                       subsets=base.subsets)  # fmt: skip
        mesh = UsdGeom.Mesh(prim)
        if names == {"points"}:
            return dataclasses.replace(base, points=package._mesh_points(mesh, ctx.time))
        if names <= _MESH_ARRAYS:
            return dataclasses.replace(
                base,
                points=package._mesh_points(mesh, ctx.time),
                normals=package._mesh_normals(mesh, ctx.time),
            )
        record = package.mesh_from_prim(prim, ctx)
        return dataclasses.replace(record, material=base.material, binding=base.binding,
                                   subsets=base.subsets)  # fmt: skip
