"""(Re)write every sample stage of this folder, byte for byte the same on every run.

    python sample_stages/generate.py [OUTPUT_FOLDER]

OUTPUT_FOLDER defaults to the folder this script is in. Only pxr is used (never usdlight),
so the samples do not depend on the code they test. The golden `*.report.json` files beside
the `bad_*` stages are written by `pytest tests/test_golden.py --update-golden`.

Layout:
- `clean/`: stages that must lint with zero findings;
- `stg/`: stage and composition problems (STG0xx), one problem per stage.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

HERE = Path(__file__).resolve().parent


# --------------------------------------------------------------------------- helpers


def _new_stage(path: Path) -> Usd.Stage:
    """A new, empty stage at `path` (any previous file there is replaced)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists():
        path.unlink()
    layer = Sdf.Layer.Find(str(path))
    if layer is not None:  # still open from an earlier call in this process
        layer.Clear()
        return Usd.Stage.Open(layer)
    return Usd.Stage.CreateNew(str(path))


def _set_metadata(stage: Usd.Stage, up_axis: str = "Y", meters_per_unit: float = 1.0) -> None:
    UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)


def _world(stage: Usd.Stage) -> Usd.Prim:
    world = UsdGeom.Xform.Define(stage, "/World").GetPrim()
    stage.SetDefaultPrim(world)
    return world


def _save(stage: Usd.Stage) -> None:
    stage.GetRootLayer().Save()


def _saved_layer(path: Path, build: Callable[[Usd.Stage], object]) -> Sdf.Layer:
    """Build a stage at `path` with `build`, save it, and return its root layer with no
    stage composing it any more.

    Arcs to missing or unreadable files are then authored on the layer alone, so writing
    the samples does not compose them (USD would print the very warnings they test).
    """
    stage = _new_stage(path)
    build(stage)
    _save(stage)
    layer = Sdf.Layer.FindOrOpen(str(path))  # a strong reference: it outlives the stage
    del stage
    return layer


def _write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text.encode("utf-8"))


# --------------------------------------------------------------------------- clean


_CUBE_POINTS = [
    (-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (0.5, 0.5, -0.5), (-0.5, 0.5, -0.5),
    (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5),
]  # fmt: skip
"""A unit cube centred on the origin."""

_CUBE_FACES = [
    ((4, 5, 6, 7), (0, 0, 1)),  # +Z
    ((1, 0, 3, 2), (0, 0, -1)),  # -Z
    ((5, 1, 2, 6), (1, 0, 0)),  # +X
    ((0, 4, 7, 3), (-1, 0, 0)),  # -X
    ((7, 6, 2, 3), (0, 1, 0)),  # +Y
    ((0, 1, 5, 4), (0, -1, 0)),  # -Y
]
"""Each face counter-clockwise seen from outside (rightHanded), with its outward normal."""


def _cube_mesh(stage: Usd.Stage, path: str) -> UsdGeom.Mesh:
    """A closed cube with 24 faceVarying flat normals (exactly axis-aligned, unit length)."""
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) for p in _CUBE_POINTS]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * len(_CUBE_FACES)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([i for face, _ in _CUBE_FACES for i in face]))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-0.5, -0.5, -0.5), Gf.Vec3f(0.5, 0.5, 0.5)]))
    mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(False)
    normals = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying
    )
    normals.Set(Vt.Vec3fArray([Gf.Vec3f(*n) for face, n in _CUBE_FACES for _ in face]))
    return mesh


def _preview_material(
    stage: Usd.Stage, path: str, color: tuple[float, float, float]
) -> UsdShade.Material:
    """A UsdPreviewSurface material: `color` diffuse, roughness 0.4, metallic 0."""
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*color))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.4)
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    surface = shader.CreateOutput("surface", Sdf.ValueTypeNames.Token)
    material.CreateSurfaceOutput().ConnectToSource(surface)
    return material


