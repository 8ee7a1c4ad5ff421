"""Read YAML config files into validated, typed objects; the only place YAML is read.

Rules applied before validation:

* a string value ending in ``.yaml``/``.yml`` is replaced by the content of that file, resolved
  relative to the file that names it, so any section can live in its own file (references may
  nest; cycles are errors);
* a string value ending in ``.tir``/``.csv`` becomes an absolute path, relative to the file that
  names it; a missing file is an error.

Every file read must be sane (:func:`read_text`, :func:`read_yaml`): UTF-8 text of at most
:data:`MAX_BYTES`, nesting at most :data:`MAX_DEPTH` levels, at most :data:`MAX_NODES` values in
one load with every alias expanded (an alias bomb is refused from the event stream, before
anything is built), scalar keys each given once per mapping, no YAML 1.1 base-60 numbers
(``1:30``), and a mapping at the top.  A referenced file that breaks a rule is reported after
the key that names it; several unknown (or missing) keys of one mapping, or the same error in
several elements of one list, are one line.

The kind of a file (car, track, differential, ...) is told from its top-level keys
(:func:`detect_kind`); a file of the wrong kind for a command, or a section given as the path of
a file of the wrong kind, is one line saying so instead of one line per unknown key.

Every problem is reported as one line ``file:line: key.path: message`` (the file being the one
that holds the key), all problems of a file at once, as a :class:`~lsd_ocp.errors.ConfigError`.
"""

from __future__ import annotations

import functools
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, TypeAdapter, ValidationError

from lsd_ocp.config._base import PATH_SUFFIXES, is_file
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


#: Limits on what one read may contain (a config file is a few hundred nodes).
MAX_BYTES = 10 * 1024 * 1024
#: Deepest nesting of lists and mappings in one file.
MAX_DEPTH = 64
#: Most nodes in one load, counting every file read and every alias as fully expanded.
MAX_NODES = 200_000
#: Longest chain of files referencing files.
MAX_EMBED_DEPTH = 16

# Leading bytes of binary formats someone may pass by mistake, and their names.
_MAGIC = (
    (b"\x89PNG\r\n\x1a\n", "a PNG image"),
    (b"\x89HDF\r\n\x1a\n", "an HDF5 file (a result file?)"),
    (b"%PDF-", "a PDF document"),
    (b"PK\x03\x04", "a ZIP archive (or an Office document)"),
    (b"\xff\xd8\xff", "a JPEG image"),
    (b"GIF8", "a GIF image"),
    (b"\x7fELF", "an executable"),
    (b"\x1f\x8b", "a gzip archive"),
)


