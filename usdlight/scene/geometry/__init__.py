"""Pure, vectorized polygon-mesh geometry (see `mesh` for the layout every function reads).

* `newell`: the one Newell face-normal implementation (face normals, areas, the zero-area
  and sliver decisions);
* `mesh`: corners and faces, primvar expansion, vertex normals;
* `kinds`: `normals_kind`, how authored normals relate to the geometry (flat, averaged, mixed...).
"""

from usdlight.scene.geometry.kinds import NORMALS_KINDS, normals_kind
from usdlight.scene.geometry.mesh import (
    CHUNK_CORNERS,
    INTERPOLATIONS,
    WEIGHTINGS,
    expand_to_corners,
    expected_count,
    face_chunks,
    face_ids,
    face_normals,
    face_normals_with_edges,
    vertex_average_normals,
)

__all__ = [
    "CHUNK_CORNERS",
    "INTERPOLATIONS",
    "NORMALS_KINDS",
    "WEIGHTINGS",
    "expand_to_corners",
    "expected_count",
    "face_chunks",
    "face_ids",
    "face_normals",
    "face_normals_with_edges",
    "normals_kind",
    "vertex_average_normals",
]
