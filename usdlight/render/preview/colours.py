"""The flat and Gouraud previews' colours: the shading model in float64 per polygon or corner.

``flat`` evaluates `usdlight.shading.model` once per source polygon, at its centroid with
its face normal; ``gouraud`` at every triangle corner with the authored normals. Normals are
flipped where the camera sees a triangle from behind (VTK's two-sided lighting), and
textured terms are looked up where the model is evaluated (`shading.texturing`). VTK then
only interpolates (or repeats) these colours.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np

from usdlight.render.preview.triangles import (
    Gathered,
    Patch,
    SpecularLobe,
    Triangles,
    View,
    gather,
    has_links,
    patch,
    view_of,
)
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.shading.model import ShadingNeeds, scene_needs, shade
from usdlight.shading.scene import RenderScene, ShadingMaterial
from usdlight.shading.texturing import TextureCache, material_arrays

__all__ = [
    "cache_for",
    "facing_sign",
    "flat",
    "flat_colours",
    "gouraud",
    "gouraud_colours",
    "gouraud_patch",
    "shade_points",
    "triangle_facing",
]


def facing_sign(normals: FloatArray, points: FloatArray, view: View) -> FloatArray:
    """(n,) +1 where the plane with `normals` (n, 3) through `points` (n, 3) faces the eye,
    −1 where it is seen from behind (its normals are flipped there, as VTK does)."""
    if view.orthographic:
        side = normals @ view.back
    else:
        side = np.einsum("ij,ij->i", normals, view.eye[None, :] - points)
    return np.where(side < 0.0, -1.0, 1.0)


def shade_points(
    rs: RenderScene,
    tris: Triangles,
    materials: Sequence[ShadingMaterial],
    points: FloatArray,
    normals: FloatArray,
    per_point: int,
    lobe: SpecularLobe,
    energy_normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
    needs: ShadingNeeds | None = None,
    triangle: IntArray | None = None,
) -> FloatArray:
    """`shade` at `points`/`normals` (n, 3), `per_point` points per triangle (1: the source
    polygon's centroid, 3: the corners); textured terms looked up there through `cache`.
    `needs`: the parts of the model evaluated (None: `scene_needs` of `rs`). With
    `triangle` ((n,) a triangle of each point, `per_point` 1, no textures) the points are
    vertices shared by triangles that agree on their material and mesh."""
    view = view_of(rs.camera)
    of = np.repeat(np.arange(tris.count), per_point) if triangle is None else triangle
    linked = has_links(rs.lights)
    evaluated = scene_needs(rs, lobe) if needs is None else needs
    out = np.zeros((points.shape[0], 3))
    for lo in range(0, points.shape[0], SHADE_CHUNK):
        part = slice(lo, lo + SHADE_CHUNK)
        at = of[part]
        weights = None
        if per_point == 3:  # corner c of its triangle: the c-th unit weight
            weights = np.eye(3)[np.arange(lo, lo + at.shape[0]) % 3]
        arrays, texture_notes = material_arrays(
            materials,
            tris.material[at],
            tris.meshes,
            tris.mesh[at],
            tris.local[at],
            weights,
            cache,
            evaluated,
        )
        if notes is not None:
            notes.extend(texture_notes)
        out[part] = shade(
            points[part],
            normals[part],
            view.back if view.orthographic else view.eye,
            arrays,
            rs.lights,
            rs.ambient,
            specular=lobe,
            energy_normalized=energy_normalized,
            eye_is_direction=view.orthographic,
            mesh_paths=np.asarray(tris.paths, dtype=object)[tris.mesh[at]] if linked else None,
            needs=evaluated,
        )
    return out


SHADE_CHUNK: Final = 1 << 16
"""Points shaded at once: the model's temporaries (dozens of (n, 3) float64 arrays and the
material terms, ~650 bytes a point) stay near 40 MB (a million points at once held
hundreds of MB); every point is shaded alone, so the chunks change no value, and 65,536
points make each numpy call long enough that the loop costs nothing."""


FACING_CHUNK: Final = 1 << 20
"""Triangles whose facing is computed at once: the corner and cross-product temporaries of
a chunk stay near 100 MB however large the mesh."""


def triangle_facing(tris: Triangles, view: View) -> FloatArray:
    """(t,) +1 where the camera sees a triangle's front (its winding), −1 its back."""
    sign = np.zeros(tris.count)
    for lo in range(0, tris.count, FACING_CHUNK):
        t = tris.triangles[lo : lo + FACING_CHUNK]
        p0 = tris.vertices[t[:, 0]]
        geometric = np.cross(tris.vertices[t[:, 1]] - p0, tris.vertices[t[:, 2]] - p0)
        sign[lo : lo + FACING_CHUNK] = facing_sign(geometric, p0, view)
    return sign


