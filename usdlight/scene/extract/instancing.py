"""Geometry drawn more than once: PointInstancers (their prototypes placed at every
instance, nested instancers expanded up to `MAX_INSTANCER_DEPTH`) and native instances (the
instance proxies of one prototype prim that share their bindings and visibility). Each
becomes one record with every world matrix it is drawn at (`instance_matrices`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from pxr import Usd, UsdGeom

from usdlight.scene.extract.context import PREDICATE, Context
from usdlight.scene.extract.meshes import binding_of
from usdlight.scene.extract.shapes import drawable, geometry_record, undrawn_record
from usdlight.scene.extract.values import int_values, numeric_array, placed_box, to_matrix
from usdlight.scene.model import MAX_INSTANCER_DEPTH, BindingRecord, MeshRecord, UndrawnGeometry


def under_instancer(prim: Usd.Prim, instancers: set[str]) -> bool:
    """Whether an ancestor of `prim` is one of the PointInstancers seen so far."""
    return bool(instancers) and any(
        str(a) in instancers for a in prim.GetPath().GetParentPath().GetAncestorsRange()
    )


class Instances:
    """Placements collected for the prims drawn through PointInstancers."""

    def __init__(self) -> None:
        self.placements: dict[str, list[np.ndarray[Any, Any]]] = {}
        self.prims: dict[str, Usd.Prim] = {}
        self.source: dict[str, str] = {}
        self.undrawn: list[UndrawnGeometry] = []

    def add(self, prim: Usd.Prim, matrices: np.ndarray[Any, Any], source: str) -> None:
        key = str(prim.GetPath())
        self.placements.setdefault(key, []).append(matrices)
        self.prims[key] = prim
        self.source.setdefault(key, source)


def _instancer_problem(pi: UsdGeom.PointInstancer, t: Usd.TimeCode, n_protos: int) -> str | None:
    """What makes a PointInstancer's arrays unusable at `t`, or None."""
    indices = int_values(pi.GetProtoIndicesAttr().Get(t))
    positions = numeric_array(pi.GetPositionsAttr().Get(t), 3)
    n = int(indices.shape[0])
    if n == 0:
        return None  # an empty instancer draws nothing, and nothing is wrong with it
    if positions is None or positions.shape[0] != n:
        have = 0 if positions is None else positions.shape[0]
        return f"{have} positions for {n} protoIndices"
    for name, attr in (
        ("orientations", pi.GetOrientationsAttr()),
        ("orientationsf", pi.GetOrientationsfAttr()),
        ("scales", pi.GetScalesAttr()),
    ):
        if attr and attr.HasAuthoredValue():
            value = attr.Get(t)
            count = len(value) if value is not None else 0
            if count != n:
                return f"{count} {name} for {n} protoIndices"
    if n and (int(indices.min()) < 0 or int(indices.max()) >= n_protos):
        bad = int(np.count_nonzero((indices < 0) | (indices >= n_protos)))
        return (f"{bad} of {n} protoIndices are outside [0, {n_protos}) "
                f"(the instancer has {n_protos} prototype{'s' * (n_protos != 1)})")  # fmt: skip
    return None


def expand_instancer(
    prim: Usd.Prim,
    to_world: np.ndarray[Any, Any],
    ctx: Context,
    out: Instances,
    source: str,
    depth: int,
) -> None:
    """Place every mesh and gprim of `prim`'s prototypes at each of its instances.

    `to_world` is (k, 4, 4): the instancer's local space to world for each of the k places
    the instancer itself is drawn at (one, unless nested in another instancer's prototype).
    An instance's world matrix is prim-to-prototype-root (without the root's own transform,
    which UsdGeom's instance transform includes) @ instance transform @ to_world.
    """
    pi = UsdGeom.PointInstancer(prim)
    t = ctx.time
    if depth > MAX_INSTANCER_DEPTH:
        out.undrawn.append(undrawn_record(prim, ctx, f"nested more than {MAX_INSTANCER_DEPTH} "
                                               "instancers deep: not expanded"))  # fmt: skip
        return
    protos = [ctx.stage.GetPrimAtPath(p) for p in pi.GetPrototypesRel().GetForwardedTargets()]
    missing = [i for i, p in enumerate(protos) if not p]
    if missing:
        out.undrawn.append(undrawn_record(prim, ctx, f"prototype {missing[0]} of {len(protos)} is "
                                               "not a prim of the stage"))  # fmt: skip
        return
    problem = _instancer_problem(pi, t, len(protos))
    if problem is not None:
        out.undrawn.append(undrawn_record(prim, ctx, problem))
        return
    indices = int_values(pi.GetProtoIndicesAttr().Get(t)).astype(np.int64)
    if indices.size == 0:
        return
    mask = np.asarray(pi.ComputeMaskAtTime(t), dtype=bool)
    if mask.size:
        indices = indices[mask]
    xforms = pi.ComputeInstanceTransformsAtTime(t, t)
    rows = np.asarray(xforms, dtype=np.float64).reshape(-1, 4, 4)
    if rows.shape[0] != indices.shape[0]:
        out.undrawn.append(undrawn_record(prim, ctx, "UsdGeom could not compute its instance "
                                               "transforms"))  # fmt: skip
        return
    for p, root in enumerate(protos):
        chosen = rows[indices == p]
        # (m instances) x (k places of the instancer): instance @ to_world
        placed = np.einsum("mij,kjl->mkil", chosen, to_world).reshape(-1, 4, 4)
        it = iter(Usd.PrimRange(root, PREDICATE))
        for sub in it:
            kind = drawable(sub)
            if kind is None:
                continue
            rel = to_matrix(ctx.xforms.ComputeRelativeTransform(sub, root)[0])
            here = np.einsum("ij,mjl->mil", rel, placed)
            if kind == "instancer":
                it.PruneChildren()
                expand_instancer(sub, here, ctx, out, source, depth + 1)
            elif kind == "undrawn":
                out.undrawn.append(undrawn_record(sub, ctx))
            else:
                out.add(sub, here, source)


