"""Loading YAML configuration files into dataclasses, with errors a user can act on.

Drake's ``yaml_load_typed`` does the loading; before it runs, the file is read
and checked against the dataclass schema here, so that every mistake is one
`ConfigError` (a ``ValueError``) that names the file, the line and the key:

- a file that does not exist or cannot be read: "file not found" / "cannot read",
- a YAML syntax error: ``file:line: YAML syntax error: ...``,
- an unknown key: ``file:line: unknown key 'durration' in scenario; did you mean
  'duration'?`` (the closest valid key, by `difflib`),
- a value of the wrong kind: ``file:line: pushes[0].force: expected a number,
  got 'abc'``.

A check made after loading (a joint the URDF does not have, a negative weight) raises
``ConfigError(message, file, key="standing_pose.joint_positions.l_kne")``: the line of
that key is looked up in the file (`key_line`), so that it too names file:line.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

__all__ = ["ConfigError", "read_yaml_file", "check_node", "load_yaml_config", "closest",
           "key_line", "node_line"]


def node_line(node, key: str) -> int | None:
    """The line (1-based) of ``key`` in a composed YAML node tree: a dotted path with list
    indices, e.g. ``levels[1].tasks[0].weight`` or ``standing_pose.joint_positions.l_knee``
    (the line of the deepest part of it that exists; None if not even the first does)."""
    line = None
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", key):
        if isinstance(node, yaml.SequenceNode) and part.startswith("["):
            index = int(part[1:-1])
            if index >= len(node.value):
                return line
            node = node.value[index]
            line = _line(node)
        elif isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if str(key_node.value) == part:
                    node, line = value_node, _line(key_node)
                    break
            else:
                return line
        else:
            return line
    return line


def key_line(file, key: str) -> int | None:
    """The line of ``key`` (`node_line`) in the YAML file ``file``; None if the file
    cannot be read or parsed, or has no such key."""
    try:
        node = yaml.compose(Path(file).read_text(), Loader=yaml.SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    return None if node is None else node_line(node, key)


class ConfigError(ValueError):
    """A user error in a configuration file or option, located as precisely as known:
    ``file:line: message``. Without ``line``, the ``key`` (a dotted path, `node_line`;
    default: the path the message starts with, as in "contacts[0].body: ...") is looked
    up in ``file`` for it."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 key: str | None = None):
        self.file = None if file is None else str(file)
        if key is None:
            leading = re.match(r"([A-Za-z_]\w*(?:\[\d+\])?(?:\.\w+(?:\[\d+\])?)*)[:\s]", message)
            key = leading.group(1) if leading else None
        if line is None and key is not None and self.file is not None:
            line = key_line(self.file, key)
        self.line = line
        self.key = key
        self.message = message
        where = ""
        if self.file is not None:
            where = f"{self.file}:{line}: " if line is not None else f"{self.file}: "
        super().__init__(where + message)


def closest(word: str, candidates) -> str:
    """' did you mean 'x'?' for the closest candidate, else the list of valid ones."""
    candidates = sorted(str(c) for c in candidates)
    match = difflib.get_close_matches(str(word), candidates, n=1, cutoff=0.5)
    if match:
        return f"; did you mean '{match[0]}'?"
    return f"; valid: {', '.join(candidates)}" if candidates else ""


def read_yaml_file(path, what: str = "file", data: str | None = None) -> tuple[str, yaml.Node | None]:
    """The text of a YAML file (or the YAML text ``data``, named ``path`` in messages
    if given) and its node tree (for line numbers).

    Raises `ConfigError` for a missing or unreadable file and for YAML syntax
    errors (with the line of the error).
    """
    if data is None:
        path = Path(path)
        if not path.exists():
            raise ConfigError(f"{what} file not found", path)
        if path.is_dir():
            raise ConfigError(f"{what} file is a directory", path)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ConfigError(f"cannot read {what} file: {e.__class__.__name__}: "
                              f"{getattr(e, 'strerror', None) or e}", path) from None
    else:
        text = data
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark is not None else None
        problem = e.problem or e.context or "invalid YAML"
        raise ConfigError(f"YAML syntax error: {problem}", path, line) from None
    except yaml.YAMLError as e:
        raise ConfigError(f"YAML syntax error: {e}", path) from None
    return text, node


_NULL_TAG = "tag:yaml.org,2002:null"


def _line(node) -> int:
    return node.start_mark.line + 1


