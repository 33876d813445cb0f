"""Corrupt input through every command: invalid UTF-8 in every kind of string pxr hands
back, a truncated `.usdc`, a `.usdz` whose zip directory lies (issue 14).

Each case must end as findings (exit 0/1) or one line naming the file (exit 2): never a
traceback, an `internal error`, or INT000. The byte patches are written by hand here, so
the expectations do not come from the code under test.
"""

from __future__ import annotations

import json
import struct
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from usdlight.cli import main

BAD = b"\xff\xfe"
"""Two bytes that can never appear in UTF-8 (0xFF and 0xFE are not lead or trail bytes)."""

USDA_CASES = {
    "string_value": b'#usda 1.0\ndef Xform "A" {\n  string s = "ab' + BAD + b'cd"\n}\n',
    "prim_name": b'#usda 1.0\ndef Xform "A' + BAD + b'" {\n}\n',
    "doc": b'#usda 1.0\n(\n  doc = "x' + BAD + b'y"\n)\ndef Xform "A" {\n}\n',
    "asset_path": b'#usda 1.0\ndef Xform "A" {\n  asset a = @tex' + BAD + b".png@\n}\n",
    "custom_data": (
        b'#usda 1.0\ndef Xform "A" (\n  customData = {string k = "v' + BAD + b'"}\n) {\n}\n'
    ),
    "shader_input": (
        b'#usda 1.0\ndef Material "M" {\n  def Shader "S" {\n'
        b'    uniform token info:id = "UsdPreviewSurface"\n'
        b'    string inputs:file = "f' + BAD + b'"\n  }\n}\n'
    ),
}
"""A `.usda` with invalid UTF-8 in each kind of string: USD's text parser rejects them all."""

USDC_MARKS = {
    "prim_name": b"Hqprimname",
    "string_value": b"Jq7sTrVal",
    "doc": b"Dx9Doc",
    "custom_data": b"Cz4Cust",
    "asset_path": b"Ak3Tex",
    "shader_input": b"Sh8Inp",
}
"""Unique strings written into a valid `.usdc` (no shared substrings, so the crate's LZ4
token table keeps each one as literal bytes that can be found and patched)."""


def _write_usdc(path: Path) -> bytes:
    stage = Usd.Stage.CreateInMemory()
    prim = stage.DefinePrim("/" + USDC_MARKS["prim_name"].decode(), "Xform")
    prim.CreateAttribute("s", Sdf.ValueTypeNames.String).Set(USDC_MARKS["string_value"].decode())
    prim.SetDocumentation(USDC_MARKS["doc"].decode())
    prim.SetCustomDataByKey("k", USDC_MARKS["custom_data"].decode())
    tex = USDC_MARKS["asset_path"].decode() + ".png"
    prim.CreateAttribute("a", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(tex))
    root = prim.GetPath()
    UsdShade.Material.Define(stage, root.AppendChild("Mat"))
    shader = UsdShade.Shader.Define(stage, root.AppendChild("Mat").AppendChild("Surf"))
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("file", Sdf.ValueTypeNames.String).Set(USDC_MARKS["shader_input"].decode())
    stage.GetRootLayer().Export(str(path))
    return path.read_bytes()


def _patched_usdc(folder: Path, kind: str) -> Path:
    data = _write_usdc(folder / "valid.usdc")
    mark = USDC_MARKS[kind]
    at = data.find(mark)
    assert at > 0, f"{mark!r} is not a literal in the crate file"
    assert data.count(mark) == 1
    bad = data[: at + 1] + BAD + data[at + 3 :]
    out = folder / f"bad_{kind}.usdc"
    out.write_bytes(bad)
    return out


HUGE_COUNT = 2**40
"""An array count header far larger than any file: USD must not try to allocate it."""

INDEX_COUNT = 4098
"""faceVertexIndices written to the array stage: a count no other field of the file holds."""


def _huge_array_usdc(folder: Path) -> Path:
    """A `.usdc` mesh whose faceVertexIndices count header claims HUGE_COUNT elements."""
    path = folder / "arrays.usdc"
    stage = Usd.Stage.CreateNew(str(path))
    mesh = UsdGeom.Mesh.Define(stage, "/World")
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([i % 7 for i in range(INDEX_COUNT)]))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * (INDEX_COUNT // 3)))
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(i, i % 3, 1.0) for i in range(7)]))
    stage.Save()
    data = bytearray(path.read_bytes())
    at = data.find(struct.pack("<Q", INDEX_COUNT))
    assert at > 0
    struct.pack_into("<Q", data, at, HUGE_COUNT)
    out = folder / "bad_array_count.usdc"
    out.write_bytes(bytes(data))
    return out


