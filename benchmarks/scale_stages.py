"""The stages `scale.py` measures, written here so a profile can use the same ones.

    python benchmarks/scale_stages.py DIR [--grids 1000000 4000000] [--meshes 10000]

- ``grid_<N>.usdc``: one ``UsdGeomMesh`` ``/World/Grid``, a flat-ish height-field grid of N
  triangles (z = 0.1 sin x cos y over 20 m), float32 points, an ``extent``, *vertex*
  interpolated ``normals`` (the smooth area-weighted average of the face normals, unit length:
  the case the floor `bare_render.py` draws smooth), a ``UsdPreviewSurface`` bound to it, and
  one ``DistantLight`` looking down at it. upAxis Z, metersPerUnit 1, defaultPrim /World.
- ``meshes_<M>.usdc``: M meshes of 200 triangles each (10 x 10 quads split in two, with vertex
  normals), laid out on a square lattice, 1,000 (or M, if fewer) ``UsdPreviewSurface``
  materials with varied colour and roughness, one binding per mesh, and one ``DistantLight``:
  the shape of a production set (many small props), which the issue measured at 35-40x the
  read floor. Each mesh has its own points (a crate file stores identical arrays once).

Written with numpy and the Sdf API in one change block, so the 10,000-mesh stage takes
seconds, not minutes. Deterministic: the same arguments write the same bytes.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

EXTENT = 20.0
"""Side of the grid along x, in metres (a few periods of sin x)."""
SMALL_QUADS = 10
"""Quads per side of each small mesh: 10 x 10 quads = 200 triangles."""
MATERIALS = 1000
"""Materials of the many-meshes stage (the issue's production-like stage has 1,000)."""


def grid(nx: int, ny: int, extent: float = EXTENT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A triangulated height-field grid and its smooth vertex normals.

    Returns points ((nx+1)(ny+1), 3) float32, indices (6 nx ny,) int32 wound counter-clockwise
    seen from +z, and vertex normals like points (unit, float32), computed in float64 from the
    float32 points as stored.
    """
    xs = np.linspace(0.0, extent, nx + 1)
    ys = np.linspace(0.0, extent * ny / nx, ny + 1)
    x, y = np.meshgrid(xs, ys)
    points = np.stack([x, y, 0.1 * np.sin(x) * np.cos(y)], axis=-1).reshape(-1, 3)
    points = points.astype(np.float32)
    del x, y
    row = nx + 1
    v00 = (np.arange(ny, dtype=np.int32)[:, None] * row + np.arange(nx, dtype=np.int32)).ravel()
    v10, v01, v11 = v00 + 1, v00 + row, v00 + row + 1
    tris = np.stack([v00, v10, v11, v00, v11, v01], axis=-1).reshape(-1, 3)
    del v00, v10, v01, v11
    p = points.astype(np.float64)
    p0 = p[tris[:, 0]]
    face = np.cross(p[tris[:, 1]] - p0, p[tris[:, 2]] - p0)  # length = 2 * area
    del p, p0
    corners = tris.ravel()
    vertex = np.stack(
        [np.bincount(corners, weights=np.repeat(face[:, k], 3), minlength=len(points))
         for k in range(3)],
        axis=-1,
    )  # fmt: skip
    vertex /= np.linalg.norm(vertex, axis=1, keepdims=True)
    return points, np.ascontiguousarray(corners), vertex.astype(np.float32)


def grid_shape(triangles: int) -> tuple[int, int]:
    """(nx, ny) with 2 nx ny = triangles and nx <= 8 ny when such a pair exists, else square."""
    quads = max(1, triangles // 2)
    root = math.isqrt(quads)
    for ny in range(root, 0, -1):
        if quads % ny == 0 and quads // ny <= 8 * ny:
            return quads // ny, ny
    return root, root


def _stage_header(path: Path) -> tuple[Any, Any]:
    from pxr import Sdf, Usd, UsdGeom

    if path.exists():
        path.unlink()
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    light = stage.DefinePrim("/World/Sun", "DistantLight")
    light.CreateAttribute("inputs:intensity", Sdf.ValueTypeNames.Float).Set(3.0)
    # rotated 30 degrees about x: the light looks down -z, a little slanted
    UsdGeom.Xformable(light).AddRotateXYZOp().Set((30.0, 0.0, 0.0))
    return stage, stage.GetRootLayer()


def _scope(layer: Any, path: str) -> None:
    from pxr import Sdf

    spec = Sdf.CreatePrimInLayer(layer, path)
    spec.specifier = Sdf.SpecifierDef
    spec.typeName = "Scope"


def _material(layer: Any, path: str, rgb: tuple[float, float, float], roughness: float) -> None:
    from pxr import Sdf

    material = Sdf.PrimSpec(layer.GetPrimAtPath(path.rsplit("/", 1)[0]), path.rsplit("/", 1)[1],
                            Sdf.SpecifierDef, "Material")  # fmt: skip
    shader = Sdf.PrimSpec(material, "Preview", Sdf.SpecifierDef, "Shader")
    token, uniform = Sdf.ValueTypeNames.Token, Sdf.VariabilityUniform
    Sdf.AttributeSpec(shader, "info:id", token, uniform).default = "UsdPreviewSurface"
    Sdf.AttributeSpec(shader, "inputs:diffuseColor", Sdf.ValueTypeNames.Color3f).default = rgb
    Sdf.AttributeSpec(shader, "inputs:roughness", Sdf.ValueTypeNames.Float).default = roughness
    out = Sdf.AttributeSpec(shader, "outputs:surface", Sdf.ValueTypeNames.Token)
    surface = Sdf.AttributeSpec(material, "outputs:surface", Sdf.ValueTypeNames.Token)
    surface.connectionPathList.explicitItems = [out.path]


def _mesh(layer: Any, parent: Any, name: str, points: np.ndarray, indices: np.ndarray,
          normals: np.ndarray, material: str | None, offset: tuple[float, float] = (0.0, 0.0)
          ) -> None:  # fmt: skip
    from pxr import Gf, Sdf, Vt

    mesh = Sdf.PrimSpec(parent, name, Sdf.SpecifierDef, "Mesh")

    def attr(attr_name: str, type_: Any, value: Any, uniform: bool = False) -> Any:
        variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
        spec = Sdf.AttributeSpec(mesh, attr_name, type_, variability)
        spec.default = value
        return spec

    attr("subdivisionScheme", Sdf.ValueTypeNames.Token, "none", uniform=True)
    attr("points", Sdf.ValueTypeNames.Point3fArray, Vt.Vec3fArray.FromNumpy(points))
    lo, hi = points.min(axis=0), points.max(axis=0)
    attr("extent", Sdf.ValueTypeNames.Float3Array,
         Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))  # fmt: skip
    counts = np.full(len(indices) // 3, 3, dtype=np.int32)
    attr("faceVertexCounts", Sdf.ValueTypeNames.IntArray, Vt.IntArray.FromNumpy(counts))
    attr("faceVertexIndices", Sdf.ValueTypeNames.IntArray, Vt.IntArray.FromNumpy(indices))
    spec = attr("normals", Sdf.ValueTypeNames.Normal3fArray, Vt.Vec3fArray.FromNumpy(normals))
    spec.SetInfo("interpolation", "vertex")
    if offset != (0.0, 0.0):
        attr("xformOp:translate", Sdf.ValueTypeNames.Double3, Gf.Vec3d(offset[0], offset[1], 0.0))
        attr("xformOpOrder", Sdf.ValueTypeNames.TokenArray, Vt.TokenArray(["xformOp:translate"]),
             uniform=True)  # fmt: skip
    if material is not None:
        mesh.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"]))
        rel = Sdf.RelationshipSpec(mesh, "material:binding", custom=False)
        rel.targetPathList.explicitItems = [material]


def write_grid(path: Path, triangles: int) -> int:
    """The one-big-mesh stage; returns the triangles built."""
    from pxr import Sdf

    nx, ny = grid_shape(triangles)
    points, indices, normals = grid(nx, ny)
    _stage, layer = _stage_header(path)  # the stage keeps the layer open
    _scope(layer, "/World/Looks")
    with Sdf.ChangeBlock():
        _material(layer, "/World/Looks/Clay", (0.6, 0.55, 0.5), 0.4)
        _mesh(layer, layer.GetPrimAtPath("/World"), "Grid", points, indices, normals,
              "/World/Looks/Clay")  # fmt: skip
    layer.Save()
    return len(indices) // 3


def write_meshes(path: Path, count: int) -> int:
    """The many-small-meshes stage; returns the triangles built."""
    from pxr import Sdf

    points, indices, normals = grid(SMALL_QUADS, SMALL_QUADS, extent=1.0)
    side = math.ceil(math.sqrt(count))
    materials = min(MATERIALS, count)
    _stage, layer = _stage_header(path)  # the stage keeps the layer open
    _scope(layer, "/World/Looks")
    _scope(layer, "/World/Props")
    with Sdf.ChangeBlock():
        for m in range(materials):
            t = m / max(1, materials - 1)
            _material(layer, f"/World/Looks/M{m:04d}", (0.2 + 0.6 * t, 0.5, 0.8 - 0.6 * t),
                      0.2 + 0.6 * ((m * 7) % 10) / 10)  # fmt: skip
        props = layer.GetPrimAtPath("/World/Props")
        for i in range(count):
            # each mesh its own points (a height shift), as a set's props have: identical
            # arrays would be stored once in the .usdc and read once
            own = points + np.float32(1e-4 * i) * np.array([0, 0, 1], dtype=np.float32)
            _mesh(layer, props, f"P{i:05d}", own, indices, normals,
                  f"/World/Looks/M{i % materials:04d}",
                  offset=(1.25 * (i % side), 1.25 * (i // side)))  # fmt: skip
    layer.Save()
    return count * len(indices) // 3


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--grids", type=int, nargs="*", default=[1_000_000, 4_000_000])
    parser.add_argument("--meshes", type=int, nargs="*", default=[10_000])
    args = parser.parse_args(argv)
    args.folder.mkdir(parents=True, exist_ok=True)
    for n in args.grids:
        print(args.folder / f"grid_{n}.usdc", write_grid(args.folder / f"grid_{n}.usdc", n))
    for m in args.meshes:
        print(args.folder / f"meshes_{m}.usdc", write_meshes(args.folder / f"meshes_{m}.usdc", m))
    return 0


if __name__ == "__main__":
    sys.exit(main())
