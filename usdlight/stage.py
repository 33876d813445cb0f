"""Opening stages: the pxr I/O boundary.

USD reports trouble three ways: a raised `Tf.ErrorException` (the file is not a stage),
composition errors kept on the stage (missing sublayers, references, payloads), and Tf
diagnostics printed to stderr. Here all three become data: `StageOpenError` for the first,
`Diagnostic` records for the others, and nothing is printed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import re
import sys
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from pxr import Sdf, Tf, Usd

from usdlight.scene.model import Diagnostic

STAGE_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
"""File name endings that name a USD stage (case-insensitive)."""


class StageOpenError(Exception):
    """A file exists but USD cannot open it as a stage. `reason` is one line."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


@dataclass(frozen=True)
class OpenedStage:
    """A stage that opened, with what USD said while opening it."""

    stage: Usd.Stage
    path: str
    diagnostics: tuple[Diagnostic, ...]


def pxr_text(read: Callable[[], object]) -> str:
    """`str(read())` for a string read from pxr, never raising on invalid UTF-8.

    pxr's Python bindings turn a C++ std::string into a Python str as strict UTF-8, so a
    corrupt file's bytes (a prim name, a string value, a doc string, an asset path, an error
    message quoting the bad line) raise UnicodeDecodeError *while being read*. The error
    carries the whole raw string, so it is decoded here with replacement characters (U+FFFD):
    the text stays readable and a finding can quote it. This is the one place that does it.
    """
    try:
        return str(read())
    except UnicodeDecodeError as exc:
        raw = exc.object
        return bytes(raw).decode("utf-8", "replace") if raw else "\ufffd"


def pxr_str(obj: object) -> str:
    """`str(obj)` for a pxr object (an Sdf.Path, a composition error, a token), never raising
    on invalid UTF-8: see `pxr_text`."""
    return pxr_text(lambda: obj)


def pxr_attr(obj: object, name: str) -> str:
    """`str(obj.<name>)` for a string attribute of a pxr object (`Tf.Error.commentary`), never
    raising on invalid UTF-8: see `pxr_text`."""
    return pxr_text(lambda: getattr(obj, name))


BAD_TEXT = "\ufffd"
"""What a string value pxr could not decode reads as (U+FFFD, the replacement character)."""


def pxr_get(attr: Usd.Attribute, time: Usd.TimeCode | None = None) -> object:
    """`attr.Get(time)` that survives a string value holding invalid UTF-8.

    pxr's binding for `Get` does not raise there: it prints `UnicodeDecodeError: ...` to
    `sys.stderr` and returns None. The print is caught here, so nothing leaks to the
    user's terminal, and the value reads as `BAD_TEXT` (a string the checks can quote)
    instead of looking unauthored. Anything else printed is passed on unchanged."""
    caught = io.StringIO()
    with contextlib.redirect_stderr(caught):
        value = attr.Get() if time is None else attr.Get(time)
    printed = caught.getvalue()
    if value is None and "UnicodeDecodeError" in printed:
        return BAD_TEXT
    if printed:
        sys.stderr.write(printed)
    return value


def error_text(exc: BaseException) -> str:
    """The message of a `Tf.ErrorException` (or any exception) as readable text.

    `str(Tf.ErrorException)` itself raises when a message quotes invalid UTF-8 (the text
    parser quotes the bad line), so each Tf.Error's commentary is read through `pxr_text`."""
    errors = [a for a in getattr(exc, "args", ()) if isinstance(a, Tf.Error)]
    if errors:
        return "\n".join(pxr_attr(e, "commentary") for e in errors)
    return pxr_text(lambda: exc)


_CPP_PREFIX = re.compile(r"^\s*Error in '[^']*' at line \d+ in file \S+ : ")
_PXR_NAMESPACE = re.compile(r"pxrInternal_v\d+_\d+__pxrReserved__(::)?")
_PEGTL_RULE = re.compile(r"(parse error) matching .* (at '.*)$")
"""The text parser names the grammar rule it failed (a page of C++ templates); the
position and the text found there are what a user needs."""


def _clean_message(text: str) -> str:
    """First meaningful line of a USD error, without C++ function names and source lines."""
    lines = [ln for ln in str(text).splitlines() if ln.strip()]
    if not lines:
        return "USD could not open the file"
    first = _CPP_PREFIX.sub("", lines[0]).strip().strip("'")
    first = _PEGTL_RULE.sub(r"\1 \2", first)
    return _PXR_NAMESPACE.sub("", first)


@contextlib.contextmanager
def trapped_diagnostics() -> Iterator[list[Diagnostic]]:
    """Collect the Tf warnings, errors and status messages raised inside the block.

    The list yielded is filled when the block exits. Nothing reaches stderr: the trap is
    cleared before it closes (an uncleared trap re-posts what it caught).
    """
    collected: list[Diagnostic] = []
    with Tf.DiagnosticTrap() as trap:
        try:
            yield collected
        finally:
            for kind, items in (
                ("error", trap.GetErrors()),
                ("warning", trap.GetWarnings()),
                ("status", trap.GetStatuses()),
            ):
                for item in items:
                    # Composition errors are re-posted as warnings by UsdStage::_ReportErrors;
                    # they are read from the stage itself, with their type, so skip the copy.
                    if "_ReportErrors" in (item.sourceFunction or ""):
                        continue
                    text = _clean_message(pxr_attr(item, "commentary"))
                    collected.append(Diagnostic(kind=kind, message=text))
            trap.Clear()


