"""Process-wide memory tuning for big-array work, applied by the command line only.

Measured on the 2-core VM this project is benchmarked on: the first touch of freshly mapped
memory costs about 1.5 ms per MiB (page faults, and with transparent huge pages the kernel's
synchronous compaction on top), ten times the cost of the arithmetic done on it. Linting a
4M-triangle mesh allocates and frees several GiB of temporaries, so by default most of its
time went to page faults. Two settings remove that without changing any result:

* glibc's `mallopt` keeps big blocks on the heap and freed memory in the process
  (`M_MMAP_THRESHOLD`, `M_TRIM_THRESHOLD` raised), so a temporary reuses pages an earlier
  one already faulted in;
* numpy's `madvise(MADV_HUGEPAGE)` on large arrays is turned off: huge pages save TLB misses
  but fault in 2 MiB at a time with compaction, which costs more than they save here.

With both, memory touched for the first time still costs about 0.3 ms per MiB (measured: a
96 MiB array filled in 31 ms the first time, 12 ms once its pages were the process's), which
is why the mesh checks allocate no corner-sized array they do not need.

Both are best-effort: on a platform without glibc nothing happens. Library users (the Python
API) keep their process as it is; only `usdlight.cli.main` calls `tune`.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
from typing import Final

_M_TRIM_THRESHOLD: Final = -1
_M_MMAP_THRESHOLD: Final = -3
_KEEP_BYTES: Final = 1 << 30
"""Blocks up to 1 GiB come from the heap, and up to 1 GiB of freed heap is kept: a 4M-triangle
mesh's largest temporary is 96 MiB, its working set under 1 GiB."""


def tune() -> None:
    """Apply the settings above to this process (idempotent, never raises)."""
    with contextlib.suppress(Exception):
        import numpy as np

        np._core.multiarray._set_madvise_hugepage(False)  # type: ignore[attr-defined]
    with contextlib.suppress(Exception):
        name = ctypes.util.find_library("c")
        if name and "libc" in name:
            libc = ctypes.CDLL(name)
            libc.mallopt(_M_MMAP_THRESHOLD, _KEEP_BYTES)
            libc.mallopt(_M_TRIM_THRESHOLD, _KEEP_BYTES)
