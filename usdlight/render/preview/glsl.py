"""The Phong preview's shader text: docs/model.md §5 and the texture sampler, in GLSL.

Route ``phong-shader`` replaces VTK's ``//VTK::Light::Impl`` with `fragment_lighting`: the
model with every guard of `usdlight.shading.model`, in float32, the lights read from a
uniform table (`light_table`, `STRIDE` floats per light). Given the scene's `ShadingNeeds`
(`shading.model.scene_needs`) it is generated with only the parts the scene uses: one loop
per light form present over exactly that form's rows, no lobe without a `k_s`, no row test
without light links; without them, the general shader (every form through one loop). A
textured material adds `textured_terms`: GLSL functions that repeat
`usdlight.shading.texturing.sample`'s arithmetic on `texelFetch`-ed float texels
(`glsl_sampler`, `glsl_term`) and a prologue that computes the fragment's `k_d`, `k_s`, `k_a`
and exponent from them. Pure text and numpy: the VTK objects that carry it are in
`usdlight.render.preview.vtk_objects`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from usdlight.render.preview.triangles import (
    KIND_DIRECTIONAL,
    DrawnLight,
    SpecularLobe,
    View,
    finite,
)
from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.materials import MAX_BLINN_EXPONENT, ROUGHNESS_FLOOR
from usdlight.scene.texture_map import TermTexture
from usdlight.shading.model import FORMS, ShadingNeeds, scene_needs
from usdlight.shading.scene import RenderMesh, RenderScene, ShadingMaterial
from usdlight.shading.texturing import (
    OUTPUT_CHANNELS,
    UDIM_COLUMNS,
    UDIM_FIRST,
    TextureAtlas,
    TextureCache,
    fallback_note,
    lookup_primvar,
    missing_texcoords_note,
    reduced_note,
    sample,
    texture_output,
)
from usdlight.tolerances import NORMAL_MIN_LENGTH

__all__ = [
    "STRIDE",
    "TexturedTerms",
    "fragment_lighting",
    "glsl_float",
    "glsl_sampler",
    "glsl_term",
    "glsl_vec",
    "light_table",
    "textured_terms",
]


def glsl_float(x: float) -> str:
    f32max = float(np.finfo(np.float32).max)
    x = 0.0 if math.isnan(x) else max(-f32max, min(f32max, x))
    text = f"{x:.9g}"
    if not any(ch in text for ch in ".e"):
        text += ".0"
    return text


def glsl_vec(values: Sequence[float] | FloatArray) -> str:
    return f"vec{len(values)}(" + ", ".join(glsl_float(float(v)) for v in values) + ")"


STRIDE: Final = 20
"""Floats per light in the ``ulL`` uniform table (see `light_table`)."""


def light_table(lights: Sequence[DrawnLight], view: View) -> FloatArray:
    """(n, STRIDE) float64, one row per light, as the fragment shader reads ``ulL``.

    Columns: 0-2 position − eye (eye-relative keeps float32 precise far from the origin),
    3 kind, 4-6 direction, 7 cos θ_max, 8-10 diffuse colour (c × diffuse_scale),
    11 d2_offset, 12-14 specular colour (c × specular_scale), 15 d2_min, 16 spot exponent,
    19 on (1; an actor's mesh outside the light's link gets 0). Clipped to float32."""
    table = np.zeros((len(lights), STRIDE))
    for row, lt in zip(table, lights, strict=True):
        colour = np.nan_to_num(np.asarray(lt.source.color, float), posinf=0.0, neginf=0.0)
        row[0:3] = lt.position - view.eye if lt.kind != KIND_DIRECTIONAL else 0.0
        row[3] = lt.kind
        row[4:7] = lt.direction
        row[7] = lt.cos_max
        row[8:11] = colour * finite(lt.source.diffuse_scale)
        row[11] = lt.d2_offset
        row[12:15] = colour * finite(lt.source.specular_scale)
        row[15] = lt.d2_min
        row[16] = lt.exponent
        row[19] = 1.0
    f32max = float(np.finfo(np.float32).max)
    out: FloatArray = np.clip(np.nan_to_num(table), -f32max, f32max)
    return out


_FS_LIGHTING = """
  vec3 ulCol = ulBase;
  float ulLen = length(ulNormal);
  if (ulLen >= @NMIN@)
  {
    vec3 n = ulNormal / ulLen;
    if (!gl_FrontFacing) { n = -n; }
@EYE@@LOOPS@  }
  gl_FragData[0] = vec4(ulCol, 1.0);