def flat(
    rs: RenderScene,
    g: Gathered,
    lobe: SpecularLobe,
    normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    tris, materials, _ = g
    if tris.count == 0:
        return np.zeros((0, 3))
    sign = facing_sign(tris.face_normals, tris.face_centroids, view_of(rs.camera))
    normals = tris.face_normals * sign[:, None]
    return shade_points(
        rs, tris, materials, tris.face_centroids, normals, 1, lobe, normalized, cache, notes, needs
    )


def gouraud(
    rs: RenderScene,
    g: Gathered,
    lobe: SpecularLobe,
    normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    tris, materials, _ = g
    if tris.count == 0:
        return np.zeros((0, 3, 3))
    sign = triangle_facing(tris, view_of(rs.camera))
    normals = (tris.normals * sign[:, None, None]).reshape(-1, 3)
    colours = shade_points(
        rs,
        tris,
        materials,
        tris.positions.reshape(-1, 3),
        normals,
        3,
        lobe,
        normalized,
        cache,
        notes,
        needs,
    )
    return colours.reshape(-1, 3, 3)


def gouraud_patch(
    rs: RenderScene,
    g: Gathered,
    lobe: SpecularLobe,
    normalized: bool,
    cache: TextureCache | None = None,
    notes: list[str] | None = None,
    needs: ShadingNeeds | None = None,
) -> tuple[Patch, FloatArray]:
    """Every triangle for ``gouraud``, and the colour (n, 3) of each of its points.

    Indexed, one colour per vertex, when every triangle around a vertex gives it the same
    colour: the same material and the same side seen (the normal is flipped on back
    faces), and no texture (looked up per corner). Otherwise unrolled, `gouraud`'s colour
    per corner. Either way each corner gets exactly the colour `gouraud` gives it: the model
    of the same point, normal and material."""
    tris, materials, _ = g
    everything = np.arange(tris.count)
    textured = cache is not None and any(materials[i].textures for i in tris.used_materials)
    sign = triangle_facing(tris, view_of(rs.camera)) if tris.count else np.zeros(0)
    if not textured and tris.count:
        key = tris.material * 2 + (sign > 0.0)
        corner_key = np.repeat(key, 3)
        vertex_key = np.full(tris.vertices.shape[0], -1, dtype=np.int64)
        vertex_key[tris.triangles.reshape(-1)] = corner_key
        if bool(np.all(vertex_key[tris.triangles.reshape(-1)] == corner_key)):
            # a triangle of each vertex (the last to write it: any agrees)
            of = np.full(tris.vertices.shape[0], -1, dtype=np.int64)
            of[tris.triangles.reshape(-1)] = np.repeat(everything, 3)
            drawn = np.flatnonzero(of >= 0)
            normals = tris.vertex_normals[drawn] * sign[of[drawn]][:, None]
            colours = np.zeros((tris.vertices.shape[0], 3))
            colours[drawn] = shade_points(
                rs,
                tris,
                materials,
                tris.vertices[drawn],
                normals,
                1,
                lobe,
                normalized,
                None,
                notes,
                needs,
                triangle=of[drawn],
            )
            shared = patch(tris, everything)
            if shared.vertex.shape[0] == colours.shape[0]:
                return shared, colours
            return shared, colours[shared.vertex]
    corners = gouraud(rs, g, lobe, normalized, cache, notes, needs)
    return patch(tris, everything, unrolled=True), corners.reshape(-1, 3)


def cache_for(
    rs: RenderScene, textures: bool, given: TextureCache | None = None
) -> TextureCache | None:
    """The texture cache of one render: `given` (shared across renders) when it reads into
    the scene's rendering space, else a fresh one; None without textures."""
    if not (textures and rs.textured):
        return None
    if given is not None and given.rendering_space == rs.rendering_space:
        return given
    return TextureCache(rs.rendering_space)


def flat_colours(
    rs: RenderScene,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    textures: bool = True,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    """The flat-shaded colour of every triangle: its source polygon's, float64.

    The model at the polygon centroid with the polygon normal (flipped when the polygon is
    seen from behind), so all triangles of one polygon share one colour. A textured term is
    looked up once per polygon, at the mean of its corners' texture coordinates (the
    centroid's, for a planar polygon); `textures=False` uses the texture's mean. `needs`:
    the parts of the model evaluated (None: `scene_needs`; `ShadingNeeds.general` forces all).

    Returns
    -------
    colours : (t, 3) float64, the triangles of `rs.meshes` in order.
    """
    cache = cache_for(rs, textures)
    return flat(rs, gather(rs), specular, energy_normalized, cache, None, needs)


def gouraud_colours(
    rs: RenderScene,
    *,
    specular: SpecularLobe = "phong",
    energy_normalized: bool = True,
    textures: bool = True,
    needs: ShadingNeeds | None = None,
) -> FloatArray:
    """The model at every triangle corner, float64 (what ``gouraud`` interpolates).

    Normals are flipped on triangles the camera sees from behind. A textured term is looked
    up at each corner's texture coordinates (lighting per vertex with the vertex's `k_d`,
    `k_s`, `p`; the texture's detail between vertices is lost, as the highlight's is).
    `needs`: as `flat_colours`.

    Returns
    -------
    colours : (t, 3, 3) float64, corner c of triangle t.
    """
    cache = cache_for(rs, textures)
    return gouraud(rs, gather(rs), specular, energy_normalized, cache, None, needs)
