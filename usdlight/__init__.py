"""usdlight: USD asset and shading validation against the classic local-illumination model."""

from __future__ import annotations

__version__ = "0.1.0"

from usdlight.api import NormalizedScene, lint_stage, normalize
from usdlight.config import Config, ConfigError, load_config
from usdlight.findings import Finding, Location, Report, Severity, StageResult

__all__ = [
    "Config",
    "ConfigError",
    "Finding",
    "Location",
    "NormalizedScene",
    "Report",
    "Severity",
    "StageResult",
    "__version__",
    "lint_path",
    "lint_stage",
    "load_config",
    "normalize",
]


def lint_path(*paths: str, config: Config | None = None, time: float | None = None) -> Report:
    """Lint stage files and folders (searched recursively) and return the report."""
    from usdlight.engine import lint_paths

    return lint_paths(paths, config, time)
