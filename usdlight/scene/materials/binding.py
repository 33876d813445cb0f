"""Meshes -> materials: which material each face gets, and the scene-level normalization.

`mesh_shading` resolves a mesh's bound material and its GeomSubsets (family `materialBind`,
face elements) into `MeshShading`, with the displayColor / grey `fallback` for faces no usable
material covers (`display_color_material`). `normalize_scene_materials` normalizes every
Material of a scene once (its textures read once per file and colour space, its primvar and
texture-coordinate lookups over the meshes bound to it) and resolves every mesh:
`SceneMaterials`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usdlight.findings import Location
from usdlight.scene.materials.records import (
    ColorConverter,
    MaterialEnv,
    MaterialNormalization,
    NormalizedMaterial,
    TextureReader,
    TextureSample,
)
from usdlight.scene.materials.schema import DEFAULT_DIFFUSE
from usdlight.scene.materials.surfaces import fallback_material, normalize_material
from usdlight.scene.materials.texcoords import corner_texcoords
from usdlight.scene.materials.values import RGB, clamp
from usdlight.scene.model import BindingRecord, MeshRecord, PrimvarMean, Scene

EMPTY_ARC_MESSAGE = "Cannot determine file format"
"""How Sdf words an arc to a file this USD has no format plugin for (composed as empty)."""


@dataclass(frozen=True, slots=True)
class SubsetShading:
    path: str
    family: str
    binding: BindingRecord | None
    material: str | None
    """The bound material used for the subset's faces (None: not bound or unresolved)."""
    faces: int
    counts: bool
    """Whether the subset is honoured by renderers (family `materialBind`, face elements)."""


@dataclass(frozen=True, slots=True)
class MeshShading:
    """Which material each part of a mesh gets, and the fallback it needs, if any."""

    mesh: MeshRecord
    binding: BindingRecord | None
    material: str | None
    """The `meshes[].material` of docs/contract.md: the usable bound material, or None."""
    bound_material: str | None
    """The bound Material (usable or not), None when nothing resolves."""
    subsets: tuple[SubsetShading, ...]
    uncovered_faces: int
    """Faces that get neither the mesh's usable material nor a subset's."""
    fallback: NormalizedMaterial | None
    """The displayColor / default entry (path = the mesh's path) for uncovered faces."""
    explained: Mapping[str, str] = field(default_factory=dict)
    """Mesh or subset path -> the prim of an arc this USD composes as empty (an unreadable
    `.mtlx` document, STG004) that its unresolved binding points into: not a MAT208."""

    @property
    def path(self) -> str:
        return self.mesh.path

    def location(self, prop: str | None = None) -> Location:
        return self.mesh.location(prop)


def display_color_material(mesh: MeshRecord, to_rendering: ColorConverter) -> NormalizedMaterial:
    """docs/model.md §4: `k_d = displayColor` (constant or mean), else the `DEFAULT_DIFFUSE`
    grey; opacity likewise from displayOpacity."""
    notes: list[str] = []
    dc = mesh.primvar_means.get("displayColor")
    opacity = 1.0
    do = mesh.primvar_means.get("displayOpacity")
    if do is not None and do.count > 0 and do.mean:
        opacity = clamp(do.mean[0], 0.0, 1.0)
        if do.count > 1:
            notes.append(f"displayOpacity: the mean of {do.count} values")
    if dc is not None and dc.count > 0 and len(dc.mean) >= 3:
        rgb = to_rendering((dc.mean[0], dc.mean[1], dc.mean[2]), "lin_rec709_scene")
        kd: RGB = (clamp(rgb[0], 0.0, 1.0), clamp(rgb[1], 0.0, 1.0), clamp(rgb[2], 0.0, 1.0))
        if dc.count > 1:
            notes.append(f"displayColor: the mean of {dc.count} values")
        return fallback_material(mesh.path, "displayColor", kd, opacity, notes)
    grey: RGB = (DEFAULT_DIFFUSE, DEFAULT_DIFFUSE, DEFAULT_DIFFUSE)
    return fallback_material(mesh.path, "fallback", grey, opacity, notes)


def _subset_face_mask(mesh: MeshRecord, subset_indices: Any) -> np.ndarray:
    """A bool per face of `mesh`: is it among the subset's in-range indices."""
    indices = np.asarray(subset_indices, dtype=np.int64).ravel()
    mask = np.zeros(mesh.n_faces, dtype=bool)
    mask[indices[(indices >= 0) & (indices < mesh.n_faces)]] = True
    return mask


def _explained(
    parts: Sequence[tuple[str, BindingRecord | None]], empty_arcs: Sequence[str]
) -> dict[str, str]:
    out: dict[str, str] = {}
    for prim, binding in parts:
        target = binding.target if binding is not None and binding.material is None else None
        for arc in empty_arcs if target else ():
            if target == arc or (target or "").startswith(arc.rstrip("/") + "/"):
                out[prim] = arc
    return out


