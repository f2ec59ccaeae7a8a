"""
YAML for configuration files that cannot hurt.

Bounded size, aliases and nesting, no duplicate keys, UTF-8 only, and error messages of bounded
size.

:func:`load_text` / :func:`load_file` parse like ``yaml.safe_load`` but raise :class:`YamlError`
(a ValueError with a short message naming the line) for

- a file larger than :data:`MAX_BYTES` (``/dev/zero`` is read no further than that), not UTF-8,
  or not a regular file;
- more than :data:`MAX_ALIASES` aliases (the "billion laughs" alias bomb is refused while it is
  composed, before anything is expanded), nesting deeper than :data:`MAX_DEPTH`, or a document
  that would hold more than :data:`MAX_NODES` values once its aliases are expanded (a few
  aliases of aliases multiply: code that copies or walks a configuration expands them);
- a key given twice in one mapping (YAML 1.2 forbids it; PyYAML silently keeps the last).

:func:`short_repr` is the bounded ``repr`` error messages use for offending values. Messages never
quote the file's text (a YAML error says the problem and where; a key is shown only when it
:func:`is_name`), so pointing the tool at a secret file reveals nothing of it.

May import yaml and the standard library only.
"""

from __future__ import annotations

import re
import reprlib
import stat
from pathlib import Path
from typing import Any

import yaml

MAX_BYTES = 1_000_000
MAX_ALIASES = 100
MAX_DEPTH = 64
MAX_NODES = 200_000

_repr = reprlib.Repr()
_repr.maxstring = 80
_repr.maxother = 80
_repr.maxlist = _repr.maxdict = _repr.maxtuple = _repr.maxset = 6
_repr.maxlevel = 3


def short_repr(value: Any, limit: int = 160) -> str:
    """``repr`` of ``value``, never longer than about ``limit`` characters."""
    try:
        text = _repr.repr(value)
    except Exception:  # a hostile __repr__
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit] + "..."


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]{0,63}")


def is_name(key: Any) -> bool:
    """Whether ``key`` looks like a configuration key, so an error message may show it."""
    return isinstance(key, int) or (isinstance(key, str) and _NAME.fullmatch(key) is not None)


class YamlError(ValueError):
    """A YAML document refused by this loader (the message says why and where)."""


def _where(node) -> str:
    mark = getattr(node, "start_mark", None)
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader counting aliases and nesting while composing; refusing duplicate keys."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                event = self.peek_event()
                raise YamlError(
                    f"more than {MAX_ALIASES} YAML aliases (at {_where(event)}): refused"
                )
        else:
            self._depth += 1
            if self._depth > MAX_DEPTH:
                event = self.peek_event()
                raise YamlError(
                    f"YAML nested deeper than {MAX_DEPTH} levels (at {_where(event)}): refused"
                )
        return super().compose_node(parent, index)

    def compose_sequence_node(self, anchor):
        try:
            return super().compose_sequence_node(anchor)
        finally:
            self._depth -= 1

    def compose_mapping_node(self, anchor):
        try:
            return super().compose_mapping_node(anchor)
        finally:
            self._depth -= 1

    def compose_scalar_node(self, anchor):
        try:
            return super().compose_scalar_node(anchor)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    key = key_node.value
                    if key in seen and key != "<<":
                        shown = short_repr(key, 60) if is_name(key) else "(not a name)"
                        raise YamlError(f"duplicate key {shown} at {_where(key_node)}")
                    seen.add(key)
        return super().construct_mapping(node, deep=deep)


def expanded_size(node) -> int:
    """
    How many values the composed YAML ``node`` holds with every alias expanded.

    Counted over the node graph with each node's size computed once, so a bomb is measured in
    time linear in its text; stops counting past :data:`MAX_NODES`.
    """
    sizes: dict[int, int] = {}

    def size(n) -> int:
        known = sizes.get(id(n))
        if known is not None:
            return known
        total = 1
        if isinstance(n, yaml.SequenceNode):
            for child in n.value:
                total += size(child)
                if total > MAX_NODES:
                    break
        elif isinstance(n, yaml.MappingNode):
            for key, value in n.value:
                total += size(key) + size(value)
                if total > MAX_NODES:
                    break
        sizes[id(n)] = total
        return total

    return size(node)


def load_text(text: str) -> Any:
    """Parse one YAML document with the bounds of this module."""
    if len(text) > MAX_BYTES:
        raise YamlError(f"YAML text of {len(text)} characters (at most {MAX_BYTES})")
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if expanded_size(node) > MAX_NODES:
            raise YamlError(
                f"YAML document of more than {MAX_NODES} values once its aliases are expanded "
                f"(at {_where(node)}): refused"
            )
        return loader.construct_document(node)
    except YamlError:
        raise
    except yaml.YAMLError as exc:  # the problem and where, never the offending text
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = str(getattr(exc, "problem", None) or type(exc).__name__)[:120]
        raise YamlError(f"not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise YamlError(f"YAML nested too deeply (at most {MAX_DEPTH} levels)") from None
    finally:
        loader.dispose()


def read_text(path: str | Path) -> str:
    """Return the text of a configuration file: a regular file of at most MAX_BYTES, UTF-8."""
    path = Path(path)
    try:
        st = path.stat()
        if stat.S_ISDIR(st.st_mode):
            raise YamlError(f"{path} is a directory, not a configuration file")
        if not stat.S_ISREG(st.st_mode):
            raise YamlError(f"{path} is not a regular file")
        with open(path, "rb") as f:
            data = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise YamlError(f"cannot read configuration {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_BYTES:
        raise YamlError(f"{path} is larger than {MAX_BYTES} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise YamlError(f"{path} is not UTF-8 text (byte {exc.start}, line {line})") from None


def load_file(path: str | Path) -> Any:
    return load_text(read_text(path))
