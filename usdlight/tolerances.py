"""Every numeric threshold usdlight uses, named once, each with the reason for its value.

Rules take their defaults from here; tests import the same constants.
"""

from __future__ import annotations

from typing import Final

DEFAULT_METERS_PER_UNIT: Final = 0.01
"""UsdGeom's fallback metersPerUnit (centimetres) when a stage authors none."""

MAX_SAMPLE_INDICES: Final = 8
"""How many offending element indices a finding lists in `data.first_indices`: enough to
find the elements in a DCC, few enough to keep a report of a 4M-element mesh small."""

NORMAL_UNIT_TOLERANCE: Final = 1e-3
"""GEO301: a normal whose length differs from 1 by more than this is "not unit". Unit
vectors stored as float16 (half) carry up to 4.9e-4 of length error and float32 ones 1e-7,
so neither trips it; shading visibly changes from about 1 % (a renderer that does not
renormalize scales N·L by the length)."""

NORMAL_ZERO_LENGTH: Final = 1e-6
"""GEO302: a normal shorter than this has no direction. A float32 sum of unit vectors that
cancel leaves a residue of about 1e-7, which renderers would normalize into noise."""

NORMAL_FLIP_COS: Final = 0.0
"""GEO304: a face is flipped when the sum of its corners' unit normals makes more than 90°
with the normal its winding gives (a negative dot product): N·L then changes sign and the
face is lit from behind. Smooth normals stay within 90° of every face they average except
on needle-like geometry, where the mean over the face's corners still does."""

SMOOTHING_MAX_ANGLE_DEG: Final = 45.0
"""GEO307: a face-vertex normal further than this from its face's normal and from every
standard average (unweighted, area- and angle-weighted) of the faces around its point is not
a smoothing choice. Weightings differ by a few degrees on regular meshes and by up to ~30°
on very irregular ones; past 45° the face shades as if turned by half a right angle."""

SLIVER_REL: Final = 1e-3
"""GEO304/GEO307 judge authored normals only against faces at least this "fat": twice the
area over the sum of squared edge lengths (0.29 for an equilateral triangle, about 1/(2r)
for a triangle r times longer than high). A thinner face (longer than ~500:1) turns its
normal by degrees when one vertex moves by 0.01 % of the face: it is no reference. Such
slivers are common where modellers close gaps; they are counted as faces, not judged."""
