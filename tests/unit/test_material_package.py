"""The materials package: its small value helpers, and its layering (each module imports
only the modules its map puts above it, so the arrows point one way)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

import usdlight.scene.materials as materials
from usdlight.scene.materials.values import (
    as_pair,
    as_rgba,
    as_vec,
    clamp,
    fit,
    vec_mean,
    vec_text,
)

PACKAGE = Path(materials.__file__).parent
LAYERS = ("values", "schema", "records", "texcoords", "evaluate", "surfaces", "binding")
"""The package docstring's order: a module may import only modules listed before it."""


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (True, (1.0,)),
        (False, (0.0,)),
        (2, (2.0,)),
        (0.5, (0.5,)),
        ((1, 2.5, 3), (1.0, 2.5, 3.0)),
        ((), None),
        ((1.0, True), None),  # a bool inside a tuple is not a number here
        ("0.5", None),
        (None, None),
    ],
)
def test_as_vec_reads_numbers_only(value: object, expected: tuple[float, ...] | None) -> None:
    assert as_vec(value) == expected


@pytest.mark.parametrize(
    ("vec", "width", "expected"),
    [
        ((0.5,), 3, (0.5, 0.5, 0.5)),  # a scalar is repeated
        ((1.0, 2.0, 3.0, 4.0), 3, (1.0, 2.0, 3.0)),  # longer: cut
        ((1.0, 2.0, 3.0), 4, (1.0, 2.0, 3.0, 1.0)),  # colour3 -> colour4: alpha 1
        ((1.0, 2.0), 2, (1.0, 2.0)),
    ],
)
def test_fit_adapts_like_materialx_convert(
    vec: tuple[float, ...], width: int, expected: tuple[float, ...]
) -> None:
    assert fit(vec, width) == expected


def test_pair_rgba_mean_text_clamp() -> None:
    assert as_pair((3.0,)) == (3.0, 3.0)
    assert as_rgba((0.1, 0.2, 0.3)) == (0.1, 0.2, 0.3, 1.0)
    assert vec_mean((0.0, 0.5, 1.0)) == 0.5
    assert vec_text((0.5,)) == "0.5"
    assert vec_text((1.0, 0.5, math.nan)) == "(1, 0.5, nan)"
    assert clamp(-1.0, 0.0, 1.0) == 0.0
    assert clamp(2.0, 0.0, 1.0) == 1.0
    assert clamp(0.25, 0.0, 1.0) == 0.25


def _package_imports(module: str) -> set[str]:
    tree = ast.parse((PACKAGE / f"{module}.py").read_text(encoding="utf-8"))
    prefix = "usdlight.scene.materials."
    return {
        node.module.removeprefix(prefix)
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(prefix)
    }


def test_modules_import_only_the_layers_above_them() -> None:
    on_disk = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert on_disk == set(LAYERS), "a new module needs its place in LAYERS and the docstring"
    for i, module in enumerate(LAYERS):
        assert _package_imports(module) <= set(LAYERS[:i]), module


def test_package_reexports_what_it_lists() -> None:
    for name in materials.__all__:
        assert hasattr(materials, name), name
    doc = materials.__doc__ or ""
    for module in LAYERS:
        assert f"`{module}`" in doc, f"the package map does not name {module}"


def test_normalized_material_is_its_terms_plus_provenance() -> None:
    terms = materials.PhongTerms(
        ka=(0.1, 0.2, 0.3),
        kd=(0.1, 0.2, 0.3),
        ks=(0.04, 0.04, 0.04),
        p=25.0,
        p_blinn=100.0,
        emission=(0.0, 0.0, 1.0),
        opacity=0.5,
    )
    m = materials.NormalizedMaterial.from_terms(
        terms, "/M", "UsdPreviewSurface", approximations=("a",), shader="/M/S"
    )
    assert isinstance(m, materials.PhongTerms)
    assert (m.ka, m.kd, m.ks, m.p, m.p_blinn, m.emission, m.opacity) == (
        terms.ka,
        terms.kd,
        terms.ks,
        terms.p,
        terms.p_blinn,
        terms.emission,
        terms.opacity,
    )
    assert (m.path, m.source, m.approximations, m.shader) == (
        "/M",
        "UsdPreviewSurface",
        ("a",),
        "/M/S",
    )
    # the serialized entry keeps its order: path and source first, then the terms
    assert list(m.to_dict())[:9] == [
        "path", "source", "ka", "kd", "ks", "p", "p_blinn", "emission", "opacity",
    ]  # fmt: skip
    with pytest.raises(TypeError):
        materials.NormalizedMaterial.from_terms(terms, "/M", "fallback", no_such_field=1)


def test_the_fallback_grey_is_written_once() -> None:
    grey = (materials.DEFAULT_DIFFUSE,) * 3
    assert materials.DEFAULT_DIFFUSE == 0.18  # UsdPreviewSurface's diffuseColor fallback
    assert materials.PREVIEW_FALLBACKS["diffuseColor"] == grey
    assert materials.PreviewInputs().diffuse_color == grey
    # every PreviewInputs default is the schema's fallback of the same input
    defaults = materials.PreviewInputs()
    for field, name in (
        ("emissive_color", "emissiveColor"),
        ("specular_color", "specularColor"),
        ("metallic", "metallic"),
        ("roughness", "roughness"),
        ("clearcoat", "clearcoat"),
        ("opacity", "opacity"),
        ("opacity_threshold", "opacityThreshold"),
        ("opacity_mode", "opacityMode"),
        ("ior", "ior"),
        ("occlusion", "occlusion"),
    ):
        assert getattr(defaults, field) == materials.PREVIEW_FALLBACKS[name], field
    assert defaults.use_specular_workflow is False
