"""Terminal output: findings grouped by stage, a summary line; colour only on a TTY."""

from __future__ import annotations

from typing import Any

from usdlight import wording
from usdlight.findings import Finding, Report, Severity

_COLOURS = {Severity.ERROR: "31", Severity.WARNING: "33", Severity.INFO: "36"}


def _paint(text: str, code: str, colour: bool) -> str:
    return f"\x1b[{code}m{text}\x1b[0m" if colour else text


def _where(f: Finding) -> str:
    loc = f.location
    if loc.prim is None:
        return "<stage>"
    return f"{loc.prim}.{loc.property}" if loc.property else loc.prim


def summary_line(report: Report) -> str:
    """`2 errors, 1 warning, 0 info in 3 stages`."""
    c = report.counts()
    return (
        f"{wording.count(c[Severity.ERROR], 'error')}, "
        f"{wording.count(c[Severity.WARNING], 'warning')}, "
        f"{c[Severity.INFO]} info in {wording.count(len(report.stages), 'stage')}"
    )


def render_text(report: Report, colour: bool = False, show_clean: bool = False) -> str:
    """The report as terminal text. Stages without findings are listed only if `show_clean`."""
    lines: list[str] = []
    for result in report.stages:
        if not result.findings and not show_clean:
            continue
        lines.append(_paint(result.stage, "1", colour))
        if not result.findings:
            lines.append("  no findings")
        for f in result.findings:
            sev = _paint(f"{f.severity.value:<7}", _COLOURS[f.severity], colour)
            lines.append(f"  {sev} {f.code} {_where(f)}: {f.message} [{f.name}]")
        if result.truncated:
            lines.append("  ... more findings were cut by max-findings")
        lines.append("")
    lines.append(summary_line(report))
    return "\n".join(lines) + "\n"


def _vec(values: list[float]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"


_FALLBACK_WORDS = {"displayColor": "displayColor", "fallback": "fallback grey"}
"""How a mesh without a material is shaded, by its fallback entry's `source`."""


def _material_of(mesh: dict[str, Any], fallbacks: dict[str, str]) -> str:
    """The bound material's path, else the fallback the mesh is shaded with (listed under
    `material <mesh path>` above it), else "none"."""
    if mesh["material"] is not None:
        return str(mesh["material"])
    source = fallbacks.get(mesh["path"])
    return _FALLBACK_WORDS[source] if source is not None else "none"


def _normals(n: dict[str, Any]) -> str:
    if n["interpolation"] is None:
        return "none"
    return f"{n['kind']} ({n['source']}, {n['interpolation']})"


def render_scene_text(doc: dict[str, Any]) -> str:
    """A `usdlight.scene/1` document as lines a TD can read: lights, materials, meshes."""
    lines = [
        f"{doc['stage']}  (upAxis {doc['up_axis']}, metersPerUnit {doc['meters_per_unit']}, "
        f"rendering space {doc.get('rendering_color_space', 'lin_rec709_scene')})",
        f"  ambient {_vec(doc['ambient'])}",
    ]
    for light in doc["lights"]:
        where = light.get("position") or light.get("direction")
        at = f" at {_vec(where)}" if where else ""
        dropped = " (not drawn)" if light["form"] == "none" else ""
        lines.append(
            f"  light {light['path']} [{light['part']}]: {light['form']}{dropped} "
            f"{_vec(light['color'])}{at}"
        )
        lines.extend(f"      ~ {a}" for a in light.get("approximations", ()))
    for m in doc["materials"]:
        lines.append(
            f"  material {m['path']} ({m['source']}): kd {_vec(m['kd'])} ks {_vec(m['ks'])} "
            f"p {m['p']:.4g} (blinn {m['p_blinn']:.4g}) emission {_vec(m['emission'])} "
            f"opacity {m['opacity']:.3g}"
        )
        lines.extend(f"      ~ {a}" for a in m["approximations"])
    fallbacks = {m["path"]: m["source"] for m in doc["materials"] if m["source"] in _FALLBACK_WORDS}
    for mesh in doc["meshes"]:
        n = mesh["normals"]
        source = mesh.get("source_type", "Mesh")
        kind = "mesh" if source == "Mesh" else f"{source} (tessellated)"
        instances = mesh.get("instances", 1)
        placed = f", drawn {instances} times ({mesh['instance_source']})" if instances != 1 else ""
        lines.append(
            f"  {kind} {mesh['path']}: {wording.count(mesh['points'], 'point')}, "
            f"{wording.count(mesh['faces'], 'face')}, "
            f"normals {_normals(n)}, "
            f"material {_material_of(mesh, fallbacks)}{placed}"
        )
        if "skinning" in mesh:
            lines.append(f"      ~ skinning: {mesh['skinning']}")
    lines.extend(
        f"  not drawn {u['path']} ({u['type']}): {u['reason']}" for u in doc.get("undrawn", ())
    )
    return "\n".join(lines) + "\n"
