"""The one front door for YAML files: decode, parse and compose hostile input safely.

Every YAML file Ariadne reads (missions, schedules, jobs, zones, scenarios, robot configs)
goes through :func:`compose_yaml`. It returns the composed node tree (so each node keeps
its line and column) and refuses, with one ``SOURCE[:LINE[:COL]]: message``
:class:`~executive.errors.ConfigError`, anything a hand-written file has no need for and a
hostile one uses to hang, crash or trick Ariadne:

* bytes that are not UTF-8 (the message names the byte offset);
* a file larger than :attr:`YamlLimits.max_bytes`;
* nesting deeper than :attr:`YamlLimits.max_depth` (also counting what aliases bring in);
* more than :attr:`YamlLimits.max_aliases` aliases, an alias inside its own anchor
  (``a: &x [*x]``), or aliases that bring in more than :attr:`YamlLimits.max_alias_nodes`
  nodes ("billion laughs");
* an integer of more than :attr:`YamlLimits.max_int_digits` decimal digits;
* any explicit tag other than the YAML core ones (``!!str``, ``!!int``, ``!!float``,
  ``!!bool``, ``!!null``, ``!!seq``, ``!!map``; the non-specific ``!`` means a plain
  string): no ``!!python/...``, no ``!local`` tags;
* control characters (other than tab, newline and carriage return) in a value or key,
  NUL included; messages show them escaped (``\\x1b``), never raw.

The composer here is iterative and works on the parser's events (libyaml's when PyYAML was
built with it, which is many times faster than the pure-Python parser), so no input can
raise :class:`RecursionError`, and every limit is checked as soon as the event that breaks
it arrives. The nodes are the same :mod:`yaml.nodes` objects, with the same tags, as
``yaml.compose(text, Loader=yaml.SafeLoader)`` would build.
"""

from __future__ import annotations

import contextlib
import gc
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml
from yaml.events import (
    AliasEvent,
    CollectionStartEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
)
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

# escape_controls lives with the errors; it stays importable from here too
from executive.errors import CONTROL_CHARACTERS, ConfigError, escape_controls

__all__ = ["DEFAULT_LIMITS", "YamlLimits", "compose_yaml", "escape_controls", "paused_gc",
           "read_yaml_file"]


@dataclass(frozen=True)
class YamlLimits:
    """What a YAML file may contain at most; :data:`DEFAULT_LIMITS` are the defaults."""

    #: Size of the file in bytes (8 MiB).
    max_bytes: int = 8 * 1024 * 1024
    #: Nesting of lists and mappings, the document's top node being depth 1.
    max_depth: int = 100
    #: Alias nodes (``*name``) in the file.
    max_aliases: int = 1_000
    #: Nodes that following the aliases adds to the document (a billion-laughs file: 10**9).
    max_alias_nodes: int = 100_000
    #: Decimal digits of an integer (Python refuses to print ints beyond 4,300 digits).
    max_int_digits: int = 4_000


DEFAULT_LIMITS = YamlLimits()

_CORE = "tag:yaml.org,2002:"
_CORE_TAGS = frozenset(_CORE + t for t in ("str", "int", "float", "bool", "null", "seq", "map"))
_INT_TAG = _CORE + "int"
_STR_TAG = _CORE + "str"
# What PyYAML's reader refuses anywhere in a stream (see yaml.reader.Reader.NON_PRINTABLE).
_NOT_PRINTABLE = re.compile("[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd"
                            "\U00010000-\U0010ffff]")

if yaml.__with_libyaml__:  # the C parser: about 20 times faster, same events and marks
    _Parser: type = yaml.CSafeLoader
else:  # pragma: no cover - PyYAML built without libyaml
    _Parser = yaml.SafeLoader
_RESOLVER = yaml.resolver.Resolver()
# The implicit resolvers of a plain scalar by its first character (what Resolver.resolve
# tries; the default resolver has no wildcard and no path resolvers, so this is all of it).
_IMPLICIT: dict[str, tuple[tuple[str, re.Pattern[str]], ...]] = {
    first: tuple(resolvers)
    for first, resolvers in yaml.resolver.Resolver.yaml_implicit_resolvers.items()
}
assert None not in _IMPLICIT and not yaml.resolver.Resolver.yaml_path_resolvers


