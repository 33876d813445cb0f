"""What the previews draw: every triangle of a RenderScene concatenated, the view, the lights.

The numbers every preview route shares, pure numpy: `gather` concatenates the meshes'
triangles (and gives a triangle whose material index is out of range the §4 fallback
material), `view_of` reads the camera, `drawable_lights` keeps the lights that can light
something exactly as `usdlight.shading.model` drops the others, and `groups` splits the
triangles into one VTK actor's worth each (a material, and a mesh where light links or
textures differ per mesh).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from usdlight.scene.arrays import FloatArray, IntArray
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
    """Every drawn triangle of the scene, concatenated."""

    positions: FloatArray
    """(t, 3, 3) float64."""
    normals: FloatArray
    """(t, 3, 3) float64 corner normals as authored."""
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

    @property
    def count(self) -> int:
        return int(self.positions.shape[0])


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
    """Concatenate the meshes; materials out of range get the §4 fallback material."""
    notes: list[str] = []
    materials = tuple(rs.materials)
    meshes = [m for m in rs.meshes if m.n_triangles > 0]
    if not meshes:
        z3 = np.zeros((0, 3, 3))
        z = np.zeros((0, 3))
        zi = np.zeros(0, np.int64)
        return Triangles(z3, z3.copy(), z, z.copy(), zi, zi.copy(), ()), materials, notes
    material = np.concatenate([np.asarray(m.material, dtype=np.int64) for m in meshes])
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
    tris = Triangles(
        positions=np.concatenate([np.asarray(m.positions, np.float64) for m in meshes]),
        normals=np.concatenate([np.asarray(m.normals, np.float64) for m in meshes]),
        face_normals=np.concatenate([np.asarray(m.face_normals, np.float64) for m in meshes]),
        face_centroids=np.concatenate([np.asarray(m.face_centroids, np.float64) for m in meshes]),
        material=material,
        mesh=np.concatenate([np.full(m.n_triangles, i, np.int64) for i, m in enumerate(meshes)]),
        paths=tuple(m.path for m in meshes),
        meshes=tuple(meshes),
        local=np.concatenate([np.arange(m.n_triangles, dtype=np.int64) for m in meshes]),
    )
    return tris, materials, notes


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
    """(material, mesh or −1, triangle indices), in ascending order."""
    key = tris.material * (len(tris.paths) + 1) + (tris.mesh if by_mesh else 0)
    for k in np.unique(key):
        sel = np.flatnonzero(key == k)
        yield int(tris.material[sel[0]]), int(tris.mesh[sel[0]]) if by_mesh else -1, sel
