"""The fuzz suite's mutation corpus: deterministic mutants of the sample stages and the corpus.

Every case is a small folder of files (the entry stage plus anything it names) built in memory
from a fixed seed, so the same `--fuzz-count` gives the same bytes on every run. `plan(count)`
returns the targeted cases (structural `.usdc` truncations and count patches, invalid UTF-8 in
each kind of `.usda` string, deep nesting, cycles, a lying `.usdz`) followed by random byte
mutations (flip, truncate, duplicate run, zero run) until `count` cases exist.
"""

from __future__ import annotations

import random
import re
import struct
import zipfile
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_stages"

SEED = 14
"""The seed of the random mutations (issue 14); case i uses `random.Random(SEED * 1_000_003 + i)`,
so raising `--fuzz-count` keeps the first cases and adds new ones."""

DEEP_LEVELS = 2000
"""Nesting depth of the deep-prim case: the issue's figure, far past any real asset's depth and
past Python's default recursion limit (1000), so a recursive walk of the prims is caught."""

HUGE_COUNTS = (1 << 40, (1 << 63) - 1)
"""Element counts patched into `.usdc` count fields: 2^40 (the issue's figure: 8 TiB of int64,
far larger than the file and than RLIMIT_AS) and the largest int64."""

CORPUS_MAX_BYTES = 300_000
"""Corpus files larger than this are left out: random mutants of big files cost seconds each
and find nothing the small ones do not."""

BAD_UTF8 = b"\xff\xfe\xc3("
"""Invalid UTF-8: two bytes that never start a sequence and a truncated two-byte sequence."""

CRATE_IDENT = b"PXR-USDC"
CRATE_HEADER = struct.Struct("<8s8sq64x")
"""The crate bootstrap: ident, version bytes, TOC offset (int64), 64 reserved bytes (88 bytes)."""
CRATE_SECTION = struct.Struct("<16sqq")
"""One TOC entry: NUL-padded name, start (int64), size (int64); the TOC is a uint64 count first."""


@dataclass
class Case:
    """One mutant: `files` (name -> bytes) written into the case folder; `entry` is the stage."""

    id: str
    entry: str
    files: dict[str, bytes] = field(default_factory=dict)

    def bad_utf8(self) -> bool:
        """True when a text stage of the case does not decode as UTF-8 (the known
        UnicodeDecodeError failure: these are run as regression cases)."""
        for name, data in self.files.items():
            if name.endswith((".usda", ".usd")) and not data.startswith(CRATE_IDENT):
                try:
                    data.decode("utf-8")
                except UnicodeDecodeError:
                    return True
        return False


def crate_sections(data: bytes) -> tuple[int, list[tuple[str, int, int]]]:
    """The TOC offset and (name, start, size) of each section of a `.usdc`, parsed by hand."""
    ident, _version, toc = CRATE_HEADER.unpack_from(data, 0)
    if ident != CRATE_IDENT:
        raise ValueError("not a crate file")
    (count,) = struct.unpack_from("<Q", data, toc)
    out = []
    for i in range(count):
        name, start, size = CRATE_SECTION.unpack_from(data, toc + 8 + i * CRATE_SECTION.size)
        out.append((name.rstrip(b"\0").decode("ascii"), start, size))
    return toc, out


def _sample_files() -> list[Path]:
    return sorted(p for p in SAMPLES.rglob("*") if p.suffix in (".usda", ".usdc") and p.is_file())


def _corpus_files(corpus: Path | None) -> list[Path]:
    if corpus is None or not corpus.is_dir():
        return []
    return sorted(
        p
        for p in corpus.rglob("*")
        if p.suffix in (".usda", ".usdc", ".usdz")
        and p.is_file()
        and not p.is_symlink()
        and p.stat().st_size <= CORPUS_MAX_BYTES
    )


def _usdc_of(text_stage: Path) -> bytes:
    """A sample `.usda` written as a `.usdc` by pxr (the suite's own crate files)."""
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(text_stage))
    out = Path(_scratch()) / (text_stage.stem + ".usdc")
    layer.Export(str(out))
    return out.read_bytes()


def _scratch() -> str:
    import atexit
    import shutil
    import tempfile

    global _SCRATCH
    if _SCRATCH is None:
        _SCRATCH = tempfile.mkdtemp(prefix="usdlight-fuzz-build-")
        atexit.register(shutil.rmtree, _SCRATCH, True)
    return _SCRATCH


_SCRATCH: str | None = None


