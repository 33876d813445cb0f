"""usdlight's rules as OpenUSD validators: findings through `pxr.UsdValidation` alone.

Two ways in, one set of validators per process:

* **Explicit** (no environment setup): `usdlight.usd_validation.register()` registers one
  validator per rule, named `usdlight:<PascalName>` (`usdlight:MeshNormalsNotUnit`).
* **Lazy plugin**: put the folder `usdlight plugin-path` prints on `PXR_PLUGINPATH_NAME`
  (nothing else: the plugin is installed with usdlight as the top-level package
  `usdlightValidators`, from `validators/usdlightValidators` in the repository, see
  `usdlight._resources`). The registry reads `plugInfo.json` at
  startup and imports the `usdlightValidators` module the first time one of its validators
  is asked for. UsdValidation names plugin validators `<plugin name>:<key>`, so these are
  `usdlightValidators:<PascalName>`. When the plugin is on the path, `register()` registers
  the task functions under those plugin names instead, so a process never holds both sets
  (a keyword query would otherwise run every rule twice).

Every validator carries the keywords `usdlight` and `usdlight:<FAMILY>` (`usdlight:GEO`),
doc = the rule's summary line, and is a **stage** validator: UsdValidation rejects
`schemaTypes` on stage validators, and usdlight's lights and materials are normalized for
the whole scene, so a prim task would buy nothing but a second traversal
(`Validator.Validate(prim)` on these validators returns no errors; validate the stage).
A stage is read and linted once per validation run: the first usdlight validator to run
on a stage extracts it and lints every rule, each rule on its own so that a crash is
charged to that rule; the others take their rule's share. A run ends when every usdlight
validator has answered for the stage, when one asks a second time, or when the stage
changes (`_StageRuns` states the rule and keeps the runs). A time range of one
time code lints at that time; any other range (the default) lints usdlight's default
time (the default value, else the first sample).

Errors: name = rule code, type Error / Warn / Info from the finding's severity (after the
overrides of the `[tool.usdlight]` found above the root layer's file, or the working
directory's for an in-memory stage), one site = the finding's property, else its prim,
else the stage (with the finding's layer when it is one of the stage's layers), message =
the finding's message. A finding on a prim the stage does not compose (a material of a
referenced `.mtlx` document, which usd-core composes as empty and usdlight reads with
MaterialX) is sited at its nearest ancestor on the stage (the prim that references the
document: a site must be an object of the stage), and its message ends with
`(at <the finding's prim>)`. The identifier is `usdlight:MeshNormalsNotUnit.GEO301`
(explicit) or `usdlightValidators:MeshNormalsNotUnit.GEO301` (plugin).

Never silent: UsdValidation re-raises a Python task's exception at the Python caller (one
raising validator makes `ValidationContext.Validate` raise and lose every other validator's
errors) and C++ callers get a Tf error and no errors. So nothing escapes a task here: a rule
that raises, and a stage that cannot be read, come back as `INT000` errors of the
validator(s) concerned; an invalid `[tool.usdlight]` comes back as a `ConfigError` error.
Two rules have no validator: STG001 (UsdValidation only ever sees a stage that opened) and
INT000 itself (reported by each validator under its own name).

Fixers (usd-core >= 26.11 has Python fixers): the validators of the codes `usdlight fix`
repairs (`usdlight.fix.FIXABLE`) carry a `RepairNormals` fixer for their error. It authors
`usdlight.scene.repair.repair_normals` on the mesh into the **edit target it is given**
(normally `stage.GetEditTarget()`): `primvars:normals` (which wins over `normals`) with its
interpolation, and a blocked `primvars:normals:indices` when the normals were indexed. One
application repairs everything `repair_normals` finds on that mesh (as `usdlight fix`
does, with the same convergence check). It never flips `orientation`: a GEO304 whose
likely cause is the winding has no fixer that applies (`usdlight fix --flip-orientation`
is the tool for it). It refuses instance proxies, time-sampled normals, edit targets
outside the stage's local layer stack and edit targets weaker than the layer holding the
normals. Note that
`ValidationFixer.ApplyFix` in 26.11 **saves the edit target's layer** after a successful
fix: target an override layer (a file that sublayers the asset, as `usdlight fix` writes)
to keep the asset untouched; with an anonymous layer the edit is made and the save raises.

`python -m usdlight.usd_validation` rewrites the plugin's `plugInfo.json` (in a checkout,
`validators/usdlightValidators/plugInfo.json`; `--check` only compares).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import sys
import threading
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pxr import Sdf, Tf, Usd, UsdGeom, UsdValidation, Vt

from usdlight._resources import plugin_dir
from usdlight.analysis import stage_analysis
from usdlight.config import Config, ConfigError, load_config
from usdlight.engine import crash_finding, lint_analysis, reads_of, selected_rules
from usdlight.findings import Finding, Location, Severity
from usdlight.fix import FIXABLE
from usdlight.rules import Rule, all_rules
from usdlight.rules.internal import RuleCrash
from usdlight.scene.model import StageFailure
from usdlight.wording import one_line

PREFIX = "usdlight"
"""Explicit validators are `usdlight:<PascalName>`."""
PLUGIN_NAME = "usdlightValidators"
"""The plugin's "Name" (and module): its validators are `usdlightValidators:<PascalName>`."""
KEYWORD = "usdlight"
"""The keyword every usdlight validator has: `ValidationContext(keywords=["usdlight"])`."""
FIXER_NAME = "RepairNormals"
CONFIG_ERROR = "ConfigError"
"""The error name for an invalid `[tool.usdlight]` (the rules did not run)."""
PLUGIN_INFO_FILE = "plugInfo.json"

