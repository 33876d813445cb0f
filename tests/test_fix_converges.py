"""`usdlight fix` converges: lint of its output never reports more, or a new code, than lint of
the stage; the normals it writes are unit and face outward; the three kinds of flipped faces
(a few faces, a whole mesh or shell wound against its normals, a folded sliver) are told apart.

The property test builds random meshes (grids, closed UV spheres, tori and subdivided cubes,
with mixed face sizes) with planted defects, writes them as .usda text (no usdlight code
involved), and checks each against facts known from the construction: "outward" is the
analytic direction (the sphere's radius, the torus' tube radius, the cube face's axis, the
height field's upward normal), never anything usdlight computes.
"""

from __future__ import annotations

import collections
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import CORPUS, SAMPLES, corpus_or_skip
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from usdlight.cli import main
from usdlight.engine import lint_file
from usdlight.findings import Finding
from usdlight.fix import fix_stage
from usdlight.stage import STAGE_SUFFIXES

# --------------------------------------------------------------------------- meshes


@dataclass
class Shape:
    points: np.ndarray  # (n, 3) float64
    counts: list[int]
    indices: list[int]
    point_normals: np.ndarray | None  # (n, 3) analytic smooth normals, where they exist
    corner_out: np.ndarray  # (n_corners, 3) the analytic outside at each corner
    closed: bool


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _quads_to_mixed(
    counts: list[int], indices: list[int], split: set[int]
) -> tuple[list[int], list[int]]:
    """Split the quads whose face number is in `split` into two triangles (same winding)."""
    out_c, out_i, at = [], [], 0
    for f, c in enumerate(counts):
        face = indices[at : at + c]
        at += c
        if c == 4 and f in split:
            out_c += [3, 3]
            out_i += [face[0], face[1], face[2], face[0], face[2], face[3]]
        else:
            out_c.append(c)
            out_i += face
    return out_c, out_i


def _corners_from_points(indices: list[int], point_normals: np.ndarray) -> np.ndarray:
    return point_normals[np.asarray(indices)]


def grid(nx: int, ny: int, split: set[int]) -> Shape:
    """A height field z = 0.3 sin(x/2) cos(y/2), counter-clockwise seen from +Z (open)."""
    xs, ys = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0))
    z = 0.3 * np.sin(xs / 2) * np.cos(ys / 2)
    pts = np.stack([xs.ravel(), ys.ravel(), z.ravel()], axis=1)
    dzdx = (0.15 * np.cos(xs / 2) * np.cos(ys / 2)).ravel()
    dzdy = (-0.15 * np.sin(xs / 2) * np.sin(ys / 2)).ravel()
    normals = _unit(np.stack([-dzdx, -dzdy, np.ones_like(dzdx)], axis=1))
    counts, indices = [], []
    for y in range(ny):
        for x in range(nx):
            a = y * (nx + 1) + x
            counts.append(4)
            indices += [a, a + 1, a + nx + 2, a + nx + 1]
    counts, indices = _quads_to_mixed(counts, indices, split)
    return Shape(pts, counts, indices, normals, _corners_from_points(indices, normals), False)


def sphere(rings: int, segments: int) -> Shape:
    """A unit UV sphere wound outward: triangle fans at the poles, quads between (closed)."""
    pts = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        t = math.pi * i / rings
        pts += [(math.sin(t) * math.cos(2 * math.pi * j / segments),
                 math.sin(t) * math.sin(2 * math.pi * j / segments), math.cos(t))
                for j in range(segments)]  # fmt: skip
    pts.append((0.0, 0.0, -1.0))
    south = len(pts) - 1

    def r(i: int, j: int) -> int:
        return 1 + (i - 1) * segments + j % segments

    counts, indices = [], []
    for j in range(segments):
        counts.append(3)
        indices += [0, r(1, j), r(1, j + 1)]
    for i in range(1, rings - 1):
        for j in range(segments):
            counts.append(4)
            indices += [r(i, j), r(i + 1, j), r(i + 1, j + 1), r(i, j + 1)]
    for j in range(segments):
        counts.append(3)
        indices += [south, r(rings - 1, j + 1), r(rings - 1, j)]
    p = np.array(pts)
    return Shape(p, counts, indices, p.copy(), _corners_from_points(indices, p), True)


