"""Where a material's textures land on its meshes: texture coordinates and UDIM tiles.

Pure numpy over the bound meshes' records: a texture-coordinate primvar as one (u, v) per
face corner, a UsdTransform2d applied to it, and which UDIM tiles those coordinates reach
(the UV area on each, for weighting a `<UDIM>` texture's mean, and the tiles with no file,
MAT212).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from usdlight.scene.model import MeshRecord, PrimvarData
from usdlight.scene.texture_map import TextureLookup

UDIM_COLUMNS = 10
"""A UDIM row holds 10 tiles (1001-1010): u in [0, 10)."""


def corner_texcoords(mesh: MeshRecord, data: PrimvarData) -> np.ndarray[Any, Any] | None:
    """A texture-coordinate primvar as one (u, v) per face corner (float64), whatever its
    interpolation and indexing; None when its size does not fit the mesh's topology."""
    values = np.asarray(data.values, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] != 2:
        return None
    if data.indices is not None:
        idx = np.asarray(data.indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= len(values)):
            return None
        values = values[idx]
    n_corners = int(mesh.face_vertex_indices.shape[0])
    kind = data.interpolation
    if kind == "faceVarying" and len(values) == n_corners:
        return values
    if kind in ("vertex", "varying") and len(values) == mesh.n_points:
        fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
        if fvi.size and (fvi.min() < 0 or fvi.max() >= len(values)):
            return None
        return values[fvi]
    if kind == "uniform" and len(values) == mesh.n_faces:
        return np.repeat(values, np.asarray(mesh.face_vertex_counts, dtype=np.int64), axis=0)
    if kind == "constant" and len(values) >= 1:
        return np.broadcast_to(values[0], (n_corners, 2))
    return None


def placed(uv: np.ndarray[Any, Any], lookup: TextureLookup) -> np.ndarray[Any, Any]:
    """UsdTransform2d applied to texture coordinates: st' = R(rotation) · (S · st) + T."""
    identity = (lookup.scale_st, lookup.rotation_deg, lookup.translation_st)
    if identity == ((1.0, 1.0), 0.0, (0.0, 0.0)):
        return uv
    angle = math.radians(lookup.rotation_deg)
    c, s = math.cos(angle), math.sin(angle)
    su = uv[:, 0] * lookup.scale_st[0]
    sv = uv[:, 1] * lookup.scale_st[1]
    return np.stack(
        (c * su - s * sv + lookup.translation_st[0], s * su + c * sv + lookup.translation_st[1]),
        axis=1,
    )


def udim_tile_areas(
    meshes: Sequence[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]],
) -> dict[int, float]:
    """UV area per UDIM tile over every face of `meshes` ((corner uv, faceVertexCounts) each):
    each face's shoelace area in UV goes wholly to the tile of its corners' centroid (a face
    straddling a tile edge is not split)."""
    totals: dict[int, float] = {}
    for uv, counts_in in meshes:
        counts = np.asarray(counts_in, dtype=np.int64)
        if int(counts.sum()) != len(uv) or not len(uv) or (counts < 0).any():
            continue
        keep = counts > 0
        counts = counts[keep]
        starts = np.cumsum(counts) - counts
        nxt = np.arange(1, len(uv) + 1)
        nxt[starts + counts - 1] = starts
        cross = uv[:, 0] * uv[nxt, 1] - uv[nxt, 0] * uv[:, 1]
        area = 0.5 * np.abs(np.add.reduceat(cross, starts))
        centre = np.add.reduceat(uv, starts, axis=0) / counts[:, None]
        ok = (
            np.isfinite(area)
            & (centre[:, 0] >= 0.0)
            & (centre[:, 0] < UDIM_COLUMNS)
            & (centre[:, 1] >= 0.0)
        )
        cells = np.floor(centre[ok]).astype(np.int64)
        ids = 1001 + cells[:, 0] + UDIM_COLUMNS * cells[:, 1]
        found, inverse = np.unique(ids, return_inverse=True)
        sums = np.bincount(inverse, weights=area[ok], minlength=len(found))
        for tile, value in zip(found.tolist(), sums.tolist(), strict=True):
            totals[tile] = totals.get(tile, 0.0) + value
    return totals


def missing_tiles(
    tiles: Sequence[tuple[int, str]], texcoords: Sequence[np.ndarray[Any, Any]]
) -> tuple[int, ...]:
    """UDIM tiles the texture coordinates reach that have no file.

    A coordinate on a tile edge belongs to the tile below / left of it (`ceil(u) − 1`), so
    the usual [0, 1] square is tile 1001 alone; coordinates outside u in [0, 10), v >= 0
    address no tile and are ignored."""
    used: set[int] = set()
    for values in texcoords:
        uv = np.asarray(values, dtype=np.float64).reshape(-1, 2)
        uv = uv[np.isfinite(uv).all(axis=1)]
        cells = np.maximum(np.ceil(uv) - 1.0, 0.0)
        ok = (uv[:, 0] >= 0.0) & (uv[:, 0] < UDIM_COLUMNS) & (uv[:, 1] >= 0.0)
        ids = 1001 + cells[ok, 0].astype(np.int64) + UDIM_COLUMNS * cells[ok, 1].astype(np.int64)
        used.update(int(t) for t in np.unique(ids))
    have = {t for t, _ in tiles}
    return tuple(sorted(used - have))
