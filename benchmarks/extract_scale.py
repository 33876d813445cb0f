"""Extraction (`scene_from_stage`) against the floor's own read, in one process.

    python benchmarks/extract_scale.py [--stages DIR] [--meshes 2000 10000]
        [--grids 1000000 4000000] [--repeat 3]

For each of the issue-17 stages (written by `scale_stages.py` into ``--stages``, or into a
temporary folder; a stage already there is reused), in one process and interleaved
``--repeat`` times:

- ``bare``: what ``/work/shared/floors/bare_read.py`` does, as a function: open the stage,
  read every mesh's points, counts, indices and normals and touch every value once;
- ``extract``: `open_stage` and `scene_from_stage` with everything read but OpenUSD's own
  validators (`Reads.usd_validation`: the USD4xx rules' C++ validators, not extraction);
- ``meshes``: the same reading only the meshes (no lights, materials or cameras);
- ``all``: `scene_from_stage` with the default `READ_ALL` (the validators too).

Times are CPU seconds of this process (`time.process_time`, USD's worker threads
included): the machine is shared, and CPU time is what another process's load disturbs
least. Prints the minimum of each and its ratio to ``bare``'s minimum. Exits 0 (this is a
measurement).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom

from usdlight.scene.extract import scene_from_stage
from usdlight.scene.model import READ_ALL, Reads
from usdlight.stage import open_stage

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scale_stages

VARIANTS: dict[str, Reads] = {
    "extract": dataclasses.replace(READ_ALL, usd_validation=False),
    "meshes": dataclasses.replace(
        READ_ALL, usd_validation=False, lights=False, materials=False, cameras=False
    ),
    "all": READ_ALL,
}


def bare_read(path: str) -> float:
    """The floor `bare_read.py`, in process: its one reduction's total."""
    stage = Usd.Stage.Open(path)
    total = 0.0
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(prim)
            for attr in (
                m.GetPointsAttr(),
                m.GetFaceVertexCountsAttr(),
                m.GetFaceVertexIndicesAttr(),
                m.GetNormalsAttr(),
            ):
                a = attr.Get()
                if a is not None:
                    total += float(np.add.reduce(np.asarray(a), axis=None, dtype=np.float64))
    return total


def extract(path: str, reads: Reads) -> int:
    return len(scene_from_stage(open_stage(path), None, reads).meshes)


def cpu_seconds(fn: Callable[[], object]) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def stage_paths(folder: Path, meshes: list[int], grids: list[int]) -> list[Path]:
    """The stages, written by `scale_stages` unless already in `folder`."""
    out = []
    for n in meshes:
        path = folder / f"meshes_{n}.usdc"
        if not path.exists():
            scale_stages.write_meshes(path, n)
        out.append(path)
    for n in grids:
        path = folder / f"grid_{n}.usdc"
        if not path.exists():
            scale_stages.write_grid(path, n)
        out.append(path)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stages", type=Path, default=None)
    parser.add_argument("--meshes", type=int, nargs="*", default=[2_000, 10_000])
    parser.add_argument("--grids", type=int, nargs="*", default=[1_000_000, 4_000_000])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.stages or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        names = ["bare", *VARIANTS]
        print(f"{'stage':24s}" + "".join(f"{n:>18s}" for n in names))
        for path in stage_paths(folder, args.meshes, args.grids):
            times: dict[str, list[float]] = {n: [] for n in names}
            stage = str(path)
            for _ in range(args.repeat):  # interleaved: a load spike hits every variant
                times["bare"].append(cpu_seconds(lambda s=stage: bare_read(s)))
                for name, reads in VARIANTS.items():
                    times[name].append(cpu_seconds(lambda s=stage, r=reads: extract(s, r)))
            floor = min(times["bare"])
            cells = [f"{floor:8.2f} s (1.00x)"]
            cells += [f"{min(times[n]):8.2f} s ({min(times[n]) / floor:.2f}x)" for n in VARIANTS]
            print(f"{path.name:24s}" + "".join(f"{c:>18s}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
