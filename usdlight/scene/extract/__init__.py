"""Usd prims -> pxr-free records (`scene.model`). The only scene package that imports pxr.

Every record is read at one time code, and as much of it as the caller's
`scene.model.Reads` asks (by default everything; a lint asks for what its selected rules
need, `usdlight.engine`): a part not asked for is never read from the stage (a mesh's
arrays, its primvars or bindings; lights, materials, cameras; OpenUSD's validators), and
`Scene.reads` says what was. The meshes a light emits from are read whole with the lights
(`Context.mesh_reads`). The package, one idea a module:

- `values`: USD values as plain Python and numpy (`py_value`, the array readers).
- `context`: `Context` (the time, what to read, the transform cache, the stage's folder),
  the traversal, and what makes a stage of thousands of prims cheap to read: the bindings
  of every geometry prim resolved in one USD call, what a prim inherits (visibility,
  purpose, value clips) computed once per parent, a prim's authored property names
  (`Authored`: an attribute it does not author reads as its fallback, asked of nobody),
  whether any layer holds a time sample (else arrays are read at the default time).
- `meshes`: UsdGeomMesh -> `MeshRecord` (points, topology, normals, primvars, bindings,
  the authored extent and the world bounds it gives).
- `shapes`: the implicit gprims tessellated, and the geometry usdlight does not draw.
- `instancing`: PointInstancers and native instances, one record per drawn prim.
- `skinning`: UsdSkel posing (`skin_normals` is its pure numpy part).
- `lights`: UsdLux prims -> `RawLight` (converted later by `scene.lights`).
- `materials`: shading networks -> `RawMaterial`, and referenced `.mtlx` documents.
- `cameras`: UsdGeomCamera -> `CameraRecord`.
- `driver`: `scene_from_stage`, the one traversal of a stage into a `Scene` (a second one
  only for a GeometryLight whose mesh was not read; what each prim's type says is asked
  of USD once per type name); `stage_meta`.
- `sampler`: `TimeSampler`, the records that vary over time (in what is read of them)
  and their re-reads.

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