def read_text(path: Path, *, what: str = "YAML", latin1: bool = False) -> str:
    """The text of ``path``, refusing what is not a text file (one-line ConfigError).

    Binary formats, UTF-16/UTF-32 (with or without a byte-order mark), NUL bytes, files over
    :data:`MAX_BYTES` and bytes that are not UTF-8 are errors naming the file (and the line of
    the first bad byte).  A UTF-8 byte-order mark is dropped.  With ``latin1`` (``.tir`` files,
    often written by Windows tools) non-UTF-8 bytes are read as Latin-1 instead.
    """
    name = _display(path)
    if not is_file(path):
        raise ConfigError(f"{name}: file not found")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ConfigError(
                f"{name}: file too large ({size / 2**20:.1f} MiB; a {what} file may have at "
                f"most {MAX_BYTES // 2**20} MiB)"
            )
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{name}: cannot read the file: {exc.strerror or exc}") from None
    for magic, kind in _MAGIC:
        if raw.startswith(magic):
            raise ConfigError(f"{name}: this is {kind}, not a {what} file")
    if raw.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        raise ConfigError(f"{name}: the file is UTF-32 encoded; save it as UTF-8")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{name}: the file is UTF-16 encoded; save it as UTF-8")
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if b"\x00" in raw:
        head = raw[:4096]
        even, odd = head[0::2], head[1::2]
        if len(head) >= 2 and max(even.count(0) / len(even), odd.count(0) / max(len(odd), 1)) > 0.4:
            raise ConfigError(
                f"{name}: the file looks UTF-16 encoded (without a byte-order mark); "
                "save it as UTF-8"
            )
        line = raw[: raw.index(b"\x00")].count(b"\n") + 1
        raise ConfigError(f"{name}:{line}: not a text file (it contains NUL bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        if latin1:
            return raw.decode("latin-1")
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(
            f"{name}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); save the file as UTF-8"
        ) from None


class _Budget:
    """Nodes left for one load (all files, aliases expanded)."""

    def __init__(self, nodes: int | None = None):
        self.left = MAX_NODES if nodes is None else nodes


_FLOW_RE = re.compile(r"""[\[\]{}\n'"#]""")


def _starts_value(text: str, pos: int, depth: int) -> bool:
    """Whether a bracket or quote at ``pos`` begins a value (not inside a plain scalar)."""
    k = pos - 1
    while k >= 0 and text[k] in " \t":
        k -= 1
    c = text[k] if k >= 0 else "\n"
    if depth > 0:
        return c in "[{,:?\n"
    return c in ":\n" or (c in "-?" and (k == 0 or text[k - 1] in " \t\n"))


def _flow_depth(text: str, name: str) -> None:
    """Refuse flow collections (``[[[[...``) nested deeper than :data:`MAX_DEPTH`.

    PyYAML's scanner looks ahead over every unclosed bracket before the parser sees the first
    one (quadratic time), so this linear pass runs first.  Brackets and quotes count only where
    they begin a value, quoted scalars and comments are skipped.
    """
    depth, line, i = 0, 1, 0
    while True:
        m = _FLOW_RE.search(text, i)
        if m is None:
            return
        ch, pos, i = m.group(), m.start(), m.end()
        if ch == "\n":
            line += 1
        elif ch == "#":
            if pos == 0 or text[pos - 1] in " \t\n":
                j = text.find("\n", i)
                i = len(text) if j < 0 else j
        elif ch in "[{":
            if depth > 0 or _starts_value(text, pos, depth):
                depth += 1
                if depth > MAX_DEPTH:
                    raise ConfigError(f"{name}:{line}: nesting deeper than {MAX_DEPTH} levels")
        elif ch in "]}":
            depth = max(depth - 1, 0)
        elif _starts_value(text, pos, depth):  # a quoted scalar: skip to its closing quote
            j = text.find(ch, i)
            while (
                j > 0
                and (
                    (ch == "'" and text.startswith("'", j + 1))  # '' inside '...'
                    or (ch == '"' and (j - len(text[:j].rstrip("\\"))) % 2 == 1)  # \" inside "..."
                )
            ):
                j = text.find(ch, j + (2 if ch == "'" else 1))
            end = len(text) if j < 0 else j + 1
            line += text.count("\n", i, end)
            i = end


def _scan(text: str, name: str, budget: _Budget) -> list[yaml.Event]:
    """Check nesting depth and the expanded size (aliases included) from the event stream.

    The parser is iterative, so this runs before the (recursive) composer and before any alias
    is expanded: a 3000-deep nesting or an alias bomb ("billion laughs") is refused in
    milliseconds.
    """
    sizes: dict[str, int] = {}
    stack: list[list[Any]] = []  # [anchor, expanded size] of each open collection
    total = 0

    def add(n: int, ev: yaml.Event) -> None:
        nonlocal total
        if stack:
            stack[-1][1] += n
        else:
            total += n
        if total + sum(s for _, s in stack) > budget.left:
            line = ev.start_mark.line + 1 if ev.start_mark else None
            raise ConfigError(
                f"{name}{f':{line}' if line else ''}: too many values (more than "
                f"{MAX_NODES} in one load, every alias expanded); a config file needs far fewer"
            )

    events: list[yaml.Event] = []
    for ev in yaml.parse(text, Loader=yaml.SafeLoader):
        events.append(ev)
        if isinstance(ev, yaml.CollectionStartEvent):
            if len(stack) >= MAX_DEPTH:
                raise ConfigError(
                    f"{name}:{ev.start_mark.line + 1}: nesting deeper than {MAX_DEPTH} levels"
                )
            stack.append([ev.anchor, 1])
        elif isinstance(ev, yaml.CollectionEndEvent):
            anchor, size = stack.pop()
            if anchor is not None:
                sizes[anchor] = size
            add(size, ev)
        elif isinstance(ev, yaml.ScalarEvent):
            if ev.anchor is not None:
                sizes[ev.anchor] = 1
            add(1, ev)
        elif isinstance(ev, yaml.AliasEvent):
            add(sizes.get(ev.anchor, 1), ev)
    budget.left -= total
    return events


class _Replay(yaml.composer.Composer, yaml.resolver.Resolver):
    """PyYAML's composer fed with the events :func:`_scan` collected (the text is parsed once)."""

    def __init__(self, events: list[yaml.Event]):
        yaml.composer.Composer.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self._events, self._next = events, 0

    def check_event(self, *choices: type) -> bool:
        if self._next >= len(self._events):
            return False
        return not choices or isinstance(self._events[self._next], choices)

    def peek_event(self) -> yaml.Event:
        return self._events[self._next]

    def get_event(self) -> yaml.Event:
        self._next += 1
        return self._events[self._next - 1]


class _Converter:
    """Composed YAML nodes to Python data, recording the line of every key path.

    Keys must be scalars, a key may appear once per mapping, merge keys (``<<``) are refused;
    each problem is a ConfigError naming the file, line and key path.
    """

    def __init__(self, name: str):
        self.name = name
        self.lines: dict[KeyPath, int] = {}
        self.constructor = yaml.constructor.SafeConstructor()

    def data(self, node: yaml.Node, prefix: KeyPath) -> Any:
        self.lines[prefix] = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            first: dict[Any, int] = {}
            for key_node, value_node in node.value:
                line = key_node.start_mark.line + 1
                where = f"{self.name}:{line}"
                if not isinstance(key_node, yaml.ScalarNode):
                    what = "list" if isinstance(key_node, yaml.SequenceNode) else "mapping"
                    raise ConfigError(
                        f"{where}: {_key_str(prefix)}: a {what} used as a key; keys are plain names"
                    )
                if key_node.tag == "tag:yaml.org,2002:merge":
                    raise ConfigError(
                        f"{where}: {_key_str(prefix)}: merge keys (<<) are not supported; "
                        "write the keys out"
                    )
                key = self.scalar(key_node, prefix)
                if not isinstance(key, str):  # 1:, true:, ~:, 2020-01-01: are not names
                    raise ConfigError(
                        f"{where}: {_key_str(prefix)}: the key {key_node.value!r} is read as "
                        f"{type(key).__name__} {key!r}; keys are names (quote it if it is one)"
                    )
                if key in first:
                    raise ConfigError(
                        f"{where}: {_key_str((*prefix, key))}: duplicate key (lines "
                        f"{first[key]} and {line}); each key may appear once"
                    )
                first[key] = line
                out[key] = self.data(value_node, (*prefix, key))
                self.lines[(*prefix, key)] = line
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self.data(v, (*prefix, i)) for i, v in enumerate(node.value)]
        return self.scalar(node, prefix)

    def scalar(self, node: yaml.Node, prefix: KeyPath = ()) -> Any:
        line = node.start_mark.line + 1
        key = f" {_key_str(prefix)}:" if prefix else ""
        try:
            value = self.constructor.construct_object(node)
        except yaml.YAMLError as exc:  # e.g. an unknown tag
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise ConfigError(f"{self.name}:{line}:{key} invalid YAML: {problem}") from None
        if (
            isinstance(value, int | float)
            and not isinstance(value, bool)
            and isinstance(node.value, str)
            and ":" in node.value
            and node.style is None
        ):  # YAML 1.1 base 60: 1:30 is 90
            raise ConfigError(
                f"{self.name}:{line}:{key} {node.value} is a base-60 number in YAML 1.1 "
                f"({value!r}); write the number itself, or quote it if it is text"
            )
        return value


