"""Reading YAML that a user (or a careless script) hands us, with bounded cost.

PyYAML's ``safe_load`` builds only plain data, but it still accepts inputs that hurt:
duplicate keys (the last silently wins), aliases that expand a 1 kB file into billions
of nodes (an "alias bomb", whose expansion later lands in an error message), nesting so
deep that the recursive composer raises ``RecursionError``, and paths that are not
regular files (a FIFO blocks ``open`` forever). :func:`load_file` and :func:`load_text`
refuse all of these with :class:`YamlInputError` naming only where the problem is (a
line/column or a key path), never echoing the input back.

Limits (module constants): file size :data:`MAX_BYTES`, nesting :data:`MAX_DEPTH`,
alias uses :data:`MAX_ALIASES`, nodes after alias expansion :data:`MAX_NODES`.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

__all__ = ["MAX_ALIASES", "MAX_BYTES", "MAX_DEPTH", "MAX_NODES", "YamlInputError",
           "load_file", "load_text", "read_regular_file"]

MAX_BYTES = 1 << 20  # 1 MiB: the largest shipped machine file is about 3 kB
MAX_DEPTH = 32  # a machine file nests 6 levels deep; parameter files 4
MAX_ALIASES = 100  # `*name` uses (a few anchors for shared bearing sections are fine)
MAX_NODES = 200_000  # scalars + collections after expanding every alias


class YamlInputError(ValueError):
    """A YAML input refused; the message names the place, not the content."""


def _where(mark) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


class _BoundedComposer(Composer):
    """The composer with a nesting-depth limit and an alias-use count."""

    def compose_node(self, parent, index):  # noqa: ANN001, ANN201 - PyYAML's signature
        depth = getattr(self, "_depth", 0)
        if depth >= MAX_DEPTH:
            raise YamlInputError(f"nesting deeper than {MAX_DEPTH} levels at "
                                 f"{_where(self.peek_event().start_mark)}")
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                raise YamlInputError(f"more than {MAX_ALIASES} aliases (at "
                                     f"{_where(self.peek_event().start_mark)})")
        self._depth = depth + 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth


class _Loader(Reader, Scanner, Parser, _BoundedComposer, SafeConstructor, Resolver):
    """``yaml.SafeLoader`` with the bounded composer."""

    def __init__(self, stream) -> None:  # noqa: ANN001
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        _BoundedComposer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)


def _key_text(node: Node) -> str:
    if isinstance(node, ScalarNode):
        text = str(node.value)
        if len(text) <= 40 and text.isprintable():
            return text
    return f"<key at {_where(node.start_mark)}>"


def _check_graph(root: Node) -> None:
    """Duplicate keys (with their path) and the expanded size, without expanding.

    Aliases make the node graph a DAG: a node's expanded size is computed once (memo by
    identity), so a bomb is measured in linear time and refused before anything builds it.
    """
    size: dict[int, int] = {}
    # iterative post-order walk: (node, path, children visited?)
    stack: list[tuple[Node, str, bool]] = [(root, "", False)]
    on_path: set[int] = set()
    while stack:
        node, path, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            if isinstance(node, MappingNode):
                total = 1 + sum(size[id(k)] + size[id(v)] for k, v in node.value)
            elif isinstance(node, SequenceNode):
                total = 1 + sum(size[id(v)] for v in node.value)
            else:
                total = 1
            size[key] = total
            if total > MAX_NODES:
                raise YamlInputError(f"{path or 'document'}: expands to more than {MAX_NODES} "
                                     "nodes (aliases)")
            continue
        if key in size:
            continue
        if key in on_path:  # a recursive alias; PyYAML refuses these already
            raise YamlInputError(f"{path or 'document'}: recursive alias")
        on_path.add(key)
        stack.append((node, path, True))
        if isinstance(node, MappingNode):
            seen: set[tuple[str, str]] = set()
            for k, v in node.value:
                name = _key_text(k)
                if isinstance(k, ScalarNode) and k.tag != "tag:yaml.org,2002:merge":
                    if (k.tag, k.value) in seen:
                        where = f"{path}.{name}" if path else name
                        raise YamlInputError(f"{where}: duplicate key (at {_where(k.start_mark)})")
                    seen.add((k.tag, k.value))
                child = f"{path}.{name}" if path else name
                stack.append((k, child, False))
                stack.append((v, child, False))
        elif isinstance(node, SequenceNode):
            for i, v in enumerate(node.value):
                stack.append((v, f"{path}[{i}]", False))


def load_text(text: str) -> Any:
    """Parse one YAML document with the limits above; raises :class:`YamlInputError`."""
    if len(text) > MAX_BYTES:
        raise YamlInputError(f"larger than {MAX_BYTES} bytes")
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _check_graph(root)
        return loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = str(exc.problem or exc.context or "syntax error")
        problem = re.sub(r"'[^']*'|\"[^\"]*\"", "'...'", " ".join(problem.split()))[:80]
        raise YamlInputError(f"not valid YAML at {_where(mark)}: {problem}") from None
    except yaml.YAMLError:
        raise YamlInputError("not valid YAML") from None
    except RecursionError:  # a limit above should have caught it first
        raise YamlInputError(f"nesting deeper than {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()


def read_regular_file(path: str | Path, max_bytes: int = MAX_BYTES) -> str:
    """The text of ``path`` if it is a regular file of at most ``max_bytes`` (UTF-8).

    Never blocks: a FIFO, a directory or a device is refused from its ``stat`` before
    opening, and the file is opened non-blocking and checked again (no swap in between).
    Raises :class:`YamlInputError` (also for OS errors, with their reason).
    """
    path = Path(path)
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise YamlInputError(f"not a regular file ({_kind(st.st_mode)})")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise YamlInputError(exc.strerror or "cannot read") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise YamlInputError(f"not a regular file ({_kind(st.st_mode)})")
        if st.st_size > max_bytes:
            raise YamlInputError(f"larger than {max_bytes} bytes ({st.st_size})")
        with os.fdopen(fd, "rb") as fh:
            fd = -1
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise YamlInputError(exc.strerror or "cannot read") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > max_bytes:
        raise YamlInputError(f"larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlInputError(f"not UTF-8 text (byte {exc.start})") from None


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def load_file(path: str | Path) -> Any:
    """:func:`read_regular_file` then :func:`load_text`; errors name no content."""
    return load_text(read_regular_file(path))
