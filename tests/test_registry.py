"""The rule registry: codes, names, docs and options are well-formed and unique."""

from __future__ import annotations

import re

import pytest

from usdlight.rules import all_rules, by_name, get
from usdlight.rules.base import CODE_PATTERN, DOC_SECTIONS, NAME_PATTERN

RULES = all_rules()


def test_codes_and_names_are_unique() -> None:
    codes = [r.code for r in RULES]
    names = [r.name for r in RULES]
    assert len(set(codes)) == len(codes)
    assert len(set(names)) == len(names)


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.code)
def test_rule_is_well_formed(rule) -> None:
    assert CODE_PATTERN.match(rule.code), rule.code
    assert NAME_PATTERN.match(rule.name), rule.name
    for section in DOC_SECTIONS:
        assert re.search(rf"^## {section}$", rule.doc, re.M), f"{rule.code} lacks '## {section}'"
    for option in rule.options:
        assert f"`{option}`" in rule.doc, f"{rule.code} option {option} is undocumented"
    assert rule.summary.endswith("."), f"{rule.code} summary is not a sentence"


def test_contract_codes_exist() -> None:
    for code, name in [
        ("STG001", "stage-unreadable"),
        ("STG002", "composition-error"),
        ("STG003", "stage-metadata-missing"),
        ("INT000", "internal-error"),
    ]:
        rule = get(code)
        assert rule is not None
        assert rule.name == name
        assert by_name(name) is rule


def test_pascal_name() -> None:
    rule = get("STG003")
    assert rule is not None
    assert rule.pascal_name == "StageMetadataMissing"
