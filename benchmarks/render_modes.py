"""The speed/accuracy trade of the shading modes: time and error against the exact reference.

    python benchmarks/render_modes.py [--size 512]

For UV spheres of about 1k, 10k and 100k triangles (smooth normals, one glossy material,
a spot, a point and a directional light, an ambient term), renders the exact float64
reference and the three VTK previews at SIZE x SIZE, in one run, and prints per mode the
median time of 3 renders in one window (`PreviewRenderer`) and the share of covered pixels
within 1 LSB (8-bit) of the reference with the worst difference.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from usdlight.render.preview import PreviewRenderer
from usdlight.render.reference import render_reference
from usdlight.render.run import agreement
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial


def sphere(nu: int, nv: int) -> RenderMesh:
    u = np.linspace(0.0, 2.0 * np.pi, nu + 1)
    v = np.linspace(0.0, np.pi, nv + 1)
    grid = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1)
    p = np.stack([np.sin(grid[..., 1]) * np.cos(grid[..., 0]), np.cos(grid[..., 1]),
                  np.sin(grid[..., 1]) * np.sin(grid[..., 0])], axis=-1)  # fmt: skip
    a, b = p[:-1, :-1], p[1:, :-1]
    c, d = p[1:, 1:], p[:-1, 1:]
    # counter-clockwise seen from outside: the face normals point out, as the vertex
    # normals (the unit positions) do
    tris = np.concatenate([np.stack([a, b, c], 2), np.stack([a, c, d], 2)]).reshape(-1, 3, 3)
    edge = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    keep = np.linalg.norm(edge, axis=1) > 1e-12
    tris = tris[keep]
    face_n = edge[keep] / np.linalg.norm(edge[keep], axis=1)[:, None]
    m = tris.shape[0]
    return RenderMesh("/Sphere", tris, tris.copy(), face_n, tris.mean(axis=1),
                      np.zeros(m, np.int64), np.arange(m))  # fmt: skip


def scene(mesh: RenderMesh, size: int) -> RenderScene:
    material = ShadingMaterial("/Glossy", (0.3, 0.1, 0.05), (0.6, 0.2, 0.1), (0.04,) * 3, 30.0,
                               120.0)  # fmt: skip
    falloff = Falloff(0.0, 1e-4)
    lights = (
        NormalizedLight("/Sun", 0, "DistantLight", "directional", (0.6, 0.6, 0.6),
                        direction=(-0.3, -0.5, -0.8)),
        NormalizedLight("/Bulb", 0, "SphereLight", "point", (3.0, 3.0, 3.0),
                        position=(2.0, 2.0, 2.0), falloff=falloff),
        NormalizedLight("/Spot", 0, "SphereLight", "spot", (4.0, 4.0, 4.0),
                        position=(0.0, 0.0, 3.0), direction=(0.0, 0.0, -1.0),
                        cone_angle_deg=25.0, falloff_exponent=2.0, falloff=falloff),
    )  # fmt: skip
    camera = Camera((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 35.0, 0.1, 100.0)
    return RenderScene("bench", (mesh,), (material,), lights, (0.05, 0.05, 0.05), camera,
                       size, size)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    args = parser.parse_args()
    print(f"{args.size}x{args.size}, 3 lights (directional, point, spot), median of 3")
    with PreviewRenderer() as renderer:
        for nu, nv in ((32, 17), (100, 51), (320, 157)):
            rs = scene(sphere(nu, nv), args.size)
            times = []
            for _ in range(3):
                t = time.perf_counter()
                ref, ref_cov, _ = render_reference(rs)
                times.append(time.perf_counter() - t)
            line = [f"{rs.meshes[0].n_triangles:>7} triangles: reference "
                    f"{statistics.median(times) * 1000:7.1f} ms"]  # fmt: skip
            for mode in ("flat", "gouraud", "phong"):
                times = []
                for _ in range(3):
                    t = time.perf_counter()
                    img, cov, _ = renderer.render(rs, mode)
                    times.append(time.perf_counter() - t)
                a = agreement(img, cov, ref, ref_cov)
                line.append(f"{mode} {statistics.median(times) * 1000:6.1f} ms "
                            f"({a['within_1_lsb'] * 100:5.1f} % <= 1 LSB, worst "
                            f"{a['worst_lsb']:.0f})")  # fmt: skip
            print(" | ".join(line))


if __name__ == "__main__":
    main()
