"""Typed dataclass configs: YAML load/save with `_include_` composition, strict typing, overrides.

A config is a (nested) dataclass. YAML files are plain mappings; `from_dict` turns one into the
dataclass and checks every value against the field's type, `to_dict`/`save_yaml` go back.
`apply_overrides` takes command-line style `dotted.key=value` strings. Every problem raises
`ConfigError` with a one-line message that names the dotted key.

A `dict[str, X]` field is closed: overrides may change its entries but not add new ones, unless
the field is declared open, e.g. `field(default_factory=dict, metadata={"open": True})`.
"""

from __future__ import annotations

import argparse
import dataclasses
import difflib
import functools
import importlib
import math
import re
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

import yaml

from olaf.files import write_text

T = TypeVar("T")
INCLUDE_KEY = "_include_"
_NoneType = type(None)
_OVERRIDE_KEY = re.compile(r"[\w-]+(\.[\w-]+)*")
# PyYAML follows YAML 1.1, where `1e-3` and `1.0e3` are strings; configs mean them as floats.
_EXP_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class ConfigError(ValueError):
    """Any config problem: bad YAML, unknown/missing key, wrong type, bad override."""


class InvalidValue(ValueError):
    """A value of the right type outside what it may be, raised by a config's ``__post_init__``
    with the key relative to that config; `from_dict` reports it under the full dotted key."""

    def __init__(self, key: str, value: Any, expected: str):
        super().__init__(f"{key}={_show(value)}: expected {expected}")
        self.key, self.value, self.expected = key, value, expected


def _show(value: Any) -> str:
    return repr(to_dict(value))


def require(ok: bool, key: str, value: Any, expected: str) -> None:
    if not ok:
        raise InvalidValue(key, value, expected)


def require_finite(key: str, value: float) -> None:
    require(math.isfinite(value), key, value, "a finite number")


def require_at_least(key: str, value: float | None, low: float, none: str = "") -> None:
    """``value >= low`` (and finite); ``none`` says what null means where null is allowed."""
    if value is None and none:
        return
    hint = f" (null: {none})" if none else ""
    require(
        value is not None and math.isfinite(value) and value >= low,
        key,
        value,
        f"at least {low:g}{hint}",
    )


def require_positive(key: str, value: float) -> None:
    require(math.isfinite(value) and value > 0, key, value, "a finite number > 0")


def require_interval(key: str, pair: Sequence[float], low: float = -math.inf) -> None:
    """An ordered pair of finite numbers, ``pair[0] <= pair[1]``, both at least ``low``."""
    lo, hi = pair
    of = f"numbers >= {low:g}" if low > -math.inf else "finite numbers"
    ok = all(math.isfinite(v) and v >= low for v in pair) and lo <= hi
    require(ok, key, pair, f"an ordered pair [low, high] of {of}")


def import_named(spec: str, where: str) -> Any:
    """The object a config names as ``"package.module:name"`` (a term, a task kind); a module
    that does not import or lacks the name is a ConfigError starting with ``where``."""
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ConfigError(f"{where}: cannot import {module_name!r} ({e})") from None
    if not hasattr(module, attr):
        raise ConfigError(f"{where}: {module_name!r} has no {attr!r}")
    return getattr(module, attr)


def require_durations(key: str, pair: Sequence[float]) -> None:
    """An ordered pair of finite durations in seconds, the shorter one > 0."""
    require(pair[0] > 0, key, pair, "seconds > 0")
    require_interval(key, pair, 0.0)


class _Loader(yaml.SafeLoader):
    pass


class _Dumper(yaml.SafeDumper):
    pass


# Loader and dumper share the resolver, so a *string* "1e-3" is written quoted and reads back a str.
for _cls in (_Loader, _Dumper):
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789."))


def _parse_yaml(text: str, source: str) -> Any:
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{source}: invalid YAML{where}: {problem}") from None


def deep_merge(base: Mapping, override: Mapping) -> dict:
    """New dict: `override` on top of `base`; nested mappings merge, everything else replaces."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; `_include_` (path or list, relative to this file) merges in first."""
    return _load_file(Path(path), ())


def _load_file(path: Path, stack: tuple[Path, ...]) -> dict:
    path = path.resolve()
    if path in stack:
        chain = " -> ".join(p.name for p in (*stack, path))
        raise ConfigError(f"include cycle: {chain}")
    if not path.is_file():
        origin = f" (included from {stack[-1]})" if stack else ""
        raise ConfigError(f"config file not found: {path}{origin}")
    data = _parse_yaml(path.read_text(), str(path))
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: top level must be a mapping, got {type(data).__name__}")
    return _resolve_includes(data, path, (*stack, path))