_NOT_VALIDATED = (StageFailure, RuleCrash)
"""Record types UsdValidation never produces: a stage that did not open, a rule crash."""

_ERROR_TYPES = {
    Severity.ERROR: UsdValidation.ValidationErrorType.Error,
    Severity.WARNING: UsdValidation.ValidationErrorType.Warn,
    Severity.INFO: UsdValidation.ValidationErrorType.Info,
}


# --------------------------------------------------------------------------------------
# names and metadata


_NOT_REEXPORTED = "USD"
"""The USD4xx family reports OpenUSD's own validators: re-exported, they would run twice."""


def validated_rules() -> tuple[Rule, ...]:
    """The rules that get a validator (every rule but STG001, INT000 and the USD4xx family,
    which is OpenUSD's own validators), sorted by code."""
    return tuple(
        r for r in all_rules() if r.target not in _NOT_VALIDATED and r.family != _NOT_REEXPORTED
    )


def validator_name(rule: Rule) -> str:
    """`usdlight:MeshNormalsNotUnit`: the explicit validator's name."""
    return f"{PREFIX}:{rule.pascal_name}"


def plugin_validator_name(rule: Rule) -> str:
    """`usdlightValidators:MeshNormalsNotUnit`: the name the plugin's plugInfo.json gives."""
    return f"{PLUGIN_NAME}:{rule.pascal_name}"


def keywords(rule: Rule) -> list[str]:
    """`["usdlight", "usdlight:GEO"]`."""
    return [KEYWORD, f"{KEYWORD}:{rule.family}"]


def validator_doc(rule: Rule) -> str:
    """The rule's summary line (UsdValidation rejects plugin validators with an empty doc)."""
    return rule.summary or f"{rule.code} {rule.name}"


def plugin_info() -> dict[str, Any]:
    """The plugInfo.json of the `usdlightValidators` plugin, as data.

    A Python plugin needs only "Type", "Name" (the module imported on first use) and
    "Info"; no "Root", "LibraryPath" or "ResourcePath". The plugin-wide "keywords" are
    added to every validator's own, giving the same keywords as explicit registration.
    """
    validators: dict[str, Any] = {"keywords": [KEYWORD]}
    for rule in validated_rules():
        validators[rule.pascal_name] = {
            "doc": validator_doc(rule),
            "keywords": keywords(rule)[1:],
        }
    return {
        "Plugins": [{"Info": {"Validators": validators}, "Name": PLUGIN_NAME, "Type": "python"}]
    }


def plugin_info_text() -> str:
    """plugInfo.json as written: sorted keys, 4-space indent, final newline."""
    return json.dumps(plugin_info(), indent=4, sort_keys=True, ensure_ascii=False) + "\n"


