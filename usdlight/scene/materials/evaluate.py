"""The shader-network evaluator: a material's inputs followed down to plain values.

`Evaluator` follows one Material's connections, NodeGraphs and interface inputs down to
constants, texture means (UDIM tiles weighted by the UV area the bound meshes put on each)
and primvar means, evaluates the small MaterialX math nodes on the way, and range-checks
each surface input against `schema.RANGES`. It collects what it skipped or approximated
(`notes`), the out-of-range inputs (`problems`), the textures it read (`textures`), the
dangling connections and, per texture node, the per-pixel `TextureLookup`. The translators
(`surfaces`) ask it for a surface's inputs by name.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from usdlight.scene.materials.records import (
    InputProblem,
    MaterialEnv,
    TextureSample,
    TextureUse,
)
from usdlight.scene.materials.schema import EXCLUSIVE_LOW, PASS_THROUGH, RANGES
from usdlight.scene.materials.texcoords import missing_tiles, placed, udim_tile_areas
from usdlight.scene.materials.values import (
    RGB,
    Vec,
    as_pair,
    as_rgba,
    as_vec,
    clamp,
    fit,
    vec_text,
)
from usdlight.scene.model import AssetValue, Connection, RawMaterial, ShaderInput, ShaderNode
from usdlight.scene.mtlx import UDIM_TOKEN
from usdlight.scene.texture_map import TextureLookup

_IGNORED_INPUTS = ("normal", "displacement")
"""Surface inputs the model does not use (it shades with the mesh normals)."""
MAX_DEPTH = 64
"""Connection chains longer than this are cut (a cycle guard; real networks are < 10 deep)."""

_TYPE_WIDTHS = {
    "float": 1, "integer": 1, "int": 1, "boolean": 1, "bool": 1,
    "color3": 3, "color4": 4, "vector2": 2, "vector3": 3, "vector4": 4,
    "float2": 2, "float3": 3, "float4": 4, "normal": 3, "point": 3, "vector": 3,
}  # fmt: skip
_SWIZZLE = {"r": 0, "g": 1, "b": 2, "a": 3, "x": 0, "y": 1, "z": 2, "w": 3}
_WRAPS: Mapping[str, str] = {
    "periodic": "repeat",
    "repeat": "repeat",
    "mirror": "mirror",
    "clamp": "clamp",
    "constant": "black",
    "black": "black",
    "useMetadata": "useMetadata",
}
"""UsdUVTexture wrap tokens and MaterialX address modes -> TextureLookup's wrap tokens."""


def _output_width(shader_id: str) -> int | None:
    """The output width a MaterialX / UsdPrimvarReader id names (its last type token)."""
    width = None
    for token in re.split(r"_", shader_id):
        stripped = re.sub(r"(FA|I)$", "", token) if token not in _TYPE_WIDTHS else token
        if stripped in _TYPE_WIDTHS:
            width = _TYPE_WIDTHS[stripped]
    return width


