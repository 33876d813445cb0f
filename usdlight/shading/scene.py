"""What a renderer draws: world-space triangles, materials, lights and a camera, as numpy.

Built from a stage's analysis by `usdlight.render.prepare.render_scene`; drawn by the exact
reference renderer and by the VTK previews alike, so every image of a stage starts from the
same numbers. Everything is float64, world space, stage units; meshes are indexed
triangles (`RenderMesh`). The model's types: nothing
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


@dataclass(frozen=True, slots=True, init=False)
class RenderMesh:
    """One mesh as indexed triangles: `triangles[t]` are three rows of `vertices`.

    Corner c of triangle t is at ``vertices[triangles[t, c]]`` with the normal
    ``vertex_normals[triangles[t, c]]``, in world space; the winding (counter-clockwise seen
    from the front) already accounts for `orientation` and a mirroring transform, and
    normals are as authored (flat or smooth as the asset says, or computed when none are
    authored), transformed by the inverse transpose and normalized.

    A vertex is a mesh point when every corner of the point has the same normal (vertex
    interpolated or computed normals), else a face-vertex corner: an indexed mesh holds
    each point once where an unrolled soup held it once per triangle corner (six times in a
    grid). `positions` and `normals` give the unrolled (m, 3, 3) arrays on demand (a new
    array each time); the constructor still takes them, positionally, as before
    (``RenderMesh(path, positions, normals, face_normals, face_centroids, material, face)``),
    and then every corner is a vertex of its own.
    """

    path: str
    vertices: FloatArray
    """(v, 3) float64 world-space points the triangles index."""
    vertex_normals: FloatArray
    """(v, 3) float64 unit normals of the vertices; zero rows where a normal is degenerate."""
    triangles: IntArray
    """(m, 3) int64 rows of `vertices`, counter-clockwise seen from the front."""
    face_normals: FloatArray
    """(m, 3) float64: the unit normal of the source polygon each triangle comes from
    (read-only zeros, holding no memory, in a scene prepared for no flat preview:
    `render_scene(faces=False)`)."""
    face_centroids: FloatArray
    """(m, 3) float64: the centroid of the source polygon (where flat shading evaluates;
    zeros as `face_normals`)."""
    material: IntArray
    """(m,) index into RenderScene.materials (GeomSubsets get their own)."""
    face: IntArray
    """(m,) the source polygon's index in the mesh."""
    texcoords: Mapping[str, MeshTexcoords]
    """Texture-coordinate primvars by name (`st`, ...): what a textured material reads."""
    texcoord_problems: Mapping[str, str]
    """Primvars that could not be expanded to the corners, with the reason."""

    def __init__(
        self,
        path: str,
        positions: FloatArray | None = None,
        normals: FloatArray | None = None,
        face_normals: FloatArray | None = None,
        face_centroids: FloatArray | None = None,
        material: IntArray | None = None,
        face: IntArray | None = None,
        texcoords: Mapping[str, MeshTexcoords] | None = None,
        texcoord_problems: Mapping[str, str] | None = None,
        *,
        vertices: FloatArray | None = None,
        vertex_normals: FloatArray | None = None,
        triangles: IntArray | None = None,
    ) -> None:
        """Either unrolled `positions` and `normals` ((m, 3, 3) each: every corner its own
        vertex; they win over the indexed arguments, as `dataclasses.replace` passes both),
        or `vertices`, `vertex_normals` and `triangles`."""
        if positions is not None:
            soup = np.asarray(positions)
            count = soup.shape[0]
            vertices = soup.reshape(-1, 3)
            triangles = np.arange(3 * count, dtype=np.int64).reshape(count, 3)
            vertex_normals = None if normals is None else np.asarray(normals).reshape(-1, 3)
        if vertices is None or vertex_normals is None or triangles is None:
            raise TypeError("RenderMesh needs positions and normals, or vertices, "
                            "vertex_normals and triangles")  # fmt: skip
        if face_normals is None or face_centroids is None or material is None or face is None:
            raise TypeError("RenderMesh needs face_normals, face_centroids, material and face")
        for name, value in (
            ("path", path),
            ("vertices", vertices),
            ("vertex_normals", vertex_normals),
            ("triangles", triangles),
            ("face_normals", face_normals),
            ("face_centroids", face_centroids),
            ("material", material),
            ("face", face),
            ("texcoords", {} if texcoords is None else texcoords),
            ("texcoord_problems", {} if texcoord_problems is None else texcoord_problems),
        ):
            object.__setattr__(self, name, value)

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def positions(self) -> FloatArray:
        """(m, 3, 3) float64 corner c of triangle t (a new, unrolled array)."""
        out: FloatArray = np.asarray(self.vertices)[self.triangles]
        return out

    @property
    def normals(self) -> FloatArray:
        """(m, 3, 3) float64 unit normal at corner c of triangle t (a new, unrolled array)."""
        out: FloatArray = np.asarray(self.vertex_normals)[self.triangles]
        return out

    def drawn_vertices(self) -> FloatArray:
        """(k, 3) the vertices some triangle uses (a point of no triangle is not drawn); the
        vertices themselves when every one is."""
        used = np.zeros(np.asarray(self.vertices).shape[0], dtype=np.bool_)
        used[np.asarray(self.triangles).reshape(-1)] = True
        if bool(used.all()):
            return np.asarray(self.vertices)  # every one: no copy
        out: FloatArray = np.asarray(self.vertices)[used]
        return out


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
        drawn = [m.drawn_vertices() for m in self.meshes if m.n_triangles]
        if not drawn:
            return np.zeros(3), np.zeros(3)
        lo = np.min([d.min(axis=0) for d in drawn], axis=0)
        hi = np.max([d.max(axis=0) for d in drawn], axis=0)
        return lo, hi
