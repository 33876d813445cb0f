"""`usdlight fix`: an override layer holding only the repairs; the source is never written.

The new layer sublayers the stage (by a path relative to the new layer), repeats its
`upAxis`, `metersPerUnit`, time metadata and `defaultPrim`, and holds one `over` per
repaired mesh with `primvars:normals` (it wins over a `normals` attribute) and their
interpolation; indices of indexed normals are blocked, since the repaired values are written
one per element. Opening the new layer composes the asset with the repairs; the source files
stay byte-identical (every layer of the stage is read, none is saved).

The repairs themselves are planned by `usdlight.scene.repair` (pure numpy), which checks
every candidate again so that lint of the new layer never reports more than lint of the
stage. A mesh wound against its normals (the winding or `orientation` is the likely fault,
GEO304's `likely_cause`) keeps its normals; with `flip_orientation` the override authors
`orientation` instead (plus the normals' other repairs, against the flipped winding). Gprims
and skinned meshes are reported, not repaired (their normals come from the schema or the
skinning). Time-sampled
normals are repaired sample by sample, each against the mesh at that time (a deforming mesh's
points included), and every sample is written, repaired or as authored (expanded when
indexed): the strongest layer's samples replace the weaker layers' whole. Meshes inside
instances, on subdivision surfaces, or with time-sampled normals that also have a default
value or whose samples would need different interpolations are reported as skipped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom, Vt

from usdlight.analysis import stage_analysis
from usdlight.scene.extract import mesh_at
from usdlight.scene.mesh_checks import check_mesh
from usdlight.scene.model import Scene
from usdlight.scene.repair import NormalsRepair, RepairPlan, plan_repair
from usdlight.stage import open_stage, trapped_diagnostics
from usdlight.wording import one_line

FIXABLE = ("GEO301", "GEO302", "GEO303", "GEO304", "GEO311")
"""The codes `fix` repairs."""


_ROOT_METADATA = (
    "upAxis",
    "metersPerUnit",
    "timeCodesPerSecond",
    "framesPerSecond",
    "startTimeCode",
    "endTimeCode",
)
"""Layer metadata the override repeats from the stage's root layer."""


class FixError(Exception):
    """The fix cannot be written (one line): output is an input, unwritable, ..."""


@dataclass(frozen=True)
class SampledRepair:
    """Time-sampled normals to author over a mesh's: every sample, repaired or as authored."""

    interpolation: str
    samples: dict[float, np.ndarray]
    """Time -> (n, 3) float32 normals."""
    block_indices: bool
    repair: NormalsRepair
    """What was done (its codes, and actions naming the times); its values are the first
    repaired sample's."""


