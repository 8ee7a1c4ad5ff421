"""Read YAML config files into validated, typed objects; the only place YAML is read.

Rules applied before validation:

* a string value ending in ``.yaml``/``.yml`` is replaced by the content of that file, resolved
  relative to the file that names it, so any section can live in its own file (references may
  nest; cycles are errors);
* a string value ending in ``.tir``/``.csv`` becomes an absolute path, relative to the file that
  names it; a missing file is an error.

Every problem is reported as one line ``file:line: key.path: message`` (the file being the one
that holds the key), all problems of a file at once, as a :class:`~lsd_ocp.errors.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, TypeAdapter, ValidationError

from lsd_ocp.config._base import PATH_SUFFIXES
from lsd_ocp.errors import ConfigError

M = TypeVar("M", bound=BaseModel)

_EMBED_SUFFIXES = (".yaml", ".yml")

KeyPath = tuple[str | int, ...]


@dataclass
class Source:
    """Where the keys of a loaded tree came from: file per key path prefix, and line numbers."""

    files: dict[KeyPath, Path] = field(default_factory=dict)
    lines: dict[KeyPath, int] = field(default_factory=dict)

    def locate(self, path: KeyPath) -> tuple[Path, int | None]:
        """The file holding ``path`` and the line of its deepest known prefix."""
        best: KeyPath = ()
        for prefix in self.files:
            if len(prefix) > len(best) and path[: len(prefix)] == prefix:
                best = prefix
        line = None
        for n in range(len(path), -1, -1):
            if path[:n] in self.lines:
                line = self.lines[path[:n]]
                break
        return self.files[best], line


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _key_str(path: KeyPath) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def _node_to_data(node: yaml.Node, prefix: KeyPath, lines: dict[KeyPath, int]) -> Any:
    """Convert a composed YAML node to Python data, recording the line of every key."""
    lines[prefix] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = _scalar(key_node)
            out[key] = _node_to_data(value_node, (*prefix, key), lines)
            lines[(*prefix, key)] = key_node.start_mark.line + 1
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_node_to_data(v, (*prefix, i), lines) for i, v in enumerate(node.value)]
    return _scalar(node)


def _scalar(node: yaml.Node) -> Any:
    return yaml.SafeLoader(yaml.serialize(node)).get_single_data()


def read_yaml(path: Path) -> tuple[Any, dict[KeyPath, int]]:
    """Parse one YAML file; returns its data and the line number of every key path."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{_display(path)}: file not found")
    text = path.read_text(encoding="utf-8")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{_display(path)}{where}: invalid YAML: {problem}") from None
    if node is None:
        return {}, {}
    lines: dict[KeyPath, int] = {}
    try:
        data = _node_to_data(node, (), lines)
    except yaml.YAMLError as exc:  # e.g. a bad tag inside a scalar
        raise ConfigError(f"{_display(path)}: invalid YAML: {exc}") from None
    return data, lines


def _resolve(
    data: Any, base: Path, prefix: KeyPath, src: Source, stack: tuple[Path, ...], errors: list[str]
) -> Any:
    """Embed referenced YAML files and absolutise data-file paths (see module docstring)."""
    if isinstance(data, Mapping):
        return {k: _resolve(v, base, (*prefix, k), src, stack, errors) for k, v in data.items()}
    if isinstance(data, list):
        return [_resolve(v, base, (*prefix, i), src, stack, errors) for i, v in enumerate(data)]
    if isinstance(data, str) and data.lower().endswith(PATH_SUFFIXES) and "\n" not in data:
        target = (base / data).expanduser()
        here, line = src.locate(prefix)
        where = f"{_display(here)}{f':{line}' if line else ''}: {_key_str(prefix)}"
        if not target.is_file():
            errors.append(f"{where}: file not found: {data} (looked for {_display(target)})")
            return data
        target = target.resolve()
        if not data.lower().endswith(_EMBED_SUFFIXES):
            return str(target)
        if target in stack:
            errors.append(f"{where}: circular reference to {_display(target)}")
            return data
        try:
            sub, sub_lines = read_yaml(target)
        except ConfigError as exc:
            errors.extend(exc.messages)
            return data
        src.files[prefix] = target
        for k, v in sub_lines.items():
            src.lines[(*prefix, *k)] = v
        return _resolve(sub, target.parent, prefix, src, (*stack, target), errors)
    return data


def load_data(path: str | Path) -> tuple[Any, Source]:
    """Read ``path`` and every file it references; returns the merged data and its sources."""
    path = Path(path)
    data, lines = read_yaml(path)
    src = Source(files={(): path.resolve() if path.exists() else path}, lines=dict(lines))
    errors: list[str] = []
    merged = _resolve(data, path.resolve().parent, (), src, (path.resolve(),), errors)
    if errors:
        raise ConfigError(errors)
    return merged, src