def torus(nu: int, nv: int, split: set[int]) -> Shape:
    """A torus (core radius 2, tube 0.7) of quads, some split into triangles (closed)."""
    big, small = 2.0, 0.7
    u = 2 * math.pi * np.arange(nu) / nu
    v = 2 * math.pi * np.arange(nv) / nv
    uu, vv = np.meshgrid(u, v, indexing="ij")
    core = np.stack([big * np.cos(uu), big * np.sin(uu), np.zeros_like(uu)], axis=-1)
    tube = np.stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], axis=-1)
    pts = (core + small * tube).reshape(-1, 3)
    normals = tube.reshape(-1, 3)
    counts, indices = [], []
    for i in range(nu):
        for j in range(nv):
            a, b = i * nv + j, ((i + 1) % nu) * nv + j
            c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
            counts.append(4)
            indices += [a, b, c, d]
    counts, indices = _quads_to_mixed(counts, indices, split)
    return Shape(pts, counts, indices, normals, _corners_from_points(indices, normals), True)


def cube(n: int) -> Shape:
    """A cube of side 2 with every side split into n x n quads, welded, wound outward."""
    key: dict[tuple[int, int, int], int] = {}
    pts: list[tuple[float, float, float]] = []
    counts, indices, out = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_ax, v_ax = (axis + 1) % 3, (axis + 2) % 3
            if sign < 0:
                u_ax, v_ax = v_ax, u_ax
            normal = np.zeros(3)
            normal[axis] = sign

            def at(i: int, j: int, axis: int = axis, sign: float = sign, u_ax: int = u_ax,
                   v_ax: int = v_ax) -> int:  # fmt: skip
                q = [0, 0, 0]
                q[axis] = int(sign) * n
                q[u_ax] = 2 * i - n
                q[v_ax] = 2 * j - n
                t = (q[0], q[1], q[2])
                if t not in key:
                    key[t] = len(pts)
                    pts.append((t[0] / n, t[1] / n, t[2] / n))
                return key[t]

            for i in range(n):
                for j in range(n):
                    counts.append(4)
                    indices += [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]
                    out += [normal] * 4
    return Shape(np.array(pts), counts, indices, None, np.array(out), True)


# --------------------------------------------------------------------------- planting


@dataclass
class Planted:
    text: str
    shape: Shape
    interpolation: str
    wound_against: bool
    """The winding (with orientation) points inward / down: the winding is at fault."""
    times: tuple[float, ...] | None


def _faces_of(counts: list[int]) -> np.ndarray:
    return np.repeat(np.arange(len(counts)), counts)


def _fmt(values: np.ndarray) -> str:
    rows = []
    for row in np.asarray(values, dtype=np.float64).reshape(-1, 3):
        rows.append("(" + ", ".join("nan" if math.isnan(x) else f"{x:.9g}" for x in row) + ")")
    return "[" + ", ".join(rows) + "]"