def _kind(node) -> str:
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    return repr(node.value)


def _tagged_variant(node, options, key: str, file):
    """The variant of a tagged union (``Union[A, B, ...]`` of dataclasses) that ``node``
    chooses by its tag (``!B {...}``, as Drake's ``yaml_load_typed`` reads it; no tag:
    the first, ``A``, unless ``A.is_tag_placeholder``: then a tag is needed); a
    `ConfigError` for an unknown tag (with the closest) or a scalar (a choice written
    as a plain name, as older files did)."""
    placeholder = getattr(options[0], "is_tag_placeholder", False)   # no default variant
    tags = {option.__name__: option for option in (options[1:] if placeholder else options)}
    listed = ", ".join(f"!{name}" for name in tags)
    if not isinstance(node, yaml.MappingNode):
        value = getattr(node, "value", "")
        named = [name for name, option in tags.items()
                 if str(value) and getattr(option, "kind", None) == str(value)]
        example = f"{key}: !{named[0]} {{}}" if named else f"{key}: !{next(iter(tags))} {{...}}"
        raise ConfigError(f"{key}: a choice is a tagged mapping now, e.g. '{example}' "
                          f"(one of {listed}), got {_kind(node)}", file, _line(node))
    if not node.tag.startswith("!"):
        if placeholder:
            raise ConfigError(f"{key}: needs a tag saying which it is, e.g. '!{next(iter(tags))} {{...}}' "
                              f"(one of {listed})", file, _line(node))
        return options[0]
    name = node.tag[1:]
    if name not in tags:
        raise ConfigError(f"{key}: unknown tag '!{name}'" + closest(f"!{name}", [f"!{t}" for t in tags])
                          + f" (one of {listed})", file, _line(node))
    return tags[name]


