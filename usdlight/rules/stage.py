"""STG0xx: the stage as a whole: readable, composed, with its metadata."""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Iterator
from pathlib import PurePath

from usdlight.findings import Finding, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.model import Diagnostic, StageFailure, StageRecord

_ASSET = re.compile(r"Could not open asset @([^@]+)@")
_UNSUPPORTED_FORMAT = "Cannot determine file format"
"""How Sdf words a reference to a file whose format plugin is not in this USD build."""


def _unsupported_format(diag: Diagnostic) -> bool:
    return diag.kind == "composition" and _UNSUPPORTED_FORMAT in diag.message


def _stage_prim(prim: str | None) -> str | None:
    return None if prim in (None, "", "/") else prim


@rule(code="STG001", name="stage-unreadable", target=StageFailure, severity="error")
def stage_unreadable(failure: StageFailure, ctx: RuleContext) -> Iterator[Finding]:
    """A file named as a USD stage cannot be opened.

    ## What it does
    Reports a `.usd/.usda/.usdc/.usdz` file that USD refuses to open: empty, truncated,
    not USD at all, or unreadable for the current user. Linting goes on with the next file.

    ## Why it matters
    Every consumer of the asset (DCCs, renderers, the farm) fails on it. A truncated
    `.usdc` usually means an interrupted copy or publish.

    ## Example
    A zero-byte `asset.usda`, or a text file of notes renamed `asset.usda`.

    ## Fix
    Re-export or re-publish the file; check the copy that produced it finished.
    """
    yield ctx.finding(
        failure.location(),
        f"cannot be opened as a USD stage: {failure.reason}",
        data={"reason": failure.reason},
        fix="Re-export or re-publish the file; check that the copy that produced it finished.",
    )


