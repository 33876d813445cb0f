"""Run OpenUSD's own validators (usd-core's `UsdValidation`) on a stage: pxr-free records.

`validation_records(stage, stage_dir)` runs, in one `ValidationContext`, every validator
the registry knows (`ValidationRegistry.GetAllValidatorMetadata()`: usd-core's plugins and
any other plugin on `PXR_PLUGINPATH_NAME`, so a validator a new usd-core ships runs with no
change here), except

* suites (their members are listed, and run, on their own),
* usdlight's own (`usdlight:*`, `usdlightValidators:*`: they are usdlight's rules),
* those a usdlight rule covers (`usdlight.rules.usd.COVERED`: no double reports; single
  errors a rule covers, `COVERED_ERRORS`, are dropped after the run),
* those in `SKIPPED` (too slow on large meshes for what they find).

Each error becomes one `UsdValidationRecord` (validator, error name, severity, message,
sites); `usdlight.rules.usd` turns them into USD4xx findings. A validator that raises is
re-run alone so that the others' errors survive; its failure is a record of its own (an
error whose name is `ValidatorFailed`), never a traceback.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pxr import Sdf, Usd, UsdValidation

from usdlight.rules.usd import COVERED, EXCLUDED_PREFIXES, code_for
from usdlight.scene.model import UsdValidationRecord
from usdlight.stage import layer_label, pxr_str, pxr_text, trapped_diagnostics
from usdlight.wording import exception_line

SKIPPED: dict[str, str] = {}
"""Validators not run, with the reason (measured on the 1M-triangle benchmark mesh)."""

UNBINDING = ("usdShadeValidators:MaterialBindingCollectionValidator", "InvalidMaterialCollection")
"""(validator, error) reported for a direct `material:binding` with no target. That is what
`UsdShade.MaterialBindingAPI.UnbindDirectBinding` authors (`rel material:binding = None`):
the documented way to clear an inherited binding, not a defect. Such errors are dropped;
the same error on a collection binding without its two targets is reported (USD413)."""

FAILED = "ValidatorFailed"
"""The error name of a record standing for a validator that raised."""

_SEVERITY = {
    UsdValidation.ValidationErrorType.Error: "error",
    UsdValidation.ValidationErrorType.Warn: "warning",
    UsdValidation.ValidationErrorType.Info: "info",
}


def validator_names() -> tuple[str, ...]:
    """The validators `validation_records` runs, sorted."""
    registry = UsdValidation.ValidationRegistry()
    names = {
        str(m.name)
        for m in registry.GetAllValidatorMetadata()
        if not m.isSuite
        and not str(m.name).startswith(EXCLUDED_PREFIXES)
        and str(m.name) not in COVERED
        and str(m.name) not in SKIPPED
    }
    return tuple(sorted(names))


def _strongest_layer(stage: Usd.Stage, prim: str | None, prop: str | None) -> Any:
    """The layer of the strongest spec of the site (a property's, else its prim's), or None."""
    obj = stage.GetPrimAtPath(prim) if prim else None
    if obj is None or not obj.IsValid():
        return None
    if prop:
        attr = obj.GetProperty(prop)
        stack = attr.GetPropertyStack() if attr.IsValid() else []
    else:
        stack = obj.GetPrimStack()
    return stack[0].layer if stack else None


def _record(error: Any, stage: Usd.Stage, stage_dir: Path | None) -> UsdValidationRecord:
    validator = error.GetValidator()
    name = str(validator.GetMetadata().name) if validator is not None else ""
    prims: list[str] = []
    prop: tuple[str, str] | None = None
    layer: str | None = None
    sites: list[str] = []
    for site in error.GetSites():
        if site.IsProperty():
            path = site.GetProperty().GetPath()
            prop = prop or (pxr_str(path.GetPrimPath()), pxr_str(path.name))
            sites.append(pxr_str(path))
        elif site.IsPrim():
            prims.append(pxr_str(site.GetPrim().GetPath()))
            sites.append(prims[-1])
        spec = site.GetPropertySpec() or site.GetPrimSpec()
        if spec is not None:
            path = spec.path
            if path.IsPropertyPath() and prop is None:
                prop = (pxr_str(path.GetPrimPath()), pxr_str(path.name))
            elif path.IsPrimPath() and not prims:
                prims.append(pxr_str(path))
            sites.append(pxr_str(path))
        site_layer = site.GetLayer()
        if site_layer is not None and layer is None:
            layer = layer_label(site_layer, stage_dir)
            if spec is None and not site.IsPrim() and not site.IsProperty():
                sites.append(str(site_layer.identifier if layer is None else layer))
    prim = (
        prop[0]
        if prop
        else (max(prims, key=lambda p: Sdf.Path(p).pathElementCount) if prims else None)
    )
    if layer is None:
        layer = layer_label(_strongest_layer(stage, prim, prop[1] if prop else None), stage_dir)
    return UsdValidationRecord(
        validator=name,
        error_name=str(error.GetName()),
        severity=_SEVERITY.get(error.GetType(), "error"),
        message=" ".join(pxr_text(error.GetMessage).split()),
        prim=prim,
        property=prop[1] if prop else None,
        layer=layer,
        sites=tuple(dict.fromkeys(sites)),
    )


def _unbinding(stage: Usd.Stage, record: UsdValidationRecord) -> bool:
    """An UNBINDING error on a direct binding relationship without targets."""
    if (record.validator, record.error_name) != UNBINDING or not record.prim:
        return False
    name = record.property or ""
    if not name.startswith("material:binding") or name.startswith("material:binding:collection"):
        return False
    prim = stage.GetPrimAtPath(record.prim)
    if not prim or not prim.IsValid():
        return False
    rel = prim.GetRelationship(name)
    return bool(rel) and not rel.GetTargets()


def _validate(stage: Usd.Stage, validators: Iterable[Any]) -> list[Any]:
    """The validators' errors. The Tf warnings some post on the way (usdUtils' asset
    localization re-resolving every dependency) are trapped and dropped: the stage's own
    diagnostics are STG findings already, read once when it was opened."""
    with trapped_diagnostics():
        return list(UsdValidation.ValidationContext(list(validators)).Validate(stage))


def validation_records(stage: Usd.Stage, stage_dir: Path | None) -> tuple[UsdValidationRecord, ...]:
    """Every error OpenUSD's validators (but the excluded ones) report on `stage`, sorted.

    Extraction calls it only when the USD4xx rules are linted (`scene.model.Reads`'s
    `usd_validation`): not, for one, inside a UsdValidation run of usdlight's validators
    (`usdlight.usd_validation`), which re-exports no USD4xx rule."""
    registry = UsdValidation.ValidationRegistry()
    validators = [registry.GetOrLoadValidatorByName(n) for n in validator_names()]
    validators = [v for v in validators if v is not None]
    records: list[UsdValidationRecord] = []
    try:
        errors = _validate(stage, validators)
    except Exception:  # one validator raised: run each alone, to keep the others' errors
        errors = []
        for validator in validators:
            try:
                errors += _validate(stage, [validator])
            except Exception as exc:
                records.append(
                    UsdValidationRecord(
                        validator=str(validator.GetMetadata().name),
                        error_name=FAILED,
                        severity="error",
                        message=f"the validator failed: {exception_line(exc)}",
                    )
                )
    made = (_record(e, stage, stage_dir) for e in errors if not e.HasNoError())
    records += (  # covered ones are usdlight's rules'; unbindings are not defects
        r for r in made if code_for(r) is not None and not _unbinding(stage, r)
    )
    if stage_dir is not None:  # messages name layers by absolute path: make them relative
        prefix = f"{stage_dir.resolve()}{os.sep}"
        records = [dataclasses.replace(r, message=r.message.replace(prefix, "")) for r in records]
    return tuple(
        sorted(
            set(records),
            key=lambda r: (r.validator, r.prim or "", r.property or "", r.error_name, r.message),
        )
    )
