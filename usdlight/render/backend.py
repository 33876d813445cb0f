"""The VTK back end: how the renderers load VTK, and whether it is installed.

VTK (`vtkmodules`, the `render` extra) is imported only inside `usdlight.render`, and only
inside functions, so that linting never loads it. Before the first window, the EGL window
(`vtkEGLRenderWindow`: off-screen, no X server probed) is chosen unless the environment
already names one in ``VTK_DEFAULT_OPENGL_WINDOW``. `vtk_available` is the probe the CLI
asks before it renders.

`load_vtk` imports only the modules the renderers use (`VTK_MODULES`), not `vtkmodules.all`:
that one loads some 150 libraries the previews never touch, which costs more than drawing a
million triangles. The namespace it returns looks a name up in those modules, in order, so
``vtk.vtkRenderer`` reads as before.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType
from typing import Any, Final

__all__ = [
    "EGL_WINDOW",
    "VTK_MODULES",
    "load_vtk",
    "numpy_support",
    "use_egl_window",
    "vtk_available",
]

EGL_WINDOW: Final = "vtkEGLRenderWindow"
_WINDOW_ENV: Final = "VTK_DEFAULT_OPENGL_WINDOW"
VTK_MODULES: Final = (
    "vtkmodules.vtkCommonCore",  # arrays, vtkPoints, VTK_FLOAT
    "vtkmodules.vtkCommonDataModel",  # vtkPolyData, vtkCellArray, vtkImageData
    "vtkmodules.vtkRenderingCore",  # window, renderer, actor, mapper, camera, light, texture
    "vtkmodules.vtkRenderingOpenGL2",  # the OpenGL back end (EGL window), passes, textures
)
"""What the renderers draw with. `vtkRenderingOpenGL2` must be loaded before the first
window: it registers the OpenGL implementations the `vtkRenderingCore` factories return."""


class _Vtk:
    """The names of `VTK_MODULES`, looked up in order (``vtk.vtkActor``, ``vtk.VTK_FLOAT``)."""

    def __init__(self, modules: tuple[ModuleType, ...]) -> None:
        self._modules = modules

    def __getattr__(self, name: str) -> Any:
        for module in self._modules:
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(f"{name} is in none of {', '.join(VTK_MODULES)}")


def use_egl_window() -> None:
    """Choose the EGL window for the windows VTK creates from now on (unless the environment
    names another)."""
    os.environ.setdefault(_WINDOW_ENV, EGL_WINDOW)


def load_vtk() -> Any:
    """The renderers' VTK (`VTK_MODULES` as one namespace), imported on first use, with the
    EGL window chosen first."""
    use_egl_window()
    return _Vtk(tuple(importlib.import_module(m) for m in VTK_MODULES))


def numpy_support() -> Any:
    """`vtkmodules.util.numpy_support` (after `load_vtk`)."""
    load_vtk()
    return importlib.import_module("vtkmodules.util.numpy_support")


def vtk_available() -> bool:
    """Whether VTK's rendering modules can be imported (the render extra is installed)."""
    try:
        importlib.import_module("vtkmodules.vtkRenderingCore")
    except ImportError:
        return False
    return True