"""
"""The fragment's lighting: the base (emission + c_a k_a), then the lights' loops."""

_LOOP = """\
    for (int i = @FIRST@; i < @LAST@; ++i)
    {
      int b = @STRIDE@ * i;
@ON@@ARRIVAL@\
      float nl = min(dot(n, l), 1.0);
      if (!(nl > 0.0)) { continue; }
      ulCol += @NL@ * vec3(ulL[b + 8], ulL[b + 9], ulL[b + 10]) * ulKd;
@LOBE@\
    }
"""
"""One loop over the light table's rows FIRST..LAST (`light_table`'s columns)."""

_ON = "      if (!(ulL[b + 19] > 0.5)) { continue; }\n"
"""A row switched off: a light whose link leaves the actor's mesh out, a padding row."""

_DIRECTIONAL = """\
      vec3 l = -vec3(ulL[b + 4], ulL[b + 5], ulL[b + 6]);
"""

_POINT = """\
      vec3 tl = vec3(ulL[b], ulL[b + 1], ulL[b + 2]) - ulRel;
      float d2 = dot(tl, tl);
      float f = max(d2 + ulL[b + 11], ulL[b + 15]);
      if (!(d2 > 0.0) || !(f > 0.0)) { continue; }
      vec3 l = tl * inversesqrt(d2);
      float att = 1.0 / f;
"""

_CONE = """\
      vec3 axis = vec3(ulL[b + 4], ulL[b + 5], ulL[b + 6]);
      float cd = clamp(dot(-l, axis), -1.0, 1.0);
      if (cd <= ulL[b + 7]) { continue; }
      float ex = ulL[b + 16];
      if (ex > 0.0)
      {
        if (!(cd > 0.0)) { continue; }
        att *= pow(cd, ex);
      }
"""

_ANY_FORM = """\
      vec3 axis = vec3(ulL[b + 4], ulL[b + 5], ulL[b + 6]);
      vec3 l = -axis;
      float att = 1.0;
      float kind = ulL[b + 3];
      if (kind > 0.5)
      {
        vec3 tl = vec3(ulL[b], ulL[b + 1], ulL[b + 2]) - ulRel;
        float d2 = dot(tl, tl);
        float f = max(d2 + ulL[b + 11], ulL[b + 15]);
        if (!(d2 > 0.0) || !(f > 0.0)) { continue; }
        l = tl * inversesqrt(d2);
        att = 1.0 / f;
        if (kind > 1.5)
        {
          float cd = clamp(dot(-l, axis), -1.0, 1.0);
          if (cd <= ulL[b + 7]) { continue; }
          float ex = ulL[b + 16];
          if (ex > 0.0)
          {
            if (!(cd > 0.0)) { continue; }
            att *= pow(cd, ex);
          }
        }
      }
"""
"""The general arrival: every form through the row's kind (a directional light's `att` is 1)."""

_ARRIVALS: Final = {
    "directional": _DIRECTIONAL,
    "point": _POINT,
    "spot": _POINT + _CONE,
}
"""Each form's own arrival: no distance for a directional light, no cone for a point."""

_LOBE_PHONG = """\
      float sb = min(dot(2.0 * nl * n - l, e), 1.0);
      if (sb > 0.0)
      {
        ulCol += (@ATT@pow(sb, ulP)) * vec3(ulL[b + 12], ulL[b + 13], ulL[b + 14]) * ulKs;
      }
"""

_LOBE_BLINN = """\
      vec3 h = l + e;
      float hl = length(h);
      if (hl > 0.0)
      {
        float sb = min(dot(n, h) / hl, 1.0);
        if (sb > 0.0)
        {
          ulCol += (@ATT@pow(sb, ulP)) * vec3(ulL[b + 12], ulL[b + 13], ulL[b + 14]) * ulKs;
        }
      }
"""


def _light_loop(
    first: int, last: int, arrival: str, attenuated: bool, lobe: str | None, on: bool
) -> str:
    """The loop over rows `first`..`last` with `arrival`'s arithmetic, the lobe (None: none)
    and the on/off test of column 19 when `on`."""
    att = "att * " if attenuated else ""
    return (
        _LOOP.replace("@FIRST@", str(first))
        .replace("@LAST@", str(last))
        .replace("@STRIDE@", str(STRIDE))
        .replace("@ON@", _ON if on else "")
        .replace("@ARRIVAL@", arrival)
        .replace("@NL@", f"({att}nl)")
        .replace("@LOBE@", "" if lobe is None else lobe.replace("@ATT@", att))
    )