_ASSET_IN_TEXT = re.compile(r"@(/[^@\s]*)@")
"""An absolute asset path as USD quotes it in messages: `@/abs/path/file.usda@`."""


def relativize(text: str, folder: Path | None) -> str:
    """`text` with absolute paths written relative to `folder` (output stable across machines)."""
    if folder is None:
        return text
    base = folder.resolve()
    prefix = str(base) + os.sep
    text = text.replace(prefix, "")

    def rel(match: re.Match[str]) -> str:
        path = match.group(1).partition(":SDF_FORMAT_ARGS:")[0]
        return f"@{os.path.relpath(path, base)}@"

    return _ASSET_IN_TEXT.sub(rel, text)


def _composition_diagnostics(stage: Usd.Stage, folder: Path | None) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for err in stage.GetCompositionErrors():
        prim: str | None = None
        with contextlib.suppress(Exception):
            prim = pxr_str(err.rootSite.path) or None
        out.append(
            Diagnostic(
                kind="composition",
                message=relativize(pxr_str(err).strip(), folder),
                error_type=type(err).__name__,
                prim=prim,
            )
        )
    return out


_CRATE_MAGIC = b"PXR-USDC"
_CRATE_BOOTSTRAP = 88
"""Bytes of a `.usdc` file's bootstrap header: magic (8), version (8), TOC offset (8), padding."""
_CRATE_SECTION = 32
"""Bytes of one table-of-contents entry of a `.usdc`: name (16), start (8), size (8)."""
_CRATE_MAX_SECTIONS = 64
"""More sections than any crate version writes (it writes 6); a count above it is corrupt."""


def _crate_is_sound(f: BinaryIO, size: int) -> bool:
    head = f.read(_CRATE_BOOTSTRAP)
    if len(head) < _CRATE_BOOTSTRAP:
        return False
    toc = int.from_bytes(head[16:24], "little")
    if not _CRATE_BOOTSTRAP <= toc <= size - 8:
        return False
    f.seek(toc)
    count = int.from_bytes(f.read(8), "little")
    if count > _CRATE_MAX_SECTIONS or toc + 8 + count * _CRATE_SECTION > size:
        return False
    for _ in range(count):
        entry = f.read(_CRATE_SECTION)
        start = int.from_bytes(entry[16:24], "little")
        length = int.from_bytes(entry[24:32], "little")
        if start + length > size:
            return False
    return True


def _zip_is_sound(path: Path, size: int) -> bool:
    try:
        with zipfile.ZipFile(path) as zf:
            entries = zf.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return False
    return all(e.header_offset + e.compress_size <= size for e in entries)


def opens_without_risk(path: str | os.PathLike[str]) -> bool:
    """Whether a stage file's structure is sound enough to open in this process.

    A cheap look at the bytes, no parsing: a `.usda` header, or a `.usdc` whose table of
    contents and sections lie inside the file, or a zip (`.usdz`) whose directory reads and
    whose entries lie inside the file. Anything else (unknown bytes, a crate whose offsets
    point outside it, a lying zip directory) is what could crash usd-core's readers, and
    `engine.lint_file` opens it in a child process instead. A path that is missing, a
    folder, empty or unreadable is left to `open_stage`, which reports it (True here)."""
    p = Path(path)
    try:
        if not p.is_file():
            return True
        size = p.stat().st_size
        with p.open("rb") as f:
            magic = f.read(8)
            if size == 0 or magic.startswith(b"#usda"):
                return True
            if magic == _CRATE_MAGIC:
                f.seek(0)
                return _crate_is_sound(f, size)
    except OSError:
        return True
    if magic.startswith(b"PK\x03\x04"):
        return _zip_is_sound(p, size)
    return False


@contextlib.contextmanager
def values_read(path: str) -> Iterator[None]:
    """Around reading a stage's values (extraction): USD failing to read one from a corrupt
    file (a `.usdc` array whose count header lies raises `Tf.ErrorException`, "exception
    thrown unpacking a value") raises `StageOpenError(path, reason)` instead, so the stage
    is STG001 (or the commands' one-line exit 2) like any other unreadable file.

    What pxr's bindings print to `sys.stderr` when they cannot convert such a value
    (`TypeError: No to_python ... converter`, `UnicodeDecodeError: ...`) is dropped; any
    other text printed inside is passed on."""
    caught = io.StringIO()
    try:
        with contextlib.redirect_stderr(caught):
            yield
    except Tf.ErrorException as exc:
        text = _clean_message(error_text(exc))
        folder = Path(path).parent if path else None
        reason = relativize(f"USD could not read a value: {text}", folder)
        raise StageOpenError(path, reason) from None
    finally:
        kept = [ln for ln in caught.getvalue().splitlines(True) if not _BINDING_NOISE.match(ln)]
        if kept:
            sys.stderr.write("".join(kept))


