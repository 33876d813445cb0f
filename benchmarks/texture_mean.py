"""Chunked texture means against a whole-image read: time and peak memory, on one file.

Writes a SIZE x SIZE RGBA uint8 TIFF (untagged, so ``auto`` decodes it as sRGB) to a
temporary directory, one band of rows at a time, then measures on that same file:

- ``chunked``: ``usdlight.textures.texture_stats`` (bands of 256 rows, values as stored);
- ``whole``: ``ImageInput.read_image`` of the whole image at float32, then its mean;
- ``linearized``: ``texture_stats(..., source_color_space="auto")`` (OCIO sRGB decoding per band).

Peak memory is reported twice: what numpy allocated at once (tracemalloc, which numpy reports
its buffers to) and the growth of the process's peak resident set (Linux: VmHWM, reset through
/proc/self/clear_refs before each measurement; "n/a" where that is not available), which also
sees OpenImageIO's and OpenColorIO's own buffers. Each measurement runs twice: once traced for
memory, once untraced for time.

    python benchmarks/texture_mean.py [--size 8192] [--rows 256]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
import OpenImageIO as oiio

from usdlight.textures import texture_stats

MIB = 1024 * 1024
T = TypeVar("T")
WRITE_ROWS = 256


def write_texture(path: Path, size: int) -> None:
    """An RGBA uint8 scanline TIFF, written band by band (never whole, never as float)."""
    spec = oiio.ImageSpec(size, size, 4, "uint8")
    spec.attribute("compression", "none")
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec):
        raise SystemExit(f"cannot write {path}: {oiio.geterror()}")
    rng = np.random.default_rng(0)
    x = np.arange(size, dtype=np.float64) / size
    for first in range(0, size, WRITE_ROWS):
        rows = min(WRITE_ROWS, size - first)
        y = (np.arange(first, first + rows, dtype=np.float64) / size)[:, None]
        band = np.zeros((rows, size, 4), dtype=np.uint8)
        band[..., 0] = (255 * x[None, :] * np.ones_like(y)).astype(np.uint8)
        band[..., 1] = (255 * y * np.ones_like(x[None, :])).astype(np.uint8)
        band[..., 2] = rng.integers(0, 256, size=(rows, size), dtype=np.uint8)
        band[..., 3] = 200
        if not out.write_scanlines(first, first + rows, 0, band):
            raise SystemExit(f"cannot write {path}: {out.geterror()}")
    if not out.close():
        raise SystemExit(f"cannot write {path}: {out.geterror()}")


def whole_mean(path: str) -> tuple[float, ...]:
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise SystemExit(f"cannot read {path}: {oiio.geterror()}")
    try:
        pixels = inp.read_image(0, 0, 0, inp.spec().nchannels, "float")
    finally:
        inp.close()
    if pixels is None:
        raise SystemExit(f"cannot read {path}: {oiio.geterror()}")
    means = np.asarray(np.mean(pixels, axis=(0, 1), dtype=np.float64))
    del pixels
    return tuple(float(v) for v in means)


def _status_kib(field: str) -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def _reset_peak_rss() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")  # resets VmHWM to the current RSS
    except OSError:
        return False
    return True


def measure(work: Callable[[], T]) -> tuple[float, float, float | None, T]:
    """(seconds, tracemalloc peak MiB, peak RSS growth MiB or None, result)."""
    rss_ok = _reset_peak_rss()
    rss_before = _status_kib("VmRSS")
    tracemalloc.start()
    result = work()
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    hwm = _status_kib("VmHWM")
    rss_growth = (
        (hwm - rss_before) * 1024 / MIB
        if rss_ok and hwm is not None and rss_before is not None
        else None
    )
    start = time.perf_counter()
    work()
    seconds = time.perf_counter() - start
    return seconds, traced_peak / MIB, rss_growth, result


def line(label: str, seconds: float, traced: float, rss: float | None) -> str:
    rss_text = "n/a" if rss is None else f"{rss:.1f} MiB"
    return f"{label:<11} {seconds:.2f} s, peak {traced:.1f} MiB (numpy), RSS +{rss_text}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=8192, help="width and height (8192)")
    parser.add_argument("--rows", type=int, default=256, help="rows per chunk (256)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="usdlight-bench-") as tmp:
        path = Path(tmp) / "texture.tif"
        start = time.perf_counter()
        write_texture(path, args.size)
        size_mib = path.stat().st_size / MIB
        print(
            f"texture:    {args.size}x{args.size} RGBA uint8 TIFF, {size_mib:.0f} MiB, "
            f"written in {time.perf_counter() - start:.2f} s"
        )
        chunked = measure(lambda: texture_stats(str(path), max_rows_per_chunk=args.rows))
        whole = measure(lambda: whole_mean(str(path)))
        linear = measure(
            lambda: texture_stats(
                str(path), max_rows_per_chunk=args.rows, source_color_space="auto"
            )
        )

    print(line("chunked:", *chunked[:3]))
    print(line("whole:", *whole[:3]))
    print(line("linearized:", *linear[:3]))
    memory = f"x{chunked[1] / whole[1]:.3f}"
    if chunked[2] is not None and whole[2]:
        memory += f" (RSS x{chunked[2] / whole[2]:.3f})"
    print(f"ratio:      memory {memory}, time x{chunked[0] / whole[0]:.2f} (chunked / whole)")
    stats, means, linear_stats = chunked[3], whole[3], linear[3]
    assert stats.mean_alpha is not None
    got = (*stats.mean_rgb, stats.mean_alpha)
    diff = max(abs(a - b) for a, b in zip(got, means, strict=True))
    print(f"check:      max |chunked - whole| = {diff:.2e}")
    rgb = ", ".join(f"{v:.6f}" for v in linear_stats.mean_rgb)
    print(f"linear:     mean_rgb ({rgb}) from {linear_stats.source_color_space}")


if __name__ == "__main__":
    main()
