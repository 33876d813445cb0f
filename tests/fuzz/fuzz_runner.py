"""The fuzz suite's parent side: runs groups of cases in driver children, with a watchdog."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from fuzz_mutators import Case

CHILDREN = 2
"""Long-lived driver processes run side by side (the CI machine has 2 cores)."""

STALL_SECONDS = 60
"""A child that writes no result line for this long is stuck in native code (SIGALRM only
fires between Python bytecodes) and is killed; the case it started is the failure."""

DRIVER = Path(__file__).with_name("fuzz_driver.py")


def run_children(
    root: Path,
    groups: list[list[Case]],
    driver: Path = DRIVER,
    stall_seconds: float = STALL_SECONDS,
) -> dict[str, Any]:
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
            [sys.executable, str(driver), str(child), str(todo), str(log)],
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
            stalled = time.monotonic() - since > stall_seconds
            if proc.poll() is None and not stalled:
                continue
            if proc.poll() is None:
                proc.kill()
                proc.wait()
                why = f"hang: no result for {stall_seconds} s"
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