@rule(code="STG002", name="composition-error", target=StageRecord, severity="error")
def composition_error(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """The stage composes with errors: unresolved sublayers, references or payloads.

    ## What it does
    Reports each composition error USD found while opening the stage (`Pcp` errors such as
    `ErrorInvalidSublayerPath`, `ErrorInvalidAssetPath`, cycles, invalid prim paths),
    one finding per prim with every error on it listed in `data.errors`.

    ## Why it matters
    USD skips what it cannot compose and carries on silently, so the asset renders with
    missing parts: a payload that holds the geometry, a sublayer that holds the lighting.

    ## Example
    ```usda
    #usda 1.0
    (
        subLayers = [@./lighting.usda@]
    )
    ```
    with no `lighting.usda` beside it.

    ## Fix
    Publish the missing file, or correct the asset path (paths are relative to the layer
    that authors them).
    """
    by_prim: dict[str | None, list[Diagnostic]] = defaultdict(list)
    for diag in stage.diagnostics:
        if diag.kind == "composition" and not _unsupported_format(diag):
            by_prim[_stage_prim(diag.prim)].append(diag)
    for prim, diags in by_prim.items():
        first = diags[0].message
        extra = f" (and {len(diags) - 1} more)" if len(diags) > 1 else ""
        yield ctx.finding(
            stage.location(prim),
            f"{first}{extra}",
            data={
                "count": len(diags),
                "errors": [{"type": d.error_type, "message": d.message} for d in diags],
            },
            fix="Publish the missing file or correct the asset path (relative to its layer).",
        )


@rule(
    code="STG003",
    name="stage-metadata-missing",
    target=StageRecord,
    severity="warning",
    options={"required": ["upAxis", "metersPerUnit"]},
)
def stage_metadata_missing(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """The stage does not author `upAxis` or `metersPerUnit` (or authors an unusable value).

    ## What it does
    Checks the root layer for the stage metadata named in `required`, and reports a value
    USD cannot read (for example `metersPerUnit` authored as a float).

    ## Why it matters
    Without them every consumer guesses: USD falls back to Y-up and centimetres, Maya and
    Blender assume their own scene settings, and a Z-up metre asset arrives lying on its
    side at a hundredth of its size. Lights' falloff and sizes scale with the unit too.

    ## Example
    ```usda
    #usda 1.0
    (
        defaultPrim = "World"
    )
    ```

    ## Fix
    Author both on the root layer: `upAxis = "Y"` and `metersPerUnit = 1`.

    ## Options
    - `required` (list of str, default `["upAxis", "metersPerUnit"]`): the metadata keys
      that must be authored; `defaultPrim` may be added.
    """
    meta = stage.meta
    authored = {
        "upAxis": meta.up_axis_authored,
        "metersPerUnit": meta.meters_per_unit_authored,
        "defaultPrim": meta.default_prim is not None,
    }
    missing = [key for key in ctx.option("required") if not authored.get(key, False)]
    problems = list(meta.metadata_errors)
    if not missing and not problems:
        return
    fallbacks = {"upAxis": meta.up_axis, "metersPerUnit": meta.meters_per_unit}
    parts = []
    if missing:
        used = [f"{key} {fallbacks[key]}" for key in missing if key in fallbacks]
        also = f" (USD falls back to {', '.join(used)})" if used else ""
        parts.append(f"{' and '.join(missing)} not authored{also}")
    parts.extend(problems)
    yield ctx.finding(
        stage.location(),
        "; ".join(parts),
        data={"missing": missing, "errors": problems},
        fix='Author them on the root layer, e.g. upAxis = "Y" and metersPerUnit = 1.',
    )


@rule(code="STG004", name="file-format-unsupported", target=StageRecord, severity="warning")
def file_format_unsupported(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """A reference or payload names a file whose format this USD build cannot read.

    ## What it does
    Reports composition arcs to files with no file-format plugin in the running USD, most
    often `.mtlx` documents, which need the usdMtlx plugin that PyPI's usd-core lacks.

    ## Why it matters
    The asset may be fine, but this USD (and so this check) composes those parts as empty:
    the materials they hold are neither checked nor rendered here. A consumer with the same
    build sees the same hole.

    ## Example
    ```usda
    def Material "MaterialX" (
        references = [@./mtlx/standard_surface.mtlx@</MaterialX>]
    )
    {
    }
    ```

    ## Fix
    Nothing to fix in the asset if every consumer has the plugin. Otherwise convert the
    referenced document to USD (for example with `usdcat`) and reference that instead.
    """
    by_prim: dict[str | None, list[Diagnostic]] = defaultdict(list)
    for diag in stage.diagnostics:
        if _unsupported_format(diag):
            by_prim[_stage_prim(diag.prim)].append(diag)
    for prim, diags in by_prim.items():
        assets = sorted({m.group(1) for d in diags for m in [_ASSET.search(d.message)] if m})
        named = ", ".join(f"@{a}@" for a in assets) or diags[0].message
        suffixes = sorted({PurePath(a).suffix or a for a in assets})
        yield ctx.finding(
            stage.location(prim),
            f"{named}: this USD build has no file format plugin for "
            f"{', '.join(suffixes) or 'the referenced file'}; the arc composes as empty",
            data={"count": len(diags), "errors": [d.message for d in diags]},
            fix="Convert the referenced file to USD, or use a USD build with its plugin.",
        )


_MISSING_BINDING_API = "Found material bindings on prim"
"""USD's warning about bindings without MaterialBindingAPI: MAT209 reports it per prim."""


@rule(code="STG005", name="usd-diagnostic", target=StageRecord, severity="warning")
def usd_diagnostic(stage: StageRecord, ctx: RuleContext) -> Iterator[Finding]:
    """USD itself raised a warning or an error while opening or reading the stage.

    ## What it does
    Collects USD's own diagnostics (normally printed to the terminal and lost in logs) that
    no other rule covers, for example a deprecated `.usdc` version or a schema USD cannot
    apply (bindings without `MaterialBindingAPI` are MAT209's). Errors are reported as
    errors, warnings as warnings, status messages as info; one finding lists them all in
    `data.diagnostics`.

    ## Why it matters
    USD's warnings predict tomorrow's breakage: deprecated crate versions will stop loading
    in a future USD.

    ## Example
    `Asset @suzanne.usdc@ has deprecated version 0.7.0. Future versions of USD will not be
    able to read it.`

    ## Fix
    Follow USD's message: re-save old crate files with a current `usdcat`.
    """
    diags = [
        d
        for d in stage.diagnostics
        if d.kind != "composition" and not d.message.startswith(_MISSING_BINDING_API)
    ]
    if not diags:
        return
    worst = (
        Severity.ERROR
        if any(d.kind == "error" for d in diags)
        else Severity.WARNING
        if any(d.kind == "warning" for d in diags)
        else Severity.INFO
    )
    extra = f" (and {len(diags) - 1} more)" if len(diags) > 1 else ""
    yield ctx.finding(
        stage.location(),
        f"USD reported: {diags[0].message}{extra}",
        data={
            "count": len(diags),
            "diagnostics": [{"kind": d.kind, "message": d.message} for d in diags],
        },
        severity=worst,
        fix="Follow USD's message (re-save deprecated files, apply the API schemas it names).",
    )