def _usdz(stage_name: str, stage: bytes) -> bytes:
    """A stored (uncompressed) zip holding one stage: what a `.usdz` is, minus the alignment
    padding (usd-core reads unaligned packages too; the lies below are what matters)."""
    buf = BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr(stage_name, stage)
    return buf.getvalue()


def usdz_lies(data: bytes) -> list[tuple[str, bytes]]:
    """Copies of a `.usdz` whose end-of-central-directory record lies: the directory's offset
    or size, the entry count, and an entry's sizes and local-header offset."""
    eocd = data.rfind(b"PK\x05\x06")
    _cd_size, cd_offset = struct.unpack_from("<II", data, eocd + 12)
    out = []

    def patch(name: str, at: int, fmt: str, value: int) -> None:
        b = bytearray(data)
        struct.pack_into(fmt, b, at, value)
        out.append((name, bytes(b)))

    patch("cd-offset-past-end", eocd + 16, "<I", len(data) + 4096)
    patch("cd-offset-zero", eocd + 16, "<I", 0)
    patch("cd-offset-minus-one", eocd + 16, "<I", max(cd_offset - 1, 0))
    patch("cd-size-huge", eocd + 12, "<I", 0xFFFFFFF0)
    patch("cd-size-zero", eocd + 12, "<I", 0)
    patch("entries-huge", eocd + 10, "<H", 0xFFFF)
    patch("entries-on-disk-zero", eocd + 8, "<H", 0)
    cd = cd_offset
    if data[cd : cd + 4] == b"PK\x01\x02":
        patch("entry-compressed-size-huge", cd + 20, "<I", 0xFFFFFF00)
        patch("entry-uncompressed-size-huge", cd + 24, "<I", 0xFFFFFF00)
        patch("entry-local-offset-past-end", cd + 42, "<I", len(data) + 100)
        patch("entry-name-length-huge", cd + 28, "<H", 0xFFFF)
    if data[:4] == b"PK\x03\x04":
        patch("local-size-huge", 18, "<I", 0xFFFFFF00)
    out.append(("truncated-before-directory", data[:cd_offset]))
    out.append(("directory-only", data[cd_offset:]))
    return out


