"""The fuzz suite's fixtures: the case plan (at collection) and one run of every case.

Imported by test_fuzz.py (not a conftest.py: a second `conftest` module would shadow
tests/conftest.py for every `from conftest import ...` in the other test folders)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import pytest
from fuzz_mutators import Case, cached_plan, known_bug
from fuzz_runner import CHILDREN, materialize, run_children

DEFAULT_COUNT = 300
"""Cases in the default CI run (`--fuzz-count` changes it): every targeted case plus random
mutants up to 300 (about 50), which took 35 s on 2 cores for all four commands."""

CORPUS = Path(
    os.environ.get("USDLIGHT_CORPUS", Path(__file__).resolve().parents[3] / "shared" / "corpus")
)


def fuzz_plan(config: pytest.Config) -> list[Case]:
    """The cases of this run: `--fuzz-count` of them (DEFAULT_COUNT without it)."""
    count = config.getoption("--fuzz-count") or DEFAULT_COUNT
    return cached_plan(int(count), CORPUS if CORPUS.is_dir() else None)


@pytest.fixture(scope="session")
def fuzz_cases(request: pytest.FixtureRequest) -> list[Case]:
    return fuzz_plan(request.config)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "fuzz_case" not in metafunc.fixturenames:
        return
    cases = fuzz_plan(metafunc.config)
    name = metafunc.function.__name__
    if name == "test_regression_invalid_utf8_kind":
        chosen = [c for c in cases if c.id.startswith("utf8-")]
    elif name == "test_regression_invalid_utf8_mutant":
        chosen = [c for c in cases if c.bad_utf8() and not c.id.startswith("utf8-")]
    else:
        chosen = [c for c in cases if not c.bad_utf8()]
    params = []
    for c in chosen:
        bug = known_bug(c.id)
        marks = [pytest.mark.xfail(strict=True, reason=bug)] if bug else []
        params.append(pytest.param(c, marks=marks, id=c.id.removeprefix("utf8-")))
    metafunc.parametrize("fuzz_case", params)


@pytest.fixture(scope="session")
def fuzz_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="session")
def fuzz_results(request: pytest.FixtureRequest, fuzz_root: Path) -> dict[str, Any]:
    """Every planned case run through every command, once per session."""
    cases = fuzz_plan(request.config)
    groups: list[list[Case]] = [cases[k::CHILDREN] for k in range(CHILDREN)]
    for k, group in enumerate(groups):
        child = fuzz_root / f"child{k}"
        (child / "cwd").mkdir(parents=True)
        (child / "out").mkdir()
        materialize(child / "cases", group)
    t0 = time.monotonic()
    results = run_children(fuzz_root, groups)
    results["_seconds"] = time.monotonic() - t0
    return results
