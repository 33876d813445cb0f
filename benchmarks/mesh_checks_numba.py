"""A compiled kernel (numba, ``cache=True``) against the numpy driver of the mesh checks.

What is compared is the part of `check_mesh` the driver fuses for meshes of equal-sized faces
with faceVarying normals: every face's Newell normal, area and sliver test
(`geometry.newell`), every normal's GEO301/GEO302 facts, and GEO304's flipped faces and
GEO307's candidates (`mesh_checks.facts`). The edge topology is a sort either way and is
left out. The kernel is one loop per face, written from the same facts.

Three measurements:

- **speed**, on the two populations of `benchmarks/mesh_checks_speed.py`: one grid of
  ``--triangles`` (default 4M) and ``--meshes`` (default 10,000) grids of 200 triangles; the
  best of ``--repeat`` calls each, after a warm-up call; the two are checked to agree;
- **start-up**, in fresh processes: importing numba and the first call, with an empty cache
  (compile), then again with the cache written (load);
- the kernel's size in lines, for the readability note (the numpy side is the driver's
  `_uniform_face_normals` and `_NormalsPass` over `newell` and `facts`).

Without numba installed it prints that it skipped, and exits 0.

The decision it informed (issue 15): the numpy driver stays. The kernel is faster on both
populations, most of all on many small meshes, but it loses on the other two counts: every
process that checks a mesh would pay numba's import and a cache load (a compile, the first
time) before its first result, and the kernel writes every fact again inside one loop, so
GEO304's decision and its neighbours would live in two places.

    python benchmarks/mesh_checks_numba.py [--triangles 4000000] [--meshes 10000]
"""

from __future__ import annotations

import argparse
import inspect
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent

try:
    import numba
except ImportError:  # the measurement needs it; the project does not
    numba = None


def _fused_pass(pts, fvi, k, normals, rel, sliver_rel, zero_len, unit_tol, flip_cos,
                smooth_cos, left):  # type: ignore[no-untyped-def]  # fmt: skip
    """The kernel: one loop per face (compiled by numba when it is installed)."""
    n_faces = fvi.shape[0] // k
    alive = np.zeros(n_faces, np.bool_)
    sound = np.zeros(n_faces, np.bool_)
    flipped = np.zeros(n_faces, np.bool_)
    candidate = np.zeros(fvi.shape[0], np.bool_)
    nonfinite = zero = not_unit = 0
    worst = 0.0
    for f in range(n_faces):
        base = f * k
        o = fvi[base]
        ox, oy, oz = pts[o, 0], pts[o, 1], pts[o, 2]
        c1 = fvi[base + 1]
        px, py, pz = pts[c1, 0] - ox, pts[c1, 1] - oy, pts[c1, 2] - oz
        nx = ny = nz = pts[o, 0] * 0
        esq = px * px + py * py + pz * pz
        for i in range(2, k):
            q = fvi[base + i]
            qx, qy, qz = pts[q, 0] - ox, pts[q, 1] - oy, pts[q, 2] - oz
            nx += py * qz - pz * qy
            ny += pz * qx - px * qz
            nz += px * qy - py * qx
            dx, dy, dz = qx - px, qy - py, qz - pz
            esq += dx * dx + dy * dy + dz * dz
            px, py, pz = qx, qy, qz
        esq += px * px + py * py + pz * pz
        length = math.sqrt(nx * nx + ny * ny + nz * nz)
        has = length > rel * esq and math.isfinite(length) and math.isfinite(esq)
        fat = has and length >= sliver_rel * esq
        alive[f], sound[f] = has, fat
        inv = (-1.0 if left else 1.0) / length if has else 0.0
        gx, gy, gz = nx * inv, ny * inv, nz * inv
        score = 0.0
        for i in range(k):
            c = base + i
            vx, vy, vz = normals[c, 0], normals[c, 1], normals[c, 2]
            n_len = math.sqrt(vx * vx + vy * vy + vz * vz)
            if math.isnan(n_len):
                nonfinite += 1
                continue
            if n_len <= zero_len:
                zero += 1
                continue
            err = abs(n_len - 1.0)
            worst = max(worst, err)
            if err > unit_tol:
                not_unit += 1
            cos = (vx * gx + vy * gy + vz * gz) / n_len
            score += cos
            if fat and cos < smooth_cos:
                candidate[c] = True
        flipped[f] = fat and score < flip_cos
    return alive, sound, flipped, candidate, nonfinite, zero, not_unit, worst


