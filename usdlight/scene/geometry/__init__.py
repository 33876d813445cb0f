"""Pure, vectorized polygon-mesh geometry (see `mesh` for the layout every function reads).

* `newell`: the one Newell face-normal implementation (face normals, areas, the zero-area
  and sliver decisions);
* `mesh`: corners and faces, primvar expansion, vertex normals;
* `kinds`: `normals_kind`, how authored normals relate to the geometry (flat, averaged, mixed...),
  and `normals_kinds` for many meshes at once;
* `batches`: many small meshes stacked into one `MeshBatch`, so that a vectorised pass runs
  once over all of them instead of once per mesh.
"""

from usdlight.scene.geometry.batches import MeshBatch, batch_meshes, batches, checked_batch
from usdlight.scene.geometry.kinds import NORMALS_KINDS, NormalsInput, normals_kind, normals_kinds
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
    "MeshBatch",
    "NormalsInput",
    "batch_meshes",
    "batches",
    "checked_batch",
    "expand_to_corners",
    "expected_count",
    "face_chunks",
    "face_ids",
    "face_normals",
    "face_normals_with_edges",
    "normals_kind",
    "normals_kinds",
    "vertex_average_normals",
]