def _bind(prim: Usd.Prim, material: UsdShade.Material) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def clean_showcase(out: Path) -> None:
    """A cube under a spot, a sun and a dome, framed by a camera: zero findings."""
    stage = _new_stage(out / "clean" / "showcase.usda")
    _set_metadata(stage)
    _world(stage)

    UsdGeom.Scope.Define(stage, "/World/Geo")
    cube = _cube_mesh(stage, "/World/Geo/Cube")
    UsdGeom.Scope.Define(stage, "/World/Looks")
    _bind(cube.GetPrim(), _preview_material(stage, "/World/Looks/Clay", (0.8, 0.35, 0.2)))

    UsdGeom.Scope.Define(stage, "/World/Lights")
    # Key: a spot at (0, 3, 3) aimed at the origin (rotateX -45 turns its -Z axis there).
    key = UsdLux.SphereLight.Define(stage, "/World/Lights/Key")
    key.CreateIntensityAttr(60.0)
    key.CreateRadiusAttr(0.25)
    key.CreateColorAttr(Gf.Vec3f(1.0, 0.95, 0.9))
    key_xf = UsdGeom.Xformable(key)
    key_xf.AddTranslateOp().Set(Gf.Vec3d(0.0, 3.0, 3.0))
    key_xf.AddRotateXOp().Set(-45.0)
    shaping = UsdLux.ShapingAPI.Apply(key.GetPrim())
    shaping.CreateShapingConeAngleAttr(40.0)
    shaping.CreateShapingConeSoftnessAttr(0.0)

    # Fill: a sun from the upper left.
    sun = UsdLux.DistantLight.Define(stage, "/World/Lights/Sun")
    sun.CreateIntensityAttr(1.0)
    sun.CreateAngleAttr(0.53)
    sun.CreateColorAttr(Gf.Vec3f(0.9, 0.95, 1.0))
    UsdGeom.Xformable(sun).AddRotateXYZOp().Set(Gf.Vec3f(-50.0, -30.0, 0.0))

    # Ambient: an untextured dome.
    dome = UsdLux.DomeLight.Define(stage, "/World/Lights/Sky")
    dome.CreateIntensityAttr(0.2)
    dome.CreateColorAttr(Gf.Vec3f(0.6, 0.7, 1.0))

    # Camera at (0, 2, 6) looking at the origin; vertical field of view 24 degrees.
    camera = UsdGeom.Camera.Define(stage, "/World/Camera")
    camera.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    camera.CreateFocalLengthAttr(50.0)
    camera.CreateHorizontalApertureAttr(20.955)
    camera.CreateVerticalApertureAttr(15.2908)
    camera.CreateClippingRangeAttr(Gf.Vec2f(0.1, 100.0))
    cam_xf = UsdGeom.Xformable(camera)
    cam_xf.AddTranslateOp().Set(Gf.Vec3d(0.0, 2.0, 6.0))
    cam_xf.AddRotateXOp().Set(-18.434948822922)  # atan(2 / 6)
    _save(stage)


def clean_minimal_triangle(out: Path) -> None:
    """One triangle in the XY plane, facing +Z, with its vertex normals and the metadata."""
    stage = _new_stage(out / "clean" / "minimal_triangle.usda")
    _set_metadata(stage)
    _world(stage)
    tri = UsdGeom.Mesh.Define(stage, "/World/Triangle")
    tri.CreatePointsAttr(
        Vt.Vec3fArray([Gf.Vec3f(0.0, 0.0, 0.0), Gf.Vec3f(1.0, 0.0, 0.0), Gf.Vec3f(0.0, 1.0, 0.0)])
    )
    tri.CreateFaceVertexCountsAttr(Vt.IntArray([3]))
    tri.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2]))
    tri.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(0.0, 0.0, 0.0), Gf.Vec3f(1.0, 1.0, 0.0)]))
    tri.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    tri.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    normals = UsdGeom.PrimvarsAPI(tri).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.vertex
    )
    normals.Set(Vt.Vec3fArray([Gf.Vec3f(0.0, 0.0, 1.0)] * 3))
    tri.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(
        Vt.Vec3fArray([Gf.Vec3f(0.18, 0.18, 0.18)])
    )
    _save(stage)


