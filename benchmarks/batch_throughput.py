"""Batch linting throughput: stages per second with one worker process and with two.

Writes ``--stages`` (default 500) small ``.usda`` stages into a temporary folder, each a
cube ``UsdGeomMesh`` (flat faceVarying normals on most, none on every seventh, varied size
and position), one light (sphere, distant, rect or a shaped sphere spot, varied intensity
and colour), and a ``UsdPreviewSurface`` material bound to the cube (varied diffuse colour,
roughness and metallic); upAxis, metersPerUnit and defaultPrim authored. Then lints the
folder with the in-process serial ``lint_paths`` (for reference, first), then with
``usdlight.batch.lint_batch`` at ``jobs=1`` and ``jobs=2`` (worker start-up included: it is
part of what a batch costs), checks the three reports are equal, prints stages/second and
the speed-up, and removes the folder (unless ``--keep``).

    python benchmarks/batch_throughput.py [--stages 500] [--keep DIR]
    python benchmarks/batch_throughput.py --crossover [--repeat 3]

``--crossover`` measures where worker processes start to pay: for batches of 2 to 384
(``--sizes``) of these stages it times the in-process serial lint and
``lint_batch(jobs=2)`` (best of ``--repeat`` runs each, worker start-up included), prints
both and the ratio, and the measured start-up of one worker (``_Worker`` until "ready").
``usdlight.batch.MIN_BATCH_STAGES`` comes from it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

from usdlight.batch import lint_batch
from usdlight.engine import lint_paths
from usdlight.findings import Report

CUBE_POINTS = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
# Outward-facing quads (counter-clockwise seen from outside), with their face normals.
CUBE_FACES = [
    ((0, 1, 3, 2), (-1, 0, 0)),
    ((4, 6, 7, 5), (1, 0, 0)),
    ((0, 4, 5, 1), (0, -1, 0)),
    ((2, 3, 7, 6), (0, 1, 0)),
    ((0, 2, 6, 4), (0, 0, -1)),
    ((1, 5, 7, 3), (0, 0, 1)),
]


def write_stage(path: Path, i: int) -> None:
    """Write stage number `i` (a cube, a light, a material; parameters vary with i)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01 if i % 2 else 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())

    size = 0.5 + (i % 5) * 0.25
    mesh = UsdGeom.Mesh.Define(stage, "/World/Cube")
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*p) * size for p in CUBE_POINTS]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * 6))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([v for face, _ in CUBE_FACES for v in face]))
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-size), Gf.Vec3f(size)]))
    if i % 7:
        normals = [Gf.Vec3f(*n) for _, n in CUBE_FACES for _ in range(4)]
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
            "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.faceVarying
        )
        primvar.Set(Vt.Vec3fArray(normals))
    UsdGeom.XformCommonAPI(mesh).SetTranslate(Gf.Vec3d(i % 3, 0, -(i % 4)))

    kind = i % 4
    color = Gf.Vec3f(1.0, 0.8 + 0.05 * (i % 4), 0.6 + 0.1 * (i % 3))
    light: UsdLux.BoundableLightBase | UsdLux.NonboundableLightBase
    if kind == 0:
        light = UsdLux.SphereLight.Define(stage, "/World/Key")
        light.CreateRadiusAttr(0.1)
    elif kind == 1:
        light = UsdLux.DistantLight.Define(stage, "/World/Key")
        light.CreateAngleAttr(0.53)
    elif kind == 2:
        light = UsdLux.RectLight.Define(stage, "/World/Key")
        light.CreateWidthAttr(1.0)
        light.CreateHeightAttr(0.5)
    else:
        light = UsdLux.SphereLight.Define(stage, "/World/Key")
        light.CreateTreatAsPointAttr(True)
        shaping = UsdLux.ShapingAPI.Apply(light.GetPrim())
        shaping.CreateShapingConeAngleAttr(20.0 + i % 40)
        shaping.CreateShapingConeSoftnessAttr(0.0)
    light.CreateIntensityAttr(10.0 + i)
    light.CreateColorAttr(color)
    UsdGeom.XformCommonAPI(light.GetPrim()).SetTranslate(Gf.Vec3d(0, 4, 4))

    material = UsdShade.Material.Define(stage, "/World/Looks/Surface")
    shader = UsdShade.Shader.Define(stage, "/World/Looks/Surface/Preview")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(
        Gf.Vec3f(0.1 + 0.8 * (i % 10) / 10, 0.5, 0.9 - 0.8 * (i % 10) / 10)
    )
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.1 + 0.08 * (i % 10))
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(i % 2))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    stage.GetRootLayer().Save()


