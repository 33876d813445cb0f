"""The rules of the house on imports, checked on the source of every module of usdlight.

- `usdlight.shading` (the model) imports nothing from `usdlight.render` (the renderers);
- `pxr` only at the USD edges: `stage.py`, `scene/extract` (a module or a package),
  `usd_validation.py`, `fix.py`, `usd_checks.py`;
- VTK (`vtkmodules`, `vtk`, `pyvista`) only inside `usdlight/render/` (the CLI asks
  `usdlight.render.backend.vtk_available` whether the render extra is installed);
- OpenImageIO only in `usdlight/imageio.py`, OpenColorIO only in `usdlight/color.py`.

Every import counts: at module level or inside a function, absolute or relative (resolved),
under `if TYPE_CHECKING:` too, and `importlib.import_module` / `__import__` of a literal
name. The checker itself is tested on small sources written here, so each rule can fail.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Mapping
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGE = REPO / "usdlight"

PXR_EDGES = frozenset(
    {"usdlight/stage.py", "usdlight/usd_validation.py", "usdlight/fix.py", "usdlight/usd_checks.py"}
)
"""The modules that may import pxr, with `scene/extract` (`_pxr_edge`)."""


def module_name(path: str) -> tuple[str, bool]:
    """(dotted module name, is a package) of a repository-relative ``.py`` path."""
    parts = path[: -len(".py")].split("/")
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def imported_modules(source: str, module: str, is_package: bool = False) -> set[str]:
    """Every module the source of `module` imports, by absolute dotted name.

    ``import a.b`` gives a.b; ``from a.b import c`` gives a.b and a.b.c (c may be a module);
    relative imports are resolved against `module`'s package; ``importlib.import_module("x")``
    and ``__import__("x")`` with a literal name give x. Imports anywhere count (functions,
    classes, conditional blocks); text in strings does not."""
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join([*base_parts, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            value = node.args[0].value
            if name in ("import_module", "__import__") and isinstance(value, str):
                found.add(value)
    return found


def package_imports(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Repository-relative path of every module under `root` -> what it imports."""
    out = {}
    for file in sorted(root.rglob("*.py")):
        path = file.relative_to(root.parent).as_posix()
        name, is_package = module_name(path)
        out[path] = imported_modules(file.read_text(encoding="utf-8"), name, is_package)
    return out


def is_within(name: str, prefix: str) -> bool:
    """`name` is the module `prefix` or one of its submodules."""
    return name == prefix or name.startswith(prefix + ".")


def offenders(
    imports: Mapping[str, set[str]], prefix: str, allowed: Callable[[str, str], bool]
) -> list[str]:
    """One line, `path imports name`, for every import of `prefix` (or its submodules)
    that `allowed(path, name)` does not allow."""
    return [
        f"{path} imports {name}"
        for path, names in sorted(imports.items())
        for name in sorted(names)
        if is_within(name, prefix) and not allowed(path, name)
    ]


def _not_shading(path: str, name: str) -> bool:
    return not path.startswith("usdlight/shading/")


def _pxr_edge(path: str, name: str) -> bool:
    in_extract = path == "usdlight/scene/extract.py" or path.startswith("usdlight/scene/extract/")
    return path in PXR_EDGES or in_extract


def _vtk_place(path: str, name: str) -> bool:
    return path.startswith("usdlight/render/")


def _only(module_path: str) -> Callable[[str, str], bool]:
    return lambda path, name: path == module_path


RULES: list[tuple[str, Callable[[str, str], bool]]] = [
    ("usdlight.render", _not_shading),
    ("pxr", _pxr_edge),
    ("vtkmodules", _vtk_place),
    ("vtk", _vtk_place),
    ("pyvista", _vtk_place),
    ("OpenImageIO", _only("usdlight/imageio.py")),
    ("PyOpenColorIO", _only("usdlight/color.py")),
]


@pytest.fixture(scope="module")
def imports() -> dict[str, set[str]]:
    return package_imports()


@pytest.mark.parametrize(("prefix", "allowed"), RULES, ids=[prefix for prefix, _ in RULES])
def test_imports_keep_to_the_house_rules(
    imports: dict[str, set[str]], prefix: str, allowed: Callable[[str, str], bool]
) -> None:
    assert offenders(imports, prefix, allowed) == []