# --------------------------------------------------------------------------- stg (STG0xx)


def _simple_world(stage: Usd.Stage) -> None:
    """/World with one cube, so that a stage is otherwise unremarkable."""
    _world(stage)
    UsdGeom.Cube.Define(stage, "/World/Box").CreateSizeAttr(1.0)


def stg_bad_empty(out: Path) -> None:
    """STG001: a zero-byte file (an interrupted copy)."""
    _write_text(out / "stg" / "bad_empty.usda", "")


_NOTES = """\
TODO for the hero asset:
- fix the normals on the visor
- ask lighting about the key
"""


def stg_bad_garbage(out: Path) -> None:
    """STG001: a text file that is not usda (notes saved under a stage's name)."""
    _write_text(out / "stg" / "bad_garbage.usda", _NOTES)


def stg_bad_truncated(out: Path) -> None:
    """STG001: the first half of a valid .usdc (a publish cut off mid-copy)."""
    with tempfile.TemporaryDirectory() as tmp:
        full = Path(tmp) / "full.usdc"
        stage = Usd.Stage.CreateNew(str(full))
        _set_metadata(stage)
        _simple_world(stage)
        _save(stage)
        del stage
        data = full.read_bytes()
    target = out / "stg" / "bad_truncated.usdc"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(data[: len(data) // 2])


def stg_bad_missing_sublayer(out: Path) -> None:
    """STG002: a sublayer that does not exist."""

    def build(stage: Usd.Stage) -> None:
        _set_metadata(stage)
        _simple_world(stage)

    layer = _saved_layer(out / "stg" / "bad_missing_sublayer.usda", build)
    layer.subLayerPaths.append("./does_not_exist.usda")
    layer.Save()


def stg_bad_missing_reference(out: Path) -> None:
    """STG002: a prim that references a file that does not exist."""

    def build(stage: Usd.Stage) -> None:
        _set_metadata(stage)
        _simple_world(stage)
        UsdGeom.Xform.Define(stage, "/World/Chair")

    layer = _saved_layer(out / "stg" / "bad_missing_reference.usda", build)
    chair = layer.GetPrimAtPath("/World/Chair")
    chair.referenceList.Prepend(Sdf.Reference("./props/chair_missing.usda"))
    layer.Save()


def stg_bad_no_metadata(out: Path) -> None:
    """STG003: neither upAxis nor metersPerUnit authored."""
    stage = _new_stage(out / "stg" / "bad_no_metadata.usda")
    _simple_world(stage)
    _save(stage)


_STANDARD_SURFACE_MTLX = """\
<?xml version="1.0"?>
<materialx version="1.38">
  <standard_surface name="SR_red" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.1, 0.1" />
    <input name="specular_roughness" type="float" value="0.4" />
  </standard_surface>
  <surfacematerial name="Red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_red" />
  </surfacematerial>
</materialx>
"""


def stg_bad_mtlx_reference(out: Path) -> None:
    """STG004: a reference to a MaterialX document (usd-core has no usdMtlx plugin)."""
    _write_text(out / "stg" / "standard_surface.mtlx", _STANDARD_SURFACE_MTLX)

    def build(stage: Usd.Stage) -> None:
        _set_metadata(stage)
        _simple_world(stage)
        UsdGeom.Scope.Define(stage, "/World/Looks")
        stage.DefinePrim("/World/Looks/MaterialX")

    layer = _saved_layer(out / "stg" / "bad_mtlx_reference.usda", build)
    # The usdMtlx convention (as in OpenUSD's own tests): a typeless prim referencing the
    # document's /MaterialX root, whose Materials scope then holds `Red`.
    mtlx = layer.GetPrimAtPath("/World/Looks/MaterialX")
    mtlx.referenceList.Prepend(Sdf.Reference("./standard_surface.mtlx", Sdf.Path("/MaterialX")))
    layer.Save()


GENERATORS: tuple[Callable[[Path], None], ...] = (
    clean_showcase,
    clean_minimal_triangle,
    stg_bad_empty,
    stg_bad_garbage,
    stg_bad_truncated,
    stg_bad_missing_sublayer,
    stg_bad_missing_reference,
    stg_bad_no_metadata,
    stg_bad_mtlx_reference,
)


# --------------------------------------------------------------------------- lux (LUX1xx)


def _lit_world(out: Path, name: str, build: Callable[[Usd.Stage], object]) -> None:
    stage = _new_stage(out / "lux" / name)
    _set_metadata(stage)
    _simple_world(stage)
    build(stage)
    _save(stage)


def lux_bad_legacy_intensity(out: Path) -> None:
    """LUX101: a sphere light authored with the pre-21.02 names `intensity` and `radius`."""

    def build(stage: Usd.Stage) -> None:
        prim = UsdLux.SphereLight.Define(stage, "/World/Key").GetPrim()
        prim.CreateAttribute("intensity", Sdf.ValueTypeNames.Float).Set(50.0)
        prim.CreateAttribute("radius", Sdf.ValueTypeNames.Float).Set(0.2)

    _lit_world(out, "bad_legacy_intensity.usda", build)


def lux_bad_portal(out: Path) -> None:
    """LUX102: a portal light, which local illumination drops."""
    _lit_world(
        out, "bad_portal.usda", lambda stage: UsdLux.PortalLight.Define(stage, "/World/Window")
    )


def lux_bad_soft_cone(out: Path) -> None:
    """LUX103: a spot with cone softness 0.5, dropped by the hard-edged spot model."""

    def build(stage: Usd.Stage) -> None:
        light = UsdLux.SphereLight.Define(stage, "/World/Spot")
        light.CreateRadiusAttr(0.1)
        shaping = UsdLux.ShapingAPI.Apply(light.GetPrim())
        shaping.CreateShapingConeAngleAttr(30.0)
        shaping.CreateShapingConeSoftnessAttr(0.5)

    _lit_world(out, "bad_soft_cone.usda", build)


def lux_bad_out_of_range(out: Path) -> None:
    """LUX104: negative intensity and a 200 degree cone."""

    def build(stage: Usd.Stage) -> None:
        light = UsdLux.SphereLight.Define(stage, "/World/Spot")
        light.CreateIntensityAttr(-5.0)
        UsdLux.ShapingAPI.Apply(light.GetPrim()).CreateShapingConeAngleAttr(200.0)

    _lit_world(out, "bad_out_of_range.usda", build)


def lux_bad_wide_distant(out: Path) -> None:
    """LUX105: a distant light 120 degrees wide (a sky, not a sun)."""
    _lit_world(
        out,
        "bad_wide_distant.usda",
        lambda stage: UsdLux.DistantLight.Define(stage, "/World/Sky").CreateAngleAttr(120.0),
    )


def lux_bad_zero_scale(out: Path) -> None:
    """LUX107: a light hidden by scaling it to zero."""

    def build(stage: Usd.Stage) -> None:
        light = UsdLux.SphereLight.Define(stage, "/World/Hidden")
        light.AddScaleOp().Set(Gf.Vec3f(0.0, 0.0, 0.0))

    _lit_world(out, "bad_zero_scale.usda", build)


LUX_GENERATORS = (
    lux_bad_legacy_intensity,
    lux_bad_portal,
    lux_bad_soft_cone,
    lux_bad_out_of_range,
    lux_bad_wide_distant,
    lux_bad_zero_scale,
)


def generate(out: Path = HERE) -> None:
    """Write every sample stage under `out`."""
    for make in (*GENERATORS, *LUX_GENERATORS):
        make(out)


def main(argv: list[str]) -> int:
    if len(argv) > 1:
        print("usage: python sample_stages/generate.py [OUTPUT_FOLDER]", file=sys.stderr)
        return 2
    out = Path(argv[0]).resolve() if argv else HERE
    generate(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
