"""GEO304's cause: whether a mesh's flipped faces are the normals' fault or the winding's.

Faces are grouped into shells (faces joined across consistently wound manifold edges,
`topology.shells_of`); a shell consistently against its normals, or a closed shell wound
inwards, has its winding (or the mesh's `orientation`) at fault, and `usdlight fix` leaves
its normals alone (see `flip_causes`).
"""

from __future__ import annotations

import numpy as np

from usdlight.scene.arrays import BoolArray, FloatArray, IntArray
from usdlight.scene.mesh_checks.records import FlipCauses
from usdlight.scene.mesh_checks.topology import face_links, next_corners, shells_of
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import (
    CLOSED_VOLUME_REL,
    WINDING_MAJORITY,
    WINDING_MIN_SHELL_FACES,
    WINDING_SHARE,
)


def shell_volumes(
    pts: FloatArray, counts: IntArray, fvi: IntArray, shell: IntArray, n_shells: int
) -> tuple[FloatArray, FloatArray]:
    """Signed volume (right-handed winding) and area of every shell, by fans of triangles
    from each face's first corner, relative to each shell's mean point (precision)."""
    fid = np.repeat(np.arange(counts.shape[0], dtype=np.int64), counts)
    p = np.asarray(pts, dtype=np.float64)[fvi]
    corner_shell = shell[fid]
    weight = np.bincount(corner_shell, minlength=n_shells).astype(np.float64)
    centre = np.stack([np.bincount(corner_shell, weights=p[:, j], minlength=n_shells)
                       for j in range(3)], axis=1) / np.maximum(weight, 1.0)[:, None]  # fmt: skip
    p -= centre[corner_shell]
    starts = np.zeros(counts.shape[0], dtype=np.int64)
    starts[1:] = np.cumsum(counts)[:-1]
    nxt = next_corners(counts, np.int64)
    origin = p[starts[fid]]
    cross = np.cross(p - origin, p[nxt] - origin)
    volume = np.einsum("ij,ij->i", origin, cross) / 6.0
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    volumes = np.bincount(corner_shell, weights=volume, minlength=n_shells)
    areas = np.bincount(corner_shell, weights=area, minlength=n_shells)
    return np.asarray(volumes, dtype=np.float64), np.asarray(areas, dtype=np.float64)


def flip_causes(
    mesh: MeshRecord, flipped: BoolArray, judged: BoolArray
) -> tuple[FlipCauses, BoolArray]:
    """The causes of the `flipped` faces (among the `judged` ones) and the mask of the faces
    of winding-fault shells (flipped or not). A shell is consistently reversed when at least
    WINDING_SHARE of its judged faces are flipped; its winding (not its normals) is the
    likely fault when:

    * it is closed and solid: its signed volume with `orientation` is negative (the winding
      points inwards) and more than WINDING_MAJORITY of its judged faces are flipped (most
      normals point outwards), whatever WINDING_SHARE says; a positive volume puts every
      flipped face on the normals, or
    * it is open (or flat) and meets the rest of the mesh at same-direction edges, or has at
      least WINDING_MIN_SHELL_FACES judged faces, or the whole mesh is reversed.

    For a mesh with valid topology; only computed when some face is flipped."""
    counts = np.asarray(mesh.face_vertex_counts, dtype=np.int64)
    fvi = np.asarray(mesh.face_vertex_indices, dtype=np.int64)
    n_faces = counts.shape[0]
    none = np.zeros(n_faces, dtype=np.bool_)
    n_flipped, n_judged = int(np.count_nonzero(flipped)), int(np.count_nonzero(judged))
    if n_flipped == 0:
        return FlipCauses(0, n_judged), none
    fa, fb, open_face, seam_face = face_links(counts, fvi, mesh.n_points)
    shell = shells_of(n_faces, fa, fb)
    n_shells = int(shell.max()) + 1 if n_faces else 0
    judged_in = np.bincount(shell, weights=judged, minlength=n_shells)
    flipped_in = np.bincount(shell, weights=flipped & judged, minlength=n_shells)
    reversed_ = (judged_in > 0) & (flipped_in >= WINDING_SHARE * judged_in)
    whole = n_flipped >= WINDING_SHARE * max(n_judged, 1)
    is_open = np.bincount(shell, weights=open_face, minlength=n_shells) > 0
    seamed = np.bincount(shell, weights=seam_face, minlength=n_shells) > 0
    winding = reversed_ & (seamed | (judged_in >= WINDING_MIN_SHELL_FACES) | whole)
    closed = (flipped_in > 0) & ~is_open
    if bool(np.any(closed)):
        with np.errstate(all="ignore"):
            volume, area = shell_volumes(mesh.points, counts, fvi, shell, n_shells)
        if mesh.orientation == "leftHanded":
            volume = -volume
        solid = closed & (np.abs(volume) >= CLOSED_VOLUME_REL * area**1.5) & (area > 0)
        # a solid's inside is known: wound inwards with most normals outwards, the winding
        # is at fault; wound outwards, the flipped faces' normals are
        majority = flipped_in > WINDING_MAJORITY * judged_in
        winding = np.where(solid, (volume < 0) & majority, winding)
    mask = winding[shell]
    in_winding = int(np.count_nonzero(judged & mask))
    causes = FlipCauses(
        flipped=n_flipped,
        judged=n_judged,
        winding=int(np.count_nonzero(flipped & mask)),
        shells=n_shells,
        reversed_shells=int(np.count_nonzero(winding)),
        whole_mesh=in_winding >= WINDING_SHARE * max(n_judged, 1) and in_winding > 0,
    )
    return causes, mask
