"""Does process-wide memory tuning pay? `usdlight lint` of one big mesh with and without it.

Builds the height-field grid stage of `benchmarks/lint_mesh.py` (``--triangles``, default
4M; a child process, not timed), then runs ``usdlight lint STAGE --format json`` as child
processes in four variants, interleaved, ``--repeat`` times each, and prints the minimum
wall time and the largest peak RSS of each (others share the machine: the minimum is the
least disturbed run):

- ``none``: as the command line runs;
- ``both``: what the removed `usdlight/allocator.py` did before every command: glibc
  ``mallopt`` keeping blocks up to 1 GiB on the heap and freed memory in the process, and
  numpy's private ``np._core.multiarray._set_madvise_hugepage(False)``;
- ``mallopt``: only the glibc settings;
- ``madvise``: only numpy's hugepage switch.

It measured no gain (issue 15: kept only if it pays), so the command line does neither.

    python benchmarks/allocator_tune.py [--triangles 4000000] [--repeat 5]

Exits 0 (this is a measurement), 2 when a child fails.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent

CHILD = """\
import ctypes, ctypes.util, sys
variant = sys.argv[1]
import numpy as np
if variant in ("both", "madvise"):  # numpy's private switch
    np._core.multiarray._set_madvise_hugepage(False)
if variant in ("both", "mallopt"):  # glibc: M_MMAP_THRESHOLD, M_TRIM_THRESHOLD to 1 GiB
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libc.mallopt(-3, 1 << 30)
    libc.mallopt(-1, 1 << 30)
from usdlight.cli import main
raise SystemExit(main(["lint", sys.argv[2], "--format", "json"]))
"""

VARIANTS = ("both", "none", "mallopt", "madvise")


def run(variant: str, stage: Path) -> tuple[float, float]:
    """One lint child: (wall seconds, peak RSS MiB)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, variant, str(stage)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                            cwd=tempfile.gettempdir())  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    if code not in (0, 1):
        raise SystemExit(f"lint ({variant}) failed with exit code {code}")
    return seconds, usage.ru_maxrss / 1024


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, default=4_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--keep", type=Path, help="folder for the stage (kept)")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="usdlight-alloc-"))
    folder.mkdir(parents=True, exist_ok=True)
    stage = folder / f"grid_{args.triangles}.usdc"
    if not stage.exists():
        build = [sys.executable, str(HERE / "lint_mesh.py"), "--build", str(args.triangles),
                 str(stage)]  # fmt: skip
        subprocess.run(build, check=True, capture_output=True, env=dict(os.environ,
                       PYTHONPATH=str(REPO)))  # fmt: skip
    best = {v: float("inf") for v in VARIANTS}
    peak = dict.fromkeys(VARIANTS, 0.0)
    for _ in range(args.repeat):
        for v in VARIANTS:
            seconds, mib = run(v, stage)
            best[v] = min(best[v], seconds)
            peak[v] = max(peak[v], mib)
    for v in VARIANTS:
        print(f"{v:>8}: {best[v]:.2f} s (min of {args.repeat}), peak {peak[v]:.0f} MiB")
    if args.keep is None:
        stage.unlink()
        folder.rmdir()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
