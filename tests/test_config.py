"""[tool.usdlight] loading: precedence, selection, and errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from usdlight.config import Config, ConfigError, config_from_table, find_config, load_config
from usdlight.findings import Severity


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults_select_everything() -> None:
    cfg = Config()
    assert cfg.selects("STG003")
    assert cfg.fail_on is Severity.ERROR


def test_select_and_ignore_prefixes() -> None:
    cfg = config_from_table({"select": ["STG"], "ignore": ["STG003"]})
    assert cfg.selects("STG002")
    assert not cfg.selects("STG003")
    assert cfg.selects("INT000"), "INT000 can never be turned off"


def test_unknown_key_is_named() -> None:
    with pytest.raises(ConfigError, match=r"tool\.usdlight\.selct: unknown key"):
        config_from_table({"selct": ["STG"]})


def test_unknown_code_is_named() -> None:
    with pytest.raises(ConfigError, match=r"unknown rule code or prefix 'XYZ999'"):
        config_from_table({"ignore": ["XYZ999"]})


def test_rule_options_are_checked() -> None:
    cfg = config_from_table(
        {"rules": {"stage-metadata-missing": {"required": ["upAxis", "defaultPrim"]}}}
    )
    assert cfg.rules["stage-metadata-missing"]["required"] == ["upAxis", "defaultPrim"]
    with pytest.raises(ConfigError, match=r"rules\.stage-metadata-missing\.bogus: unknown option"):
        config_from_table({"rules": {"stage-metadata-missing": {"bogus": 1}}})
    with pytest.raises(ConfigError, match=r"expected list, got int"):
        config_from_table({"rules": {"stage-metadata-missing": {"required": 3}}})
    with pytest.raises(ConfigError, match=r"unknown rule name 'no-such-rule'"):
        config_from_table({"rules": {"no-such-rule": {}}})


def test_severity_and_fail_on() -> None:
    cfg = config_from_table({"severity": {"STG003": "error"}, "fail-on": "warning"})
    assert cfg.severity == {"STG003": Severity.ERROR}
    assert cfg.fail_on is Severity.WARNING
    with pytest.raises(ConfigError, match=r"fail-on: 'loud' is not a severity"):
        config_from_table({"fail-on": "loud"})


def test_found_upward_from_start(tmp_path: Path) -> None:
    write(tmp_path / "pyproject.toml", '[tool.usdlight]\nignore = ["STG003"]\n')
    deep = tmp_path / "a" / "b"
    deep.mkdir(parents=True)
    assert find_config(deep) == tmp_path / "pyproject.toml"
    cfg = load_config(start=deep)
    assert cfg.ignore == ("STG003",)
    assert cfg.source == str(tmp_path / "pyproject.toml")


def test_pyproject_without_table_is_skipped(tmp_path: Path) -> None:
    write(tmp_path / "pyproject.toml", '[project]\nname = "x"\n')
    assert find_config(tmp_path) is None
    assert load_config(start=tmp_path) == Config()


def test_explicit_file_and_cli_precedence(tmp_path: Path) -> None:
    file = write(tmp_path / "usdlight.toml", 'select = ["STG"]\nfail-on = "warning"\n')
    cfg = load_config(file).with_overrides(select=["STG001,STG002"], fail_on="info")
    assert cfg.select == ("STG001", "STG002")
    assert cfg.fail_on is Severity.INFO


def test_broken_toml_is_one_line_error(tmp_path: Path) -> None:
    file = write(tmp_path / "pyproject.toml", "[tool.usdlight\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(file)
    with pytest.raises(ConfigError, match="config file not found"):
        load_config(tmp_path / "missing.toml")


# --- issue 13, day-one defects: per-path-ignores are relative to their config file ------

NO_META = '#usda 1.0\ndef Xform "World"\n{\n}\n'
"""A stage whose only finding is STG003 (upAxis and metersPerUnit not authored)."""


def _repo(root: Path) -> Path:
    legacy = root / "assets" / "legacy"
    legacy.mkdir(parents=True)
    write(legacy / "old.usda", NO_META)
    write(root / "assets" / "new.usda", NO_META)
    write(
        root / "pyproject.toml",
        '[tool.usdlight]\nfail-on = "info"\n'
        '[tool.usdlight.per-path-ignores]\n"assets/legacy/**" = ["STG003"]\n',
    )
    return root


@pytest.mark.parametrize("cwd", [".", "assets", "assets/legacy"])
def test_per_path_ignores_are_relative_to_the_config_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cwd: str
) -> None:
    """The same repo, linted from its root, from `assets/` and from `assets/legacy/`
    (found by walking up from the working directory): the ignore applies to `old.usda`
    only, every time."""
    from usdlight.engine import lint_paths

    root = _repo(tmp_path)
    monkeypatch.chdir(root / cwd)
    old_path = {"." : "assets/legacy/old.usda", "assets": "legacy/old.usda",
                "assets/legacy": "old.usda"}[cwd]  # fmt: skip
    new_path = {".": "assets/new.usda", "assets": "new.usda", "assets/legacy": "../new.usda"}[cwd]
    report = lint_paths([old_path, new_path], load_config())
    codes = {r.stage: [f.code for f in r.findings] for r in report.stages}
    assert codes == {old_path: [], new_path: ["STG003"]}


def test_config_flag_patterns_are_relative_to_that_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from usdlight.engine import lint_paths

    root = _repo(tmp_path / "repo")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    old, new = root / "assets" / "legacy" / "old.usda", root / "assets" / "new.usda"
    report = lint_paths([str(old), str(new)], load_config(root / "pyproject.toml"))
    codes = {r.stage: [f.code for f in r.findings] for r in report.stages}
    assert codes == {str(old): [], str(new): ["STG003"]}
