"""RenderScene -> image through VTK off-screen: flat, true Gouraud and per-pixel Phong.

The fast previews of a stage, drawn by VTK (OpenGL2, EGL, Mesa llvmpipe here) and compared
with the exact float64 reference renderer. What VTK does by itself, and where that differs
from the lecture's model, is in `docs/rendering.md`; this package sidesteps every difference:

- ``flat``: the model (`usdlight.shading.model`) evaluated once per source polygon, at its
  centroid with its face normal, in float64; drawn unlit, one colour per triangle (a
  ``flat`` varying). VTK's own flat shading lights per fragment and is not used.
- ``gouraud``: the model evaluated in float64 at every triangle corner (authored normals),
  drawn unlit with the colours interpolated across the triangle (perspective-correct, as
  the G-buffer's barycentrics). VTK's own "Gouraud" is per-pixel Phong and is not used.
- ``phong``: lighting per fragment on the GPU. When every light, material and option can be
  said exactly with stock ``vtkLight``/``vtkProperty`` (directional, point, spot below 90°,
  exponents up to 128, falloff floor never reached, the Phong lobe, no light linking),
  VTK's own Phong shader draws it (route ``phong-vtk``). Otherwise (90° disk/rect spots, the
  falloff floor, Blinn, split diffuse/specular scales, exponents above 128, p = 0, light
  links, an orthographic camera with a glossy material, more than `VTK_STOCK_MAX_LIGHTS`
  lights) a fragment-shader replacement at ``//VTK::Light::Impl`` evaluates docs/model.md §5
  with every guard of `usdlight.shading.model`, in float32 (route ``phong-shader``), the
  lights in a uniform table; above `SHADER_MAX_LIGHTS` lights it draws several passes
  into a Float32 buffer and sums them.

Textured terms (`ShadingMaterial.textures`, `usdlight.shading.texturing`): ``flat`` looks
them up once per polygon (at the mean of its corners' texture coordinates), ``gouraud`` at
every corner before lighting it, ``phong`` per fragment: the linearized float32 texels are
uploaded as an RGBA32F texture (direct scalars: no 8-bit mapping, no sRGB decode, no
mipmaps) and the fragment shader repeats the sampler's arithmetic (UsdTransform2d, UDIM tile,
wrap, bilinear weights between `texelFetch`-ed texels, scale and bias), so it filters exactly
as the reference does rather than with the GPU's fixed-point filter. A scene with a textured
material takes the shader route under ``auto``.

Colours travel as float vertex attributes, never as VTK scalars (those go through RGBA8), so
values above 1 survive until the framebuffer. Every mode draws into a Float32 framebuffer
(``float_output``, the default: a `vtkFramebufferPass` with a Float32 colour texture, read
back as float32) and the image is returned linear and unrounded; the display encoding
(exposure, then OpenColorIO's view transform, then the one rounding to 8 bits) is applied
afterwards in numpy/OCIO by `usdlight.render.images.to_display`, exactly as for the
reference. Reading the RGBA8 buffer instead (``float_output=False``) would clamp to [0, 1]
and round to 1/255 *linear*, which in dark tones is several display steps: it bands every
shadow (docs/rendering.md §2 has the measured cost and gain of the float buffer). Lighting
is two-sided as in VTK: a triangle seen from the back (``gl_FrontFacing``; the winding as
seen by the camera in numpy) has its normals flipped.

Every render is deterministic: no MSAA, no FXAA, no light kit, no automatic headlight, a
fixed window size, the scene's camera; repeated renders are byte-identical.
VTK is imported inside functions only, through `usdlight.render.backend`.

The package, one idea per module:

- `renderer`: `PreviewRenderer` / `render_preview`, the route choice, drawing and readback;
- `triangles`: what every route draws (the triangles concatenated, the view, the lights);
- `colours`: the float64 colours of ``flat`` and ``gouraud`` (`flat_colours`,
  `gouraud_colours`);
- `stock`: route ``phong-vtk`` (`vtk_light_losses`: what stock VTK can say; its actors
  and lights);
- `glsl`: route ``phong-shader``'s GLSL (the §5 lighting, the light table, the sampler);
- `vtk_objects`: the VTK objects the routes build (polydata, actors, textures, readback).
"""

from __future__ import annotations

from usdlight.render.preview.colours import flat_colours, gouraud_colours
from usdlight.render.preview.renderer import (
    MODES,
    SHADER_MAX_LIGHTS,
    VTK_STOCK_MAX_LIGHTS,
    Mode,
    PhongRoute,
    PreviewRenderer,
    render_preview,
)
from usdlight.render.preview.stock import (
    VTK_MAX_EXPONENT,
    VTK_POINT_CONE_DEG,
    VTK_SPECULAR_FLOOR,
    VTK_SPOT_LIMIT_DEG,
    vtk_light_losses,
)
from usdlight.render.preview.triangles import FALLBACK_KD, SpecularLobe

__all__ = [
    "FALLBACK_KD",
    "MODES",
    "SHADER_MAX_LIGHTS",
    "VTK_MAX_EXPONENT",
    "VTK_POINT_CONE_DEG",
    "VTK_SPECULAR_FLOOR",
    "VTK_SPOT_LIMIT_DEG",
    "VTK_STOCK_MAX_LIGHTS",
    "Mode",
    "PhongRoute",
    "PreviewRenderer",
    "SpecularLobe",
    "flat_colours",
    "gouraud_colours",
    "render_preview",
    "vtk_light_losses",
]