def test_the_edges_are_where_the_rules_say(imports: dict[str, set[str]]) -> None:
    """The allowed importers exist and do import their library (the rules name real files)."""
    assert any(is_within(n, "OpenImageIO") for n in imports["usdlight/imageio.py"])
    assert any(is_within(n, "PyOpenColorIO") for n in imports["usdlight/color.py"])
    assert any(is_within(n, "vtkmodules") for n in imports["usdlight/render/backend.py"])
    assert any(is_within(n, "pxr") for n in imports["usdlight/stage.py"])
    assert any(path.startswith("usdlight/shading/") for path in imports)


# --------------------------------------------------------------------------- the checker


def test_finds_imports_inside_functions_relative_and_by_name() -> None:
    source = '''
"""import pxr  (a docstring is no import)"""
import numpy as np
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import OpenImageIO

def f():
    from ..render.camera import auto_camera
    from . import model
    import vtkmodules.all as vtk
    return importlib.import_module("vtkmodules.util.numpy_support"), __import__("pyvista")
'''
    found = imported_modules(source, "usdlight.shading.texturing")
    assert found >= {
        "numpy",
        "OpenImageIO",
        "usdlight.render.camera",
        "usdlight.render.camera.auto_camera",
        "usdlight.shading",
        "usdlight.shading.model",
        "vtkmodules.all",
        "vtkmodules.util.numpy_support",
        "pyvista",
    }
    assert "pxr" not in found
    assert imported_modules("from . import x", "usdlight.render", is_package=True) >= {
        "usdlight.render.x"
    }


@pytest.mark.parametrize(
    ("path", "source", "prefix"),
    [
        ("usdlight/shading/model.py", "def f():\n    from usdlight.render import camera\n", ""),
        ("usdlight/shading/scene.py", "from ..render.camera import project\n", ""),
        ("usdlight/engine.py", "from pxr import Usd\n", "pxr"),
        ("usdlight/scene/materials/surfaces.py", "import pxr.UsdShade\n", "pxr"),
        ("usdlight/scene/geometry.py", "def f():\n    import vtkmodules.all\n", "vtkmodules"),
        ("usdlight/report/html.py", "import vtk\n", "vtk"),
        ("usdlight/cli.py", "import vtkmodules.vtkRenderingOpenGL2\n", "vtkmodules"),
        ("usdlight/cli.py", "import vtkmodules.vtkRenderingCore\n", "vtkmodules"),
        ("usdlight/shading/gl.py", "import pyvista as pv\n", "pyvista"),
        ("usdlight/textures.py", "import OpenImageIO as oiio\n", "OpenImageIO"),
        ("usdlight/render/images.py", "import PyOpenColorIO as ocio\n", "PyOpenColorIO"),
    ],
)
def test_each_rule_reports_a_violation(path: str, source: str, prefix: str) -> None:
    prefix = prefix or "usdlight.render"
    allowed = dict(RULES)[prefix]
    name, is_package = module_name(path)
    tree = {path: imported_modules(source, name, is_package)}
    assert offenders(tree, prefix, allowed), f"{path}: {source!r} was not reported"


@pytest.mark.parametrize(
    ("path", "source", "prefix"),
    [
        ("usdlight/render/prepare.py", "from usdlight.render.camera import auto_camera\n", ""),
        ("usdlight/scene/extract.py", "from pxr import Usd\n", "pxr"),
        ("usdlight/scene/extract/meshes.py", "from pxr import UsdGeom\n", "pxr"),
        ("usdlight/stage.py", "from pxr import Sdf\n", "pxr"),
        ("usdlight/render/preview/renderer.py", "import vtkmodules.all\n", "vtkmodules"),
        ("usdlight/imageio.py", "import OpenImageIO as oiio\n", "OpenImageIO"),
        ("usdlight/color.py", "import PyOpenColorIO\n", "PyOpenColorIO"),
        ("usdlight/engine.py", "import vtkmodules_extra\n", "vtkmodules"),  # not a submodule
    ],
)
def test_allowed_imports_are_not_reported(path: str, source: str, prefix: str) -> None:
    prefix = prefix or "usdlight.render"
    name, is_package = module_name(path)
    tree = {path: imported_modules(source, name, is_package)}
    assert offenders(tree, prefix, dict(RULES)[prefix]) == []