def fragment_lighting(
    count: int, view: View, lobe: SpecularLobe, needs: ShadingNeeds | None = None
) -> tuple[str, str]:
    """(declarations, body): the code replacing //VTK::Light::Impl, docs/model.md §5 per fragment.

    Inputs: the ``ulRel`` (position − eye) and ``ulNormal`` varyings; the uniforms ``ulBase``
    (emission + c_a k_a), ``ulKd``, ``ulKs`` (energy factor included), ``ulP`` and the light
    table ``ulL[count * STRIDE]`` (`light_table`). The lights are uniforms, not constants:
    llvmpipe compiles a loop over a uniform array once, whatever the count, while constant
    arrays (and VTK's own shader, unrolled per light) take far longer, growing with the count.

    `needs` (`shading.model.scene_needs` of the scene drawn) specialises the shader to what
    the scene uses: without a lobe it has no eye vector and no `pow`; without light links no
    on/off test per row; and when the `count` rows are all its lights (one pass), one loop per
    form present over that form's rows (`drawable_lights` orders them by form), each with
    only its form's arithmetic (a directional light: no distance, no attenuation; a point:
    no cone). Drawn in passes (more lights than one pass holds), one loop over the `count`
    rows, through the kind of each row unless a single form is present. None: the general
    shader (one loop, every form through the row's kind, the lobe and the on/off test)."""
    if count == 0:  # emission and ambient only
        return "", "\n  gl_FragData[0] = vec4(ulBase, 1.0);\n"
    eye = "UL_BACK" if view.orthographic else "normalize(-ulRel)"
    lobe_code = _LOBE_BLINN if lobe == "blinn" else _LOBE_PHONG
    if needs is None or needs.by_form is None:
        loops = _light_loop(0, count, _ANY_FORM, True, lobe_code, True)
        specular = True
    else:
        specular = needs.specular
        lobe_part = lobe_code if specular else None
        if needs.light_count == count:
            loops, first = "", 0
            for form, n_form in zip(FORMS, needs.by_form, strict=True):
                if n_form:
                    attenuated = form != "directional"
                    arrival = _ARRIVALS[form]
                    loops += _light_loop(
                        first, first + n_form, arrival, attenuated, lobe_part, needs.linked
                    )
                first += n_form
        elif len(needs.forms) == 1:
            form = needs.forms[0]
            arrival = _ARRIVALS[form]
            loops = _light_loop(0, count, arrival, form != "directional", lobe_part, True)
        else:
            loops = _light_loop(0, count, _ANY_FORM, True, lobe_part, True)
    body = (
        _FS_LIGHTING.replace("@NMIN@", glsl_float(NORMAL_MIN_LENGTH))
        .replace("@EYE@", f"    vec3 e = {eye};\n" if specular else "")
        .replace("@LOOPS@", loops)
    )
    return f"const vec3 UL_BACK = {glsl_vec(view.back)};\n", body


@dataclass(frozen=True, slots=True)
class TexturedTerms:
    """What a textured material's shader actor needs (see `textured_terms`)."""

    functions: str
    """GLSL sampler functions (after VTK's sampler declarations at ``//VTK::TMap::Dec``)."""
    prologue: str
    """GLSL statements defining ``ulBase``, ``ulKd``, ``ulKs``, ``ulP`` for the fragment."""
    uvs: list[tuple[str, FloatArray]]
    """Vertex attribute name -> (t, 3, 2) texture coordinates at the triangles' corners."""
    textures: list[tuple[str, TextureAtlas]]
    """Sampler name -> texels."""


_GLSL_WRAP = {
    "repeat": "  float {v} = {i} - {n} * floor({i} / {n});\n"
    "  if ({v} >= {n}) {{ {v} -= {n}; }} if ({v} < 0.0) {{ {v} += {n}; }}\n",
    "mirror": "  float {v} = {i} - 2.0 * {n} * floor({i} / (2.0 * {n}));\n"
    "  if ({v} >= 2.0 * {n}) {{ {v} -= 2.0 * {n}; }} if ({v} < 0.0) {{ {v} += 2.0 * {n}; }}\n"
    "  if ({v} >= {n}) {{ {v} = 2.0 * {n} - 1.0 - {v}; }}\n",
    "clamp": "  float {v} = clamp({i}, 0.0, {n} - 1.0);\n",
    "black": "  if ({i} < 0.0 || {i} >= {n}) {{ return vec4(0.0); }}\n  float {v} = {i};\n",
}
"""GLSL of `texturing._wrap_index` per mode: texel index {i} of an axis of {n} texels ->
{v} (float arithmetic is exact on these integers; the two fix-ups absorb a division that
rounds across an integer)."""


