"""Findings and reports: the frozen data every rule produces and every output format reads."""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

JSONValue = Any
"""A value that `json.dumps` accepts (kept loose: mypy has no recursive JSON type)."""


class Severity(enum.StrEnum):
    """How bad a finding is. Maps to UsdValidation Error / Warn / Info."""

    ERROR = "error"
    WARNING = "warning"
    INFO = "info"

    @property
    def rank(self) -> int:
        """2 for error, 1 for warning, 0 for info (higher is worse)."""
        return _RANK[self]

    def at_least(self, other: Severity) -> bool:
        """True when this severity is `other` or worse."""
        return self.rank >= other.rank


_RANK = {Severity.ERROR: 2, Severity.WARNING: 1, Severity.INFO: 0}


@dataclass(frozen=True, slots=True)
class Location:
    """Where a finding points: a prim, optionally one of its properties, and the layer."""

    prim: str | None = None
    """Sdf path such as "/World/Tri"; None means the stage or layer as a whole."""
    property: str | None = None
    """Property name such as "normals" or "inputs:diffuseColor"."""
    layer: str | None = None
    """Identifier of the layer that authored the opinion, relative to the stage file's folder."""

    def to_dict(self) -> dict[str, str | None]:
        return {"prim": self.prim, "property": self.property, "layer": self.layer}


@dataclass(frozen=True, slots=True)
class Finding:
    """One problem on one prim (summarised: counts live in `data`)."""

    code: str
    name: str
    severity: Severity
    message: str
    location: Location
    fix: str | None = None
    data: Mapping[str, JSONValue] = field(default_factory=dict)

    def sort_key(self) -> tuple[str, str, str, str, str]:
        loc = self.location
        return (loc.prim or "", loc.property or "", self.code, loc.layer or "", self.message)

    def to_dict(self) -> dict[str, JSONValue]:
        return {
            "code": self.code,
            "name": self.name,
            "severity": str(self.severity),
            "message": self.message,
            "location": self.location.to_dict(),
            "fix": self.fix,
            "data": dict(self.data),
        }


def sort_findings(findings: Iterable[Finding]) -> tuple[Finding, ...]:
    """Deterministic order: prim, property, code, layer, message."""
    return tuple(sorted(findings, key=Finding.sort_key))


@dataclass(frozen=True, slots=True)
class StageResult:
    """The findings of one stage file."""

    stage: str
    """The path as the user gave it (or as found under a folder they gave)."""
    findings: tuple[Finding, ...]
    truncated: bool = False

    def fails(self, fail_on: Severity = Severity.ERROR) -> bool:
        """True when any finding is at `fail_on` or worse (what blocks a publish)."""
        return any(f.severity.at_least(fail_on) for f in self.findings)

    def to_dict(self) -> dict[str, JSONValue]:
        out: dict[str, JSONValue] = {
            "stage": self.stage,
            "findings": [f.to_dict() for f in self.findings],
        }
        if self.truncated:
            out["truncated"] = True
        return out


@dataclass(frozen=True, slots=True)
class Report:
    """The result of one `lint` run over one or more stages."""

    stages: tuple[StageResult, ...]
    tool_version: str

    def counts(self) -> dict[Severity, int]:
        out = dict.fromkeys(Severity, 0)
        for result in self.stages:
            for f in result.findings:
                out[f.severity] += 1
        return out

    @property
    def findings(self) -> tuple[Finding, ...]:
        return tuple(f for r in self.stages for f in r.findings)

    def fails(self, fail_on: Severity) -> bool:
        """True when any finding is at `fail_on` or worse (exit code 1)."""
        return any(f.severity.at_least(fail_on) for f in self.findings)

    def to_dict(self) -> dict[str, JSONValue]:
        counts = self.counts()
        return {
            "schema": "usdlight.report/1",
            "tool": {"name": "usdlight", "version": self.tool_version},
            "summary": {
                "error": counts[Severity.ERROR],
                "warning": counts[Severity.WARNING],
                "info": counts[Severity.INFO],
                "stages": len(self.stages),
            },
            "stages": [r.to_dict() for r in self.stages],
        }
