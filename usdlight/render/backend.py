"""The VTK back end: how the renderers load VTK, and whether it is installed.

VTK (`vtkmodules`, the `render` extra) is imported only inside `usdlight.render`, and only
inside functions, so that linting never loads it. Before the first window, the EGL window
(`vtkEGLRenderWindow`: off-screen, no X server probed) is chosen unless the environment
already names one in ``VTK_DEFAULT_OPENGL_WINDOW``. `vtk_available` is the probe the CLI
asks before it renders.
"""

from __future__ import annotations

import importlib
import os
from typing import Any, Final

__all__ = ["EGL_WINDOW", "load_vtk", "numpy_support", "use_egl_window", "vtk_available"]

EGL_WINDOW: Final = "vtkEGLRenderWindow"
_WINDOW_ENV: Final = "VTK_DEFAULT_OPENGL_WINDOW"


def use_egl_window() -> None:
    """Choose the EGL window for the windows VTK creates from now on (unless the environment
    names another)."""
    os.environ.setdefault(_WINDOW_ENV, EGL_WINDOW)


def load_vtk() -> Any:
    """`vtkmodules.all`, imported on first use, with the EGL window chosen first."""
    use_egl_window()
    import vtkmodules.all as vtk

    return vtk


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