def crate_cases(name: str, data: bytes) -> list[tuple[str, bytes]]:
    """Truncations at every structural boundary of a `.usdc` and patched counts and offsets."""
    toc, sections = crate_sections(data)
    cuts = {0, 4, 8, 16, 24, CRATE_HEADER.size, toc, toc + 8, len(data) - 1}
    for _n, start, size in sections:
        cuts |= {start, start + 8, start + size // 2, start + size - 1, start + size}
    out = [(f"cut-{c}", data[:c]) for c in sorted(cuts) if 0 <= c < len(data)]

    def patch(label: str, at: int, fmt: str, value: int) -> None:
        b = bytearray(data)
        struct.pack_into(fmt, b, at, value)
        out.append((label, bytes(b)))

    patch("toc-offset-past-end", 16, "<q", len(data) + 1000)
    patch("toc-offset-negative", 16, "<q", -8)
    patch("toc-count-huge", toc, "<Q", HUGE_COUNTS[0])
    for i, (sname, start, size) in enumerate(sections):
        entry = toc + 8 + i * CRATE_SECTION.size
        patch(f"{sname}-start-past-end", entry + 16, "<q", len(data) + 64)
        patch(f"{sname}-size-huge", entry + 24, "<q", HUGE_COUNTS[0])
        for count in HUGE_COUNTS:  # each section opens with a uint64 element count
            if size >= 8:
                patch(f"{sname}-count-{count}", start, "<Q", count)
        if size >= 24:  # compressed sections: count, then sizes of the compressed block
            patch(f"{sname}-compressed-size-huge", start + 16, "<Q", HUGE_COUNTS[0])
    return [(f"{name}-{label}", b) for label, b in out]


def _stage(body: str, head: str = "") -> bytes:
    return f'#usda 1.0\n(\n    defaultPrim = "World"\n{head})\n\n{body}'.encode()


UTF8_KINDS: dict[str, bytes] = {
    "string_value": _stage('def Xform "World"\n{\n    string note = "caf\x00"\n}\n'),
    "prim_name": _stage('def Xform "World"\n{\n    def Xform "ab\x00"\n    {\n    }\n}\n'),
    "layer_metadata": _stage('def Xform "World"\n{\n}\n', '    comment = "x\x00"\n'),
    "prim_metadata": _stage('def Xform "World" (\n    kind = "comp\x00"\n)\n{\n}\n'),
    "doc": _stage('def Xform "World" (\n    doc = "d\x00"\n)\n{\n}\n', '    doc = "l\x00"\n'),
    "asset_path": _stage('def Xform "World"\n{\n    asset tex = @./tex\x00.png@\n}\n'),
    "reference_path": _stage('def Xform "World" (\n    references = @./other\x00.usda@\n)\n{\n}\n'),
    "custom_data": _stage(
        'def Xform "World" (\n    customData = {\n        string note = "c\x00"\n    }\n)\n{\n}\n'
    ),
    "shader_string_input": _stage(
        'def Xform "World"\n{\n    def Material "M"\n    {\n'
        "        token outputs:surface.connect = </World/M/S.outputs:surface>\n"
        '        def Shader "S"\n        {\n'
        '            uniform token info:id = "UsdPreviewSurface"\n'
        '            string inputs:note = "s\x00"\n'
        "            token outputs:surface\n        }\n    }\n}\n"
    ),
    "token_value": _stage('def Xform "World"\n{\n    token t = "tok\x00"\n}\n'),
    "attribute_name": _stage('def Xform "World"\n{\n    float ab\x00c = 1\n}\n'),
}
"""One `.usda` per kind of string the issue lists, the NUL marking where BAD_UTF8 goes."""


def _structural() -> list[Case]:
    cases = []
    for kind, text in UTF8_KINDS.items():
        cases.append(
            Case(f"utf8-{kind}", "stage.usda", {"stage.usda": text.replace(b"\x00", BAD_UTF8)})
        )
    deep = ["#usda 1.0\n"]
    for i in range(DEEP_LEVELS):
        deep.append(f'{" " * 0}def Xform "L{i}"\n{{\n')
    deep.append(
        'def Mesh "Leaf"\n{\n    point3f[] points = [(0,0,0),(1,0,0),(0,1,0)]\n'
        "    int[] faceVertexCounts = [3]\n    int[] faceVertexIndices = [0,1,2]\n}\n"
    )
    deep.append("}\n" * DEEP_LEVELS)
    cases.append(Case("deep-nesting", "deep.usda", {"deep.usda": "".join(deep).encode()}))
    cases.append(
        Case(
            "reference-cycle",
            "a.usda",
            {
                "a.usda": _stage('def Xform "World" (\n    references = @./b.usda@\n)\n{\n}\n'),
                "b.usda": _stage('def Xform "World" (\n    references = @./a.usda@\n)\n{\n}\n'),
            },
        )
    )
    cases.append(
        Case(
            "reference-self",
            "a.usda",
            {"a.usda": _stage('def Xform "World" (\n    references = @./a.usda@\n)\n{\n}\n')},
        )
    )
    cases.append(
        Case(
            "sublayer-self",
            "self.usda",
            {"self.usda": _stage('def Xform "World"\n{\n}\n', "    subLayers = [@./self.usda@]\n")},
        )
    )
    cases.append(
        Case(
            "sublayer-cycle",
            "a.usda",
            {
                "a.usda": _stage('def Xform "World"\n{\n}\n', "    subLayers = [@./b.usda@]\n"),
                "b.usda": _stage("", "    subLayers = [@./a.usda@]\n"),
            },
        )
    )
    cases.append(
        Case(
            "huge-array-text",
            "huge.usda",
            {
                "huge.usda": _stage(
                    'def Mesh "World"\n{\n    int[] faceVertexCounts = [3]\n'
                    "    int[] faceVertexIndices = [0, 1, 2]\n"
                    f"    point3f[] points = [(0,0,0), (1,0,0), (0,1,0)]\n"
                    f"    int[] a = [{', '.join(['1'] * 100)}]\n}}\n"
                )
            },
        )
    )
    return cases


def _sources(corpus: Path | None) -> list[tuple[str, bytes]]:
    """(label, bytes) of every stage the random mutations start from."""
    out = []
    for p in _sample_files():
        out.append((str(p.relative_to(SAMPLES)).replace("/", "_"), p.read_bytes()))
    for p in _corpus_files(corpus):
        out.append(("corpus_" + str(p.relative_to(corpus)).replace("/", "_"), p.read_bytes()))
    return out


def _crates(corpus: Path | None) -> list[tuple[str, bytes]]:
    crates = [
        (p.stem, _usdc_of(p))
        for p in (SAMPLES / "clean" / "showcase.usda", SAMPLES / "clean" / "minimal_triangle.usda")
    ]
    for p in _corpus_files(corpus):
        if p.suffix == ".usdc" and p.read_bytes()[:8] == CRATE_IDENT:
            crates.append(("corpus_" + p.stem, p.read_bytes()))
    return crates


ARRAY_COUNTS = (4098, 1366, 1031, 523)
"""Element counts of the mesh's faceVertexIndices (compressed int[]), faceVertexCounts, points
(point3f[]) and a string[]: numbers few other uint64s of that small file equal, so each
array's count header is found by value (every match is patched, one case each)."""


def array_crate_cases() -> list[tuple[str, bytes]]:
    """A `.usdc` mesh whose arrays' uint64 count headers are patched, one at a time, to claim
    HUGE_COUNTS elements (2^40: far larger than the file) or one element too many."""
    from pxr import Gf, Sdf, Usd, UsdGeom, Vt

    path = Path(_scratch()) / "arrays.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/World")
    indices, faces, points, strings = ARRAY_COUNTS
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([i % points for i in range(indices)]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * faces))
    mesh.CreatePointsAttr(
        Vt.Vec3fArray([Gf.Vec3f(i * 0.5, (i % 7) * 1.25, 2.0) for i in range(points)])
    )
    mesh.GetPrim().CreateAttribute("notes", Sdf.ValueTypeNames.StringArray).Set(
        Vt.StringArray([f"x{i}" for i in range(strings)])
    )
    stage.GetRootLayer().defaultPrim = "World"
    stage.Save()
    data = path.read_bytes()
    out = [("arrays-clean", data)]
    for n in ARRAY_COUNTS:
        needle = struct.pack("<Q", n)
        at = data.find(needle)
        while at >= 0:
            for count in (*HUGE_COUNTS, n + 1):
                b = bytearray(data)
                struct.pack_into("<Q", b, at, count)
                out.append((f"arrays-count{n}-at{at}-claims{count}", bytes(b)))
            at = data.find(needle, at + 1)
    return out


