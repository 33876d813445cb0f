"""Issue 14's fuzz suite: corrupt input never crashes a command.

Every case (see fuzz_mutators.py) runs through lint, normalize, fix and render (16x16,
reference) in long-lived driver children (fuzz_driver.py). A case passes when every command
exits 0/1, or 2 with one line naming the file, and nothing prints a traceback, an internal
error or INT000, nothing hangs or dies, and no file outside the case's output folder changes.
"""
# ruff: noqa: F811

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from fuzz_driver import snapshot
from fuzz_mutators import Case
from fuzz_session import (  # noqa: F401  (fixtures, then test parameters: F811 is expected)
    fuzz_cases,
    fuzz_results,
    fuzz_root,
    pytest_generate_tests,
)

pytestmark = pytest.mark.fuzz

FORBIDDEN = ("Traceback", "internal error", "INT000")
"""Text no command may print on any case."""


def problems(case: Case, result: dict[str, Any]) -> list[str]:
    """Every way the case broke the contract, one line each ([] when it holds)."""
    if "died" in result:
        return [result["died"]]
    out = []
    entry = case.entry
    for name, run in result["runs"].items():
        rc = run["rc"]
        text = run["stdout"] + run["stderr"] + run["native"]
        for word in FORBIDDEN:
            if word in text:
                out.append(f"{name}: prints {word!r}: {text[-400:]!r}")
        if rc in (0, 1):
            if name == "lint":
                try:
                    json.loads(run["stdout"])
                except ValueError:
                    out.append(f"lint: exit {rc} but stdout is not a JSON report")
        elif rc == 2:
            err = (run["stderr"] + run["native"]).strip()
            if "\n" in err or not err:
                out.append(f"{name}: exit 2 without exactly one line: {err[-400:]!r}")
            elif entry not in err:
                out.append(f"{name}: exit 2 line does not name {entry}: {err!r}")
        else:
            out.append(f"{name}: exit {rc!r}: {run['stderr'][-400:]!r}")
    for path in result["changed"]:
        out.append(f"wrote outside its output folder: {path}")
    return out


def test_fuzz_case(fuzz_case: Case, fuzz_results: dict[str, Any]) -> None:
    assert problems(fuzz_case, fuzz_results[fuzz_case.id]) == []


def test_regression_invalid_utf8_kind(fuzz_case: Case, fuzz_results: dict[str, Any]) -> None:
    """Issue 14's UnicodeDecodeError: invalid UTF-8 in one kind of .usda string."""
    assert problems(fuzz_case, fuzz_results[fuzz_case.id]) == []


def test_regression_invalid_utf8_mutant(fuzz_case: Case, fuzz_results: dict[str, Any]) -> None:
    """Issue 14's UnicodeDecodeError: a random mutant whose text is not UTF-8."""
    assert problems(fuzz_case, fuzz_results[fuzz_case.id]) == []


def test_fuzz_run_is_fast_enough(
    request: pytest.FixtureRequest, fuzz_results: dict[str, Any]
) -> None:
    """The default run of every case fits CI's minute (with --fuzz-count it may take longer)."""
    if request.config.getoption("--fuzz-count"):
        pytest.skip("a longer run asked for with --fuzz-count")
    assert fuzz_results["_seconds"] < 60


def _batch(folder: Path, tmp_path: Path) -> list[str]:
    report = tmp_path / "batch.json"
    before = snapshot(folder, tmp_path / "none")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "usdlight",
            "lint",
            str(folder),
            "--jobs",
            "2",
            "--timeout",
            "10",
            "--format",
            "json",
            "--output",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    out = []
    if proc.returncode not in (0, 1):
        out.append(f"exit {proc.returncode}: {proc.stderr[-600:]}")
    text = proc.stdout + proc.stderr + (report.read_text() if report.exists() else "")
    for word in FORBIDDEN:
        if word in text:
            out.append(f"prints {word!r}: {text[max(text.find(word) - 300, 0) :][:600]}")
    if snapshot(folder, tmp_path / "none") != before:
        out.append("the batch wrote into its inputs")
    return out


def _folder(cases: list[Case], tmp_path: Path) -> Path:
    folder = tmp_path / "mutants"
    for c in cases:
        (folder / c.id).mkdir(parents=True)
        for name, data in c.files.items():
            (folder / c.id / name).write_bytes(data)
    return folder


def test_batch_over_mutants(fuzz_cases: list[Case], tmp_path: Path) -> None:
    """`lint FOLDER --jobs 2 --timeout 10` once over the mutants that are UTF-8: the batch
    path (per-stage workers, the timeout) gives findings, never INT000 (the KNOWN_BUGS cases
    included: the batch turns them into findings)."""
    folder = _folder([c for c in fuzz_cases if not c.bad_utf8()], tmp_path)
    assert _batch(folder, tmp_path) == []


def test_regression_invalid_utf8_batch(fuzz_cases: list[Case], tmp_path: Path) -> None:
    """Issue 14: in a batch, a stage with invalid UTF-8 became INT000; it must be STG001."""
    folder = _folder([c for c in fuzz_cases if c.bad_utf8()], tmp_path)
    assert _batch(folder, tmp_path) == []
