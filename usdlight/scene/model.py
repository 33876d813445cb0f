"""Frozen, pxr-free records of what a stage holds at one time code.

Everything here is plain Python and numpy. `scene/extract/` builds these records from a
`Usd.Stage`; rules, normalizers, renderers and serializers only ever see the records.
`Reads` says what one extraction read (a lint reads only what its selected rules need).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any, TypeAlias

import numpy as np

from usdlight.findings import Location
from usdlight.scene.arrays import FloatArray, IntArray

Value: TypeAlias = Any
"""An attribute value converted to Python: bool, int, float, str, tuple, AssetValue or ndarray."""


@dataclass(frozen=True, slots=True)
class Reads:
    """What one extraction reads from a stage (`scene.extract.scene_from_stage`): by default
    everything; a lint asks only for what its selected rules need (`usdlight.engine`).

    Always read, whatever this says: the traversal itself, every mesh's path, layer, world
    matrix and instance placements, orientation, subdivision scheme, visibility, purpose
    and authored `extent` (so `MeshRecord.world_bounds`), the tessellated gprims (their
    parameters, not arrays of the stage), the geometry not drawn (GEO313), and the stage's
    metadata and diagnostics. A field that is False leaves its part of the records empty
    (empty arrays, None, no records); `Scene.reads` says so to whoever reads the scene."""

    mesh_points: bool = True
    """Every mesh's `points` (a skinned mesh posed by UsdSkel)."""
    mesh_normals: bool = True
    """Every mesh's normals (`primvars:normals`, else `normals`)."""
    mesh_topology: bool = True
    """Every mesh's `faceVertexCounts` and `faceVertexIndices`."""
    mesh_primvars: bool = True
    """displayColor, displayOpacity, the mean of every numeric primvar, the texture
    coordinates (the primvar arrays, normals excepted); read without the points, a mesh
    with texture coordinates per point has its points' count read too
    (`MeshRecord.point_count`)."""
    mesh_bindings: bool = True
    """The material binding of every mesh and of each of its GeomSubsets (with the subsets'
    indices)."""
    lights: bool = True
    """Every light prim; and, whole (points and topology), each mesh a light emits from
    (`RawLight.emits_from`), whatever the mesh fields say."""
    materials: bool = True
    """Every Material's network, and the `.mtlx` documents the stage references."""
    cameras: bool = True
    usd_validation: bool = True
    """OpenUSD's own validators (`usdlight.usd_checks`: the USD4xx rules' records)."""

    def __or__(self, other: Reads) -> Reads:
        """What either reads."""
        return Reads(**{n: getattr(self, n) or getattr(other, n) for n in _READ_FIELDS})

    def lacks(self, other: Reads) -> tuple[str, ...]:
        """The names of the fields `other` reads and this does not."""
        return tuple(n for n in _READ_FIELDS if getattr(other, n) and not getattr(self, n))


_READ_FIELDS = tuple(f.name for f in dataclasses.fields(Reads))

READ_ALL = Reads()
"""Everything: what `fix` reads."""
READ_SCENE = dataclasses.replace(READ_ALL, usd_validation=False)
"""Everything but OpenUSD's own validators (lint's USD4xx records): what `normalize` and
`render` read, and lint's stage rules. The validators cost seconds on a stage of many prims
and nothing these print comes from them."""
READ_NOTHING = Reads(**dict.fromkeys(_READ_FIELDS, False))
"""Only what is always read (see `Reads`)."""
READ_EMITTER = dataclasses.replace(READ_NOTHING, mesh_points=True, mesh_topology=True)
"""What is read of a mesh a light emits from, besides the scene's reads: its area and
centroid come from its points and faces."""


@dataclass(frozen=True, slots=True)
class AssetValue:
    """An `asset` attribute value: the authored path and what the stage's resolver made of it."""

    authored: str
    resolved: str | None
    """Resolved path (may be a package path such as `a.usdz[tex.png]`); None when unresolved."""
    tiles: tuple[tuple[int, str], ...] = ()
    """For a `<UDIM>` pattern: every tile that exists, (tile number, resolved file), sorted;
    `resolved` is then the anchored pattern (None when no tile exists)."""


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """A message USD emitted while opening or composing the stage, kept as data."""

    kind: str
    """`composition` (a Pcp composition error), `error`, `warning` or `status` (Tf diagnostics)."""
    message: str
    error_type: str | None = None
    """For composition errors the Pcp class name, e.g. `ErrorInvalidSublayerPath`."""
    prim: str | None = None
    layer: str | None = None