@dataclass
class FixResult:
    output: str
    repaired: dict[str, RepairPlan] = field(default_factory=dict)
    """Mesh path -> what was authored over it (its codes and actions)."""
    skipped: dict[str, str] = field(default_factory=dict)
    """Mesh path -> why a mesh with a fixable finding was left alone."""
    notes: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Mesh path -> what was deliberately left alone on it, and why (a winding fault)."""
    sampled: dict[str, tuple[float, ...]] = field(default_factory=dict)
    """Mesh path -> the time samples written, for repaired time-sampled normals."""

    def summary(self) -> str:
        lines = [f"{self.output}: {len(self.repaired)} mesh(es) repaired"]
        for path, rep in sorted(self.repaired.items()):
            lines.append(f"  {path} [{', '.join(rep.codes)}]: {'; '.join(rep.actions)}")
        for path, why in sorted(self.skipped.items()):
            lines.append(f"  skipped {path}: {why}")
        for path, notes in sorted(self.notes.items()):
            lines.extend(f"  note {path}: {note}" for note in notes)
        return "\n".join(lines) + "\n"


def _layer_files(stage: Usd.Stage) -> set[Path]:
    files = set()
    for layer in stage.GetUsedLayers():
        real = layer.realPath
        if real:
            files.add(Path(real.split("[")[0]).resolve())
    return files


def fix_stage(
    stage_path: str,
    output: str,
    time: float | None = None,
    codes: tuple[str, ...] = FIXABLE,
    flip_orientation: bool = False,
) -> FixResult:
    """Write the override layer `output` for `stage_path`; returns what was done.

    With `flip_orientation`, a mesh whose whole surface is wound against its normals gets
    its `orientation` flipped instead of keeping the GEO304 finding (only when GEO304 is
    among `codes`).

    Raises FileNotFoundError for a missing stage, FixError when the output would overwrite
    one of the stage's layers or cannot be written, `StageOpenError` for an unreadable stage.
    """
    opened = open_stage(stage_path)
    target = Path(output).resolve()
    if target in _layer_files(opened.stage) or target == Path(stage_path).resolve():
        raise FixError(f"--output {output} would overwrite a layer of the stage")
    if target.suffix.lower() not in (".usda", ".usd", ".usdc"):
        raise FixError(f"--output {output}: the override must be a .usda, .usd or .usdc file")
    result = FixResult(output=output)
    with stage_analysis(opened, time) as analysis:
        repairs = _repairs(opened.stage, analysis.scene, codes, flip_orientation, result)
    _write(opened.stage, stage_path, target, repairs)
    for path, made in repairs.items():
        if isinstance(made, SampledRepair):
            result.repaired[path] = RepairPlan(made.repair, None, made.repair.actions,
                                               made.repair.codes)  # fmt: skip
            result.sampled[path] = tuple(sorted(made.samples))
        else:
            result.repaired[path] = made
    return result


def _repairs(
    stage: Usd.Stage,
    scene: Scene,
    codes: tuple[str, ...],
    flip_orientation: bool,
    result: FixResult,
) -> dict[str, RepairPlan | SampledRepair]:
    """Mesh path -> what to author over it; what is skipped, and why, goes into `result`."""
    flip = flip_orientation and "GEO304" in codes
    repairs: dict[str, RepairPlan | SampledRepair] = {}
    for mesh in scene.meshes:
        if mesh.path in repairs or mesh.path in result.skipped:
            continue  # drawn more than once (instances): one repair per prim
        prim = stage.GetPrimAtPath(mesh.path)
        attr = _normals_attr(prim) if prim and prim.IsA(UsdGeom.Mesh) else None
        made: RepairPlan | SampledRepair | None
        if attr and attr.ValueMightBeTimeVarying() and mesh.subdivision_scheme == "none":
            made, why = _sampled_repair(prim, attr, codes)
            checks = check_mesh(mesh)  # at the fix's time: what to say about the winding
            notes = plan_repair(mesh, checks).notes if "GEO304" in codes else ()
            causes = checks.flip_causes
            if flip and causes is not None and causes.whole_mesh:
                notes = (*notes, "orientation not flipped: the normals are time-sampled "
                         "(flip it in the source)")  # fmt: skip
            if notes:
                result.notes[mesh.path] = notes
            if why is not None:
                result.skipped[mesh.path] = why
                continue
        else:
            checks = check_mesh(mesh)
            plan = plan_repair(mesh, checks, flip)
            if plan.notes and "GEO304" in codes:
                result.notes[mesh.path] = plan.notes
            made = plan if plan.changes and set(plan.codes) & set(codes) else None
            if made is None and (
                mesh.normals is not None
                and mesh.subdivision_scheme != "none"
                and (checks.normals_not_unit or checks.normals_zero or checks.normals_nonfinite)
            ):
                result.skipped[mesh.path] = "a subdivision surface: renderers ignore its normals"
        if made is None:
            continue
        why_not = _cannot_author(prim, mesh)
        if why_not is not None:
            result.skipped[mesh.path] = why_not
            result.notes.pop(mesh.path, None)
            continue
        repairs[mesh.path] = made
    return repairs


def _cannot_author(prim: Usd.Prim, mesh: object) -> str | None:
    """Why an override cannot carry this mesh's repair, or None."""
    source = getattr(mesh, "source_type", "Mesh")
    if source != "Mesh":
        return f"a {source} gprim: its normals come from its schema (fix its parameters)"
    if not prim or not prim.IsA(UsdGeom.Mesh):
        return "not a Mesh prim on the stage"
    if prim.IsInstanceProxy() or prim.IsInPrototype():
        return "inside an instance: fix the prototype's source"
    if getattr(mesh, "skinning", None) is not None:
        return "skinned by UsdSkel: fix the bind-pose normals in the source"
    return None


def _normals_attr(prim: Usd.Prim) -> Usd.Attribute:
    """The attribute the mesh's normals come from: `primvars:normals`, else `normals`."""
    attr = UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").GetAttr()
    return attr if attr else UsdGeom.Mesh(prim).GetNormalsAttr()


