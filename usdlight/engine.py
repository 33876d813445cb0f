"""The lint engine: dispatch records to rules, apply policy once, never lose a crash.

Rules see records; the engine decides which rules run (selection, per-path ignores), what
severity their findings carry (overrides), how many are kept (max-findings), and turns any
exception inside a rule into an INT000 finding. One lint reads its stage into one
`usdlight.analysis.Analysis` (`stage_analysis`, which also owns when the scene is
released), and `_SOURCES` takes every rule's records from it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fnmatch
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from usdlight import __version__
from usdlight.analysis import Analysis, stage_analysis
from usdlight.config import Config
from usdlight.findings import Finding, Location, Report, Severity, StageResult, sort_findings
from usdlight.rules import Rule, all_rules, get
from usdlight.rules.base import RuleContext
from usdlight.rules.internal import RuleCrash
from usdlight.scene.lights import LightNormalization
from usdlight.scene.materials import MaterialNormalization, MeshShading
from usdlight.scene.mesh_checks import MeshChecks
from usdlight.scene.model import (
    CameraRecord,
    MeshRecord,
    RawLight,
    RawMaterial,
    Scene,
    StageFailure,
    StageRecord,
)
from usdlight.timesamples import (
    ALL_TIMES,
    TimeSpec,
    due_records,
    merge_over_times,
    owner,
    record_times,
)
from usdlight.wording import exception_line

RecordSource = Callable[[Analysis], Iterable[Any]]

_SOURCES: dict[type, RecordSource] = {
    Scene: lambda a: (a.scene,),
    StageRecord: lambda a: (a.scene.stage,),
    MeshRecord: lambda a: a.scene.meshes,
    RawLight: lambda a: a.scene.lights,
    RawMaterial: lambda a: a.scene.materials,
    CameraRecord: lambda a: a.scene.cameras,
    MeshChecks: lambda a: a.mesh_checks,
    LightNormalization: lambda a: a.lights,
    MaterialNormalization: lambda a: a.materials.materials.values(),
    MeshShading: lambda a: a.materials.meshes,
}
"""Record type -> how to get the records of that type from one stage's analysis: the one
place that says where each type a rule may target comes from (read from the stage, or
derived by the analysis, once per lint). `StageFailure` and `RuleCrash` records come from
the engine itself."""


def _location_of(record: Any) -> Location:
    loc = getattr(record, "location", None)
    if callable(loc):
        value = loc()
        if isinstance(value, Location):
            return value
    if isinstance(record, Scene):
        return record.stage.location()
    return Location()


def crash_finding(code: str, exc: BaseException, location: Location) -> Finding:
    """The INT000 finding for `code` (a rule's code, or `extract` for reading the stage)
    having raised `exc`, at `location`: the engine's and the UsdValidation adapter's."""
    internal = get("INT000")
    if internal is None:  # pragma: no cover - the rule is always registered
        raise RuntimeError("the INT000 rule is not registered") from exc
    crash = RuleCrash(rule_code=code, error=exception_line(exc), location=location)
    return next(iter(internal.fn(crash, RuleContext(internal, {}))))


def _apply_rule(rule: Rule, records: Iterable[Any], config: Config) -> Iterator[Finding]:
    ctx = RuleContext(rule, config.rule_options(rule))
    for record in records:
        try:
            yield from rule.fn(record, ctx)
        except Exception as exc:
            yield crash_finding(rule.code, exc, _location_of(record))


def selected_rules(config: Config, stage_path: str | None = None) -> tuple[Rule, ...]:
    """The rules that run on `stage_path` under `config` (per-path ignores included)."""
    extra = _path_ignores(config, stage_path) if stage_path else ()
    return tuple(r for r in all_rules() if config.selects(r.code, extra))


def _path_ignores(config: Config, stage_path: str) -> tuple[str, ...]:
    """The per-path-ignores codes for `stage_path`. Globs are matched against the path
    relative to `config.root` (the config file's folder) and against the absolute path;
    without a root, against the path as given and relative to the working directory."""
    absolute = Path(stage_path).resolve()
    candidates = {absolute.as_posix()}
    if config.root is not None:
        with contextlib.suppress(ValueError):
            candidates.add(Path(os.path.relpath(absolute, config.root)).as_posix())
    else:
        posix = Path(stage_path).as_posix()
        candidates |= {posix, posix.removeprefix("./")}
        with contextlib.suppress(ValueError):
            candidates.add(Path(os.path.relpath(absolute, Path.cwd())).as_posix())
    out: list[str] = []
    for glob, codes in config.per_path_ignores.items():
        if any(fnmatch.fnmatchcase(c, glob) for c in candidates):
            out.extend(codes)
    return tuple(out)


def _severity_for(code: str, config: Config) -> Severity | None:
    best: tuple[int, Severity] | None = None
    for pattern, level in config.severity.items():
        if (pattern == "ALL" or code.startswith(pattern)) and (
            best is None or len(pattern) > best[0]
        ):
            best = (len(pattern), level)
    return best[1] if best else None


def finalize_result(stage_path: str, findings: Iterable[Finding], config: Config) -> StageResult:
    """The policy step every stage result goes through: severity overrides, the stable
    order, and the `max_findings` cap."""
    adjusted = []
    for f in findings:
        level = _severity_for(f.code, config)
        adjusted.append(f if level is None else dataclasses.replace(f, severity=level))
    ordered = sort_findings(adjusted)
    truncated = 0 < config.max_findings < len(ordered)
    if truncated:
        ordered = ordered[: config.max_findings]
    return StageResult(stage=stage_path, findings=ordered, truncated=truncated)


def run_rules(source: Analysis | Scene, rules: Sequence[Rule], config: Config) -> list[Finding]:
    """Every finding of `rules` on one stage's analysis (or on a scene, analysed here),
    unsorted, with crashes as INT000."""
    analysis = Analysis.of(source)
    out: list[Finding] = []
    records: dict[type, list[Any]] = {}
    for rule in rules:
        if rule.target not in _SOURCES:
            continue  # StageFailure and RuleCrash records come from the engine itself
        if rule.target not in records:
            try:
                records[rule.target] = list(_SOURCES[rule.target](analysis))
            except Exception as exc:
                records[rule.target] = []
                out.append(crash_finding(rule.code, exc, analysis.scene.stage.location()))
                continue
        out.extend(_apply_rule(rule, records[rule.target], config))
    return out


def lint_analysis(analysis: Analysis, config: Config | None = None) -> StageResult:
    """Lint one stage's analysis: the selected rules, then the policy step."""
    config = config or Config()
    path = analysis.scene.stage.path
    return finalize_result(path, run_rules(analysis, selected_rules(config, path), config), config)


def lint_scene(scene: Scene, config: Config | None = None) -> StageResult:
    """Lint an extracted scene (`lint_analysis` of a new analysis of it)."""
    return lint_analysis(Analysis(scene), config)


def lint_failure(failure: StageFailure, config: Config | None = None) -> StageResult:
    """The result for a file that could not be opened (STG001, unless ignored)."""
    config = config or Config()
    rules = [r for r in selected_rules(config, failure.path) if r.target is StageFailure]
    return finalize_result(
        failure.path, (f for r in rules for f in _apply_rule(r, [failure], config)), config
    )


_TIME_DEPENDENT: tuple[type, ...] = (
    MeshRecord, MeshChecks, RawLight, LightNormalization, RawMaterial, MaterialNormalization,
    MeshShading,
)  # fmt: skip
"""Record types whose rules `--time all` runs again at every later time sample (on the
records that vary); stage-wide rules run once, at the first sample."""


def _lint_all_times(opened: Any, path: str, config: Config) -> StageResult:
    """Lint `opened` at every authored time sample (`usdlight.timesamples` says how the
    findings merge). The whole stage is read once, at its first sample; at each later
    sample only the records whose own attributes are sampled there are re-read, and only
    their time-dependent rules run."""
    from usdlight.scene.extract import TimeSampler

    sampler = TimeSampler(opened)
    if not sampler.times:
        with stage_analysis(opened, None) as analysis:
            return lint_analysis(analysis, config)
    per_time: dict[float, list[Finding]] = {}
    with stage_analysis(opened, sampler.times[0]) as base:
        rules = selected_rules(config, base.scene.stage.path)
        timed = tuple(r for r in rules if r.target in _TIME_DEPENDENT)
        timed_codes = frozenset(r.code for r in timed)
        own = record_times(sampler.record_times, base.scene.meshes, sampler.materials)
        roots = frozenset(own)
        # the base read is each record's first sample (USD holds it before then)
        for f in run_rules(base, rules, config):
            root = owner(f.location.prim, roots) if f.code in timed_codes else None
            per_time.setdefault(own[root][0] if root else sampler.times[0], []).append(f)
        for t, due in due_records(own):
            scene = sampler.at(base.scene, t, due)
            part = dataclasses.replace(
                scene,
                meshes=tuple(m for m in scene.meshes if m.path in due),
                lights=tuple(light for light in scene.lights if light.path in due),
                cameras=(),
                undrawn=(),
            )
            del scene
            with Analysis(part) as at_t:
                del part
                found = run_rules(at_t, timed, config)
            per_time.setdefault(t, []).extend(f for f in found if owner(f.location.prim, due))

    def varies(f: Finding) -> bool:
        return f.code in timed_codes and owner(f.location.prim, roots) is not None

    return finalize_result(path, merge_over_times(per_time.items(), varies), config)


in_guard_child = False
"""True in a batch worker process: `lint_file` is already running in a child there, so it
opens every file itself (no child of the child)."""


def lint_file(
    path: str, config: Config | None = None, time: TimeSpec = None, guard: bool = True
) -> StageResult:
    """Open, extract and lint one stage file. Never raises for a bad stage.

    `time` is a time code, `"all"` (every authored sample) or None: the config's `time`
    (whose default is USD's EarliestTime).
    A path that does not exist raises FileNotFoundError (a usage error, not a finding).

    `guard`: a file whose bytes do not look like a sound stage (`stage.opens_without_risk`)
    is linted in a child process, so a crash inside usd-core's readers becomes STG001 for
    that file instead of killing this process. Sound files (all real ones) pay nothing.
    False, or a batch worker (`in_guard_child`), opens every file in this process.
    """
    from usdlight.stage import StageOpenError, open_stage, opens_without_risk

    config = config or Config()
    if guard and not in_guard_child and not opens_without_risk(path):
        return _lint_guarded(path, config, time)
    try:
        opened = open_stage(path)
    except StageOpenError as exc:
        return lint_failure(StageFailure(path=path, reason=exc.reason), config)
    return lint_opened(opened, config, time)


def _lint_guarded(path: str, config: Config, time: TimeSpec) -> StageResult:
    """`lint_file` in the batch's child process; a child that dies opening the file (a
    signal, an abort) gives STG001 naming how it died, not INT000: the file is unreadable."""
    from usdlight.batch import lint_in_child

    result = lint_in_child(path, config, time, None, str(Path.cwd()))
    died = [
        f
        for f in result.findings
        if f.code == "INT000" and isinstance(f.data, dict) and f.data.get("rule") == "worker"
    ]
    if not died:
        return result
    how = str(died[0].data.get("error", "it stopped")) if isinstance(died[0].data, dict) else ""
    reason = f"USD crashed while reading it (the guarded child process died: {how})"
    return lint_failure(StageFailure(path=path, reason=reason), config)


def lint_opened(opened: Any, config: Config | None = None, time: TimeSpec = None) -> StageResult:
    """Extract and lint an opened stage (`usdlight.stage.OpenedStage`), as `lint_file` does
    after opening it: `time` None is the config's `time`, `"all"` every authored sample.
    A value USD cannot read is STG001; any other failure to read the stage is INT000."""
    from usdlight.stage import StageOpenError, values_read

    config = config or Config()
    path: str = opened.path
    if time is None:
        time = config.time
    if time == ALL_TIMES:
        try:
            with values_read(path):
                return _lint_all_times(opened, path, config)
        except StageOpenError as exc:
            return lint_failure(StageFailure(path=path, reason=exc.reason), config)
        except Exception as exc:
            crash = crash_finding("extract", exc, Location(layer=path))
            return finalize_result(path, [crash], config)
    assert not isinstance(time, str)
    with contextlib.ExitStack() as held:
        try:
            analysis = held.enter_context(stage_analysis(opened, time))
        except StageOpenError as exc:
            return lint_failure(StageFailure(path=path, reason=exc.reason), config)
        except Exception as exc:
            crash = crash_finding("extract", exc, Location(layer=path))
            return finalize_result(path, [crash], config)
        return lint_analysis(analysis, config)


def discover(paths: Iterable[str]) -> list[str]:
    """Stage files named by `paths`: files as given, folders searched recursively (sorted).

    Raises FileNotFoundError naming the first path that does not exist.
    """
    from usdlight.stage import is_stage_path

    out: list[str] = []
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            raise FileNotFoundError(raw)
        if p.is_dir():
            found = sorted(str(f) for f in p.rglob("*") if f.is_file() and is_stage_path(f))
            out.extend(found)
        else:
            out.append(raw)
    return list(dict.fromkeys(out))


def lint_paths(paths: Iterable[str], config: Config | None = None, time: TimeSpec = None) -> Report:
    """Lint every stage under `paths`, in a stable order."""
    config = config or Config()
    results = [lint_file(p, config, time) for p in discover(paths)]
    return Report(stages=tuple(results), tool_version=__version__)
