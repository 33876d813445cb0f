"""Issue 17's table: every job at 1M and 4M triangles and on 10,000 meshes, against its floor.

    python benchmarks/scale.py [--repeat 5] [--quick] [--only JOB ...] [--keep DIR] [--write]

Writes its stages with `scale_stages.py` (in a child: see below) into a temporary folder,
or into ``--keep DIR`` (kept, with the images and JSON of the last round in ``DIR/out``, and
reused by the next run when already there): a flat grid of 1M and one of 4M triangles
(smooth vertex normals, one distant light, one material), a stage of 10,000 meshes of 200
triangles (1,000 materials), and three small grids for the batch row.
Then runs every child process the chosen rows need, ``--repeat`` rounds, each round running
every child once in row order, so a product and its floor run side by side under the same
load. Each child is a whole process, as a user runs it; its wall time and peak RSS come from
``os.wait4``. Per child the median of the rounds (time and peak RSS alike). The rows:

| job | floor | target |
|---|---|---|
| ``render --mode flat``, ``gouraud``, ``phong`` (1M, 4M) | ``bare_render.py`` | both <= 1.5x |
| ``render --mode reference`` (1M, 4M) | ``render --mode phong`` | both <= 1.5x |
| ``normalize``, ``lint`` (1M, 4M) | ``bare_read.py`` | both <= 2x |
| ``lint`` (10,000 meshes) | ``bare_read.py`` | time <= 2x |
| ``normalize`` (10,000 meshes) | ``bare_read.py`` | time <= 3x |
| ``render --mode phong`` (10,000 meshes) | ``bare_render.py`` | time <= 1.5x |
| ``render --mode all`` (1M, 4M) | the four modes run separately | time < their sum |
| ``render --mode reference`` 4096x4096 | the same at 512x512 | RSS <= its + the output |
| ``render A B C --output DIR`` | three ``render`` processes | time < their sum |

(Both: time and peak RSS; the output: the float64 image, its coverage and the 8-bit image,
``OUTPUT_BYTES_PER_PIXEL``.) A floor that is a sum (the separate modes, the three renders)
adds the children's median times; its RSS is the largest of theirs (separate processes, never
resident at once). The floors are the shared scripts (``--floors``, default
``../shared/floors`` beside the repository); a row whose floor script is missing is left
out, with a note.

``usdlight`` runs from a byte-compiled copy of the package (`lint_mesh.installed_copy`, as
``pip install`` leaves it; ``--rev REV`` copies it as committed at REV instead, so that
others' unfinished edits in the working tree are not measured), with progress off
(``USDLIGHT_PROGRESS=0``). This process imports neither numpy nor pxr (`lint_mesh`'s
docstring: a child's ``ru_maxrss`` never reads below its launcher's peak), which is why the
stages are written in a child too.

Prints a markdown table (job, size, time, peak RSS, the floor, its time and RSS, the ratios,
the target, met / NOT MET), then what misses its target and by how much; ``--write`` also
writes it to ``benchmarks/results/scale.md`` and ``scale.csv``. ``--quick`` is a fast check
of the script, not a measurement: one round, a 100k-triangle grid, 100 small meshes (20k
triangles), the large reference at 1024x1024. ``--only`` runs some jobs: flat, gouraud,
phong, reference, normalize, lint, all, big-reference, batch.

Exits 0 whether or not the targets are met (a measurement), and 2 when a child fails (a
non-zero exit other than lint's 1, a traceback, a timeout, an INT000 finding): the table is
still printed, its rows marked FAILED.
"""

from __future__ import annotations

import argparse
import compileall
import csv
import io
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import lint_mesh
from lint_mesh import ChildFailed, Run, installed_copy, lint_findings, run_child

REPO = Path(__file__).resolve().parent.parent
FLOORS = REPO.parent / "shared" / "floors"
SCALE_STAGES = Path(__file__).resolve().with_name("scale_stages.py")
RESULTS = REPO / "benchmarks" / "results"

