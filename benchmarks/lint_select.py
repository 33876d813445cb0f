"""`lint --select LUX | MAT | GEO` and the full lint on one large mesh, against a bare open.

Builds (as `benchmarks/lint_mesh.py` does, with its builder) one ``.usdc`` stage holding a
single UsdGeomMesh ``/World/Grid`` of ``--triangles`` triangles (default 4,000,000: float32
points, faceVarying ``primvars:normals``, an ``extent``), plus a SphereLight and a
UsdPreviewSurface material bound to the grid, so that every family has something to read.
Then runs, each as its own child process (its own wall time and peak RSS), interleaved,
``--repeat`` times each:

- ``open``: ``Usd.Stage.Open`` and a traversal, no value read: what any tool that reads no
  array pays (pxr's import included);
- ``bare_read``: the shared floor script (``/work/shared/floors/bare_read.py``, or
  ``--floor``): open, read every mesh's points, counts, indices and normals and touch
  every value once: the floor of a lint that reads the mesh;
- ``imports+open``: what any usdlight lint pays before it reads a value: the interpreter,
  the imports ``lint`` makes (usdlight's CLI, its rules, numpy, the pxr schema modules
  extraction uses), then ``open``;
- ``lint LUX``, ``lint MAT``, ``lint GEO``, ``lint all``: ``python -m usdlight lint STAGE
  --format json [--select X]`` from a byte-compiled copy of the package, as installed
  (``lint_mesh.installed_copy``); stdout is checked (no INT000, the families' findings
  only).

Prints, per child, the minimum and the median wall time and the largest peak RSS, and each
lint's ratios to ``open`` and to ``bare_read`` (of the minima: the machine is shared, and
the least time is the one least disturbed). What a lint reads is in `usdlight.engine`'s
module docs: ``--select LUX`` reads the light and, of the grid, neither points, normals nor
faces, so it should cost about what ``imports+open`` costs (printed as a ratio too).

Exits 0 (this is a measurement), 2 when a child fails.

    python benchmarks/lint_select.py [--triangles 4000000] [--repeat 5] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

import lint_mesh
from lint_mesh import ChildFailed, Run, installed_copy, run_child

REPO = Path(__file__).resolve().parent.parent
FLOOR = REPO.parent / "shared" / "floors" / "bare_read.py"

OPEN = """\
import sys
from pxr import Usd
stage = Usd.Stage.Open(sys.argv[1])
print(sum(1 for _ in stage.Traverse()))
"""

DRESS = """\
import sys
from pxr import Sdf, Usd, UsdLux, UsdShade
stage = Usd.Stage.Open(sys.argv[1])
UsdLux.SphereLight.Define(stage, "/World/Key").CreateIntensityAttr(-1.0)
material = UsdShade.Material.Define(stage, "/World/Look")
surface = UsdShade.Shader.Define(stage, "/World/Look/Surface")
surface.CreateIdAttr("UsdPreviewSurface")
surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(2.0)
material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
grid = stage.GetPrimAtPath("/World/Grid")
UsdShade.MaterialBindingAPI.Apply(grid).Bind(material)
stage.GetRootLayer().Save()
"""
"""A light with a negative intensity (LUX104) and a material with roughness 2 (out of its
range: a MAT finding), bound to the grid."""

IMPORTS = """\
import sys
import usdlight.cli, usdlight.engine, usdlight.scene.extract, usdlight.report.json
from pxr import Usd
stage = Usd.Stage.Open(sys.argv[1])
print(sum(1 for _ in stage.Traverse()))
"""

SELECTIONS = ("LUX", "MAT", "GEO", "ALL")


def _codes(stdout: str) -> list[str]:
    document = json.loads(stdout)
    return sorted({f["code"] for stage in document["stages"] for f in stage["findings"]})


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, default=4_000_000, help="grid size (4000000)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each child (5)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per child (600)")
    parser.add_argument("--floor", type=Path, default=FLOOR, help="the bare_read.py floor")
    parser.add_argument("--keep", type=Path, metavar="DIR", help="write the stage here, keep it")
    args = parser.parse_args()
    if args.repeat < 1 or args.triangles < 2:
        parser.error("--repeat must be >= 1 and --triangles >= 2")
    folder = args.keep or Path(tempfile.mkdtemp(prefix="usdlight-select-"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        lint_mesh.PACKAGE_ROOT[0] = installed_copy(folder)
        stage = folder / f"grid_{args.triangles}.usdc"
        built, seconds, _ = lint_mesh.build(args.triangles, stage, args.timeout)
        run_child("dress", [sys.executable, "-c", DRESS, str(stage)], args.timeout, (0,))
        size = stage.stat().st_size / lint_mesh.MIB
        print(
            f"stage:      {stage.name}, {built} triangles, {size:.0f} MiB, built in {seconds:.1f} s"
        )
        children: dict[str, tuple[list[str], tuple[int, ...]]] = {
            "open": ([sys.executable, "-c", OPEN, str(stage)], (0,)),
            "imports+open": ([sys.executable, "-c", IMPORTS, str(stage)], (0,)),
        }
        if args.floor.is_file():
            children["bare_read"] = ([sys.executable, str(args.floor), str(stage)], (0,))
        else:
            print(f"floor:      {args.floor} not found: no bare_read line")
        for selection in SELECTIONS:
            argv = [sys.executable, "-m", "usdlight", "lint", str(stage), "--format", "json"]
            if selection != "ALL":
                argv += ["--select", selection]
            children[f"lint {selection}"] = (argv, (0, 1))
        runs: dict[str, list[Run]] = {name: [] for name in children}
        for _ in range(args.repeat):  # interleaved: each round runs every child once
            for name, (argv, ok) in children.items():
                runs[name].append(run_child(name, argv, args.timeout, ok))
        for selection in SELECTIONS:
            codes = _codes(runs[f"lint {selection}"][-1].stdout)
            if "INT000" in codes:
                raise ChildFailed(f"lint {selection}: a rule raised (INT000)")
            stray = [c for c in codes if selection != "ALL" and not c.startswith(selection)]
            if stray:
                raise ChildFailed(f"lint {selection}: findings of other families {stray}")
            print(f"findings:   lint {selection}: {', '.join(codes) or 'none'}")
    except ChildFailed as exc:
        print(f"child failed: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)

    least = {name: min(r.seconds for r in rs) for name, rs in runs.items()}
    print(f"runs:       {args.repeat} of each child, interleaved; times min / median, peak RSS")
    for name, rs in runs.items():
        median = statistics.median(r.seconds for r in rs)
        peak = max(r.peak_mib for r in rs)
        line = f"{name:<14}{least[name]:6.2f} s / {median:6.2f} s  {peak:6.0f} MiB"
        if name.startswith("lint"):
            line += f"  x{least[name] / least['open']:.2f} open"
            line += f", x{least[name] / least['imports+open']:.2f} imports+open"
            if "bare_read" in least:
                line += f", x{least[name] / least['bare_read']:.2f} bare_read"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
