"""Only what the scene needs: the specialised evaluation against the general one, timed.

    python benchmarks/specialised_shading.py [--size 512] [--repeats 7]

Two scenes, built as RenderScenes (no stage): a glossy-free ("Lambert-only") sphere and
ground under two directional lights with no ambient, and a "full" scene of the same
geometry with glossy materials, an ambient and 16 lights (6 point, 6 spot, 4 directional).
For each, in one run and one process:

* the float64 reference (`render_reference`) with the scene's needs (`scene_needs`) and
  with `ShadingNeeds.general` forced on: the model's time (`seconds.shade`: the material
  terms per pixel and `shade`) and the whole render (the G-buffer included);
* the GLSL Phong preview (route ``phong-shader``, Float32 framebuffer) with the shader
  generated for the scene's needs and the general shader: the warm frame (`timings.render`,
  VTK's draw of the frame) and the whole warm render, and apart from them the shader's
  compile time (the median first frame of a source made new by an unused variable, so VTK
  and Mesa compile it again, minus the median warm frame).

Both variants run interleaved, `--repeats` times each; the speed-up is general / specialised
of the medians (the minimum beside it: this machine is shared and noisy). Each pair of
images is also compared (they must be equal: the benchmark says so if they are not).

The renderer is made to generate the shader for given needs by replacing its
`fragment_lighting` for the run (the renderer decides itself what it passes).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from tessellation_sweep import mesh_of

from usdlight.render.preview import PreviewRenderer
from usdlight.render.preview import renderer as renderer_module
from usdlight.render.preview.glsl import fragment_lighting
from usdlight.render.reference import render_reference
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.shading.analytic import Sphere
from usdlight.shading.model import ShadingNeeds, scene_needs
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

SEGMENTS = 160
"""The sphere's longitudes (and twice its latitude bands): about 25k triangles, a
preview-sized mesh."""
FALLOFF = Falloff(0.0, 1e-4)


def ball(segments: int) -> RenderMesh:
    """A unit UV sphere (`shading.analytic.Sphere`, poles on z) drawn as a stage's mesh is:
    triangulated, smooth normals computed (`tessellation_sweep.mesh_of`)."""
    return mesh_of(Sphere(pole_axis=(0.0, 0.0, 1.0)).polygons(segments), "/Ball")


def ground(half: float = 4.0, z: float = -1.0) -> RenderMesh:
    """A square at height `z` facing +z, material 1."""
    c = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    tris = np.stack([c[[0, 1, 2]], c[[0, 2, 3]]])
    up = np.array([0.0, 0.0, 1.0])
    return RenderMesh("/Ground", tris, np.tile(up, (2, 3, 1)), np.tile(up, (2, 1)),
                      tris.mean(axis=1), np.ones(2, np.int64), np.zeros(2, np.int64))  # fmt: skip


def sun(name: str, toward: tuple[float, float, float], c: float) -> NormalizedLight:
    t = np.asarray(toward) / np.linalg.norm(toward)
    return NormalizedLight(name, 0, "DistantLight", "directional", (c, 0.95 * c, 0.9 * c),
                           direction=(float(-t[0]), float(-t[1]), float(-t[2])))  # fmt: skip


def ring(k: int, n: int, radius: float, height: float) -> tuple[float, float, float]:
    angle = 2.0 * np.pi * (k + 0.5) / n
    return (radius * float(np.cos(angle)), radius * float(np.sin(angle)), height)


def full_lights() -> tuple[NormalizedLight, ...]:
    """16 lights: 6 point lights and 6 spots on rings around the sphere, 4 directional."""
    lights = [sun(f"/Sun{k}", ring(k, 4, 1.0, 1.5), 0.1) for k in range(4)]
    for k in range(6):
        x, y, z = ring(k, 6, 3.0, 2.0)
        lights.append(NormalizedLight(f"/Bulb{k}", 0, "SphereLight", "point", (0.6, 0.55, 0.5),
                                      position=(x, y, z), falloff=FALLOFF))  # fmt: skip
    for k in range(6):
        x, y, z = ring(k, 6, 2.5, 3.5)
        axis = -np.array([x, y, z]) / np.linalg.norm([x, y, z])
        lights.append(NormalizedLight(
            f"/Spot{k}", 0, "SphereLight", "spot", (1.5, 1.4, 1.3), position=(x, y, z),
            direction=(float(axis[0]), float(axis[1]), float(axis[2])), cone_angle_deg=30.0,
            falloff_exponent=4.0, falloff=FALLOFF))  # fmt: skip
    return tuple(lights)


def scene(full: bool, size: int) -> RenderScene:
    ks = (0.25, 0.25, 0.25) if full else (0.0, 0.0, 0.0)
    clay = ShadingMaterial("/Clay", (0.5, 0.2, 0.1), (0.6, 0.25, 0.12), ks, 60.0, 240.0)
    floor = ShadingMaterial("/Floor", (0.4,) * 3, (0.45,) * 3,
                            (0.05,) * 3 if full else (0.0,) * 3, 8.0, 32.0)  # fmt: skip
    camera = Camera((2.2, -3.6, 2.4), (0.0, 0.0, -0.2), (0.0, 0.0, 1.0), 45.0, 0.1, 50.0)
    if full:
        lights, ambient = full_lights(), (0.04, 0.04, 0.05)
    else:
        lights = (sun("/Key", (0.9, -0.1, 0.6), 1.0), sun("/Rim", (-0.6, 0.5, 0.4), 0.4))
        ambient = (0.0, 0.0, 0.0)
    return RenderScene("specialised-" + ("full" if full else "lambert"),
                       (ball(SEGMENTS), ground()), (clay, floor), lights, ambient, camera,
                       size, size)  # fmt: skip


@contextmanager
def shader_for(needs: ShadingNeeds, fresh: str = "") -> Iterator[None]:
    """The renderer's Phong shader generated for `needs` while the block runs; a `fresh`
    tag (an unused variable: a comment would not do, Mesa's shader cache, which persists
    across processes, looks past it) makes its source new, so VTK and Mesa compile it."""
    real = renderer_module.fragment_lighting

    def generate(count: int, view: Any, lobe: Any, *_: Any, **__: Any) -> tuple[str, str]:
        decl, body = fragment_lighting(count, view, lobe, needs)
        return decl, (f"  float ulFresh = {fresh}.0;\n" if fresh else "") + body

    renderer_module.fragment_lighting = generate  # type: ignore[assignment]
    try:
        yield
    finally:
        renderer_module.fragment_lighting = real


def ratio(general: list[float], specialised: list[float]) -> str:
    g, s = statistics.median(general), statistics.median(specialised)
    return (f"general {1e3 * g:8.1f} ms  specialised {1e3 * s:8.1f} ms  speed-up "
            f"{g / s:5.2f}x (min {min(general) / min(specialised):5.2f}x)")  # fmt: skip


def interleaved(
    variants: dict[str, ShadingNeeds],
    run: Callable[[ShadingNeeds, int], tuple[np.ndarray, dict[str, float]]],
    repeats: int,
) -> tuple[dict[str, dict[str, list[float]]], dict[str, np.ndarray]]:
    """`run(needs, k)` for k < `repeats` per variant, alternating: timings per key, and
    each variant's last image."""
    times: dict[str, dict[str, list[float]]] = {name: {} for name in variants}
    images: dict[str, np.ndarray] = {}
    for k in range(repeats):
        for name, needs in variants.items():
            image, seconds = run(needs, k)
            for key, value in seconds.items():
                times[name].setdefault(key, []).append(value)
            images[name] = image
    return times, images