def check_node(node, schema, key: str, file, removed: dict | None = None) -> None:
    """Check a YAML node tree against a type (dataclass, one of Drake's serializable
    configs such as ``MultibodyPlantConfig`` (its ``__fields__``), list[T], dict[str, T],
    Optional[T], numpy array of floats, float, int, bool, str); raise `ConfigError` at
    the first problem.

    ``key`` is the dotted path of ``node`` (for messages); ``removed`` maps the dotted
    paths of keys that used to exist (or of a value that is a section now) to an
    explanation.
    """
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is typing.Union:
        options = [a for a in args if a is not type(None)]
        if type(None) in args and isinstance(node, yaml.ScalarNode) and node.tag == _NULL_TAG:
            return
        if len(options) > 1 and all(dataclasses.is_dataclass(o) for o in options):
            check_node(node, _tagged_variant(node, options, key, file), key, file, removed)
            return
        if len(options) > 1:   # one value or a list of them, e.g. Union[list[float], float]
            listed = [o for o in options if typing.get_origin(o) is list]
            scalar = [o for o in options if typing.get_origin(o) is not list]
            if isinstance(node, yaml.SequenceNode) and listed:
                check_node(node, listed[0], key, file, removed)
                return
            check_node(node, scalar[0], key, file, removed)
            if scalar[0] is float and node.tag == "tag:yaml.org,2002:int":
                node.tag = "tag:yaml.org,2002:float"   # (Drake's Union takes no int for a float)
            return
        check_node(node, options[0], key, file, removed)
        return
    if dataclasses.is_dataclass(schema):
        if not isinstance(node, yaml.MappingNode):
            hint = (removed or {}).get(key)   # a value that is a section now
            raise ConfigError(f"{key or 'top level'}: expected a mapping of keys, got {_kind(node)}"
                              + (f" ({hint})" if hint else ""), file, _line(node))
        hints = typing.get_type_hints(schema)
        names = [f.name for f in dataclasses.fields(schema)]
        seen = set()
        for key_node, value_node in node.value:
            name = str(key_node.value)
            where = f"{key}.{name}" if key else name
            if name in seen:
                raise ConfigError(f"duplicate key '{where}'", file, _line(key_node))
            seen.add(name)
            if name not in names:
                hint = (removed or {}).get(where)
                message = f"unknown key '{name}'" + (f" in {key}" if key else "")
                message += f" ({hint})" if hint else closest(name, names)
                raise ConfigError(message, file, _line(key_node))
            check_node(value_node, hints[name], where, file, removed)
        return
    drake_fields = getattr(schema, "__fields__", None)
    if drake_fields is not None and not dataclasses.is_dataclass(schema):
        # Drake's serializable configs (MultibodyPlantConfig, SimulatorConfig,
        # VisualizationConfig, Rgba, ...): their fields and types in ``__fields__``.
        if not isinstance(node, yaml.MappingNode):
            raise ConfigError(f"{key or 'top level'}: expected a mapping of keys, got {_kind(node)}", file, _line(node))
        types = {f.name: f.type for f in drake_fields}
        for key_node, value_node in node.value:
            name = str(key_node.value)
            where = f"{key}.{name}" if key else name
            if name not in types:
                raise ConfigError(f"unknown key '{name}'" + (f" in {key}" if key else "") + closest(name, types),
                                  file, _line(key_node))
            check_node(value_node, types[name], where, file, removed)
        return
    if schema is np.ndarray:
        if not isinstance(node, yaml.SequenceNode):
            raise ConfigError(f"{key}: expected a list of numbers, got {_kind(node)}", file, _line(node))
        for i, item in enumerate(node.value):
            check_node(item, float, f"{key}[{i}]", file, removed)
        return
    if origin is list:
        if not isinstance(node, yaml.SequenceNode):
            raise ConfigError(f"{key}: expected a list, got {_kind(node)}", file, _line(node))
        for i, item in enumerate(node.value):
            check_node(item, args[0], f"{key}[{i}]", file, removed)
        return
    if origin is dict:
        if not isinstance(node, yaml.MappingNode):
            raise ConfigError(f"{key}: expected a mapping, got {_kind(node)}", file, _line(node))
        for key_node, value_node in node.value:
            check_node(value_node, args[1], f"{key}.{key_node.value}", file, removed)
        return
    if not isinstance(node, yaml.ScalarNode) or node.tag == _NULL_TAG:
        expected = {float: "a number", int: "an integer", bool: "true or false",
                    str: "a string"}.get(schema, str(schema))
        got = "nothing" if isinstance(node, yaml.ScalarNode) else _kind(node)
        raise ConfigError(f"{key}: expected {expected}, got {got}", file, _line(node))
    if schema is float:
        try:
            value = float(node.value)
        except ValueError:
            raise ConfigError(f"{key}: expected a number, got {node.value!r}", file, _line(node)) from None
        if math.isnan(value):
            raise ConfigError(f"{key}: expected a number, got {node.value!r}", file, _line(node))
    elif schema is int:
        try:
            int(node.value)
        except ValueError:
            raise ConfigError(f"{key}: expected an integer, got {node.value!r}", file, _line(node)) from None
    elif schema is bool:
        if node.tag != "tag:yaml.org,2002:bool":
            raise ConfigError(f"{key}: expected true or false, got {node.value!r}", file, _line(node))


_INT = re.compile(r"[-+]?[0-9]+")


def _scalars(node):
    """Every scalar node of a node tree."""
    if isinstance(node, yaml.ScalarNode):
        yield node
    elif isinstance(node, yaml.SequenceNode):
        for item in node.value:
            yield from _scalars(item)
    elif isinstance(node, yaml.MappingNode):
        for _, value in node.value:
            yield from _scalars(value)


def load_yaml_config(path, schema, what: str, removed: dict | None = None, *,
                     data: str | None = None, defaults=None):
    """An instance of the dataclass ``schema`` from the YAML file ``path`` (or the YAML
    text ``data``, named ``path`` in messages, e.g. "--set").

    Keys left out keep the values of ``defaults`` (an instance of ``schema``, unchanged;
    default: the dataclass defaults), also inside nested configs, as Drake's
    ``yaml_load_typed(defaults=...)``. Every problem is a `ConfigError` naming the
    file (and line and key where there is one).
    """
    text, node = read_yaml_file(path, what, data)
    if node is None:
        raise ConfigError(f"{what} file is empty", path)
    check_node(node, schema, "", path, removed)
    if any(n.tag == "tag:yaml.org,2002:float" and _INT.fullmatch(n.value) for n in _scalars(node)):
        text = yaml.serialize(node, Dumper=yaml.SafeDumper)   # the ints check_node made floats
    try:
        if defaults is None:
            return yaml_load_typed(schema=schema, data=text)
        return yaml_load_typed(schema=schema, data=text, defaults=defaults)
    except (RuntimeError, ValueError, TypeError) as e:  # anything the check above missed
        raise ConfigError(str(e), path) from None
