"""The one YAML reader of sb3_wsis: safe, strict and bounded, with one-line messages.

Every YAML a user writes (a system config, an experiment config, a ``-params`` value, a run's
saved ``config.yml``) is read here, with ``yaml.SafeLoader``'s types and three more rules:

- a key given twice in one mapping is refused, naming the key and both lines (PyYAML keeps the
  later value without a word); keys brought in by a merge (``<<: *default``) may be overridden,
  that is what merges are for;
- a document may expand to at most :data:`MAX_NODES` nodes once its aliases are followed, and
  may not refer to itself: a "billion laughs" file of nested aliases is a few hundred bytes but
  expands to gigabytes, and echoing one of its values in a message printed tens of megabytes;
- a syntax error (a tab in the indentation, an unclosed bracket) is one line naming the file,
  the line and the column, instead of PyYAML's five to seven.

Each failure is a :class:`~sb3_wsis.errors.ConfigError` whose message starts with ``what``.
"""

from __future__ import annotations

from collections.abc import Hashable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from sb3_wsis.errors import ConfigError

#: Most nodes a document may expand to with its aliases followed (the largest config of the
#: project has a few hundred; a turbine layout of a thousand turbines has a few thousand).
MAX_NODES = 100_000
#: Most characters of a value or a YAML problem echoed in a message.
MAX_ECHO = 200

_MERGE_TAG = "tag:yaml.org,2002:merge"
if TYPE_CHECKING:
    # Both loaders construct with SafeConstructor's methods, the ones StrictLoader overrides;
    # mypy needs one static base class to check those overrides against.
    _Base = yaml.SafeLoader
else:
    _Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when built with it


class _Refused(yaml.YAMLError):
    """A rule of this module broken; its text becomes the message after ``what``."""


def brief(value: Any, limit: int = MAX_ECHO) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages that echo what was given."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text) - limit} more characters)"


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _expanded_size(root: yaml.Node) -> int:
    """Nodes of ``root`` with every alias followed, counted without expanding anything.

    :raise _Refused: the document refers to itself, or expands past :data:`MAX_NODES`.
    """
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        children = _children(node)
        if done:
            open_nodes.discard(id(node))
            sizes[id(node)] = min(1 + sum(sizes[id(c)] for c in children), MAX_NODES + 1)
            continue
        if id(node) in sizes:
            continue
        if id(node) in open_nodes:
            raise _Refused(f"line {_line(node)}: an alias refers to a node that contains it")
        open_nodes.add(id(node))
        stack.append((node, True))
        stack.extend((c, False) for c in children if id(c) not in sizes)
    size = sizes[id(root)]
    if size > MAX_NODES:
        raise _Refused(
            f"it expands to more than {MAX_NODES:,} values once its aliases are followed "
            "(nested aliases: a 'billion laughs' document?)"
        )
    return size


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


class StrictLoader(_Base):
    """``SafeLoader`` that refuses duplicate keys, self-reference and documents past :data:`MAX_NODES`."""

    def construct_document(self, node: yaml.Node) -> Any:
        _expanded_size(node)
        return super().construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Hashable, Any]:
        # Typed as SafeConstructor's; a scalar tagged ``!!map`` still arrives here, and
        # SafeConstructor refuses it with its own message.
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = first.get(key)
                except TypeError:  # an unhashable key: SafeLoader's own message names it
                    continue
                if seen is not None:
                    where = (
                        f"lines {seen} and {_line(key_node)}" if seen != _line(key_node) else f"line {seen}"
                    )
                    raise _Refused(f"key {brief(key)} appears twice ({where}); give each key once")
                first[key] = _line(key_node)
        return super().construct_mapping(node, deep=deep)


def _problem(exc: yaml.YAMLError, text: str) -> str:
    """One line describing a YAML error in ``text``: where and what."""
    if isinstance(exc, _Refused):
        return str(exc)
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = str(getattr(exc, "problem", None) or getattr(exc, "context", None) or exc)
    problem = " ".join(problem.split())[:MAX_ECHO]
    if mark is None:
        return f"not valid YAML: {problem}"
    lines = text.splitlines()
    if mark.line < len(lines) and "\t" in lines[mark.line][: mark.column + 1]:
        problem += " (a tab: YAML indents with spaces)"
    return f"not valid YAML at line {mark.line + 1}, column {mark.column + 1}: {problem}"


def load_yaml_text(text: str, what: str) -> Any:
    """Parse one YAML document with the rules of this module.

    :param text: the YAML.
    :param what: names the source in messages, e.g. ``"config file 'a.yml'"``.
    :raise ConfigError: invalid YAML, a duplicate key, or a document past the bounds.
    """
    try:
        return yaml.load(text, Loader=StrictLoader)  # a SafeLoader: no Python objects
    except yaml.YAMLError as exc:
        raise ConfigError(f"{what}: {_problem(exc, text)}") from None
    except RecursionError:
        raise ConfigError(f"{what}: nested too deeply to be a config") from None


def load_yaml_file(path: str | Path, what: str = "config file") -> Any:
    """Read and parse a YAML file (see :func:`load_yaml_text`); an empty file is ``None``.

    :param path: the file.
    :param what: the kind of file, for messages (``"config file"`` gives ``config file 'a.yml'``).
    :raise ConfigError: unreadable, not UTF-8, or refused by :func:`load_yaml_text`.
    """
    path = Path(path)
    source = f"{what} '{path}'"
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{source}: not UTF-8 text (a YAML file is expected)") from None
    except OSError as exc:
        raise ConfigError(f"{source}: cannot be read ({exc.strerror or exc})") from None
    return load_yaml_text(text, source)
