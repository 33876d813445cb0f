"""USD4xx: the errors of OpenUSD's own validators (`UsdValidation`), one code per validator.

`usdlight.usd_checks` runs, at extraction time, every validator usd-core registers (found
through the registry's metadata, so a validator a new usd-core adds runs too), except
usdlight's own (`usdlight:*`, `usdlightValidators:*`), those in `COVERED` below, and those
in `usd_checks.SKIPPED` (too slow on large meshes). Each validation error becomes one
`UsdValidationRecord` on the Scene and, here, one finding of the validator's code:
`data.validator` names the validator, `data.error` the error's name, `data.sites` every
site; the location is the error's most specific site; the severity is UsdValidation's
(Error -> error, Warn -> warning, Info -> info), then the `[tool.usdlight.severity]` override.

Codes are stable: `CODES` maps each validator name to its code, numbered in the sorted order
of the names usd-core 26.11 registers; a validator added later gets the next free code
appended (never a renumbering). A validator not in the table yet is reported as USD499
`usd-validator`, its name in `data.validator`.

Validators whose check a usdlight rule already makes, and that therefore have no code
(their errors are dropped, so nothing is reported twice):

| validator | covered by |
|---|---|
| `usdValidation:CompositionErrorTest` | STG002 composition-error |
| `usdGeomValidators:StageMetadataChecker` (upAxis, metersPerUnit) | STG003 |
| `usdValidation:StageMetadataChecker` (defaultPrim) | STG003 (`required` option) |
| `usdShadeValidators:MaterialBindingApiAppliedValidator` | MAT209 material-binding-api-missing |
| `usdShadeValidators:NormalMapTextureValidator` | MAT207 material-normal-map-not-raw |
| `usdShadeValidators:SubsetMaterialBindFamilyName` | MAT211 material-subset-not-bindable |
| `usdUtilsValidators:MissingReferenceValidator` | STG002 (layers), MAT203 / LUX102 (textures) |

And single errors of validators that otherwise have a code (`COVERED_ERRORS`):

| validator: error | covered by |
|---|---|
| `usdShadeValidators:MaterialBindingCollectionValidator`: `InvalidResourcePath` | MAT208 |
| `usdShadeValidators:ShaderSdrCompliance`: `MissingShaderIdInRegistry` | MAT202 |
| `usdShadeValidators:ShaderSdrCompliance`: `MissingSourceTypeInRegistry` | MAT202 |
| `usdValidation:AttributeTypeMismatch` on `normals` / `primvars:normals` | GEO311 |
| `usdShadeValidators:ShaderSdrCompliance` on a token `inputs:varname` | none: not a defect |
| `usdShadeValidators:MaterialBindingCollectionValidator`: an unbinding | none: not a defect |

A primvar reader's `varname` authored as a token (the type before USD 21.11, which made it
a string) is still read by UsdImaging, so by every Hydra renderer: usdlight does not report
it (`LEGACY_TOKEN_VARNAME`), though `usdchecker` does. A direct binding without targets
(`rel material:binding = None`, what `UnbindDirectBinding` authors to clear an inherited
binding) is not reported either (`usdlight.usd_checks.UNBINDING`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from usdlight.findings import Finding, Severity
from usdlight.rules.base import RuleContext, rule
from usdlight.scene.model import Scene, UsdValidationRecord

COVERED: Mapping[str, str] = {
    "usdShadeValidators:MaterialBindingApiAppliedValidator": "MAT209",
    "usdShadeValidators:NormalMapTextureValidator": "MAT207",
    "usdShadeValidators:SubsetMaterialBindFamilyName": "MAT211",
    "usdGeomValidators:StageMetadataChecker": "STG003",
    "usdUtilsValidators:MissingReferenceValidator": "STG002",
    "usdValidation:CompositionErrorTest": "STG002",
    "usdValidation:StageMetadataChecker": "STG003",
}
"""OpenUSD validators a usdlight rule already covers (validator -> that rule): not run."""

COVERED_ERRORS: Mapping[tuple[str, str], str] = {
    ("usdShadeValidators:MaterialBindingCollectionValidator", "InvalidResourcePath"): "MAT208",
    ("usdShadeValidators:ShaderSdrCompliance", "MissingShaderIdInRegistry"): "MAT202",
    ("usdShadeValidators:ShaderSdrCompliance", "MissingSourceTypeInRegistry"): "MAT202",
}
"""(validator, error name) -> the usdlight rule that reports the same defect: dropped."""

COVERED_TYPE_MISMATCH: Mapping[str, str] = {"normals": "GEO311", "primvars:normals": "GEO311"}
"""Properties whose `usdValidation:AttributeTypeMismatch` error a usdlight rule reports."""

_TYPE_MISMATCH = "usdValidation:AttributeTypeMismatch"

LEGACY_TOKEN_VARNAME = ("usdShadeValidators:ShaderSdrCompliance", "inputs:varname", "'token'")
"""(validator, property, authored type in the message) of an error that is not reported: a
primvar reader's `varname` authored as a token. USD 21.11 made it a string, and UsdImaging
(so Hydra and the renderers built on it) still reads a token varname (it is converted), so
every pre-21.11 asset would get an error for an input every renderer reads correctly."""

EXCLUDED_PREFIXES = ("usdlight:", "usdlightValidators:")
"""usdlight's own rules as UsdValidation validators: they are usdlight's findings already."""

CATCH_ALL = "USD499"
"""The code of an OpenUSD validator that `CODES` does not list yet."""


@dataclass(frozen=True, slots=True)
class _Entry:
    code: str
    validator: str
    name: str
    summary: str
    why: str
    example: str
    fix: str


_M = "a `Material`"
_ENTRIES = (
    _Entry(
        "USD401",
        "usdGeomValidators:EncapsulationChecker",
        "usd-nested-gprim",
        "A gprim or boundable prim (a mesh, a sphere light) has a gprim ancestor.",
        "Gprims are leaves: a prim under a Mesh is not drawn, transformed or bounded the "
        "way its author expects, and renderers disagree about it (a light under a mesh "
        "is lit by some, dropped by others).",
        'def Mesh "Ground" { def SphereLight "Bulb" {} }',
        "Move the child next to the gprim, under a common Xform.",
    ),
    _Entry(
        "USD402",
        "usdGeomValidators:SubsetFamilies",
        "usd-subset-family-invalid",
        "The GeomSubsets of one family break the family's type (overlapping a partition).",
        "A `partition` or `nonOverlapping` family whose subsets overlap or miss faces "
        "makes per-face bindings ambiguous: renderers pick different materials.",
        'family "materialBind" typed "partition" whose two subsets both list face 0',
        "Make the subsets' indices disjoint (and complete, for a partition).",
    ),
    _Entry(
        "USD403",
        "usdGeomValidators:SubsetParentIsImageable",
        "usd-subset-parent-not-imageable",
        "A GeomSubset is not a direct child of an imageable prim.",
        "Subsets apply to their parent's faces: under a Scope or another subset they "
        "apply to nothing and their bindings are lost.",
        'def Scope "Parts" { def GeomSubset "Left" {} }',
        "Move the GeomSubset directly under the Mesh whose faces it indexes.",
    ),
    _Entry(
        "USD404",
        "usdLuxValidators:EncapsulationRulesValidator",
        "usd-light-in-connectable",
        "A light or light filter is inside a connectable container (a Material, NodeGraph).",
        "Materials are networks, not scene graph: a light inside one is not part of the "
        "lit scene in every renderer, and shading connections cannot cross into it.",
        'def Material "Mat" { def RectLight "Panel" {} }',
        "Move the light out of the Material, next to the geometry it lights.",
    ),
    _Entry(
        "USD405",
        "usdMediaValidators:AuthorshipInputsPaired",
        "usd-authorship-inputs-unpaired",
        "An authorship record's inputs do not hold (name, value) pairs.",
        "Tools that read the authorship record misread every pair after the broken one.",
        "an authorship record whose `inputs` has an odd number of entries",
        "Author the inputs as complete (name, value) pairs.",
    ),
    _Entry(
        "USD406",
        "usdMediaValidators:ShadowedOrDuplicateAuthorship",
        "usd-authorship-shadowed",
        "An authorship record is shadowed by a stronger one or duplicated.",
        "The composed prim cannot report that record: provenance is lost.",
        "two layers authoring the same authorship application",
        "Remove the duplicate, or author the record once in the strongest layer.",
    ),
    _Entry(
        "USD407",
        "usdPhysicsValidators:ArticulationChecker",
        "usd-physics-articulation-invalid",
        "A PhysicsArticulationRootAPI is applied where physics cannot use it.",
        "Simulators reject or ignore the articulation; the asset behaves differently per tool.",
        "an ArticulationRootAPI under a static (non-rigid-body) hierarchy",
        "Apply the API to the articulation's root rigid body or an ancestor Xform.",
    ),
    _Entry(
        "USD408",
        "usdPhysicsValidators:ColliderChecker",
        "usd-physics-collider-invalid",
        "A PhysicsCollisionAPI is applied to a prim whose shape physics cannot use.",
        "The collider is skipped or wrongly sized in simulation (scaled spheres, capsules).",
        "a CollisionAPI on a Sphere with a non-uniform scale",
        "Use a shape physics supports at that transform, or a mesh approximation.",
    ),
    _Entry(
        "USD409",
        "usdPhysicsValidators:PhysicsJointChecker",
        "usd-physics-joint-invalid",
        "A PhysicsJoint's bodies are missing, invalid or the same body.",
        "The joint is dropped by the simulator: parts that should be held together fall.",
        "a joint whose `physics:body0` targets a prim that does not exist",
        "Target two existing, distinct bodies.",
    ),
    _Entry(
        "USD410",
        "usdPhysicsValidators:RigidBodyChecker",
        "usd-physics-rigid-body-invalid",
        "A PhysicsRigidBodyAPI is applied where a rigid body cannot be.",
        "Nested or instanced rigid bodies are rejected or simulated unpredictably.",
        "a RigidBodyAPI on a prim inside another rigid body",
        "Apply the API to one prim per body, outside instances and other bodies.",
    ),
    _Entry(
        "USD411",
        "usdShadeValidators:EncapsulationMaterialValidator",
        "usd-material-encapsulation",
        "A prim inside a Material is not a Shader or NodeGraph (an imageable, a light).",
        f"Only shading nodes belong in {_M}: geometry or lights inside one are not part of "
        "the scene in every renderer.",
        'def Material "Mat" { def RectLight "Panel" {} }',
        "Move the prim out of the Material.",
    ),
    _Entry(
        "USD412",
        "usdShadeValidators:EncapsulationRulesValidator",
        "usd-shade-encapsulation",
        "A connectable shading prim is nested inside a prim that is not a container.",
        "Connections across the container boundary are invalid: the network does not "
        "evaluate the same way in every renderer.",
        'def Shader "A" { def Shader "B" {} }',
        "Put shaders directly under their Material or NodeGraph.",
    ),
    _Entry(
        "USD413",
        "usdShadeValidators:MaterialBindingCollectionValidator",
        "usd-binding-collection-invalid",
        "A collection-based material binding names no collection or no material.",
        "The binding applies to nothing: the prims render with another material.",
        "a `material:binding:collection:X` relationship with one target",
        "Target exactly a collection and a material.",
    ),
    _Entry(
        "USD414",
        "usdShadeValidators:MaterialBindingRelationships",
        "usd-binding-not-relationship",
        "A property in the `material:binding` namespace is an attribute, not a relationship.",
        "Renderers read bindings as relationships: the material is never bound.",
        "asset material:binding = @mat.usda@",
        "Author `rel material:binding = </Mat>`.",
    ),
    _Entry(
        "USD415",
        "usdShadeValidators:ShaderSdrCompliance",
        "usd-shader-input-wrong-type",
        "A shader input is authored with a type its shader definition (Sdr) does not give.",
        "When the value type differs (a color3f for a float), renderers that read the input "
        "with the definition's type ignore the value and use the default, while usdlight "
        "reads it as authored (a colour's mean for a float), so its model may differ from "
        "the render. When only the role differs (a float3 for a color3f, which Blender's "
        "exporter writes), the value is read but colour handling may differ.",
        'def Shader "PS" { uniform token info:id = "UsdPreviewSurface" '
        "color3f inputs:roughness = (0.5, 0.5, 0.5) }",
        "Author the input with the definition's type (`float inputs:roughness = 0.5`); "
        "until then usdlight's material model uses the value as authored, renderers may not.",
    ),
    _Entry(
        "USD416",
        "usdShadeValidators:SubsetsMaterialBindFamily",
        "usd-subset-bind-family-type",
        "The `materialBind` GeomSubset family is not typed `nonOverlapping` or `partition`.",
        "With an unrestricted family a face may get two materials; renderers pick one each.",
        'uniform token subsetFamily:materialBind:familyType = "unrestricted"',
        'Author `familyType = "nonOverlapping"` (or "partition") on the mesh.',
    ),
    _Entry(
        "USD417",
        "usdSkelValidators:SkelBindingApiAppliedValidator",
        "usd-skel-binding-api-missing",
        "A prim has `skel:` binding properties but no SkelBindingAPI applied.",
        "UsdSkel ignores bindings without the API: the mesh is not skinned.",
        'a Mesh with `rel skel:skeleton` and no `prepend apiSchemas = ["SkelBindingAPI"]`',
        "Apply SkelBindingAPI to the prim.",
    ),
    _Entry(
        "USD418",
        "usdSkelValidators:SkelBindingApiValidator",
        "usd-skel-binding-outside-root",
        "A prim with SkelBindingAPI is neither a SkelRoot nor under one.",
        "Skinning is only computed under a SkelRoot: the mesh stays in its bind pose.",
        'def Xform "Rig" { def Mesh "Body" (prepend apiSchemas = ["SkelBindingAPI"]) {} }',
        "Make the rig's top prim a SkelRoot.",
    ),
    _Entry(
        "USD419",
        "usdUtilsValidators:FileExtensionValidator",
        "usd-file-extension-invalid",
        "A file inside a usdz package has an extension usdz does not allow.",
        "Viewers (ARKit, web) refuse the package or drop the file.",
        "a `.tga` texture inside a `.usdz`",
        "Convert the file to an allowed format (`.png`, `.jpg`, `.exr`, ...).",
    ),
    _Entry(
        "USD420",
        "usdUtilsValidators:PackageEncapsulationValidator",
        "usd-package-not-encapsulated",
        "A usdz package refers to a file outside the package.",
        "The package is not self-contained: copied elsewhere, it loses those files.",
        "a `.usdz` whose layer references `@../textures/wood.png@`",
        "Put the file inside the package (e.g. with `usdzip --arkitAsset`).",
    ),
    _Entry(
        "USD421",
        "usdUtilsValidators:RootPackageValidator",
        "usd-root-package-invalid",
        "A file in the root usdz package is compressed or not 64-byte aligned.",
        "usdz readers map files in place: compressed or misaligned files cannot be read.",
        "a `.usdz` written with a generic zip tool",
        "Write the package with `usdzip` (or `UsdUtils.CreateNewUsdzPackage`).",
    ),
    _Entry(
        "USD422",
        "usdUtilsValidators:UsdzPackageValidator",
        "usd-usdz-package-invalid",
        "A file in a usdz package the stage uses is compressed or not 64-byte aligned.",
        "usdz readers map files in place: compressed or misaligned files cannot be read.",
        "a referenced `.usdz` written with a generic zip tool",
        "Write the package with `usdzip` (or `UsdUtils.CreateNewUsdzPackage`).",
    ),
    _Entry(
        "USD423",
        "usdValidation:AttributeTypeMismatch",
        "usd-attribute-wrong-type",
        "An attribute is authored with a type its schema does not give it.",
        "Readers that ask for the schema's type (Hydra, renderers) get nothing and use the "
        "fallback. usdlight's light and material normalizers read the value as authored "
        "(a double `inputs:exposure` counts), so its model may differ from the render.",
        'def DistantLight "Sun" { double inputs:exposure = 1 }',
        "Author the attribute with the schema's type (`float inputs:exposure = 1`); until "
        "then usdlight's light and material model uses the value as authored, renderers may not.",
    ),
)

CODES: Mapping[str, str] = {e.validator: e.code for e in _ENTRIES}
"""Validator name -> its USD4xx code (sorted by name; a code never changes meaning)."""


def _doc(e: _Entry) -> str:
    return (
        f"{e.summary}\n\n## What it does\nReports each error of OpenUSD's own validator "
        f"`{e.validator}` (shipped with usd-core's UsdValidation), at the error's site, "
        "with UsdValidation's severity. `data.validator` names the validator and "
        f"`data.error` the error.\n\n## Why it matters\n{e.why}\n\n## Example\n"
        f"```usda\n{e.example}\n```\n\n## Fix\n{e.fix}\n"
    )


_SEVERITIES = {"error": Severity.ERROR, "warning": Severity.WARNING, "info": Severity.INFO}


def _finding(record: UsdValidationRecord, ctx: RuleContext, fix: str | None = None) -> Finding:
    data: dict[str, object] = {
        "validator": record.validator,
        "error": record.error_name,
        "sites": list(record.sites),
    }
    return ctx.finding(
        record.location(),
        record.message,
        data=data,
        fix=fix,
        severity=_SEVERITIES.get(record.severity, Severity.ERROR),
    )


def _validator_rule(e: _Entry) -> None:
    def check(scene: Scene, ctx: RuleContext) -> Iterator[Finding]:
        for record in scene.usd_validation:
            if record.validator == e.validator and code_for(record) is not None:
                yield _finding(record, ctx, e.fix)

    check.__doc__ = _doc(e)
    check.__name__ = check.__qualname__ = e.name.replace("-", "_")
    rule(code=e.code, name=e.name, target=Scene, severity="error")(check)


for _e in _ENTRIES:
    _validator_rule(_e)


@rule(code=CATCH_ALL, name="usd-validator", target=Scene, severity="error")
def usd_validator(scene: Scene, ctx: RuleContext) -> Iterator[Finding]:
    """An error of an OpenUSD validator that has no USD4xx code of its own yet.

    ## What it does
    Reports each error of a validator usd-core registers that is not in the code table
    (one a newer usd-core added), with `data.validator` naming it, at the error's site and
    with UsdValidation's severity.

    ## Why it matters
    New validators run as soon as usd-core ships them; until the table gives them a code,
    select or ignore them together with this code.

    ## Example
    ```usda
    (an error of a validator `usdFooValidators:BarChecker` added by a later usd-core)
    ```

    ## Fix
    Read the validator's message; `usdchecker --validator NAME` explains it too.
    """
    for record in scene.usd_validation:
        if code_for(record) == CATCH_ALL:
            yield _finding(record, ctx)


def covered_by(record: UsdValidationRecord) -> str | None:
    """The usdlight rule that already reports `record`'s defect, or None."""
    if record.validator in COVERED:
        return COVERED[record.validator]
    if (record.validator, record.error_name) in COVERED_ERRORS:
        return COVERED_ERRORS[(record.validator, record.error_name)]
    validator, prop, authored = LEGACY_TOKEN_VARNAME
    if record.validator == validator and record.property == prop and authored in record.message:
        return "none: a legacy token varname every renderer reads"
    if record.validator == _TYPE_MISMATCH and record.property is not None:
        return COVERED_TYPE_MISMATCH.get(record.property)
    return None


def code_for(record: UsdValidationRecord) -> str | None:
    """The USD4xx code `record` is reported under; None when a usdlight rule covers it (or
    the validator is usdlight's own)."""
    if record.validator.startswith(EXCLUDED_PREFIXES) or covered_by(record) is not None:
        return None
    return CODES.get(record.validator, CATCH_ALL)


__all__ = [
    "CATCH_ALL",
    "CODES",
    "COVERED",
    "COVERED_ERRORS",
    "EXCLUDED_PREFIXES",
    "code_for",
    "covered_by",
]
