"""Reading YAML that a user wrote, within bounds.

A YAML file is checked as a stream of parser events before any Python object is
built from it, so nothing downstream (the ``extends`` merge, the content hash,
the typed conversion) ever walks more than a bounded structure:

- at most :data:`MAX_FILE_BYTES` of UTF-8 text;
- at most :data:`MAX_VALUES` nodes (scalars, lists, mappings) *after* expanding
  every alias, so an alias bomb ("billion laughs", ``<<`` merge chains) fails in
  a few milliseconds instead of filling the memory;
- at most :data:`MAX_DEPTH` levels of nesting, aliases included (deeper data would
  exhaust the recursion of every later stage);
- no alias to a node that contains it (a recursive structure);
- every mapping key a plain string, each at most once per mapping (PyYAML keeps
  the last of two equal keys without a word).

Errors are :class:`~tamp_tether.errors.ScenarioError` naming the file, the dotted
key path and the line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tamp_tether.errors import ScenarioError
from tamp_tether.files import FileProblem, read_bounded

#: Largest YAML file read [bytes] (a scenario is a few kB).
MAX_FILE_BYTES = 1_000_000
#: Largest number of YAML nodes once aliases are expanded.
MAX_VALUES = 100_000
#: Deepest nesting of lists and mappings (a scenario nests about 6 levels).
MAX_DEPTH = 64

# libyaml's parser when PyYAML was built with it (10x faster), else the pure one;
# both construct with the safe constructor (no Python objects from tags).
_Loader: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_RESOLVER = yaml.resolver.Resolver()
_STR = "tag:yaml.org,2002:str"
_MERGE = "tag:yaml.org,2002:merge"


def read_text(path: Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a file of at most ``max_bytes``.

    Raises:
        ScenarioError: the file is larger, unreadable or not UTF-8 text.
    """
    try:
        data = read_bounded(path, max_bytes)
    except FileProblem as exc:
        raise ScenarioError(str(path), "", exc.expected, exc.got) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "", "a UTF-8 text file",
                            f"a byte {data[exc.start]:#04x} at offset {exc.start} that is not "
                            "UTF-8 (a binary file?)") from None


def _line(event: Any) -> int:
    return event.start_mark.line + 1 if event.start_mark is not None else 0


def _yaml_problem(exc: yaml.YAMLError) -> tuple[str, str]:
    mark = getattr(exc, "problem_mark", None)
    line = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
    problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["?"])[0]
    context = getattr(exc, "context", None)
    return line, f"{context}, {problem}" if context else problem


@dataclass
class _Frame:
    """A list or mapping being scanned."""

    mapping: bool
    path: str
    anchor: str | None
    start: int  # the node counter when it started
    height: int = 1
    index: int = 0  # lists: the next item's index
    key: str | None = None  # mappings: the key whose value comes next (None: a key comes)
    keys: dict[str, int] = field(default_factory=dict)  # mappings: key -> line


