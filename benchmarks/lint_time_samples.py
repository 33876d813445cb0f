"""`lint --time all` on a deforming mesh against the bare cost of reading its samples.

Builds one ``.usdc`` stage: a UsdGeomMesh ``/World/Wave``, a triangulated regular grid of
about ``--triangles`` triangles (default 100,000) over the travelling wave
z = 0.1 sin(x + 0.1 t) cos(y), with ``points`` and vertex-interpolated ``primvars:normals``
(the analytic unit normals of the wave) sampled at every one of ``--frames`` frames
(default 100), topology authored once. Then measures in this one process, alternating,
``--repeat`` times each (median wall time):

- ``bare``: ``Usd.Stage.Open`` and ``np.array(attr.Get(t))`` (a copy) of the points and the
  normals at every sample, plus the topology once: the floor any linter that looks at every
  sample pays;
- ``default``: ``engine.lint_file(stage)``: the default lint (EarliestTime: one sample);
- ``all``: ``engine.lint_file(stage, time="all")``: every sample;
- ``per-time`` (once, unless ``--no-per-time``): ``lint_file(stage, time=t)`` for every
  frame, the cost of re-reading and re-linting the whole stage per time code, which
  ``--time all`` avoids.

Prints the times and the ratios all / bare, all / default and per-time / all. Exits 0 (this
is a measurement), 2 when a lint reports INT000 or ``--time all`` misses a planted defect:
with ``--plant`` (default on) the normals of frame ``frames // 2`` are flipped, and the
``all`` run must report GEO304 at that time and only there.

    python benchmarks/lint_time_samples.py [--triangles 100000] [--frames 100] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

EXTENT = 20.0
"""The grid's side along x, in metres (a few periods of the wave)."""


def wave(nx: int, ny: int, t: float) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """Points ((nx + 1) * (ny + 1), 3) and their analytic unit normals at frame `t`."""
    xs = np.linspace(0.0, EXTENT, nx + 1)
    ys = np.linspace(0.0, EXTENT * ny / nx, ny + 1)
    x, y = np.meshgrid(xs, ys)
    phase = x + 0.1 * t
    z = 0.1 * np.sin(phase) * np.cos(y)
    points = np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.float32)
    n = np.stack([-0.1 * np.cos(phase) * np.cos(y), 0.1 * np.sin(phase) * np.sin(y),
                  np.ones_like(x)], axis=-1).reshape(-1, 3)  # fmt: skip
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return points, n.astype(np.float32)


def write_stage(path: Path, triangles: int, frames: int, plant: int | None) -> int:
    """Write the deforming grid; returns the number of triangles built."""
    quads = max(1, triangles // 2)
    nx = max(1, round(math.sqrt(quads)))
    ny = max(1, quads // nx)
    row = nx + 1
    v00 = (np.arange(ny, dtype=np.int32)[:, None] * row + np.arange(nx, dtype=np.int32)).ravel()
    tris = np.stack([v00, v00 + 1, v00 + row + 1, v00, v00 + row + 1, v00 + row], axis=-1)
    indices = np.ascontiguousarray(tris.reshape(-1))
    faces = len(indices) // 3

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(frames)
    mesh = UsdGeom.Mesh.Define(stage, "/World/Wave")
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(faces, 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(indices))
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([(0.5, 0.5, 0.5)]))
    normals = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
        "normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.vertex
    )
    points_attr = mesh.CreatePointsAttr()
    for frame in range(1, frames + 1):
        points, n = wave(nx, ny, float(frame))
        points_attr.Set(Vt.Vec3fArray.FromNumpy(points), frame)
        normals.Set(Vt.Vec3fArray.FromNumpy(-n if frame == plant else n), frame)
    stage.GetRootLayer().Save()
    return faces


def bare(path: Path) -> int:
    """Open the stage and copy every sample's points and normals (topology once)."""
    stage = Usd.Stage.Open(str(path))
    kept = 0
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        kept += np.array(mesh.GetFaceVertexCountsAttr().Get()).size
        kept += np.array(mesh.GetFaceVertexIndicesAttr().Get()).size
        attrs = [mesh.GetPointsAttr(), UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").GetAttr()]
        times = sorted({t for a in attrs for t in a.GetTimeSamples()})
        for t in times:
            for a in attrs:
                kept += np.array(a.Get(t)).size
    return kept


def timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--triangles", type=int, default=100_000)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-per-time", action="store_true", help="skip the per-time run")
    parser.add_argument("--no-plant", action="store_true", help="no flipped frame")
    args = parser.parse_args(argv)

    from usdlight.engine import lint_file

    plant = None if args.no_plant else max(1, args.frames // 2)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "wave.usdc"
        start = time.perf_counter()
        faces = write_stage(path, args.triangles, args.frames, plant)
        print(f"stage: {faces} triangles, {args.frames} frames of points and normals, "
              f"{path.stat().st_size / 2**20:.0f} MiB, written in "
              f"{time.perf_counter() - start:.1f} s")  # fmt: skip
        runs: dict[str, list[float]] = {"bare": [], "default": [], "all": []}
        results: dict[str, Any] = {}
        for _ in range(args.repeat):
            for name, fn in (
                ("bare", lambda: bare(path)),
                ("default", lambda: lint_file(str(path))),
                ("all", lambda: lint_file(str(path), time="all")),
            ):
                seconds, results[name] = timed(fn)
                runs[name].append(seconds)
        med = {k: statistics.median(v) for k, v in runs.items()}
        for name in ("bare", "default", "all"):
            print(f"{name:>8}: {med[name]:7.3f} s (median of {args.repeat})")
        print(f"all / bare    = {med['all'] / med['bare']:.2f}")
        print(f"all / default = {med['all'] / med['default']:.2f}")
        print(f"all per frame = {1000 * med['all'] / args.frames:.1f} ms")
        if not args.no_per_time:
            seconds, _ = timed(
                lambda: [lint_file(str(path), time=float(t)) for t in range(1, args.frames + 1)]
            )
            print(f"per-time: {seconds:7.3f} s (lint_file at each frame, once); "
                  f"per-time / all = {seconds / med['all']:.2f}")  # fmt: skip

        failed = False
        for name in ("default", "all"):
            if any(f.code == "INT000" for f in results[name].findings):
                print(f"{name}: INT000 {[f.message for f in results[name].findings]}")
                failed = True
        if plant is not None:
            flips = [f for f in results["all"].findings if f.code == "GEO304"]
            got = [f.data.get("times") for f in flips]
            if got != [[float(plant)]]:
                print(f"--time all should find GEO304 at {plant} only, found {got}")
                failed = True
    return 2 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
