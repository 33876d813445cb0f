"""`[tool.usdlight]` configuration: found, parsed, checked, frozen.

Precedence is defaults < pyproject.toml (or `--config FILE`) < command-line flags. Unknown
keys and unknown rule options are errors that name the exact key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from usdlight.findings import Severity
from usdlight.rules import Rule, all_rules, by_name

UNIGNORABLE = ("INT000", "STG001")
"""Codes that selection cannot turn off (`--ignore`, `--select`, the config file, per-path
ignores): a crashed check (INT000) is never silent, and neither is a stage that cannot be
read at all (STG001), else `--select GEO` would make a garbage file pass. Their severity
can still be overridden."""


class ConfigError(Exception):
    """The configuration is invalid. The message names the file and the key."""


@dataclass(frozen=True, slots=True)
class Config:
    """Everything that decides which rules run and how their findings count."""

    select: tuple[str, ...] = ("ALL",)
    """Code prefixes or full codes to run (`ALL`, `GEO`, `GEO30`, `GEO301`)."""
    ignore: tuple[str, ...] = ()
    """Code prefixes or codes not to run (wins over `select`)."""
    fail_on: Severity = Severity.ERROR
    """The lowest severity that makes `lint` exit with 1."""
    max_findings: int = 0
    """0 = unlimited; otherwise at most this many findings per stage (`truncated` is set)."""
    severity: Mapping[str, Severity] = field(default_factory=dict)
    """Per-code severity overrides."""
    per_path_ignores: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Glob on the stage path -> codes or prefixes ignored for matching stages."""
    rules: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Rule name -> option overrides."""
    time: float | str | None = None
    """`time`: a time code, "all" (every authored time sample) or None (USD's EarliestTime);
    `--time` wins over it."""
    source: str | None = None
    """The file the configuration came from (None: defaults only)."""
    root: str | None = None
    """The folder `per_path_ignores` globs are relative to: that of the file that declares
    them (as ruff does), so a config means the same from any working directory. None (a
    table given in code): the working directory."""

    def selects(self, code: str, ignore: Iterable[str] = ()) -> bool:
        """Whether the rule `code` runs under this configuration (plus extra `ignore`)."""
        if code in UNIGNORABLE:
            return True
        if any(_matches(code, pat) for pat in (*self.ignore, *ignore)):
            return False
        return any(_matches(code, pat) for pat in self.select)

    def rule_options(self, rule: Rule) -> Mapping[str, Any]:
        return self.rules.get(rule.name, {})

    def with_overrides(
        self,
        select: Iterable[str] | None = None,
        ignore: Iterable[str] | None = None,
        fail_on: str | None = None,
    ) -> Config:
        """This config with the command line's `--select/--ignore/--fail-on` applied."""
        out = self
        if select is not None:
            out = dataclasses.replace(out, select=_codes(select, "--select"))
        if ignore is not None:
            out = dataclasses.replace(out, ignore=out.ignore + _codes(ignore, "--ignore"))
        if fail_on is not None:
            out = dataclasses.replace(out, fail_on=_severity(fail_on, "--fail-on"))
        return out

    def to_dict(self) -> dict[str, Any]:
        """The `[tool.usdlight]` table this config is equivalent to (kebab-case keys)."""
        return {
            "select": list(self.select),
            "ignore": list(self.ignore),
            "fail-on": str(self.fail_on),
            "max-findings": self.max_findings,
            "severity": {k: str(v) for k, v in self.severity.items()},
            "per-path-ignores": {k: list(v) for k, v in self.per_path_ignores.items()},
            "rules": {k: dict(v) for k, v in self.rules.items()},
        } | ({"time": self.time} if self.time is not None else {})


def _matches(code: str, pattern: str) -> bool:
    return pattern == "ALL" or code.startswith(pattern)


def _known_pattern(pattern: str) -> bool:
    return pattern == "ALL" or any(r.code.startswith(pattern) for r in all_rules())


def _codes(values: Iterable[str], key: str) -> tuple[str, ...]:
    out = []
    for raw in values:
        if not isinstance(raw, str):
            raise ConfigError(f"{key}: expected rule codes as strings, got {raw!r}")
        for part in raw.split(","):
            code = part.strip().upper()
            if not code:
                continue
            if not _known_pattern(code):
                raise ConfigError(f"{key}: unknown rule code or prefix {part.strip()!r}")
            out.append(code)
    return tuple(out)


def _severity(value: Any, key: str) -> Severity:
    try:
        return Severity(str(value).lower())
    except ValueError:
        choices = ", ".join(s.value for s in Severity)
        raise ConfigError(f"{key}: {value!r} is not a severity ({choices})") from None


def _options(name: str, raw: Any, key: str) -> dict[str, Any]:
    rule = by_name(name)
    if rule is None:
        raise ConfigError(f"{key}: unknown rule name {name!r}")
    if not isinstance(raw, dict):
        raise ConfigError(f"{key}: expected a table of options")
    out: dict[str, Any] = {}
    for opt, value in raw.items():
        norm = opt.replace("-", "_")
        if norm not in rule.options:
            known = ", ".join(sorted(rule.options)) or "none"
            raise ConfigError(f"{key}.{opt}: unknown option (options of {name}: {known})")
        default = rule.options[norm]
        if not _same_type(value, default):
            raise ConfigError(
                f"{key}.{opt}: expected {type(default).__name__}, got {type(value).__name__}"
            )
        out[norm] = value
    return out


def _same_type(value: Any, default: Any) -> bool:
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(value, bool) and isinstance(default, bool)
    if isinstance(default, float):
        return isinstance(value, int | float)
    return isinstance(value, type(default))


_KEYS = ("select", "ignore", "fail-on", "max-findings", "severity", "per-path-ignores", "rules",
         "time")  # fmt: skip
"""Keys accepted in `[tool.usdlight]`; `render` is reserved for the preview settings."""


def _time_key(value: Any, key: str) -> float | str:
    """`time = "all"` or a finite number."""
    if value == "all":
        return "all"
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    raise ConfigError(f'{key}: expected a time code (a number) or "all", got {value!r}')


def config_from_table(table: Mapping[str, Any], source: str = "[tool.usdlight]") -> Config:
    """Build a Config from a parsed `[tool.usdlight]` table, rejecting anything unknown."""
    prefix = f"{source}: tool.usdlight"
    for key in table:
        if key not in (*_KEYS, "render"):
            raise ConfigError(f"{prefix}.{key}: unknown key (known: {', '.join(_KEYS)})")
    kwargs: dict[str, Any] = {"source": source}

    def str_list(key: str) -> list[str]:
        value = table[key]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{prefix}.{key}: expected a list of strings")
        return value

    if "select" in table:
        kwargs["select"] = _codes(str_list("select"), f"{prefix}.select")
    if "ignore" in table:
        kwargs["ignore"] = _codes(str_list("ignore"), f"{prefix}.ignore")
    if "fail-on" in table:
        kwargs["fail_on"] = _severity(table["fail-on"], f"{prefix}.fail-on")
    if "max-findings" in table:
        value = table["max-findings"]
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ConfigError(f"{prefix}.max-findings: expected a whole number >= 0")
        kwargs["max_findings"] = value
    if "time" in table:
        kwargs["time"] = _time_key(table["time"], f"{prefix}.time")
    if "severity" in table:
        sev = table["severity"]
        if not isinstance(sev, dict):
            raise ConfigError(f"{prefix}.severity: expected a table of CODE = severity")
        kwargs["severity"] = {
            _codes([code], f"{prefix}.severity.{code}")[0]: _severity(
                level, f"{prefix}.severity.{code}"
            )
            for code, level in sev.items()
        }
    if "per-path-ignores" in table:
        ppi = table["per-path-ignores"]
        if not isinstance(ppi, dict):
            raise ConfigError(f"{prefix}.per-path-ignores: expected a table of glob = [codes]")
        out: dict[str, tuple[str, ...]] = {}
        for glob, codes in ppi.items():
            key = f"{prefix}.per-path-ignores.{glob!r}"
            if not isinstance(codes, list):
                raise ConfigError(f"{key}: expected a list of codes")
            out[glob] = _codes(codes, key)
        kwargs["per_path_ignores"] = out
    if "rules" in table:
        rules = table["rules"]
        if not isinstance(rules, dict):
            raise ConfigError(f"{prefix}.rules: expected a table of rule-name tables")
        kwargs["rules"] = {
            name: _options(name, raw, f"{prefix}.rules.{name}") for name, raw in rules.items()
        }
    return Config(**kwargs)


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None


def _tool_table(data: Mapping[str, Any]) -> Mapping[str, Any] | None:
    tool = data.get("tool")
    if isinstance(tool, dict) and isinstance(tool.get("usdlight"), dict):
        return tool["usdlight"]  # type: ignore[no-any-return]
    return None


def find_config(start: Path) -> Path | None:
    """The nearest `pyproject.toml` with a `[tool.usdlight]` table, from `start` upward."""
    here = start.resolve()
    for folder in (here, *here.parents) if here.is_dir() else here.parents:
        candidate = folder / "pyproject.toml"
        if candidate.is_file():
            try:
                data = _read_toml(candidate)
            except ConfigError:
                continue
            if _tool_table(data) is not None:
                return candidate
    return None


def load_config(path: str | Path | None = None, start: str | Path | None = None) -> Config:
    """Load the configuration.

    `path` (the `--config` flag) is a `pyproject.toml` or a `usdlight.toml` holding either a
    `[tool.usdlight]` table or the keys at top level. Without it the nearest pyproject.toml
    with a `[tool.usdlight]` table above `start` (default: the working directory) is used;
    with none, the defaults.
    """
    if path is None:
        found = find_config(Path(start) if start is not None else Path.cwd())
        if found is None:
            return Config()
        found_config = config_from_table(_tool_table(_read_toml(found)) or {}, str(found))
        return dataclasses.replace(found_config, root=str(found.resolve().parent))
    file = Path(path)
    if not file.is_file():
        raise ConfigError(f"{file}: config file not found")
    data = _read_toml(file)
    table = _tool_table(data)
    if table is None:
        if file.name == "pyproject.toml":
            raise ConfigError(f"{file}: has no [tool.usdlight] table")
        table = data
    return dataclasses.replace(config_from_table(table, str(file)), root=str(file.resolve().parent))


def _json_type(value: Any) -> dict[str, Any]:
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return {"type": "integer"}
    if isinstance(value, float):
        return {"type": "number"}
    if isinstance(value, str):
        return {"type": "string"}
    if isinstance(value, list | tuple):
        return {"type": "array", "items": _json_type(value[0]) if value else {}}
    return {}


def config_schema() -> dict[str, Any]:
    """The JSON Schema of `[tool.usdlight]`, generated from this module and the rule
    registry (`schemas/config.schema.json` is this; `pytest --update-golden` rewrites it)."""
    severities = [s.value for s in Severity]
    code = {"type": "string", "pattern": "^([Aa][Ll][Ll]|[A-Za-z]{3}[0-9]{0,3})$"}
    rules: dict[str, Any] = {}
    for rule in all_rules():
        props = {}
        for opt, default in sorted(rule.options.items()):
            props[opt.replace("_", "-")] = {**_json_type(default), "default": default}
            props[opt] = props[opt.replace("_", "-")]
        rules[rule.name] = {
            "type": "object",
            "description": f"{rule.code}: {rule.summary}",
            "properties": dict(sorted(props.items())),
            "additionalProperties": False,
        }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://usdlight.dev/schemas/config.schema.json",
        "title": "usdlight configuration ([tool.usdlight] in pyproject.toml)",
        "type": "object",
        "additionalProperties": False,
        "properties": {
            "select": {"type": "array", "items": code, "default": ["ALL"]},
            "ignore": {"type": "array", "items": code, "default": []},
            "fail-on": {"enum": severities, "default": "error"},
            "max-findings": {"type": "integer", "minimum": 0, "default": 0},
            "severity": {
                "type": "object",
                "propertyNames": code,
                "additionalProperties": {"enum": severities},
            },
            "per-path-ignores": {
                "type": "object",
                "additionalProperties": {"type": "array", "items": code},
            },
            "rules": {
                "type": "object",
                "properties": rules,
                "additionalProperties": False,
            },
            "time": {
                "description": 'the time code to lint at, or "all" for every authored time '
                "sample (default: USD's EarliestTime)",
                "anyOf": [{"type": "number"}, {"const": "all"}],
            },
            "render": {"type": "object", "description": "reserved for `usdlight render`"},
        },
    }
