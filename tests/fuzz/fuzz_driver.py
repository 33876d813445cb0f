"""The fuzz suite's child: runs many cases through `usdlight.cli.main` in one process.

    python fuzz_driver.py ROOT CASES_JSON RESULTS_JSONL

ROOT holds `cases/<id>/` (the inputs), `out/<id>/` (the only place a case may write) and
`cwd/` (the working directory, which must stay empty). For each case the driver appends a
`{"start": id}` line, then one result line per case (flushed), so the parent can name the
case a crash or a native hang stopped on. Address space is capped (RLIMIT_AS) before usdlight
is imported, and each command has a SIGALRM time bound.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import io
import json
import os
import resource
import shutil
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any

ADDRESS_SPACE = 4 << 30
"""RLIMIT_AS of the child (4 GiB, the issue's figure): a count claiming 2^40 elements that is
believed fails to allocate instead of swapping the machine; usdlight, usd-core and VTK's
llvmpipe need well under 2 GiB on these tiny stages."""

COMMAND_SECONDS = 20
"""SIGALRM bound of one command on one case: the slowest clean case (render of the 2,000-level
stage) takes about 2 s on the CI machine, so 20 s only trips on a real hang."""

RENDER_SIZE = "16x16"
"""Render size: the reference at 16x16 walks every code path of a full render in ~50 ms."""


class Hang(BaseException):
    """Raised by SIGALRM; a BaseException so the CLI's catch-all cannot swallow it."""


def _alarm(signum: int, frame: Any) -> None:
    raise Hang()


def commands(entry: Path, out: Path) -> dict[str, list[str]]:
    """The argv of every command run on a case."""
    return {
        "lint": ["lint", "--format", "json", str(entry)],
        "normalize": ["normalize", str(entry)],
        "fix": ["fix", str(entry), "--output", str(out / "fix.usda")],
        "render": [
            "render",
            str(entry),
            "--output",
            str(out / "render"),
            "--mode",
            "reference",
            "--size",
            RENDER_SIZE,
        ],
    }


def snapshot(root: Path, skip: Path) -> dict[str, str]:
    """path -> sha1 of every file under `root` outside `skip` (the case's output folder)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        if here == skip or skip in here.parents:
            dirnames.clear()
            continue
        out[str(here)] = "dir"
        for f in filenames:
            p = here / f
            out[str(p)] = hashlib.sha1(p.read_bytes()).hexdigest()
    return out


def run_one(argv: list[str], native: Path) -> dict[str, Any]:
    """Run the CLI once with Python's and the C++ side's stdout/stderr captured."""
    from usdlight.cli import main

    py_out, py_err = io.StringIO(), io.StringIO()
    saved = os.dup(1), os.dup(2)
    fd = os.open(native, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    rc: int | str
    try:
        signal.alarm(COMMAND_SECONDS)
        with contextlib.redirect_stdout(py_out), contextlib.redirect_stderr(py_err):
            try:
                rc = main(argv)
            except Hang:
                rc = "hang"
            except SystemExit as exc:
                rc = exc.code if isinstance(exc.code, int) else 2
            except BaseException as exc:
                rc = f"raised {type(exc).__name__}: {exc}"
            finally:
                signal.alarm(0)
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(fd)
        for s in saved:
            os.close(s)
    return {
        "rc": rc,
        "stdout": py_out.getvalue(),
        "stderr": py_err.getvalue(),
        "native": native.read_text(encoding="utf-8", errors="replace"),
    }


def main() -> None:
    root, cases_json, results = (Path(a) for a in sys.argv[1:4])
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))
    signal.signal(signal.SIGALRM, _alarm)
    import usdlight.cli  # noqa: F401  (imported once, after the limit)

    cases = json.loads(cases_json.read_text())
    cwd = root / "cwd"
    os.chdir(cwd)
    scratch = tempfile.mkdtemp(prefix="usdlight-fuzz-native-")  # outside the watched tree
    atexit.register(shutil.rmtree, scratch, True)
    native = Path(scratch) / "native.txt"
    with results.open("a", encoding="utf-8") as log:
        for case in cases:
            log.write(json.dumps({"start": case["id"]}) + "\n")
            log.flush()
            folder = root / "cases" / case["id"]
            out = root / "out" / case["id"]
            out.mkdir(parents=True, exist_ok=True)
            before = snapshot(root, out)
            runs = {}
            for name, argv in commands(folder / case["entry"], out).items():
                runs[name] = run_one(argv, native)
            after = snapshot(root, out)
            changed = sorted(
                k for k in before.keys() | after.keys() if before.get(k) != after.get(k)
            )
            log.write(json.dumps({"id": case["id"], "runs": runs, "changed": changed}) + "\n")
            log.flush()


if __name__ == "__main__":
    main()
