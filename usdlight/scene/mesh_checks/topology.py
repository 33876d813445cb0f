"""The edge and fan topology of a mesh: sorted half-edges, their links, fans and shells.

Edges are found by sorting one packed int64 key per half-edge (`sort_half_edges`): runs of
three or more half-edges are non-manifold edges (GEO309), pairs whose two faces traverse
the edge the same way are inconsistently wound (GEO309). Every corner is then linked to
the corner at the same point across its next edge (`LinkJob`), and one walk per point
(`count_fans`) finds the points whose faces form more than one fan: non-manifold vertices
(GEO309), exact, including two closed shells touching at a point. Points on a non-manifold
or inconsistently wound edge, or on a face with a repeated vertex, are those defects'
findings and are not also counted as non-manifold points. `face_links` and `shells_of`
group faces into shells (faces joined across consistently wound edges) for GEO304's causes.

Pure numpy. How much is done at once (the `chunk` arguments) and on how many threads is the
driver's choice (`usdlight.scene.mesh_checks.driver`); nothing here depends on it.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from usdlight.scene.arrays import BoolArray, IntArray
from usdlight.scene.geometry import face_chunks
from usdlight.scene.mesh_checks.records import EdgeSet
from usdlight.tolerances import MAX_SAMPLE_INDICES


def corner_faces(counts: IntArray, f0: int, f1: int, k: int | None) -> IntArray:
    """Face index (local to f0) of each corner of faces f0:f1."""
    m = f1 - f0
    if k is not None:
        return np.repeat(np.arange(m, dtype=np.int64), k)
    return np.repeat(np.arange(m, dtype=np.int64), np.maximum(counts[f0:f1], 0))


def _index_type(n_corners: int) -> type[np.signedinteger[Any]]:
    """The smallest integer type that numbers `n_corners` corners (int32 below 2^31)."""
    return np.int32 if n_corners < (1 << 31) else np.int64


def next_corners(counts: IntArray, dtype: type[np.signedinteger[Any]]) -> IntArray:
    """The next corner of the same face, for every corner (a table: no search per corner)."""
    c = np.maximum(counts, 0)
    ends = np.cumsum(c, dtype=np.int64)
    out: IntArray = np.arange(1, int(ends[-1]) + 1 if ends.size else 1, dtype=dtype)
    has = c > 0
    out[ends[has] - 1] = (ends - c)[has]
    return out


def _next_corner(k: int, corners: IntArray) -> IntArray:
    """The next corner of the same face, for the given corners of faces of k corners (faces
    of several sizes use the `next_corners` table)."""
    last = corners % k == k - 1
    following = corners + 1
    following[last] -= k
    return following


_KEY_BITS: Final = 63
"""Bits of a packed half-edge key (an int64's, less its sign): a mesh whose (edge, direction,
corner) needs more is sorted with an argsort instead."""


def _edge_bounds(counts: IntArray, k: int | None, chunk: int) -> list[tuple[int, int, int, int]]:
    """(c0, c1, f0, f1) of runs of about `chunk` corners c0:c1, the corners of faces f0:f1."""
    if k is not None:
        n_faces = counts.shape[0]
        step = max(1, chunk // k)
        return [(f0 * k, min(f0 + step, n_faces) * k, f0, min(f0 + step, n_faces))
                for f0 in range(0, n_faces, step)]  # fmt: skip
    return [(c0, c1, f0, f1) for f0, f1, c0, c1 in face_chunks(counts, chunk)]


def _edges_of(
    fvi: IntArray, counts: IntArray, k: int | None, bounds: tuple[int, int, int, int]
) -> tuple[IntArray, IntArray]:
    """(from points, to points) of the half-edges of one run of `_edge_bounds`: the
    half-edge from corner c runs to the next corner of its face."""
    c0, c1, f0, f1 = bounds
    a = fvi[c0:c1]
    if k is None:
        return a, a[next_corners(counts[f0:f1], np.int64)]
    b = np.zeros_like(a)
    b[:-1] = a[1:]  # the next corner, then the last of each face wraps to its first
    b[k - 1 :: k] = a[::k]
    return a, b


def _edge_chunks(
    fvi: IntArray, counts: IntArray, k: int | None, chunk: int
) -> Iterator[tuple[int, int, int, int, IntArray, IntArray]]:
    """(c0, c1, f0, f1, from points, to points) of every run of `_edge_bounds`."""
    for bounds in _edge_bounds(counts, k, chunk):
        yield (*bounds, *_edges_of(fvi, counts, k, bounds))


def _faces_at(local: IntArray, counts: IntArray, k: int | None, f0: int, f1: int) -> IntArray:
    """The faces of corners given by their index local to the chunk of faces f0:f1."""
    if k is not None:
        return local // k + f0
    return corner_faces(counts, f0, f1, None)[local] + f0


@dataclass
class SortedEdges:
    key: IntArray
    order: IntArray | None
    shift: int
    corner_bits: int
    span: np.int64
    ok_face: BoolArray
    slot_bits: int | None
    """Set when the key's corner field is a slot `face << slot_bits | i` (faces of equal
    size, corner i of its face), None when it is the corner index itself."""


@dataclass
class KeyLayout:
    """How `sorted_keys` packs a mesh's half-edges (the same for every range of points)."""

    shift: int
    corner_bits: int
    span: np.int64
    slot_bits: int | None
    packed: bool
    """False when (edge, direction, corner) needs more than 63 bits: an argsort instead."""
    ok_face: BoolArray
    chunk_lo: list[tuple[int, int]]
    """(smallest, largest) lower point of an edge in each chunk of `_edge_chunks`."""