GRIDS = (1_000_000, 4_000_000)
"""The issue's two sizes of one big mesh."""
MESHES = 10_000
"""The issue's production-like stage: 10,000 meshes of 200 triangles."""
BATCH_GRIDS = (10_000, 20_000, 40_000)
"""The batch row's three stages: small, so VTK's start-up (what a batch pays once instead
of three times) is a large share of each render."""
QUICK_GRIDS = (100_000,)
QUICK_MESHES = 100
SMALL_SIZE = 512
"""The default image size, that of every other render row."""
BIG_SIZE = 4096
QUICK_BIG_SIZE = 1024
OUTPUT_BYTES_PER_PIXEL = 32
"""What a reference may hold per pixel beyond the 512x512 render's peak: its float64 RGB
image (24 bytes), the coverage mask (1), the 8-bit display image (3 or 4), rounded up to 32.
Everything else (the G-buffer, the shading) is meant to run in tiles of a fixed size."""
TIMEOUT = 900.0
"""Seconds per child: the slowest, bare_render.py on 10,000 meshes, took 78 s unloaded."""

PREVIEW_MODES = ("flat", "gouraud", "phong")
MODES = (*PREVIEW_MODES, "reference")
JOBS = (*MODES, "normalize", "lint", "all", "big-reference", "batch")


# --- the table: pure functions of the measured figures --------------------------------------


@dataclass(frozen=True, slots=True)
class Target:
    """What a row must meet. Ratios are the product's over the floor's."""

    time: float | None = None
    """time ratio <= this (or < with `strict`)"""
    memory: float | None = None
    """RSS ratio <= this"""
    memory_plus_mib: float | None = None
    """product RSS <= floor RSS + this many MiB"""
    strict: bool = False
    """'costs less than': the time ratio must be below `time`, not equal to it"""

    def text(self) -> str:
        parts = []
        if self.time is not None:
            parts.append(f"time {'<' if self.strict else '<='} {self.time:g}x")
        if self.memory is not None:
            parts.append(f"RSS <= {self.memory:g}x")
        if self.memory_plus_mib is not None:
            parts.append(f"RSS <= floor + {self.memory_plus_mib:.0f} MiB")
        return ", ".join(parts)

    def misses(self, figures: Figures) -> list[str]:
        """What `figures` misses, one phrase each (by how much); empty when met."""
        out = []
        t, m = figures.time_ratio, figures.memory_ratio
        if self.time is not None and (t >= self.time if self.strict else t > self.time):
            out.append(f"time x{t:.2f} against {self.time:g}x ({t / self.time:.2f}x over)")
        if self.memory is not None and m > self.memory:
            out.append(f"RSS x{m:.2f} against {self.memory:g}x ({m / self.memory:.2f}x over)")
        if self.memory_plus_mib is not None:
            extra = figures.peak_mib - figures.floor_mib
            if extra > self.memory_plus_mib:
                out.append(f"RSS +{extra:.0f} MiB against +{self.memory_plus_mib:.0f} MiB")
        return out


@dataclass(frozen=True, slots=True)
class Figures:
    """A row's measured medians: the product's and its floor's."""

    seconds: float
    peak_mib: float
    floor_seconds: float
    floor_mib: float

    @property
    def time_ratio(self) -> float:
        return self.seconds / self.floor_seconds

    @property
    def memory_ratio(self) -> float:
        return self.peak_mib / self.floor_mib


@dataclass(frozen=True, slots=True)
class Row:
    """One line of the table: a job at a size, its floor, its target."""

    job: str
    size: str
    product: tuple[str, ...]
    """children whose times add up to the product's (one, but for the batch's)"""
    floor_name: str
    floor: tuple[str, ...]
    """children whose times add up to the floor's"""
    target: Target
    key: str = ""
    """the --only name of the job"""


