"""Linting one large mesh against the bare read floor: time and peak memory, per size.

Builds, per size N (a triangle count), one ``.usdc`` stage holding a single UsdGeomMesh
``/World/Grid``: a triangulated regular grid over the height field z = 0.1 sin(x) cos(y),
``subdivisionScheme = "none"``, float32 points, an ``extent``, and faceVarying ``normals``
holding area-weighted averaged vertex normals (unit length, computed with numpy from the
stored float32 points). Stage metadata: upAxis Z, metersPerUnit 1, defaultPrim /World. Then
measures, each as its own child process (so each has its own peak resident set, read from
``os.wait4``), alternating, ``--repeat`` times each:

- ``bare_read``: the shared floor (``--floor``, default ``../shared/floors/bare_read.py``
  beside the repository): ``Usd.Stage.Open``, then every mesh's points, faceVertexCounts,
  faceVertexIndices and ``normals`` as numpy views, every value touched once by one
  reduction. The least any linter that reads the mesh pays: the arrays USD returns for a
  ``.usdc`` map the file and read nothing until touched, and a read that copies them (this
  script's floor before issue 17) pays for a copy no linter needs, which flattered lint's
  memory ratio (x1.25 against a copy, x2.1-x2.7 against the floor). The normals are authored
  as the ``normals`` attribute, not ``primvars:normals``, because the floor reads only that
  one: lint reads either, and both sides must read the same arrays. Without the floor script
  the lint is measured alone, with a message, and no ratio is printed;
- ``lint``: ``python -m usdlight lint STAGE --format json`` (stdout kept in a file and checked
  for ``INT000``; exit 0 or 1 is a result, anything else a failure of the tool), importing a
  byte-compiled copy of the package, as ``pip install`` leaves it (``--source`` runs the
  source tree, which under PYTHONDONTWRITEBYTECODE compiles every module on every run).

Reports the median wall time and the largest peak RSS of each, and their ratios against the
targets (issue 17's: 2x the floor's time and memory). On Linux a child's ``ru_maxrss`` can
never read below its launcher's own peak (exec carries the old address space's high-water
mark over, and subprocess spawns with vfork), so this process imports neither numpy nor pxr
and builds each stage in a child of its own; the ``floor`` line (``python -c pass``) shows
what is left of that effect.

Exits 0 whether or not a target is met (this is a measurement), and 2 when a child fails: a
non-zero exit (other than lint's 1), a traceback, a timeout or an INT000 finding.

    python benchmarks/lint_mesh.py [--sizes 1000000 4000000] [--keep DIR] [--repeat 5]
                                   [--floor PATH] [--source]
"""

from __future__ import annotations

import argparse
import compileall
import importlib
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

MIB = 1024 * 1024
REPO = Path(__file__).resolve().parent.parent
EXTENT = 20.0  # grid side along x, in metres (a few periods of sin x)

FLOOR = REPO.parent / "shared" / "floors" / "bare_read.py"
"""The shared bare-read floor (``--floor``)."""


class ChildFailed(Exception):
    """A measured child process did not finish as a measurement should."""


@dataclass(frozen=True, slots=True)
class Run:
    seconds: float
    peak_mib: float
    stdout: str


@dataclass(frozen=True, slots=True)
class Summary:
    seconds: float  # median wall time
    peak_mib: float  # largest peak RSS over the runs

    @classmethod
    def of(cls, runs: list[Run]) -> Summary:
        return cls(statistics.median(r.seconds for r in runs), max(r.peak_mib for r in runs))