def glsl_sampler(k: int, term: TermTexture, atlas: TextureAtlas) -> str:
    """``vec4 ulSample<k>(vec2 st)``: `texturing.sample` in GLSL (same transform, tile
    choice, wrap, bilinear weights, scale and bias) on sampler ``ulTex<k>``."""
    lookup = term.lookup
    theta = math.radians(lookup.rotation_deg)
    cr, sr = math.cos(theta), math.sin(theta)
    fallback = glsl_vec(lookup.fallback)
    scale, bias = glsl_vec(lookup.scale), glsl_vec(lookup.bias)
    flip = "1.0 - t" if lookup.flip_t else "t"
    texel = (
        f"vec4 ulTexel{k}(float i, float j, vec2 o, float w, float h)\n{{\n"
        + _GLSL_WRAP[atlas.wrap_s].format(v="ii", i="i", n="w")
        + _GLSL_WRAP[atlas.wrap_t].format(v="jj", i="j", n="h")
        + f"  return texelFetch(ulTex{k}, ivec2(int(o.x + ii), int(o.y + jj)), 0);\n}}\n"
    )
    bilerp = (
        f"vec4 ulBilerp{k}(float s, float t, vec2 o, float w, float h)\n{{\n"
        f"  float x = s * w - 0.5;\n  float y = ({flip}) * h - 0.5;\n"
        "  float x0 = floor(x);\n  float y0 = floor(y);\n"
        "  float fx = x - x0;\n  float fy = y - y0;\n"
        f"  return (1.0 - fx) * (1.0 - fy) * ulTexel{k}(x0, y0, o, w, h)\n"
        f"    + fx * (1.0 - fy) * ulTexel{k}(x0 + 1.0, y0, o, w, h)\n"
        f"    + (1.0 - fx) * fy * ulTexel{k}(x0, y0 + 1.0, o, w, h)\n"
        f"    + fx * fy * ulTexel{k}(x0 + 1.0, y0 + 1.0, o, w, h);\n}}\n"
    )
    head = (
        f"vec4 ulSample{k}(vec2 st)\n{{\n"
        f"  float u = st.x * {glsl_float(lookup.scale_st[0])};\n"
        f"  float v = st.y * {glsl_float(lookup.scale_st[1])};\n"
        f"  vec2 c = vec2({glsl_float(cr)} * u - {glsl_float(sr)} * v + "
        f"{glsl_float(lookup.translation_st[0])}, {glsl_float(sr)} * u + "
        f"{glsl_float(cr)} * v + {glsl_float(lookup.translation_st[1])});\n"
        f"  if (any(isnan(c)) || any(isinf(c))) {{ return {fallback}; }}\n"
    )
    if not atlas.udim:
        tile = atlas.tiles[0]
        body = (
            f"  return ulBilerp{k}(c.x, c.y, {glsl_vec((tile.col0, tile.row0))}, "
            f"{glsl_float(tile.width)}, "
            f"{glsl_float(tile.height)}) * {scale} + {bias};\n}}\n"
        )
    else:
        body = (
            "  float fu = floor(c.x);\n  float fv = floor(c.y);\n"
            f"  if (!(fu >= 0.0 && fu < {glsl_float(UDIM_COLUMNS)} && fv >= 0.0)) "
            f"{{ return {fallback}; }}\n"
            f"  float n = {glsl_float(UDIM_FIRST)} + fu + {glsl_float(UDIM_COLUMNS)} * fv;\n"
            "  vec2 l = c - vec2(fu, fv);\n"
        )
        for tile in atlas.tiles:
            body += (
                f"  if (n == {glsl_float(tile.number)}) {{ return ulBilerp{k}(l.x, l.y, "
                f"{glsl_vec((tile.col0, tile.row0))}, {glsl_float(tile.width)}, "
                f"{glsl_float(tile.height)}) * {scale} + {bias}; }}\n"
            )
        body += f"  return {fallback};\n}}\n"
    return texel + bilerp + head + body