def _friendly(err: dict[str, Any], model: Any, loc: KeyPath, data: Any) -> str:
    """One readable sentence for a pydantic error."""
    kind = err.get("type", "")
    ctx = err.get("ctx", {}) or {}
    got = err.get("input")
    got_s = repr(got) if not isinstance(got, Mapping | list) else type(got).__name__
    if kind == "extra_forbidden":
        valid = _valid_keys(model, loc[:-1], data)
        hint = f"; valid keys here: {', '.join(valid)}" if valid else ""
        return f"unknown key{hint}"
    if kind == "missing":
        return "required key is missing"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {
            "greater_than": ">",
            "greater_than_equal": ">=",
            "less_than": "<",
            "less_than_equal": "<=",
        }[kind]
        bound = next(iter(ctx.values())) if ctx else "?"
        return f"must be {op} {bound}, got {got_s}"
    if kind in (
        "float_type",
        "float_parsing",
        "int_type",
        "int_parsing",
        "int_from_float",
        "finite_number",
    ):
        want = "an integer" if kind.startswith("int") else "a number"
        return f"expected {want}, got {got_s}"
    if kind in ("bool_type", "bool_parsing"):
        return f"expected true or false, got {got_s}"
    if kind in ("string_type",):
        return f"expected a string, got {got_s}"
    if kind in ("list_type", "tuple_type"):
        return f"expected a list, got {got_s}"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"expected a mapping of keys (or the path of a YAML file), got {got_s}"
    if kind == "literal_error":
        return f"expected one of {ctx.get('expected', '?')}, got {got_s}"
    if kind == "union_tag_invalid":
        return (
            f"unknown {ctx.get('discriminator', 'type')} {ctx.get('tag', got_s)}; "
            f"expected one of {ctx.get('expected_tags', '?')}"
        )
    if kind == "union_tag_not_found":
        return f"missing key {ctx.get('discriminator', 'type')!s}"
    if kind in ("too_short", "too_long"):
        return err.get("msg", kind).replace("List", "list")
    msg = str(err.get("msg", kind))
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix) :]
    return msg


def _valid_keys(schema: Any, loc: KeyPath, data: Any) -> list[str]:
    """Field names of the sub-model at ``loc`` of ``data`` (for 'unknown key' hints).

    Union members are chosen by their tag (a Literal field) as it appears in the data.
    """
    current: Any = _pick(schema, data)
    cur_data = data
    for part in loc:
        if isinstance(part, int):
            cur_data = (
                cur_data[part] if isinstance(cur_data, list) and part < len(cur_data) else None
            )
            current = _pick(current, cur_data)
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return []
        if part not in current.model_fields:
            return []
        cur_data = cur_data.get(part) if isinstance(cur_data, Mapping) else None
        current = _pick(_unwrap(current.model_fields[part].annotation), cur_data)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return sorted(current.model_fields)
    return []


def _pick(tp: Any, data: Any) -> Any:
    """The member of a (discriminated) union that ``data`` selects; ``tp`` if not a union."""
    import typing

    members = _members(tp)
    if len(members) == 1:
        return members[0]
    for m in members:
        if not (isinstance(m, type) and issubclass(m, BaseModel)) or not isinstance(data, Mapping):
            continue
        for fname, f in m.model_fields.items():
            if typing.get_origin(f.annotation) is typing.Literal and data.get(
                fname
            ) in typing.get_args(f.annotation):
                return m
    return tp


def _members(tp: Any) -> list[Any]:
    import typing

    tp = _unwrap(tp)
    if typing.get_origin(tp) in (typing.Union, __import__("types").UnionType):
        return [_unwrap(a) for a in typing.get_args(tp)]
    return [tp]


def _unwrap(tp: Any) -> Any:
    import typing

    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    if typing.get_origin(tp) in (typing.Union, __import__("types").UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return _unwrap(args[0])
    if typing.get_origin(tp) in (list, tuple):
        args = typing.get_args(tp)
        return _unwrap(args[0]) if args else tp
    return tp


def _data_loc(raw: Any, loc: tuple[Any, ...]) -> KeyPath:
    """Map a pydantic error location onto the raw data, dropping union-tag segments."""
    out: list[str | int] = []
    cur = raw
    for i, part in enumerate(loc):
        nxt = loc[i + 1] if i + 1 < len(loc) else None
        if (
            isinstance(cur, Mapping)
            and isinstance(part, str)
            and nxt is not None
            and any(isinstance(v, str) and v == part for v in cur.values())
            and (nxt in cur or nxt == part)
        ):
            continue  # the tag of a discriminated union that is also one of its keys
        if isinstance(cur, Mapping) and part in cur:
            cur = cur[part]
            out.append(part)
        elif isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            cur = cur[part]
            out.append(part)
        elif isinstance(part, str) and (part.startswith("function-") or "[" in part):
            continue  # validator wrappers and union member names
        elif isinstance(cur, Mapping) and any(v == part for v in cur.values()):
            continue  # the tag of a discriminated union
        else:
            out.append(part)  # a missing or unknown key
            cur = None
    return tuple(out)


def validate(data: Any, schema: Any, src: Source) -> Any:
    """Validate merged data against ``schema`` (a model class or an annotated union type),
    converting every error to one line."""
    if not isinstance(data, Mapping):
        f, _ = src.locate(())
        raise ConfigError(
            f"{_display(f)}: expected a mapping of keys at the top level, got {type(data).__name__}"
        )
    try:
        return TypeAdapter(schema).validate_python(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors(include_url=False):
            loc = _data_loc(data, tuple(err.get("loc", ())))
            f, line = src.locate(loc)
            where = f"{_display(f)}{f':{line}' if line else ''}"
            lines.append(f"{where}: {_key_str(loc)}: {_friendly(err, schema, loc, data)}")
        raise ConfigError(lines) from None


def load(path: str | Path, schema: type[M] | Any) -> M:
    """Read, resolve and validate a config file against ``schema``; raises ConfigError."""
    data, src = load_data(path)
    return validate(data, schema, src)


def dump_resolved(data: Any) -> str:
    """YAML text of merged config data (stored in result files)."""
    return yaml.safe_dump(data, sort_keys=False)
