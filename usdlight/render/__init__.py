"""Images of a RenderScene: the exact float64 reference, VTK previews, cameras and files.

`camera` and `images` are pure numpy / OpenImageIO / OpenColorIO; `gbuffer`, `reference`
and `preview` use VTK, imported inside their functions only.
"""
