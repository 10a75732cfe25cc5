"""Safe XML parsing for the CASPR importer: elements with their line numbers, read with
errors that name the file, the element and its line (:class:`CasprError`).

``defusedxml`` parses: the DOCTYPE's external DTD is never fetched or read, and any entity
declaration (entity-expansion bombs, external entities) is refused before anything is
expanded.
"""

from __future__ import annotations

import xml.etree.ElementTree as _stdlib_et
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import DefusedXMLParser
from numpy.typing import NDArray

from ._files import MAX_FILE_BYTES, FileLoadError, read_bytes_limited, short_repr

__all__ = ["CasprError"]


class CasprError(ValueError):
    """A CASPR file that cannot be imported; the message names file, element, line and what is supported."""


# --- safe parsing, with line numbers -------------------------------------------------------
@dataclass
class _Node:
    tag: str
    attrib: dict[str, str]
    line: int | None
    children: list[_Node] = field(default_factory=list)
    text: str = ""


class _Builder:
    """An ElementTree parser target that builds :class:`_Node` trees with source lines."""

    def __init__(self) -> None:
        self.stack: list[_Node] = []
        self.root: _Node | None = None
        self.expat: Any = None  # the parser's expat object, for the current line

    def start(self, tag: str, attrib: dict[str, str]) -> None:
        line = getattr(self.expat, "CurrentLineNumber", None)
        node = _Node(tag, dict(attrib), int(line) if line is not None else None)
        if self.stack:
            self.stack[-1].children.append(node)
        else:
            self.root = node
        self.stack.append(node)

    def end(self, tag: str) -> None:
        self.stack.pop()

    def data(self, text: str) -> None:
        if self.stack:
            self.stack[-1].text += text

    def close(self) -> _Node | None:
        return self.root


def _parse(path: Path) -> _Node:
    """The file's element tree; DTDs are never fetched, entity declarations are refused."""
    try:
        data = read_bytes_limited(path, "CASPR XML file", MAX_FILE_BYTES)
    except FileLoadError as exc:
        raise CasprError(str(exc)) from None
    builder = _Builder()
    parser = DefusedXMLParser(target=builder, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    builder.expat = getattr(parser, "parser", None)
    try:
        parser.feed(data)
        root = parser.close()
    except DefusedXmlException as exc:
        raise CasprError(
            f"{path}: refused: the XML declares an entity or references an external resource ({exc!r}); "
            "CASPR files need neither, and cdpr never expands entities or fetches DTDs"
        ) from None
    except _stdlib_et.ParseError as exc:
        raise CasprError(f"{path}: not well-formed XML: {exc}") from None
    if root is None:
        raise CasprError(f"{path}: no XML element in the file")
    return root


# --- small readers that name the element -----------------------------------------------------
class _Reader:
    """Reads one file's tree; every failure is a :class:`CasprError` naming file, element and line."""

    def __init__(self, path: Path, root: _Node) -> None:
        self.path = path
        self.root = root

    def where(self, node: _Node) -> str:
        attrs = "".join(f' {k}="{v}"' for k, v in node.attrib.items() if k in ("name", "type", "id", "num"))
        line = f", line {node.line}" if node.line is not None else ""
        return f"{self.path}: <{node.tag}{attrs}>{line}"

    def fail(self, node: _Node, problem: str) -> CasprError:
        return CasprError(f"{self.where(node)}: {problem}")

    def children(self, node: _Node, tag: str) -> list[_Node]:
        return [c for c in node.children if c.tag == tag]

    def one(self, node: _Node, tag: str) -> _Node:
        found = self.children(node, tag)
        if not found:
            raise self.fail(node, f"missing <{tag}> (required)")
        if len(found) > 1:
            raise self.fail(found[1], f"a second <{tag}>; expected exactly one in <{node.tag}>")
        return found[0]

    def numbers(self, node: _Node, text: str | None, what: str = "", size: int | None = None,
                finite: bool = True) -> NDArray[np.float64]:
        """``text`` as ``size`` numbers (finite unless ``finite`` is False; NaN never)."""
        pre = f"{what}: " if what else ""
        expected = "a number" if size == 1 else f"{size or 'some'} numbers"
        if text is None or not text.strip():
            raise self.fail(node, f"{pre}missing value (expected {expected})")
        parts = text.split()
        try:
            values = np.array([float(p) for p in parts])
        except ValueError:
            raise self.fail(node, f"{pre}{short_repr(text.strip())} is not {expected}") from None
        if np.any(np.isnan(values)) or (finite and not np.all(np.isfinite(values))):
            raise self.fail(node, f"{pre}expected finite numbers; got {short_repr(text.strip())}")
        if size is not None and values.size != size:
            raise self.fail(node, f"{pre}expected {expected}; got {values.size} ({short_repr(text.strip())})")
        return values

    def number(self, node: _Node) -> float:
        return float(self.numbers(node, node.text, "", 1)[0])

    def child_number(self, node: _Node, tag: str) -> float:
        return self.number(self.one(node, tag))

    def child_vector(self, node: _Node, tag: str, size: int = 3) -> NDArray[np.float64]:
        c = self.one(node, tag)
        return self.numbers(c, c.text, "", size)

