"""What every extractor needs while it reads one stage at one time code (`Context`: the
time, what to read, the transform cache), the traversal they share, and the one-line
reason a failing USD call leaves in a record."""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdLux, UsdShade

from usdlight.scene.extract.values import to_matrix
from usdlight.scene.model import READ_ALL, READ_EMITTER, Diagnostic, Reads, ShaderNode
from usdlight.stage import layer_label, time_code, trapped_diagnostics
from usdlight.wording import one_line

if TYPE_CHECKING:
    from usdlight.scene.extract.skinning import Skinning


class Context:
    """What every extractor needs: the time, what to read, a transform cache, the stage's
    folder."""

    def __init__(
        self,
        stage: Usd.Stage,
        time: float | None,
        stage_dir: Path | None,
        reads: Reads = READ_ALL,
        emitters: frozenset[str] = frozenset(),
    ) -> None:
        self.stage = stage
        self.time = time_code(time)
        self.xforms = UsdGeom.XformCache(self.time)
        self.stage_dir = stage_dir
        self.reads = reads
        self.emitters = emitters
        """Paths of the meshes GeometryLights emit from (read whole when lights are read)."""
        self.skinning: Skinning | None = None
        """Set by `scene_from_stage`: skinned meshes are posed."""
        self.bound: dict[Sdf.Path, tuple[UsdShade.Material, Usd.Relationship]] = {}
        """Prim path -> what `ComputeBoundMaterial` (purpose preview) gives it, for the prims
        `scene_from_stage` resolved in one `ComputeBoundMaterials` call (`prefetch_bindings`);
        a prim not in it is resolved alone."""
        self.subset_parents: frozenset[Sdf.Path] | None = None
        """The paths of the prims that have a GeomSubset child, when the traversal has
        listed them (`scene_from_stage`); None: not known, ask USD per mesh."""
        self.diagnostics: list[Diagnostic] = []
        """What USD said while resolving the bindings (`prefetch_bindings`), sorted."""
        self.nodes: dict[str, ShaderNode] = {}
        """Shading nodes read at this time code by path (`materials.material_from_prim`)."""
        self.node_types: dict[str, tuple[bool, bool]] = {}
        """Type name -> (a Material, a Shader), for the shading nodes (`materials._node`)."""
        self._emitter_reads = reads.lights and bool(reads.lacks(READ_EMITTER))
        self._labels: dict[str, str | None] = {}
        self._ancestry: dict[Sdf.Path, Inherited] = {}
        self._authored: tuple[Sdf.Path, Authored] | None = None
        self._sampled: bool | None = None

    def mesh_reads(self, prim: Usd.Prim) -> Reads:
        """What is read of the mesh `prim`: `reads`, and when lights are read and a light
        emits from it (MeshLightAPI on it, or a GeometryLight's target: `emitters`), its
        points and topology too (`READ_EMITTER`)."""
        reads = self.reads
        if not self._emitter_reads:
            return reads
        if str(prim.GetPath()) in self.emitters or prim.HasAPI(UsdLux.MeshLightAPI):
            return reads | READ_EMITTER
        return reads

    def prefetch_bindings(self, prims: list[Usd.Prim]) -> None:
        """Resolve the preview-purpose bindings of `prims` in one USD call (it shares its
        binding and collection caches between them) for `meshes.binding_of`."""
        if not prims:
            return
        with trapped_diagnostics() as found:  # posted from USD's worker threads, in any order
            materials, rels = UsdShade.MaterialBindingAPI.ComputeBoundMaterials(
                prims, UsdShade.Tokens.preview
            )
        self.diagnostics.extend(sorted(found, key=lambda d: (d.kind, d.message)))
        self.bound.update(
            (p.GetPath(), (m, r)) for p, m, r in zip(prims, materials, rels, strict=True)
        )

    def layer_of(self, prim: Usd.Prim, stack: list[Sdf.PrimSpec] | None = None) -> str | None:
        """The label (`stage.layer_label`) of the strongest layer with an opinion on `prim`
        (`stack`: its prim stack, when the caller has it)."""
        with contextlib.suppress(Exception):
            if stack is None:
                stack = prim.GetPrimStack()
            if stack:
                layer = stack[0].layer
                key = layer.identifier
                if key not in self._labels:  # one label per layer, not per prim
                    self._labels[key] = layer_label(layer, self.stage_dir)
                return self._labels[key]
        return None

    def world(self, prim: Usd.Prim) -> np.ndarray[Any, Any]:
        return to_matrix(self.xforms.GetLocalToWorldTransform(prim))

    def visible(self, prim: Usd.Prim) -> bool:
        img = UsdGeom.Imageable(prim)
        if not img:
            return True
        return bool(img.ComputeVisibility(self.time) != UsdGeom.Tokens.invisible)

    @property
    def sampled(self) -> bool:
        """Whether some layer of the stage holds a time sample. When none does, a prim no
        value clip applies to has the same array and token values at every time code (a
        spline, the one other kind of varying value, holds a scalar float), and they are
        read at USD's default time, which USD resolves fastest."""
        if self._sampled is None:
            self._sampled = any(layer.ListAllTimeSamples() for layer in self.stage.GetUsedLayers())
        return self._sampled

    def authored(self, prim: Usd.Prim, path: Sdf.Path, clipped: bool) -> Authored:
        """`prim`'s `Authored` (`path` its path, `clipped` whether its ancestors author value
        clips), kept for the last prim asked: the mesh being read, whose reader and
        poser both ask."""
        last = self._authored
        if last is None or last[0] != path:
            last = self._authored = (path, Authored(prim, clipped))
        return last[1]

    def inherited(self, prim: Usd.Prim, path: Sdf.Path | None = None) -> Inherited:
        """What `prim` inherits from its parent (`Inherited`), computed by USD once per
        parent and shared by its children (sibling meshes share every ancestor). `path`:
        the prim's path, when the caller has it."""
        found = self._ancestry.get((prim.GetPath() if path is None else path).GetParentPath())
        if found is not None:
            return found
        chain = []  # the parent and its ancestors not met yet, nearest first
        p = prim.GetParent()
        while p and p.GetPath() not in self._ancestry:
            chain.append(p)
            p = p.GetParent()
        # Each from its parent's, top down (USD's own rules, one step each: a walk to the
        # root per ancestor would be quadratic in the depth).
        above = self._ancestry[p.GetPath()] if p else _ROOT
        for p in reversed(chain):
            img = UsdGeom.Imageable(p)
            purpose = above.purpose
            if img:  # only an Imageable prim has a visibility and a purpose of its own
                invisible = above.invisible or (
                    img.GetVisibilityAttr().Get(self.time) == UsdGeom.Tokens.invisible
                )
                with contextlib.suppress(Exception):
                    purpose = img.ComputePurposeInfo(above.purpose)
            else:
                invisible = above.invisible
                if not above.purpose.isInheritable:
                    purpose = _NOT_INHERITED
            found = above = Inherited(
                clipped=above.clipped or bool(p.HasAuthoredMetadata("clips")),
                invisible=bool(invisible),
                purpose=purpose,
            )
            self._ancestry[p.GetPath()] = found
        assert found is not None  # the loop ran: the parent was not met yet
        return found


