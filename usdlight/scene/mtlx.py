"""MaterialX documents (`.mtlx`) -> the same material records USD's usdMtlx plugin would make.

PyPI's usd-core has no `.mtlx` file format, so a reference, payload or sublayer naming a
MaterialX document composes as empty there. This module reads the document with the MaterialX
Python library instead (no pxr) and builds `RawMaterial` records at the paths usdMtlx gives
them: `/MaterialX/Materials/<material>` for each `surfacematerial`, its surface shader as the
child `<material>/<nodedef name>` (`info:id` = the nodedef, e.g.
`ND_standard_surface_surfaceshader`) connected to the material's `mtlx:surface` output, node
graphs copied inside the material as `<material>/<nodegraph>`, and document-level nodes the
shader reads as `<material>/<node>`. `remap` then moves them onto the prim that references the
document. One departure from usdMtlx: a shader's values are authored on the shader itself,
not promoted to the Material's interface inputs (the values, and so the normalized numbers,
are the same).

`filename` inputs become `AssetValue`s resolved against the document's folder (with
`fileprefix` applied); `<UDIM>` patterns list their tiles from the folder.
"""

from __future__ import annotations

import functools
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from usdlight.scene.model import AssetValue, Connection, RawMaterial, ShaderInput, ShaderNode

MTLX_ROOT = "/MaterialX"
"""The root prim usdMtlx writes a document under (also the layer's default prim)."""
MTLX_UNREADABLE = "; MaterialX cannot read it either: "
"""Appended to the composition diagnostic of a `.mtlx` arc whose document could not be read
(STG004 reports the reason after it)."""
UDIM_TOKEN = "<UDIM>"
_UDIM_TILE = re.compile(r"^\d{4}$")
_TYPE_NAMES: Mapping[str, str] = {
    "float": "float",
    "integer": "int",
    "boolean": "bool",
    "color3": "color3f",
    "color4": "color4f",
    "vector2": "float2",
    "vector3": "float3",
    "vector4": "float4",
    "string": "string",
    "filename": "asset",
    "surfaceshader": "token",
    "displacementshader": "token",
    "volumeshader": "token",
    "material": "token",
}
"""MaterialX value types -> the USD type names usdMtlx authors for them."""
_MAX_NODES = 4096
"""A document network larger than this is cut (a cycle guard; real materials have < 100)."""


class MtlxError(Exception):
    """A MaterialX document that cannot be read: missing, not XML, or a newer version."""


@functools.cache
def _library() -> Any:
    import MaterialX as mx

    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    return lib


def udim_tiles(pattern: str) -> tuple[tuple[int, str], ...]:
    """Every existing tile of a `<UDIM>` file pattern: (tile number, absolute path), sorted."""
    folder, _, name = pattern.rpartition("/")
    head, _, tail = name.partition(UDIM_TOKEN)
    base = Path(folder or ".")
    if not base.is_dir():
        return ()
    tiles = []
    for entry in base.iterdir():
        n = entry.name
        if n.startswith(head) and n.endswith(tail) and len(n) == len(head) + len(tail) + 4:
            tile = n[len(head) : len(n) - len(tail)]
            if _UDIM_TILE.match(tile) and entry.is_file():
                tiles.append((int(tile), str(entry.resolve())))
    return tuple(sorted(tiles))


def _python(value: Any) -> Any:
    if isinstance(value, bool | int | float | str):
        return value
    as_tuple = getattr(value, "asTuple", None)
    if as_tuple is not None:
        return tuple(float(v) for v in as_tuple())
    return str(value)


def _asset(text: str, folder: Path) -> AssetValue:
    path = text if Path(text).is_absolute() else str(folder / text)
    if UDIM_TOKEN in text:
        tiles = udim_tiles(path.replace(os.sep, "/"))
        return AssetValue(authored=text, resolved=path if tiles else None, tiles=tiles)
    return AssetValue(authored=text, resolved=path if Path(path).is_file() else None)


@dataclass
class _Builder:
    folder: Path
    nodes: dict[str, ShaderNode]

    def connection(self, inp: Any, scope: str, graph_path: str | None) -> Connection | None:
        """Where a MaterialX input's connection points, as a USD connection."""
        output = inp.getOutputString() or "out"
        interface = inp.getInterfaceName()
        if interface and graph_path is not None:
            return Connection(source=graph_path, name=interface, kind="input")
        node_name = inp.getNodeName()
        if node_name:
            return Connection(source=f"{scope}/{node_name}", name=output)
        graph = inp.getNodeGraphString()
        if graph:
            return Connection(source=f"{scope}/{graph}", name=output)
        return None

    def inputs(
        self, element: Any, scope: str, graph_path: str | None
    ) -> tuple[dict[str, ShaderInput], list[Connection]]:
        out: dict[str, ShaderInput] = {}
        links: list[Connection] = []
        for inp in element.getInputs():
            mtype = inp.getType()
            conn = self.connection(inp, scope, graph_path)
            value: Any = None
            if inp.hasValueString() and conn is None:
                if mtype == "filename":
                    value = _asset(inp.getResolvedValueString(), self.folder)
                else:
                    value = _python(inp.getValue())
            if value is None and conn is None:
                continue
            if conn is not None:
                links.append(conn)
            out[inp.getName()] = ShaderInput(
                name=inp.getName(),
                type_name=_TYPE_NAMES.get(mtype, mtype),
                value=value,
                connections=(conn,) if conn is not None else (),
                color_space=inp.getActiveColorSpace() or None,
            )
        return out, links


def _shader_id(node: Any) -> str:
    nodedef = node.getNodeDef()
    if nodedef is not None:
        return str(nodedef.getName())
    return f"ND_{node.getCategory()}_{node.getType()}"