def grid_shape(triangles: int) -> tuple[int, int]:
    """(nx, ny) quads with 2 * nx * ny == triangles when a not-too-thin grid allows it.

    Otherwise (odd counts, counts whose halves have no divisor near their square root) the
    nearest square grid is used; the caller reports the count actually built.
    """
    quads = max(1, triangles // 2)
    root = math.isqrt(quads)
    if triangles % 2 == 0:
        for ny in range(root, 0, -1):
            if quads % ny == 0:
                if quads // ny <= 8 * ny:
                    return quads // ny, ny
                break
    side = max(1, round(math.sqrt(quads)))
    return side, side


def grid_arrays(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The height-field grid of `scale_stages.grid` with its normals per face-vertex.

    numpy is imported in `scale_stages`, here only when called: the measuring process must
    stay small.

    Returns
    -------
    points : ((nx + 1) * (ny + 1), 3) float32
    indices : (2 * nx * ny * 3,) int32
        Triangles wound counter-clockwise seen from +z (right-handed: normals point up).
    normals : (2 * nx * ny * 3, 3) float32
        Per face-vertex, the unit area-weighted average of the face normals at that vertex.
    """
    from scale_stages import grid

    points, indices, vertex = grid(nx, ny, extent=EXTENT)
    return points, indices, vertex[indices]


def write_stage(path: Path, triangles: int) -> int:
    """Write the grid stage; returns the number of triangles actually built."""
    import numpy as np
    from pxr import Gf, Usd, UsdGeom, Vt

    nx, ny = grid_shape(triangles)
    points, indices, normals = grid_arrays(nx, ny)
    faces = len(indices) // 3
    lo, hi = points.min(axis=0), points.max(axis=0)

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    mesh = UsdGeom.Mesh.Define(stage, "/World/Grid")
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
    del points
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(faces, 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(indices))
    del indices
    # the normals attribute, which the bare_read floor reads (it ignores primvars:normals)
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(normals))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.faceVarying)
    del normals
    stage.GetRootLayer().Save()
    return faces


PACKAGE_ROOT = [REPO]
"""Where the children import usdlight from (`installed_copy` moves it)."""


def installed_copy(folder: Path) -> Path:
    """The package copied into `folder` and byte-compiled, as `pip install` leaves it.

    Run from a source tree under PYTHONDONTWRITEBYTECODE (as on this machine), every lint
    would compile usdlight's modules again (about 40 ms); an installed package never does."""
    root = folder / "site"
    shutil.rmtree(root, ignore_errors=True)
    shutil.copytree(REPO / "usdlight", root / "usdlight",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    if not compileall.compile_dir(str(root / "usdlight"), quiet=1):
        raise ChildFailed("could not byte-compile the usdlight copy")
    return root


def run_child(label: str, argv: list[str], timeout: float, ok_codes: tuple[int, ...]) -> Run:
    """Run one child; its own wall time and peak RSS (``ru_maxrss``, KiB on Linux)."""
    env = dict(os.environ, USDLIGHT_DEBUG="1", NO_COLOR="1")
    path = [str(PACKAGE_ROOT[0]), env.get("PYTHONPATH")]
    env["PYTHONPATH"] = os.pathsep.join(filter(None, path))
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        # cwd: a folder with no pyproject.toml above it, so lint runs with its defaults
        proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=err,
            cwd=tempfile.gettempdir(),
            env=env,
        )
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        finally:
            timer.cancel()
        seconds = time.perf_counter() - start
        proc.returncode = code = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode(errors="replace")
        stderr = err.read().decode(errors="replace")
    if code not in ok_codes or "Traceback" in stderr:
        why = f"killed after {timeout:.0f} s" if seconds >= timeout else f"exit code {code}"
        raise ChildFailed(f"{label}: {why}\n{stderr.rstrip()}")
    return Run(seconds, usage.ru_maxrss * 1024 / MIB, stdout)


def lint_findings(stdout: str) -> Counter[str]:
    """Finding codes in a ``usdlight lint --format json`` report (one stage or several)."""
    document = json.loads(stdout)
    stages = document.get("stages", [document])
    return Counter(f["code"] for stage in stages for f in stage.get("findings", []))


def measure(
    path: Path, floor: Path | None, repeat: int, timeout: float
) -> tuple[Summary | None, Summary, Counter[str]]:
    """The floor (None without its script) and the lint on `path`, alternating."""
    bare_argv = [sys.executable, str(floor), str(path)] if floor is not None else None
    lint_argv = [sys.executable, "-m", "usdlight", "lint", str(path), "--format", "json"]
    bare: list[Run] = []
    lint: list[Run] = []
    for _ in range(repeat):
        if bare_argv is not None:
            bare.append(run_child("bare_read", bare_argv, timeout, (0,)))
        lint.append(run_child("lint", lint_argv, timeout, (0, 1)))
    codes = lint_findings(lint[-1].stdout)
    if codes["INT000"]:
        raise ChildFailed(f"lint {path.name}: a rule raised (INT000)\n{lint[-1].stdout}")
    return (Summary.of(bare) if bare else None), Summary.of(lint), codes


def build(n: int, path: Path, timeout: float) -> tuple[int, float, float]:
    """Build one stage in a child: (triangles built, seconds inside the child, peak RSS MiB)."""
    argv = [sys.executable, str(Path(__file__).resolve()), "--build", str(n), str(path)]
    run = run_child("build", argv, timeout, (0,))
    result = json.loads(run.stdout)
    return int(result["triangles"]), float(result["seconds"]), run.peak_mib


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=[1_000_000, 4_000_000],
        metavar="N",
        help="triangle counts (1000000 4000000)",
    )
    parser.add_argument("--keep", type=Path, metavar="DIR", help="write stages here and keep them")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each child (5)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per child (600)")
    parser.add_argument("--floor", type=Path, default=FLOOR, help="the bare_read.py floor")
    parser.add_argument("--time-target", type=float, default=2.0, help="lint/floor time (2)")
    parser.add_argument("--memory-target", type=float, default=2.0, help="lint/floor RSS (2)")
    parser.add_argument(
        "--source",
        action="store_true",
        help="run lint from the source tree instead of a byte-compiled copy",
    )
    parser.add_argument("--build", nargs=2, metavar=("N", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.build is not None:  # the builder child: one stage, then its own timing as JSON
        for module in ("numpy", "pxr.Usd", "pxr.UsdGeom"):  # imported before the clock starts
            importlib.import_module(module)
        start = time.perf_counter()
        built = write_stage(Path(args.build[1]), int(args.build[0]))
        print(json.dumps({"triangles": built, "seconds": time.perf_counter() - start}))
        return 0
    if args.repeat < 1 or any(n < 2 for n in args.sizes):
        parser.error("--repeat must be >= 1 and every size >= 2")

    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        folder = args.keep
    else:
        folder = Path(tempfile.mkdtemp(prefix="usdlight-bench-"))
    worst_time = worst_memory = 0.0
    try:
        if not args.source:
            PACKAGE_ROOT[0] = installed_copy(folder)
        print(
            "package:    usdlight "
            + ("from the source tree" if args.source else "copied and byte-compiled, as installed")
        )
        floor = run_child("floor", [sys.executable, "-c", "pass"], args.timeout, (0,))
        print(f"floor:      python -c pass {floor.peak_mib:.0f} MiB (lowest child peak)")
        stages: list[tuple[int, Path]] = []
        for n in args.sizes:
            path = folder / f"grid_{n}.usdc"
            built, seconds, peak = build(n, path, args.timeout)
            size_mib = path.stat().st_size / MIB
            print(
                f"stage:      {path.name}, {built} triangles, {size_mib:.0f} MiB, "
                f"built in {seconds:.2f} s, builder peak {peak:.0f} MiB"
            )
            stages.append((built, path))

        floor_script: Path | None = args.floor
        if not args.floor.is_file():
            print(f"bare_read:  {args.floor} not found: lint measured alone, no ratios")
            floor_script = None
        for built, path in stages:
            bare, lint, codes = measure(path, floor_script, args.repeat, args.timeout)
            found = ", ".join(f"{c} x{k}" for c, k in sorted(codes.items())) or "none"
            line = f"lint {lint.seconds:.2f} s, {lint.peak_mib:.0f} MiB"
            if bare is not None:
                time_ratio = lint.seconds / bare.seconds
                memory_ratio = lint.peak_mib / bare.peak_mib
                worst_time = max(worst_time, time_ratio)
                worst_memory = max(worst_memory, memory_ratio)
                line = (
                    f"bare_read {bare.seconds:.2f} s, {bare.peak_mib:.0f} MiB | {line} | "
                    f"ratio time x{time_ratio:.2f} (target <= {args.time_target:g}), "
                    f"memory x{memory_ratio:.2f} (target <= {args.memory_target:g})"
                )
            print(f"{built} triangles: {line} | findings: {found}")
    except ChildFailed as exc:
        print(f"child failed: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)

    if not args.floor.is_file():
        return 0
    verdict = {True: "PASS", False: "FAIL"}
    print(
        f"time:       {verdict[worst_time <= args.time_target]} "
        f"(worst x{worst_time:.2f}, target <= {args.time_target:g})"
    )
    print(
        f"memory:     {verdict[worst_memory <= args.memory_target]} "
        f"(worst x{worst_memory:.2f}, target <= {args.memory_target:g})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