class _Scan:
    """Bounds, key and alias checks over the parser's event stream."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.stack: list[_Frame] = []
        self.nodes = 0
        self.size: dict[str, int] = {}  # anchor -> expanded node count
        self.height: dict[str, int] = {}  # anchor -> nesting levels
        self.open: set[str] = set()  # anchors of the lists and mappings not closed yet

    def fail(self, key: str, expected: str, got: str) -> None:
        if len(key) > 80:  # a deep path: its start and end say where
            key = f"{key[:40]}...{key[-30:]}"
        raise ScenarioError(self.file, key, expected, got)

    def child_path(self) -> str:
        if not self.stack:
            return ""
        top = self.stack[-1]
        if top.mapping:
            return f"{top.path}.{top.key}" if top.path else str(top.key)
        return f"{top.path}[{top.index}]"

    def count(self, n: int, event: Any) -> None:
        self.nodes += n
        if self.nodes > MAX_VALUES:
            self.fail(self.child_path(), f"at most {MAX_VALUES} values (scalars, lists and "
                      "mappings) once aliases are expanded",
                      f"more at line {_line(event)}")

    def depth(self, levels: int, event: Any) -> None:
        if levels > MAX_DEPTH:
            self.fail(self.child_path(), f"at most {MAX_DEPTH} levels of nesting "
                      "(aliases included)", f"more at line {_line(event)}")

    def key(self, top: _Frame, event: Any) -> None:
        """The node ``event`` starts is a key of mapping ``top``."""
        where = top.path
        if not isinstance(event, yaml.ScalarEvent):
            what = "an alias" if isinstance(event, yaml.AliasEvent) else "a list or mapping"
            self.fail(where, "plain string keys", f"{what} as a key at line {_line(event)}")
        tag = event.tag
        if tag is None or tag == "!":
            tag = _RESOLVER.resolve(yaml.ScalarNode, event.value, event.implicit)
        if tag == _MERGE:
            top.key = "<<"
            return
        if tag != _STR:
            kind = tag.rsplit(":", 1)[-1]
            self.fail(where, "string keys (quote a key such as yes, no, on, off or 1 to keep "
                      "it a string)", f"the {kind} {event.value!r} at line {_line(event)}")
        name = event.value
        if name in top.keys:
            sub = f"{where}.{name}" if where else name
            self.fail(sub, "each key at most once in a mapping",
                      f"'{name}' again at line {_line(event)} (first at line {top.keys[name]})")
        top.keys[name] = _line(event)
        top.key = name

    def done(self, height: int) -> None:
        """A value of the top frame is complete."""
        if not self.stack:
            return
        top = self.stack[-1]
        top.height = max(top.height, height + 1)
        if top.mapping:
            top.key = None
        else:
            top.index += 1

    def event(self, ev: Any) -> None:
        if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            f = self.stack.pop()
            if f.anchor is not None:
                self.open.discard(f.anchor)
                self.size[f.anchor] = self.nodes - f.start
                self.height[f.anchor] = f.height
            self.done(f.height)
            return
        if not isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent, yaml.SequenceStartEvent,
                               yaml.MappingStartEvent)):
            return  # stream and document events
        top = self.stack[-1] if self.stack else None
        if top is not None and top.mapping and top.key is None:
            self.key(top, ev)
            self.count(1, ev)
            if ev.anchor is not None:  # a key may be anchored and its alias used as a value
                self.size[ev.anchor], self.height[ev.anchor] = 1, 0
            return
        if isinstance(ev, yaml.AliasEvent):
            name = ev.anchor
            if name in self.open:
                self.fail(self.child_path(), "no alias inside the node it names",
                          f"*{name} inside &{name} at line {_line(ev)}")
            if name not in self.size:
                self.fail(self.child_path(), "an alias after its anchor",
                          f"*{name} at line {_line(ev)} with no &{name} before it")
            self.count(self.size[name], ev)
            self.depth(len(self.stack) + self.height[name], ev)
            self.done(self.height[name])
            return
        self.count(1, ev)
        anchor = getattr(ev, "anchor", None)
        if isinstance(ev, yaml.ScalarEvent):
            if anchor is not None:
                self.size[anchor], self.height[anchor] = 1, 0
            self.done(0)
            return
        self.depth(len(self.stack) + 1, ev)
        self.stack.append(_Frame(isinstance(ev, yaml.MappingStartEvent), self.child_path(),
                                 anchor, self.nodes - 1))
        if anchor is not None:
            self.open.add(anchor)


def parse_yaml(text: str, file: str) -> Any:
    """Parse YAML text within the bounds of this module.

    Args:
        text: The YAML document.
        file: The file it came from (for messages).

    Raises:
        ScenarioError: not one valid YAML document, or outside the bounds.
    """
    scan = _Scan(file)
    try:
        for ev in yaml.parse(text, Loader=_Loader):
            scan.event(ev)
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        line, problem = _yaml_problem(exc)
        raise ScenarioError(file, "", f"valid YAML{line}", problem) from None
    except ScenarioError:
        raise
    except Exception as exc:
        # the safe constructor's own failures on values it accepted as scalars: a date
        # such as 2024-13-45 (ValueError), more digits than Python converts
        # (ValueError), an empty "!!int" (IndexError), ...
        first = (str(exc).splitlines() or [""])[0][:200]
        raise ScenarioError(file, "", "valid YAML values", f"{type(exc).__name__}: {first}"
                            ) from None


def read_yaml(path: Path, max_bytes: int = MAX_FILE_BYTES) -> Any:
    """:func:`read_text` then :func:`parse_yaml`."""
    return parse_yaml(read_text(path, max_bytes), str(path))