def plant(shape: Shape, interpolation: str, defects: frozenset[str], rng: np.random.Generator,
          ) -> Planted:  # fmt: skip
    counts, indices = list(shape.counts), list(shape.indices)
    points = shape.points.copy()
    corner_out = shape.corner_out.copy()
    point_normals = shape.point_normals.copy() if shape.point_normals is not None else None
    n_faces = len(counts)
    # extra faces: a zero-area triangle on an edge, a sliver folded back over its face
    for kind in ("zero_area", "sliver"):
        if kind not in defects:
            continue
        f = int(rng.integers(n_faces))
        start = int(np.sum(counts[:f]))
        a, b = indices[start], indices[start + 1]
        mid = 0.5 * (points[a] + points[b])
        if kind == "zero_area":
            m_point = mid
        else:  # towards the face's inside, 1e-4 of the edge: (b, a, m) faces away from it
            inside = points[indices[start + 2]] - mid
            m_point = mid + 1e-4 * inside
        points = np.vstack([points, m_point])
        m = points.shape[0] - 1
        counts.append(3)
        face = [b, a, m] if kind == "sliver" else [a, m, b]
        indices += face
        parent = corner_out[start].copy()
        if point_normals is not None:  # each point keeps its own (the new one its face's)
            point_normals = np.vstack([point_normals, parent])
            corner_out = np.vstack([corner_out, point_normals[face]])
        else:
            corner_out = np.vstack([corner_out, np.repeat(parent[None], 3, axis=0)])
    n_faces = len(counts)
    fid = _faces_of(counts)
    if interpolation == "vertex":
        assert point_normals is not None
        values = point_normals.copy()
    elif interpolation == "uniform":
        starts = np.cumsum([0, *counts[:-1]])
        values = corner_out[starts].copy()
    else:
        values = corner_out.copy()

    def elements_of(faces: np.ndarray) -> np.ndarray:
        if interpolation == "uniform":
            return faces
        if interpolation == "vertex":
            return np.unique(np.asarray(indices)[np.isin(fid, faces)])
        return np.flatnonzero(np.isin(fid, faces))

    k = max(1, values.shape[0] // 15)
    if "scaled" in defects:
        pick = rng.choice(values.shape[0], size=k, replace=False)
        values[pick] *= rng.choice([0.25, 0.5, 2.0, 4.0], size=k)[:, None]
    if "zero" in defects:
        values[rng.choice(values.shape[0], size=k, replace=False)] = 0.0
    if "nan" in defects:
        values[rng.choice(values.shape[0], size=k, replace=False), 0] = np.nan
    picked: list[int] = []
    if "flip_few" in defects:  # whole faces, touching at most 10 % of the corners
        for f in rng.permutation(len(shape.counts))[: max(1, len(shape.counts) // 20)]:
            trial = np.array([*picked, int(f)])
            touched = np.isin(fid, trial) if interpolation != "vertex" else np.isin(
                np.asarray(indices), np.asarray(indices)[np.isin(fid, trial)])  # fmt: skip
            if np.count_nonzero(touched) > 0.1 * len(indices):
                break
            picked.append(int(f))
        values[elements_of(np.array(picked, dtype=int))] *= -1.0
    left = "left_handed" in defects
    wound_against = "reversed_winding" in defects
    if wound_against != left:  # reverse every face's corners (and their face-varying normals)
        order, at = [], 0
        for c in counts:
            order += list(range(at + c - 1, at - 1, -1))
            at += c
        indices = [indices[i] for i in order]
        if interpolation == "faceVarying":
            values = values[order]
        corner_out = corner_out[order]
    if "reversed_faces" in defects:  # a few other faces wound the other way, normals kept
        at = np.cumsum([0, *counts[:-1]])
        others = np.setdiff1d(np.arange(len(shape.counts)), picked)
        for f in rng.choice(others, size=min(others.size, max(1, len(shape.counts) // 25)),
                            replace=False):  # fmt: skip
            span = np.arange(at[f], at[f] + counts[f])
            indices_arr = np.asarray(indices)
            indices_arr[span] = indices_arr[span[::-1]]
            indices = indices_arr.tolist()
            corner_out[span] = corner_out[span[::-1]]
            if interpolation == "faceVarying":
                values[span] = values[span[::-1]]
    if "wrong_count" in defects:
        values = values[:-1]
    times = (1.0, 2.0) if "time_samples" in defects else None
    lines = ["#usda 1.0", "(", '    upAxis = "Z"', "    metersPerUnit = 1", ")",
             'def Mesh "M"', "{", '    uniform token subdivisionScheme = "none"',
             f"    int[] faceVertexCounts = {counts}", f"    int[] faceVertexIndices = {indices}",
             f"    point3f[] points = {_fmt(points)}"]  # fmt: skip
    if left:
        lines.append('    uniform token orientation = "leftHanded"')
    if "mirrored" in defects:
        lines += ["    float3 xformOp:scale = (-1, 1, 1)",
                  '    uniform token[] xformOpOrder = ["xformOp:scale"]']  # fmt: skip
    if times is None:
        lines.append(f"    normal3f[] primvars:normals = {_fmt(values)} (")
    else:
        samples = ", ".join(f"{t:g}: {_fmt(values)}" for t in times)
        lines.append(f"    normal3f[] primvars:normals.timeSamples = {{{samples}}}")
        lines.append("    normal3f[] primvars:normals (")
    lines += [f'        interpolation = "{interpolation}"', "    )", "}", ""]
    shape = Shape(points, counts, indices, point_normals, corner_out, shape.closed)
    return Planted("\n".join(lines), shape, interpolation, wound_against, times)


# --------------------------------------------------------------------------- properties


def _counts(findings: tuple[Finding, ...]) -> tuple[collections.Counter[str], dict[Any, int]]:
    per_code = collections.Counter(f.code for f in findings)
    amount = {}
    for f in findings:
        key = (f.code, f.location.prim)
        amount[key] = amount.get(key, 0) + int((f.data or {}).get("count", 1))
    return per_code, amount


def assert_converges(before: tuple[Finding, ...], after: tuple[Finding, ...]) -> None:
    codes_before, amount_before = _counts(before)
    codes_after, amount_after = _counts(after)
    assert set(codes_after) <= set(codes_before), (codes_before, codes_after)
    for code, n in codes_after.items():
        assert n <= codes_before[code], (code, codes_before, codes_after)
    for key, n in amount_after.items():
        assert n <= amount_before.get(key, 0), (key, amount_before, amount_after)


def _composed_normals(path: Path, time: float | None) -> tuple[np.ndarray, str]:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    primvar = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/M")).GetPrimvar("normals")
    values = primvar.ComputeFlattened(Usd.TimeCode(time) if time is not None
                                      else Usd.TimeCode.EarliestTime())  # fmt: skip
    return np.asarray(values, dtype=np.float64), primvar.GetInterpolation()


def _written(path: Path) -> bool:
    """Whether the override layer authors normals on /M."""
    return "primvars:normals" in path.read_text()


def _to_corners(values: np.ndarray, interpolation: str, shape: Shape) -> np.ndarray:
    if interpolation == "faceVarying":
        return values
    if interpolation in ("vertex", "varying"):
        return values[np.asarray(shape.indices)]
    if interpolation == "uniform":
        return values[_faces_of(shape.counts)]
    return np.repeat(values[:1], len(shape.indices), axis=0)


def assert_unit_and_outward(path: Path, planted: Planted, time: float | None,
                            outward: bool) -> None:  # fmt: skip
    values, interpolation = _composed_normals(path, time)
    if _written(path):
        assert np.all(np.isfinite(values))
        np.testing.assert_allclose(np.linalg.norm(values, axis=1), 1.0, atol=1e-3)
    if not outward:
        return
    corners = _to_corners(values, interpolation, planted.shape)
    dots = np.einsum("ij,ij->i", _unit(corners), planted.shape.corner_out)
    assert np.all(dots > 0.0), np.flatnonzero(~(dots > 0.0))[:10]


SHAPES = st.one_of(
    st.builds(lambda nx, ny, s: ("grid", grid(nx, ny, s)), st.integers(2, 7), st.integers(2, 6),
              st.sets(st.integers(0, 40), max_size=12)),
    st.builds(lambda r, s: ("sphere", sphere(r, s)), st.integers(3, 7), st.integers(5, 12)),
    st.builds(lambda u, v, s: ("torus", torus(u, v, s)), st.integers(6, 12), st.integers(4, 8),
              st.sets(st.integers(0, 90), max_size=20)),
    st.builds(lambda n: ("cube", cube(n)), st.integers(1, 3)),
)  # fmt: skip
DEFECTS = (
    "scaled", "zero", "nan", "flip_few", "reversed_winding", "reversed_faces", "wrong_count",
    "zero_area", "sliver", "left_handed", "mirrored", "time_samples",
)  # fmt: skip


@settings(max_examples=400, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
@given(
    named=SHAPES,
    interpolation=st.sampled_from(["faceVarying", "vertex", "uniform"]),
    defects=st.frozensets(st.sampled_from(DEFECTS), min_size=1, max_size=4),
    seed=st.integers(0, 2**16),
)
def test_fix_never_reports_more_and_repairs_outward(
    named: tuple[str, Shape], interpolation: str, defects: frozenset[str], seed: int
) -> None:
    name, shape = named
    if interpolation == "vertex" and shape.point_normals is None:
        interpolation = "faceVarying"  # a cube's flat sides have no smooth point normals
    if interpolation == "uniform" and name != "cube":
        interpolation = "faceVarying"
    planted = plant(shape, interpolation, defects, np.random.default_rng(seed))
    with tempfile.TemporaryDirectory() as folder:
        src, out, flip = Path(folder, "src.usda"), Path(folder, "fix.usda"), Path(folder, "f.usda")
        src.write_text(planted.text)
        times = planted.times or (None,)
        fix_stage(str(src), str(out))
        for t in times:
            before = lint_file(str(src), time=t).findings
            assert not [f for f in before if f.code in ("INT000", "STG001", "STG002")]
            assert_converges(before, lint_file(str(out), time=t).findings)
            # outward, against the construction: every normal once the fault is not the
            # winding's (a winding at fault keeps its normals: see the --flip-orientation
            # run). A face wound against its neighbours (GEO309) whose normals are broken or
            # unusable (wrong count) has only its winding to go by: a normal on the
            # neighbours' side would be a flipped face lint did not report before
            blind = "reversed_faces" in defects and bool(defects & {"wrong_count", "zero", "nan"})
            assert_unit_and_outward(out, planted, t,
                                    outward=not planted.wound_against and not blind)  # fmt: skip
        if planted.wound_against:
            fix_stage(str(src), str(flip), flip_orientation=True)
            for t in times:
                before = lint_file(str(src), time=t).findings
                assert_converges(before, lint_file(str(flip), time=t).findings)
                # a time-sampled mesh is not flipped (see fix.py): only its samples repaired;
                # a flip lint would report more of is not made (the fix says why)
                flipped = "orientation" in flip.read_text()
                assert_unit_and_outward(flip, planted, t, outward=flipped and not blind
                                        and "wrong_count" not in defects)  # fmt: skip


# --------------------------------------------------------------------------- the three cases


def _lint_data(path: Path, code: str) -> dict[str, Any]:
    (finding,) = [f for f in lint_file(str(path)).findings if f.code == code]
    return dict(finding.data or {})


def test_a_few_flipped_faces_are_the_normals_fault(tmp_path: Path) -> None:
    """Three of 288 faces of a closed sphere: repaired, and they now face outward."""
    src = SAMPLES / "geo/bad_few_faces_flipped.usda"
    data = _lint_data(src, "GEO304")
    assert (data["count"], data["likely_cause"], data["whole_mesh"]) == (3, "normals", False)
    out = tmp_path / "fix.usda"
    result = fix_stage(str(src), str(out))
    assert result.repaired["/World/Ball"].codes == ("GEO304",)
    assert not [f for f in lint_file(str(out)).findings if f.code.startswith("GEO")]
    values = _composed_ball(out)
    points = _composed_ball(out, "points")
    fvi = _composed_ball(out, "faceVertexIndices").astype(int)
    assert np.all(np.einsum("ij,ij->i", values, points[fvi]) > 0.9)  # outward: along the radius


def _composed_ball(path: Path, name: str = "normals") -> np.ndarray:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    prim = stage.GetPrimAtPath("/World/Ball")
    if name == "normals":
        return np.asarray(UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").Get(), dtype=float)
    return np.asarray(prim.GetAttribute(name).Get(), dtype=float)


def test_inside_out_normals_on_a_closed_shell_are_the_normals_fault(tmp_path: Path) -> None:
    """Every face flipped, but the winding encloses a positive volume: the normals are
    wrong, and the repair turns them outward."""
    src = SAMPLES / "geo/bad_inside_out_normals.usda"
    data = _lint_data(src, "GEO304")
    assert (data["count"], data["total"], data["likely_cause"]) == (288, 288, "normals")
    out = tmp_path / "fix.usda"
    fix_stage(str(src), str(out))
    assert lint_file(str(out)).findings == ()
    values, points = _composed_ball(out), _composed_ball(out, "points")
    fvi = _composed_ball(out, "faceVertexIndices").astype(int)
    assert np.all(np.einsum("ij,ij->i", values, points[fvi]) > 0.9)


def test_a_mesh_wound_against_its_normals_keeps_them(tmp_path: Path) -> None:
    """The 3,720-face leftHanded terrain: GEO304 blames the winding, fix leaves the normals
    (upward, as authored) and says why; --flip-orientation writes orientation and nothing
    else, and then lint is clean."""
    src = SAMPLES / "geo/bad_winding_left_handed.usda"
    data = _lint_data(src, "GEO304")
    assert (data["count"], data["likely_cause"], data["whole_mesh"]) == (3720, "winding", True)
    assert data["winding_faces"] == 3720

    out = tmp_path / "fix.usda"
    result = fix_stage(str(src), str(out))
    assert result.repaired == {}
    assert "winding is the likely fault" in result.notes["/World/Terrain"][0]
    assert "normals" not in out.read_text().split("over")[-1]  # nothing authored on the mesh
    assert_converges(lint_file(str(src)).findings, lint_file(str(out)).findings)

    flipped = tmp_path / "flipped.usda"
    assert main(["fix", str(src), "--output", str(flipped), "--flip-orientation"]) == 0
    text = flipped.read_text()
    assert 'uniform token orientation = "rightHanded"' in text
    assert "normals" not in text.split('over "Terrain"')[1]  # orientation and nothing else
    assert lint_file(str(flipped)).findings == ()


def test_one_reversed_shell_is_not_fixed_by_flipping_the_mesh(tmp_path: Path) -> None:
    """Two cubes, the second wound inward: the winding of one shell is at fault; flipping
    orientation would break the other, so even --flip-orientation leaves the mesh alone."""
    src = SAMPLES / "geo/bad_reversed_shell.usda"
    data = _lint_data(src, "GEO304")
    assert (data["count"], data["likely_cause"], data["reversed_shells"], data["shells"],
            data["whole_mesh"]) == (6, "winding", 1, 2, False)  # fmt: skip
    result = fix_stage(str(src), str(tmp_path / "fix.usda"), flip_orientation=True)
    assert result.repaired == {}
    assert "reverse those shells' winding" in result.notes["/World/Crates"][0]


def test_a_folded_sliver_is_reported_and_no_normal_is_taken_from_it(tmp_path: Path) -> None:
    """GEO315 names the sliver (face 16); the zero normal at its corner is repaired to the
    floor's +Z (the sliver's own normal is -Z), and GEO315 stays (geometry, not normals)."""
    src = SAMPLES / "geo/bad_folded_sliver.usda"
    data = _lint_data(src, "GEO315")
    assert (data["count"], data["first_indices"]) == (1, [16])
    out = tmp_path / "fix.usda"
    fix_stage(str(src), str(out))
    assert [f.code for f in lint_file(str(out)).findings] == ["GEO315"]
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(out))
    prim = stage.GetPrimAtPath("/World/Floor")
    values = np.asarray(UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").Get(), dtype=float)
    np.testing.assert_allclose(values, np.tile([0.0, 0.0, 1.0], (values.shape[0], 1)), atol=1e-6)


def test_zero_area_faces_never_get_zero_normals(tmp_path: Path) -> None:
    """Points only zero-area faces use, and an unused point: their zero normals become +Z
    (the neighbours' average; the dominant direction for the unused point), never zero."""
    src = SAMPLES / "geo/bad_zero_area_zero_normals.usda"
    assert _lint_data(src, "GEO302")["zero_length"] == 5
    out = tmp_path / "fix.usda"
    fix_stage(str(src), str(out))
    assert_converges(lint_file(str(src)).findings, lint_file(str(out)).findings)
    assert "GEO302" not in {f.code for f in lint_file(str(out)).findings}
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(out))
    prim = stage.GetPrimAtPath("/World/Floor")
    values = np.asarray(UsdGeom.PrimvarsAPI(prim).GetPrimvar("normals").Get(), dtype=float)
    np.testing.assert_allclose(values, np.tile([0.0, 0.0, 1.0], (values.shape[0], 1)), atol=1e-6)


# --------------------------------------------------------------------------- the corpus


def _corpus_stages() -> list[Path]:
    root = corpus_or_skip()
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in STAGE_SUFFIXES)


@pytest.mark.corpus
def test_fix_converges_on_every_corpus_stage(tmp_path: Path) -> None:
    """Every stage file of the corpus (entry stages and the layers they use, opened alone):
    lint of the override never has more findings, more of a code's count, or a new code
    than lint of the source, and every normal it writes is unit and finite."""
    stages = _corpus_stages()
    assert stages, f"no stage files under {CORPUS}"
    failures = []
    for i, stage in enumerate(stages):
        before = lint_file(str(stage)).findings
        if any(f.code == "STG001" for f in before):
            continue  # not a readable stage: nothing to fix
        out = tmp_path / f"fix{i}.usda"
        fix_stage(str(stage), str(out))
        try:
            assert_converges(before, lint_file(str(out)).findings)
        except AssertionError as exc:
            failures.append(f"{stage.relative_to(CORPUS)}: {exc}")
        _assert_written_normals_unit(out, failures, stage)
    assert failures == []


def _assert_written_normals_unit(out: Path, failures: list[str], stage: Path) -> None:
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(out))
    bad: list[str] = []

    def visit(path: Any) -> None:
        if path.name != "primvars:normals":
            return
        spec = layer.GetAttributeAtPath(path)
        values = [spec.default] if spec.HasDefaultValue() else []
        values += [layer.QueryTimeSample(path, t) for t in layer.ListTimeSamplesForPath(path)]
        for v in values:
            a = np.asarray(v, dtype=np.float64).reshape(-1, 3)
            unit = np.allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-3)
            if a.size and not (np.all(np.isfinite(a)) and unit):
                bad.append(str(path))

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    if bad:
        failures.append(f"{stage.relative_to(CORPUS)}: non-unit normals written at {bad}")
