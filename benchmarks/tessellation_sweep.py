"""The speed/accuracy trade, as a plot: each shading mode's error and time against tessellation.

    python benchmarks/tessellation_sweep.py [--quick] [--output DIR] [--images DIR]

A sphere and a torus (`usdlight.shading.analytic`) are tessellated at 8 to 512 segments
around their axis, the profile at the same angular step (sphere: N longitudes x N/2
latitude bands, N² - 2N triangles; torus: N around the axis x N around the tube, 2N²
triangles), with no authored normals, so usdlight's render preparation gives them smooth
(angle-weighted averaged) vertex normals (`render.prepare.render_mesh`, the path of a stage's
mesh). Each is lit in turn by one directional, one point and one spot light (docs/model.md
§1's three forms) and has one glossy material with a tight Phong highlight (p = 50). Every
scene is drawn by usdlight's own renderers in one window: the flat, Gouraud and Phong VTK
previews (`PreviewRenderer`, Float32 framebuffer) and the float64 reference
(`render_reference`).

Each image is compared with the CLOSED-FORM image of the same camera and lights
(`analytic.closed_form_image`: every pixel's ray hits the exact surface, whose exact normal
and position are shaded in float64; no triangle is involved), and with the reference
renderer's image. Both comparisons are `usdlight.render.compare.image_error` on the
display-encoded 8-bit images (`render.images.to_display`, what `usdlight render`'s PNGs
hold) plus linear RMSE and max relative error. Exposure: every image of one shape and light
is multiplied by one ``2^EV``, chosen so that the closed form's brightest channel lands at
`EXPOSURE_PEAK`: nothing the exact image shows clips, so a highlight's error is measured, not
hidden in white.

Silhouettes: a coarse mesh covers other pixels than the exact surface (its polygon outline
lies inside the circle). Errors are measured on the pixels both images cover, and the
coverage mismatch (pixels covered by exactly one of the two, over the closed form's
covered pixels) is reported apart (`coverage_mismatch`).

Time: the warm per-frame time of each mode, the minimum (`warm_ms`, plotted: the least
disturbed by other work on a shared machine) and the median (`warm_median_ms`) of `REPEATS`
renders after one warm-up render per mode and light (the window's start-up and the shader
compilation are not in it; see `benchmarks/preview_timings.py` for those); the reference's
are those of as many `render_reference` calls (its G-buffer opens its own window each
time), after one warm-up call. Timings on a loaded machine are noisy: the ratios between
modes of one run are what to read.

Writes `tessellation_sweep.csv` (one row per shape, light, segments and mode) and
`tessellation_sweep.png` (error against the closed form, error against the reference and
warm time, each against triangles, log axes, one column per light) to `--output`
(default benchmarks/results/). ``--quick`` runs 8, 32 and 128 segments at 96x96, one repeat
(what tests/test_tessellation_sweep.py runs end to end); ``--images DIR`` also writes each
mode's display PNG at every tessellation (to look at them).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from usdlight.render.camera import pixel_rays
from usdlight.render.compare import ImageError, image_error
from usdlight.render.images import apply_exposure, to_display, write_png
from usdlight.render.prepare import render_mesh
from usdlight.render.preview import PreviewRenderer
from usdlight.render.reference import render_reference
from usdlight.scene.lights import Falloff, NormalizedLight
from usdlight.scene.model import MeshRecord
from usdlight.shading.analytic import Polygons, Shape, Sphere, Torus, closed_form_image
from usdlight.shading.scene import Camera, RenderMesh, RenderScene, ShadingMaterial

REPO: Final = Path(__file__).resolve().parent.parent
RESULTS: Final = REPO / "benchmarks" / "results"
SEGMENTS: Final = (8, 16, 32, 64, 128, 256, 512)
QUICK_SEGMENTS: Final = (8, 32, 128)
SIZE: Final = 256
"""Image side: a 256 px image puts the sphere's silhouette about 190 px across, enough for
the highlight (a few degrees of normal wide) to span many pixels."""
QUICK_SIZE: Final = 96
REPEATS: Final = 5
QUICK_REPEATS: Final = 1
EXPOSURE_PEAK: Final = 0.9
"""The closed form's brightest linear channel after exposure: below 1, so nothing clips."""
MODES: Final = ("flat", "gouraud", "phong", "reference")