def key_layout(
    fvi: IntArray, counts: IntArray, face_ok: BoolArray, k: int | None, n_points: int,
    chunk: int,
) -> KeyLayout:  # fmt: skip
    """The packing of `sort_half_edges`' keys, the faces with a repeated vertex left out of
    `face_ok`, and the range of edges' lower points chunk by chunk."""
    n_corners = fvi.shape[0]
    ok_face = face_ok.copy()
    gap = 0
    chunk_lo: list[tuple[int, int]] = []
    for _, _, f0, f1, aa, bb in _edge_chunks(fvi, counts, k, chunk):
        d = np.subtract(bb, aa)  # valid indices: the difference fits their type
        if int(np.count_nonzero(d)) != d.shape[0]:  # a face repeating a vertex
            ok_face[_faces_at(np.flatnonzero(d == 0), counts, k, f0, f1)] = False
        gap = max(gap, int(d.max(initial=0)), -int(d.min(initial=0)))
        lo = np.minimum(aa, bb)
        chunk_lo.append((int(lo.min(initial=0)), int(lo.max(initial=0))))
    edge_bits = max(1, (max(n_points, 1) * (gap + 1) - 1).bit_length())
    slot_bits = max(1, (k - 1).bit_length()) if k is not None else None
    if slot_bits is not None:
        n_faces = counts.shape[0]
        corner_bits = max(1, ((max(n_faces - 1, 0) << slot_bits) | (k or 1) - 1).bit_length())
    else:
        corner_bits = max(1, max(n_corners - 1, 1).bit_length())
    packed = edge_bits + 1 + corner_bits <= _KEY_BITS
    shift = corner_bits + 1 if packed else 1
    return KeyLayout(shift, corner_bits, np.int64(gap + 1), slot_bits if packed else None,
                     packed, ok_face, chunk_lo)  # fmt: skip


def sort_half_edges(
    fvi: IntArray, counts: IntArray, face_ok: BoolArray, k: int | None, n_points: int,
    chunk: int,
) -> SortedEdges:  # fmt: skip
    """Every half-edge's key, sorted (`sorted_keys` of one `key_layout`, all points)."""
    layout = key_layout(fvi, counts, face_ok, k, n_points, chunk)
    return sorted_keys(layout, fvi, counts, k, chunk)