@dataclass(slots=True)
class Outcome:
    """A row measured: its figures, or why it could not be."""

    row: Row
    figures: Figures | None = None
    failure: str = ""

    @property
    def misses(self) -> list[str]:
        return [] if self.figures is None else self.row.target.misses(self.figures)

    @property
    def result(self) -> str:
        if self.figures is None:
            return f"FAILED ({self.failure})" if self.failure else "not run"
        return "NOT MET" if self.misses else "met"


def figures_of(row: Row, medians: dict[str, tuple[float, float]]) -> Figures:
    """A row's figures from each child's (median seconds, median peak MiB).

    Times of a sum add; its RSS is the largest (separate processes)."""
    product = [medians[name] for name in row.product]
    floor = [medians[name] for name in row.floor]
    return Figures(
        sum(s for s, _ in product),
        max(m for _, m in product),
        sum(s for s, _ in floor),
        max(m for _, m in floor),
    )


COLUMNS = ("job", "size", "time", "peak RSS", "floor", "floor time", "floor RSS",
           "time ratio", "RSS ratio", "target", "result")  # fmt: skip


def table_cells(outcome: Outcome) -> list[str]:
    """The markdown cells of one row."""
    row, f = outcome.row, outcome.figures
    cells = [row.job, row.size]
    if f is None:
        cells += ["", "", row.floor_name, "", "", "", ""]
    else:
        cells += [f"{f.seconds:.2f} s", f"{f.peak_mib:.0f} MiB", row.floor_name,
                  f"{f.floor_seconds:.2f} s", f"{f.floor_mib:.0f} MiB",
                  f"x{f.time_ratio:.2f}", f"x{f.memory_ratio:.2f}"]  # fmt: skip
    return [*cells, row.target.text(), outcome.result]


def markdown_table(outcomes: Sequence[Outcome]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(table_cells(o)).replace("\n", " ") + " |" for o in outcomes]
    return "\n".join(lines) + "\n"