@dataclass
class Evaluator:
    """Evaluates one material network's inputs to plain values, collecting what it skipped."""

    raw: RawMaterial
    env: MaterialEnv
    notes: list[str] = field(default_factory=list)
    problems: list[InputProblem] = field(default_factory=list)
    textures: dict[str, TextureUse] = field(default_factory=dict)
    dangling: list[str] = field(default_factory=list)
    feeding: str = ""
    varying: bool = False
    """Whether the value being evaluated comes from a texture or primvar (not a constant)."""
    overrides: Mapping[str, Vec] = field(default_factory=dict)
    """Texture node path -> the RGBA output to use instead of reading it (how a term's
    dependence on one texture is measured: see `surfaces._term_textures`)."""
    lookups: dict[str, TextureLookup] = field(default_factory=dict)
    """Every texture node read, as a per-pixel lookup (texture coordinates, transform, wrap)."""

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    # values ---------------------------------------------------------------------------

    def node(self, path: str) -> ShaderNode | None:
        node = self.raw.nodes.get(path)
        if node is None and path not in self.dangling:
            self.dangling.append(path)
        return node

    def authored(self, inp: ShaderInput) -> Any:
        """An authored input value, colours converted into the rendering space."""
        value = inp.value
        vec = as_vec(value)
        if vec is not None and inp.type_name.startswith("color") and len(vec) >= 3:
            space = inp.color_space or "lin_rec709_scene"
            if all(math.isfinite(v) for v in vec[:3]):
                rgb = self.env.to_rendering((vec[0], vec[1], vec[2]), space)
                return rgb + vec[3:]
        return value

    def input_value(self, node: ShaderNode, name: str, depth: int = 0) -> Any:
        """The value of `node`'s input `name`: connected source, else authored, else None."""
        inp = node.inputs.get(name)
        if inp is None:
            return None
        for conn in inp.connections[:1]:
            value = self.connection_value(conn, depth + 1)
            if value is not None:
                return value
            return self.authored(inp) if inp.value is not None else None
        return self.authored(inp) if inp.value is not None else None

    def connection_value(self, conn: Connection, depth: int) -> Any:
        if depth > MAX_DEPTH:
            self.note(f"connection chain at {conn.source} is too deep (a cycle?): cut")
            return None
        src = self.node(conn.source)
        if src is None:
            return None
        if conn.kind == "input":  # an interface input of a NodeGraph or the Material
            return self.input_value(src, conn.name, depth)
        if src.kind != "Shader":  # a NodeGraph (or Material) output: follow it inside
            for inner in src.outputs.get(conn.name, ())[:1]:
                return self.connection_value(inner, depth + 1)
            return None
        return self.shader_output(src, conn.name, depth)

    def number(self, node: ShaderNode, name: str, default: Vec, depth: int) -> Vec:
        vec = as_vec(self.input_value(node, name, depth))
        return fit(vec, len(default)) if vec is not None else default

    # shader nodes ---------------------------------------------------------------------

    def shader_output(self, node: ShaderNode, output: str, depth: int) -> Any:
        sid = node.shader_id or ""
        if sid == "UsdUVTexture":
            return self.uv_texture(node, output, depth)
        if sid.startswith(("UsdPrimvarReader_", "ND_UsdPrimvarReader_")):
            return self.primvar_reader(node, "varname", "fallback", _output_width(sid) or 1, depth)
        if sid in ("UsdTransform2d", "ND_UsdTransform2d_vector2"):
            return self.input_value(node, "in", depth)
        if sid.startswith("ND_UsdUVTexture"):  # MaterialX's UsdUVTexture, _23 included
            return self.uv_texture(node, output, depth, mtlx=True)
        if sid in PASS_THROUGH:
            through, default = PASS_THROUGH[sid]
            value = self.input_value(node, through, depth)
            return value if value is not None else self.input_value(node, default, depth)
        if sid.startswith("ND_"):
            return self.mtlx_node(node, sid, depth, output)
        self.note(
            f"{self.feeding or 'an input'} is connected to {sid or 'an untyped shader'} "
            f"({node.path}), which usdlight does not evaluate: its fallback is used"
        )
        return None

    def primvar_reader(
        self, node: ShaderNode, name_input: str, fallback_input: str, width: int, depth: int
    ) -> Vec | None:
        """A primvar reader node (UsdPrimvarReader, MaterialX geompropvalue): the primvar its
        `name_input` names, read as its mean, else its `fallback_input`."""
        name = self.input_value(node, name_input, depth)
        fallback = as_vec(self.input_value(node, fallback_input, depth))
        return self.primvar(str(name) if name else "", fallback, width)

    def primvar(self, name: str, fallback: Vec | None, width: int) -> Vec | None:
        pv = self.env.primvar(name) if name else None
        if pv is not None and pv.count > 0 and pv.mean:
            self.varying = True
            self.note(
                f"{self.feeding}: primvar {name!r} read as its mean over {pv.count} "
                "element(s) of the bound meshes"
            )
            return fit(pv.mean, width)
        self.note(f"{self.feeding}: primvar {name!r} not found on the bound meshes: fallback used")
        return fit(fallback, width) if fallback is not None else (0.0,) * width

    def texture(
        self,
        node: ShaderNode,
        asset: Any,
        space: str,
        fallback: Vec,
        scale: Vec,
        bias: Vec,
        lookup: TextureLookup | None = None,
    ) -> Vec:
        """A texture's mean RGBA (scale and bias applied to texels) or its fallback."""
        override = self.overrides.get(node.path)
        if override is not None:
            self.varying = True
            return override
        feeds = (self.feeding,) if self.feeding else ()
        previous = self.textures.get(node.path)
        if previous is not None:
            self.textures[node.path] = _add_feed(previous, self.feeding)
            if previous.status == "read" and previous.mean is not None:
                self.varying = True
                return previous.mean
            return fallback
        authored = asset.authored if isinstance(asset, AssetValue) else None
        resolved = asset.resolved if isinstance(asset, AssetValue) else None
        use = TextureUse(
            node=node.path,
            feeds=feeds,
            authored=authored,
            resolved=resolved,
            source_color_space=space,
            status="no-file",
            mean=fallback,
        )
        if not authored:
            self.note(f"{self.feeding}: texture {node.path} has no file: fallback used")
        elif resolved is None:
            udim = UDIM_TOKEN in authored
            error = "no tile of the <UDIM> pattern exists" if udim else "does not resolve"
            use = replace(use, status="unresolved", error=error)
        else:
            tiles = asset.tiles if isinstance(asset, AssetValue) else ()
            corners: list[tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]] = []
            if tiles:
                primvar = (lookup.primvar if lookup is not None else None) or "st"
                place = lookup or TextureLookup(node.path, "")
                corners = [(placed(uv, place), n) for uv, n in self.env.texcoords(primvar)]
                use = replace(
                    use,
                    tiles=tuple(t for t, _ in tiles),
                    missing_tiles=missing_tiles(tiles, [uv for uv, _ in corners]),
                )
            weights = udim_tile_areas(corners) if tiles else {}
            sample = self._sample(resolved, tiles, space, weights)
            if isinstance(sample, str):
                use = replace(use, status="unreadable", error=sample)
            else:
                alpha = sample.mean_alpha if sample.mean_alpha is not None else 1.0
                rgba = (*sample.mean_rgb, alpha)
                mean = tuple(v * s + b for v, s, b in zip(rgba, scale, bias, strict=True))
                use = replace(
                    use,
                    status="read",
                    color_space=sample.color_space,
                    mean=mean,
                    size=(sample.width, sample.height),
                )
                self.varying = True
                if lookup is not None:
                    self.lookups[node.path] = replace(
                        lookup, file=resolved, tiles=dict(tiles), fallback=as_rgba(fallback)
                    )
                if tiles and self.feeding not in _IGNORED_INPUTS:
                    used = [t for t, _ in tiles if weights.get(t, 0.0) > 0.0]
                    how = (
                        f"the {len(used)} tile(s) the bound meshes use, each weighted by the UV "
                        "area of the faces on it (a face counts for the tile of its UV centroid)"
                        if used
                        else f"its {len(tiles)} tiles, each weighted equally (tile-count "
                        "weighting: no texture coordinates on the bound meshes reach a tile)"
                    )
                    self.note(
                        f"{self.feeding}: UDIM texture @{authored}@ read as the mean of {how}"
                    )
                elif self.feeding not in _IGNORED_INPUTS:
                    self.note(
                        f"{self.feeding}: texture @{authored}@ ({sample.width}x{sample.height}) "
                        "read as its mean"
                    )
        self.textures[node.path] = use
        return use.mean if use.mean is not None else fallback

    def _sample(
        self,
        resolved: str,
        tiles: tuple[tuple[int, str], ...],
        space: str,
        areas: Mapping[int, float],
    ) -> TextureSample | str:
        """One file's sample, or a UDIM texture's tile means weighted by the UV area the
        bound meshes put on each tile (`areas`; every tile equally when none is used)."""
        if not tiles:
            return self.env.read_texture(resolved, space)
        samples: list[TextureSample] = []
        weights: list[float] = []
        use_areas = any(areas.get(t, 0.0) > 0.0 for t, _ in tiles)
        for tile, path in tiles:
            one = self.env.read_texture(path, space)
            if isinstance(one, str):
                return f"UDIM tile {tile}: {one}"
            samples.append(one)
            weights.append(areas.get(tile, 0.0) if use_areas else 1.0)
        n = sum(weights)
        rgb: RGB = tuple(
            sum(x.mean_rgb[i] * w for x, w in zip(samples, weights, strict=True)) / n
            for i in range(3)
        )  # type: ignore[assignment]
        alphas = [x.mean_alpha for x in samples]
        alpha = (
            None
            if all(a is None for a in alphas)
            else sum((1.0 if a is None else a) * w for a, w in zip(alphas, weights, strict=True))
            / n
        )
        first = samples[0]
        return TextureSample(rgb, alpha, first.width, first.height, first.format,
                             first.color_space)  # fmt: skip

    def uv_texture(
        self, node: ShaderNode, output: str, depth: int, mtlx: bool = False
    ) -> Vec | None:
        asset = self.input_value(node, "file", depth)
        if mtlx:  # MaterialX has no sourceColorSpace: the file input's colour space
            file_input = node.inputs.get("file")
            space: Any = (file_input.color_space if file_input else None) or "raw"
        else:
            space = self.input_value(node, "sourceColorSpace", depth) or "auto"
        fallback = self.number(node, "fallback", (0.0, 0.0, 0.0, 1.0), depth)
        scale = self.number(node, "scale", (1.0, 1.0, 1.0, 1.0), depth)
        bias = self.number(node, "bias", (0.0, 0.0, 0.0, 0.0), depth)
        lookup = self.lookup(node, "st", str(space), scale, bias, depth)
        wrap_s = self.input_value(node, "wrapS", depth)
        wrap_t = self.input_value(node, "wrapT", depth)
        lookup = replace(
            lookup,
            wrap_s=_WRAPS.get(str(wrap_s), str(wrap_s)) if wrap_s else lookup.wrap_s,
            wrap_t=_WRAPS.get(str(wrap_t), str(wrap_t)) if wrap_t else lookup.wrap_t,
        )
        rgba = self.texture(node, asset, str(space), fallback, scale, bias, lookup)
        if output == "rgb":
            return rgba[:3]
        if output in _SWIZZLE and output in "rgba":
            return (rgba[_SWIZZLE[output]],)
        return rgba

    def mtlx_node(self, node: ShaderNode, sid: str, depth: int, output: str = "out") -> Vec | None:
        width = _output_width(sid) or 3
        kind = sid.split("_")[1] if "_" in sid else ""
        gltf = sid.startswith(("ND_gltf_image_", "ND_gltf_normalmap_", "ND_gltf_colorimage"))
        if kind in ("image", "tiledimage") or gltf:
            return self.mtlx_image(node, sid, width, depth, gltf, output)
        if kind == "geompropvalue":
            return self.primvar_reader(node, "geomprop", "default", width, depth)
        if kind in ("constant", "dot"):
            vec = as_vec(self.input_value(node, "value" if kind == "constant" else "in", depth))
            return fit(vec, width) if vec is not None else None
        if kind == "convert":
            vec = as_vec(self.input_value(node, "in", depth))
            return fit(vec, width) if vec is not None else None
        if kind == "swizzle":
            vec = as_vec(self.input_value(node, "in", depth))
            channels = str(self.input_value(node, "channels", depth) or "")
            if vec is None:
                return None
            out = [
                vec[_SWIZZLE[c]] if c in _SWIZZLE and _SWIZZLE[c] < len(vec) else float(c == "1")
                for c in channels
            ]
            return fit(tuple(out) or vec, width)
        if kind in ("multiply", "add", "subtract", "divide", "mix"):
            return self.mtlx_math(node, kind, width, depth)
        self.note(
            f"{self.feeding or 'an input'} is connected to {sid} ({node.path}), which "
            "usdlight does not evaluate: its fallback is used"
        )
        return None

    def mtlx_image(
        self, node: ShaderNode, sid: str, width: int, depth: int, gltf: bool, output: str
    ) -> Vec | None:
        """MaterialX image, tiledimage and glTF images (`gltf_image`: texel · factor;
        `gltf_colorimage`: texel · color · geomcolor, alpha on `outa`)."""
        asset = self.input_value(node, "file", depth)
        file_input = node.inputs.get("file")
        space = (file_input.color_space if file_input else None) or "raw"
        colorimage = sid == "ND_gltf_colorimage"
        if colorimage:
            width = 4
            color = self.number(node, "color", (1.0,) * 4, depth)
            geom = self.number(node, "geomcolor", (1.0,) * 4, depth)
            scale: Vec = tuple(a * b for a, b in zip(color, geom, strict=True))
        elif gltf and "factor" in node.inputs:
            scale = fit(self.number(node, "factor", (1.0,) * width, depth), 4)
        else:
            scale = (1.0,) * 4
        default = fit(self.number(node, "default", (0.0,) * width, depth), 4)
        if gltf:  # MaterialX's gltf_image graphs multiply the image node's result, default too
            default = tuple(d * k for d, k in zip(default, scale, strict=True))
        lookup = self.lookup(node, "texcoord", space, scale, (0.0,) * 4, depth)
        u_mode = self.input_value(node, "uaddressmode", depth)
        v_mode = self.input_value(node, "vaddressmode", depth)
        lookup = replace(
            lookup,
            wrap_s=_WRAPS.get(str(u_mode), "repeat") if u_mode else "repeat",
            wrap_t=_WRAPS.get(str(v_mode), "repeat") if v_mode else "repeat",
            output="rgb" if width >= 3 else "r",
        )
        if sid.startswith("ND_tiledimage_"):
            lookup = self.tiled(node, lookup, depth)
        rgba = self.texture(node, asset, space, default, scale, (0.0,) * 4, lookup)
        if colorimage:
            return (rgba[3],) if output == "outa" else rgba[:3]
        return fit(rgba, width) if width != 4 else rgba

    def tiled(self, node: ShaderNode, lookup: TextureLookup, depth: int) -> TextureLookup:
        """MaterialX tiledimage's placement after the reader's: st' = (st · uvtiling −
        uvoffset) / realworldimagesize · realworldtilesize (`NG_tiledimage_*`), folded into
        the lookup's scale and translation (exact unless a rotation precedes an unequal
        tiling, which a scale-then-rotate transform cannot hold: then said, and dropped)."""
        tiling = as_pair(self.number(node, "uvtiling", (1.0, 1.0), depth))
        offset = as_pair(self.number(node, "uvoffset", (0.0, 0.0), depth))
        image = as_pair(self.number(node, "realworldimagesize", (1.0, 1.0), depth))
        tile = as_pair(self.number(node, "realworldtilesize", (1.0, 1.0), depth))
        k = tuple(t * w / i if i != 0.0 else t for t, w, i in zip(tiling, tile, image, strict=True))
        shift = tuple(
            -o * w / i if i != 0.0 else -o for o, w, i in zip(offset, tile, image, strict=True)
        )
        if lookup.rotation_deg != 0.0 and k[0] != k[1]:
            self.note(f"{node.path}: unequal uvtiling after a rotation: previews ignore the tiling")
            return lookup
        return replace(
            lookup,
            scale_st=(lookup.scale_st[0] * k[0], lookup.scale_st[1] * k[1]),
            translation_st=(
                lookup.translation_st[0] * k[0] + shift[0],
                lookup.translation_st[1] * k[1] + shift[1],
            ),
        )

    def lookup(
        self, node: ShaderNode, coord: str, space: str, scale: Vec, bias: Vec, depth: int
    ) -> TextureLookup:
        """The texture coordinates a texture node reads: the primvar reader (UsdPrimvarReader,
        MaterialX geompropvalue / texcoord) and a UsdTransform2d between them."""
        primvar: str | None = None
        scale_st, rotation, translation = (1.0, 1.0), 0.0, (0.0, 0.0)
        inp = node.inputs.get(coord)
        conn = inp.connections[0] if inp is not None and inp.connections else None
        for _ in range(MAX_DEPTH):
            if conn is None:
                break
            src = self.raw.nodes.get(conn.source)
            if src is None:
                break
            if conn.kind == "input" or src.kind != "Shader":
                nxt = src.inputs.get(conn.name) if conn.kind == "input" else None
                outs = nxt.connections if nxt is not None else src.outputs.get(conn.name, ())
                conn = outs[0] if outs else None
                continue
            sid = src.shader_id or ""
            if sid in ("UsdTransform2d", "ND_UsdTransform2d_vector2"):
                scale_st = as_pair(self.number(src, "scale", (1.0, 1.0), depth))
                rotation = self.number(src, "rotation", (0.0,), depth)[0]
                translation = as_pair(self.number(src, "translation", (0.0, 0.0), depth))
                nxt = src.inputs.get("in")
                conn = nxt.connections[0] if nxt is not None and nxt.connections else None
                continue
            if "PrimvarReader" in sid:
                name = self.input_value(src, "varname", depth)
                primvar = str(name) if isinstance(name, str) and name else None
            elif "geompropvalue" in sid:
                name = self.input_value(src, "geomprop", depth)
                primvar = str(name) if isinstance(name, str) and name else None
            elif sid.startswith("ND_texcoord_"):
                primvar = "st"
            break
        return TextureLookup(
            node=node.path,
            file="",
            primvar=primvar,
            scale_st=scale_st,
            rotation_deg=rotation,
            translation_st=translation,
            source_color_space=space,
            scale=as_rgba(scale),
            bias=as_rgba(bias),
        )

    def mtlx_math(self, node: ShaderNode, kind: str, width: int, depth: int) -> Vec | None:
        names = ("bg", "fg", "mix") if kind == "mix" else ("in1", "in2")
        defaults = {
            "mix": (0.0,),
            "in1": (0.0,),
            "in2": (1.0,) if kind in ("multiply", "divide") else (0.0,),
            "bg": (0.0,),
            "fg": (0.0,),
        }
        before = self.varying
        parts: list[Vec] = []
        varying = 0
        for name in names:
            self.varying = False
            vec = as_vec(self.input_value(node, name, depth))
            varying += self.varying
            parts.append(fit(vec if vec is not None else defaults[name], width))
        self.varying = before or varying > 0
        if varying > 1:
            self.note(
                f"{self.feeding}: {kind} of two varying values ({node.path}) taken as the "
                f"{kind} of their means"
            )
        a, b = parts[0], parts[1]
        if kind == "multiply":
            return tuple(x * y for x, y in zip(a, b, strict=True))
        if kind == "add":
            return tuple(x + y for x, y in zip(a, b, strict=True))
        if kind == "subtract":
            return tuple(x - y for x, y in zip(a, b, strict=True))
        if kind == "divide":
            return tuple(x / y if y != 0.0 else 0.0 for x, y in zip(a, b, strict=True))
        m = parts[2]
        return tuple(x * (1.0 - t) + y * t for x, y, t in zip(a, b, m, strict=True))

    # surface inputs -------------------------------------------------------------------

    def surface_input(
        self, node: ShaderNode, name: str, default: Any, family: str
    ) -> tuple[Any, bool]:
        """A surface input's value (range-checked for numbers) and whether it varies."""
        self.feeding, self.varying = name, False
        raw = self.input_value(node, name)
        varying = self.varying
        self.feeding = ""
        if isinstance(default, str):
            return (str(raw) if isinstance(raw, str) and raw else default), False
        vec = as_vec(raw)
        want = len(default) if isinstance(default, tuple) else 1
        fallback: Vec = default if isinstance(default, tuple) else (float(default),)
        if vec is None:
            return (default, varying)
        vec = fit(vec, want)
        rng = RANGES[family].get(name)
        # A constant is judged as authored, in its own colour space: a saturated ACEScg red
        # is a valid colour even though it is outside Rec.709 once converted.
        inp = node.inputs.get(name)
        as_authored = as_vec(inp.value) if inp and not inp.connections else None
        judged = fit(as_authored, want) if as_authored is not None else vec
        if not all(math.isfinite(v) for v in judged + vec):
            low, high = rng or (-math.inf, math.inf)
            self.problems.append(InputProblem(node.path, name, vec_text(judged), low, high,
                                              fallback, True))  # fmt: skip
            vec = fallback
        elif rng is not None:
            lo, hi = rng
            clamped = tuple(clamp(v, lo, hi) for v in vec)
            if _outside(name, judged, lo, hi):
                used = fallback if name in EXCLUSIVE_LOW else clamped
                self.problems.append(InputProblem(node.path, name, vec_text(judged), lo, hi, used))
                vec = used
            elif _outside(name, vec, lo, hi):
                self.note(f"{name} {vec_text(vec)} is outside the rendering gamut: clamped")
                vec = fallback if name in EXCLUSIVE_LOW else clamped
        return (vec if isinstance(default, tuple) else vec[0]), varying

    def connected(self, node: ShaderNode, name: str) -> bool:
        inp = node.inputs.get(name)
        return bool(inp and inp.connections)

    def ignored_input(self, node: ShaderNode, name: str, what: str) -> None:
        """A connected surface input the model does not use (a normal map, displacement): its
        network is still evaluated, so the textures it reads are recorded (MAT203, MAT207),
        and the omission is noted."""
        if not self.connected(node, name):
            return
        self.feeding = name
        self.input_value(node, name)
        self.feeding = ""
        self.note(f"{what} ignored: the model shades with the mesh normals")


def _outside(name: str, vec: Vec, lo: float, hi: float) -> bool:
    if name in EXCLUSIVE_LOW:
        return any(v <= lo or v > hi for v in vec)
    return any(v < lo or v > hi for v in vec)


def _add_feed(use: TextureUse, feeding: str) -> TextureUse:
    if not feeding or feeding in use.feeds:
        return use
    return replace(use, feeds=(*use.feeds, feeding))