def _resolve_includes(node: Any, path: Path, stack: tuple[Path, ...]) -> Any:
    if isinstance(node, list):
        return [_resolve_includes(v, path, stack) for v in node]
    if not isinstance(node, Mapping):
        return node
    includes = node.get(INCLUDE_KEY, [])
    if isinstance(includes, str):
        includes = [includes]
    if not isinstance(includes, list) or not all(isinstance(i, str) for i in includes):
        raise ConfigError(f"{path}: {INCLUDE_KEY} must be a path or a list of paths")
    merged: dict = {}
    for inc in includes:
        merged = deep_merge(merged, _load_file(path.parent / inc, stack))
    local = {k: _resolve_includes(v, path, stack) for k, v in node.items() if k != INCLUDE_KEY}
    return deep_merge(merged, local)


def save_yaml(cfg: Any, path: str | Path) -> None:
    """Write a config (dataclass or dict) as YAML that `load_yaml` + `from_dict` read back equal."""
    text = yaml.dump(to_dict(cfg), Dumper=_Dumper, sort_keys=False, default_flow_style=None)
    write_text(path, text)


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _type_name(tp: Any) -> str:
    """Readable type: `float | None`, `tuple[float, ...]`, `dict[str, RewardTermCfg]`."""
    if tp is _NoneType:
        return "None"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is Literal:
        return f"Literal[{', '.join(map(repr, args))}]"
    if origin is not None and args:
        inner = ", ".join("..." if a is Ellipsis else _type_name(a) for a in args)
        return f"{getattr(origin, '__name__', origin)}[{inner}]"
    return getattr(tp, "__name__", repr(tp))


def _type_error(tp: Any, value: Any, path: str, hint: str = "") -> ConfigError:
    shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
    got = f"got {shown} ({type(value).__name__})"
    return ConfigError(f"'{path}' expects {_type_name(tp)}, {got}{hint}")


def _unknown_key(path: str, key: str, valid: Sequence[str]) -> ConfigError:
    close = difflib.get_close_matches(key, list(valid), n=3)
    if close:
        hint = f"did you mean: {', '.join(close)}?"
    elif valid:
        hint = f"valid keys: {', '.join(sorted(map(str, valid)))}"
    else:
        hint = "no keys here"
    return ConfigError(f"unknown key '{_join(path, key)}' ({hint})")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _init_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


def _optional_inner(tp: Any) -> Any:
    """`X` for `X | None` / `Optional[X]`; otherwise `tp` unchanged."""
    if typing.get_origin(tp) in (Union, types.UnionType):
        rest = [a for a in typing.get_args(tp) if a is not _NoneType]
        if len(rest) == 1:
            return rest[0]
    return tp


def _convert(tp: Any, value: Any, path: str) -> Any:
    """Check `value` against `tp` and return it in the typed form (dataclasses built, tuples)."""
    if tp is Any or tp is object:
        return value
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and _NoneType in args:
            return None
        rest = [a for a in args if a is not _NoneType]
        if len(rest) == 1:  # Optional[X]: let X give its precise error
            return _convert(rest[0], value, path)
        for alt in rest:
            try:
                return _convert(alt, value, path)
            except ConfigError:
                pass
        raise _type_error(tp, value, path)
    if origin is Literal:
        if any(value == a and type(value) is type(a) for a in args):
            return value
        close = difflib.get_close_matches(str(value), [str(a) for a in args], n=1)
        raise _type_error(tp, value, path, f" (did you mean: {close[0]}?)" if close else "")
    if tp is bool:
        if type(value) is bool:
            return value
    elif tp is int:
        if isinstance(value, int) and type(value) is not bool:
            return value
    elif tp is float:  # ints are fine where a float is expected
        if isinstance(value, int | float) and type(value) is not bool:
            return float(value)
    elif isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return from_dict(tp, value, path)
    elif origin is list or tp is list:
        if isinstance(value, list | tuple):
            item = args[0] if args else Any
            return [_convert(item, v, f"{path}[{i}]") for i, v in enumerate(value)]
    elif origin is tuple or tp is tuple:
        if isinstance(value, list | tuple):
            if not args or (len(args) == 2 and args[1] is Ellipsis):
                item = args[0] if args else Any
                return tuple(_convert(item, v, f"{path}[{i}]") for i, v in enumerate(value))
            if len(args) == len(value):
                pairs = enumerate(zip(args, value, strict=True))
                return tuple(_convert(a, v, f"{path}[{i}]") for i, (a, v) in pairs)
    elif origin is dict or tp is dict:
        if isinstance(value, Mapping):
            kt, vt = args if args else (Any, Any)
            return {
                _convert(kt, k, path): _convert(vt, v, _join(path, k)) for k, v in value.items()
            }
    elif isinstance(tp, type):
        if isinstance(value, tp):
            return value
    else:
        raise ConfigError(f"'{path}': unsupported field type {_type_name(tp)}")
    raise _type_error(tp, value, path)