_BINDING_NOISE = re.compile(r"^(TypeError: No to_python .*converter found|UnicodeDecodeError: )")
"""A line pxr's bindings print (and do not raise) when a value from a corrupt file cannot
become a Python object."""


def is_stage_path(path: Path) -> bool:
    """True when the file name ends in a USD stage suffix."""
    return path.suffix.lower() in STAGE_SUFFIXES


def open_stage(path: str | os.PathLike[str]) -> OpenedStage:
    """Open a stage file with every payload loaded.

    Raises
    ------
    FileNotFoundError
        The path does not exist (the CLI turns this into exit code 2).
    StageOpenError
        The file exists but is not a readable stage (a finding, STG001).
    """
    given = os.fspath(path)
    p = Path(given)
    if not p.exists():
        raise FileNotFoundError(given)
    if p.is_dir():
        raise StageOpenError(given, "is a folder, not a stage file")
    try:
        size = p.stat().st_size
        with p.open("rb"):
            pass
    except OSError as exc:
        raise StageOpenError(given, f"cannot be read ({exc.strerror or exc})") from None
    if size == 0:
        raise StageOpenError(given, "is empty (0 bytes)")
    with trapped_diagnostics() as diags:
        try:
            stage = Usd.Stage.Open(str(p.resolve()), Usd.Stage.LoadAll)
        except Tf.ErrorException as exc:
            stage = None
            reason = _clean_message(error_text(exc))
        else:
            reason = "USD could not open it as a stage"
        if stage is None:
            raise StageOpenError(given, relativize(reason, p.parent))
        comp = _composition_diagnostics(stage, p.parent)
    clean = [dataclasses.replace(d, message=relativize(d.message, p.parent)) for d in diags]
    return OpenedStage(stage=stage, path=given, diagnostics=tuple(comp) + tuple(clean))


def wrap_stage(stage: Usd.Stage) -> OpenedStage:
    """An already open `Usd.Stage` (a publish hook's, a DCC's) as an OpenedStage.

    Its composition errors are collected now; USD diagnostics raised when it was opened are
    gone. The path is the root layer's file, or its identifier for an anonymous layer."""
    if not isinstance(stage, Usd.Stage):
        raise TypeError(f"expected a path or a pxr.Usd.Stage, not {type(stage).__name__}")
    root = stage.GetRootLayer()
    real = root.realPath
    folder = Path(real).parent if real else None
    with trapped_diagnostics() as diags:
        comp = _composition_diagnostics(stage, folder)
    path = real or root.identifier
    return OpenedStage(stage=stage, path=path, diagnostics=tuple(comp) + tuple(diags))


def stage_from_text(text: str, name: str = "memory.usda") -> OpenedStage:
    """Build a stage from `.usda` text held in memory (tests and the Python API).

    The `#usda 1.0` header is added when missing. Raises StageOpenError when the text
    does not parse.
    """
    body = text if text.lstrip().startswith("#usda") else "#usda 1.0\n" + text
    with trapped_diagnostics() as diags:
        layer = Sdf.Layer.CreateAnonymous(".usda")
        try:
            ok = layer.ImportFromString(body)
        except Tf.ErrorException as exc:
            raise StageOpenError(name, _clean_message(error_text(exc))) from None
        if not ok:
            raise StageOpenError(name, "the text is not valid usda")
        stage = Usd.Stage.Open(layer, Usd.Stage.LoadAll)
        comp = _composition_diagnostics(stage, None)
    return OpenedStage(stage=stage, path=name, diagnostics=tuple(comp) + tuple(diags))


def time_code(time: float | None) -> Usd.TimeCode:
    """The Usd.TimeCode for `--time T`; None is EarliestTime (default value, else first sample)."""
    return Usd.TimeCode.EarliestTime() if time is None else Usd.TimeCode(float(time))


def stage_folder(stage: Usd.Stage) -> Path | None:
    """The folder of the stage's root layer, which `layer_label` names layers relative to
    (None for an anonymous root layer)."""
    root = stage.GetRootLayer()
    return None if root.anonymous else Path(root.realPath or root.identifier).parent


def layer_label(layer: Sdf.Layer | None, stage_dir: Path | None) -> str | None:
    """A deterministic name for a layer: its path relative to the stage's folder.

    Anonymous (in-memory) layers have no stable name and give None. Package layers keep
    their `[inner]` part: `pkg.usdz[scene.usdc]`.
    """
    if layer is None or layer.anonymous:
        return None
    ident = layer.identifier
    outer, sep, inner = ident.partition("[")
    if stage_dir is not None:
        with contextlib.suppress(ValueError):
            outer = os.path.relpath(outer, stage_dir)
    return f"{outer}{sep}{inner}"
