"""Private file helpers shared by every reader and writer of ``cdpr`` files.

* :func:`check_regular_file`: a path that a reader is about to open must be a regular file
  (not missing, not a directory, FIFO, socket or device: a FIFO would block ``open()`` for
  ever); every reader calls it (or :func:`read_bytes_limited`, which calls it) first.
* :func:`load_yaml_file` / :func:`load_yaml_text`: YAML with the safe loader and bounds:
  at most :data:`MAX_FILE_BYTES` bytes, at most :data:`MAX_YAML_NODES` nodes once aliases
  are expanded (a "billion laughs" document is refused while it is still a few hundred
  nodes in memory), at most :data:`MAX_YAML_DEPTH` levels of nesting, no recursive
  aliases.  Errors are :class:`FileLoadError` (a ``ValueError``) naming the file.
* :func:`atomic_write_text`, :func:`atomic_write_bytes`, :func:`atomic_write_files` and
  :func:`atomic_path`: a file (or a set of files) is written under a temporary name in the
  target folder, flushed to disk and renamed into place, so a reader never sees a partial
  file and a failure leaves neither a changed target nor a temporary file behind.  Files
  are created with the ordinary mode ``0o666 & ~umask`` (see :func:`file_mode`), as
  ``open(path, "w")`` would, not the ``0o600`` of :func:`tempfile.mkstemp`.
* :func:`check_output_name`: a name that becomes a file name must be a plain file name.
* :func:`short_repr`: a bounded ``repr`` for error messages (never formats an unbounded
  value).
* :class:`FieldError`, :func:`number_field`, :func:`numbers_field`, :func:`text_field`: the
  checks of one field of a parsed file (a number that is a number, not a boolean; a list of
  them; a string), each refusal a ``ValueError`` that names the field
  (``field 'trajectory.center[1]': expected a finite number; got {}``).
"""

from __future__ import annotations

import contextlib
import copy
import functools
import math
import os
import reprlib
import secrets
import stat
import threading
import unicodedata
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import yaml
from numpy.typing import NDArray

__all__ = [
    "MAX_FILE_BYTES", "MAX_YAML_NODES", "MAX_YAML_DEPTH", "MAX_NAME_LENGTH", "FileLoadError",
    "short_repr", "vector_field", "json_depth_over", "check_regular_file", "open_regular_file", "read_bytes_limited",
    "load_yaml_text", "load_yaml_file",
    "check_output_name", "file_mode",
    "atomic_write_bytes", "atomic_write_text", "atomic_write_files", "atomic_path",
    "FieldError", "number_field", "numbers_field", "text_field",
]

#: largest input file read (bytes): robot and case files are a few kB
MAX_FILE_BYTES = 10 * 1024 * 1024
#: largest YAML document, counted in nodes with every alias expanded
MAX_YAML_NODES = 100_000
#: deepest nesting of YAML collections (PyYAML's composer recurses once per level)
MAX_YAML_DEPTH = 100
#: longest output name accepted by :func:`check_output_name` (characters)
MAX_NAME_LENGTH = 200


class FileLoadError(ValueError):
    """An input file that cannot be read or parsed within the limits; the message names the file."""


