"""GitHub Actions workflow commands: one annotation per finding, then a plain summary line.

`::error file=geo/bad.usda,title=GEO301 mesh-normals-not-unit::3 of 8 normals are not unit
length (prim /World/Tri, property normals)`. USD has no line numbers, so annotations attach
to the file. Escaping follows @actions/core: property values escape `%`, CR, LF, `:` and
`,`; the message escapes `%`, CR and LF. Other control characters are dropped.
"""

from __future__ import annotations

import re

from usdlight.findings import Finding, Report, Severity
from usdlight.report.text import summary_line

_CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
"""Control characters other than tab, CR and LF: stripped, so no escape sequence reaches
the log viewer."""

COMMANDS = {Severity.ERROR: "error", Severity.WARNING: "warning", Severity.INFO: "notice"}


def escape_data(text: str) -> str:
    """A command's message: `%`, CR and LF percent-encoded (`%` first), other control
    characters dropped."""
    return _CONTROL.sub("", text).replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def escape_property(text: str) -> str:
    """A command property value: as `escape_data`, plus `:` and `,`."""
    return escape_data(text).replace(":", "%3A").replace(",", "%2C")


def _where(f: Finding) -> str:
    loc = f.location
    if loc.prim is None:
        return ""
    if loc.property:
        return f" (prim {loc.prim}, property {loc.property})"
    return f" (prim {loc.prim})"


def annotation(f: Finding, stage: str) -> str:
    """One `::error|warning|notice file=...,title=...::message` line for `f` in `stage`."""
    file = escape_property(stage.replace("\\", "/"))
    title = escape_property(f"{f.code} {f.name}")
    return (
        f"::{COMMANDS[f.severity]} file={file},title={title}::{escape_data(f.message + _where(f))}"
    )


def render_github(report: Report) -> str:
    """The report as GitHub Actions annotations, one line per finding (report order), a
    warning per truncated stage, and a last line that is not a command."""
    lines: list[str] = []
    for result in report.stages:
        lines.extend(annotation(f, result.stage) for f in result.findings)
        if result.truncated:
            file = escape_property(result.stage.replace("\\", "/"))
            lines.append(
                f"::warning file={file},title=usdlight::"
                + escape_data(
                    "more findings were cut by max-findings: this stage's list is incomplete"
                )
            )
    lines.append(f"usdlight: {summary_line(report)}")
    return "\n".join(lines) + "\n"