def from_dict(cls: type[T], data: Mapping, path: str = "") -> T:
    """Build dataclass `cls` from a mapping, checking keys and types (recursively)."""
    if not dataclasses.is_dataclass(cls):
        raise ConfigError(f"'{path}': {cls!r} is not a dataclass")
    if not isinstance(data, Mapping):
        raise _type_error(cls, data, path or cls.__name__)
    fields, hints = _init_fields(cls), _hints(cls)
    for key in data:
        if key not in fields:
            raise _unknown_key(path, key, list(fields))
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], _join(path, name))
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            need = _type_name(hints[name])
            raise ConfigError(f"missing required key '{_join(path, name)}' ({need})")
    try:
        return cls(**kwargs)
    except InvalidValue as e:  # the same line, under the full dotted key
        raise ConfigError(str(InvalidValue(_join(path, e.key), e.value, e.expected))) from None
    except ValueError as e:  # a __post_init__ check; keep it one line and locate it
        raise ConfigError(f"'{path or cls.__name__}': {' '.join(str(e).split())}") from None


def to_dict(cfg: Any) -> Any:
    """Plain dicts/lists/scalars for a config (tuples become lists, as YAML has no tuples)."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg) if f.init}
    if isinstance(cfg, Mapping):
        return {k: to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, list | tuple):
        return [to_dict(v) for v in cfg]
    return cfg


def parse_override(item: str) -> tuple[str, Any]:
    """`"a.b=1e-3"` -> `("a.b", 0.001)`; the value is YAML (`true`, `[1, 2]`, `null`, `{x: 1}`)."""
    key, sep, raw = item.partition("=")
    key = key.strip()
    if not sep or not _OVERRIDE_KEY.fullmatch(key):
        raise ConfigError(f"bad override '{item}' (expected key=value, e.g. env.num_envs=64)")
    return key, _parse_yaml(raw, f"bad override '{item}'")


def _assign(tp: Any, current: Any, keys: list[str], value: Any, path: str, open_: bool) -> Any:
    """Plain node `current` (of type `tp`) with `value` set at `keys` below it; keys checked."""
    tp = _optional_inner(tp)
    is_dc = dataclasses.is_dataclass(tp)
    is_map = dict in (tp, typing.get_origin(tp)) or (tp is Any and isinstance(current, dict))
    if not keys:  # a mapping merges into a section, key by key (so each key is checked)
        if isinstance(value, Mapping) and (is_dc or is_map):
            for k, v in value.items():
                current = _assign(tp, current, [str(k)], v, path, open_)
            return current
        return value
    key, rest = keys[0], keys[1:]
    if current is None and (is_dc or is_map):
        current = {}
    if is_dc:
        fields = _init_fields(tp)
        if key not in fields:
            raise _unknown_key(path, key, list(fields))
        child_tp, child_open = _hints(tp)[key], fields[key].metadata.get("open", False)
    elif is_map:
        if key not in current and not open_:
            raise _unknown_key(path, key, list(current))
        args = typing.get_args(tp)
        child_tp, child_open = (args[1] if args else Any), open_
    else:
        where = f"'{path}' is {_type_name(tp)}, not a section"
        raise ConfigError(f"cannot set '{_join(path, key)}': {where}")
    out = dict(current)
    out[key] = _assign(child_tp, current.get(key), rest, value, _join(path, key), child_open)
    return out


def apply_overrides(cfg: T, overrides: Sequence[str]) -> T:
    """New config with `dotted.key=value` overrides applied and the result type-checked.

    A mapping value merges into the section key by key (`sim={dt: 0.01}` keeps the other sim keys).
    """
    data = to_dict(cfg)
    for item in overrides:
        key, value = parse_override(item)
        data = _assign(type(cfg), data, key.split("."), value, "", False)
    return from_dict(type(cfg), data)


def load_config(cls: type[T], path: str | Path, overrides: Sequence[str] = ()) -> T:
    """`load_yaml` + `from_dict` + `apply_overrides`; file errors name the file."""
    data = load_yaml(path)
    try:
        cfg = from_dict(cls, data)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    return apply_overrides(cfg, overrides)


def parse_cli(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Split `key=value` tokens (overrides) from the other arguments (positionals and --flags)."""
    positional: list[str] = []
    overrides: list[str] = []
    for tok in argv:
        (overrides if "=" in tok and not tok.startswith("-") else positional).append(tok)
    return positional, overrides


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a bad option reported as the configs are: one line, exit status 2."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (--help lists the options)\n")


# argparse types: a number that cannot be right is refused where it is typed.
def count(text: str) -> int:
    """An integer >= 1 (worlds, repeats, bins)."""
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n}: expected at least 1")
    return n


def finite(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text}: expected a finite number")
    return x


def positive(text: str) -> float:
    """A finite number > 0 (durations)."""
    x = finite(text)
    if x <= 0:
        raise argparse.ArgumentTypeError(f"{text}: expected a number > 0")
    return x


def non_negative(text: str) -> float:
    """A finite number >= 0 (durations where 0 skips)."""
    x = finite(text)
    if x < 0:
        raise argparse.ArgumentTypeError(f"{text}: expected a number >= 0")
    return x