def _lying_usdz(folder: Path) -> Path:
    """A `.usdz` whose central directory claims an entry offset past the end of the file."""
    inner = folder / "inner.usda"
    inner.write_text('#usda 1.0\ndef Xform "A" {\n}\n')
    out = folder / "lying.usdz"
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
        zf.write(inner, "inner.usda")
    data = bytearray(out.read_bytes())
    central = data.rfind(b"PK\x01\x02")
    struct.pack_into("<I", data, central + 42, 10_000_000)  # local header offset
    out.write_bytes(bytes(data))
    return out


def _cases(folder: Path) -> dict[str, Path]:
    cases: dict[str, Path] = {}
    for kind, text in USDA_CASES.items():
        path = folder / f"bad_{kind}.usda"
        path.write_bytes(text)
        cases[f"usda-{kind}"] = path
    for kind in USDC_MARKS:
        cases[f"usdc-{kind}"] = _patched_usdc(folder, kind)
    valid = _write_usdc(folder / "whole.usdc")
    cuts = {"8": 8, "88": 88, "half": len(valid) // 2, "end": len(valid) - 16}
    for label, cut in cuts.items():
        path = folder / f"truncated_{label}.usdc"
        path.write_bytes(valid[:cut])
        cases[f"usdc-truncated-{label}"] = path
    cases["usdz-lying-directory"] = _lying_usdz(folder)
    cases["usdc-array-count-huge"] = _huge_array_usdc(folder)
    return cases


CASE_NAMES = (
    [f"usda-{k}" for k in USDA_CASES]
    + [f"usdc-{k}" for k in USDC_MARKS]
    + ["usdc-truncated-8", "usdc-truncated-88", "usdc-truncated-half", "usdc-truncated-end"]
    + ["usdz-lying-directory", "usdc-array-count-huge"]
)


@pytest.fixture(scope="module")
def corrupt(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("corrupt")
    return _cases(folder)


def _check_outcome(code: int, out: str, err: str, path: Path) -> None:
    text = out + err
    assert "Traceback" not in text
    assert "internal error" not in text
    assert "INT000" not in text
    assert "UnicodeDecodeError" not in text
    assert code in (0, 1, 2), code
    if code == 2:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1, err
        assert path.name in lines[0], err


Run = Callable[[list[str]], tuple[int, str, str]]


@pytest.fixture
def run(capsys: pytest.CaptureFixture[str]) -> Run:
    def call(argv: list[str]) -> tuple[int, str, str]:
        code = main(argv)
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return call


@pytest.mark.parametrize("case", CASE_NAMES)
def test_lint_alone_gives_findings_or_one_line(
    corrupt: dict[str, Path], run: Run, case: str
) -> None:
    path = corrupt[case]
    code, out, err = run(["lint", "--format", "json", str(path)])
    _check_outcome(code, out, err, path)
    if code != 2:
        report = json.loads(out)
        codes = {f["code"] for s in report["stages"] for f in s["findings"]}
        unreadable = ("usda-", "usdc-truncated", "usdc-array-count")
        if case.startswith(unreadable):
            # None of these bytes is a stage: the contract's STG001, with a reason.
            assert "STG001" in codes, codes


@pytest.mark.parametrize("case", [c for c in CASE_NAMES if c.startswith("usda-")])
def test_unreadable_usda_reason_is_readable(corrupt: dict[str, Path], run: Run, case: str) -> None:
    path = corrupt[case]
    code, out, _err = run(["lint", "--format", "json", str(path)])
    assert code == 1
    (stage,) = json.loads(out)["stages"]
    (finding,) = [f for f in stage["findings"] if f["code"] == "STG001"]
    # The parser's position and the bad text (as U+FFFD), not a page of C++ templates.
    assert "pegtl" not in finding["message"]
    assert path.name in finding["message"]
    assert "\ufffd" in finding["message"]


HUGE_CASE = "usdc-array-count-huge"

OTHER_COMMAND_CASES = [
    pytest.param(case, command) for case in CASE_NAMES for command in ("normalize", "fix", "render")
]


@pytest.mark.parametrize(("case", "command"), OTHER_COMMAND_CASES)
def test_other_commands(
    corrupt: dict[str, Path], run: Run, tmp_path: Path, case: str, command: str
) -> None:
    path = corrupt[case]
    before = path.read_bytes()
    argv = [command, str(path)]
    if command == "fix":
        argv += ["--output", str(tmp_path / "fix.usda")]
    if command == "render":
        argv += ["--output", str(tmp_path / "render"), "--size", "16x16"]
    code, out, err = run(argv)
    _check_outcome(code, out, err, path)
    assert path.read_bytes() == before


def test_batch_gives_stg001_not_int000(corrupt: dict[str, Path], run: Run) -> None:
    unreadable = ("usda-", "usdc-truncated", HUGE_CASE)
    paths = [str(corrupt[c]) for c in CASE_NAMES if c.startswith(unreadable)]
    code, out, err = run(["lint", "--format", "json", "--jobs", "2", *paths])
    _check_outcome(code, out, err, Path(paths[0]))
    report = json.loads(out)
    assert len(report["stages"]) == len(paths)
    for stage in report["stages"]:
        assert {f["code"] for f in stage["findings"]} == {"STG001"}, stage


# ---------------------------------------------------------------------------------------
# The guard: a file whose bytes are not sound is opened in a child process.

_ABORT_HOOK = """\
import os
import usdlight.stage as _stage
_open = _stage.open_stage
def _abort_on_crash_name(path):
    if "crash" in os.fspath(path):
        os.abort()  # what a segfault inside usd-core looks like from outside
    return _open(path)
_stage.open_stage = _abort_on_crash_name
"""
"""A `sitecustomize` for the guarded child only (its PYTHONPATH): opening a file whose name
has `crash` in it aborts the interpreter, as a crash inside usd-core would."""


def test_opens_without_risk_reads_structure(tmp_path: Path, corrupt: dict[str, Path]) -> None:
    from usdlight.stage import opens_without_risk

    valid = tmp_path / "ok.usdc"
    data = _write_usdc(valid)
    toc_past_end = bytearray(data)
    struct.pack_into("<Q", toc_past_end, 16, len(data) + 1000)  # the TOC offset field
    (tmp_path / "toc.usdc").write_bytes(bytes(toc_past_end))
    (tmp_path / "text.usda").write_bytes(b'#usda 1.0\ndef "A" {}\n')
    (tmp_path / "junk.usd").write_bytes(b"\x00\x01 not a stage at all")
    assert opens_without_risk(valid)
    assert opens_without_risk(tmp_path / "text.usda")
    assert not opens_without_risk(tmp_path / "toc.usdc")
    assert not opens_without_risk(tmp_path / "junk.usd")
    assert not opens_without_risk(corrupt["usdz-lying-directory"])
    assert not opens_without_risk(corrupt["usdc-truncated-half"])


def test_sound_stage_is_not_sent_to_a_child(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, corrupt: dict[str, Path]
) -> None:
    from usdlight import batch
    from usdlight.engine import lint_file

    calls: list[str] = []
    real = batch.lint_in_child

    def spy(path: str, *args: object) -> object:
        calls.append(path)
        return real(path, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(batch, "lint_in_child", spy)
    valid = tmp_path / "ok.usdc"
    _write_usdc(valid)
    lint_file(str(valid))
    assert calls == []
    truncated = str(corrupt["usdc-truncated-half"])
    result = lint_file(truncated)
    assert calls == [truncated]
    assert [f.code for f in result.findings] == ["STG001"]


def test_crash_inside_usd_is_stg001_for_a_single_stage(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, run: Run
) -> None:
    from usdlight import batch

    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(_ABORT_HOOK)
    monkeypatch.setenv("PYTHONPATH", str(hook))
    monkeypatch.setattr(batch._LOCAL, "worker", None, raising=False)  # a fresh child
    stage = tmp_path / "crash_me.usd"
    stage.write_bytes(b"\x00 bytes no reader knows")
    try:
        code, out, err = run(["lint", "--format", "json", str(stage)])
    finally:
        worker = getattr(batch._LOCAL, "worker", None)
        if worker is not None:
            worker.kill()
    _check_outcome(code, out, err, stage)
    assert code == 1
    (result,) = json.loads(out)["stages"]
    (finding,) = result["findings"]
    assert finding["code"] == "STG001"
    assert "SIGABRT" in finding["message"]


def test_pxr_text_decodes_what_the_bindings_could_not(tmp_path: Path) -> None:
    from pxr import Tf

    from usdlight.stage import error_text, pxr_text

    def read() -> str:
        return (b"ok" + BAD + b"end").decode("utf-8")  # what a binding does with bad bytes

    assert pxr_text(read) == "ok\ufffd\ufffdend"
    assert pxr_text(lambda: 42) == "42"
    bad = tmp_path / "bad.usda"
    bad.write_bytes(USDA_CASES["string_value"])
    with pytest.raises(Tf.ErrorException) as raised:
        Usd.Stage.Open(str(bad))
    with pytest.raises(UnicodeDecodeError):
        str(raised.value)  # the bug of issue 14: pxr's own __str__ raises
    text = error_text(raised.value)
    assert "\ufffd\ufffdcd" in text  # the parser quotes the text from the bad byte on