def same(images: dict[str, np.ndarray]) -> str:
    a, b = images["general"], images["specialised"]
    return "identical" if np.array_equal(a, b) else f"DIFFER (max {np.abs(a - b).max():.3g})"


def reference(rs: RenderScene, variants: dict[str, ShadingNeeds], repeats: int) -> None:
    def run(needs: ShadingNeeds, _: int) -> tuple[np.ndarray, dict[str, float]]:
        image, _, report = render_reference(rs, needs=needs)
        return image, {"shade": report["seconds"]["shade"], "total": report["seconds"]["total"]}

    times, images = interleaved(variants, run, repeats)
    g, s = times["general"], times["specialised"]
    print(f"  reference model  {ratio(g['shade'], s['shade'])}")
    print(f"  reference total  {ratio(g['total'], s['total'])}")
    print(f"  reference images {same(images)}")


def preview(
    renderer: PreviewRenderer, rs: RenderScene, variants: dict[str, ShadingNeeds], repeats: int
) -> None:
    def draw(needs: ShadingNeeds, fresh: str) -> tuple[np.ndarray, dict[str, Any]]:
        with shader_for(needs, fresh):
            image, _, info = renderer.render(rs, "phong", phong_route="shader", float_output=True)
        assert info["route"] == "phong-shader", info["route"]
        return image, info["timings"]

    def run(needs: ShadingNeeds, k: int) -> tuple[np.ndarray, dict[str, float]]:
        cold = draw(needs, str(time.time_ns()))[1]["render"]  # a source never seen: compiled
        image, warm = draw(needs, "")
        return image, {"frame": warm["render"], "total": warm["total"], "cold": cold}

    for needs in variants.values():
        draw(needs, "")  # each variant's program compiled once before the warm frames
    times, images = interleaved(variants, run, repeats)
    g, s = times["general"], times["specialised"]
    print(f"  phong frame      {ratio(g['frame'], s['frame'])}")
    print(f"  phong total      {ratio(g['total'], s['total'])}")
    compile_ms = {
        name: 1e3 * (statistics.median(t["cold"]) - statistics.median(t["frame"]))
        for name, t in times.items()
    }
    print(f"  shader compile   general {compile_ms['general']:6.1f} ms  specialised "
          f"{compile_ms['specialised']:6.1f} ms (median first frame of a new source minus "
          "the median warm frame)")  # fmt: skip
    print(f"  phong images     {same(images)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=512, help="image width and height")
    parser.add_argument("--repeats", type=int, default=7, help="renders per variant")
    args = parser.parse_args()
    print(f"{args.size}x{args.size}, median of {args.repeats} interleaved renders per variant")
    with PreviewRenderer() as renderer:
        # the window, its context and VTK's own programs: before any measured frame
        t0 = time.perf_counter()
        renderer.render(scene(False, args.size), "flat")
        print(f"window and first (flat) frame: {1e3 * (time.perf_counter() - t0):.0f} ms")
        for full in (False, True):
            rs = scene(full, args.size)
            needs = scene_needs(rs)
            triangles = sum(m.n_triangles for m in rs.meshes)
            print(f"\n{rs.stage}: {triangles} triangles, needs {needs.to_dict()}")
            variants = {"general": ShadingNeeds.general(), "specialised": needs}
            reference(rs, variants, args.repeats)
            preview(renderer, rs, variants, args.repeats)


if __name__ == "__main__":
    main()