def _yaml_error(name: str, exc: yaml.YAMLError) -> ConfigError:
    if isinstance(exc, yaml.reader.ReaderError):
        return ConfigError(
            f"{name}: not a text file (character 0x{exc.character:02x} at position {exc.position})"
        )
    mark = getattr(exc, "problem_mark", None)
    where = f":{mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return ConfigError(f"{name}{where}: invalid YAML: {problem}")


def parse_yaml(
    text: str, name: str, budget: _Budget | None = None
) -> tuple[Any, dict[KeyPath, int]]:
    """Parse YAML text (``name`` is used in messages); returns data and key-path lines.

    Applies every limit of :func:`read_yaml` except the file checks; an empty text is None.
    """
    budget = budget or _Budget()
    try:
        _flow_depth(text, name)
        node = _Replay(_scan(text, name, budget)).get_single_node()
    except yaml.YAMLError as exc:
        raise _yaml_error(name, exc) from None
    if node is None:
        return None, {}
    conv = _Converter(name)
    return conv.data(node, ()), conv.lines


def read_yaml(path: Path, budget: _Budget | None = None) -> tuple[Any, dict[KeyPath, int]]:
    """Parse one YAML file; returns its data (a mapping) and the line number of every key path.

    The file must be UTF-8 text of at most :data:`MAX_BYTES`, nest at most :data:`MAX_DEPTH`
    levels, hold at most :data:`MAX_NODES` values with aliases expanded, have scalar keys that
    each appear once per mapping, and hold a mapping at the top level; anything else is a
    one-line ConfigError naming the file.
    """
    path = Path(path)
    name = _display(path)
    data, lines = parse_yaml(read_text(path), name, budget)
    if data is None:
        raise ConfigError(f"{name}: the file is empty (expected a mapping of keys)")
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{name}: expected a mapping of keys at the top level, got {_type_name(data)}"
        )
    return data, lines