fused_pass = numba.njit(cache=True)(_fused_pass) if numba is not None else None


def numba_pass(kernel: Any, mesh: Any) -> tuple[int, int]:
    """(flipped faces, candidate corners) of one mesh by the kernel."""
    from usdlight import tolerances as t
    from usdlight.scene.mesh_checks import facts

    k = int(mesh.face_vertex_counts[0])
    single = mesh.points.dtype == np.float32
    n = mesh.normals
    at_corners = (
        n.values if n.interpolation == "faceVarying" else n.values[mesh.face_vertex_indices]
    )
    out = kernel(mesh.points, mesh.face_vertex_indices, k, at_corners,
                 t.FACE_AREA_REL32 if single else t.FACE_AREA_REL, t.SLIVER_REL,
                 t.NORMAL_ZERO_LENGTH, t.NORMAL_UNIT_TOLERANCE, t.NORMAL_FLIP_COS,
                 facts.SMOOTHING_COS, mesh.orientation == "leftHanded")  # fmt: skip
    return int(out[2].sum()), int(out[3].sum())


def numpy_pass(mesh: Any) -> tuple[int, int]:
    """(flipped faces, candidate corners) of one mesh by the numpy driver's fused pass."""
    from usdlight.scene.mesh_checks import driver

    counts, fvi = mesh.face_vertex_counts, mesh.face_vertex_indices
    k = int(counts[0])
    n_faces = counts.shape[0]
    judged = driver._NormalsPass(mesh, counts, fvi, k, True)
    per_run = max(1, driver._NORMALS_CHUNK // k)

    def judge(f0: int, f1: int, rows: Any, _: Any, sound: Any) -> None:
        for a in range(f0, f1, per_run):
            b = min(a + per_run, f1)
            judged.faces(a, b, a * k, b * k, rows, sound, base=f0)

    columns = fvi.reshape(n_faces, k).T
    driver._uniform_face_normals(np.asarray(mesh.points), columns, k, n_faces, judge)
    _, flipped, candidate = judged.result()
    assert flipped is not None
    assert candidate is not None
    return int(flipped.sum()), int(candidate.sum())


def best_of(repeat: int, fn: Any) -> float:
    fn()  # warm-up: numpy's first calls, the kernel's compile or cache load
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


STARTUP = """\
import sys
import time
sys.path.insert(0, {here!r})
import numpy as np
from mesh_checks_speed import small_meshes
mesh = small_meshes(1)[0]
start = time.perf_counter()
import numba
imported = time.perf_counter()
import mesh_checks_numba as m
m.numba_pass(m.fused_pass, mesh)
print(imported - start, time.perf_counter() - imported)
"""


def startup(cache: Path) -> tuple[float, float, float]:
    """(import numba, first call with an empty cache, first call with the cache written),
    in fresh processes (the import: the least of the two)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    code = STARTUP.format(here=str(HERE))
    imports, calls = [], []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                             capture_output=True, text=True)  # fmt: skip
        seconds = out.stdout.strip().splitlines()[-1].split()
        imports.append(float(seconds[0]))
        calls.append(float(seconds[1]))
    return min(imports), calls[0], calls[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--triangles", type=int, default=4_000_000)
    parser.add_argument("--meshes", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if numba is None:
        print("numba is not installed: skipped (pip install numba to measure)")
        return 0
    sys.path.insert(0, str(HERE))
    from mesh_checks_speed import huge_meshes, small_meshes

    kernel = fused_pass
    with tempfile.TemporaryDirectory() as cache:
        imported, first, cached = startup(Path(cache))
    print(f"start-up (numba {numba.__version__}): import numba {imported:.2f} s; first call "
          f"{first:.2f} s compiling, {cached:.2f} s from the cache")  # fmt: skip
    for label, meshes in (("huge", huge_meshes(args.triangles)),
                          ("small", small_meshes(args.meshes))):  # fmt: skip
        same = [numpy_pass(m) == numba_pass(kernel, m) for m in meshes[:50]]
        t_numpy = best_of(args.repeat, lambda ms=meshes: [numpy_pass(m) for m in ms])
        t_numba = best_of(args.repeat, lambda ms=meshes: [numba_pass(kernel, m) for m in ms])
        print(f"{label:>5}: numpy {t_numpy:.3f} s, numba {t_numba:.3f} s "
              f"(same counts: {all(same)})")  # fmt: skip
    lines = len(inspect.getsource(_fused_pass).splitlines())
    print(f"kernel: {lines} lines of loops (facts written again inside it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
