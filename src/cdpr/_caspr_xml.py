"""Safe XML parsing for the CASPR importer: elements with their line numbers, read with
errors that name the file, the element and its line (:class:`CasprError`).

``defusedxml`` parses: the DOCTYPE's external DTD is never fetched or read, and any entity
declaration (entity-expansion bombs, external entities) is refused before anything is
expanded.  Only a regular file is opened (a FIFO or a device would block ``open()`` or never
end), at most :data:`MAX_FILE_BYTES` of it; the bytes are fed to the parser in pieces of
:data:`_FEED_BYTES` and the tree is refused while it is being built, as soon as it has more
than :data:`MAX_XML_ELEMENTS` elements, nests deeper than :data:`MAX_XML_DEPTH` or has an
element with more than :data:`MAX_XML_ATTRIBUTES` attributes (and, before parsing, a file with a
tag, text or comment longer than :data:`MAX_XML_TOKEN_BYTES`), so that a
hostile file costs milliseconds and a few MB, not the whole file as a tree.  An encoding the
XML declaration names that Python cannot decode is refused by name.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as _stdlib_et
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import DefusedXMLParser
from numpy.typing import NDArray

from ._files import MAX_FILE_BYTES, FileLoadError, read_bytes_limited, short_repr

__all__ = ["CasprError", "MAX_XML_ELEMENTS", "MAX_XML_DEPTH", "MAX_XML_ATTRIBUTES", "MAX_XML_TOKEN_BYTES",
           "MAX_COORDINATE"]

#: most elements in one CASPR file: CASPR's single-link models have at most a few hundred
#: (its largest, Example_spatial's cables file, 335), a cable about a dozen
MAX_XML_ELEMENTS = 20_000
#: deepest nesting of elements: CASPR's files nest 6 levels
MAX_XML_DEPTH = 32
#: most attributes of one element: CASPR's have a handful (a joint's type, q_initial, q_min, q_max)
MAX_XML_ATTRIBUTES = 64
#: largest absolute value of a location's coordinate or of a joint's position bound (m)
MAX_COORDINATE = 1e6
#: longest stretch of a CASPR file without a ``<`` (bytes): a tag with all its attributes, or a
#: text or comment; CASPR's whole files are at most 15 kB.  Checked before parsing, since expat
#: takes seconds over one tag with a million attributes before any callback can refuse it
MAX_XML_TOKEN_BYTES = 256 * 1024
#: bytes handed to the parser at a time, so a refusal stops the parse early
_FEED_BYTES = 64 * 1024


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
    parent: _Node | None = field(default=None, repr=False, compare=False)

    def path(self) -> str:
        """The element's path from the root with the ids and names on the way, e.g.
        ``cables/cable_set[@id='a']/cable_ideal[@name='c1']/attachments/attachment/location``."""
        steps = []
        node: _Node | None = self
        while node is not None:
            keys = "".join(f"[@{k}={short_repr(node.attrib[k], 40)}]" for k in ("id", "name") if k in node.attrib)
            steps.append(node.tag + keys)
            node = node.parent
        return "/".join(reversed(steps))


class _LimitExceeded(Exception):
    """Raised inside the parser's callbacks when the tree breaks a bound."""


class _Builder:
    """An ElementTree parser target that builds :class:`_Node` trees with source lines, within
    :data:`MAX_XML_ELEMENTS` elements and :data:`MAX_XML_DEPTH` levels."""

    def __init__(self, max_elements: int = MAX_XML_ELEMENTS, max_depth: int = MAX_XML_DEPTH) -> None:
        self.stack: list[_Node] = []
        self.texts: list[list[str]] = []  # the text pieces of each open element, joined at its end
        self.root: _Node | None = None
        self.expat: Any = None  # the parser's expat object, for the current line
        self.count = 0
        self.max_elements = max_elements
        self.max_depth = max_depth

    def start(self, tag: str, attrib: dict[str, str]) -> None:
        line = getattr(self.expat, "CurrentLineNumber", None)
        at = f" (<{tag}> at line {line})" if line is not None else f" (<{tag}>)"
        self.count += 1
        if self.count > self.max_elements:
            raise _LimitExceeded(f"more than {self.max_elements} elements{at}; the limit of a CASPR file "
                                 f"(MAX_XML_ELEMENTS) is {self.max_elements}")
        if len(self.stack) >= self.max_depth:
            raise _LimitExceeded(f"elements nested more than {self.max_depth} deep{at}; the limit of a CASPR "
                                 f"file (MAX_XML_DEPTH) is {self.max_depth}")
        parent = self.stack[-1] if self.stack else None
        node = _Node(tag, dict(attrib), int(line) if line is not None else None, parent=parent)
        if parent is not None:
            parent.children.append(node)
        else:
            self.root = node
        self.stack.append(node)
        self.texts.append([])

    def end(self, tag: str) -> None:
        self.stack.pop().text = "".join(self.texts.pop())

    def data(self, text: str) -> None:
        if self.texts:
            self.texts[-1].append(text)

    def close(self) -> _Node | None:
        return self.root