def _add_graph(b: _Builder, graph: Any, path: str) -> None:
    """A nodegraph copied at `path`: its interface inputs, outputs and every node inside."""
    inputs, _ = b.inputs(graph, path, path)
    outputs: dict[str, tuple[Connection, ...]] = {}
    for out in graph.getOutputs():
        node_name = out.getNodeName()
        conn = (Connection(f"{path}/{node_name}", out.getOutputString() or "out"),)
        outputs[out.getName()] = conn if node_name else ()
    b.nodes[path] = ShaderNode(path, "NodeGraph", None, inputs, outputs)
    for node in graph.getNodes():
        node_path = f"{path}/{node.getName()}"
        node_inputs, _ = b.inputs(node, path, path)
        outs = {o.getName(): () for o in node.getOutputs()} or {"out": ()}
        b.nodes[node_path] = ShaderNode(node_path, "Shader", _shader_id(node), node_inputs, outs)


def _add_document_node(b: _Builder, doc: Any, conn: Connection, material_path: str) -> None:
    """The document-level node or nodegraph a connection inside a material points at."""
    pending = [conn]
    while pending and len(b.nodes) < _MAX_NODES:
        c = pending.pop()
        if c.source in b.nodes or not c.source.startswith(material_path + "/"):
            continue
        name = c.source[len(material_path) + 1 :]
        if "/" in name:
            continue
        graph = doc.getNodeGraph(name)
        if graph is not None:
            _add_graph(b, graph, c.source)
            continue
        node = doc.getNode(name)
        if node is None:
            continue
        inputs, links = b.inputs(node, material_path, None)
        outs = {o.getName(): () for o in node.getOutputs()} or {"out": ()}
        b.nodes[c.source] = ShaderNode(c.source, "Shader", _shader_id(node), inputs, outs)
        pending.extend(links)


def _material(doc: Any, mat: Any, folder: Path, layer: str | None) -> RawMaterial:
    path = f"{MTLX_ROOT}/Materials/{mat.getName()}"
    b = _Builder(folder, {})
    surface: tuple[Connection, ...] = ()
    inp = mat.getInput("surfaceshader")
    shader = doc.getNode(inp.getNodeName()) if inp is not None and inp.getNodeName() else None
    if shader is not None:
        sid = _shader_id(shader)
        shader_path = f"{path}/{sid}"
        inputs, links = b.inputs(shader, path, None)
        b.nodes[shader_path] = ShaderNode(shader_path, "Shader", sid, inputs, {"surface": ()})
        surface = (Connection(shader_path, "surface"),)
        for link in links:
            _add_document_node(b, doc, link, path)
    b.nodes[path] = ShaderNode(path, "Material", None, {}, {"mtlx:surface": surface})
    return RawMaterial(
        path=path,
        layer=layer,
        nodes=dict(sorted(b.nodes.items())),
        surface_outputs={"mtlx": surface},
    )


def read_document(path: str, layer: str | None = None) -> tuple[RawMaterial, ...]:
    """Every `surfacematerial` of the document at `path`, at usdMtlx's paths.

    Raises MtlxError (one line) when the document is missing, is not valid XML, or has a
    newer major version than the installed MaterialX library reads."""
    import MaterialX as mx

    doc = mx.createDocument()
    options = mx.XmlReadOptions()
    options.upgradeVersion = False
    try:
        mx.readFromXmlFile(doc, path, mx.FileSearchPath(), options)
    except mx.ExceptionFileMissing:
        raise MtlxError("the file does not exist") from None
    except Exception as exc:  # mx.ExceptionParseError and the library's other errors
        first = (str(exc).splitlines() or ["not a MaterialX document"])[0]
        raise MtlxError(first.replace(path, Path(path).name)) from None
    version = tuple(doc.getVersionIntegers())
    supported = tuple(mx.getVersionIntegers())[:2]
    if version > supported:
        raise MtlxError(
            f"MaterialX version {doc.getVersionString()} is newer than this library's "
            f"{mx.getVersionString()}"
        )
    try:
        doc.upgradeVersion()
        doc.setDataLibrary(_library())
    except Exception as exc:
        raise MtlxError(str(exc).splitlines()[0] if str(exc) else "cannot be upgraded") from None
    folder = Path(path).parent
    return tuple(_material(doc, m, folder, layer) for m in doc.getMaterialNodes())


def _moved(path: str, source: str, target: str) -> str | None:
    if path == source:
        return target
    if path.startswith(source.rstrip("/") + "/"):
        return target.rstrip("/") + path[len(source.rstrip("/")) :]
    return None


def _move_conns(conns: Iterable[Connection], source: str, target: str) -> tuple[Connection, ...]:
    return tuple(replace(c, source=_moved(c.source, source, target) or c.source) for c in conns)


def remap(materials: Iterable[RawMaterial], source: str, target: str) -> tuple[RawMaterial, ...]:
    """The materials under document path `source` moved onto stage path `target`, as a
    reference `@doc.mtlx@</source>` on the prim `target` composes them (others dropped)."""
    out = []
    for m in materials:
        path = _moved(m.path, source, target)
        if path is None:
            continue
        nodes = {}
        for node in m.nodes.values():
            new = _moved(node.path, source, target) or node.path
            inputs = {
                k: replace(i, connections=_move_conns(i.connections, source, target))
                for k, i in node.inputs.items()
            }
            outputs = {k: _move_conns(v, source, target) for k, v in node.outputs.items()}
            nodes[new] = replace(node, path=new, inputs=inputs, outputs=outputs)
        surface = {k: _move_conns(v, source, target) for k, v in m.surface_outputs.items()}
        nodes = dict(sorted(nodes.items()))
        out.append(RawMaterial(path=path, layer=m.layer, nodes=nodes, surface_outputs=surface))
    return tuple(out)