def placed_at(
    record: MeshRecord, matrices: np.ndarray[Any, Any], source: str | None, *, move: bool = True
) -> MeshRecord:
    """`record` drawn at every world matrix of `matrices` ((k, 4, 4)), from `source`, with
    its world bounds over all of them; `move`: `world_matrix` becomes the first (when there
    is one)."""
    local = record.authored_extent if record.authored_extent is not None else record.schema_extent
    world = matrices[0] if move and matrices.shape[0] else record.world_matrix
    return dataclasses.replace(
        record,
        world_matrix=world,
        instance_matrices=np.ascontiguousarray(matrices),
        instance_source=source,
        world_bounds=placed_box(local, matrices),
    )


def instanced_records(out: Instances, ctx: Context) -> list[MeshRecord | UndrawnGeometry]:
    """One record per prim drawn through instancers, with every world matrix it is drawn at
    (an instancer whose instances are all hidden leaves its prototypes checked, drawn 0 times)."""
    records: list[MeshRecord | UndrawnGeometry] = []
    for key in sorted(out.placements):
        record = geometry_record(out.prims[key], ctx)
        if isinstance(record, MeshRecord):
            matrices = np.concatenate(out.placements[key]).reshape(-1, 4, 4)
            record = placed_at(record, matrices, out.source[key])
        records.append(record)
    return records


def drawn_once_each(meshes: list[MeshRecord]) -> list[MeshRecord]:
    """One record per path: a PointInstancer's prototype defined outside the instancer is
    drawn at its own place too, and that place joins the instanced record's matrices (a
    hidden prototype adds none) so the mesh is still checked once."""
    by_path: dict[str, list[MeshRecord]] = {}
    for m in meshes:
        by_path.setdefault(m.path, []).append(m)
    out: list[MeshRecord] = []
    for group in by_path.values():
        instanced = [m for m in group if m.instance_source is not None]
        if len(group) == 1 or not instanced:
            out.extend(group)
            continue
        base = instanced[0]
        own = [m.world_matrix for m in group if m.instance_source is None and m.visible]
        matrices = np.concatenate([base.placements, np.asarray(own).reshape(-1, 4, 4)])
        out.append(placed_at(base, matrices, base.instance_source))
    return out


def native_key(prim: Usd.Prim, ctx: Context) -> tuple[Any, ...]:
    """What instance proxies of one prototype prim must share to be checked and drawn as one
    record: the prototype prim, the bindings (of the prim and its subsets), visibility."""

    def key(b: BindingRecord | None) -> tuple[Any, ...] | None:
        return (b.material, b.target, b.purpose, b.via, b.api_applied) if b else None

    subsets = tuple(
        (str(s.GetPath().name), key(binding_of(s.GetPrim())))
        for s in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(prim))
    )
    return (str(prim.GetPrimInPrototype().GetPath()), key(binding_of(prim)), subsets,
            ctx.visible(prim))  # fmt: skip


def native_records(
    groups: dict[tuple[Any, ...], list[Usd.Prim]], ctx: Context
) -> list[MeshRecord | UndrawnGeometry]:
    """One record per group of instance proxies, at the first proxy's path in sorted order,
    with every proxy's world matrix (in that order)."""
    records: list[MeshRecord | UndrawnGeometry] = []
    for members in groups.values():
        members = sorted(members, key=lambda p: str(p.GetPath()))
        record = geometry_record(members[0], ctx)
        if isinstance(record, MeshRecord):
            matrices = np.stack([ctx.world(p) for p in members])
            # the record was read at the first proxy: its world matrix is that one's already
            # (or, posed, the skeleton's)
            record = placed_at(record, matrices, "native", move=False)
        records.append(record)
    return records