def plugin_info_path() -> Path:
    """The installed plugin's plugInfo.json (`validators/usdlightValidators/` in a checkout)."""
    return plugin_dir() / PLUGIN_INFO_FILE


# --------------------------------------------------------------------------------------
# registration

_register_lock = threading.Lock()


def register() -> list[str]:
    """Register every usdlight validator (idempotent) and return their names.

    Without the plugin on `PXR_PLUGINPATH_NAME` the names are `usdlight:<PascalName>`;
    with it, the plugin's `usdlightValidators:<PascalName>` (so keyword queries never
    find two validators for one rule). A rule the plugInfo.json does not declare (an
    out-of-date file) is registered explicitly rather than dropped.
    """
    registry = UsdValidation.ValidationRegistry()
    declared = {str(m.name) for m in registry.GetValidatorMetadataForPlugin(PLUGIN_NAME)}
    names: list[str] = []
    with _register_lock:
        for rule in validated_rules():
            plugin_name = plugin_validator_name(rule)
            task, fixers = _stage_task(rule.code), _fixers(rule.code)
            if plugin_name in declared:
                if not registry.HasValidator(plugin_name):
                    registry.RegisterPluginStageValidator(plugin_name, task, fixers=fixers)
                names.append(plugin_name)
                continue
            name = validator_name(rule)
            if not registry.HasValidator(name):
                metadata = UsdValidation.ValidatorMetadata(
                    name=name, keywords=keywords(rule), doc=validator_doc(rule)
                )
                registry.RegisterStageValidator(metadata, task, fixers=fixers)
            names.append(name)
    return names


def register_plugin_validators() -> list[str]:
    """What `validators/usdlightValidators/__init__.py` calls when UsdValidation imports it:
    the task functions for the plugin's declared validators (same as `register()`)."""
    return register()


# --------------------------------------------------------------------------------------
# one lint per stage and run


@dataclasses.dataclass(frozen=True)
class _Outcome:
    """A stage's findings by rule code, or the one problem that stopped every rule."""

    findings: dict[str, tuple[Finding, ...]]
    problem: tuple[str, str] | None = None
    """(error name, message) reported by every validator: INT000 or ConfigError."""


@dataclasses.dataclass(eq=False)
class _Run:
    """One validation run of one stage at one time: one lint's outcome, and which
    validators have had their share of it."""

    stage: weakref.ref[Any]
    """The stage's Python object, held weakly (see `_StageRuns`)."""
    outcome: _Outcome | None = None
    served: set[str] = dataclasses.field(default_factory=set)
    listener: Any = None
    """The `Tf.Notice` listener that ends the run when the stage changes."""
    on_change: Callable[..., None] | None = None
    """The listener's callback, held here: a Tf listener holds its callback weakly."""


_RunKey = tuple[int, float | None]


class _StageRuns:
    """The outcome of one lint of a stage at a time, shared by the usdlight validators of
    one validation run.

    UsdValidation calls each usdlight validator (one per rule) on its own with the stage:
    the first to ask about a (stage, time) lints the stage, every rule, and the others take
    their rule's share. A run of (stage, time) ends, and the next validator to ask starts a
    new one with a new lint, when

    * every usdlight validator has answered for it (one whole validation),
    * a validator that has answered asks again (the stage is being validated again), or
    * the stage's contents change: `Usd.Notice.StageContentsChanged`, sent after any
      authoring in any of the stage's layers, is the only way to learn that a stage was
      edited, so each unfinished run holds one listener for it.

    A stage is known by its Python object (pxr has one per live stage), held weakly: the
    id of a dead stage's object is reused by later ones, and a strong reference would keep
    a closed stage's layers open. A run holds findings only, never the stage's scene.
    At most `_MAX_RUNS` unfinished runs are kept (validators run one at a time on several
    stages), the oldest dropped first. One (re-entrant) lock guards the runs, and the lint
    runs under it, so validators asking at once from several threads still lint once.
    """

    _MAX_RUNS = 8

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._runs: dict[_RunKey, _Run] = {}

    def outcome(self, stage: Any, time: float | None, code: str) -> _Outcome:
        """The outcome of this run's lint of `stage` at `time`, for validator `code`."""
        key: _RunKey = (id(stage), time)
        with self._lock:
            run = self._runs.get(key)
            if run is None or run.stage() is not stage or code in run.served:
                run = self._start(key, stage)
            run.served.add(code)
            if run.outcome is None:
                run.outcome = _lint(stage, time)
            outcome = run.outcome
            if run.served >= {r.code for r in validated_rules()}:
                self._end(key, run)
            return outcome

    def _start(self, key: _RunKey, stage: Any) -> _Run:
        old = self._runs.get(key)
        if old is not None:
            self._end(key, old)
        run = self._runs[key] = _Run(weakref.ref(stage))

        def changed(*_: Any) -> None:
            with self._lock:
                self._end(key, run)

        run.on_change = changed
        run.listener = Tf.Notice.Register(Usd.Notice.StageContentsChanged, changed, stage)
        while len(self._runs) > self._MAX_RUNS:
            oldest = next(iter(self._runs))
            self._end(oldest, self._runs[oldest])
        return run

    def _end(self, key: _RunKey, run: _Run) -> None:
        if self._runs.get(key) is run:
            del self._runs[key]
        if run.listener is not None:
            run.listener.Revoke()
            run.listener = run.on_change = None


