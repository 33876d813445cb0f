"""The flat and Gouraud previews' colours: the shading model in float64 per polygon or corner.

``flat`` evaluates `usdlight.shading.model` once per source polygon, at its centroid with
its face normal; ``gouraud`` at every triangle corner with the authored normals. Normals are
flipped where the camera sees a triangle from behind (VTK's two-sided lighting), and
textured terms are looked up where the model is evaluated (`shading.texturing`). VTK then
only interpolates (or repeats) these colours.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from usdlight.render.preview.triangles import (
    Gathered,
    SpecularLobe,
    Triangles,
    View,
    gather,
    has_links,
    view_of,
)
from usdlight.scene.arrays import FloatArray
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
    "shade_points",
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
) -> FloatArray:
    """`shade` at `points`/`normals` (n, 3), `per_point` points per triangle (1: the source
    polygon's centroid, 3: the corners); textured terms looked up there through `cache`.
    `needs`: the parts of the model evaluated (None: `scene_needs` of `rs`)."""
    view = view_of(rs.camera)
    paths = None
    if has_links(rs.lights):
        paths = np.asarray(tris.paths, dtype=object)[np.repeat(tris.mesh, per_point)]
    weights = None
    if per_point == 3:
        weights = np.tile(np.eye(3), (tris.count, 1))
    evaluated = scene_needs(rs, lobe) if needs is None else needs
    arrays, texture_notes = material_arrays(
        materials,
        np.repeat(tris.material, per_point),
        tris.meshes,
        np.repeat(tris.mesh, per_point),
        np.repeat(tris.local, per_point),
        weights,
        cache,
        evaluated,
    )
    if notes is not None:
        notes.extend(texture_notes)
    return shade(
        points,
        normals,
        view.back if view.orthographic else view.eye,
        arrays,
        rs.lights,
        rs.ambient,
        specular=lobe,
        energy_normalized=energy_normalized,
        eye_is_direction=view.orthographic,
        mesh_paths=paths,
        needs=evaluated,
    )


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
    p = tris.positions
    geometric = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    sign = facing_sign(geometric, p[:, 0], view_of(rs.camera))
    normals = (tris.normals * sign[:, None, None]).reshape(-1, 3)
    colours = shade_points(
        rs, tris, materials, p.reshape(-1, 3), normals, 3, lobe, normalized, cache, notes, needs
    )
    return colours.reshape(-1, 3, 3)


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
