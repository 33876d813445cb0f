"""The fuzz suite's own checks can fail: each violation is flagged, a dying or stalled child
names its case, a write is seen, and the crate parser reads what pxr wrote."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import pytest
from fuzz_driver import snapshot
from fuzz_mutators import Case, crate_cases, crate_sections
from fuzz_runner import materialize, run_children
from test_fuzz import problems

pytestmark = pytest.mark.fuzz

CASE = Case("c1", "stage.usda", {"stage.usda": b"#usda 1.0\n"})


def _result(**runs: dict[str, Any]) -> dict[str, Any]:
    ok = {"rc": 1, "stdout": "{}", "stderr": "", "native": ""}
    return {
        "id": "c1",
        "runs": {n: {**ok, **runs.get(n, {})} for n in ("lint", "fix")},
        "changed": [],
    }


def test_a_clean_result_has_no_problem() -> None:
    assert problems(CASE, _result()) == []
    one_line = {"rc": 2, "stderr": "usdlight: error: /x/stage.usda: cannot be opened\n"}
    assert problems(CASE, _result(fix=one_line)) == []


@pytest.mark.parametrize(
    "run",
    [
        {"stderr": "Traceback (most recent call last):"},
        {"rc": 2, "stderr": "usdlight: internal error: UnicodeDecodeError: x /stage.usda"},
        {"stdout": '{"code": "INT000"}'},
        {"rc": 2, "stderr": "usdlight: error: /x/stage.usda\nsecond line\n"},
        {"rc": 2, "stderr": "usdlight: error: something\n"},
        {"rc": 2, "stderr": ""},
        {"rc": -11},
        {"rc": "hang"},
        {"rc": "raised MemoryError: "},
        {"native": "Traceback (most recent call last):"},
    ],
)
def test_each_violation_is_flagged(run: dict[str, Any]) -> None:
    assert len(problems(CASE, _result(fix=run))) >= 1


def test_lint_must_print_a_json_report() -> None:
    assert problems(CASE, _result(lint={"stdout": "not json"})) != []


def test_a_stray_write_and_a_dead_child_are_flagged() -> None:
    assert problems(CASE, {**_result(), "changed": ["/tmp/x/cases/c1/stage.usda"]}) != []
    assert problems(CASE, {"id": "c1", "died": "the child died with code -11"}) != []


def test_snapshot_sees_a_changed_input_but_not_the_output(tmp_path: Path) -> None:
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / "in" / "a.usda").write_bytes(b"1")
    before = snapshot(tmp_path, tmp_path / "out")
    (tmp_path / "out" / "report.json").write_text("{}")
    assert snapshot(tmp_path, tmp_path / "out") == before
    (tmp_path / "in" / "a.usda").write_bytes(b"2")
    assert snapshot(tmp_path, tmp_path / "out") != before
    (tmp_path / "in" / "a.usda").write_bytes(b"1")
    (tmp_path / "in" / "new.tmp").write_bytes(b"")
    assert snapshot(tmp_path, tmp_path / "out") != before


FAKE = """
import json, os, sys, time
root, todo, log = sys.argv[1:4]
with open(log, "a") as f:
    for c in json.load(open(todo)):
        f.write(json.dumps({"start": c["id"]}) + "\\n"); f.flush()
        if c["id"] == "dies": os._exit(139)
        if c["id"] == "stalls": time.sleep(60)
        f.write(json.dumps({"id": c["id"], "runs": {}, "changed": []}) + "\\n"); f.flush()
"""


def test_a_dying_or_stalled_child_names_its_case_and_the_rest_still_run(tmp_path: Path) -> None:
    driver = tmp_path / "fake_driver.py"
    driver.write_text(FAKE)
    groups = [
        [Case(i, "s.usda", {"s.usda": b""}) for i in ("a", "dies", "b")],
        [Case(i, "s.usda", {"s.usda": b""}) for i in ("c", "stalls", "d")],
    ]
    for k, g in enumerate(groups):
        materialize(tmp_path / f"child{k}" / "cases", g)
    results = run_children(tmp_path, groups, driver=driver, stall_seconds=2)
    assert "died with code 139" in results["dies"]["died"]
    assert "hang" in results["stalls"]["died"]
    for ok in ("a", "b", "c", "d"):
        assert results[ok] == {"id": ok, "runs": {}, "changed": []}


def test_the_crate_parser_reads_the_sections_pxr_writes(tmp_path: Path) -> None:
    from pxr import Sdf

    layer = Sdf.Layer.CreateNew(str(tmp_path / "a.usdc"))
    Sdf.CreatePrimInLayer(layer, "/World")
    layer.Save()
    data = (tmp_path / "a.usdc").read_bytes()
    toc, sections = crate_sections(data)
    assert data[:8] == b"PXR-USDC"
    assert toc == struct.unpack_from("<q", data, 16)[0]
    names = [s[0] for s in sections]
    assert {"TOKENS", "FIELDS", "FIELDSETS", "PATHS", "SPECS"} <= set(names)
    for _name, start, size in sections:  # sections tile the file between header and TOC
        assert start >= 88
        assert start + size <= toc
    labels = [label for label, _ in crate_cases("a", data)]
    assert "a-cut-88" in labels
    assert f"a-cut-{toc}" in labels
