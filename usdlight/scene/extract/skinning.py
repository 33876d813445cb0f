"""UsdSkel: skinned meshes posed at the context's time (points by UsdSkel, normals by the
linear blend of the joints' inverse transposes, `skin_normals`), and the time samples of
each skinned mesh's skeleton animation for `TimeSampler`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from usdlight.scene.extract.context import PREDICATE, Context, failure_reason
from usdlight.scene.extract.values import to_matrix
from usdlight.scene.model import MeshRecord
from usdlight.tolerances import SKIN_RIGID_ATOL, SKIN_RIGID_RTOL
from usdlight.vectors import unit_rows


def _skel_bindings(
    stage: Usd.Stage, roots: list[Usd.Prim] | None = None
) -> Iterator[tuple[Usd.Prim, Any, list[Any] | None]]:
    """Every SkelRoot prim of `stage` (`roots`, when the caller's traversal found them),
    with the `UsdSkel.Cache` populated for it and its skeleton bindings, or None for the
    bindings when UsdSkel raises reading them (a Tf.ErrorException from a malformed
    skeleton). No cache is made for a stage without one."""
    if roots is None:
        roots = [p for p in stage.Traverse(PREDICATE) if p.IsA(UsdSkel.Root)]
    if not roots:
        return
    cache = UsdSkel.Cache()
    for root in roots:
        skel_root = UsdSkel.Root(root)
        try:
            cache.Populate(skel_root, PREDICATE)
            bindings = list(cache.ComputeSkelBindings(skel_root, PREDICATE))
        except Exception:  # Tf.ErrorException from a malformed skeleton
            yield root, cache, None
            continue
        yield root, cache, bindings


_JOINT_INDICES = "primvars:skel:jointIndices"
"""The property of `UsdSkel.BindingAPI.GetJointIndicesPrimvar`."""


class Skinning:
    """UsdSkel's skinning of every skinned mesh of the stage at the context's time."""

    def __init__(self, stage: Usd.Stage, ctx: Context, roots: list[Usd.Prim] | None = None) -> None:
        """`roots`: the stage's SkelRoot prims, when the caller's traversal listed them."""
        self.targets: dict[str, tuple[Any, Any, np.ndarray[Any, Any] | None, str | None]] = {}
        for root, cache, bindings in _skel_bindings(stage, roots):
            if bindings is None:
                for p in Usd.PrimRange(root, PREDICATE):
                    if p.HasAPI(UsdSkel.BindingAPI) and p.IsA(UsdGeom.Mesh):
                        self.targets[str(p.GetPath())] = (
                            None,
                            None,
                            None,
                            "UsdSkel could not read the skeleton binding",
                        )
                continue
            for binding in bindings:
                skel = binding.GetSkeleton()
                query = cache.GetSkelQuery(skel)
                xforms = query.ComputeSkinningTransforms(ctx.time) if query else None
                why = None
                if not query or xforms is None or len(xforms) == 0:
                    why = "the skeleton's joint transforms could not be computed"
                world = ctx.world(skel.GetPrim())
                for target in binding.GetSkinningTargets():
                    self.targets[str(target.GetPrim().GetPath())] = (target, xforms, world, why)

    def pose(self, record: MeshRecord, prim: Usd.Prim, ctx: Context) -> MeshRecord:
        """`record` posed at the context's time (points, and normals where authored, in the
        skeleton's space), or as it was with `skinning` saying why it stays unposed."""
        path = prim.GetPath()
        entry = self.targets.get(str(path))
        if entry is None:
            names = ctx.authored(prim, path, ctx.inherited(prim, path).clipped)
            if (
                _JOINT_INDICES in names  # else not authored: no USD call for most meshes
                and prim.HasAPI(UsdSkel.BindingAPI)
                and UsdSkel.BindingAPI(prim).GetJointIndicesPrimvar().HasAuthoredValue()
            ):
                return dataclasses.replace(
                    record,
                    skinning="unposed: joint influences but no skeleton UsdSkel resolves "
                    "(skel:skeleton, under a SkelRoot)",
                )
            return record
        target, xforms, skel_world, why = entry
        try:
            return self._pose(record, prim, ctx, target, xforms, skel_world, why)
        except Exception as exc:  # a Tf.ErrorException: keep the bind pose, say why
            reason = failure_reason(exc)
            return dataclasses.replace(record, skinning=f"unposed: UsdSkel failed ({reason})")

    def _pose(
        self,
        record: MeshRecord,
        prim: Usd.Prim,
        ctx: Context,
        target: Any,
        xforms: Any,
        skel_world: np.ndarray[Any, Any] | None,
        why: str | None,
    ) -> MeshRecord:
        if why is None and target.HasBlendShapes():
            why = "blend shapes are not evaluated"
        if why is None and not target.HasJointInfluences():
            why = "no joint influences (skel:jointIndices, skel:jointWeights)"
        if why is not None:
            return dataclasses.replace(record, skinning=f"unposed: {why}")
        t = ctx.time
        points = UsdGeom.Mesh(prim).GetPointsAttr().Get(t)
        if points is None or not target.ComputeSkinnedPoints(xforms, points, t):
            return dataclasses.replace(record, skinning="unposed: UsdSkel could not skin it")
        posed = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        normals = record.normals
        if normals is not None and normals.type_error is None and normals.values.size:
            skinned = _skinned_normals(record, target, xforms, t)
            if skinned is None:
                return dataclasses.replace(
                    record, skinning="unposed: its normals' interpolation cannot be skinned"
                )
            normals = dataclasses.replace(normals, values=skinned)
        return dataclasses.replace(
            record,
            points=posed,
            normals=normals,
            world_matrix=skel_world if skel_world is not None else record.world_matrix,
            skinning="posed",
        )


def _skinned_normals(
    record: MeshRecord, target: Any, xforms: Any, t: Usd.TimeCode
) -> np.ndarray[Any, Any] | None:
    """The record's normals skinned like its points (linear blend of the joints' 3x3
    transforms, applied to normals by the inverse transpose), or None when influences and
    normals do not line up (normals per face with per-point influences)."""
    n_points = record.n_points
    influences = target.ComputeVaryingJointInfluences(n_points, t)
    if not influences:
        return None
    joint_idx = np.asarray(influences[0], dtype=np.int64).reshape(n_points, -1)
    weights = np.asarray(influences[1], dtype=np.float64).reshape(n_points, -1)
    mats = np.asarray(xforms, dtype=np.float64).reshape(-1, 4, 4)[:, :3, :3]
    if joint_idx.size and (int(joint_idx.min()) < 0 or int(joint_idx.max()) >= mats.shape[0]):
        return None
    bind = to_matrix(target.GetGeomBindTransform(t))[:3, :3]
    return skin_normals(
        record.normals.values if record.normals is not None else np.zeros((0, 3)),
        record.normals.interpolation if record.normals is not None else "vertex",
        record.normals.indices if record.normals is not None else None,
        record.face_vertex_indices,
        joint_idx,
        weights,
        mats,
        bind,
    )


def skin_normals(
    normals: np.ndarray[Any, Any],
    interpolation: str,
    indices: np.ndarray[Any, Any] | None,
    face_vertex_indices: np.ndarray[Any, Any],
    joint_indices: np.ndarray[Any, Any],
    joint_weights: np.ndarray[Any, Any],
    joint_matrices: np.ndarray[Any, Any],
    bind: np.ndarray[Any, Any],
) -> np.ndarray[Any, Any] | None:
    """Linear-blend-skinned normals (pure numpy).

    normals : (n, 3) as authored; interpolation and indices as authored.
    face_vertex_indices : (c,) the mesh's corners' points.
    joint_indices, joint_weights : (n_points, k) influences per point.
    joint_matrices : (j, 3, 3) skinning transforms' linear parts (row vectors).
    bind : (3, 3) the geomBindTransform's linear part.

    Each point's blended matrix A = bind @ Σ w_i J_i maps rows p -> p A; a normal maps by
    the inverse transpose, n -> n (A⁻¹)ᵀ, renormalized. faceVarying normals use their
    corner's point, vertex/varying their point; uniform and constant normals, and indexed
    normals, are skinned only when one matrix serves every point (rigid skinning); else None.
    """
    blended = bind @ np.einsum("pk,pkij->pij", joint_weights, joint_matrices[joint_indices])
    with np.errstate(all="ignore"):
        inv_t = np.transpose(np.linalg.pinv(blended), (0, 2, 1))
    values = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    n_points = blended.shape[0]
    if interpolation in ("vertex", "varying") and indices is None and values.shape[0] == n_points:
        per = inv_t
    elif (
        interpolation == "faceVarying"
        and indices is None
        and (values.shape[0] == face_vertex_indices.shape[0])
    ):
        fvi = np.asarray(face_vertex_indices, dtype=np.int64)
        if fvi.size and (int(fvi.min()) < 0 or int(fvi.max()) >= n_points):
            return None
        per = inv_t[fvi]
    elif n_points and np.allclose(blended, blended[:1], rtol=SKIN_RIGID_RTOL, atol=SKIN_RIGID_ATOL):
        per = np.broadcast_to(inv_t[:1], (values.shape[0], 3, 3))
    else:
        return None
    out = np.einsum("ni,nij->nj", values, per)
    made = unit_rows(out)
    out = np.where(made.ok[:, None], made.unit, out)  # no direction (zero, not finite): kept
    dtype = np.asarray(normals).dtype
    skinned: np.ndarray[Any, Any] = out.astype(dtype if dtype.kind == "f" else np.float32)
    return skinned


def skinned_times(stage: Usd.Stage) -> dict[str, set[float]]:
    """Skinned mesh path -> the time samples of its skeleton's animation (joint transforms
    and blend shape weights), for the meshes UsdSkel binds to an animated skeleton."""
    out: dict[str, set[float]] = {}
    for _, cache, bindings in _skel_bindings(stage):
        for binding in bindings or ():  # None: the base read says why it stays unposed
            query = cache.GetSkelQuery(binding.GetSkeleton())
            anim = query.GetAnimQuery() if query else None
            if not anim:
                continue
            times = {float(t) for t in anim.GetJointTransformTimeSamples()}
            times |= {float(t) for t in anim.GetBlendShapeWeightTimeSamples()}
            if times:
                for target in binding.GetSkinningTargets():
                    out.setdefault(str(target.GetPrim().GetPath()), set()).update(times)
    return out
