"""Usd prims -> pxr-free records (`scene.model`). The only scene package that imports pxr.

Every record is read at one time code. The package, one idea a module:

- `values`: USD values as plain Python and numpy (`py_value`, the array readers).
- `context`: `Context` (the time, the transform cache, the stage's folder), the traversal.
- `meshes`: UsdGeomMesh -> `MeshRecord` (points, topology, normals, primvars, bindings).
- `shapes`: the implicit gprims tessellated, and the geometry usdlight does not draw.
- `instancing`: PointInstancers and native instances, one record per drawn prim.
- `skinning`: UsdSkel posing (`skin_normals` is its pure numpy part).
- `lights`: UsdLux prims -> `RawLight` (converted later by `scene.lights`).
- `materials`: shading networks -> `RawMaterial`, and referenced `.mtlx` documents.
- `cameras`: UsdGeomCamera -> `CameraRecord`.
- `driver`: `scene_from_stage`, the one traversal of a stage into a `Scene`; `stage_meta`.
- `sampler`: `TimeSampler`, the records that vary over time and their re-reads.

`mesh_from_prim`, `_mesh_points` and `_mesh_normals` are called through this package's
names (by `meshes`, `shapes` and `sampler`), so a test that patches them here counts
every read (tests/test_time_all.py).
"""

from __future__ import annotations

from usdlight.scene.extract.cameras import camera_from_prim
from usdlight.scene.extract.driver import scene_from_stage, stage_meta
from usdlight.scene.extract.lights import light_from_prim
from usdlight.scene.extract.materials import material_from_prim
from usdlight.scene.extract.meshes import _mesh_normals as _mesh_normals
from usdlight.scene.extract.meshes import _mesh_points as _mesh_points
from usdlight.scene.extract.meshes import mesh_at, mesh_from_prim
from usdlight.scene.extract.sampler import TimeSampler
from usdlight.scene.extract.shapes import gprim_from_prim
from usdlight.scene.extract.skinning import skin_normals
from usdlight.scene.extract.values import py_value

__all__ = [
    "TimeSampler",
    "camera_from_prim",
    "gprim_from_prim",
    "light_from_prim",
    "material_from_prim",
    "mesh_at",
    "mesh_from_prim",
    "py_value",
    "scene_from_stage",
    "skin_normals",
    "stage_meta",
]