@dataclass(frozen=True, slots=True)
class StageMeta:
    """Stage-level metadata, with whether each value was authored or is USD's fallback."""

    up_axis: str
    up_axis_authored: bool
    meters_per_unit: float
    meters_per_unit_authored: bool
    default_prim: str | None
    start_time_code: float | None
    end_time_code: float | None
    time_codes_per_second: float
    color_space: str | None
    """The default prim's `colorSpace:name` where authored (a rendering colour space name)."""
    metadata_errors: tuple[str, ...] = ()
    """Stage metadata authored with a value USD cannot use (e.g. metersPerUnit as a float)."""


@dataclass(frozen=True, slots=True)
class StageRecord:
    """A stage that opened: its metadata and every diagnostic USD raised on the way."""

    path: str
    """The stage path as the user gave it."""
    root_layer: str
    """The root layer's identifier relative to the stage's folder (normally its file name)."""
    meta: StageMeta
    diagnostics: tuple[Diagnostic, ...] = ()

    def location(self, prim: str | None = None, prop: str | None = None) -> Location:
        return Location(prim=prim, property=prop, layer=self.root_layer)


@dataclass(frozen=True, slots=True)
class StageFailure:
    """A file that exists but could not be opened as a USD stage."""

    path: str
    reason: str
    """One line: what USD said, stripped of C++ function names."""

    def location(self) -> Location:
        # Like StageRecord.root_layer: the root layer named relative to the stage's folder.
        return Location(prim=None, property=None, layer=PurePath(self.path).name)


@dataclass(frozen=True, slots=True)
class PrimvarData:
    """A primvar-like array with its interpolation and optional indices."""

    values: np.ndarray[Any, Any]
    """(n, k) or (n,) values exactly as authored (dtype kept: float32 stays float32)."""
    interpolation: str
    """constant, uniform, varying, vertex or faceVarying."""
    indices: IntArray | None = None
    source: str = "primvar"
    """`primvar` (primvars:NAME) or `attribute` (the plain attribute, e.g. `normals`)."""
    name: str = ""
    """The property that holds the values, e.g. `primvars:normals` or `normals`."""
    type_name: str = ""
    """The authored value type, e.g. `normal3f[]`."""
    type_error: str | None = None
    """Set when the authored value cannot be read as the role requires (e.g. `int[] normals`);
    `values` is then empty."""

    @property
    def element_count(self) -> int:
        """How many elements the interpolation addresses (indices count if indexed)."""
        return int(self.indices.size if self.indices is not None else self.values.shape[0])


@dataclass(frozen=True, slots=True)
class BindingRecord:
    """How `ComputeBoundMaterial` (purpose `preview`, then all-purpose) found a prim's material.

    Present whenever some binding relationship applies to the prim, also when its target is
    not a Material (then `material` is None and `target` says what was authored).
    """

    material: str | None
    """The bound Material's path, or None when the winning binding does not resolve."""
    relationship: str
    """The winning binding relationship, e.g. `/World.material:binding:collection:Set`."""
    holder: str
    """The prim that authors the relationship (the prim itself or an ancestor)."""
    purpose: str
    """`preview` or `allPurpose`."""
    via: str
    """`direct` or `collection`."""
    api_applied: bool
    """Whether the holder has MaterialBindingAPI applied (USD still resolves it and warns)."""
    target: str | None = None
    """The authored material target of the relationship (set even when it does not resolve)."""
    strength: str = "weakerThanDescendants"
    """The relationship's `bindMaterialAs`."""


@dataclass(frozen=True, slots=True)
class SubsetRecord:
    """A UsdGeomSubset of a mesh."""

    path: str
    element_type: str
    family: str
    indices: IntArray
    material: str | None
    """The material bound to the subset (resolved like the mesh's), or None."""
    binding: BindingRecord | None = None


@dataclass(frozen=True, slots=True)
class PrimvarMean:
    """The mean of an authored numeric primvar (what a primvar reader yields on average)."""

    name: str
    """Without the `primvars:` namespace, e.g. `displayColor` or `st`."""
    mean: tuple[float, ...]
    """Component-wise mean over the finite elements (indexed primvars: over the indices)."""
    count: int
    """How many finite elements the mean is over (0: none; then `mean` is empty)."""