def _type_name(value: Any) -> str:
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"the text {value[:40]!r}"
    return f"{type(value).__name__} {value!r}"[:60]


def _resolve(
    data: Any,
    base: Path,
    prefix: KeyPath,
    src: Source,
    stack: tuple[Path, ...],
    errors: list[str],
    budget: _Budget | None = None,
) -> Any:
    """Embed referenced YAML files and absolutise data-file paths (see module docstring)."""
    budget = budget or _Budget()
    if isinstance(data, Mapping):
        return {
            k: _resolve(v, base, (*prefix, k), src, stack, errors, budget) for k, v in data.items()
        }
    if isinstance(data, list):
        return [
            _resolve(v, base, (*prefix, i), src, stack, errors, budget) for i, v in enumerate(data)
        ]
    if isinstance(data, str) and data.lower().endswith(PATH_SUFFIXES) and "\n" not in data:
        target = (base / data).expanduser()
        here, line = src.locate(prefix)
        where = f"{_display(here)}{f':{line}' if line else ''}: {_key_str(prefix)}"
        if not is_file(target):
            errors.append(f"{where}: file not found: {data} (looked for {_display(target)})")
            return data
        target = target.resolve()
        if not data.lower().endswith(_EMBED_SUFFIXES):
            return str(target)
        if target in stack:
            errors.append(f"{where}: circular reference to {_display(target)}")
            return data
        if len(stack) >= MAX_EMBED_DEPTH:
            errors.append(f"{where}: files reference files more than {MAX_EMBED_DEPTH} deep")
            return data
        try:
            sub, sub_lines = read_yaml(target, budget)
        except ConfigError as exc:  # the key that names the file, then what is wrong with it
            errors.extend(f"{where}: {m}" for m in exc.messages)
            return data
        src.files[prefix] = target
        for k, v in sub_lines.items():
            src.lines[(*prefix, *k)] = v
        return _resolve(sub, target.parent, prefix, src, (*stack, target), errors, budget)
    return data


def load_data(path: str | Path) -> tuple[Any, Source]:
    """Read ``path`` and every file it references; returns the merged data and its sources."""
    path = Path(path)
    budget = _Budget()
    data, lines = read_yaml(path, budget)
    src = Source(files={(): path.resolve() if is_file(path) else path}, lines=dict(lines))
    errors: list[str] = []
    merged = _resolve(data, path.resolve().parent, (), src, (path.resolve(),), errors, budget)
    if errors:
        raise ConfigError(list(dict.fromkeys(errors)))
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


# ---------------------------------------------------------------------------------------------
# kinds of file

#: The kinds of config file, as named in messages.
KINDS = ("car", "track", "differential", "tyre", "manoeuvre", "sweep", "track source")

#: What each command takes (for "this is a car file; `lap` takes a track file").
TAKES = {
    "lap": "a track file",
    "gg": "car files (or differential files after a car file, with --phases)",
    "sim": "a manoeuvre file",
    "sweep": "a sweep file",
    "diff-map": "a differential or car file",
    "--diff": "a differential file",
}

#: The command that takes each kind (when no command is running, e.g. the library is used).
_COMMAND_OF = {"track": "lap", "car": "gg", "manoeuvre": "sim", "sweep": "sweep",
               "differential": "diff-map"}  # fmt: skip


