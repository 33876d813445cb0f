"""`usdlight fix`: an override layer holding only the repairs; the source is never written.

The new layer sublayers the stage (by a path relative to the new layer), repeats its
`upAxis`, `metersPerUnit` and `defaultPrim`, and holds one `over` per repaired mesh with
`primvars:normals` (it wins over a `normals` attribute) and their interpolation; indices of
indexed normals are blocked, since the repaired values are written one per element. Opening
the new layer composes the asset with the repairs; the source files stay byte-identical
(every layer of the stage is read, none is saved).

The repairs themselves are computed by `usdlight.scene.repair` (pure numpy). Meshes inside
instances, with time-sampled normals, or on subdivision surfaces are reported as skipped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from pxr import Sdf, Usd, UsdGeom, Vt

from usdlight.scene.extract import scene_from_stage
from usdlight.scene.mesh_checks import check_mesh
from usdlight.scene.repair import NormalsRepair, repair_normals
from usdlight.stage import open_stage, trapped_diagnostics

FIXABLE = ("GEO301", "GEO302", "GEO303", "GEO304", "GEO311")
"""The codes `fix` repairs."""


class FixError(Exception):
    """The fix cannot be written (one line): output is an input, unwritable, ..."""


@dataclass
class FixResult:
    output: str
    repaired: dict[str, NormalsRepair] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    """Mesh path -> why a mesh with a fixable finding was left alone."""

    def summary(self) -> str:
        lines = [f"{self.output}: {len(self.repaired)} mesh(es) repaired"]
        for path, rep in sorted(self.repaired.items()):
            lines.append(f"  {path} [{', '.join(rep.codes)}]: {'; '.join(rep.actions)}")
        for path, why in sorted(self.skipped.items()):
            lines.append(f"  skipped {path}: {why}")
        return "\n".join(lines) + "\n"


def _layer_files(stage: Usd.Stage) -> set[Path]:
    files = set()
    for layer in stage.GetUsedLayers():
        real = layer.realPath
        if real:
            files.add(Path(real.split("[")[0]).resolve())
    return files


def fix_stage(
    stage_path: str, output: str, time: float | None = None, codes: tuple[str, ...] = FIXABLE
) -> FixResult:
    """Write the override layer `output` for `stage_path`; returns what was done.

    Raises FileNotFoundError for a missing stage, FixError when the output would overwrite
    one of the stage's layers or cannot be written, `StageOpenError` for an unreadable stage.
    """
    opened = open_stage(stage_path)
    target = Path(output).resolve()
    if target in _layer_files(opened.stage) or target == Path(stage_path).resolve():
        raise FixError(f"--output {output} would overwrite a layer of the stage")
    if target.suffix.lower() not in (".usda", ".usd", ".usdc"):
        raise FixError(f"--output {output}: the override must be a .usda, .usd or .usdc file")
    scene = scene_from_stage(opened, time)
    result = FixResult(output=output)
    repairs: dict[str, NormalsRepair] = {}
    for mesh in scene.meshes:
        checks = check_mesh(mesh)
        rep = repair_normals(mesh, checks)
        if rep is None or not set(rep.codes) & set(codes):
            if (
                mesh.normals is not None
                and mesh.subdivision_scheme != "none"
                and (checks.normals_not_unit or checks.normals_zero or checks.normals_nonfinite)
            ):
                result.skipped[mesh.path] = "a subdivision surface: renderers ignore its normals"
            continue
        prim = opened.stage.GetPrimAtPath(mesh.path)
        if prim.IsInstanceProxy():
            result.skipped[mesh.path] = "inside an instance: fix the prototype's source"
            continue
        attr = UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").GetAttr()
        if not attr:
            attr = UsdGeom.Mesh(prim).GetNormalsAttr()
        if attr and attr.ValueMightBeTimeVarying():
            result.skipped[mesh.path] = "normals are time-sampled: the fix writes one value"
            continue
        repairs[mesh.path] = rep
    _write(opened.stage, stage_path, target, repairs)
    result.repaired = repairs
    return result


def _write(
    stage: Usd.Stage, stage_path: str, target: Path, repairs: dict[str, NormalsRepair]
) -> None:
    root = stage.GetRootLayer()
    with trapped_diagnostics():
        layer = Sdf.Layer.CreateAnonymous(target.suffix)
        source = Path(root.realPath or stage_path).resolve()
        layer.subLayerPaths.append(Path(os.path.relpath(source, target.parent)).as_posix())
        for key in ("upAxis", "metersPerUnit"):
            if root.pseudoRoot.HasInfo(key):
                layer.pseudoRoot.SetInfo(key, root.pseudoRoot.GetInfo(key))
        if root.defaultPrim:
            layer.defaultPrim = root.defaultPrim
        layer.comment = "usdlight fix: repaired normals over " + source.name
        for path, rep in sorted(repairs.items()):
            spec = Sdf.CreatePrimInLayer(layer, Sdf.Path(path))
            spec.specifier = Sdf.SpecifierOver
            normals = Sdf.AttributeSpec(spec, "primvars:normals", Sdf.ValueTypeNames.Normal3fArray)
            normals.default = Vt.Vec3fArray.FromNumpy(rep.values)
            normals.SetInfo("interpolation", rep.interpolation)
            if rep.replaces_indices:
                indices = Sdf.AttributeSpec(spec, "primvars:normals:indices",
                                            Sdf.ValueTypeNames.IntArray)  # fmt: skip
                indices.default = Sdf.ValueBlock()
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            ok = layer.Export(str(target))
        except Exception as exc:  # Tf.ErrorException
            raise FixError(f"cannot write {target}: {' '.join(str(exc).split())}") from None
    if not ok:
        raise FixError(f"cannot write {target}")
