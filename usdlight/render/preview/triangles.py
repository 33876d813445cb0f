"""What the previews draw: every triangle of a RenderScene concatenated, the view, the lights.

The numbers every preview route shares, pure numpy: `gather` concatenates the meshes'
indexed triangles (and gives a triangle whose material index is out of range the §4 fallback
material), `view_of` reads the camera, `drawable_lights` keeps the lights that can light
something exactly as `usdlight.shading.model` drops the others, and `groups` splits the
triangles into one VTK actor's worth each (a material, and a mesh where light links or
textures differ per mesh) and `patch` gives one such group's vertices and triangles.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.lights import NormalizedLight
from usdlight.scene.materials import DEFAULT_DIFFUSE
from usdlight.shading.model import Specular, light_form, specular_normalization
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial
from usdlight.tolerances import NORMAL_MIN_LENGTH
from usdlight.vectors import unit_vector

__all__ = [
    "FALLBACK_KD",
    "KIND_DIRECTIONAL",
    "KIND_POINT",
    "KIND_SPOT",
    "NO_CUT",
    "DrawnLight",
    "Gathered",
    "Patch",
    "SpecularLobe",
    "Triangles",
    "View",
    "base_colour",
    "drawable_lights",
    "energy_factor",
    "finite",
    "gather",
    "groups",
    "has_links",
    "patch",
    "view_of",
]

SpecularLobe = Specular
"""The lobe: "phong" ``max(0, R·e)^p`` or "blinn" ``max(0, n·h)^p_blinn``."""

FALLBACK_KD: Final = DEFAULT_DIFFUSE
"""docs/model.md §4: the k_d (and k_a) of a triangle whose material index is out of range:
the fallback grey of every material that cannot be read (`scene.materials.DEFAULT_DIFFUSE`)."""

KIND_DIRECTIONAL, KIND_POINT, KIND_SPOT = 0, 1, 2
"""`DrawnLight.kind`, as the fragment shader's light table stores it (`shading.model.FORMS`'
order, which `drawable_lights` sorts by)."""
NO_CUT: Final = -2.0
"""cos θ_max stand-in for "no cone cut" (a spot of 180° or more)."""


@dataclass(frozen=True, slots=True)
class Triangles:
    """Every drawn triangle of the scene, concatenated, indexed as the meshes are."""

    vertices: FloatArray
    """(v, 3) float64 the meshes' vertices, one after another."""
    vertex_normals: FloatArray
    """(v, 3) float64 their normals as authored."""
    triangles: IntArray
    """(t, 3) int64 rows of `vertices`."""
    face_normals: FloatArray
    """(t, 3) float64 source-polygon normals."""
    face_centroids: FloatArray
    """(t, 3) float64 source-polygon centroids."""
    material: IntArray
    """(t,) int64 index into the materials used for drawing."""
    mesh: IntArray
    """(t,) int64 index into `paths`."""
    paths: tuple[str, ...]
    """Prim path of each mesh (for light linking)."""
    meshes: tuple[RenderMesh, ...] = ()
    """The drawn meshes (`mesh` indexes them): their texture coordinates."""
    local: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    """(t,) int64 each triangle's index within its mesh."""
    used_materials: tuple[int, ...] = ()
    """The indices `material` holds, ascending (each once)."""
    every_vertex_drawn: bool = True
    """Whether every vertex is used by some triangle (`drawn` is then all True)."""

    @property
    def count(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def positions(self) -> FloatArray:
        """(t, 3, 3) float64 the corners, unrolled (a new array)."""
        out: FloatArray = self.vertices[self.triangles]
        return out

    @property
    def normals(self) -> FloatArray:
        """(t, 3, 3) float64 the corner normals, unrolled (a new array)."""
        out: FloatArray = self.vertex_normals[self.triangles]
        return out

    def drawn(self) -> BoolArray:
        """(v,) whether some triangle uses each vertex."""
        if self.every_vertex_drawn:
            return np.ones(self.vertices.shape[0], dtype=np.bool_)
        used = np.zeros(self.vertices.shape[0], dtype=np.bool_)
        used[self.triangles.reshape(-1)] = True
        return used


@dataclass(frozen=True, slots=True)
class Patch:
    """The geometry of one VTK actor: `vertex` (n,) rows of `Triangles.vertices` (its
    points, in order) and `triangles` (k, 3) rows of `vertex`."""

    vertex: IntArray
    triangles: IntArray

    @property
    def unrolled(self) -> bool:
        """Every corner its own point (three points per triangle, in order)."""
        return bool(self.vertex.shape[0] == 3 * self.triangles.shape[0])


def patch(tris: Triangles, sel: IntArray, unrolled: bool = False) -> Patch:
    """The triangles `sel` of `tris` as one actor draws them: indexed (each vertex they use
    once, in ascending order) or `unrolled` (three points per triangle: what a per-triangle
    ``flat`` varying and per-corner values need).

    Only the vertices some triangle uses: VTK's float32 vertex buffer shifts and scales the
    points by their range (`vtkOpenGLVertexBufferObject`'s automatic shift-scale), so an
    unused point would change the drawn coordinates (the unrolled triangles had none)."""
    count = sel.shape[0]
    if unrolled:
        corners = tris.triangles[sel].reshape(-1)
        return Patch(corners, np.arange(3 * count, dtype=np.int64).reshape(count, 3))
    if count == tris.count and bool(np.all(np.bincount(sel, minlength=count) == 1)):
        # every triangle (in any order): the used vertices by a mask, not a sort
        in_order = bool(np.all(sel == np.arange(count)))
        chosen = tris.triangles if in_order else tris.triangles[sel]
        used = tris.drawn()
        if bool(used.all()):
            return Patch(np.arange(tris.vertices.shape[0], dtype=np.int64), chosen)
        renumber = np.cumsum(used) - 1
        return Patch(np.flatnonzero(used), renumber[chosen])
    vertex, inverse = np.unique(tris.triangles[sel], return_inverse=True)
    return Patch(vertex, inverse.reshape(count, 3).astype(np.int64, copy=False))


@dataclass(frozen=True, slots=True)
class View:
    eye: FloatArray
    """(3,) the camera position."""
    back: FloatArray
    """(3,) unit vector from the focal point towards the camera (−view direction)."""
    orthographic: bool


@dataclass(frozen=True, slots=True)
class DrawnLight:
    """A light as the shaders need it; only lights that can light something."""

    source: NormalizedLight
    kind: int
    position: FloatArray
    """(3,) world space (zeros for a directional light)."""
    direction: FloatArray
    """(3,) unit, the way the light travels (zeros for a point light)."""
    cos_max: float
    """cos θ_max of a spot, `NO_CUT` for no cut."""
    exponent: float
    """Spot exponent (0: no factor)."""
    d2_offset: float
    d2_min: float


Gathered = tuple[Triangles, tuple[ShadingMaterial, ...], list[str]]
"""Triangles, the materials they index (fallback appended) and notes."""


def gather(rs: RenderScene) -> Gathered:
    """Concatenate the meshes; materials out of range get the §4 fallback material.

    One mesh is used as it is (no copy); several are concatenated once."""
    notes: list[str] = []
    materials = tuple(rs.materials)
    meshes = [m for m in rs.meshes if m.n_triangles > 0]
    if not meshes:
        z = np.zeros((0, 3))
        zi = np.zeros(0, np.int64)
        z3i = np.zeros((0, 3), np.int64)
        return Triangles(z, z.copy(), z3i, z.copy(), z.copy(), zi, zi.copy(), ()), materials, notes
    material = _joined([np.asarray(m.material, dtype=np.int64) for m in meshes])
    bad = (material < 0) | (material >= len(materials))
    if bad.any():
        fallback = ShadingMaterial(
            name="<fallback>",
            ka=(FALLBACK_KD,) * 3,
            kd=(FALLBACK_KD,) * 3,
            ks=(0.0, 0.0, 0.0),
            p=0.0,
            p_blinn=0.0,
        )
        material = np.where(bad, len(materials), material)
        materials = (*materials, fallback)
        notes.append(
            f"{int(bad.sum())} triangles have a material index outside the scene's "
            f"{len(rs.materials)} materials: drawn with k_d = {FALLBACK_KD}"
        )
    first = np.zeros(len(meshes), dtype=np.int64)  # each mesh's first vertex row
    first[1:] = np.cumsum([np.asarray(m.vertices).shape[0] for m in meshes])[:-1]
    triangles = _joined(
        [np.asarray(m.triangles, np.int64) + f for m, f in zip(meshes, first, strict=True)]
    )
    vertices = _joined([np.asarray(m.vertices, np.float64) for m in meshes])
    drawn = np.zeros(vertices.shape[0], dtype=np.bool_)
    drawn[triangles.reshape(-1)] = True
    # a count per material index, not np.unique's sort or hash of every triangle's
    used = np.flatnonzero(np.bincount(material, minlength=len(materials)))
    tris = Triangles(
        vertices=vertices,
        vertex_normals=_joined([np.asarray(m.vertex_normals, np.float64) for m in meshes]),
        triangles=triangles,
        face_normals=_joined([np.asarray(m.face_normals, np.float64) for m in meshes]),
        face_centroids=_joined([np.asarray(m.face_centroids, np.float64) for m in meshes]),
        material=material,
        mesh=np.repeat(np.arange(len(meshes), dtype=np.int64), [m.n_triangles for m in meshes]),
        paths=tuple(m.path for m in meshes),
        meshes=tuple(meshes),
        local=_joined([np.arange(m.n_triangles, dtype=np.int64) for m in meshes]),
        used_materials=tuple(int(i) for i in used),
        every_vertex_drawn=bool(drawn.all()),
    )
    return tris, materials, notes


def _joined(parts: list[npt.NDArray[Any]]) -> npt.NDArray[Any]:
    """The parts one after another: the one part itself (no copy) when there is one."""
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def view_of(camera: Camera) -> View:
    """The camera as the previews read it: eye, unit −view direction, projection."""
    eye = np.asarray(camera.position, dtype=np.float64)
    back = unit_vector(eye - np.asarray(camera.focal_point, dtype=np.float64))
    if back is None:
        back = np.array([0.0, 0.0, 1.0])
    return View(eye=eye, back=back, orthographic=bool(camera.orthographic))


def _axis(v: Sequence[float] | None) -> FloatArray | None:
    """A light's unit axis, None when it has none (the model's `NORMAL_MIN_LENGTH`)."""
    return None if v is None else unit_vector(v, NORMAL_MIN_LENGTH)


def finite(x: float | None, default: float = 0.0) -> float:
    """`x` as a float, `default` when it is None or not finite."""
    return float(x) if x is not None and math.isfinite(x) else default


def drawable_lights(lights: Sequence[NormalizedLight]) -> list[DrawnLight]:
    """The lights that can light something, as `shading.model` reads them, ordered by form.

    Dropped where `shading.model.light_form` is None (form ``none``, black, a directional
    light without direction, a point/spot without a finite position, a spot with cone <= 0
    or without axis). Directional lights first, then point lights, then spots, each in the
    scene's order: the specialised shader loops over each form's rows of the light table
    (`glsl.fragment_lighting`)."""
    out: list[DrawnLight] = []
    zero = np.zeros(3)
    for light in lights:
        form = light_form(light)
        if form is None:
            continue
        axis = _axis(light.direction)
        direction = zero if axis is None else axis  # a directional light or spot has one
        if form == "directional":
            out.append(DrawnLight(light, KIND_DIRECTIONAL, zero, direction, NO_CUT, 0.0, 0.0, 0.0))
            continue
        pos = np.asarray(light.position, dtype=np.float64).reshape(3)
        fo = light.falloff
        offset = finite(fo.d2_offset) if fo is not None else 0.0
        floor = finite(fo.d2_min) if fo is not None else 0.0
        if form == "point":
            out.append(DrawnLight(light, KIND_POINT, pos, zero, NO_CUT, 0.0, offset, floor))
            continue
        cone = finite(light.cone_angle_deg, 180.0)
        cos_max = math.cos(math.radians(cone)) if cone < 180.0 else NO_CUT
        exponent = max(finite(light.falloff_exponent), 0.0)
        out.append(DrawnLight(light, KIND_SPOT, pos, direction, cos_max, exponent, offset, floor))
    return sorted(out, key=lambda lt: lt.kind)


def energy_factor(material: ShadingMaterial, lobe: SpecularLobe, normalized: bool) -> float:
    if not normalized:
        return 1.0
    exponent = material.p_blinn if lobe == "blinn" else material.p
    return float(specular_normalization(exponent, lobe))


def base_colour(material: ShadingMaterial, ambient: Sequence[float]) -> FloatArray:
    """emission + c_a k_a, (3,) float64."""
    emission = np.asarray(material.emission, float)
    out: FloatArray = emission + np.asarray(ambient, float) * np.asarray(material.ka, float)
    return out


def has_links(lights: Sequence[NormalizedLight]) -> bool:
    return any(light.light_link is not None for light in lights)


def groups(tris: Triangles, by_mesh: bool) -> Iterator[tuple[int, int, IntArray]]:
    """(material, mesh or −1, triangle indices), in ascending order of the key and, within
    one group, of the triangles (one stable sort, not one pass over every triangle per
    group: a scene of 1,000 materials has 1,000 groups)."""
    key = tris.material * (len(tris.paths) + 1) + (tris.mesh if by_mesh else 0)
    if key.size == 0:
        return
    if bool(np.all(key == key[0])):
        yield int(tris.material[0]), int(tris.mesh[0]) if by_mesh else -1, np.arange(key.size)
        return
    order = np.argsort(key, kind="stable")
    bounds = np.flatnonzero(np.diff(key[order])) + 1
    for sel in np.split(order, bounds):
        yield int(tris.material[sel[0]]), int(tris.mesh[sel[0]]) if by_mesh else -1, sel
