"""The rule registry. Importing this package registers every rule family."""

from __future__ import annotations

from usdlight.rules import geometry, internal, lights, materials, stage, usd  # noqa: F401  (registration by import)
from usdlight.rules.base import CODE_PATTERN, Rule, registered

__all__ = ["CODE_PATTERN", "Rule", "all_rules", "get"]


def all_rules() -> tuple[Rule, ...]:
    """Every rule, sorted by code."""
    return tuple(sorted(registered().values(), key=lambda r: r.code))


def get(code: str) -> Rule | None:
    """The rule with `code` (case-insensitive), or None."""
    return registered().get(code.upper())


def by_name(name: str) -> Rule | None:
    """The rule whose kebab-case name is `name`, or None."""
    return next((r for r in registered().values() if r.name == name), None)