_stage_runs = _StageRuns()


def _config_for(path: str, anonymous: bool) -> Config:
    """`[tool.usdlight]` above the stage file (the working directory for in-memory stages)."""
    if anonymous:
        return load_config()
    return load_config(start=Path(path).resolve().parent)


def _lint(stage: Any, time: float | None) -> _Outcome:
    """Every validated rule's findings on `stage`, each rule linted on its own. The stage is
    read for those rules only (`engine.reads_of`): as no USD4xx rule is a validator,
    OpenUSD's own validators are not run from inside this validation run."""
    from usdlight.stage import wrap_stage

    path = ""
    with contextlib.ExitStack() as held:
        try:
            opened = wrap_stage(stage)
            path = opened.path
            config = _config_for(path, bool(stage.GetRootLayer().anonymous))
            selected = {r.code for r in selected_rules(config, path)}
            rules = [r for r in validated_rules() if r.code in selected]
            analysis = held.enter_context(stage_analysis(opened, time, reads_of(rules)))
        except ConfigError as exc:
            return _Outcome({}, (CONFIG_ERROR, one_line(str(exc))))
        except Exception as exc:
            crash = crash_finding("extract", exc, Location(layer=path or None))
            return _Outcome({}, (crash.code, crash.message))
        findings: dict[str, tuple[Finding, ...]] = {}
        for rule in rules:
            only = dataclasses.replace(config, select=(rule.code,), max_findings=0)
            try:
                findings[rule.code] = lint_analysis(analysis, only).findings
            except Exception as exc:  # the engine itself failed: still never silent
                findings[rule.code] = (
                    crash_finding(rule.code, exc, analysis.scene.stage.location()),
                )
        return _Outcome(findings)


# --------------------------------------------------------------------------------------
# findings -> ValidationErrors


def _time_of(time_range: Any) -> float | None:
    """The one time a range names (`ValidationTimeRange(Usd.TimeCode(t))`), else None:
    usdlight lints one time, the default value else the first sample (`--time` unset)."""
    interval = time_range.GetInterval()
    if interval.isEmpty:
        return None
    low, high = float(interval.min), float(interval.max)
    return low if low == high and math.isfinite(low) else None


