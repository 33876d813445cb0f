"""`check_mesh` speed on the two mesh populations users have: one huge mesh, many small ones.

Workloads (built in the measuring process, not timed):

- ``huge``: one triangulated height-field grid of ``--triangles`` triangles (default 4M),
  float32 points, int32 indices and faceVarying unit normals (the grid of
  `benchmarks/lint_mesh.py`), checked once per call;
- ``small``: ``--meshes`` (default 10,000) grids of 200 triangles each, as extraction gives
  them (float32 points, int32 indices), every third with vertex-interpolated normals, every
  seventh with one face's normals reversed (so GEO304's causes are worked out too), all
  checked one after another per call.

Each child process builds one workload and times ``--inner`` calls (the best is kept: the
first call pays numpy's own warm-up). ``--compare OLD NEW`` runs children with
``PYTHONPATH=OLD`` and ``PYTHONPATH=NEW`` alternately, ``--repeat`` times each, and prints
the minimum of each (others share the machine: the minimum is the least disturbed run):

    python benchmarks/mesh_checks_speed.py --compare /work/old /work/main [--repeat 5]
    python benchmarks/mesh_checks_speed.py --child huge     # one child, this tree
    python benchmarks/mesh_checks_speed.py --compare /work/old /work/main --workloads huge

Exits 0 (this is a measurement).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
SMALL_CELLS = 10
"""Each small mesh is a SMALL_CELLS x SMALL_CELLS grid of quads split in two: 200 triangles."""


def huge_meshes(triangles: int) -> list[Any]:
    """One grid of about `triangles` triangles with faceVarying normals (as MeshRecords)."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    from lint_mesh import grid_arrays, grid_shape

    from usdlight.scene.model import MeshRecord, PrimvarData

    nx, ny = grid_shape(triangles)
    points, indices, normals = grid_arrays(nx, ny)
    n_faces = indices.shape[0] // 3
    return [MeshRecord(
        path="/World/Grid", layer=None, points=points,
        face_vertex_counts=np.full(n_faces, 3, dtype=np.int32),
        face_vertex_indices=indices.astype(np.int32), world_matrix=np.eye(4),
        subdivision_scheme="none",
        normals=PrimvarData(normals, "faceVarying", name="primvars:normals",
                            type_name="normal3f[]"),
    )]  # fmt: skip


def small_meshes(count: int) -> list[Any]:
    """`count` grids of 200 triangles (see the module docstring)."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    from lint_mesh import grid_arrays

    from usdlight.scene.model import MeshRecord, PrimvarData

    points, indices, normals = grid_arrays(SMALL_CELLS, SMALL_CELLS)
    n_faces = indices.shape[0] // 3
    counts = np.full(n_faces, 3, dtype=np.int32)
    vertex = np.zeros((points.shape[0], 3), dtype=np.float32)
    vertex[indices] = normals  # every corner of a point carries the same averaged normal
    out = []
    for i in range(count):
        shift = np.float32(i % 97)
        fv = normals.copy()
        if i % 7 == 0:
            fv[3 * (i % n_faces) : 3 * (i % n_faces) + 3] *= -1.0
        primvar = (PrimvarData(vertex, "vertex", name="primvars:normals", type_name="normal3f[]")
                   if i % 3 == 0 else
                   PrimvarData(fv, "faceVarying", name="primvars:normals",
                               type_name="normal3f[]"))  # fmt: skip
        out.append(MeshRecord(
            path=f"/World/M{i}", layer=None, points=points + shift, face_vertex_counts=counts,
            face_vertex_indices=indices.astype(np.int32), world_matrix=np.eye(4),
            subdivision_scheme="none", normals=primvar,
        ))  # fmt: skip
    return out


def child(workload: str, inner: int, triangles: int, meshes: int) -> dict[str, Any]:
    """Build one workload here and time `inner` passes of check_mesh over it."""
    from usdlight.scene.mesh_checks import check_mesh

    records = huge_meshes(triangles) if workload == "huge" else small_meshes(meshes)
    times = []
    flipped = 0
    for _ in range(inner):
        start = time.perf_counter()
        flipped = sum(check_mesh(r).flipped_faces.count for r in records)
        times.append(time.perf_counter() - start)
    return {"workload": workload, "best": min(times), "times": times, "flipped": flipped}


def compare(roots: list[str], repeat: int, args: argparse.Namespace) -> None:
    """Children of every root alternately, per workload; the minimum of each."""
    for workload in args.workloads:
        best: dict[str, float] = {}
        flips: dict[str, int] = {}
        for _ in range(repeat):
            for root in roots:
                env = dict(os.environ, PYTHONPATH=root)
                argv = [sys.executable, str(Path(__file__).resolve()), "--child", workload,
                        "--inner", str(args.inner), "--triangles", str(args.triangles),
                        "--meshes", str(args.meshes)]  # fmt: skip
                out = subprocess.run(argv, env=env, cwd=root, check=True, capture_output=True,
                                     text=True)  # fmt: skip
                result = json.loads(out.stdout.strip().splitlines()[-1])
                best[root] = min(best.get(root, float("inf")), result["best"])
                flips[root] = result["flipped"]
        line = ", ".join(f"{root}: {best[root]:.3f} s" for root in roots)
        print(f"{workload:>5}: {line} (flipped faces found: {sorted(set(flips.values()))})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", choices=("huge", "small"))
    parser.add_argument("--compare", nargs="+", metavar="ROOT")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--inner", type=int, default=3)
    parser.add_argument("--triangles", type=int, default=4_000_000)
    parser.add_argument("--meshes", type=int, default=10_000)
    parser.add_argument("--workloads", nargs="+", choices=("huge", "small"),
                        default=["huge", "small"])  # fmt: skip
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.inner, args.triangles, args.meshes)))
        return 0
    compare(args.compare or [str(HERE.parent)], args.repeat, args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