def sorted_keys(
    layout: KeyLayout, fvi: IntArray, counts: IntArray, k: int | None, chunk: int,
    points: tuple[int, int] | None = None,
) -> SortedEdges:  # fmt: skip
    """Non-manifold edges, inconsistently wound edges, and non-manifold points (exact).

    One int64 per half-edge packs `(edge, direction, from-corner)`, the edge as
    `lo * D + (hi - lo)` with D one more than the mesh's largest index gap (a well-ordered
    mesh needs few bits); one in-place sort then puts the two half-edges of every edge side
    by side. Runs of three or more are non-manifold edges; runs of two whose direction bits
    agree are wound the same way by both faces. Each corner is then linked to the corner at
    the same point across its next edge, and one walk per point (`count_fans`) finds the
    points whose faces form more than one fan. Points on a non-manifold or inconsistently
    wound edge are those edges' findings and not counted. When the packed key would not fit
    63 bits, the same is done with an argsort. Everything after the sort runs in chunks of
    about `chunk` corners, so the only corner-sized arrays are the keys, a bool per half-edge
    and the links: every MiB of peak memory costs page faults, more than the arithmetic on
    it.

    With faces of equal size k the from-corner is packed as the slot `face << s | i`
    (s = bits of k - 1), so its face position, and the next corner, come back without a
    division.

    `points` (p0, p1), packed keys only: just the half-edges whose edge's lower point is
    in p0:p1 (the keys sort by it first, so consecutive ranges sort as the whole does);
    only the chunks whose lower points reach the range are read (`KeyLayout.chunk_lo`)."""
    n_corners = fvi.shape[0]
    shift, corner_bits, ok_face = layout.shift, layout.corner_bits, layout.ok_face
    packed, slot_bits = layout.packed, layout.slot_bits
    double_span = np.int64(2 * layout.span)
    assert points is None or packed
    key = np.zeros(n_corners if points is None else 0, dtype=np.int64)
    parts: list[IntArray] = []
    slots = None
    if packed and slot_bits is not None and k is not None:  # f << s | i of a chunk's faces
        per_chunk = max(1, min(chunk // k, counts.shape[0]))  # no more slots than faces
        slots = (np.arange(per_chunk, dtype=np.int64)[:, None] << slot_bits) + np.arange(k)
        slots = slots.reshape(-1)
    runs = _edge_bounds(counts, k, chunk)
    for bounds, (lo_min, lo_max) in zip(runs, layout.chunk_lo, strict=True):
        c0, c1, f0, f1 = bounds
        if points is not None:
            if lo_max < points[0] or lo_min >= points[1]:
                continue  # no half-edge of this run is in the range: not read
            seg = np.zeros(c1 - c0, dtype=np.int64)
        else:
            seg = key[c0:c1]
        aa, bb = _edges_of(fvi, counts, k, bounds)
        # (lo * D + |d|) * 2 + (a > b), with d = b - a: 2|d| + (d < 0) is 2|d| - (d >> 31)
        np.multiply(np.minimum(aa, bb), double_span, out=seg)
        d = np.subtract(bb, aa)
        z = np.abs(d)
        z <<= 1
        z -= d >> (8 * d.dtype.itemsize - 1)
        seg += z
        del d, z
        if packed:
            seg <<= corner_bits
            if slots is not None and slot_bits is not None:  # slots f << s | i
                seg += slots[: c1 - c0]
                seg += np.int64(f0 << slot_bits)
            else:
                seg += np.arange(c0, c1, dtype=np.int64)
        if k is not None:
            bad = ~ok_face[f0:f1]
            if bool(np.any(bad)):
                seg.reshape(-1, k)[bad] = -1
        else:
            bad = ~ok_face[corner_faces(counts, f0, f1, None) + f0]
            if bool(np.any(bad)):
                seg[bad] = -1
        if points is not None:
            keep = seg >= 0
            if not points[0] <= lo_min <= lo_max < points[1]:
                lo = np.minimum(aa, bb)
                keep &= (lo >= points[0]) & (lo < points[1])
            parts.append(seg[keep])
    if points is not None:
        key = np.concatenate(parts) if parts else key
        del parts
    order = None
    if packed:
        key.sort()
    else:
        order = np.argsort(key, kind="stable")
        key = key[order]
    start = int(np.searchsorted(key, 0))
    key = key[start:]
    if order is not None:
        order = order[start:]
    return SortedEdges(key, order, shift, corner_bits, layout.span, ok_face, slot_bits)


def linked_half_edges(
    fvi: IntArray, counts: IntArray, face_ok: BoolArray, k: int | None, n_points: int,
    chunk: int, link_chunk: int, bucket: int,
) -> Links:  # fmt: skip
    """Every half-edge sorted and linked (`sorted_keys`, `LinkJob`), about `bucket`
    half-edges at a time: the points are cut into ranges, and each range's half-edges are
    sorted and linked before the next range's keys exist, so a big mesh never holds all
    its keys at once. The links are the same as one sort of every key gives (the ranges
    follow the keys' order)."""
    layout = key_layout(fvi, counts, face_ok, k, n_points, chunk)
    n = 1 if not layout.packed else max(1, -(-fvi.shape[0] // bucket))
    bounds = [n_points * i // n for i in range(n + 1)]
    jobs: list[LinkJob] = []
    shared: LinkJob | None = None
    for i in range(n):
        points = (bounds[i], bounds[i + 1]) if n > 1 else None
        prepared = sorted_keys(layout, fvi, counts, k, chunk, points)
        job = LinkJob(prepared, fvi, counts, k, n_points, link_chunk, shared)
        del prepared
        job.work()
        job.release()
        jobs.append(job)
        if job.step is not None:
            shared = job
    return links_of(jobs)


def _slot_corners(
    field: IntArray, k: int, slot_bits: int, dtype: type[np.signedinteger[Any]]
) -> tuple[IntArray, IntArray]:
    """(corner, next corner of its face) of slot fields `face << slot_bits | i`: the corner
    is face * k + i, the slot less (2^slot_bits - k) per face before it."""
    x = field.astype(dtype)
    waste = (1 << slot_bits) - k
    corner = x if waste == 0 else x - (x >> dtype(slot_bits)) * dtype(waste)
    following = corner + dtype(1)
    following[(x & dtype((1 << slot_bits) - 1)) == k - 1] -= dtype(k)
    return corner, following


@dataclass
class Links:
    nonmanifold: EdgeSet
    flips: EdgeSet
    step: IntArray | None
    starts: IntArray | None
    """The corners with no partner across their previous edge (where open fans start)."""
    cut: BoolArray
    ok_face: BoolArray


def fan_facts(
    links: Links,
    fvi: IntArray,
    counts: IntArray,
    k: int | None,
    n_points: int,
    pool: ThreadPoolExecutor | None,
    last_corner: IntArray,
    walk_chunk: int,
) -> tuple[EdgeSet, EdgeSet, BoolArray]:
    """Non-manifold edges, same-direction edges, and non-manifold points (GEO309).

    `last_corner` is the last corner of every point over all corners (-1 for an unused
    point, see `last_corners`); it is modified. `pool` (or None) and `walk_chunk` are
    `count_fans`'."""
    if links.step is None or links.starts is None:
        return links.nonmanifold, links.flips, np.zeros(n_points, dtype=np.bool_)
    ok_face = links.ok_face
    every = bool(np.all(ok_face))
    corner_ok = None
    if not every:
        corner_ok = (
            np.repeat(ok_face, k) if k is not None else np.repeat(ok_face, np.maximum(counts, 0))
        )
    rep = last_corner if every else None
    fans = count_fans(fvi, links.step, links.starts, corner_ok, n_points, pool, rep, walk_chunk)
    cut = links.cut
    if corner_ok is not None:  # points of faces left out of the fans: not judged
        cut = cut.copy()
        cut[fvi[~corner_ok]] = True
    return links.nonmanifold, links.flips, (fans >= 2) & ~cut


class LinkJob:
    """Non-manifold and same-direction edges, and every corner's partner across its next
    edge, from the sorted half-edges, `chunk` half-edges at a time. Any number of threads
    may call `work` at once: each takes the next chunk until none is left (a chunk writes
    only the links of its own pairs, and every corner is in one pair)."""

    def __init__(
        self,
        prepared: SortedEdges,
        fvi: IntArray,
        counts: IntArray,
        k: int | None,
        n_points: int,
        chunk: int,
        shared: LinkJob | None = None,
    ) -> None:
        """`shared`: an earlier job of the same mesh (another range of its points) whose
        links, cut points and next corners this one fills in too."""
        self.key, self.order, self.shift = prepared.key, prepared.order, prepared.shift
        self.span, self.slot_bits = prepared.span, prepared.slot_bits
        self.ok_face = prepared.ok_face
        self.k = k
        self.mask = np.int64((1 << prepared.corner_bits) - 1)
        n_corners = fvi.shape[0]
        self.m = m = self.key.shape[0]
        self.index_type = _index_type(n_corners)
        self.cut: BoolArray = (
            shared.cut if shared is not None else np.zeros(n_points, dtype=np.bool_)
        )
        self.step: IntArray | None = shared.step if shared is not None else None
        self.following: IntArray | None = shared.following if shared is not None else None
        # (faces of several sizes: `following` is every corner's next corner)
        self.found: list[tuple[int, int, IntArray, int, IntArray, IntArray]] = []
        self.n_edges = 0
        self.chunk = chunk
        self._todo = iter(range(0, m, chunk))
        if m == 0:
            return
        key = self.key
        eq = np.zeros(m + 2, dtype=np.bool_)  # eq[i]: half-edge i continues i-1's edge
        below = np.int64(1 << self.shift)  # same edge: the keys differ only below `shift`
        for i in range(0, m - 1, chunk):
            j = min(i + chunk, m - 1)
            np.less(key[i + 1 : j + 1] ^ key[i:j], below, out=eq[i + 1 : j + 1])
        self.eq = eq
        self.n_edges = m - int(np.count_nonzero(eq))
        if self.step is None:
            self.step = np.arange(n_corners, dtype=self.index_type)
        if k is None and self.following is None:
            self.following = next_corners(counts, self.index_type)

    def ends(self, e: IntArray) -> tuple[IntArray, IntArray]:
        lo = e // self.span
        return lo, lo + e % self.span

    def _corners(self, keys: IntArray, at: IntArray | None) -> tuple[IntArray, IntArray]:
        """(from corner, its next corner) of half-edges with these keys (at these sorted
        positions, used when the key holds no corner)."""
        k = self.k
        if at is not None and self.order is not None:  # the half-edges are in corner order
            c = self.order[at].astype(self.index_type)
        elif self.slot_bits is not None and k is not None:
            return _slot_corners(keys & self.mask, k, self.slot_bits, self.index_type)
        else:
            c = (keys & self.mask).astype(self.index_type)
        if k is not None:
            return c, _next_corner(k, c)
        assert self.following is not None
        return c, self.following[c]

    def work(self) -> None:
        """Link chunks until none is left (safe to run on several threads at once)."""
        if self.step is None or self.m == 0:  # nothing to link (a range without half-edges)
            return
        key, eq, m, shift, cut, step = self.key, self.eq, self.m, self.shift, self.cut, self.step
        direction = np.int64(1 << (shift - 1))
        ordered = self.order is not None
        for i in self._todo:  # a C iterator: taking the next chunk is atomic
            j = min(i + self.chunk, m)
            first, then, third = ~eq[i:j], eq[i + 1 : j + 1], eq[i + 2 : j + 2]
            shared = first & then  # the first of two or more half-edges
            runs = np.flatnonzero(shared & third) + i  # the first of 3+ half-edges
            # Half-edges left unlinked: alone (boundary), in runs of 3+, or paired the same
            # way; the next corner of each starts an open fan at its point.
            unlinked = [np.flatnonzero(first & ~then) + i]
            nm = key[runs] >> shift
            if runs.size:
                lo, hi = self.ends(nm)
                cut[lo] = True
                cut[hi] = True
                member = runs
                while member.size:  # each run, one half-edge further at a time
                    unlinked.append(member)
                    member = member + 1
                    member = member[eq[member]]
            pairs = np.flatnonzero(shared & ~third) + i  # the first of exactly two
            k1, k2 = key[pairs], key[pairs + 1]
            same = ((k1 ^ k2) & direction) == 0
            if bool(np.any(same)):
                flipped = k1[same] >> shift
                lo, hi = self.ends(flipped)
                cut[lo] = True
                cut[hi] = True
                unlinked += [pairs[same], pairs[same] + 1]
                other = ~same
                k1, k2, pairs = k1[other], k2[other], pairs[other]
            else:
                flipped = np.zeros(0, dtype=np.int64)
            # c1 runs v -> w in its face, c2 runs w -> v: at v, c1's partner across the edge
            # to its next corner is next(c2), and at w c2's is next(c1).
            c1, n1 = self._corners(k1, pairs if ordered else None)
            c2, n2 = self._corners(k2, pairs + 1 if ordered else None)
            step[c1], step[c2] = n2, n1
            alone = np.concatenate(unlinked)
            _, opens = self._corners(key[alone], alone if ordered else None)
            # copies: a view would keep the chunk's arrays alive until the result
            self.found.append((i, int(nm.shape[0]), nm[:MAX_SAMPLE_INDICES].copy(),
                               int(flipped.shape[0]), flipped[:MAX_SAMPLE_INDICES].copy(),
                               opens))  # fmt: skip

    def release(self) -> None:
        """Drop the keys once `work` is done (the links and findings stay)."""
        self.key = np.zeros(0, dtype=np.int64)  # not a view: that would keep the keys
        self.eq = np.zeros(2, dtype=np.bool_)
        self.order = None

    def result(self) -> Links:
        """The links, once every `work` call has returned."""
        return links_of([self])


def links_of(jobs: list[LinkJob]) -> Links:
    """The links of one mesh from its jobs (one per range of points, in order, sharing
    their links: `linked_half_edges`), once every `work` call has returned."""
    found = [f for job in jobs for f in sorted(job.found, key=lambda f: f[0])]
    last = jobs[-1]

    def named(parts: list[IntArray]) -> tuple[tuple[int, int], ...]:
        picked = np.concatenate(parts)[:MAX_SAMPLE_INDICES] if parts else np.zeros(0, np.int64)
        lo, hi = last.ends(picked)
        return tuple((int(x), int(y)) for x, y in zip(lo, hi, strict=True))

    n_edges = sum(job.n_edges for job in jobs)
    nonmanifold = EdgeSet(sum(f[1] for f in found), n_edges,
                          named([f[2] for f in found if f[1]]))  # fmt: skip
    flips = EdgeSet(sum(f[3] for f in found), n_edges,
                    named([f[4] for f in found if f[3]]))  # fmt: skip
    starts = np.concatenate([f[5] for f in found]) if found else None
    step = next((job.step for job in reversed(jobs) if job.step is not None), None)
    return Links(nonmanifold, flips, step, starts, last.cut, last.ok_face)


def last_corners(
    fvi: IntArray, bad_corner: BoolArray | None, n_points: int, chunk: int
) -> IntArray:
    """The last corner of every point (-1 for a point no corner uses: GEO310's unused
    points), over the corners that are not `bad_corner` (out of range); `chunk` corners at
    a time."""
    index_type = _index_type(fvi.shape[0])
    last: IntArray = np.full(n_points, -1, dtype=index_type)
    if bad_corner is not None:
        good = np.flatnonzero(~bad_corner).astype(index_type)
        last[fvi[good]] = good
    else:  # in runs, so that the corner numbers are never a corner-sized array
        for c0 in range(0, fvi.shape[0], chunk):
            c1 = min(c0 + chunk, fvi.shape[0])
            last[fvi[c0:c1]] = np.arange(c0, c1, dtype=index_type)
    return last


def count_fans(
    fvi: IntArray,
    step: IntArray,
    starts: IntArray,
    corner_ok: BoolArray | None,
    n_points: int,
    pool: ThreadPoolExecutor | None,
    rep: IntArray | None,
    walk_chunk: int,
) -> IntArray:
    """1 for every point whose corners form one fan, 2 where they form more (0 if unused).

    `starts` are the corners with no partner across their previous edge (where open fans
    start). `corner_ok` None means every corner is in a face the fans are made of, and `rep`
    is then any corner of each point (-1 where unused; it is modified); otherwise `rep` is
    found here among the ok corners. Walks one fan per point, all points at once: from a
    start where the point has one, else from its `rep` corner (a closed fan is a cycle). A
    corner of an ok face the walks never reach belongs to another fan of its point. The
    walks go `walk_chunk` points at a time, on `pool`'s threads when there is one."""
    n_corners = fvi.shape[0]
    starts = starts.astype(step.dtype, copy=False)
    if corner_ok is None:
        assert rep is not None
    else:
        rep = np.full(n_points, -1, dtype=step.dtype)
        ok_corners = np.flatnonzero(corner_ok).astype(step.dtype)
        rep[fvi[ok_corners]] = ok_corners
        del ok_corners
    rep[fvi[starts]] = starts
    del starts
    used = rep >= 0
    first = rep[used]
    run = pool.map if pool is not None else map
    parts = [first[i : i + walk_chunk] for i in range(0, first.shape[0], walk_chunk)]

    def reached(part: IntArray) -> int:
        """How many corners the walks from `part` reach. A corner has at most one partner
        on each side, so a walk ends at its open fan's end or back at its first corner."""
        cur, origin = part, part
        total = int(part.shape[0])
        while cur.size:
            nxt = step[cur]
            going = (nxt != cur) & (nxt != origin)
            n = int(np.count_nonzero(going))
            total += n
            if n == cur.shape[0]:
                cur = nxt
            else:
                cur, origin = nxt[going], origin[going]
        return total

    ok_count = n_corners if corner_ok is None else int(np.count_nonzero(corner_ok))
    if sum(run(reached, parts)) == ok_count:  # every corner reached: one fan per point
        return used.astype(np.int8)
    visited = np.zeros(n_corners, dtype=np.bool_)  # else: which corners the walks miss
    visited[first] = True

    def walk(part: IntArray) -> None:  # walks of distinct points visit distinct corners
        cur, origin = part, part
        while cur.size:
            nxt = step[cur]
            going = (nxt != cur) & (nxt != origin) & ~visited[nxt]
            cur, origin = nxt[going], origin[going]
            visited[cur] = True

    list(run(walk, parts))
    fans = used.astype(np.int8)  # the points of the walks' first corners
    others = np.flatnonzero(~visited if corner_ok is None else corner_ok & ~visited)
    fans[fvi[others]] = 2
    return fans


def face_links(
    counts: IntArray, fvi: IntArray, n_points: int
) -> tuple[IntArray, IntArray, BoolArray, BoolArray]:
    """(face a, face b) of every manifold edge both faces wind consistently; faces with an
    edge that is not such a pair (open, non-manifold, or same-direction); faces with a
    same-direction edge (a winding seam). For a mesh with valid topology."""
    n_faces = counts.shape[0]
    fid = np.repeat(np.arange(n_faces, dtype=np.int64), counts)
    a = fvi.astype(np.int64)
    b = a[next_corners(counts, np.int64)]
    key = np.minimum(a, b) * np.int64(max(n_points, 1)) + np.maximum(a, b)
    m = key.shape[0]
    bits = max(1, (m - 1).bit_length())
    room = _KEY_BITS - bits
    if room > 0 and max(n_points, 1) ** 2 < (1 << room):  # the half-edge in the low bits
        packed = (key << np.int64(bits)) | np.arange(m, dtype=np.int64)
        packed.sort()
        order = packed & np.int64((1 << bits) - 1)
        ks = packed >> np.int64(bits)
        del packed
    else:
        order = np.argsort(key, kind="stable")
        ks = key[order]
    start = np.ones(m, dtype=np.bool_)
    start[1:] = ks[1:] != ks[:-1]
    run = np.cumsum(start) - 1
    length = np.bincount(run)[run] if m else np.zeros(0, dtype=np.int64)
    first = np.flatnonzero(start & (length == 2))
    h1, h2 = order[first], order[first + 1]
    real = a[h1] != b[h1]
    forward = a < b
    consistent = real & (forward[h1] != forward[h2])
    paired = np.zeros(m, dtype=np.bool_)
    paired[h1[consistent]] = True
    paired[h2[consistent]] = True
    open_face = np.zeros(n_faces, dtype=np.bool_)
    open_face[fid[~paired]] = True
    seam = real & ~consistent
    seam_face = np.zeros(n_faces, dtype=np.bool_)
    seam_face[fid[h1[seam]]] = True
    seam_face[fid[h2[seam]]] = True
    return fid[h1[consistent]], fid[h2[consistent]], open_face, seam_face


def shells_of(n_faces: int, fa: IntArray, fb: IntArray) -> IntArray:
    """A shell label per face (0..n-1, in order of each shell's first face) for the graph of
    faces joined by the pairs (fa, fb): hooking and pointer jumping, vectorized."""
    parent = np.arange(n_faces, dtype=np.int64)
    while fa.size:
        pa, pb = parent[fa], parent[fb]
        lo, hi = np.minimum(pa, pb), np.maximum(pa, pb)
        differ = lo != hi
        if not bool(np.any(differ)):
            break
        np.minimum.at(parent, hi[differ], lo[differ])
        while True:
            jumped = parent[parent]
            if bool(np.array_equal(jumped, parent)):
                break
            parent = jumped
    _, labels = np.unique(parent, return_inverse=True)
    return np.asarray(labels, dtype=np.int64).reshape(-1)
