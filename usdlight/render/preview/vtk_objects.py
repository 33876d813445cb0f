"""The preview's VTK objects: triangles as vtkPolyData, the unlit and shader actors, textures.

Everything VTK the previews build, lazily imported through `usdlight.render.backend`:
`polydata` (indexed or unrolled triangles, arrays shared with VTK), `unlit_actor` (flat /
Gouraud: float colours per point passed to the fragment shader as a varying, so values above
1 survive), `shader_actor` (route ``phong-shader``: the GLSL of `usdlight.render.preview.glsl`
with its uniforms), `float_texture` (an atlas as RGBA32F texels, no filtering: the shader
filters) and `download_float` (the Float32 framebuffer read back).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from usdlight.render.backend import load_vtk, numpy_support
from usdlight.render.preview.glsl import TexturedTerms
from usdlight.render.preview.triangles import SpecularLobe, View, base_colour, energy_factor
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.shading.scene import RenderScene, ShadingMaterial
from usdlight.shading.texturing import TextureAtlas

__all__ = [
    "MATERIAL_VARYINGS",
    "download_float",
    "float_texture",
    "material_terms",
    "materials_actor",
    "new_actor",
    "pass_through",
    "polydata",
    "shader_actor",
    "unlit_actor",
    "vtk_array",
]


def vtk_array(values: FloatArray, name: str) -> Any:
    """(n, k) values as a float32 VTK array (NaN drawn as 0), sharing the float32 copy's
    memory, or a float32 array's own (`numpy_to_vtk(deep=False)` keeps it alive: the
    caller does not write into it afterwards)."""
    numpy_to_vtk = numpy_support().numpy_to_vtk
    clean = np.ascontiguousarray(values, dtype=np.float32)  # a float32 array as it is
    nan = np.isnan(clean)
    if nan.any():
        clean = np.where(nan, np.float32(0.0), clean)  # never into the caller's array
    arr = numpy_to_vtk(clean, deep=False)
    arr.SetName(name)
    return arr


def polydata(points: FloatArray, triangles: IntArray | None = None) -> Any:
    """Triangles as vtkPolyData: `points` (n, 3) and `triangles` (k, 3) rows of them, or
    unrolled corners (k, 3, 3) with `triangles` None (three points per triangle). The
    points and indices are shared with VTK, not copied (`numpy_to_vtk(deep=False)`)."""
    vtk = load_vtk()
    numpy_to_vtk = numpy_support().numpy_to_vtk
    rows = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if triangles is None:
        connectivity = np.arange(rows.shape[0], dtype=np.int64)
    else:
        connectivity = np.ascontiguousarray(np.asarray(triangles, dtype=np.int64).reshape(-1))
    count = connectivity.shape[0] // 3
    vtk_points = vtk.vtkPoints()
    vtk_points.SetData(numpy_to_vtk(rows, deep=False))
    cells = vtk.vtkCellArray()
    offsets = np.arange(0, 3 * count + 1, 3, dtype=np.int64)
    cells.SetData(numpy_to_vtk(offsets, deep=False), numpy_to_vtk(connectivity, deep=False))
    poly = vtk.vtkPolyData()
    poly.SetPoints(vtk_points)
    poly.SetPolys(cells)
    return poly


def new_actor(poly: Any) -> tuple[Any, Any]:
    vtk = load_vtk()
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputData(poly)
    mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.BackfaceCullingOff()
    prop.FrontfaceCullingOff()
    return actor, mapper


def pass_through(
    actor: Any,
    names: Sequence[str],
    qualifier: str = "",
    fs_extra: str = "",
    flat_names: Sequence[str] = (),
) -> None:
    """Vertex attributes ``<name>In`` -> varyings ``<name>`` in the fragment shader
    (`flat_names` as ``flat`` varyings: the value of each triangle's last corner).

    One replacement per tag and shader: a second one for the same tag would replace it."""
    sp = actor.GetShaderProperty()
    every = [(n, qualifier) for n in names] + [(n, "flat ") for n in flat_names]
    vs_dec = "".join(f"in vec3 {n}In;\n{q}out vec3 {n};\n" for n, q in every)
    vs_impl = "".join(f"  {n} = {n}In;\n" for n, _ in every)
    fs_dec = "".join(f"{q}in vec3 {n};\n" for n, q in every) + fs_extra
    tag_dec, tag_impl = "//VTK::Normal::Dec", "//VTK::Normal::Impl"
    sp.AddVertexShaderReplacement(tag_dec, True, f"{tag_dec}\n{vs_dec}", False)
    sp.AddVertexShaderReplacement(tag_impl, True, f"{tag_impl}\n{vs_impl}", False)
    sp.AddFragmentShaderReplacement(tag_dec, True, f"{tag_dec}\n{fs_dec}", False)


def unlit_actor(
    points: FloatArray, triangles: IntArray | None, colours: FloatArray, flat: bool
) -> Any:
    """Triangles (`polydata`'s arguments) with float colours per point (n, 3), drawn unlit.

    ``flat`` uses a flat varying: one colour per triangle, bit-exact (no interpolation),
    from its last corner (OpenGL's provoking vertex): give unrolled corners."""
    poly = polydata(points, triangles)
    poly.GetPointData().AddArray(vtk_array(colours.reshape(-1, 3), "ulColour"))
    actor, mapper = new_actor(poly)
    mapper.MapDataArrayToVertexAttribute("ulColourIn", "ulColour", 0, -1)
    actor.GetProperty().LightingOff()
    pass_through(actor, ["ulColour"], "flat " if flat else "")
    actor.GetShaderProperty().AddFragmentShaderReplacement(
        "//VTK::Light::Impl", True, "  gl_FragData[0] = vec4(ulColour, 1.0);\n", False
    )
    return actor


def shader_actor(
    points: FloatArray,
    triangles: IntArray | None,
    normals: FloatArray,
    material: ShadingMaterial,
    rs: RenderScene,
    view: View,
    lobe: SpecularLobe,
    energy_normalized: bool,
    code: tuple[str, str],
    table: FloatArray,
    with_base: bool = True,
    texturing: TexturedTerms | None = None,
) -> Any:
    """Triangles of one material (and mesh) lit per fragment by the §5 replacement:
    `polydata`'s `points` and `triangles`, `normals` (n, 3) per point.

    `table` holds the lights (`light_table`); without `with_base` the emission and ambient
    are left out (the later passes of a scene drawn in light batches). With `texturing`
    (`textured_terms`, whose texture coordinates are per corner: give unrolled corners) the
    material's terms are computed per fragment from its textures."""
    poly = polydata(points, triangles)
    pd = poly.GetPointData()
    pd.AddArray(vtk_array(points.reshape(-1, 3) - view.eye[None, :], "ulRel"))
    pd.AddArray(vtk_array(normals.reshape(-1, 3), "ulNormal"))
    names = ["ulRel", "ulNormal"]
    for name, corners in texturing.uvs if texturing is not None else ():
        uvw = np.zeros((corners.shape[0] * 3, 3))
        uvw[:, :2] = corners.reshape(-1, 2)
        pd.AddArray(vtk_array(uvw, name))
        names.append(name)
    actor, mapper = new_actor(poly)
    for name in names:
        mapper.MapDataArrayToVertexAttribute(f"{name}In", name, 0, -1)
    actor.GetProperty().LightingOff()
    decl, body = code
    pass_through(actor, names, fs_extra=decl)
    sp = actor.GetShaderProperty()
    if texturing is not None:
        for sampler, atlas in texturing.textures:
            actor.GetProperty().SetTexture(sampler, float_texture(atlas))
        sp.AddFragmentShaderReplacement(
            "//VTK::TMap::Dec", True, f"//VTK::TMap::Dec\n{texturing.functions}", False
        )
        sp.AddFragmentShaderReplacement(
            "//VTK::Light::Impl", True, texturing.prologue + body, False
        )
        if table.size:
            uniforms = sp.GetFragmentCustomUniforms()
            uniforms.SetUniform1fv("ulL", int(table.size), [float(x) for x in table.reshape(-1)])
        return actor
    sp.AddFragmentShaderReplacement("//VTK::Light::Impl", True, body, False)
    uniforms = sp.GetFragmentCustomUniforms()
    base, kd, ks, exponent = material_terms(material, rs, lobe, energy_normalized, with_base)
    uniforms.SetUniform3f("ulBase", [float(x) for x in base])
    uniforms.SetUniform3f("ulKd", [float(x) for x in kd])
    uniforms.SetUniform3f("ulKs", [float(x) for x in ks])
    uniforms.SetUniformf("ulP", float(exponent))
    if table.size:
        uniforms.SetUniform1fv("ulL", int(table.size), [float(x) for x in table.reshape(-1)])
    return actor


MATERIAL_VARYINGS = ("ulBase", "ulKd", "ulKs", "ulPm")
"""A `materials_actor`'s material terms, per vertex as flat varyings (``ulPm.x`` is the
exponent): the names the fragment code reads as uniforms in a `shader_actor`."""


def material_terms(
    material: ShadingMaterial,
    rs: RenderScene,
    lobe: SpecularLobe,
    energy_normalized: bool,
    with_base: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """What the fragment code reads of a material: ``ulBase`` (emission + c_a k_a, or 0
    without `with_base`), ``ulKd``, ``ulKs`` (the energy factor included) and ``ulP`` (the
    lobe's exponent, 0 when not positive, at most float32's largest)."""
    ks = np.asarray(material.ks, float) * energy_factor(material, lobe, energy_normalized)
    exponent = material.p_blinn if lobe == "blinn" else material.p
    exponent = 0.0 if not exponent > 0.0 else min(exponent, float(np.finfo(np.float32).max))
    base = base_colour(material, rs.ambient) if with_base else np.zeros(3)
    return base, np.asarray(material.kd, float), ks, float(exponent)


def materials_actor(
    points: FloatArray,
    triangles: IntArray,
    normals: FloatArray,
    terms: FloatArray,
    view: View,
    code: tuple[str, str],
    table: FloatArray,
) -> Any:
    """Triangles of many materials in one actor, lit per fragment by the §5 replacement:
    `shader_actor`'s arithmetic with the material's terms per point (`terms` (n, 10): base,
    k_d, k_s, exponent, as `material_terms` gives them) instead of uniforms. Every triangle
    takes its last corner's terms (flat varyings), so the points of one triangle must carry
    its material's (`points` shared only within a material)."""
    poly = polydata(points, triangles)
    pd = poly.GetPointData()
    pd.AddArray(vtk_array(points.reshape(-1, 3) - view.eye[None, :], "ulRel"))
    pd.AddArray(vtk_array(normals.reshape(-1, 3), "ulNormal"))
    exponent = np.zeros((terms.shape[0], 3))
    exponent[:, 0] = terms[:, 9]
    for name, values in zip(
        MATERIAL_VARYINGS, (terms[:, 0:3], terms[:, 3:6], terms[:, 6:9], exponent), strict=True
    ):
        pd.AddArray(vtk_array(values, name))
    actor, mapper = new_actor(poly)
    for name in ("ulRel", "ulNormal", *MATERIAL_VARYINGS):
        mapper.MapDataArrayToVertexAttribute(f"{name}In", name, 0, -1)
    actor.GetProperty().LightingOff()
    decl, body = code
    pass_through(actor, ["ulRel", "ulNormal"], fs_extra=decl, flat_names=MATERIAL_VARYINGS)
    sp = actor.GetShaderProperty()
    sp.AddFragmentShaderReplacement("//VTK::Light::Impl", True, "  float ulP = ulPm.x;" + body,
                                    False)  # fmt: skip
    if table.size:
        uniforms = sp.GetFragmentCustomUniforms()
        uniforms.SetUniform1fv("ulL", int(table.size), [float(x) for x in table.reshape(-1)])
    return actor


def float_texture(atlas: TextureAtlas) -> Any:
    """The atlas as an RGBA float32 vtkTexture: direct scalars (no 8-bit mapping, no sRGB
    decode), no interpolation, no mipmaps; the shader fetches texels and filters them."""
    vtk = load_vtk()
    numpy_to_vtk = numpy_support().numpy_to_vtk
    rows, cols = atlas.texels.shape[:2]
    image = vtk.vtkImageData()
    image.SetDimensions(cols, rows, 1)
    scalars = numpy_to_vtk(np.ascontiguousarray(atlas.texels.reshape(-1, 4)), deep=True)
    scalars.SetName("ulTexels")
    image.GetPointData().SetScalars(scalars)
    texture = vtk.vtkTexture()
    texture.SetInputData(image)
    texture.SetColorModeToDirectScalars()
    texture.InterpolateOff()
    texture.RepeatOff()
    texture.MipmapOff()
    return texture


def download_float(vtk: Any, fb_pass: Any, width: int, height: int) -> FloatArray:
    """(height, width, 4) float32, bottom-up, from the Float32 colour texture (as read: the
    caller converts the three colour channels it keeps, once)."""
    texture = fb_pass.GetColorTexture()
    if texture.GetWidth() != width or texture.GetHeight() != height:
        raise RuntimeError("the float colour buffer has the wrong size")
    comps = int(texture.GetComponents())
    pbo = texture.Download()
    out = np.zeros((height, width, comps), dtype=np.float32)
    if not pbo.Download2D(vtk.VTK_FLOAT, out, [width, height], comps, [0, 0]):
        raise RuntimeError("could not download the float colour buffer")
    if comps < 4:
        out = np.concatenate([out, np.ones((height, width, 4 - comps), np.float32)], axis=2)
    return out
