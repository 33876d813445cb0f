"""Every time sample (`lint --time all`): which records of an opened stage vary over time,
at which authored samples, and the scene at one of those samples with only the varying
records re-read (`TimeSampler`).

Whether a record varies depends on what is read of it (`scene.model.Reads`): a mesh whose
only samples are its points varies for the mesh checks, not for the material rules, and a
lint that reads no mesh array re-reads none at any sample (`record_times_for`, `at`).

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
from usdlight.scene.model import MeshRecord, Reads, Scene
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

_NORMALS = frozenset({"normals", "primvars:normals", "primvars:normals:indices"})
_TOPOLOGY = frozenset({"faceVertexCounts", "faceVertexIndices"})


def reads_attribute(name: str, reads: Reads) -> bool:
    """Whether a mesh record read with `reads` reads the attribute `name` (or `_SKINNED`,
    the skeleton's animation, which moves the points): the arrays and primvars as `reads`
    says, the other attributes (`_MESH_READS`) always."""
    if name in ("points", _SKINNED):
        return reads.mesh_points
    if name in _NORMALS:
        return reads.mesh_normals
    if name in _TOPOLOGY:
        return reads.mesh_topology
    if name.startswith("primvars:"):
        return reads.mesh_primvars
    return True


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


def _sample_times(attrs: Iterable[Usd.Attribute]) -> dict[str, set[float]]:
    """The sample times of each attribute that has time samples, by name (times only: no
    value is read here)."""
    out: dict[str, set[float]] = {}
    for attr in attrs:
        samples = attr.GetTimeSamples()
        if samples:
            out[str(attr.GetName())] = {float(t) for t in samples}
    return out


class TimeSampler:
    """Which records of an opened stage vary over time, at which authored samples, and the
    scene at one of those samples with only the varying records re-read.

    Covered: Mesh prims (not instance proxies; a skinned mesh at its skeleton animation's
    samples too, posed again), lights (their attributes, their own and their ancestors'
    transform ops) and materials (the inputs of the shaders under them). A mesh whose only
    varying attributes are `points` and its normals has just those arrays re-read. Only
    sample times are read here, never a value: the whole stage's are gathered whatever a
    lint reads (so its first sample, where the stage is read, is the same for every lint).
    """

    def __init__(self, opened: OpenedStage) -> None:
        stage = opened.stage
        self._stage = stage
        self._dir = stage_folder(stage)
        attr_times: dict[str, dict[str, set[float]]] = {}
        lights: dict[str, set[float]] = {}
        materials: dict[str, set[float]] = {}
        xform_times: dict[str, frozenset[float]] = {}
        with trapped_diagnostics():
            skinned = skinned_times(stage)
            for path, found in skinned.items():
                attr_times.setdefault(path, {})[_SKINNED] = set(found)
            for prim in stage_prims(stage):
                if prim.IsInstanceProxy():
                    continue
                path = str(prim.GetPath())
                if prim.IsA(UsdGeom.Mesh) and (
                    path in skinned or not prim.HasAPI(UsdSkel.BindingAPI)
                ):
                    attrs = [a for a in prim.GetAttributes() if _mesh_reads(a.GetName())]
                    for name, found in _sample_times(attrs).items():
                        attr_times.setdefault(path, {})[name] = found
                elif prim.IsA(UsdShade.Material):
                    attrs = [a for p in Usd.PrimRange(prim) for a in p.GetAttributes()
                             if a.GetName().startswith("inputs:")]  # fmt: skip
                    found = set().union(*_sample_times(attrs).values())
                    if found:
                        materials[path] = found
                if is_light_prim(prim):
                    found = set().union(*_sample_times(prim.GetAttributes()).values())
                    found |= _ancestor_xform_times(prim, xform_times)
                    if found:
                        lights[path] = found
        self._attr_times = attr_times
        self._light_times = lights
        self._material_times = materials
        self.meshes = {path: frozenset(names) for path, names in attr_times.items()}
        """Mesh path -> its time-sampled attributes (`<skinned>`: its skeleton's animation)."""
        self.lights = frozenset(lights)
        self.materials = frozenset(materials)
        self.paths = frozenset(self.meshes) | self.lights | self.materials
        """Every prim whose record varies (in something some lint reads)."""
        every = self.record_times_for(None)
        self.record_times = every
        """Varying prim -> the authored sample times of the attributes its record reads."""
        self.times = tuple(sorted(set().union(*every.values())))
        """The union of the authored sample times of every covered attribute, ascending."""

    def record_times_for(self, reads: Reads | None) -> dict[str, tuple[float, ...]]:
        """Varying prim -> the sample times of the attributes a record read with `reads`
        reads (None: everything covered), for the prims that vary in them, sorted."""
        own: dict[str, set[float]] = {}
        for path, names in self._attr_times.items():
            for name, found in names.items():
                if reads is None or reads_attribute(name, reads):
                    own.setdefault(path, set()).update(found)
        if reads is None or reads.lights:
            for path, found in self._light_times.items():
                own.setdefault(path, set()).update(found)
        if reads is None or reads.materials:
            for path, found in self._material_times.items():
                own.setdefault(path, set()).update(found)
        return {path: tuple(sorted(ts)) for path, ts in sorted(own.items())}

    def materials_for(self, reads: Reads) -> frozenset[str]:
        """The varying materials, when `reads` reads materials (else none)."""
        return self.materials if reads.materials else frozenset()

    def at(self, base: Scene, time: float, only: Iterable[str] | None = None) -> Scene:
        """`base` with each varying record (of `only`, when given) re-read at `time`, as
        much of it as `base` was read with (`Scene.reads`); the other records are
        `base`'s."""
        stage = self._stage
        emitters = frozenset(p for light in base.lights if light.type_name == "GeometryLight"
                             for p in light.emits_from)  # fmt: skip
        ctx = Context(stage, time, self._dir, base.reads, emitters)
        due = self.paths if only is None else self.paths.intersection(only)
        with trapped_diagnostics():  # the base read reported the stage's diagnostics
            posing = base.reads.mesh_points or base.reads.lights
            if posing and any(_SKINNED in self.meshes.get(p, ()) for p in due):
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
        reads = ctx.mesh_reads(prim)
        names = {n for n in self.meshes.get(base.path, ()) if reads_attribute(n, reads)}
        if not names:  # not varying in what is read (or a light or material path)
            return base
        if _SKINNED in names and ctx.skinning is not None:
            posed = ctx.skinning.pose(package.mesh_from_prim(prim, ctx), prim, ctx)
            return dataclasses.replace(posed, material=base.material, binding=base.binding,
                                       subsets=base.subsets)  # fmt: skip
        mesh = UsdGeom.Mesh(prim)
        if names <= _MESH_ARRAYS:  # the arrays alone: re-read just those that vary
            t = ctx.time
            points = package._mesh_points(mesh, t) if "points" in names else base.points
            normals = package._mesh_normals(mesh, t) if names & _NORMALS else base.normals
            return dataclasses.replace(base, points=points, normals=normals)
        record = package.mesh_from_prim(prim, ctx)
        return dataclasses.replace(record, material=base.material, binding=base.binding,
                                   subsets=base.subsets)  # fmt: skip