@dataclass(frozen=True, slots=True)
class MeshRecord:
    """A UsdGeomMesh at one time code, in its own (local) coordinates plus its world transform."""

    path: str
    layer: str | None
    points: FloatArray
    """(n_points, 3) as authored (float32 or float64); (0, 3) when the scene was read
    without points (`Scene.reads`), unless a light emits from the mesh."""
    face_vertex_counts: IntArray
    """(n_faces,); empty when read without topology (`Scene.reads`), like the indices."""
    face_vertex_indices: IntArray
    """(sum(face_vertex_counts),)"""
    world_matrix: FloatArray
    """(4, 4) float64, USD row-vector convention: p_world = [p, 1] @ M."""
    orientation: str = "rightHanded"
    subdivision_scheme: str = "catmullClark"
    normals: PrimvarData | None = None
    """primvars:normals when authored (it wins), else the `normals` attribute, else None
    (also when the scene was read without normals: `Scene.reads`)."""
    material: str | None = None
    """The bound material's path (preview purpose first, then all-purpose), or None."""
    binding: BindingRecord | None = None
    """How the binding was found; None when no binding relationship applies (or bindings
    were not read: `Scene.reads`; the subsets are then empty too)."""
    subsets: tuple[SubsetRecord, ...] = ()
    display_color: PrimvarData | None = None
    display_opacity: PrimvarData | None = None
    visible: bool = True
    points_time_varying: bool = False
    primvar_means: Mapping[str, PrimvarMean] = field(default_factory=dict)
    """Every authored numeric primvar's mean by name (normals excluded), for primvar readers."""
    texcoords: Mapping[str, PrimvarData] = field(default_factory=dict)
    """Every authored 2-component float primvar (texCoord2f[], float2[], ...) by name without
    the `primvars:` namespace, e.g. `st`: what a per-pixel texture lookup reads."""
    source_type: str = "Mesh"
    """The prim type the record was made from: `Mesh`, or a gprim tessellated by
    `scene.gprims` (`Sphere`, `Cube`, `Cylinder`, `Cone`, `Capsule`, `Plane`, `Cylinder_1`,
    `Capsule_1`)."""
    instance_matrices: FloatArray | None = None
    """(k, 4, 4) float64 world matrices (row-vector convention, like `world_matrix`) of every
    place the mesh is drawn, when it is drawn through instancing (a PointInstancer, or
    native instances grouped by prototype and bindings); None: drawn once at
    `world_matrix`. When set, `world_matrix` is its first row."""
    instance_source: str | None = None
    """Where the instances come from: the PointInstancer's path (the outermost one, for
    nested instancers), or `native` for instance proxies of one prototype mesh."""
    skinning: str | None = None
    """For a mesh bound to a UsdSkel skeleton: `posed` (points, and normals where authored,
    skinned at the time code, in skeleton space with `world_matrix` the skeleton's), or
    `unposed: <reason>` (drawn in its bind pose). None for a mesh without skinning, and
    for every mesh whose points were not read (posing needs them)."""
    authored_extent: FloatArray | None = None
    """(2, 3) the prim's authored `extent` (min, max) in its own space, or None when not
    authored (or not an array of two 3-vectors)."""
    schema_extent: FloatArray | None = None
    """(2, 3) the extent the gprim's schema gives for its parameters (gprims only)."""
    purpose: str = "default"
    """UsdGeom's computed purpose: `default`, `render`, `proxy` or `guide` (guides, such as
    physics colliders, are checked but not drawn: renderers show them only when asked)."""
    world_bounds: FloatArray | None = None
    """(2, 3) the world-space box (min, max) of the prim's extent (`authored_extent`; a
    gprim without one: `schema_extent`) at every place it is drawn (`placements`, as the
    prim's own transform places it: a skinned mesh in its bind pose). None without an
    extent, when drawn nowhere, or when not finite. Never from the points, so it is the
    same whatever a lint reads: the bounds a light rule may sample without the arrays."""
    point_count: int | None = None
    """How many points the mesh has, when its `points` were not read but texture
    coordinates per point were (`n_points` answers it); None otherwise."""

    @property
    def instances(self) -> int:
        """How many places the mesh is drawn at (1 unless instanced)."""
        return 1 if self.instance_matrices is None else int(self.instance_matrices.shape[0])

    @property
    def placements(self) -> FloatArray:
        """(k, 4, 4) every world matrix the mesh is drawn with (`world_matrix` alone if not
        instanced)."""
        if self.instance_matrices is not None:
            return self.instance_matrices
        return np.asarray(self.world_matrix, dtype=np.float64).reshape(1, 4, 4)

    @property
    def n_points(self) -> int:
        """How many points: the array's rows, or `point_count` when only it was read."""
        if self.point_count is not None and self.points.shape[0] == 0:
            return self.point_count
        return int(self.points.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.face_vertex_counts.shape[0])

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.path, property=prop, layer=self.layer)