def _kind_schemas() -> dict[str, Any]:
    from lsd_ocp.config.car import CarConfig
    from lsd_ocp.config.differential import DiffConfig
    from lsd_ocp.config.lap import LapConfig
    from lsd_ocp.config.manoeuvre import Manoeuvre
    from lsd_ocp.config.sweep import SweepSpec
    from lsd_ocp.config.track import TrackSource
    from lsd_ocp.config.tyre import TyreConfig

    return {
        "car": CarConfig,
        "track": LapConfig,
        "differential": DiffConfig,
        "tyre": TyreConfig,
        "manoeuvre": Manoeuvre,
        "sweep": SweepSpec,
        "track source": TrackSource,
    }


@functools.cache
def _kind_signatures() -> tuple[dict[str, frozenset[str]], dict[str, tuple[str, frozenset[str]]]]:
    """Top-level field names of each kind (all union members) and each union's tag values."""
    import typing

    fields: dict[str, frozenset[str]] = {}
    tags: dict[str, tuple[str, frozenset[str]]] = {}
    for kind, schema in _kind_schemas().items():
        members = [m for m in _members(schema) if isinstance(m, type) and issubclass(m, BaseModel)]
        fields[kind] = frozenset(f for m in members for f in m.model_fields)
        if len(members) > 1:
            common = set.intersection(*(set(m.model_fields) for m in members))
            for name in sorted(common):
                values = [typing.get_args(m.model_fields[name].annotation) for m in members]
                if all(
                    typing.get_origin(m.model_fields[name].annotation) is typing.Literal
                    for m in members
                ):
                    tags[kind] = (name, frozenset(v for vs in values for v in vs))
    return fields, tags


def detect_kind(data: Any) -> str | None:
    """Which kind of config file (:data:`KINDS`) ``data`` is, from its top-level keys.

    A key that only one kind has counts for that kind, and so does the tag of a union
    (``type: plate`` for a differential, ``type: csv`` for a track source, ``model: mf`` for a
    tyre).  The kind with most such keys wins; None without any, or on a tie.
    """
    if not isinstance(data, Mapping):
        return None
    fields, tags = _kind_signatures()
    keys = {k for k in data if isinstance(k, str)} - {"name", "description"}
    owners = {k: [kind for kind in KINDS if k in fields[kind]] for k in keys}
    score = dict.fromkeys(KINDS, 0)
    for kinds in owners.values():
        if len(kinds) == 1:
            score[kinds[0]] += 2
    for kind, (tag, values) in tags.items():
        if isinstance(data.get(tag), str) and data[tag] in values:
            score[kind] += 2
    best = max(score.values())
    top = [kind for kind in KINDS if score[kind] == best]
    return top[0] if best > 0 and len(top) == 1 else None


def _command() -> str | None:
    """The name of the lsd-ocp command being run, if any (for messages)."""
    click = sys.modules.get("click")
    ctx = click.get_current_context(silent=True) if click is not None else None
    return ctx.info_name if ctx is not None and ctx.parent is not None else None


def kind_error(name: str, found: str, wanted: str, command: str | None = None) -> ConfigError:
    """'FILE: this is a car file; `lap` takes a track file'."""
    command = command or _command() or _COMMAND_OF.get(wanted)
    if command is None:
        return ConfigError(f"{name}: this is {_a(found)} file; expected {_a(wanted)} file")
    takes = TAKES.get(command, f"{_a(wanted)} file")
    return ConfigError(f"{name}: this is {_a(found)} file; `{command}` takes {takes}")


def _a(kind: str) -> str:
    return ("an " if kind[0] in "aeiou" else "a ") + kind


def expect_kind(data: Any, path: str | Path, wanted: str, command: str | None = None) -> None:
    """Raise :func:`kind_error` if ``data`` (the content of ``path``) is another kind of file."""
    found = detect_kind(data)
    if found is not None and found != wanted:
        raise kind_error(_display(Path(path)), found, wanted, command)


def _missing_tag(kind: str) -> str | None:
    tag = _kind_signatures()[1].get(kind)
    if tag is None:
        return None
    name, values = tag
    return (
        f"this looks like {_a(kind)} file but it has no `{name}:` key; expected one of "
        + ", ".join(sorted(values))
    )