def _untagged_run(data: bytes, limit: int) -> tuple[int, int] | None:
    """A stretch of more than ``limit`` bytes of ``data`` without a ``<`` (its length and its
    first byte's offset), or None.

    Such a stretch holds a whole block of ``limit // 2`` bytes aligned to that size, so the
    blocks are searched (``bytes.find``, no copy) and only a block without a ``<`` is measured.
    """
    block = max(1, limit // 2)
    for lo in range(0, len(data), block):
        if data.find(b"<", lo, lo + block) >= 0:
            continue
        start = data.rfind(b"<", 0, lo) + 1
        end = data.find(b"<", lo + block)
        end = len(data) if end < 0 else end
        if end - start > limit:
            return end - start, start
    return None


def _guard_attributes(expat: Any, limit: int = MAX_XML_ATTRIBUTES) -> None:
    """Refuse an element with more than ``limit`` attributes before ElementTree loops over them
    in Python (expat hands them over as one flat list of names and values)."""
    handler = expat.StartElementHandler

    def start(tag: str, attributes: list[str]) -> Any:
        if len(attributes) > 2 * limit:
            name = tag if len(tag) <= 60 else tag[:57] + "..."
            raise _LimitExceeded(f"an element with {len(attributes) // 2} attributes (<{name}> at line "
                                 f"{expat.CurrentLineNumber}); the limit of a CASPR file (MAX_XML_ATTRIBUTES) is "
                                 f"{limit}")
        return handler(tag, attributes)

    expat.StartElementHandler = start


_DECLARED_ENCODING = re.compile(rb"""\A(?:\xef\xbb\xbf)?\s*<\?xml\s[^>]*?encoding\s*=\s*["']([^"']{0,200})["']""")


def _parse(path: Path, *, max_elements: int = MAX_XML_ELEMENTS, max_depth: int = MAX_XML_DEPTH) -> _Node:
    """The file's element tree; DTDs are never fetched, entity declarations are refused, and a tree
    over ``max_elements`` elements or ``max_depth`` levels is refused while it is being parsed."""
    what = "CASPR XML file"
    try:
        data = read_bytes_limited(path, what, MAX_FILE_BYTES)
    except FileLoadError as exc:
        raise CasprError(str(exc)) from None
    untagged = _untagged_run(data, MAX_XML_TOKEN_BYTES)
    if untagged is not None:
        run, run_start = untagged
        line = data.count(b"\n", 0, run_start) + 1
        raise CasprError(f"{path}: refused: {run} bytes without a '<' from line {line} on (a tag, text or comment "
                         f"that long); the limit of a CASPR file (MAX_XML_TOKEN_BYTES) is {MAX_XML_TOKEN_BYTES} bytes")
    builder = _Builder(max_elements, max_depth)
    parser = DefusedXMLParser(target=builder, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    expat = builder.expat = parser.parser
    _guard_attributes(expat)
    view = memoryview(data)
    try:
        for start in range(0, len(data), _FEED_BYTES):
            parser.feed(view[start:start + _FEED_BYTES])
        root = parser.close()
    except _LimitExceeded as exc:
        raise CasprError(f"{path}: refused: {exc}") from None
    except DefusedXmlException as exc:
        raise CasprError(
            f"{path}: refused: the XML declares an entity or references an external resource ({exc!r}); "
            "CASPR files need neither, and cdpr never expands entities or fetches DTDs"
        ) from None
    except _stdlib_et.ParseError as exc:
        raise CasprError(f"{path}: not well-formed XML: {exc}") from None
    except (LookupError, ValueError) as exc:  # from the declared encoding's codec (unknown, multi-byte, ...)
        declared = _DECLARED_ENCODING.match(data[:300])
        reason = str(exc).strip().splitlines()[0][:120] if str(exc).strip() else type(exc).__name__
        what_fails = (f"the XML declares the encoding {short_repr(declared.group(1).decode('ascii', 'replace'))}, "
                      "which cannot be read" if declared else "the XML cannot be decoded")
        raise CasprError(f"{path}: {what_fails} ({reason}); CASPR files are UTF-8 (or another encoding of one "
                         "byte per character)") from None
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
        attrs = "".join(f' {k}="{v if len(v) <= 60 else v[:57] + "..."}"' for k, v in node.attrib.items()
                        if k in ("name", "type", "id", "num"))
        line = f", line {node.line}" if node.line is not None else ""
        return f"{self.path}: <{node.tag}{attrs}>{line}"

    def fail(self, node: _Node, problem: str) -> CasprError:
        return CasprError(f"{self.where(node)}: {problem}")

    def bad_value(self, node: _Node, what: str, expected: str, got: str, why: str = "") -> CasprError:
        """A value the importer refuses, as every value message of the project reads:
        ``FILE: <element>, line L: WHAT: expected X; got Y`` (then ``why``, where given).
        ``what`` names the value inside the element (an attribute; empty for its text)."""
        pre = f"{what}: " if what else ""
        return self.fail(node, f"{pre}expected {expected}; got {got}{why}")

    def children(self, node: _Node, tag: str) -> list[_Node]:
        return [c for c in node.children if c.tag == tag]

    def one(self, node: _Node, tag: str) -> _Node:
        found = self.children(node, tag)
        if not found:
            raise self.fail(node, f"missing <{tag}> (required)")
        if len(found) > 1:
            raise self.fail(found[1], f"a second <{tag}>; expected exactly one in <{node.tag}>")
        return found[0]

    def text(self, node: _Node, expected: str) -> str:
        """The text of an element that holds a value: refused if it holds elements too."""
        if node.children:
            first = node.children[0]
            line = f", line {first.line}" if first.line is not None else ""
            raise self.fail(node, f"holds the element <{first.tag}> ({first.path()}{line}) where {expected} is "
                                  "expected: a CASPR value is the element's text alone")
        return node.text

    def numbers(self, node: _Node, text: str | None, what: str = "", size: int | None = None,
                finite: bool = True, bound: float | None = None) -> NDArray[np.float64]:
        """``text`` as ``size`` numbers (finite unless ``finite`` is False; NaN never), each finite one
        at most ``bound`` in absolute value where ``bound`` is given."""
        pre = f"{what}: " if what else ""  # for the coordinate named inside the value
        expected = "a number" if size == 1 else f"{size or 'some'} numbers"
        if text is None or not text.strip():
            raise self.bad_value(node, f"{what + ': ' if what else ''}missing value", expected, "an empty value")
        parts = text.split() if size is None else text.split(maxsplit=size)  # never more than size + 1 parts
        if size is not None and len(parts) > size:
            got = str(len(text.split())) if len(text) <= 4096 else f"more than {size}"
            raise self.bad_value(node, what, expected, f"{got} ({short_repr(text.strip())})")
        try:
            values = np.array([float(p) for p in parts])
        except ValueError:
            raise self.bad_value(node, what, expected, short_repr(text.strip())) from None
        if np.any(np.isnan(values)) or (finite and not np.all(np.isfinite(values))):
            raise self.bad_value(node, what, "finite numbers", short_repr(text.strip()))
        if size is not None and values.size != size:
            raise self.bad_value(node, what, expected, f"{values.size} ({short_repr(text.strip())})")
        if bound is not None:
            out = np.flatnonzero(np.isfinite(values) & (np.abs(values) > bound))
            if out.size:
                i = int(out[0])
                raise self.bad_value(node, f"{pre}coordinate {i + 1} of {node.path()}",
                                     f"at most {bound:g} m in absolute value (MAX_COORDINATE)",
                                     f"{values[i]:g} m (out of range)")
        return values

    def number(self, node: _Node) -> float:
        return float(self.numbers(node, self.text(node, "a number"), "", 1)[0])

    def vector(self, node: _Node, size: int = 3, bound: float | None = MAX_COORDINATE) -> NDArray[np.float64]:
        """An element's text as ``size`` numbers, a location (m) within ``bound`` by default."""
        return self.numbers(node, self.text(node, f"{size} numbers"), "", size, bound=bound)

    def child_number(self, node: _Node, tag: str) -> float:
        return self.number(self.one(node, tag))

    def child_vector(self, node: _Node, tag: str, size: int = 3) -> NDArray[np.float64]:
        return self.vector(self.one(node, tag), size)