# --- bounded messages -------------------------------------------------------------------
_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxlist = _REPR.maxtuple = _REPR.maxset = _REPR.maxfrozenset = _REPR.maxdeque = 6
_REPR.maxdict = 4
_REPR.maxstring = 60
_REPR.maxlong = 40
_REPR.maxother = 60


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, in time bounded by ``limit``.

    Containers are summarised level by level (:mod:`reprlib`), so a value built from shared
    references that would print as gigabytes is never formatted whole.
    """
    try:
        text = _REPR.repr(value)
    except Exception:  # a broken __repr__ must not hide the error being reported
        text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: max(0, limit - 3)] + "..."
    return text


def _clip(text: str, limit: int = 160) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --- reading ----------------------------------------------------------------------------
def megabytes(n: int) -> str:
    return f"{n / (1024 * 1024):g} MB"


def _not_regular(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` is, when it is not a regular file; else None."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    return "a special file (not a regular file)"


def check_regular_file(path: str | os.PathLike, what: str = "file") -> Path:
    """``Path(path)`` if it names an existing regular file (symbolic links followed), else
    :class:`FileLoadError` (a ``ValueError``) naming the file and what it is instead.

    Call it before opening a file to read: ``open()`` of a FIFO blocks until a writer
    comes, for ever if none does, and a device may never end.  ``what`` names the kind of
    file in the message (``"robot file"``, ``"case file"``, ``"result file"``), e.g.
    ``run/robot.yaml: is a FIFO (named pipe), not a robot file``.  Refused: a missing path, a
    directory, a FIFO, a socket, a character or block device, a path that cannot be
    examined (permissions, a loop of links, a name too long).  The path is never shortened.
    """
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise FileLoadError(f"{p}: no such {what}") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise FileLoadError(f"{p}: cannot read the {what} ({_clip(reason)})") from None
    kind = _not_regular(mode)
    if kind is not None:
        raise FileLoadError(f"{p}: is {kind}, not a {what}")
    return p


def open_regular_file(path: str | os.PathLike, what: str = "file") -> BinaryIO:
    """``path`` opened for reading in binary, if it is a regular file; else
    :class:`FileLoadError` naming it (:func:`check_regular_file`'s messages).

    Checked before it is opened, then opened without blocking (``O_NONBLOCK``) and checked
    again on its descriptor, so a FIFO put in its place after the check is refused, never
    waited on; the descriptor is made blocking again for the reads.  For a reader that
    streams a large file in blocks (a result's rows); :func:`read_bytes_limited` reads a
    small one whole.
    """
    p = check_regular_file(path, what)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(p, flags)
    except FileNotFoundError:
        raise FileLoadError(f"{p}: no such {what}") from None
    except IsADirectoryError:
        raise FileLoadError(f"{p}: is a directory, not a {what}") from None
    except OSError as exc:
        raise FileLoadError(f"{p}: cannot read the {what} ({_clip(exc.strerror or str(exc))})") from None
    try:
        kind = _not_regular(os.fstat(fd).st_mode)
        if kind is not None:
            raise FileLoadError(f"{p}: is {kind}, not a {what}")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes_limited(path: str | os.PathLike, what: str = "file", limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of ``path``, refusing (:class:`FileLoadError`) a file over ``limit`` bytes.

    Never reads more than ``limit + 1`` bytes, whatever the file claims to be; a missing
    file, a directory, a FIFO or device (:func:`check_regular_file`) or an unreadable file
    is refused with a message naming ``path``.  The file is opened without blocking and
    checked again on its descriptor (:func:`open_regular_file`), so a FIFO put in its place
    after the check is refused too, not waited on.
    """
    with open_regular_file(path, what) as fh:
        p = Path(path)
        try:
            size = os.fstat(fh.fileno()).st_size
            if size > limit:
                raise FileLoadError(f"{p}: the {what} is {megabytes(size)}, over the limit of {megabytes(limit)}")
            data = fh.read(limit + 1)
        except OSError as exc:
            raise FileLoadError(f"{p}: cannot read the {what} ({_clip(exc.strerror or str(exc))})") from None
    if len(data) > limit:
        raise FileLoadError(f"{p}: the {what} is over the limit of {megabytes(limit)}")
    return data


class _LimitExceeded(Exception):
    """Raised inside the loader when a document breaks one of the bounds."""


class _BoundedLoader(yaml.SafeLoader):
    """The safe loader with bounds on nesting depth and node count, checked while composing."""

    def __init__(self, stream: str, max_depth: int, max_nodes: int) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0
        self._max_depth = max_depth
        self._max_nodes = max_nodes

    def compose_node(self, parent: Any, index: Any) -> Any:
        self._depth += 1
        self._nodes += 1
        try:
            if self._depth > self._max_depth:
                raise _LimitExceeded(f"nesting deeper than {self._max_depth} levels")
            if self._nodes > self._max_nodes:
                raise _LimitExceeded(f"more than {self._max_nodes} nodes")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        """A mapping, refusing a key given twice (the safe loader keeps the last silently; a
        robot or case file would then mean what its writer did not see).  Merge keys
        (``<<``) still override as YAML defines."""
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    new = key not in seen
                except TypeError:  # an unhashable key: the safe loader says so itself
                    continue
                if not new:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"the key {short_repr(key)} is given twice", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _expanded_size(root: yaml.Node, limit: int) -> int:
    """Nodes of the document with every alias expanded; stops as soon as ``limit`` is passed.

    Aliases share node objects, so sizes are memoised per node (linear time in the
    composed graph); a node reached again while it is being counted is a recursive alias.
    """
    size: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            total = 1
            if isinstance(node, yaml.SequenceNode):
                total += sum(size[id(c)] for c in node.value)
            elif isinstance(node, yaml.MappingNode):
                total += sum(size[id(k)] + size[id(v)] for k, v in node.value)
            if total > limit:
                raise _LimitExceeded(f"more than {limit} nodes once its aliases are expanded")
            size[key] = total
            continue
        if key in size:
            continue
        if key in active:
            raise _LimitExceeded("a recursive alias (a structure that contains itself)")
        active.add(key)
        stack.append((node, True))
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [c for kv in node.value for c in kv]
        else:
            children = []
        for child in children:
            if id(child) in active:
                raise _LimitExceeded("a recursive alias (a structure that contains itself)")
            if id(child) not in size:
                stack.append((child, False))
    return size[id(root)]


def load_yaml_text(text: str, source: str = "<text>", *, max_nodes: int = MAX_YAML_NODES,
                   max_depth: int = MAX_YAML_DEPTH) -> Any:
    """Parse one YAML document with the safe loader within the bounds (see the module docstring).

    Raises :class:`FileLoadError` naming ``source`` for invalid YAML and for a document over
    a bound; the message quotes at most the first line of the parser's, cut short.
    """
    loader = _BoundedLoader(text, max_depth, max_nodes)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, max_nodes)
        return loader.construct_document(node)
    except _LimitExceeded as exc:
        raise FileLoadError(f"{source}: YAML document refused: {exc}") from None
    except yaml.MarkedYAMLError as exc:  # the parser's problem and where it is (line and column from 1)
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or exc.context or type(exc).__name__
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise FileLoadError(f"{source}: not valid YAML ({_clip(str(what))}{where})") from None
    except yaml.YAMLError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise FileLoadError(f"{source}: not valid YAML ({_clip(first)})") from None
    except (ValueError, TypeError, OverflowError, RecursionError) as exc:  # e.g. an int over Python's digit limit
        raise FileLoadError(f"{source}: not valid YAML ({type(exc).__name__}: {_clip(str(exc))})") from None
    finally:
        loader.dispose()


def load_yaml_file(path: str | os.PathLike, what: str = "YAML file", *, max_bytes: int = MAX_FILE_BYTES,
                   max_nodes: int = MAX_YAML_NODES) -> Any:
    """Read and parse a YAML file within the bounds; :class:`FileLoadError` names the file.

    ``what`` names the kind of file in messages (``"robot file"``, ``"case file"``).
    """
    p = Path(path)
    data = read_bytes_limited(p, what, max_bytes)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileLoadError(f"{p}: not a text file (not UTF-8 at byte {exc.start}); expected a {what}") from None
    if len(text) > _PARSED_CACHE_MAX_CHARS:
        return load_yaml_text(text, str(p), max_nodes=max_nodes)
    # the same text parses to the same document: parsed once per process (a run reads its
    # case and robot files again in every job), each caller gets its own copy
    return copy.deepcopy(_parse_yaml_file_text(text, str(p), max_nodes))


#: files up to this many characters keep their parsed document (64 of them at most)
_PARSED_CACHE_MAX_CHARS = 256 * 1024


@functools.lru_cache(maxsize=64)
def _parse_yaml_file_text(text: str, source: str, max_nodes: int) -> Any:
    return load_yaml_text(text, source, max_nodes=max_nodes)


# --- fields of a parsed file ------------------------------------------------------------
_MISSING = object()


class FieldError(ValueError):
    """A field of a parsed file whose value breaks its rule.

    ``field`` names it as the file's reader shows it (``trajectory.center[1]``), ``expected``
    says what is expected; the message is ``field 'F': expected E; got V`` with the value
    bounded by :func:`short_repr`.  A reader puts the file's name in front.
    """

    def __init__(self, field: str, expected: str, got: Any = _MISSING) -> None:
        self.field = field
        self.expected = expected
        tail = "" if got is _MISSING else f"; got {short_repr(got)}"
        super().__init__(f"field '{field}': expected {expected}{tail}")


def number_field(field: str, value: Any, *, minimum: float | None = None, positive: bool = False,
                 infinite: bool = False, unit: str = "") -> float:
    """``value`` as a float if it is a number read from YAML (an int or a float, not a boolean:
    ``true`` is not 1), finite (``infinite``: ``+inf`` too), ``> 0`` if ``positive``, ``>=
    minimum`` if given; else :class:`FieldError` naming ``field``.  ``unit`` (e.g. ``" s"``)
    goes into the message."""
    what = "a positive number" if positive else "a number" if minimum is None else f"a number >= {minimum:g}"
    what += unit
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FieldError(field, what, value)
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range
        raise FieldError(field, f"{what}, finite", value) from None
    if math.isnan(x) or (math.isinf(x) and not (infinite and x > 0)):
        raise FieldError(field, f"{what}, finite" + (" (or .inf)" if infinite else ""), value)
    if (positive and not x > 0) or (minimum is not None and not x >= minimum):
        raise FieldError(field, what, value)
    return x


def numbers_field(field: str, value: Any, size: int | None = None, **rule: Any) -> list[float]:
    """``value`` as a list of floats, each checked by :func:`number_field` (``rule``: its
    keywords) under the name ``field[i]``; ``size`` (if given) the length it must have."""
    what = "a list of numbers" if size is None else f"a list of {size} numbers"
    if not isinstance(value, list) or (size is not None and len(value) != size):
        raise FieldError(field, what, value)
    return [number_field(f"{field}[{i}]", v, **rule) for i, v in enumerate(value)]


def vector_field(field: str, value: Any, size: int, what: str = "", unit: str = "") -> NDArray[np.float64]:
    """``value`` as a (size,) float array of finite numbers: a list read from a file is checked
    entry by entry (:func:`numbers_field`: ``true`` is not 1), an array given in Python by its
    dtype and shape; else :class:`FieldError` naming ``field`` (``what``: the quantity, e.g.
    ``" (a wrench in the robot's coordinates)"``; ``unit``: for the entries' messages)."""
    if isinstance(value, list):
        return np.array(numbers_field(field, value, size, unit=unit))
    try:
        a = np.asarray(value)
        ok = a.dtype.kind in "iuf" and a.shape == (size,)
    except (TypeError, ValueError):
        ok = False
    if not ok or not np.all(np.isfinite(a)):
        raise FieldError(field, f"{size} finite numbers{what}", value)
    return np.array(a, dtype=float)


def json_depth_over(value: Any, limit: int) -> bool:
    """True when ``value`` (parsed JSON) nests arrays and objects deeper than ``limit`` (no
    recursion: a hostile document cannot exhaust the stack)."""
    stack = [(value, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (dict, list)):
            if d > limit:
                return True
            stack.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return False


def text_field(field: str, value: Any, what: str = "a string") -> str:
    """``value`` if it is a string, else :class:`FieldError` naming ``field``."""
    if not isinstance(value, str):
        raise FieldError(field, what, value)
    return value


# --- names ------------------------------------------------------------------------------
def check_output_name(name: Any) -> str:
    """``name`` if it is a plain file name (a single path component), else ``ValueError``.

    Refused: anything but a non-empty string, ``.`` and ``..``, path separators (``/``
    and ``\\``, and the platform's), absolute or drive paths, control characters, leading
    or trailing white space and names over :data:`MAX_NAME_LENGTH` characters.
    """
    if not isinstance(name, str):
        raise ValueError(f"an output name must be a string; got {short_repr(name)}")
    shown = repr(name) if len(name) <= MAX_NAME_LENGTH else short_repr(name)  # a file name: whole where it can be
    if not name:
        raise ValueError("an output name must not be empty")
    if name in (".", ".."):
        raise ValueError(f"output name {shown} is not a file name")
    seps = {"/", "\\", os.sep} | ({os.altsep} if os.altsep else set())
    if any(s in name for s in seps):
        raise ValueError(f"output name {shown} must be a plain file name, without path separators")
    if any(unicodedata.category(ch) in ("Cc", "Cs") for ch in name):
        raise ValueError(f"output name {shown} contains control characters")
    if name != name.strip():
        raise ValueError(f"output name {shown} must not start or end with white space")
    if len(name) > MAX_NAME_LENGTH:
        raise ValueError(f"output name {shown} is longer than {MAX_NAME_LENGTH} characters")
    if os.path.isabs(name) or os.path.splitdrive(name)[0]:
        raise ValueError(f"output name {shown} must be a plain file name, not a path")
    return name


# --- writing ----------------------------------------------------------------------------
_umask_lock = threading.Lock()


def _current_umask() -> int:
    try:  # Linux: readable without changing anything
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _umask_lock:  # elsewhere: set and restore (briefly process-wide)
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a new file gets from ``open(path, "w")``: ``0o666 & ~umask``."""
    return 0o666 & ~_current_umask()


def _temporary_name(path: Path) -> Path:
    return path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"


def _create_temporary(path: Path) -> tuple[int, Path]:
    """A new, exclusive temporary file beside ``path`` (mode ``0o666`` less the umask)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = _temporary_name(path)
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary name for {path.name}")


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _unlink_quietly(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


def _write_temporary(path: Path, data: bytes) -> Path:
    fd, tmp = _create_temporary(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return tmp


def atomic_write_files(contents: Mapping[str | os.PathLike, bytes | str]) -> list[Path]:
    """Write several files so that none changes unless all are ready.

    Every file is first written in full (text as UTF-8) to a temporary name in its
    target folder and flushed to disk; only then are they renamed into place, in the
    order given.  An error before the renames (including a ``TypeError`` while the caller
    built the contents, which happens before this is called) changes no target and leaves
    no temporary file.  Readers that need the set to be consistent must still check it (a
    process killed between two renames leaves the earlier ones done): write a manifest
    with checksums last, as :meth:`cdpr.sim.SimulationResult.save` does.
    """
    items = [(Path(p), d.encode("utf-8") if isinstance(d, str) else bytes(d)) for p, d in contents.items()]
    for p, _ in items:
        p.parent.mkdir(parents=True, exist_ok=True)
    temps: list[tuple[Path, Path]] = []
    try:
        for p, data in items:
            temps.append((_write_temporary(p, data), p))
        for i, (tmp, p) in enumerate(temps):
            os.replace(tmp, p)
            temps[i] = (p, p)  # renamed: nothing left to clean up
    finally:
        for tmp, p in temps:
            if tmp != p:
                _unlink_quietly(tmp)
    for folder in {p.parent for p, _ in items}:
        _fsync_dir(folder)
    return [p for p, _ in items]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    return atomic_write_files({path: data})[0]


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (temporary file in the same folder, then rename)."""
    return atomic_write_files({path: text})[0]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that wants a file name (e.g. ``savefig``).

    The temporary file exists (empty, mode ``0o666 & ~umask``) when the block starts; when the
    block ends without an error it is flushed and renamed to ``path``, else removed::

        with atomic_path(out / "fig6.png") as tmp:
            fig.savefig(tmp, format="png")
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temporary(target)
    os.close(fd)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, target)
    finally:
        _unlink_quietly(tmp)
    _fsync_dir(target.parent)