def measure(label: str, run: Callable[[], Report], count: int) -> tuple[float, Report]:
    """Time `run()` once; print seconds and stages per second."""
    start = time.perf_counter()
    report = run()
    seconds = time.perf_counter() - start
    print(f"{label:<28} {seconds:7.2f} s  {count / seconds:8.1f} stages/s")
    return seconds, report


def _best(run: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def crossover(repeat: int, sizes: tuple[int, ...]) -> int:
    """Serial in-process vs two workers for growing batches; the worker start-up."""
    from usdlight.batch import _Worker

    root = Path(tempfile.mkdtemp(prefix="usdlight-crossover-"))
    try:
        for i in range(max(sizes)):
            write_stage(root / f"asset_{i:04d}.usda", i)
        stages = sorted(str(p) for p in root.iterdir())
        lint_paths(stages[:2])  # imports done once, as in a CLI run that lints in-process
        startups = []
        for _ in range(repeat):
            start = time.perf_counter()
            worker = _Worker()
            worker.wait_ready()
            startups.append(time.perf_counter() - start)
            worker.stop()
        print(f"one worker's start-up (import usdlight and pxr): best {min(startups):.3f} s, "
              f"worst {max(startups):.3f} s ({len(os.sched_getaffinity(0))} CPUs)")  # fmt: skip
        print(f"{'stages':>6} {'bytes':>9} {'serial s':>9} {'jobs=2 s':>9} {'jobs2/serial':>12}")
        for n in sizes:
            some = stages[:n]
            size = sum(Path(p).stat().st_size for p in some)
            serial = _best(lambda some=some: lint_paths(some), repeat)
            pooled = _best(lambda some=some: lint_batch(some, jobs=2), repeat)
            print(f"{n:>6} {size:>9} {serial:>9.3f} {pooled:>9.3f} {pooled / serial:>12.2f}")
        return 0
    finally:
        shutil.rmtree(root, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stages", type=int, default=500)
    parser.add_argument("--keep", type=Path, help="write the stages here and keep them")
    parser.add_argument("--crossover", action="store_true", help="find where workers pay")
    parser.add_argument("--repeat", type=int, default=3, help="runs per point (--crossover)")
    parser.add_argument(
        "--sizes",
        default="2,4,8,16,32,64,128,192,256,384",
        help="batch sizes for --crossover (comma-separated)",
    )
    args = parser.parse_args()
    if args.crossover:
        return crossover(args.repeat, tuple(int(v) for v in args.sizes.split(",")))

    folder = args.keep or Path(tempfile.mkdtemp(prefix="usdlight-batch-"))
    try:
        folder.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        for i in range(args.stages):
            write_stage(folder / f"asset_{i:04d}.usda", i)
        print(
            f"wrote {args.stages} stages in {time.perf_counter() - start:.2f} s "
            f"({len(os.sched_getaffinity(0))} CPUs available)"
        )
        paths = [str(folder)]
        n = args.stages
        _, r0 = measure("lint_paths (serial, no pool)", lambda: lint_paths(paths), n)
        t1, r1 = measure("lint_batch jobs=1", lambda: lint_batch(paths, jobs=1), n)
        t2, r2 = measure("lint_batch jobs=2", lambda: lint_batch(paths, jobs=2), n)
        same = r1 == r0 and r2 == r0
        print(f"speed-up jobs=2 vs jobs=1: {t1 / t2:.2f}x   reports equal: {same}")
        findings = sum(len(r.findings) for r in r0.stages)
        print(f"findings: {findings} over {n} stages")
        return 0 if same else 1
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
