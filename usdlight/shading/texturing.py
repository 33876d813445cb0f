"""Textures looked up per shading point: the one sampler of the previews and the reference.

`normalize` reads a texture as its mean; a renderer can instead look it up where each pixel
(or vertex, or polygon centroid) lands on it. Everything here is pure numpy (the files are
read with OpenImageIO through `usdlight.textures`), and the Phong preview's fragment shader
(`usdlight.render.preview.glsl`) repeats the same arithmetic in GLSL on the same float texels:

* **Texels.** Each file is read once per render (`TextureCache`), whole, at its top MIP level,
  with exactly the linearization `texture_stats` applies for the mean: the source space from
  `sourceColorSpace` (`auto`: the file's tag, else sRGB for 8-bit, raw otherwise), converted
  by OpenColorIO to the rendering space; alpha as stored (unassociated). A grey image
  repeats its channel, a missing alpha is 1. The texels of every tile of a texture are laid
  out on a grid in one float32 atlas (`TextureAtlas`), rows top-down as OpenImageIO reads
  them; above `MAX_ATLAS_TEXELS` every tile is box-reduced by one integer factor (linear
  texels averaged band by band while reading, as the mean is; said in a note).
* **Coordinates.** `st' = R(rotation) · (scale ⊙ st) + translation` (UsdTransform2d). A UDIM
  texture picks tile `1001 + floor(s') + 10 floor(t')` and looks up the fraction inside it;
  a point on a missing tile (or off the 10-column UDIM grid) gets the lookup's `fallback`.
* **Filter.** Bilinear between the four nearest texel centres, texel (i, j) centred at
  `((i + ½)/w, (j + ½)/h)`; t = 0 is the image's bottom row (`flip_t`). No MIP mapping: the
  previews magnify or minify with the same filter, so they agree with the reference.
* **Wrap.** `repeat`, `mirror` (mirrored repeat), `clamp` (to the edge texel) and `black`
  (texels outside are 0 in every channel, before scale and bias), chosen per axis;
  `useMetadata` reads the file's `wrapmodes` metadata (OpenImageIO: `periodic`, `mirror`,
  `clamp`, `black`) and, without it, is `black`, as Storm draws it (Hydra maps an unresolved
  `useMetadata` to GL_CLAMP_TO_BORDER). Inside a UDIM tile both axes clamp to the tile.
* **Output.** `texel · scale + bias` (RGBA), then the output the network reads (`rgb`, or
  one of `r g b a` broadcast to three); the term is `offset + gain ⊙ output`. A texture that
  cannot be read gives its `fallback` (what `normalize`'s mean also gives then).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Final

import numpy as np
import numpy.typing as npt

from usdlight.scene.arrays import FloatArray, IntArray
from usdlight.scene.materials import MAX_BLINN_EXPONENT, ROUGHNESS_FLOOR
from usdlight.scene.texture_map import TermTexture, TextureLookup
from usdlight.shading.model import MaterialArrays, ShadingNeeds
from usdlight.shading.scene import RenderMesh, ShadingMaterial

__all__ = [
    "OUTPUT_CHANNELS",
    "UDIM_FIRST",
    "WRAP_MODES",
    "TextureAtlas",
    "TextureCache",
    "Tile",
    "load_atlas",
    "lookup_primvar",
    "material_arrays",
    "reduced_note",
    "reduction_factor",
    "resolve_wrap",
    "roughness_exponents",
    "sample",
    "texture_output",
    "transform_st",
]

WRAP_MODES: Final = ("repeat", "mirror", "clamp", "black")
"""The wrap modes the sampler implements (UsdUVTexture's tokens but `useMetadata`)."""
WRAP_METADATA_DEFAULT: Final = "black"
"""`useMetadata` on a file without `wrapmodes`: Storm's GL_CLAMP_TO_BORDER (black)."""
_OIIO_WRAPS: Final = {"periodic": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "black"}
UDIM_FIRST: Final = 1001
"""The UDIM tile covering 0 <= s, t < 1; tile 1001 + u + 10 v covers [u, u+1) x [v, v+1)."""
UDIM_COLUMNS: Final = 10
"""Tiles per UDIM row: s' must lie in [0, 10)."""
MAX_ATLAS_TEXELS: Final = 4096 * 4096
"""Texels one texture (all its UDIM tiles) may keep: 256 MiB of float32 RGBA, and a
near-square atlas of them stays far below llvmpipe's 16384-texel texture side. Above it the
tiles are box-reduced by one integer factor: a 512² image cannot show more detail (there is
no MIP mapping), while an 8k x 8k texture would hold 1 GiB here and again on the GPU."""
MAX_TEXTURE_SIDE: Final = 16384
"""GL_MAX_TEXTURE_SIZE of Mesa's llvmpipe (and of most GPUs): an atlas wider or taller is
reduced further, or the Phong preview could not upload it."""
READ_ROWS: Final = 256
"""Rows per OpenImageIO read while loading a whole texture (`texture_stats`'s band)."""
OUTPUT_CHANNELS: Final = {"r": 0, "g": 1, "b": 2, "a": 3}
"""The single-channel outputs of UsdUVTexture (broadcast to three)."""


@dataclass(frozen=True, slots=True)
class Tile:
    """One image of an atlas: rows `row0 .. row0 + height`, columns `col0 .. col0 + width`."""

    number: int
    """The UDIM tile number; 0 for a texture that is not a UDIM set."""
    row0: int
    width: int
    height: int
    col0: int = 0


@dataclass(frozen=True, slots=True)
class TextureAtlas:
    """Linearized RGBA texels of a texture (every tile of a UDIM set), float32."""

    texels: npt.NDArray[np.float32]
    """(rows, columns, 4): the tiles on a grid of equal cells, each at its cell's top-left."""
    tiles: tuple[Tile, ...]
    udim: bool
    wrap_s: str
    """Resolved wrap mode of s (one of WRAP_MODES), `useMetadata` already read."""
    wrap_t: str
    source_color_space: str | None = None
    """What the texels were converted from (None: values as stored)."""
    reduced: int = 1
    """Box factor the tiles were reduced by to fit `MAX_ATLAS_TEXELS` (1: full size)."""


def resolve_wrap(authored: str, metadata: str | None) -> str:
    """The wrap mode to apply: the authored one, or the file's for `useMetadata`.

    `metadata` is OpenImageIO's name (`periodic`, `mirror`, `clamp`, `black`) or None. An
    unknown authored token is read as `useMetadata` (Hydra warns and does the same)."""
    if authored in WRAP_MODES:
        return authored
    if metadata is not None and metadata.strip().lower() in _OIIO_WRAPS:
        return _OIIO_WRAPS[metadata.strip().lower()]
    return WRAP_METADATA_DEFAULT


def _tile_size(path: str) -> tuple[int, int]:
    """(width, height) of a texture file's top MIP level."""
    from usdlight.textures import open_texture

    with open_texture(path) as texture:
        return texture.info.width, texture.info.height


def _reduce(band: npt.NDArray[np.float32], factor: int) -> npt.NDArray[np.float32]:
    """Box-average `factor` x `factor` blocks of a (rows, w, 4) band (ragged edge blocks
    average the texels they have)."""
    if factor == 1:
        return band
    rows, cols = band.shape[:2]
    r_idx = np.arange(0, rows, factor)
    c_idx = np.arange(0, cols, factor)
    sums = np.add.reduceat(np.add.reduceat(band, r_idx, axis=0, dtype=np.float64), c_idx, axis=1)
    counts = np.outer(np.diff(np.append(r_idx, rows)), np.diff(np.append(c_idx, cols)))
    out: npt.NDArray[np.float32] = (sums / counts[:, :, None]).astype(np.float32)
    return out


def _read_tile(
    path: str, source_color_space: str, rendering_space: str, factor: int = 1
) -> tuple[npt.NDArray[np.float32], list[str], str | None]:
    """(h, w, 4) linearized texels, the file's two wrap modes ([] if none), source space.

    The same reading as `usdlight.textures.texture_stats` for the mean (`open_texture`,
    `channel_layout`): bands of rows, colour converted band by band; with `factor` > 1 each
    band is then reduced by a `factor` x `factor` box (the mean of linearized texels, as the
    texture's mean is)."""
    from usdlight.color import canonical_space, convert_pixels, is_data, resolve_texture_space
    from usdlight.textures import channel_layout, open_texture

    target = canonical_space(rendering_space)
    with open_texture(path) as texture:
        info = texture.info
        width, height = info.width, info.height
        source = resolve_texture_space(source_color_space, info.color_space, info.format)
        convert = source != target and not is_data(source) and not is_data(target)
        wraps = [w for w in info.wrap_modes.split(",") if w]
        colour, alpha = channel_layout(info.channels, info.alpha_channel)
        out = np.ones((-(-height // factor), -(-width // factor), 4), dtype=np.float32)
        rows = max(factor, READ_ROWS // factor * factor)
        pending = np.zeros((0, width, 4), dtype=np.float32)  # rows not reduced yet
        done = 0  # output rows written
        for first, chunk in texture.bands(rows):
            band = np.ones((chunk.shape[0], width, 4), dtype=np.float32)
            band[..., 0:3] = chunk[..., list(colour)]
            if alpha is not None:
                band[..., 3] = chunk[..., alpha]
            del chunk
            if convert:
                band = convert_pixels(band, source, target, in_place=True)
            # NaN / infinite texels (left out of the mean) are drawn as 0.
            np.nan_to_num(band, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            if pending.shape[0]:
                band = np.concatenate([pending, band])
            last = first + band.shape[0] - pending.shape[0] >= height
            take = band.shape[0] if last else band.shape[0] // factor * factor
            reduced = _reduce(band[:take], factor)
            out[done : done + reduced.shape[0]] = reduced
            done += reduced.shape[0]
            pending = band[take:]
    if len(wraps) == 1:
        wraps = wraps * 2
    return out, wraps, source if convert else None


def _grid(n: int, cell_w: int, cell_h: int) -> tuple[int, int]:
    """(columns, rows) of a near-square grid of `n` cells of `cell_w` x `cell_h` texels."""
    columns = min(n, max(1, math.ceil(math.sqrt(n * cell_h / cell_w))))
    return columns, -(-n // columns)


def reduction_factor(
    sizes: Sequence[tuple[int, int]], budget: int, max_side: int = MAX_TEXTURE_SIDE
) -> int:
    """The smallest integer box factor f with sum(ceil(w/f) · ceil(h/f)) <= budget whose
    atlas (`_grid` of the largest reduced tile) has no side above `max_side`."""
    factor = 1
    while True:
        reduced = [(-(-w // factor), -(-h // factor)) for w, h in sizes]
        cell_w = max(w for w, _ in reduced)
        cell_h = max(h for _, h in reduced)
        columns, rows = _grid(len(reduced), cell_w, cell_h)
        fits = max(columns * cell_w, rows * cell_h) <= max_side
        if fits and sum(w * h for w, h in reduced) <= budget:
            return factor
        factor += 1


def load_atlas(
    lookup: TextureLookup, rendering_space: str, budget: int = MAX_ATLAS_TEXELS
) -> TextureAtlas:
    """Every tile of `lookup`'s texture, linearized, in one atlas.

    The tiles are laid out on a grid of equal cells (as square as it goes), each at the
    top-left of its cell. When their texels exceed `budget`, every tile is reduced by the
    same box factor (`TextureAtlas.reduced`).

    Raises `usdlight.textures.TextureError` (one line) for a file that cannot be read (for a
    UDIM set: when no tile can be read; unreadable tiles are left out) and
    `usdlight.color.ColorSpaceError` for an unknown source colour space."""
    from usdlight.textures import TextureError

    udim = bool(lookup.tiles)
    files = sorted(lookup.tiles.items()) if udim else [(0, lookup.file)]
    sizes: list[tuple[int, str, tuple[int, int]]] = []
    errors: list[str] = []
    for number, path in files:
        try:
            sizes.append((number, path, _tile_size(path)))
        except TextureError as exc:
            if not udim:
                raise
            errors.append(str(exc))
    if not sizes:
        raise TextureError(errors[0] if errors else f"no UDIM tile of {lookup.file}")
    factor = reduction_factor([size for _, _, size in sizes], budget)
    images: list[tuple[int, npt.NDArray[np.float32]]] = []
    wraps: list[str] = []
    source: str | None = None
    for number, path, _ in sizes:
        try:
            image, file_wraps, source = _read_tile(
                path, lookup.source_color_space, rendering_space, factor
            )
        except TextureError:
            if not udim:
                raise
            continue
        images.append((number, image))
        wraps = wraps or file_wraps
    if not images:
        raise TextureError(errors[0] if errors else f"no UDIM tile of {lookup.file} is readable")
    cell_h = max(im.shape[0] for _, im in images)
    cell_w = max(im.shape[1] for _, im in images)
    columns, grid_rows = _grid(len(images), cell_w, cell_h)
    texels = np.zeros((grid_rows * cell_h, columns * cell_w, 4), dtype=np.float32)
    tiles = []
    for k, (number, im) in enumerate(images):
        row0, col0 = (k // columns) * cell_h, (k % columns) * cell_w
        texels[row0 : row0 + im.shape[0], col0 : col0 + im.shape[1]] = im
        tiles.append(Tile(number, row0, int(im.shape[1]), int(im.shape[0]), col0))
    meta: list[str | None] = [*wraps, None, None][:2]
    return TextureAtlas(
        texels=texels,
        tiles=tuple(tiles),
        udim=udim,
        wrap_s="clamp" if udim else resolve_wrap(lookup.wrap_s, meta[0]),
        wrap_t="clamp" if udim else resolve_wrap(lookup.wrap_t, meta[1]),
        source_color_space=source,
        reduced=factor,
    )


@dataclass
class TextureCache:
    """Each texture read once per render; errors kept as their one-line message."""

    rendering_space: str
    _atlases: dict[tuple[object, ...], TextureAtlas | str] = field(default_factory=dict)

    def get(self, lookup: TextureLookup) -> TextureAtlas | str:
        """The atlas of `lookup`, or the reason it cannot be read."""
        from usdlight.color import ColorSpaceError
        from usdlight.textures import TextureError

        key = (
            lookup.file,
            tuple(sorted(lookup.tiles.items())),
            lookup.source_color_space,
            lookup.wrap_s,
            lookup.wrap_t,
        )
        if key not in self._atlases:
            try:
                self._atlases[key] = load_atlas(lookup, self.rendering_space)
            except (TextureError, ColorSpaceError, ValueError, OSError) as exc:
                self._atlases[key] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return self._atlases[key]


def transform_st(lookup: TextureLookup, st: npt.ArrayLike) -> FloatArray:
    """UsdTransform2d: `R(rotation) · (scale ⊙ st) + translation`, (n, 2) float64."""
    a = np.asarray(st, dtype=np.float64).reshape(-1, 2)
    sx, sy = lookup.scale_st
    theta = math.radians(lookup.rotation_deg)
    c, s = math.cos(theta), math.sin(theta)
    u = a[:, 0] * sx
    v = a[:, 1] * sy
    out = np.empty_like(a)
    out[:, 0] = c * u - s * v + lookup.translation_st[0]
    out[:, 1] = s * u + c * v + lookup.translation_st[1]
    return out


def _wrap_index(i: FloatArray, size: int, mode: str) -> tuple[IntArray, npt.NDArray[np.bool_]]:
    """(index in [0, size), inside) for integer-valued float texel indices `i`."""
    if mode == "repeat":
        k = i - size * np.floor(i / size)
    elif mode == "mirror":
        m = i - 2 * size * np.floor(i / (2 * size))
        k = np.where(m < size, m, 2 * size - 1 - m)
    elif mode == "clamp":
        k = np.clip(i, 0, size - 1)
    else:  # black
        inside = (i >= 0) & (i < size)
        return np.where(inside, i, 0).astype(np.int64), inside
    return k.astype(np.int64), np.ones(i.shape, dtype=np.bool_)


def _bilinear(
    atlas: TextureAtlas, tile: Tile, s: FloatArray, t: FloatArray, flip_t: bool
) -> FloatArray:
    """(n, 4) float64 bilinear texels of one tile at local coordinates s, t."""
    w, h = tile.width, tile.height
    x = s * w - 0.5
    y = ((1.0 - t) if flip_t else t) * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    out = np.zeros((s.shape[0], 4))
    flat = atlas.texels.reshape(-1, 4)
    stride = atlas.texels.shape[1]
    for dx, dy, weight in (
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ):
        i, ok_i = _wrap_index(x0 + dx, w, atlas.wrap_s)
        j, ok_j = _wrap_index(y0 + dy, h, atlas.wrap_t)
        texel = flat[(tile.row0 + j) * stride + (tile.col0 + i)]
        out += texel * (weight * (ok_i & ok_j)[:, None])  # black: outside texels weigh 0
    return out


def sample(lookup: TextureLookup, atlas: TextureAtlas | None, st: npt.ArrayLike) -> FloatArray:
    """The lookup's RGBA output (`texel · scale + bias`) at texture coordinates `st`.

    Parameters
    ----------
    lookup : the texture node as sampled.
    atlas : its texels (`load_atlas`), None when the texture cannot be read (fallback).
    st : (n, 2) the primvar's values, before the UsdTransform2d.

    Returns
    -------
    rgba : (n, 4) float64; the fallback where the texture cannot be read, or on a missing
        UDIM tile; NaN coordinates give the fallback too.
    """
    coords = transform_st(lookup, st)
    n = coords.shape[0]
    fallback = np.asarray(lookup.fallback, dtype=np.float64).reshape(1, 4)
    out = np.repeat(fallback, n, axis=0)
    if atlas is None or n == 0:
        return out
    scale = np.asarray(lookup.scale, dtype=np.float64).reshape(1, 4)
    bias = np.asarray(lookup.bias, dtype=np.float64).reshape(1, 4)
    finite = np.isfinite(coords).all(axis=1)
    s, t = coords[:, 0], coords[:, 1]
    if not atlas.udim:
        sel = np.flatnonzero(finite)
        if sel.size:
            out[sel] = _bilinear(atlas, atlas.tiles[0], s[sel], t[sel], lookup.flip_t)
            out[sel] = out[sel] * scale + bias
        return out
    with np.errstate(invalid="ignore"):
        fu = np.floor(np.where(finite, s, -1.0))
        fv = np.floor(np.where(finite, t, -1.0))
    valid = finite & (fu >= 0) & (fu < UDIM_COLUMNS) & (fv >= 0)
    number = np.where(valid, UDIM_FIRST + fu + UDIM_COLUMNS * fv, -1).astype(np.int64)
    for tile in atlas.tiles:
        sel = np.flatnonzero(number == tile.number)
        if sel.size:
            value = _bilinear(atlas, tile, s[sel] - fu[sel], t[sel] - fv[sel], lookup.flip_t)
            out[sel] = value * scale + bias
    return out


def texture_output(term: TermTexture, rgba: FloatArray) -> FloatArray:
    """`offset + gain ⊙ output`, (n, 3): the output named by the lookup, one channel
    broadcast to three."""
    out_name = term.lookup.output
    if out_name in OUTPUT_CHANNELS:
        value = np.repeat(rgba[:, OUTPUT_CHANNELS[out_name]][:, None], 3, axis=1)
    else:
        value = rgba[:, :3]
    offset = np.asarray(term.offset, dtype=np.float64).reshape(1, 3)
    gain = np.asarray(term.gain, dtype=np.float64).reshape(1, 3)
    result: FloatArray = offset + gain * value
    return result


def roughness_exponents(roughness: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(p, p_blinn) of docs/model.md §4 for every roughness: `materials.blinn_exponent`
    (`p_blinn = min(2/α² − 2, 1e6)`, `α = r²`, `r = clamp(roughness, 0.001, 1)`), `p = p_blinn/4`,
    vectorized. NaN roughness counts as 1 (p = 0)."""
    r = np.asarray(roughness, dtype=np.float64)
    r = np.clip(np.where(np.isnan(r), 1.0, r), ROUGHNESS_FLOOR, 1.0)
    alpha = r * r
    p_blinn = np.minimum(np.maximum(2.0 / (alpha * alpha) - 2.0, 0.0), MAX_BLINN_EXPONENT)
    return p_blinn / 4.0, p_blinn


def lookup_primvar(lookup: TextureLookup) -> str:
    """The primvar a lookup reads (`st` when no reader names one)."""
    return lookup.primvar or "st"


def material_arrays(
    materials: Sequence[ShadingMaterial],
    material_index: npt.ArrayLike,
    meshes: Sequence[RenderMesh],
    mesh_index: npt.ArrayLike,
    triangle: npt.ArrayLike,
    weights: npt.ArrayLike | None,
    cache: TextureCache | None,
    needs: ShadingNeeds | None = None,
) -> tuple[MaterialArrays, list[str]]:
    """The material terms of N shading points, textured terms looked up per point.

    Parameters
    ----------
    materials : the scene's materials; material_index : (N,) index into them.
    meshes : the scene's meshes; mesh_index : (N,) index into them; triangle : (N,) the
        point's triangle within its mesh.
    weights : (N, 3) barycentric weights of the triangle's corners (the point's texture
        coordinates interpolate the corners'), or None for the source polygon's centroid.
    cache : where textures are read once; None (or a material without textures) uses the
        materials' means everywhere.
    needs : the parts of the model the points are shaded with (`MaterialArrays.from_materials`:
        the terms they leave out are zeros, not gathered); None: every term.

    Returns
    -------
    arrays : MaterialArrays
        `kd` (and `ka` when the material's `k_a` is its `k_d`, docs/model.md §4), `ks` and, for a
        textured roughness, `p` and `p_blinn` per point.
    notes : list[str]
        One line per fallback: a mesh without the primvar a texture needs (the term is the
        mean there), a texture that cannot be read (its fallback).
    """
    mat_idx = np.asarray(material_index, dtype=np.int64).reshape(-1)
    base = MaterialArrays.from_materials(materials, mat_idx, needs)
    notes: list[str] = []
    if cache is None or not any(m.textures for m in materials):
        return base, notes
    kd, ks, ka = base.kd.copy(), base.ks.copy(), base.ka.copy()
    p, p_blinn = base.p.copy(), base.p_blinn.copy()
    mesh_idx = np.asarray(mesh_index, dtype=np.int64).reshape(-1)
    tri = np.asarray(triangle, dtype=np.int64).reshape(-1)
    w = None if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1, 3)
    for k in np.unique(mat_idx):
        material = materials[int(k)]
        if not material.textures:
            continue
        in_mat = np.flatnonzero(mat_idx == k)
        ka_follows = tuple(material.ka) == tuple(material.kd)
        for m in np.unique(mesh_idx[in_mat]):
            mesh = meshes[int(m)]
            sel = in_mat[mesh_idx[in_mat] == m]
            for term in material.textures:
                name = lookup_primvar(term.lookup)
                coords = mesh.texcoords.get(name)
                if coords is None:
                    notes.append(missing_texcoords_note(mesh, name, material.name, term))
                    continue
                if w is None:
                    st = coords.centroids[tri[sel]]
                else:
                    st = np.einsum("nc,nck->nk", w[sel], coords.corners[tri[sel]])
                atlas = cache.get(term.lookup)
                if isinstance(atlas, str):
                    notes.append(fallback_note(term.lookup, atlas))
                elif atlas.reduced > 1:
                    notes.append(reduced_note(term.lookup, atlas))
                value = texture_output(term, sample(term.lookup, _atlas(atlas), st))
                if term.term == "kd":
                    kd[sel] = value
                    if ka_follows:
                        ka[sel] = value
                elif term.term == "ks":
                    ks[sel] = value
                elif term.term == "roughness":
                    p[sel], p_blinn[sel] = roughness_exponents(value[:, 0])
                else:
                    notes.append(f"{material.name}: unknown textured term {term.term!r} ignored")
    arrays = replace(base, kd=kd, ks=ks, ka=ka, p=p, p_blinn=p_blinn)
    return arrays, sorted(set(notes))


def missing_texcoords_note(mesh: RenderMesh, name: str, material: str, term: TermTexture) -> str:
    """The summary line for a textured term drawn with its mean because `mesh` lacks the
    texture coordinates `name`."""
    why = mesh.texcoord_problems.get(name, "not authored")
    return (f"{mesh.path}: texture coordinates {name!r} {why}: {material} {term.term} drawn "
            "with its texture's mean")  # fmt: skip


def fallback_note(lookup: TextureLookup, error: str) -> str:
    """The summary line for a texture that could not be read (its fallback is drawn)."""
    return f"{lookup.node}: {error}: its fallback is drawn"


def reduced_note(lookup: TextureLookup, atlas: TextureAtlas) -> str:
    """The note for a texture drawn box-reduced (`MAX_ATLAS_TEXELS`)."""
    return (
        f"{lookup.node}: texture @{lookup.file}@ drawn at 1/{atlas.reduced} resolution "
        f"(box-averaged linear texels; more than {MAX_ATLAS_TEXELS} texels)"
    )


def _atlas(value: TextureAtlas | str) -> TextureAtlas | None:
    return None if isinstance(value, str) else value