MATERIAL: Final = ShadingMaterial(
    "/Glossy",
    ka=(0.6, 0.3, 0.15),
    kd=(0.6, 0.3, 0.15),
    ks=(0.04, 0.04, 0.04),
    p=50.0,
    p_blinn=200.0,
)
"""A dielectric (F0 = 0.04) of roughness ~0.37 (p_blinn = 4p = 200, docs/model.md §4): its
highlight is a few degrees of normal wide, so a coarse mesh misses or smears it."""
AMBIENT: Final = (0.02, 0.02, 0.02)
FALLOFF: Final = Falloff(0.0, 1e-4)
"""1/d² with a floor far below any distance in the scene."""


def _toward(position: tuple[float, float, float]) -> tuple[float, float, float]:
    d = -np.asarray(position) / np.linalg.norm(position)
    return (float(d[0]), float(d[1]), float(d[2]))


LIGHTS: Final[dict[str, NormalizedLight]] = {
    "directional": NormalizedLight(
        "/Sun",
        0,
        "DistantLight",
        "directional",
        (1.0, 1.0, 1.0),
        direction=_toward((-0.45, 0.55, 0.7)),
    ),
    "point": NormalizedLight(
        "/Bulb",
        0,
        "SphereLight",
        "point",
        (19.0, 19.0, 19.0),
        position=(-2.0, 2.5, 3.0),
        falloff=FALLOFF,
    ),
    "spot": NormalizedLight(
        "/Spot",
        0,
        "SphereLight",
        "spot",
        (19.0, 19.0, 19.0),
        position=(1.5, 2.0, 3.5),
        direction=_toward((1.5, 2.0, 3.5)),
        cone_angle_deg=10.0,
        falloff_exponent=2.0,
        falloff=FALLOFF,
    ),
}
"""One light of each form, from the upper left and upper right in front. The spot's 10°
cone ends on the object (its hard edge is part of what a mode must draw)."""