BLACKBODY_RANGE = (1000.0, 10000.0)
"""The colour temperatures (K) `UsdLux.BlackbodyTemperatureAsRgb` clamps to: a schema fact.
Outside it B(T) is constant, so `RawLight.blackbody` is keyed by the clamped temperature."""


@dataclass(frozen=True, slots=True)
class RawLight:
    """A UsdLux light (or light filter, or a prim typed as a light by an unknown schema), raw.

    `authored` holds every authored attribute value by name (both `inputs:intensity` and a
    legacy `intensity`); `fallbacks` holds schema fallbacks of attributes that were not
    authored. The light normalizer (a later stage) reads these; nothing here is interpreted.
    """

    path: str
    layer: str | None
    type_name: str
    applied_schemas: tuple[str, ...]
    world_matrix: FloatArray
    """(4, 4) float64, row-vector convention."""
    authored: Mapping[str, Value]
    fallbacks: Mapping[str, Value]
    relationships: Mapping[str, tuple[str, ...]]
    """Relationship targets by name, e.g. `light:filters`, `collection:lightLink:includes`."""
    visible: bool = True
    blackbody: Mapping[float, tuple[float, float, float]] = field(default_factory=dict)
    """`UsdLux.BlackbodyTemperatureAsRgb(T)` for every finite colour temperature the light
    authors or falls back to, clamped to `BLACKBODY_RANGE` (computed at extraction: it is a
    pxr function)."""
    has_light_api: bool = True
    """False for a prim whose type looks like a light but which UsdLux does not recognise."""
    time_varying: bool = False

    @property
    def emits_from(self) -> tuple[str, ...]:
        """The prims whose surface this light emits from: a GeometryLight's `geometry`
        targets, a prim with MeshLightAPI itself; () for every other light. Extraction reads
        these meshes whole whenever it reads lights (`Reads.lights`)."""
        if self.type_name == "GeometryLight":
            return self.relationships.get("geometry", ())
        if "MeshLightAPI" in self.applied_schemas:
            return (self.path,)
        return ()

    def value(self, name: str, default: Value = None) -> Value:
        """The authored value of `name`, else its schema fallback, else `default`."""
        if name in self.authored:
            return self.authored[name]
        return self.fallbacks.get(name, default)

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.path, property=prop, layer=self.layer)


@dataclass(frozen=True, slots=True)
class Connection:
    """One connection of a shading input or output to a source prim's output (or input)."""

    source: str
    """Sdf path of the source prim."""
    name: str
    """Name of the source attribute without its namespace, e.g. `rgb` or `surface`."""
    kind: str = "output"
    """`output` or `input` (a connection to a NodeGraph's or Material's interface input)."""


@dataclass(frozen=True, slots=True)
class ShaderInput:
    """An `inputs:NAME` attribute of a shading node."""

    name: str
    type_name: str
    value: Value = None
    """The authored value, or None when only connected / not authored."""
    connections: tuple[Connection, ...] = ()
    color_space: str | None = None
    """The value's colour space: the attribute's `colorSpace` metadata, else the nearest
    ancestor's `ColorSpaceAPI`; None where neither is authored (USD's default,
    `lin_rec709_scene`)."""


@dataclass(frozen=True, slots=True)
class ShaderNode:
    """A Shader, NodeGraph or Material prim of a material's network."""

    path: str
    kind: str
    """`Shader`, `NodeGraph` or `Material`."""
    shader_id: str | None
    """`info:id` of a Shader (or `info:sourceAsset` / sub-identifier where that is what is set)."""
    inputs: Mapping[str, ShaderInput]
    outputs: Mapping[str, tuple[Connection, ...]]
    """Output name -> its connections (e.g. a Material's `surface` and `mtlx:surface`)."""