def _kind_of_type(tp: Any) -> str | None:
    """The kind (:data:`KINDS`) whose schema is the type ``tp`` (a field annotation)."""
    if tp is None:
        return None
    ids = {id(m) for m in _members(tp)}
    return next((k for k, v in _kind_schemas().items() if {id(m) for m in _members(v)} == ids),
                None)  # fmt: skip


def _field_type(schema: Any, path: KeyPath) -> Any:
    """The annotation of the field at ``path`` of ``schema`` (None through unions or lists)."""
    current = schema
    for part in path:
        members = _members(current)
        model = members[0] if len(members) == 1 else None
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        fld = model.model_fields.get(part) if isinstance(part, str) else None
        if fld is None:
            return None
        current = fld.annotation
    return current


#: Sections typed as plain mappings that hold a whole file of a known kind, per file kind.
_FILE_SECTIONS: dict[str, dict[KeyPath, str]] = {
    "sweep": {("base",): "car", ("metric", "track"): "track"},
}


def _swept_kind(prefix: KeyPath) -> str | None:
    """The kind of file a sweep's ``set``/``parameters`` value at ``prefix`` must be."""
    shape = {"set": 2, "parameters": 3}.get(str(prefix[0])) if prefix else None
    if shape is None or len(prefix) != shape or not isinstance(prefix[1], str):
        return None
    schemas = _kind_schemas()
    keys = prefix[1].split(".")
    if keys[0] == "track":
        return _kind_of_type(_field_type(schemas["track"], tuple(keys[1:])))
    return _kind_of_type(_field_type(schemas["car"], tuple(keys)))


def _embedded_kind_errors(data: Any, schema: Any, src: Source) -> dict[KeyPath, str]:
    """One line per section given as a file of the wrong kind (a track file as a car's
    ``differential``), keyed by the section's key path."""
    out: dict[KeyPath, str] = {}
    root = next((k for k, v in _kind_schemas().items() if v is schema), None)
    for prefix, file in sorted(src.files.items(), key=lambda kv: len(kv[0])):
        if not prefix or any(prefix[: len(p)] == p for p in out):
            continue  # the top level, or inside a file already reported
        want = (
            _kind_of_type(_field_type(schema, prefix))
            or _FILE_SECTIONS.get(root or "", {}).get(prefix)
            or (_swept_kind(prefix) if root == "sweep" else None)
        )
        sub = data
        for part in prefix:
            if isinstance(sub, list) and isinstance(part, int) and 0 <= part < len(sub):
                sub = sub[part]
            else:
                sub = sub.get(part) if isinstance(sub, Mapping) else None
        found = detect_kind(sub)
        if found is None or found == want:
            continue
        expected = f"{_a(want)} file" if want is not None else None
        if expected is None:  # a section that is no kind of file of its own (vehicle:, aero:)
            tp = _field_type(schema, prefix)
            model = _members(tp)[0] if tp is not None and len(_members(tp)) == 1 else None
            if not (isinstance(model, type) and issubclass(model, BaseModel)):
                continue
            expected = f"the keys of the `{prefix[-1]}` section"
        parent = max((p for p in src.files if p == prefix[: len(p)] and p != prefix), key=len)
        out[prefix] = (
            f"{_display(src.files[parent])}: {_key_str(prefix)}: {_display(file)} is "
            f"{_a(found)} file; expected {expected} here"
        )
    return out


