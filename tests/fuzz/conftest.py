"""The fuzz suite's fixtures: the case plan (at collection) and one run of every case."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from fuzz_mutators import Case, cached_plan

DEFAULT_COUNT = 300
"""Cases in the default CI run (`--fuzz-count` changes it): every targeted case plus random
mutants up to 300 (about 50), which took 35 s on 2 cores for all four commands."""

CHILDREN = 2
"""Long-lived driver processes run side by side (the CI machine has 2 cores)."""

STALL_SECONDS = 60
"""A child that writes no result line for this long is stuck in native code (SIGALRM only
fires between Python bytecodes) and is killed; the case it started is the failure."""

DRIVER = Path(__file__).with_name("fuzz_driver.py")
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
    metafunc.parametrize("fuzz_case", chosen, ids=[c.id.removeprefix("utf8-") for c in chosen])


def _run_children(root: Path, groups: list[list[Case]]) -> dict[str, Any]:
    """Run each group in its own driver; a child that dies or stalls fails the case it was on
    and a new child goes on with the rest."""
    results: dict[str, Any] = {}
    pending = {k: list(g) for k, g in enumerate(groups) if g}
    procs: dict[int, tuple[subprocess.Popen[bytes], Path, float, int]] = {}
    attempt = 0

    def start(k: int) -> None:
        nonlocal attempt
        attempt += 1
        child = root / f"child{k}"
        logs = root / "logs"
        logs.mkdir(exist_ok=True)
        todo = logs / f"todo{k}-{attempt}.json"
        todo.write_text(json.dumps([{"id": c.id, "entry": c.entry} for c in pending[k]]))
        log = logs / f"results{k}-{attempt}.jsonl"
        log.touch()
        proc = subprocess.Popen(
            [sys.executable, str(DRIVER), str(child), str(todo), str(log)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        procs[k] = (proc, log, time.monotonic(), 0)

    def harvest(k: int) -> str | None:
        """Record finished cases; return the id of a started-but-unfinished case."""
        _proc, log, _t, _n = procs[k]
        started = None
        for line in log.read_text().splitlines():
            row = json.loads(line)
            if "start" in row:
                started = row["start"]
            else:
                results[row["id"]] = row
                started = None
        pending[k] = [c for c in pending[k] if c.id not in results]
        return started

    for k in pending:
        start(k)
    while procs:
        time.sleep(0.2)
        for k in list(procs):
            proc, log, since, size = procs[k]
            now = log.stat().st_size
            if now != size:
                procs[k] = (proc, log, time.monotonic(), now)
                continue
            stalled = time.monotonic() - since > STALL_SECONDS
            if proc.poll() is None and not stalled:
                continue
            if proc.poll() is None:
                proc.kill()
                proc.wait()
                why = f"hang: no result for {STALL_SECONDS} s"
            else:
                why = f"the child died with code {proc.returncode}"
            err = proc.stderr.read().decode(errors="replace")[-2000:] if proc.stderr else ""
            started = harvest(k)
            del procs[k]
            if started is not None:
                results[started] = {"id": started, "died": f"{why}: {err}"}
                pending[k] = [c for c in pending[k] if c.id != started]
            elif pending[k]:
                for c in pending[k]:
                    results[c.id] = {"id": c.id, "died": f"{why} before starting: {err}"}
                pending[k] = []
            if pending[k]:
                start(k)
    return results


def materialize(folder: Path, cases: list[Case]) -> None:
    for c in cases:
        d = folder / c.id
        d.mkdir(parents=True)
        for name, data in c.files.items():
            (d / name).write_bytes(data)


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
    results = _run_children(fuzz_root, groups)
    results["_seconds"] = time.monotonic() - t0
    return results