def csv_table(outcomes: Sequence[Outcome]) -> str:
    """The table with raw numbers (seconds, MiB, ratios unrounded) for other tools."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["job", "size", "seconds", "peak_mib", "floor", "floor_seconds",
                     "floor_mib", "time_ratio", "memory_ratio", "target", "result"])  # fmt: skip
    for o in outcomes:
        f = o.figures
        numbers: list[object] = (
            ["", "", "", ""] if f is None
            else [f"{f.seconds:.4f}", f"{f.peak_mib:.1f}", f"{f.floor_seconds:.4f}",
                  f"{f.floor_mib:.1f}"]
        )  # fmt: skip
        ratios: list[object] = (
            ["", ""] if f is None else [f"{f.time_ratio:.4f}", f"{f.memory_ratio:.4f}"]
        )
        writer.writerow([o.row.job, o.row.size, *numbers[:2], o.row.floor_name, *numbers[2:],
                         *ratios, o.row.target.text(), o.result])  # fmt: skip
    return out.getvalue()


def closing_note(outcomes: Sequence[Outcome]) -> str:
    """What misses its target, by how much, and what failed; or that every target is met."""
    lines = []
    for o in outcomes:
        where = f"{o.row.job} ({o.row.size})"
        if o.figures is None and o.failure:
            lines.append(f"- {where}: FAILED, {o.failure}")
        for miss in o.misses:
            lines.append(f"- {where}: NOT MET, {miss}")
    if not lines:
        return "Every target is met.\n"
    return "Not met:\n" + "\n".join(lines) + "\n"


def size_label(triangles: int) -> str:
    """1000000 -> '1M', 100000 -> '100k', 1234 -> '1234'."""
    for unit, scale in (("M", 1_000_000), ("k", 1_000)):
        if triangles >= scale and triangles % (scale // 10) == 0:
            return f"{triangles / scale:g}{unit}"
    return str(triangles)


# --- the children and the rows ----------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Child:
    argv: tuple[str, ...]
    ok: tuple[int, ...] = (0,)
    lint: bool = False
    """stdout is a lint JSON report: an INT000 finding in it is a failure"""
    writes: str = ""
    """a file (or a folder, not empty) the child must write: removed before each run"""


@dataclass(slots=True)
class Plan:
    children: dict[str, Child] = field(default_factory=dict)
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def usdlight(*args: str) -> tuple[str, ...]:
    return (sys.executable, "-m", "usdlight", *args)


def plan(
    jobs: Iterable[str],
    grids: Sequence[tuple[int, Path]],
    meshes: Sequence[tuple[int, Path]],
    batch: Sequence[Path],
    floors: Path,
    out: Path,
    big_size: int,
) -> Plan:
    """The rows of `jobs` and the children they need, in the order a round runs them.

    `grids` and `meshes` are (triangles, stage) pairs; `out` is a folder for the outputs."""
    jobs = set(jobs)
    p = Plan()
    bare_read, bare_render = floors / "bare_read.py", floors / "bare_render.py"
    have_read, have_render = bare_read.is_file(), bare_render.is_file()
    for script, present in ((bare_read, have_read), (bare_render, have_render)):
        if not present:
            p.notes.append(f"{script} not found: the rows against it are left out")

    def child(name: str, argv: tuple[str, ...], ok: tuple[int, ...] = (0,),
              lint: bool = False, writes: Path | None = None) -> str:  # fmt: skip
        p.children.setdefault(name, Child(argv, ok, lint, str(writes or "")))
        return name

    def render(stage: Path, tag: str, mode: str, size: int = SMALL_SIZE) -> str:
        # all: a folder of one image per mode; one mode: that image
        target = out / (f"{tag}.all" if mode == "all" else f"{tag}.{mode}.{size}.png")
        argv = usdlight("render", str(stage), "--mode", mode, "--size", f"{size}x{size}",
                        "--output", str(target))  # fmt: skip
        return child(f"{mode} {size} {tag}", argv, writes=target)

    def floor_read(stage: Path, tag: str) -> str:
        return child(f"bare_read {tag}", (sys.executable, str(bare_read), str(stage)))

    def floor_render(stage: Path, tag: str) -> str:
        target = out / f"{tag}.bare.png"
        return child(f"bare_render {tag}", (sys.executable, str(bare_render), str(stage),
                     str(target)), writes=target)  # fmt: skip

    def lint(stage: Path, tag: str) -> str:
        argv = usdlight("lint", str(stage), "--format", "json")
        return child(f"lint {tag}", argv, ok=(0, 1), lint=True)

    def normalize(stage: Path, tag: str) -> str:
        target = out / f"{tag}.json"
        argv = usdlight("normalize", str(stage), "--output", str(target))
        return child(f"normalize {tag}", argv, writes=target)

    def row(key: str, job: str, size: str, product: Sequence[str], floor_name: str,
            floor: Sequence[str], target: Target) -> None:  # fmt: skip
        p.rows.append(Row(job, size, tuple(product), floor_name, tuple(floor), target, key))

    preview = Target(time=1.5, memory=1.5)
    for n, stage in grids:
        tag, size = f"grid_{n}", f"{size_label(n)} triangles"
        if have_render:
            for mode in PREVIEW_MODES:
                if mode in jobs:
                    row(mode, f"render --mode {mode}", size,
                        [render(stage, tag, mode)], "bare_render.py",
                        [floor_render(stage, tag)], preview)  # fmt: skip
        if "reference" in jobs:
            row("reference", "render --mode reference", size, [render(stage, tag, "reference")],
                "render --mode phong", [render(stage, tag, "phong")], preview)  # fmt: skip
        if have_read:
            for job, make in (("normalize", normalize), ("lint", lint)):
                if job in jobs:
                    row(job, job, size, [make(stage, tag)], "bare_read.py",
                        [floor_read(stage, tag)], Target(time=2.0, memory=2.0))  # fmt: skip
        if "all" in jobs:
            row("all", "render --mode all", size, [render(stage, tag, "all")],
                "the 4 modes separately", [render(stage, tag, mode) for mode in MODES],
                Target(time=1.0, strict=True))  # fmt: skip
    for m, stage in meshes:
        tag, size = f"meshes_{m}", f"{m:,} meshes"
        if have_read:
            if "lint" in jobs:
                row("lint", "lint", size, [lint(stage, tag)], "bare_read.py",
                    [floor_read(stage, tag)], Target(time=2.0))  # fmt: skip
            if "normalize" in jobs:
                row("normalize", "normalize", size, [normalize(stage, tag)], "bare_read.py",
                    [floor_read(stage, tag)], Target(time=3.0))  # fmt: skip
        if have_render and "phong" in jobs:
            row("phong", "render --mode phong", size, [render(stage, tag, "phong")],
                "bare_render.py", [floor_render(stage, tag)], Target(time=1.5))  # fmt: skip
    if "big-reference" in jobs and grids:
        n, stage = grids[0]
        tag = f"grid_{n}"
        extra = (big_size**2 - SMALL_SIZE**2) * OUTPUT_BYTES_PER_PIXEL / lint_mesh.MIB
        row("big-reference", f"render --mode reference {big_size}x{big_size}",
            f"{size_label(n)} triangles", [render(stage, tag, "reference", big_size)],
            f"reference {SMALL_SIZE}x{SMALL_SIZE}", [render(stage, tag, "reference")],
            Target(memory_plus_mib=extra))  # fmt: skip
    if "batch" in jobs and batch:
        folder = out / "batch"
        argv = usdlight("render", *map(str, batch), "--mode", "phong", "--output", str(folder))
        together = child("batch render", argv, writes=folder)
        alone = [child(f"render {s.stem}", usdlight("render", str(s), "--mode", "phong",
                       "--output", str(out / f"alone_{s.stem}")),
                       writes=out / f"alone_{s.stem}") for s in batch]  # fmt: skip
        sizes = "+".join(size_label(int(s.stem.rsplit("_", 1)[1])) for s in batch)
        row("batch", f"render {' '.join('ABC'[: len(batch)])} --output DIR (phong)",
            f"{sizes} triangles", [together], f"{len(batch)} render processes", alone,
            Target(time=1.0, strict=True))  # fmt: skip
    return p


# --- measuring ------------------------------------------------------------------------------


def clear(child: Child) -> None:
    """Remove what `child` writes, so that a run which writes nothing is caught."""
    path = Path(child.writes)
    if child.writes and path.is_dir():
        shutil.rmtree(path)
    elif child.writes and path.exists():
        path.unlink()


def check(name: str, child: Child, run: Run) -> None:
    """A child that exited as it should must also have written what it writes."""
    if child.lint and lint_findings(run.stdout)["INT000"]:
        raise ChildFailed(f"{name}: a rule raised (INT000)")
    path = Path(child.writes)
    if child.writes and not (any(path.iterdir()) if path.is_dir() else path.is_file()):
        raise ChildFailed(f"{name}: wrote nothing to {path}")


def measure(
    children: dict[str, Child], repeat: int, timeout: float, log: Sequence[str] = ()
) -> tuple[dict[str, tuple[float, float]], dict[str, str]]:
    """Run every child `repeat` rounds, in order within each round.

    Returns each child's (median seconds, median peak MiB), and for a child that failed (it
    is not run again) the first line of why."""
    runs: dict[str, list[Run]] = {name: [] for name in children}
    failed: dict[str, str] = {}
    start = time.perf_counter()
    for round_ in range(repeat):
        for name, c in children.items():
            if name in failed:
                continue
            try:
                clear(c)
                run = run_child(name, list(c.argv), timeout, c.ok)
                check(name, c, run)
            except ChildFailed as exc:
                failed[name] = str(exc).splitlines()[0]
                print(f"child failed: {exc}", file=sys.stderr)
                continue
            runs[name].append(run)
        elapsed = time.perf_counter() - start
        left = elapsed / (round_ + 1) * (repeat - round_ - 1)
        to_go = f", about {left / 60:.0f} min to go" if left else ""
        print(f"round {round_ + 1}/{repeat} done at {elapsed:.0f} s{to_go}", file=sys.stderr)
    medians = {
        name: (statistics.median(r.seconds for r in rs), statistics.median(r.peak_mib for r in rs))
        for name, rs in runs.items()
        if rs and name not in failed
    }
    return medians, failed


def outcomes_of(
    rows: Sequence[Row], medians: dict[str, tuple[float, float]], failed: dict[str, str]
) -> list[Outcome]:
    out = []
    for row in rows:
        broken = [failed[c] for c in (*row.product, *row.floor) if c in failed]
        if broken:
            out.append(Outcome(row, failure=broken[0]))
        else:
            out.append(Outcome(row, figures_of(row, medians)))
    return out


def write_stages(folder: Path, grids: Sequence[int], meshes: Sequence[int]) -> None:
    """Write the stages missing from `folder` with scale_stages.py, in a child."""
    grids = [n for n in grids if not (folder / f"grid_{n}.usdc").is_file()]
    meshes = [m for m in meshes if not (folder / f"meshes_{m}.usdc").is_file()]
    if not grids and not meshes:
        return
    argv = [sys.executable, str(SCALE_STAGES), str(folder), "--grids", *map(str, grids),
            "--meshes", *map(str, meshes)]  # fmt: skip
    started = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    print(f"stages: wrote {len(grids) + len(meshes)} in {folder} "
          f"({time.perf_counter() - started:.0f} s)", file=sys.stderr)  # fmt: skip


def committed_copy(folder: Path, rev: str) -> Path:
    """The package as committed at `rev` (``git archive``), byte-compiled, in `folder`/site:
    what others are editing in the working tree is not measured."""
    root = folder / "site"
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "usdlight"],
                             check=True, capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(root)], input=archive, check=True)
    if not compileall.compile_dir(str(root / "usdlight"), quiet=1):
        raise ChildFailed(f"could not byte-compile usdlight as of {rev}")
    return root


def source(rev: str | None) -> str:
    """Which usdlight is measured, for the header: a commit, or the working tree."""

    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True)
        return done.stdout.strip() if done.returncode == 0 else "?"

    if rev is not None:
        return f"usdlight as committed at {git('rev-parse', '--short', rev)}"
    edited = git("status", "--porcelain", "--", "usdlight") not in ("", "?")
    return f"usdlight from the working tree (HEAD {git('rev-parse', '--short', 'HEAD')}" + (
        ", with uncommitted changes)" if edited else ")"
    )


def header(argv: Sequence[str], repeat: int, what: str, stages: Sequence[Path],
           seconds: float) -> str:  # fmt: skip
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    listed = ", ".join(f"{s.name} ({s.stat().st_size / lint_mesh.MIB:.0f} MiB)" for s in stages)
    return (
        f"`python benchmarks/scale.py{''.join(' ' + a for a in argv)}`: whole processes, "
        f"median of {repeat} interleaved round(s), {os.cpu_count()} cores, load average at "
        f"the end {load}, {seconds / 60:.0f} min in all. {what}, byte-compiled. "
        f"Stages: {listed}.\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, help="rounds; the median is reported (5)")
    parser.add_argument("--quick", action="store_true", help="one round, small stages")
    parser.add_argument("--only", nargs="+", choices=JOBS, metavar="JOB",
                        help=f"these jobs only: {', '.join(JOBS)}")  # fmt: skip
    parser.add_argument("--grids", type=int, nargs="*", help="grid triangle counts (1M 4M)")
    parser.add_argument("--meshes", type=int, nargs="*", help="small-mesh counts (10000)")
    parser.add_argument("--keep", type=Path, metavar="DIR", help="write the stages here, keep them")
    parser.add_argument("--floors", type=Path, default=FLOORS, help="bare_read.py, bare_render.py")
    parser.add_argument("--timeout", type=float, default=TIMEOUT, help="seconds per child")
    parser.add_argument(
        "--rev",
        metavar="REV",
        help="measure usdlight as committed at REV (default: the working tree)",
    )
    parser.add_argument("--write", action="store_true", help="write benchmarks/results/scale.*")
    parser.add_argument("--results", type=Path, default=RESULTS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.repeat is None:
        args.repeat = 1 if args.quick else 5
    grid_sizes = args.grids if args.grids is not None else (QUICK_GRIDS if args.quick else GRIDS)
    mesh_counts = (
        args.meshes if args.meshes is not None else ([QUICK_MESHES] if args.quick else [MESHES])
    )
    if args.repeat < 1 or any(n < 2 for n in grid_sizes) or any(m < 1 for m in mesh_counts):
        parser.error("--repeat must be >= 1, every grid >= 2 triangles, every count >= 1")
    jobs = args.only or JOBS
    if "numpy" in sys.modules or "pxr" in sys.modules:  # see the module docstring
        raise RuntimeError("the measuring process must import neither numpy nor pxr")

    os.environ["USDLIGHT_PROGRESS"] = "0"  # inherited by every child (run_child copies it)
    started = time.perf_counter()
    what = source(args.rev)  # now: HEAD may move while the rounds run
    if args.rev is not None:
        args.rev = what.rsplit(" ", 1)[1]  # the commit named, copied below
    stage_dir = args.keep or Path(tempfile.mkdtemp(prefix="usdlight-scale-"))
    work = Path(tempfile.mkdtemp(prefix="usdlight-scale-work-"))
    try:
        stage_dir.mkdir(parents=True, exist_ok=True)
        write_stages(stage_dir, grid_sizes, mesh_counts)
        batch: list[Path] = []
        if "batch" in jobs:
            write_stages(stage_dir / "batch", BATCH_GRIDS, [])
            batch = [stage_dir / "batch" / f"grid_{n}.usdc" for n in BATCH_GRIDS]
        grids = [(n, stage_dir / f"grid_{n}.usdc") for n in grid_sizes]
        meshes = [(m, stage_dir / f"meshes_{m}.usdc") for m in mesh_counts]
        out = stage_dir / "out" if args.keep else work / "out"  # kept beside kept stages
        out.mkdir(exist_ok=True)
        big = QUICK_BIG_SIZE if args.quick else BIG_SIZE
        p = plan(jobs, grids, meshes, batch, args.floors, out, big)
        lint_mesh.PACKAGE_ROOT[0] = (
            installed_copy(work) if args.rev is None else committed_copy(work, args.rev)
        )
        print(f"{len(p.rows)} rows, {len(p.children)} children, {args.repeat} round(s)",
              file=sys.stderr)  # fmt: skip
        medians, failed = measure(p.children, args.repeat, args.timeout)
        outcomes = outcomes_of(p.rows, medians, failed)
        stages = [s for _, s in (*grids, *meshes)] + batch
        command = sys.argv[1:] if argv is None else argv
        seconds = time.perf_counter() - started
        text = (
            header(command, args.repeat, what, stages, seconds)
            + "".join(f"\n{note}\n" for note in p.notes)
            + "\n"
            + markdown_table(outcomes)
            + "\n"
            + closing_note(outcomes)
        )
    except subprocess.CalledProcessError as exc:
        print(f"child failed: {' '.join(map(str, exc.cmd[:4]))}: exit {exc.returncode}",
              file=sys.stderr)  # fmt: skip
        return 2
    except ChildFailed as exc:
        print(f"child failed: {exc}", file=sys.stderr)
        return 2
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if args.keep is None:
            shutil.rmtree(stage_dir, ignore_errors=True)
    print(text, end="")
    if args.write:
        args.results.mkdir(parents=True, exist_ok=True)
        (args.results / "scale.md").write_text(text)
        (args.results / "scale.csv").write_text(csv_table(outcomes))
    return 2 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