def validate(data: Any, schema: Any, src: Source) -> Any:
    """Validate merged data against ``schema`` (a model class or an annotated union type),
    converting every error to one line.

    When ``data`` is the whole content of a file (as :func:`load_data` returns it) and does not
    validate, a file of another kind (:func:`detect_kind`) gets the one line of
    :func:`kind_error` instead of one line per key; so does a section given as the path of a
    file of the wrong kind (``differential: track.yaml``).
    """
    f, _ = src.locate(())
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{_display(f)}: expected a mapping of keys at the top level, got {type(data).__name__}"
        )
    if any(v is schema for k, v in _kind_schemas().items() if k in _FILE_SECTIONS):
        wrong = _embedded_kind_errors(data, schema, src)  # checked later, per point, otherwise
        if wrong:
            raise ConfigError(list(wrong.values()))
    try:
        return TypeAdapter(schema).validate_python(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        whole_file = () in src.lines
        wanted = next((k for k, v in _kind_schemas().items() if v is schema), None)
        if whole_file and wanted is not None:
            found = detect_kind(data)
            if found is not None and found != wanted:
                raise kind_error(_display(f), found, wanted) from None
        from lsd_ocp.config.tir import TirError

        wrong = _embedded_kind_errors(data, schema, src)
        lines = list(wrong.values())
        # (error type, mapping) -> (index in lines, its keys, where the first one is)
        unknown: dict[tuple[str, KeyPath], tuple[int, list[str], str]] = {}
        for err in errors:
            loc = _data_loc(data, tuple(err.get("loc", ())))
            if any(loc[: len(p)] == p for p in wrong):
                continue  # reported as a file of the wrong kind
            cause = (err.get("ctx") or {}).get("error")
            if isinstance(cause, TirError) and cause.located:
                lines.append(str(cause))  # names the .tir file, its section and key
                continue
            if err.get("type") == "union_tag_not_found" and loc == () and wanted:
                hint = _missing_tag(wanted)
                if hint:
                    lines.append(f"{_display(f)}: {hint}")
                    continue
            fl, line = src.locate(loc)
            where = f"{_display(fl)}{f':{line}' if line else ''}"
            kind = err.get("type")
            if loc and isinstance(loc[-1], int) and kind not in ("extra_forbidden", "missing"):
                group = (f"element {kind}", loc[:-1])  # the same error in several elements
                if group in unknown:
                    unknown[group][1].append(str(loc[-1]))
                    continue
                unknown[group] = (len(lines), [str(loc[-1])], where)
            if kind in ("extra_forbidden", "missing") and loc:
                group = (kind, loc[:-1])
                if group in unknown:  # several unknown (or missing) keys of a mapping: one line
                    unknown[group][1].append(str(loc[-1]))
                    continue
                unknown[group] = (len(lines), [str(loc[-1])], where)
            lines.append(f"{where}: {_key_str(loc)}: {_friendly(err, schema, loc, data)}")
        for (kind, parent), (index, keys, where) in unknown.items():
            if len(keys) < 2:
                continue
            if kind.startswith("element "):
                message = lines[index].split(f"{_key_str((*parent, int(keys[0])))}: ", 1)[-1]
                lines[index] = (
                    f"{where}: {_key_str(parent)}[{', '.join(keys)}]: {message} (the first of "
                    f"{len(keys)} elements)"
                )
                continue
            if kind == "missing":
                lines[index] = (
                    f"{where}: {_key_str(parent)}: {len(keys)} required keys are missing: "
                    f"{', '.join(keys)}"
                )
                continue
            valid = lines[index].partition("; valid keys here: ")[2]
            hint = f"; valid keys here: {valid}" if valid else ""
            lines[index] = (
                f"{where}: {_key_str(parent)}: {len(keys)} unknown keys: {', '.join(keys)}"
                f"{_other_member(schema, data, parent, keys)}{hint}"
            )
        raise ConfigError(list(dict.fromkeys(lines))) from None


def _other_member(schema: Any, data: Any, parent: KeyPath, keys: list[str]) -> str:
    """' (keys of a `type: plate` differential)' when every key in ``keys`` belongs to one
    other member of the discriminated union that the mapping at ``parent`` is; else ''."""
    import typing

    tp: Any = schema
    sub = data
    for part in parent:
        sub = sub.get(part) if isinstance(sub, Mapping) else None
        tp = _field_type(tp, (part,)) if tp is not None else None
    for m in _members(tp) if tp is not None else []:
        if not (isinstance(m, type) and issubclass(m, BaseModel)) or not set(keys) <= set(
            m.model_fields
        ):
            continue
        for name, f in m.model_fields.items():
            if typing.get_origin(f.annotation) is typing.Literal and isinstance(sub, Mapping):
                (tag, *_) = typing.get_args(f.annotation)
                if sub.get(name) != tag:
                    return f" (keys of `{name}: {tag}`)"
    return ""


def load(path: str | Path, schema: type[M] | Any) -> M:
    """Read, resolve and validate a config file against ``schema``; raises ConfigError."""
    data, src = load_data(path)
    return validate(data, schema, src)


def dump_resolved(data: Any) -> str:
    """YAML text of merged config data (stored in result files)."""
    return yaml.safe_dump(data, sort_keys=False)