@contextlib.contextmanager
def paused_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector while a large node tree is built or walked.

    The nodes stay alive until the walk ends, so a collection cannot free them, yet every
    full collection rescans them all: on a 4 MB file that took two thirds of the time.
    Nested uses are fine; the collector runs again only if it ran before.
    """
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def _escape_char(char: str) -> str:
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def _line_column(text: str, index: int) -> dict[str, int]:
    line_start = text.rfind("\n", 0, index) + 1
    return {"line": text.count("\n", 0, index) + 1, "column": index - line_start + 1}


def read_yaml_file(path: str | Path, *, shown: str | None = None,
                   limits: YamlLimits = DEFAULT_LIMITS) -> Node | None:
    """Read the YAML file at ``path`` and compose it with :func:`compose_yaml`.

    ``shown`` is the name used in messages (default: ``path``). A file that cannot be read
    raises :class:`OSError` as is, so that each caller keeps its own wording for that case.
    """
    path = Path(path)
    source = shown or str(path)
    with path.open("rb") as file:
        data = file.read(limits.max_bytes + 1)  # never read more than the limit allows
    return compose_yaml(data, source=source, limits=limits)


def compose_yaml(data: bytes | str, *, source: str, limits: YamlLimits = DEFAULT_LIMITS,
                 syntax_label: str = "YAML syntax error") -> Node | None:
    """Compose one YAML document into nodes, refusing hostile input (see the module docs).

    ``data`` is the file's bytes (decoded here as UTF-8) or its text; ``source`` names it in
    messages. Returns the root node, or ``None`` for an empty document. Raises
    :class:`~executive.errors.ConfigError` (``SOURCE[:LINE[:COL]]: message``) for a syntax
    error, which reads ``{syntax_label}: {problem}`` so each file kind keeps its established
    wording, and for every limit the input breaks.
    """
    size = len(data) if isinstance(data, bytes) else len(data.encode("utf-8", "surrogatepass"))
    if size > limits.max_bytes:
        raise ConfigError(f"file is larger than {limits.max_bytes:,} bytes", path=source)
    if isinstance(data, bytes):
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as error:
            line_start = data.rfind(b"\n", 0, error.start) + 1
            raise ConfigError(f"not UTF-8 at byte {error.start}", path=source,
                              line=data.count(b"\n", 0, error.start) + 1,
                              column=error.start - line_start + 1) from None
    else:
        text = data
    try:
        return _Composer(text, source, limits).compose()
    except yaml.MarkedYAMLError as error:
        if "maximum nesting depth" in str(error.problem) and limits.max_depth < _LIBYAML_DEPTH:
            # libyaml stops at 1,000 open levels, before it gives the events our limit would
            # stop at; PyYAML's scanner, quadratic in open levels, would take a second or
            # more for the wording, so the limit is reported where libyaml stopped
            mark = error.problem_mark
            raise ConfigError(f"nested deeper than {limits.max_depth} lists and mappings",
                              path=source, line=mark.line + 1 if mark else None,
                              column=mark.column + 1 if mark else None) from None
        error = _familiar(text, error, source, limits)
        mark = error.problem_mark or error.context_mark
        problem = escape_controls(str(error.problem or error.context or "invalid YAML"))
        raise ConfigError(f"{syntax_label}: {problem}", path=source,
                          line=mark.line + 1 if mark else None,
                          column=mark.column + 1 if mark else None) from None
    except yaml.reader.ReaderError:  # a character YAML does not accept, outside a value
        bad = _NOT_PRINTABLE.search(text)
        where = {} if bad is None else _line_column(text, bad.start())
        shown = "" if bad is None else f" {_escape_char(bad.group())}"
        raise ConfigError(f"{syntax_label}: character{shown} is not allowed in YAML",
                          path=source, **where) from None


#: Syntax errors this far into a file are re-parsed with PyYAML for its wording.
_REPARSE_CHARS = 200_000
#: ... up to the end of the error's line, or this many characters past the error.
_REPARSE_PAST_MARK = 2_000
#: The nesting at which libyaml itself gives up (its YAML_MAX_NESTING_LEVEL).
_LIBYAML_DEPTH = 1_000


def _familiar(text: str, error: yaml.MarkedYAMLError, source: str,
              limits: YamlLimits) -> yaml.MarkedYAMLError:
    """PyYAML's own error for ``text`` if libyaml found ``error`` (the messages users know).

    libyaml words its syntax errors differently; composing again with the pure-Python
    parser, up to the end of the error's line (or 2,000 characters past the error), gives
    the familiar message and mark. That composition checks every limit too (a limit it
    breaks first is raised instead).
    """
    mark = error.problem_mark or error.context_mark
    if _Parser is yaml.SafeLoader or mark is None or mark.index > _REPARSE_CHARS:
        return error
    end = text.find("\n", mark.index, mark.index + _REPARSE_PAST_MARK)
    if end < 0:  # the last line, or a long one (500,000 '[' took PyYAML 0.6 s)
        end = min(len(text), mark.index + _REPARSE_PAST_MARK) - 1
    cut = text[:end + 1]
    whole = len(cut) == len(text)
    try:
        _Composer(cut, source, limits, parser=yaml.SafeLoader).compose()
    except yaml.MarkedYAMLError as familiar:
        found = familiar.problem_mark or familiar.context_mark
        if found is not None and (found.index < len(cut) or whole):
            return familiar
    return error


class _Frame:
    """An open list or mapping while composing: its node, expanded size and height."""

    __slots__ = ("anchor", "height", "items", "key", "mapping", "node", "size")

    def __init__(self, node: Node, anchor: str | None) -> None:
        self.node = node
        self.items: list = node.value
        self.mapping = isinstance(node, MappingNode)
        self.key: Node | None = None  # a mapping's key waiting for its value
        self.anchor = anchor
        self.size = 1
        self.height = 1

    def add(self, node: Node, size: int, height: int) -> None:
        """Append ``node`` (a list item, a mapping's key or its value)."""
        self.size += size
        if height >= self.height:
            self.height = height + 1
        if not self.mapping:
            self.items.append(node)
        elif self.key is None:
            self.key = node
        else:
            self.items.append((self.key, node))
            self.key = None


class _Composer:
    """Builds nodes from parser events with an explicit stack, checking every limit."""

    def __init__(self, text: str, source: str, limits: YamlLimits, *,
                 parser: type = _Parser) -> None:
        self.text = text
        self.parser = parser
        self.source = source
        self.limits = limits
        # anchor -> (node, expanded size, height); an open anchor has size None
        self.anchors: dict[str, tuple[Node, int | None, int]] = {}
        self.aliases = 0
        self.alias_nodes = 0

    def fail(self, mark: yaml.Mark | None, message: str) -> ConfigError:
        return ConfigError(message, path=self.source,
                           line=mark.line + 1 if mark is not None else None,
                           column=mark.column + 1 if mark is not None else None)

    def compose(self) -> Node | None:
        parser = self.parser(self.text)
        try:
            with paused_gc():
                return self._compose(parser)
        finally:
            parser.dispose()

    def _compose(self, parser: yaml.SafeLoader) -> Node | None:
        # One loop over some 70,000 events per megabyte: scalars, the most of them, are
        # handled inline (each method call here cost a tenth of the time of a 4 MB file).
        stack: list[_Frame] = []
        root: Node | None = None
        documents = 0
        first_start: yaml.Mark | None = None
        get_event = parser.get_event
        control = CONTROL_CHARACTERS.search
        long_int = self.limits.max_int_digits // 2
        while True:
            event = get_event()
            kind = type(event)
            if kind is ScalarEvent:
                value = event.value
                if event.anchor is not None:
                    self._anchor(event)
                if control(value) is not None:
                    raise self.fail(event.start_mark, "control character "
                                    f"{escape_controls(control(value).group())} is not allowed "
                                    "in a value")
                tag = event.tag
                if tag is None or tag == "!":
                    tag = _STR_TAG
                    if event.implicit[0]:  # plain: PyYAML's implicit resolvers, in order
                        for implicit_tag, regexp in _IMPLICIT.get(value[:1], ()):
                            if regexp.match(value):
                                tag = implicit_tag
                                break
                elif tag not in _CORE_TAGS:
                    self._tag(event, ScalarNode, value)  # raises
                if tag == _INT_TAG and len(value) > long_int:
                    self._check_int(event, value)
                node: Node = ScalarNode(tag, value, event.start_mark, event.end_mark,
                                        style=event.style or None)
                if event.anchor is not None:
                    self.anchors[event.anchor] = (node, 1, 1)
                if stack:
                    stack[-1].add(node, 1, 1)
                else:
                    root = node
            elif kind is SequenceEndEvent or kind is MappingEndEvent:
                done = stack.pop()
                done.node.end_mark = event.end_mark
                if done.anchor is not None:
                    self.anchors[done.anchor] = (done.node, done.size, done.height)
                if stack:
                    stack[-1].add(done.node, done.size, done.height)
            elif kind is SequenceStartEvent or kind is MappingStartEvent:
                frame = self._start(event, len(stack))
                if not stack:
                    root = frame.node
                stack.append(frame)
            elif kind is AliasEvent:
                node, size, height = self._alias(event, stack)
                if stack:
                    stack[-1].add(node, size, height)
                else:
                    root = node
            elif kind is StreamEndEvent:
                return root
            elif kind is DocumentStartEvent:
                documents += 1
                if documents == 1:
                    first_start = event.start_mark
                else:
                    raise yaml.composer.ComposerError(
                        "expected a single document in the stream", first_start,
                        "but found another document", event.start_mark)
            # DocumentEnd, StreamStart: nothing to do

    def _tag(self, event: ScalarEvent | CollectionStartEvent, kind: type[Node],
             value: str | None) -> str:
        tag = event.tag
        if tag is None or tag == "!":
            return _RESOLVER.resolve(kind, value, event.implicit)
        if tag not in _CORE_TAGS:
            shown = "!!" + tag[len(_CORE):] if tag.startswith(_CORE) else tag
            raise self.fail(event.start_mark, f"tag {escape_controls(shown)!r} is not allowed "
                            "(no tags, no code)")
        return tag

    def _anchor(self, event: ScalarEvent | CollectionStartEvent) -> None:
        anchor = event.anchor
        if anchor is not None and anchor in self.anchors:
            first = self.anchors[anchor][0].start_mark.line + 1
            raise self.fail(event.start_mark, f"duplicate anchor &{escape_controls(anchor)} "
                            f"(first on line {first})")

    def _check_int(self, event: ScalarEvent, value: str) -> None:
        digits = _int_digits(value)
        if digits > self.limits.max_int_digits:
            raise self.fail(event.start_mark, f"integer of about {digits:,} digits; at "
                            f"most {self.limits.max_int_digits:,} are allowed")

    def _start(self, event: CollectionStartEvent, depth: int) -> _Frame:
        if depth + 1 > self.limits.max_depth:
            raise self.fail(event.start_mark, f"nested deeper than {self.limits.max_depth} "
                            "lists and mappings")
        self._anchor(event)
        node: Node
        if isinstance(event, SequenceStartEvent):
            node = SequenceNode(self._tag(event, SequenceNode, None), [], event.start_mark,
                                None, flow_style=event.flow_style)
        else:
            node = MappingNode(self._tag(event, MappingNode, None), [], event.start_mark,
                               None, flow_style=event.flow_style)
        if event.anchor is not None:
            self.anchors[event.anchor] = (node, None, 1)
        return _Frame(node, event.anchor)

    def _alias(self, event: AliasEvent, stack: list[_Frame]) -> tuple[Node, int, int]:
        name = escape_controls(event.anchor)
        if event.anchor not in self.anchors:
            raise self.fail(event.start_mark, f"alias *{name} names no anchor defined before it")
        node, size, height = self.anchors[event.anchor]
        if size is None:
            raise self.fail(event.start_mark, f"alias *{name} is inside its own anchor "
                            f"&{name} (a recursive structure)")
        self.aliases += 1
        if self.aliases > self.limits.max_aliases:
            raise self.fail(event.start_mark, f"more than {self.limits.max_aliases:,} aliases")
        self.alias_nodes += size
        if self.alias_nodes > self.limits.max_alias_nodes:
            raise self.fail(event.start_mark, f"aliases expand to more than "
                            f"{self.limits.max_alias_nodes:,} nodes")
        if len(stack) + height > self.limits.max_depth:
            raise self.fail(event.start_mark, f"alias *{name} nests deeper than "
                            f"{self.limits.max_depth} lists and mappings")
        return node, size, height


def _int_digits(value: str) -> int:
    """About how many decimal digits the YAML 1.1 integer ``value`` has."""
    text = value.replace("_", "").lstrip("+-")
    if text.startswith(("0x", "0X")):
        return math.ceil((len(text) - 2) * math.log10(16))
    if text.startswith(("0b", "0B")):
        return math.ceil((len(text) - 2) * math.log10(2))
    if ":" in text:  # sexagesimal: each ':' part is a base-60 digit
        return math.ceil((text.count(":") + 1) * math.log10(60)) + len(text.split(":")[0])
    return len(text)