class _Sites:
    """ValidationErrorSites for findings' locations on one stage."""

    def __init__(self, stage: Any) -> None:
        self.stage = stage
        self._layers: dict[str, Any] | None = None

    def _layer(self, label: str | None) -> Any:
        if label is None:
            return None
        if self._layers is None:
            from usdlight.stage import layer_label, stage_folder

            folder = stage_folder(self.stage)
            self._layers = {}
            for layer in self.stage.GetUsedLayers():
                name = layer_label(layer, folder)
                if name is not None:
                    self._layers.setdefault(name, layer)
        return self._layers.get(label)

    def on_stage(self, prim: str | None) -> Any:
        """The Sdf path of `prim` if it is a prim of the stage, else of its nearest ancestor
        that is (the pseudo-root at the last); None when `prim` is not an absolute path."""
        if not prim or not Sdf.Path.IsValidPathString(prim):
            return None
        path = Sdf.Path(prim)
        if not path.IsAbsolutePath() or not path.IsPrimPath():
            return None
        while path != Sdf.Path.absoluteRootPath and not self.stage.GetPrimAtPath(path):
            path = path.GetParentPath()
        return path

    def site(self, location: Location) -> tuple[Any, bool]:
        """The site of a finding at `location`, and whether it had to move up to a prim of
        the stage (`on_stage`)."""
        path = Sdf.Path.absoluteRootPath
        found = self.on_stage(location.prim)
        moved = found is not None and str(found) != location.prim
        if found is not None:
            path = found
            if (not moved and location.property
                    and Sdf.Path.IsValidNamespacedIdentifier(location.property)):  # fmt: skip
                path = path.AppendProperty(location.property)
        layer = self._layer(location.layer)
        if layer is None:
            return UsdValidation.ValidationErrorSite(self.stage, path), moved
        return UsdValidation.ValidationErrorSite(self.stage, path, layer), moved


def _errors(stage: Any, findings: Sequence[Finding]) -> list[Any]:
    sites = _Sites(stage)
    out = []
    for f in findings:
        site, moved = sites.site(f.location)
        message = f"{f.message} (at {f.location.prim})" if moved else f.message
        out.append(UsdValidation.ValidationError(f.code, _ERROR_TYPES[f.severity], [site], message))
    return out


def _problem_error(stage: Any, name: str, message: str) -> Any:
    try:
        sites = [UsdValidation.ValidationErrorSite(stage, Sdf.Path.absoluteRootPath)]
    except Exception:
        sites = []
    return UsdValidation.ValidationError(
        name, UsdValidation.ValidationErrorType.Error, sites, message
    )


def _stage_task(code: str) -> Callable[[Any, Any], list[Any]]:
    """The stage task of rule `code`. It never raises (see the module docs)."""

    def task(stage: Any, time_range: Any) -> list[Any]:
        try:
            outcome = _stage_runs.outcome(stage, _time_of(time_range), code)
            if outcome.problem is not None:
                return [_problem_error(stage, *outcome.problem)]
            return _errors(stage, outcome.findings.get(code, ()))
        except Exception as exc:
            crash = crash_finding(code, exc, Location())
            return [_problem_error(stage, crash.code, crash.message)]

    task.__name__ = task.__qualname__ = f"usdlight_{code}"
    return task


# --------------------------------------------------------------------------------------
# fixers


@dataclasses.dataclass(frozen=True)
class _Plan:
    prim: Any
    layer: Any
    spec_path: Any
    repair: Any  # usdlight.scene.repair.NormalsRepair


def _site_prim_path(error: Any) -> tuple[Any, Any] | None:
    """(stage, prim path) of the error's first site on a stage."""
    for site in error.GetSites():
        stage = site.GetStage()
        if not stage:
            continue
        if site.IsPrim():
            return stage, site.GetPrim().GetPath()
        path = site.GetProperty().GetPath()
        if path.IsPropertyPath():
            return stage, path.GetPrimPath()
    return None


def _has_value(spec: Any) -> bool:
    return bool(spec.HasDefaultValue() or spec.layer.GetNumTimeSamplesForPath(spec.path))


def _target_wins(stage: Any, prim: Any, layer: Any, names: Sequence[str]) -> bool:
    """Whether opinions authored in `layer` win over the strongest existing ones."""
    stack = list(stage.GetLayerStack(True))  # strongest first
    index = stack.index(layer)
    for name in names:
        attr = prim.GetAttribute(name)
        if not attr:
            continue
        for spec in attr.GetPropertyStack(Usd.TimeCode.Default()):
            if not _has_value(spec):
                continue
            if spec.layer in stack and stack.index(spec.layer) < index:
                return False
            break  # only the strongest opinion with a value matters
    return True