_TILT: Final = math.radians(60.0)
SHAPES: Final[dict[str, tuple[Shape, Camera]]] = {
    "sphere": (
        Sphere((0.0, 0.0, 0.0), 1.0),
        Camera((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 35.0, 0.5, 20.0),
    ),
    "torus": (
        Torus((0.0, 0.0, 0.0), (0.0, math.sin(_TILT), math.cos(_TILT)), 1.0, 0.4),
        Camera((0.0, 0.0, 5.5), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 35.0, 0.5, 20.0),
    ),
}
"""The torus' axis is tilted 30° from the view, so its hole and both sides of the tube show."""

COLUMNS: Final = (
    "shape",
    "light",
    "segments",
    "triangles",
    "mode",
    "route",
    "warm_ms",
    "warm_median_ms",
    "cf_max_lsb",
    "cf_mean_lsb",
    "cf_frac_over_1lsb",
    "cf_rmse_linear",
    "cf_max_rel_linear",
    "ref_max_lsb",
    "ref_mean_lsb",
    "ref_frac_over_1lsb",
    "ref_rmse_linear",
    "common_pixels",
    "coverage_mismatch",
)


def mesh_of(polygons: Polygons, path: str) -> RenderMesh:
    """The polygons drawn as a stage's mesh would be: triangulated, smooth normals computed."""
    record = MeshRecord(
        path=path,
        layer=None,
        points=polygons.points,
        face_vertex_counts=polygons.face_vertex_counts,
        face_vertex_indices=polygons.face_vertex_indices,
        world_matrix=np.eye(4),
        subdivision_scheme="none",
    )
    return render_mesh(record, np.zeros(polygons.face_vertex_counts.shape[0], dtype=np.int64))


def scene_of(mesh: RenderMesh, light: NormalizedLight, camera: Camera, size: int) -> RenderScene:
    return RenderScene(
        "tessellation_sweep", (mesh,), (MATERIAL,), (light,), AMBIENT, camera, size, size
    )


@dataclasses.dataclass(frozen=True)
class Shown:
    """An image as the comparison reads it: exposed linear values, display codes, coverage."""

    linear: Any
    display: Any
    covered: Any


def shown(image: Any, covered: Any, ev: float) -> Shown:
    exposed = apply_exposure(image, ev)
    return Shown(exposed, to_display(exposed), np.asarray(covered, dtype=bool))


def error(a: Shown, b: Shown) -> ImageError:
    return image_error(a.display, b.display, a.linear, b.linear, a.covered, b.covered)


def timed(render: Callable[[], Any], repeats: int) -> tuple[Any, tuple[float, float]]:
    """The last result of `repeats` calls of `render`, and the minimum and the median of
    their times in seconds."""
    seconds = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = render()
        seconds.append(time.perf_counter() - t0)
    return out, (min(seconds), statistics.median(seconds))


def sweep(
    segments: Sequence[int], size: int, repeats: int, images: Path | None = None
) -> Iterator[dict[str, Any]]:
    """One row per shape, light, tessellation and mode (see the module docs)."""
    with PreviewRenderer() as renderer:
        warmed: set[tuple[str, str]] = set()
        for shape_name, (shape, camera) in SHAPES.items():
            origins, directions = pixel_rays(camera, size, size)
            meshes = {n: mesh_of(shape.polygons(n), f"/{shape_name.title()}") for n in segments}
            for light_name, light in LIGHTS.items():
                cf_image, cf_cov = closed_form_image(
                    shape, origins, directions, MATERIAL, (light,), AMBIENT, camera.position
                )
                ev = math.log2(EXPOSURE_PEAK / float(cf_image.max()))
                exact = shown(cf_image, cf_cov, ev)
                if images is not None:
                    write_png(
                        images / f"{shape_name}_{light_name}_closed_form.png", exact.display, {}
                    )
                for n, mesh in meshes.items():
                    rs = scene_of(mesh, light, camera, size)
                    rendered: dict[str, tuple[Shown, str, tuple[float, float]]] = {}
                    if ("reference", "") not in warmed:
                        render_reference(rs)  # the first VTK window of the process starts up
                        warmed.add(("reference", ""))
                    (img, cov, _), seconds = timed(lambda rs=rs: render_reference(rs), repeats)
                    rendered["reference"] = (shown(img, cov, ev), "reference", seconds)
                    for mode in MODES[:3]:

                        def draw(rs: RenderScene = rs, mode: Any = mode) -> Any:
                            return renderer.render(rs, mode, float_output=True)

                        if (light_name, mode) not in warmed:
                            draw()  # the shader compiles on the first frame of its kind
                            warmed.add((light_name, mode))
                        (img, cov, info), seconds = timed(draw, repeats)
                        rendered[mode] = (shown(img, cov, ev), str(info["route"]), seconds)
                    reference = rendered["reference"][0]
                    for mode in MODES:
                        image, route, seconds = rendered[mode]
                        if images is not None:
                            write_png(
                                images / f"{shape_name}_{light_name}_{n:03d}_{mode}.png",
                                image.display,
                                {},
                            )
                        cf = error(image, exact)
                        ref = error(image, reference)
                        union = int(np.count_nonzero(image.covered ^ exact.covered))
                        yield {
                            "shape": shape_name,
                            "light": light_name,
                            "segments": n,
                            "triangles": mesh.n_triangles,
                            "mode": mode,
                            "route": route,
                            "warm_ms": seconds[0] * 1e3,
                            "warm_median_ms": seconds[1] * 1e3,
                            "cf_max_lsb": cf.max_lsb,
                            "cf_mean_lsb": cf.mean_lsb,
                            "cf_frac_over_1lsb": cf.frac_over_1lsb,
                            "cf_rmse_linear": cf.rmse_linear,
                            "cf_max_rel_linear": cf.max_rel_linear,
                            "ref_max_lsb": ref.max_lsb,
                            "ref_mean_lsb": ref.mean_lsb,
                            "ref_frac_over_1lsb": ref.frac_over_1lsb,
                            "ref_rmse_linear": ref.rmse_linear,
                            "common_pixels": cf.pixels,
                            "coverage_mismatch": union / max(1, int(exact.covered.sum())),
                        }


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    def text(v: Any) -> str:
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    with path.open("w", newline="", encoding="utf-8") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(COLUMNS)
        out.writerows([text(row[c]) for c in COLUMNS] for row in rows)


PLOT_FLOOR: Final = 1e-3
"""Log axes cannot show 0: a mean error below this (in display LSB) is drawn at it."""
MODE_STYLE: Final = {
    "flat": "tab:red",
    "gouraud": "tab:orange",
    "phong": "tab:blue",
    "reference": "black",
}
SHAPE_STYLE: Final = {"sphere": ("-", "o"), "torus": ("--", "s")}


def plot(rows: Sequence[dict[str, Any]], path: Path, size: int, repeats: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("cf_mean_lsb", "mean error vs closed form\n(display LSB)"),
        ("ref_mean_lsb", "mean error vs reference\n(display LSB)"),
        ("warm_ms", f"warm time per frame (ms,\nminimum of {repeats})"),
    )
    lights = list(LIGHTS)
    fig, axes = plt.subplots(len(panels), len(lights), figsize=(13, 10), sharex=True, squeeze=False)
    for col, light in enumerate(lights):
        for row, (key, label) in enumerate(panels):
            ax = axes[row][col]
            for shape in SHAPES:
                for mode in MODES:
                    if key == "ref_mean_lsb" and mode == "reference":
                        continue
                    pts = [
                        (r["triangles"], r[key])
                        for r in rows
                        if r["shape"] == shape and r["light"] == light and r["mode"] == mode
                    ]
                    if not pts:
                        continue
                    x, y = zip(*pts, strict=True)
                    y = [max(v, PLOT_FLOOR) for v in y] if key != "warm_ms" else list(y)
                    line, marker = SHAPE_STYLE[shape]
                    # phong lies on the reference: drawn wide under it, the reference thin
                    wide = mode == "phong"
                    ax.plot(
                        x,
                        y,
                        line,
                        marker=marker,
                        color=MODE_STYLE[mode],
                        markersize=7 if wide else 3,
                        linewidth=4 if wide else 1.2,
                        alpha=0.45 if wide else 1.0,
                        label=f"{mode} ({shape})",
                    )
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.grid(True, which="major", alpha=0.3)
            if key == "ref_mean_lsb":
                ax.text(
                    0.03,
                    0.12,
                    "phong: at the floor (the reference's display codes)",
                    transform=ax.transAxes,
                    fontsize=8,
                    color=MODE_STYLE["phong"],
                )
            if row == 0:
                ax.set_title(f"{light} light")
            if col == 0:
                ax.set_ylabel(label)
            if row == len(panels) - 1:
                ax.set_xlabel("triangles")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(
        f"usdlight shading modes against tessellation ({size}x{size}, p = "
        f"{MATERIAL.p:g}; errors on the pixels both images cover, below "
        f"{PLOT_FLOOR:g} drawn at {PLOT_FLOOR:g})"
    )
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 0.97))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"segments {QUICK_SEGMENTS} at {QUICK_SIZE}px, one repeat",
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=RESULTS,
        help="folder for the table and the figure (default: %(default)s)",
    )
    parser.add_argument(
        "--images",
        type=Path,
        default=None,
        help="also write every image's display PNG into this folder",
    )
    args = parser.parse_args(argv)
    segments, size, repeats = (
        (QUICK_SEGMENTS, QUICK_SIZE, QUICK_REPEATS) if args.quick else (SEGMENTS, SIZE, REPEATS)
    )
    args.output.mkdir(parents=True, exist_ok=True)
    if args.images is not None:
        args.images.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    print(
        f"{'shape':<7}{'light':<12}{'seg':>4}{'tris':>8} {'mode':<10}{'warm ms':>9}"
        f"{'cf mean':>9}{'cf >1':>8}{'ref mean':>9}{'ref >1':>8}{'cover':>7}"
    )
    for row in sweep(segments, size, repeats, args.images):
        rows.append(row)
        print(
            f"{row['shape']:<7}{row['light']:<12}{row['segments']:>4}{row['triangles']:>8} "
            f"{row['mode']:<10}{row['warm_ms']:>9.1f}{row['cf_mean_lsb']:>9.3f}"
            f"{row['cf_frac_over_1lsb']:>8.3f}{row['ref_mean_lsb']:>9.3f}"
            f"{row['ref_frac_over_1lsb']:>8.3f}{row['coverage_mismatch']:>7.3f}",
            flush=True,
        )
    write_csv(rows, args.output / "tessellation_sweep.csv")
    plot(rows, args.output / "tessellation_sweep.png", size, repeats)
    print(
        f"wrote {args.output / 'tessellation_sweep.csv'} and tessellation_sweep.png "
        f"in {time.perf_counter() - t0:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
