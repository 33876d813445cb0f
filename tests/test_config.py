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
