"""Pure numpy shading: the docs/model.md §5 equation and the data every renderer draws.

- `model`: the equation (`shade`), with every guard of §5, in float64;
- `scene`: what a renderer draws (`RenderScene`: triangles, `ShadingMaterial`, lights, the
  camera), built by `usdlight.render.prepare`;
- `texturing`: textures looked up per shading point (the one sampler of every renderer);
- `analytic`: closed-form surfaces (sphere, torus): exact ray hits and normals, their UV
  tessellations, and the closed-form image the tessellation sweep measures against.

The model knows no renderer: nothing here imports `usdlight.render` (tests/test_layering.py).
"""
