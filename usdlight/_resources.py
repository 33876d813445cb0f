"""Where the files usdlight ships beside its code are: the UsdValidation plugin and the
JSON Schemas.

Both stay at the repository root (`validators/usdlightValidators/`, `schemas/`) and are
mapped into the install by pyproject.toml's `[tool.setuptools.package-dir]`: the plugin is
the top-level package `usdlightValidators` (UsdValidation imports a Python plugin by its
"Name", so that name must be importable as it is), the schemas are `usdlight._schemas`.
Editable and wheel installs alike find them through the import system; nothing here
imports pxr, and the plugin's folder is found without running its `__init__.py` (which
registers the validators).
"""

from __future__ import annotations

import importlib.util
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

PLUGIN_PACKAGE = "usdlightValidators"
"""The plugin's package: its folder holds plugInfo.json (put that folder on
`PXR_PLUGINPATH_NAME`)."""
SCHEMAS_PACKAGE = "usdlight._schemas"


class ResourceError(RuntimeError):
    """An install that lacks a file usdlight ships (a broken or partial install)."""


def plugin_dir() -> Path:
    """The folder of the `usdlightValidators` plugin (it holds plugInfo.json)."""
    try:
        spec = importlib.util.find_spec(PLUGIN_PACKAGE)
    except (ImportError, ValueError):
        spec = None
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    if not locations:
        raise ResourceError(
            f"the {PLUGIN_PACKAGE} plugin is not installed with usdlight (reinstall usdlight)"
        )
    return Path(locations[0]).resolve()


def schemas_dir() -> Traversable:
    """The folder of usdlight's schemas (`<name>.schema.json`, `junit.xsd`)."""
    try:
        return resources.files(SCHEMAS_PACKAGE)
    except ModuleNotFoundError:
        raise ResourceError(
            f"{SCHEMAS_PACKAGE} is not installed with usdlight (reinstall usdlight)"
        ) from None
