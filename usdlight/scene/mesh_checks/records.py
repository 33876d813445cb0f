"""What `check_mesh` finds about one mesh, as plain values: counted elements and edges, the
GEO304 causes, and `MeshChecks`, the record every GEO rule reads."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from usdlight.findings import Location
from usdlight.scene.arrays import BoolArray
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import MAX_SAMPLE_INDICES

ELEMENT_OF: Final = {
    "constant": "mesh",
    "uniform": "face",
    "varying": "point",
    "vertex": "point",
    "faceVarying": "face-vertex",
}
"""What one authored normal stands for, by interpolation."""


@dataclass(frozen=True, slots=True)
class Elements:
    """A counted set of bad elements: how many, out of how many, and the first few."""

    count: int = 0
    total: int = 0
    first: tuple[int, ...] = ()

    @staticmethod
    def of(mask: BoolArray) -> Elements:
        count = int(np.count_nonzero(mask))
        if count == 0:
            return Elements(0, int(mask.shape[0]))
        first = np.flatnonzero(mask[: _first_window(mask, MAX_SAMPLE_INDICES)])
        picked = tuple(int(i) for i in first[:MAX_SAMPLE_INDICES])
        return Elements(count, int(mask.shape[0]), picked)

    def __bool__(self) -> bool:
        return self.count > 0

    def to_data(self, element: str) -> dict[str, Any]:
        return {
            "count": self.count,
            "total": self.total,
            "element": element,
            "first_indices": list(self.first),
        }


def _first_window(mask: BoolArray, want: int) -> int:
    """A prefix length of `mask` holding its first `want` True values (or all of them)."""
    size = 1 << 12
    while size < mask.shape[0] and int(np.count_nonzero(mask[:size])) < want:
        size <<= 2
    return size


@dataclass(frozen=True, slots=True)
class EdgeSet:
    """Counted edges, each named by its two point indices."""

    count: int = 0
    total: int = 0
    first: tuple[tuple[int, int], ...] = ()

    def __bool__(self) -> bool:
        return self.count > 0


_NO_ELEMENTS: Final = Elements()
_NO_EDGES: Final = EdgeSet()
"""The defaults of `MeshChecks`' counted fields: one shared (immutable) value each, so that
a record costs no default construction (the batched checks make one per mesh)."""


@dataclass(frozen=True, slots=True)
class MeshChecks:
    """The topology and normals facts of one mesh (see the module docstring)."""

    mesh: MeshRecord
    counts_mismatch: str | None = None
    """Set when faceVertexCounts do not add up to faceVertexIndices (nothing else is checked)."""
    small_faces: Elements = _NO_ELEMENTS
    """Faces with fewer than 3 corners (negative counts included)."""
    bad_indices: Elements = _NO_ELEMENTS
    """Corners whose point index is outside [0, n_points)."""
    zero_area: Elements = _NO_ELEMENTS
    """Faces with 3 or more valid corners, finite points and no area (collinear points)."""
    repeated_vertex: Elements = _NO_ELEMENTS
    """Faces that visit the same point twice in a row (an edge from a point to itself)."""
    bad_index_faces: Elements = _NO_ELEMENTS
    """Faces with at least one out-of-range point index."""
    nonfinite_points: Elements = _NO_ELEMENTS
    """Points with a NaN or infinite coordinate (their faces are drawn by no renderer)."""
    nonmanifold_edges: EdgeSet = _NO_EDGES
    nonmanifold_vertices: Elements = _NO_ELEMENTS
    winding_flips: EdgeSet = _NO_EDGES
    """Edges whose two faces traverse them in the same direction."""
    unused_points: Elements = _NO_ELEMENTS
    normals_type_error: str | None = None
    normals_count_error: str | None = None
    """Why the normals cannot be matched to the topology (count, indices, interpolation)."""
    normals_nonfinite: Elements = _NO_ELEMENTS
    normals_zero: Elements = _NO_ELEMENTS
    normals_not_unit: Elements = _NO_ELEMENTS
    max_unit_error: float = 0.0
    flipped_faces: Elements = _NO_ELEMENTS
    flip_causes: FlipCauses | None = None
    """Why the flipped faces are flipped (set when there are some)."""
    folded_slivers: Elements = _NO_ELEMENTS
    """Slivers folded back over the judged faces around them (GEO315)."""
    smoothing_outliers: Elements = _NO_ELEMENTS
    """The normals' elements (`smoothing_element`: points, faces or face-vertices, as the
    interpolation names them) with a face-vertex whose normal is far from its face's normal
    and from every standard average of the normals of the faces around its point."""
    smoothing_element: str = "face-vertex"
    """What `smoothing_outliers` counts (ELEMENT_OF the normals' interpolation)."""
    max_smoothing_deg: float = 0.0

    @property
    def path(self) -> str:
        return self.mesh.path

    @property
    def normals_element(self) -> str:
        n = self.mesh.normals
        if n is None:
            return "normal"
        if n.indices is not None:
            return "value"
        return ELEMENT_OF.get(n.interpolation, "normal")

    @property
    def topology_ok(self) -> bool:
        return self.counts_mismatch is None and not self.bad_indices and not self.small_faces

    def location(self, prop: str | None = None) -> Location:
        return self.mesh.location(prop)


@dataclass(frozen=True, slots=True)
class FlipCauses:
    """Why a mesh's flipped faces (GEO304) are flipped, shell by shell."""

    flipped: int = 0
    """Flipped faces (GEO304's count)."""
    judged: int = 0
    """Faces judged (with an area, not slivers)."""
    winding: int = 0
    """Flipped faces in shells whose winding, not whose normals, is the likely fault."""
    shells: int = 0
    """Shells of the mesh (faces joined across consistently wound manifold edges)."""
    reversed_shells: int = 0
    """Shells consistently against their normals because of their winding."""
    whole_mesh: bool = False
    """The winding-fault shells hold at least WINDING_SHARE of the judged faces: flipping
    `orientation` is the repair."""

    @property
    def likely_cause(self) -> str:
        """`normals`, `winding` (every flipped face) or `mixed`."""
        if self.winding == 0:
            return "normals"
        return "winding" if self.winding == self.flipped else "mixed"
