"""`usdlight render`: previews and the reference image of a stage, written to files.

For each mode asked for (flat, gouraud, phong, reference) one display PNG (OpenColorIO's sRGB
display) and, with `exr=True`, one linear EXR carrying the shading mode, camera, stage and
time in its metadata. The previews are compared with the reference on the same pixels, and
the agreement (share of covered pixels within 1 LSB of 8 bits, worst difference) and the
timings are returned: the speed/accuracy trade the user makes by picking a mode.
"""

from __future__ import annotations

import dataclasses
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

MODES = ("flat", "gouraud", "phong", "reference")


@dataclass
class RenderResult:
    stage: str
    width: int
    height: int
    camera: str
    files: dict[str, list[str]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    agreement: dict[str, dict[str, float]] = field(default_factory=dict)
    excluded: tuple[str, ...] = ()
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        lines = [f"{self.stage}: {self.width}x{self.height}, camera {self.camera}"]
        for mode in MODES:
            if mode not in self.files:
                continue
            line = f"  {mode:<9} {self.seconds[mode] * 1000:8.1f} ms  {', '.join(self.files[mode])}"
            if mode in self.agreement:
                a = self.agreement[mode]
                line += (f"  ({a['within_1_lsb'] * 100:.2f} % of pixels within 1 LSB of the "
                         f"reference, worst {a['worst_lsb']:.0f} LSB)")  # fmt: skip
            lines.append(line)
        lines.extend(f"  excluded {e}" for e in self.excluded)
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines) + "\n"


def _lsb(image: Any) -> Any:
    return np.rint(np.clip(np.asarray(image, dtype=np.float64), 0.0, 1.0) * 255.0)


def agreement(image: Any, covered: Any, reference: Any, ref_covered: Any) -> dict[str, float]:
    """Share of pixels covered by both within 1 LSB (8-bit, linear) and the worst gap."""
    both = np.asarray(covered, bool) & np.asarray(ref_covered, bool)
    if not bool(np.any(both)):
        return {"within_1_lsb": 1.0, "worst_lsb": 0.0, "pixels": 0.0}
    diff = np.abs(_lsb(image) - _lsb(reference)).max(axis=2)[both]
    return {
        "within_1_lsb": float(np.mean(diff <= 1.0)),
        "worst_lsb": float(diff.max()),
        "pixels": float(both.sum()),
    }


def _camera_light(rs: Any) -> Any:
    """A directional light shining along the camera's view: what a preview of an unlit asset
    needs (usdview's default camera light), colour 1 in the c = E/π convention."""
    from usdlight.scene.lights import NormalizedLight

    eye = np.asarray(rs.camera.position, dtype=np.float64)
    target = np.asarray(rs.camera.focal_point, dtype=np.float64)
    d = target - eye
    norm = float(np.linalg.norm(d))
    direction = tuple(float(x) for x in (d / norm if norm > 0 else np.array([0.0, 0.0, -1.0])))
    return NormalizedLight(
        path="/usdlight:defaultCameraLight",
        part=0,
        source_type="DefaultCameraLight",
        form="directional",
        color=(1.0, 1.0, 1.0),
        direction=direction,  # type: ignore[arg-type]
        approximations=("added by usdlight render: the stage has no modelled light",),
    )


def render_stage(
    stage_path: str,
    output: str,
    modes: tuple[str, ...] = MODES,
    *,
    width: int = 512,
    height: int = 512,
    camera: str | None = None,
    time: float | None = None,
    specular: str = "phong",
    energy_normalized: bool = True,
    exr: bool = False,
    view: str = "un-tone-mapped",
    default_light: bool = True,
) -> RenderResult:
    """Render `stage_path` in each of `modes` into the folder `output` (created)."""
    from usdlight.render.images import to_display, write_exr, write_png
    from usdlight.render.preview import render_preview
    from usdlight.render.reference import render_reference
    from usdlight.scene.extract import scene_from_stage
    from usdlight.shading.build import render_scene
    from usdlight.stage import open_stage

    opened = open_stage(stage_path)
    scene = scene_from_stage(opened, time)
    if camera is None and scene.cameras:  # the stage's own camera, else a framing of bounds
        camera = sorted(c.path for c in scene.cameras)[0]
    rs = render_scene(scene, width, height, camera)
    del scene, opened  # the scene first: USD copies any array still viewing a file it closes
    folder = Path(output)
    folder.mkdir(parents=True, exist_ok=True)
    stem = Path(stage_path).name.split(".")[0] or "stage"
    result = RenderResult(stage_path, width, height, rs.camera.source, excluded=rs.excluded)
    if not rs.lights and default_light:
        rs = dataclasses.replace(rs, lights=(_camera_light(rs),))
        result.notes.append(
            "the stage has no modelled light: a white directional light along the view "
            "(irradiance π, so c = 1) was added, as usdview's camera light does; "
            "--no-default-light renders emission and ambient only"
        )
    elif not rs.lights:
        result.notes.append(
            "no modelled light: only emission and the ambient term "
            f"({', '.join(f'{c:.3g}' for c in rs.ambient)}) light the scene "
            "(emissive meshes do not light others in local illumination)"
        )
    reference = None
    for mode in sorted(modes, key=lambda m: m != "reference"):  # the reference first
        start = _time.perf_counter()
        lobe: Any = specular
        if mode == "reference":
            image, covered, info = render_reference(
                rs, specular=lobe, energy_normalized=energy_normalized
            )
            reference = (image, covered)
        else:
            shading: Any = mode
            image, covered, info = render_preview(
                rs, shading, specular=lobe, energy_normalized=energy_normalized
            )
            for loss in info.get("losses", ()):
                result.notes.append(f"{mode}: {loss}")
        result.seconds[mode] = _time.perf_counter() - start
        meta = {"usdlight:mode": mode, "usdlight:camera": rs.camera.source,
                "usdlight:stage": stage_path, "usdlight:time": "default" if time is None
                else repr(time), "usdlight:specular": specular}  # fmt: skip
        png = folder / f"{stem}.{mode}.png"
        display_view: Any = view
        write_png(png, to_display(image, display_view), meta)
        files = [str(png)]
        if exr:
            path = folder / f"{stem}.{mode}.exr"
            write_exr(path, image, meta, alpha=covered.astype(np.float64))
            files.append(str(path))
        result.files[mode] = files
        if mode != "reference" and reference is not None:
            result.agreement[mode] = agreement(image, covered, *reference)
    return result
