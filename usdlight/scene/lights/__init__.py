"""UsdLux lights -> the lecture's directional / point / spot lights and an ambient term.

Pure Python and numpy over `RawLight` records: the formulas of docs/model.md §2-§3. The
package, in the order a light passes through it:

- `records`: what normalizing produces (`NormalizedLight`, `Falloff`, `AmbientSource`,
  `LightNormalization` with its `Loss` and `OutOfRange` entries): what the LUX rules read.
- `inputs`: the UsdLux schema fallbacks, each input's range, and `LightInputs`, which reads
  `inputs:X` (or the legacy `X`) and replaces non-finite and out-of-range values.
- `frame`: the light's world transform (position, emission axis, singular, sheared).
- `convert`: one conversion per UsdLux type, `normalize_light` and `normalize_scene_lights`,
  and the scene's ambient `scene_ambient`.
- `measures`: the irradiance and error measures the conversion reports its losses with
  (`cone_irradiance`, `rect_on_axis_irradiance`, `softness_affected_fraction`,
  `thomsen_ellipsoid_area`, `float32_cone_error`, ...): pure functions of numbers.
"""

from __future__ import annotations

from usdlight.scene.lights.convert import (
    MODELED_TYPES,
    PHOTOMETRIC_MAX,
    UNSHAPED_TYPES,
    has_shaping,
    normalize_light,
    normalize_scene_lights,
    scene_ambient,
)
from usdlight.scene.lights.inputs import EXPOSURE_LIMIT, FALLBACKS, RANGES
from usdlight.scene.lights.measures import (
    CYLINDER_BROADSIDE_LOSS,
    cone_irradiance,
    distant_tilt_leak,
    float32_cone_error,
    rect_as_disk_error,
    rect_on_axis_irradiance,
    softness_affected_fraction,
    thomsen_ellipsoid_area,
)
from usdlight.scene.lights.records import (
    RGB,
    AmbientSource,
    Falloff,
    LightNormalization,
    Loss,
    NormalizedLight,
    OutOfRange,
    Vec3,
)

__all__ = [
    "CYLINDER_BROADSIDE_LOSS",
    "EXPOSURE_LIMIT",
    "FALLBACKS",
    "MODELED_TYPES",
    "PHOTOMETRIC_MAX",
    "RANGES",
    "RGB",
    "UNSHAPED_TYPES",
    "AmbientSource",
    "Falloff",
    "LightNormalization",
    "Loss",
    "NormalizedLight",
    "OutOfRange",
    "Vec3",
    "cone_irradiance",
    "distant_tilt_leak",
    "float32_cone_error",
    "has_shaping",
    "normalize_light",
    "normalize_scene_lights",
    "rect_as_disk_error",
    "rect_on_axis_irradiance",
    "scene_ambient",
    "softness_affected_fraction",
    "thomsen_ellipsoid_area",
]