class Authored:
    """`name in Authored(prim, clipped)`: whether `prim` may have a value for the property
    `name` other than its schema fallback: it has an opinion on the stage (it is one of
    the prim's authored property names), or value clips apply to the prim (`clipped`: they
    give values without an opinion, so then every name may). Also the prim stack."""

    __slots__ = ("_names", "clipped", "stack")

    def __init__(self, prim: Usd.Prim, clipped: bool) -> None:
        self.stack: list[Sdf.PrimSpec] = prim.GetPrimStack()
        """The prim's specs, strongest first."""
        self.clipped = clipped or any(spec.HasInfo("clips") for spec in self.stack)
        """Whether value clips apply to the prim (its own or an ancestor's `clips`)."""
        self._names = frozenset(() if self.clipped else prim.GetAuthoredPropertyNames())

    def __contains__(self, name: str) -> bool:
        return self.clipped or name in self._names

    def any_primvar(self) -> bool:
        """Whether some `primvars:` property may have a value."""
        return self.clipped or any(n.startswith("primvars:") for n in self._names)


@dataclass(frozen=True, slots=True)
class Inherited:
    """What a prim's record inherits from its parent prim (`Context.inherited`)."""

    clipped: bool
    """Whether the parent or an ancestor authors value clips (`clips` metadata): a clip
    gives values to attributes without a spec on the stage, so a child's authored property
    names do not say which attributes have values."""
    invisible: bool
    """The parent's computed visibility is `invisible` (so every child's is)."""
    purpose: Any
    """The parent's computed `UsdGeom.Imageable.PurposeInfo` (what a child without a
    purpose of its own takes when `isInheritable`)."""


_NOT_INHERITED = UsdGeom.Imageable.PurposeInfo()
"""A purpose no child inherits (an empty one)."""
_ROOT = Inherited(clipped=False, invisible=False, purpose=_NOT_INHERITED)
"""What the pseudo-root hands its children."""


PREDICATE = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
"""The prims extraction visits: USD's default predicate (active, loaded, defined, not
abstract), through instance proxies."""


def stage_prims(stage: Usd.Stage) -> Iterable[Usd.Prim]:
    """Every prim of `stage` extraction visits (`PREDICATE`), in traversal order."""
    prims: Iterable[Usd.Prim] = stage.Traverse(PREDICATE)
    return prims


def failure_reason(exc: BaseException) -> str:
    """What a USD call that raised (a Tf.ErrorException from malformed data) said, on one
    line of at most 160 characters, for a record that says why it is unposed or undrawn."""
    return one_line(str(exc))[:160] or type(exc).__name__