@dataclass(frozen=True, slots=True)
class RawMaterial:
    """A UsdShade Material and its whole network, raw."""

    path: str
    layer: str | None
    nodes: Mapping[str, ShaderNode]
    """Every node of the network by path, the Material itself included."""
    surface_outputs: Mapping[str, tuple[Connection, ...]]
    """Render context ('' universal, 'mtlx', 'ri', ...) -> connections of its surface output."""

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.path, property=prop, layer=self.layer)


@dataclass(frozen=True, slots=True)
class CameraRecord:
    """A UsdGeomCamera at one time code."""

    path: str
    layer: str | None
    world_matrix: FloatArray
    projection: str
    focal_length: float
    horizontal_aperture: float
    vertical_aperture: float
    horizontal_aperture_offset: float
    vertical_aperture_offset: float
    clipping_range: tuple[float, float]

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.path, property=prop, layer=self.layer)


MAX_DRAWN_INSTANCE_TRIANGLES = 4_000_000
"""A render draws instances of instanced meshes until their triangles add up to this many;
the rest are left out and listed in `excluded`. Each drawn triangle costs the renderer about
220 bytes (world positions, normals, face normals, centroids, indices), so this keeps the
instanced part of a preview under about 1 GB on a machine that also holds the stage."""

MAX_INSTANCER_DEPTH = 8
"""PointInstancers nested deeper than this inside each other's prototypes are not expanded
(a GEO313 finding says so): a guard against a prototype that instances itself, far above
the two or three levels of real scatters (a forest of trees of leaves)."""


@dataclass(frozen=True, slots=True)
class UndrawnGeometry:
    """A geometry prim that lint and render do not draw, and why (GEO313)."""

    path: str
    layer: str | None
    type_name: str
    """The prim's type, e.g. `BasisCurves`, `Points`, `PointInstancer`."""
    reason: str
    """One line: `not supported` (a type usdlight does not tessellate) or what is wrong
    with the data (e.g. a PointInstancer's protoIndices out of range)."""
    kind: str = "unsupported"
    """`unsupported` (a type not drawn) or `invalid` (a drawable type whose data is broken)."""

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.path, property=prop, layer=self.layer)


@dataclass(frozen=True, slots=True)
class UsdValidationRecord:
    """One error of one of OpenUSD's own validators (`UsdValidation`), pxr-free (USD4xx)."""

    validator: str
    """The validator's registered name, e.g. `usdGeomValidators:EncapsulationChecker`."""
    error_name: str
    """The error's name within the validator, e.g. `InvalidNestedGprims` (may be empty)."""
    severity: str
    """`error`, `warning` or `info` (UsdValidation's Error / Warn / Info)."""
    message: str
    prim: str | None = None
    """The most specific prim site (the deepest path), or None for a stage or layer site."""
    property: str | None = None
    """The property site's name, e.g. `inputs:exposure`, or None."""
    layer: str | None = None
    """The site's layer (relative to the stage's folder), when the site names one."""
    sites: tuple[str, ...] = ()
    """Every site's path (prims, properties, or specs in layers), in the validator's order."""

    def location(self, prop: str | None = None) -> Location:
        return Location(prim=self.prim, property=prop or self.property, layer=self.layer)


@dataclass(frozen=True, slots=True, weakref_slot=True)
class Scene:
    """Everything extracted from one stage at one time code."""

    stage: StageRecord
    time: float | None
    """The time code asked for; None means USD's EarliestTime (default value, else first sample)."""
    meshes: tuple[MeshRecord, ...] = ()
    lights: tuple[RawLight, ...] = ()
    materials: tuple[RawMaterial, ...] = ()
    cameras: tuple[CameraRecord, ...] = ()
    undrawn: tuple[UndrawnGeometry, ...] = ()
    """Geometry prims neither linted nor drawn (curves, points, broken instancers, ...)."""
    usd_validation: tuple[UsdValidationRecord, ...] = ()
    """The errors OpenUSD's own validators report on the stage (`usdlight.usd_checks`)."""
    reads: Reads = READ_ALL
    """What extraction read (`Reads`): what it did not read is empty in the records."""
