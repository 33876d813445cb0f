"""What a renderer draws: world-space triangles, materials, lights and a camera, as numpy.

Built from a stage's analysis by `usdlight.render.prepare.render_scene`; drawn by the exact
reference renderer and by the VTK previews alike, so every image of a stage starts from the
same numbers. Everything is float64, world space, stage units. The model's types: nothing
here knows a renderer.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from usdlight.color import DEFAULT_RENDERING_SPACE
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.lights import NormalizedLight
from usdlight.scene.texture_map import TermTexture

RGB = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class ShadingMaterial:
    """The lecture's material: `k_a, k_d, k_s` (RGB), Phong and Blinn exponents, emission.

    Why a type of its own, beside `usdlight.scene.materials.NormalizedMaterial` (which
    carries the same terms): that one is `normalize`'s record of a stage's material (its
    source and workflow, shader ids, opacity mode, the textures it read, the approximations
    made), serialized in the `usdlight.scene/1` document; this one is only what drawing
    reads (the terms, opacity and the per-pixel texture lookups), under a name. Render
    preparation builds one from each normalized material a mesh uses
    (`render.prepare.shading_material`); the preview's out-of-range fallback, the tests and
    the benchmarks build them without any stage. The renderers read this type alone, so
    normalize's record can change without touching them."""

    name: str
    ka: RGB
    kd: RGB
    ks: RGB
    p: float
    p_blinn: float
    emission: RGB = (0.0, 0.0, 0.0)
    opacity: float = 1.0
    textures: tuple[TermTexture, ...] = ()
    """Terms (`kd`, `ks`, `roughness`) fed by a texture: the previews and the reference look
    them up per pixel; `kd`, `ks`, `p`, `p_blinn` above are the texture's mean (what a mesh
    without the texture coordinates, and `normalize`, use)."""


@dataclass(frozen=True, slots=True)
class MeshTexcoords:
    """One texture-coordinate primvar of a RenderMesh, expanded to the triangles."""

    corners: FloatArray
    """(m, 3, 2) float64: the primvar at corner c of triangle t (any authored
    interpolation, indexed or not, expanded the way normals are)."""
    centroids: FloatArray
    """(m, 2) float64: the mean over the source polygon's corners (where flat shading
    looks a texture up, with the polygon's centroid)."""


@dataclass(frozen=True, slots=True)
class RenderMesh:
    """One mesh as unrolled triangles: three corners each, nothing shared.

    `positions[t, c]` and `normals[t, c]` are corner c of triangle t in world space; the
    winding (counter-clockwise seen from the front) already accounts for `orientation` and a
    mirroring transform, and normals are as authored (flat or smooth as the asset says, or
    computed when none are authored), transformed by the inverse transpose and normalized.
    """

    path: str
    positions: FloatArray
    """(m, 3, 3) float64."""
    normals: FloatArray
    """(m, 3, 3) float64 unit normals; zero rows where a normal is degenerate."""
    face_normals: FloatArray
    """(m, 3) float64: the unit normal of the source polygon each triangle comes from."""
    face_centroids: FloatArray
    """(m, 3) float64: the centroid of the source polygon (where flat shading evaluates)."""
    material: IntArray
    """(m,) index into RenderScene.materials (GeomSubsets get their own)."""
    face: IntArray
    """(m,) the source polygon's index in the mesh."""
    texcoords: Mapping[str, MeshTexcoords] = field(default_factory=dict)
    """Texture-coordinate primvars by name (`st`, ...): what a textured material reads."""
    texcoord_problems: Mapping[str, str] = field(default_factory=dict)
    """Primvars that could not be expanded to the corners, with the reason."""

    @property
    def n_triangles(self) -> int:
        return int(self.positions.shape[0])


@dataclass(frozen=True, slots=True)
class Camera:
    """A pinhole (or orthographic) camera in world space, VTK's conventions.

    `view_up` and the direction from `position` to `focal_point` are orthogonal unit-free
    vectors; `view_angle_deg` is the *vertical* field of view (VTK's ViewAngle) of the image
    after the aperture was conformed to its aspect; `window_center` is VTK's WindowCenter
    (aperture offsets, in units of half the window)."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]
    view_angle_deg: float
    near: float
    far: float
    window_center: tuple[float, float] = (0.0, 0.0)
    orthographic: bool = False
    parallel_scale: float = 1.0
    """Half the image height in world units (orthographic only)."""
    source: str = "auto"
    """The UsdGeomCamera's path, or "auto" for a framing of the scene bounds."""


@dataclass(frozen=True, slots=True)
class RenderScene:
    stage: str
    meshes: tuple[RenderMesh, ...]
    materials: tuple[ShadingMaterial, ...]
    lights: tuple[NormalizedLight, ...]
    ambient: RGB
    camera: Camera
    width: int
    height: int
    excluded: tuple[str, ...] = field(default_factory=tuple)
    """Meshes left out, each with the reason (NaN points, no faces, ...)."""
    rendering_space: str = DEFAULT_RENDERING_SPACE
    """The colour space textures are linearized into (the stage's `colorSpace`, else linear
    Rec.709), as `normalize` does for their means."""

    @property
    def textured(self) -> bool:
        """Whether any material has a term fed by a texture."""
        return any(m.textures for m in self.materials)

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """(lo, hi) corners of every drawn triangle's box; zeros for an empty scene."""
        if not self.meshes:
            return np.zeros(3), np.zeros(3)
        lo = np.min([m.positions.reshape(-1, 3).min(axis=0) for m in self.meshes if m.n_triangles]
                    or [np.zeros(3)], axis=0)  # fmt: skip
        hi = np.max([m.positions.reshape(-1, 3).max(axis=0) for m in self.meshes if m.n_triangles]
                    or [np.zeros(3)], axis=0)  # fmt: skip
        return lo, hi