def _mutate(rng: random.Random, data: bytes) -> tuple[str, bytes]:
    kind = rng.choice(("flip", "truncate", "duplicate", "zero", "flip"))
    b = bytearray(data)
    n = max(len(b), 1)
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            if b:
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    elif kind == "truncate":
        del b[rng.randrange(n) :]
    else:
        start = rng.randrange(n)
        run = rng.randint(1, 256)
        if kind == "duplicate":
            b[start:start] = b[start : start + run]
        else:
            b[start : start + run] = bytes(len(b[start : start + run]))
    return kind, bytes(b)


def plan(count: int, corpus: Path | None) -> list[Case]:
    """The first `count` cases: every targeted case first (always all of them), then random
    mutants of the sources, round-robin so small counts still touch every source."""
    cases = _structural()
    for label, crate in _crates(corpus):
        for name, data in crate_cases(label, crate):
            cases.append(Case(f"usdc-{name}", "stage.usdc", {"stage.usdc": data}))
    for name, data in array_crate_cases():
        cases.append(Case(f"usdc-{name}", "stage.usdc", {"stage.usdc": data}))
    zips = [
        ("minimal", _usdz("minimal.usda", (SAMPLES / "clean/minimal_triangle.usda").read_bytes()))
    ]
    zips += [
        ("corpus_" + p.stem, p.read_bytes()) for p in _corpus_files(corpus) if p.suffix == ".usdz"
    ]
    for label, z in zips:
        for name, data in usdz_lies(z):
            cases.append(Case(f"usdz-{label}-{name}", "stage.usdz", {"stage.usdz": data}))
    sources = _sources(corpus)
    i = 0
    while len(cases) < count:
        label, data = sources[i % len(sources)]
        rng = random.Random(SEED * 1_000_003 + i)
        kind, mutant = _mutate(rng, data)
        suffix = Path(label).suffix
        cases.append(
            Case(f"rand{i:05d}-{kind}-{label}", "stage" + suffix, {"stage" + suffix: mutant})
        )
        i += 1
    return cases


KNOWN_BUGS: dict[str, str] = {}
"""Case ids (regexes) that fail today because of a bug outside the suite, with the reason:
they run as strict xfails, so the day the bug is fixed they fail until removed here. Empty:
the cases this suite found (array count headers claiming 2^40 elements, a flipped
material:binding, a broken LZ4 block) pass since stage.values_read."""


def known_bug(case_id: str) -> str | None:
    """The KNOWN_BUGS reason of a case, or None."""
    for pattern, reason in KNOWN_BUGS.items():
        if re.match(pattern, case_id):
            return reason
    return None


_PLANS: dict[tuple[int, str], list[Case]] = {}


def cached_plan(count: int, corpus: Path | None) -> list[Case]:
    """`plan`, built once per process (collection and the fixtures share it)."""
    key = (count, str(corpus))
    if key not in _PLANS:
        _PLANS[key] = plan(count, corpus)
    return _PLANS[key]
