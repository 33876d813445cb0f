"""Preview timings: where a VTK preview's time goes, and how far it is from the bare VTK floor.

    python benchmarks/preview_timings.py [--size 512] [--repeats 3] [--floor BARE_RENDER]

1. In one process and one window (`PreviewRenderer`), for UV spheres of about 1k and 10k
   triangles lit by a directional, a point and a spot light: each route's (``flat``,
   ``gouraud``, ``phong-vtk``, ``phong-shader``) cold render (the first of its kind, shader
   compilation included) and the median of the warm ones, split into prepare (numpy shading
   and VTK data), render (the frame) and readback.
2. As whole processes, ``usdlight render --mode M --size 512x512`` of the same spheres
   written as a stage, against the floor ``bare_render.py STAGE OUT.png`` (open the stage,
   read the meshes, one 512x512 off-screen VTK Phong render with one light, pixels written as
   a PNG: the least any VTK Phong preview of these triangles must do): the median wall time
   and peak RSS of each, and their ratio to the floor's, measured in the same run (these
   machines are noisy: only ratios measured together mean much). `usdlight render` also pays
   for its automatic exposure (a small reference render) and its checks. The floor script is
   not part of usdlight; without it (``--floor`` names it) part 2 is skipped.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from render_modes import scene, sphere

from usdlight.render.preview import PreviewRenderer
from usdlight.shading.scene import RenderMesh

REPO = Path(__file__).resolve().parent.parent
DEFAULT_FLOOR = REPO.parent / "shared" / "floors" / "bare_render.py"
SPHERES = ((32, 17), (100, 51))
"""(nu, nv) of the spheres: about 1k and 10k triangles."""
ROUTES = (("flat", "flat", "auto"), ("gouraud", "gouraud", "auto"),
          ("phong-vtk", "phong", "vtk"), ("phong-shader", "phong", "shader"))  # fmt: skip
"""(route name, mode, phong_route)."""


def in_process(size: int, repeats: int) -> None:
    print(f"in one window, {size}x{size}, warm = median of {repeats} (ms)")
    with PreviewRenderer() as renderer:
        for nu, nv in SPHERES:
            rs = scene(sphere(nu, nv), size)
            for name, mode, route in ROUTES:
                cold = renderer.render(rs, mode, phong_route=route)[2]
                assert cold["route"] == name, (cold["route"], name)
                runs = [renderer.render(rs, mode, phong_route=route)[2]["timings"]
                        for _ in range(repeats)]  # fmt: skip
                t = {k: 1e3 * statistics.median(r[k] for r in runs)
                     for k in ("prepare", "render", "readback", "total")}  # fmt: skip
                first = 1e3 * cold["timings"]["total"]
                print(f"  {rs.meshes[0].n_triangles:>6} tris {name:<12} warm {t['total']:7.1f} "
                      f"(prepare {t['prepare']:6.1f}, render {t['render']:6.1f}, readback "
                      f"{t['readback']:5.1f}), cold {first:7.1f}")  # fmt: skip


def write_stage(mesh: RenderMesh, path: Path) -> None:
    """`mesh`'s triangles as a usda mesh (three points per triangle, vertex normals) lit by a
    distant light."""
    points = mesh.positions.reshape(-1, 3)
    normals = mesh.normals.reshape(-1, 3)

    def vec3s(a: Any) -> str:
        return ", ".join(f"({x:.9g}, {y:.9g}, {z:.9g})" for x, y, z in a)

    n = points.shape[0]
    path.write_text(
        '#usda 1.0\n(\n    defaultPrim = "World"\n    upAxis = "Y"\n)\n\n'
        'def Xform "World"\n{\n'
        '    def Mesh "Sphere"\n    {\n'
        f"        int[] faceVertexCounts = [{', '.join(['3'] * (n // 3))}]\n"
        f"        int[] faceVertexIndices = [{', '.join(str(i) for i in range(n))}]\n"
        f"        point3f[] points = [{vec3s(points)}]\n"
        f"        normal3f[] normals = [{vec3s(normals)}] (\n"
        '            interpolation = "vertex"\n        )\n'
        '        uniform token subdivisionScheme = "none"\n    }\n'
        '    def DistantLight "Sun"\n    {\n        float inputs:intensity = 2\n    }\n'
        "}\n",
        encoding="utf-8",
    )


def _run(cmd: list[str]) -> tuple[float, float]:
    """(wall seconds, peak RSS in MiB) of one whole process (`os.wait4`: its own usage)."""
    with tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        proc.returncode = code = os.waitstatus_to_exitcode(status)  # reaped: Popen must know
        if code != 0:
            err.seek(0)
            raise RuntimeError(f"{' '.join(cmd)} failed ({code}): {err.read().decode().strip()}")
    return wall, usage.ru_maxrss / 1024.0


def against_floor(floor: Path, repeats: int) -> None:
    print(f"whole processes, 512x512, median of {repeats}; ratio to the floor {floor.name}")
    with tempfile.TemporaryDirectory() as tmp:
        for nu, nv in SPHERES:
            mesh = sphere(nu, nv)
            stage = Path(tmp) / f"sphere_{mesh.n_triangles}.usda"
            write_stage(mesh, stage)
            cases = {"floor": [sys.executable, str(floor), str(stage), str(Path(tmp) / "f.png")]}
            for mode in ("flat", "gouraud", "phong"):
                cases[mode] = [sys.executable, "-m", "usdlight", "render", "--mode", mode,
                               "--size", "512x512", "--output", str(Path(tmp) / "out"),
                               str(stage)]  # fmt: skip
            results = {}
            for name, cmd in cases.items():
                runs = [_run(cmd) for _ in range(repeats)]
                results[name] = (statistics.median(w for w, _ in runs),
                                 statistics.median(m for _, m in runs))  # fmt: skip
            floor_wall, floor_rss = results["floor"]
            for name, (wall, rss) in results.items():
                print(f"  {mesh.n_triangles:>6} tris {name:<8} {wall * 1000:7.0f} ms "
                      f"({wall / floor_wall:4.2f}x the floor), peak {rss:6.1f} MiB "
                      f"({rss / floor_rss:4.2f}x)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--floor", type=Path, default=DEFAULT_FLOOR,
                        help="the floor script bare_render.py (default: %(default)s)")  # fmt: skip
    args = parser.parse_args()
    in_process(args.size, args.repeats)
    if args.floor.is_file():
        against_floor(args.floor, args.repeats)
    else:
        print(f"no floor script at {args.floor}: the comparison with bare VTK is skipped")


if __name__ == "__main__":
    main()