def glsl_term(k: int, term: TermTexture) -> str:
    """The GLSL expression of `texturing.texture_output` for sample ``ulS<k>``."""
    out = term.lookup.output
    value = (
        f"vec3(ulS{k}.{'rgba'[OUTPUT_CHANNELS[out]]})"
        if out in OUTPUT_CHANNELS
        else (f"ulS{k}.rgb")
    )
    return f"({glsl_vec(term.offset)} + {glsl_vec(term.gain)} * {value})"


def textured_terms(
    material: ShadingMaterial,
    mesh: RenderMesh,
    sel: IntArray,
    cache: TextureCache,
    rs: RenderScene,
    lobe: SpecularLobe,
    energy_normalized: bool,
    with_base: bool,
    notes: list[str],
) -> TexturedTerms:
    """The per-fragment terms of `material` on triangles `sel` (within `mesh`).

    A term whose primvar the mesh lacks stays at the texture's mean (noted); an unreadable
    texture gives its fallback (noted). `k_a` follows a textured `k_d` when the material's
    `k_a` is its `k_d` (docs/model.md §4); the energy factor follows a textured roughness.
    Without an ambient (`scene_needs`), the base is the emission alone."""
    exponent = material.p_blinn if lobe == "blinn" else material.p
    exponent = 0.0 if not exponent > 0.0 else min(exponent, float(np.finfo(np.float32).max))
    lines = [
        f"  vec3 ulKd = {glsl_vec(material.kd)};",
        f"  vec3 ulKs = {glsl_vec(material.ks)};",
        f"  vec3 ulKa = {glsl_vec(material.ka)};",
        f"  float ulP = {glsl_float(exponent)};",
    ]
    functions: list[str] = []
    uvs: dict[str, str] = {}
    uv_arrays: list[tuple[str, FloatArray]] = []
    textures: list[tuple[str, TextureAtlas]] = []
    ka_follows = tuple(material.ka) == tuple(material.kd)
    for k, term in enumerate(material.textures):
        name = lookup_primvar(term.lookup)
        coords = mesh.texcoords.get(name)
        if coords is None:
            notes.append(missing_texcoords_note(mesh, name, material.name, term))
            continue
        atlas = cache.get(term.lookup)
        if isinstance(atlas, str):
            notes.append(fallback_note(term.lookup, atlas))
            value = texture_output(term, sample(term.lookup, None, np.zeros((1, 2))))[0]
            expr = glsl_vec(value)
        else:
            if atlas.reduced > 1:
                notes.append(reduced_note(term.lookup, atlas))
            if name not in uvs:
                uvs[name] = f"ulUV{len(uvs)}"
                uv_arrays.append((uvs[name], coords.corners[sel]))
            functions.append(glsl_sampler(k, term, atlas))
            textures.append((f"ulTex{k}", atlas))
            lines.append(f"  vec4 ulS{k} = ulSample{k}({uvs[name]}.xy);")
            expr = glsl_term(k, term)
        if term.term == "kd":
            lines.append(f"  ulKd = {expr};")
            if ka_follows:
                lines.append("  ulKa = ulKd;")
        elif term.term == "ks":
            lines.append(f"  ulKs = {expr};")
        elif term.term == "roughness":
            lines += [
                f"  float ulR{k} = clamp({expr}.x, {glsl_float(ROUGHNESS_FLOOR)}, 1.0);",
                f"  float ulA{k} = ulR{k} * ulR{k};",
                f"  ulP = min(max(2.0 / (ulA{k} * ulA{k}) - 2.0, 0.0), "
                f"{glsl_float(MAX_BLINN_EXPONENT)});",
            ]
            if lobe != "blinn":
                lines.append("  ulP = ulP / 4.0;")
    if energy_normalized:
        lines.append(
            "  ulKs *= (ulP + 8.0) / 8.0;" if lobe == "blinn" else "  ulKs *= (ulP + 2.0) / 2.0;"
        )
    if with_base and scene_needs(rs, lobe).ambient:
        emission = glsl_vec(material.emission)
        lines.append(f"  vec3 ulBase = {emission} + {glsl_vec(rs.ambient)} * ulKa;")
    elif with_base:  # c_a = 0: no c_a k_a
        lines.append(f"  vec3 ulBase = {glsl_vec(material.emission)};")
    else:
        lines.append("  vec3 ulBase = vec3(0.0);")
    return TexturedTerms(
        functions="".join(functions),
        prologue="\n".join(lines) + "\n",
        uvs=uv_arrays,
        textures=textures,
    )