def _sampled_repair(
    prim: Usd.Prim, attr: Usd.Attribute, codes: tuple[str, ...]
) -> tuple[SampledRepair | None, str | None]:
    """(the repair of every time sample, None) when one needs it; (None, None) when none
    does; (None, why) when they cannot be written as one set of samples."""
    if any(spec.HasDefaultValue() for spec in attr.GetPropertyStack()):
        return None, "normals have a default value and time samples: fix one or the other"
    samples: dict[float, np.ndarray] = {}
    interpolations: set[str] = set()
    indexed = False
    actions: list[str] = []
    found: list[str] = []
    first: NormalsRepair | None = None
    for t in attr.GetTimeSamples():
        mesh = mesh_at(prim, float(t))
        n = mesh.normals
        if n is None:
            return None, f"normals at time {t:g} cannot be read"
        indexed = indexed or n.indices is not None
        rep = plan_repair(mesh, check_mesh(mesh)).normals
        if rep is not None and set(rep.codes) & set(codes):
            samples[float(t)] = rep.values
            interpolations.add(rep.interpolation)
            actions += [f"at {t:g}: {a}" for a in rep.actions]
            found += [c for c in rep.codes if c not in found]
            first = first or rep
            continue
        values = np.asarray(n.values, dtype=np.float32).reshape(-1, 3)
        if n.indices is not None:
            values = values[np.asarray(n.indices, dtype=np.int64)]
        samples[float(t)] = values
        interpolations.add(n.interpolation)
    if first is None:
        return None, None
    if len(interpolations) > 1:
        return None, ("its time samples would need different interpolations "
                      f"({', '.join(sorted(interpolations))})")  # fmt: skip
    (interpolation,) = interpolations
    summary = NormalsRepair(first.values, interpolation, tuple(actions), tuple(found), indexed)
    return SampledRepair(interpolation, samples, indexed, summary), None


def _write(
    stage: Usd.Stage,
    stage_path: str,
    target: Path,
    repairs: dict[str, RepairPlan | SampledRepair],
) -> None:
    root = stage.GetRootLayer()
    with trapped_diagnostics():
        layer = Sdf.Layer.CreateAnonymous(target.suffix)
        source = Path(root.realPath or stage_path).resolve()
        layer.subLayerPaths.append(Path(os.path.relpath(source, target.parent)).as_posix())
        # the time metadata too: a sublayer whose timeCodesPerSecond differs from its root's
        # is retimed, and the repaired samples would no longer line up with the source's
        for key in _ROOT_METADATA:
            if root.pseudoRoot.HasInfo(key):
                layer.pseudoRoot.SetInfo(key, root.pseudoRoot.GetInfo(key))
        if root.defaultPrim:
            layer.defaultPrim = root.defaultPrim
        layer.comment = "usdlight fix: repaired normals over " + source.name
        for path, made in sorted(repairs.items()):
            spec = Sdf.CreatePrimInLayer(layer, Sdf.Path(path))
            spec.specifier = Sdf.SpecifierOver
            rep: NormalsRepair | SampledRepair | None
            if isinstance(made, RepairPlan):
                rep = made.normals
                if made.orientation is not None:
                    orientation = Sdf.AttributeSpec(spec, "orientation", Sdf.ValueTypeNames.Token,
                                                    Sdf.VariabilityUniform)  # fmt: skip
                    orientation.default = made.orientation
            else:
                rep = made
            if rep is None:
                continue
            normals = Sdf.AttributeSpec(spec, "primvars:normals", Sdf.ValueTypeNames.Normal3fArray)
            normals.SetInfo("interpolation", rep.interpolation)
            if isinstance(rep, SampledRepair):
                for t, values in sorted(rep.samples.items()):
                    layer.SetTimeSample(normals.path, t, Vt.Vec3fArray.FromNumpy(values))
                blocked = rep.block_indices
            else:
                normals.default = Vt.Vec3fArray.FromNumpy(rep.values)
                blocked = rep.replaces_indices
            if blocked:
                indices = Sdf.AttributeSpec(spec, "primvars:normals:indices",
                                            Sdf.ValueTypeNames.IntArray)  # fmt: skip
                indices.default = Sdf.ValueBlock()
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            ok = layer.Export(str(target))
        except Exception as exc:  # Tf.ErrorException
            raise FixError(f"cannot write {target}: {one_line(str(exc))}") from None
    if not ok:
        raise FixError(f"cannot write {target}")
