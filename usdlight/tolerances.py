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