def mesh_shading(
    mesh: MeshRecord,
    materials: Mapping[str, MaterialNormalization],
    to_rendering: ColorConverter,
    empty_arcs: Sequence[str] = (),
) -> MeshShading:
    """Resolve which material each face of `mesh` gets (docs/contract.md `meshes[].material`).

    `empty_arcs` are prims whose referenced file this USD cannot read (STG004): a binding
    into one of them is `explained`, not unresolved."""

    def usable(path: str | None) -> str | None:
        norm = materials.get(path) if path else None
        return path if norm is not None and norm.usable else None

    bound = mesh.binding.material if mesh.binding else None
    own = usable(bound)
    subsets: list[SubsetShading] = []
    covered = np.zeros(mesh.n_faces, dtype=bool)
    for s in mesh.subsets:
        honoured = s.family == "materialBind" and s.element_type == "face"
        faces = _subset_face_mask(mesh, s.indices) if honoured else np.zeros(0, dtype=bool)
        if honoured and usable(s.material) is not None:
            covered |= faces
        n_faces = int(np.count_nonzero(faces))
        subsets.append(SubsetShading(s.path, s.family, s.binding, s.material, n_faces, honoured))
    uncovered = 0 if own is not None else mesh.n_faces - int(np.count_nonzero(covered))
    fallback = display_color_material(mesh, to_rendering) if uncovered > 0 else None
    return MeshShading(
        mesh=mesh,
        binding=mesh.binding,
        material=own,
        bound_material=bound,
        subsets=tuple(subsets),
        uncovered_faces=uncovered,
        fallback=fallback,
        explained=_explained(
            [(mesh.path, mesh.binding)] + [(s.path, s.binding) for s in mesh.subsets], empty_arcs
        ),
    )


@dataclass(frozen=True, slots=True)
class SceneMaterials:
    """Every material of a scene normalized, and every mesh's resolved shading."""

    materials: Mapping[str, MaterialNormalization]
    meshes: tuple[MeshShading, ...]

    def listed(self) -> list[NormalizedMaterial]:
        """docs/contract.md's `materials`: every material bound to a mesh or subset, and the
        fallback entries, sorted by path."""
        bound: set[str] = set()
        out: list[NormalizedMaterial] = []
        for m in self.meshes:
            if m.bound_material:
                bound.add(m.bound_material)
            bound.update(s.material for s in m.subsets if s.material)
            if m.fallback is not None:
                out.append(m.fallback)
        out.extend(self.materials[p].material for p in bound if p in self.materials)
        return sorted(out, key=lambda n: n.path)


def _merge_means(means: Sequence[PrimvarMean]) -> PrimvarMean | None:
    usable = [m for m in means if m.count > 0 and m.mean]
    if not usable:
        return None
    width = min(len(m.mean) for m in usable)
    total = sum(m.count for m in usable)
    mean = tuple(sum(m.mean[i] * m.count for m in usable) / total for i in range(width))
    return PrimvarMean(name=usable[0].name, mean=mean, count=total)


def normalize_scene_materials(
    scene: Scene,
    read_texture: TextureReader,
    to_rendering: ColorConverter,
    rendering_space: str,
) -> SceneMaterials:
    """Normalize every Material of `scene` and resolve every mesh's material."""
    users: dict[str, list[MeshRecord]] = {}
    for mesh in scene.meshes:
        targets = {mesh.material, *(s.material for s in mesh.subsets)}
        for path in targets:
            if path:
                users.setdefault(path, []).append(mesh)
    cache: dict[tuple[str, str], TextureSample | str] = {}

    def cached_read(path: str, space: str) -> TextureSample | str:
        key = (path, space)
        if key not in cache:
            cache[key] = read_texture(path, space)
        return cache[key]

    materials: dict[str, MaterialNormalization] = {}
    for raw in sorted(scene.materials, key=lambda m: m.path):
        bound_meshes = users.get(raw.path, [])

        def lookup(name: str, meshes: list[MeshRecord] = bound_meshes) -> PrimvarMean | None:
            return _merge_means([m.primvar_means[name] for m in meshes if name in m.primvar_means])

        def texcoords(name: str, meshes: list[MeshRecord] = bound_meshes) -> list[Any]:
            out = []
            for m in meshes:
                uv = corner_texcoords(m, m.texcoords[name]) if name in m.texcoords else None
                if uv is not None:
                    out.append((uv, m.face_vertex_counts))
            return out

        env = MaterialEnv(cached_read, to_rendering, rendering_space, lookup, texcoords)
        materials[raw.path] = normalize_material(raw, env)
    empty_arcs = sorted(
        {
            d.prim
            for d in scene.stage.diagnostics
            if d.kind == "composition" and d.prim and EMPTY_ARC_MESSAGE in d.message
        }
    )
    meshes = tuple(
        mesh_shading(m, materials, to_rendering, empty_arcs)
        for m in sorted(scene.meshes, key=lambda m: m.path)
    )
    return SceneMaterials(materials=materials, meshes=meshes)