def _plan(error: Any, edit_target: Any, time_code: Any) -> _Plan | None:
    """What RepairNormals would author for `error`, or None when it cannot."""
    from usdlight.scene.extract import mesh_at
    from usdlight.scene.mesh_checks import check_mesh
    from usdlight.scene.repair import repair_normals

    name = str(error.GetName())
    where = _site_prim_path(error)
    if name not in FIXABLE or where is None or not edit_target.IsValid():
        return None
    stage, prim_path = where
    prim = stage.GetPrimAtPath(prim_path)
    layer = edit_target.GetLayer()
    if not prim or not prim.IsA(UsdGeom.Mesh) or prim.IsInstanceProxy():
        return None
    if not stage.HasLocalLayer(layer):
        return None
    primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals")
    for attr in (primvar.GetAttr() if primvar else None, UsdGeom.Mesh(prim).GetNormalsAttr()):
        if attr and attr.ValueMightBeTimeVarying():
            return None  # this fixer writes one value (`usdlight fix` repairs every sample)
    time = None if time_code.IsDefault() else float(time_code.GetValue())
    mesh = mesh_at(prim, time)
    repair = repair_normals(mesh, check_mesh(mesh))
    if repair is None or name not in repair.codes:
        return None
    names = ["primvars:normals"] + (["primvars:normals:indices"] if repair.replaces_indices else [])
    if not _target_wins(stage, prim, layer, names):
        return None
    return _Plan(prim, layer, edit_target.MapToSpecPath(prim.GetPath()), repair)


def _can_fix(error: Any, edit_target: Any, time_code: Any) -> bool:
    return _plan(error, edit_target, time_code) is not None


def _fix(error: Any, edit_target: Any, time_code: Any) -> bool:
    plan = _plan(error, edit_target, time_code)
    if plan is None:
        return False
    normal3f = Sdf.ValueTypeNames.Normal3fArray
    with Sdf.ChangeBlock():
        spec = plan.layer.GetPrimAtPath(plan.spec_path) or Sdf.CreatePrimInLayer(
            plan.layer, plan.spec_path
        )
        attrs = spec.attributes
        normals = attrs.get("primvars:normals")
        if normals is not None and normals.typeName.type != normal3f.type:
            spec.RemoveProperty(normals)  # a wrong-typed spec here (GEO311): replace it
            normals = None
        if normals is None:
            normals = Sdf.AttributeSpec(spec, "primvars:normals", normal3f)
        normals.default = Vt.Vec3fArray.FromNumpy(plan.repair.values)
        normals.SetInfo("interpolation", plan.repair.interpolation)
        if plan.repair.replaces_indices:
            key = "primvars:normals:indices"
            indices = attrs.get(key)
            if indices is None:
                indices = Sdf.AttributeSpec(spec, key, Sdf.ValueTypeNames.IntArray)
            indices.default = Sdf.ValueBlock()
    return True


def _fixers(code: str) -> list[Any]:
    if code not in FIXABLE:
        return []
    return [
        UsdValidation.ValidationFixer(
            name=FIXER_NAME,
            description=(
                "Author repaired normals (usdlight.scene.repair) on the mesh into the edit "
                "target: primvars:normals and its interpolation, indices blocked when indexed. "
                "UsdValidation saves the edit target's layer after the fix."
            ),
            fixerImplFn=_fix,
            canApplyFn=_can_fix,
            keywords=[KEYWORD],
            errorName=code,
        )
    ]


# --------------------------------------------------------------------------------------
# plugInfo.json


def main(argv: Sequence[str] | None = None) -> int:
    """Write (or `--check`) validators/usdlightValidators/plugInfo.json. Exit 1 when stale."""
    parser = argparse.ArgumentParser(
        prog="python -m usdlight.usd_validation",
        description="Regenerate the usdlightValidators UsdValidation plugin's plugInfo.json.",
    )
    parser.add_argument("--output", type=Path, help="file to write (default: the plugin's)")
    parser.add_argument(
        "--check", action="store_true", help="only compare; exit 1 if the file is out of date"
    )
    args = parser.parse_args(argv)
    text = plugin_info_text()
    output: Path = args.output or plugin_info_path()
    current = output.read_text(encoding="utf-8") if output.is_file() else None
    if args.check:
        if current != text:
            sys.stderr.write(f"{output} is out of date: run python -m usdlight.usd_validation\n")
            return 1
        return 0
    if current != text:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(text, encoding="utf-8")
        sys.stderr.write(f"wrote {output}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
