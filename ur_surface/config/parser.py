"""The generic config parser: walks a frozen dataclass by its type hints and checks each value.

It accepts

- nested dataclasses (a YAML mapping), ``float``, ``int``, ``bool``, ``str``;
- ``Literal[...]`` choices, and ``str`` fields with ``metadata["choices"]``;
- fixed-length tuples ``tuple[float, float, float]`` (vectors, matrices as tuples of tuples) and
  variable ones ``tuple[X, ...]`` (a YAML list);
- optional values ``X | None`` (YAML ``null``);
- extension sections (``metadata["extension"]``): the dataclass registered under that name in
  :mod:`ur_surface.config.extensions`.

A field's metadata (:func:`ur_surface.fields.spec`) gives the unit, a one-line description and
an inclusive range (``"gt"``/``"lt"`` for exclusive bounds); ranges apply to every element of a
vector. A dataclass' ``__post_init__`` may raise ``ValueError`` for checks across fields (for
example positive definite M and D); the parser reports it under the section's key (a
``validate()`` method is called too). Every error is a :class:`ConfigError` naming the file (or
the ``--set`` override), the dotted key and what was expected; unknown keys get a did-you-mean.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from ur_surface.config.extensions import section_class

__all__ = ["ConfigError", "parse_section"]


class ConfigError(ValueError):
    """A configuration is malformed: names the source (file or ``--set``), the key, the problem."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        self.message = message
        where = f"{source}: {key}" if key and source != f"--set {key}" else source
        text = f"{where}: {message}"
        # one line, whatever a key holds (a YAML key can be any string: "\n", a control byte)
        super().__init__(text if text.isprintable() else "".join(
            c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text))


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


@dataclass
class _Context:
    source: str
    overridden: frozenset[str] = frozenset()
    #: dotted key -> the command-line option that set it (``--duration``); default ``--set key``
    labels: dict[str, str] = field(default_factory=dict)

    def error(self, key: str, message: str, section: str | None = None) -> ConfigError:
        # an error inside an overridden value, or a check of a section that an override
        # changed (``section``: the section whose check failed, default ``key``), names the
        # override
        section = key if section is None else section
        for k in sorted(self.overridden):
            if key == k or key.startswith((k + ".", k + "[")) or (
                section and k.startswith(section + ".")
            ):
                return ConfigError(self.labels.get(k, f"--set {k}"), key, message)
        return ConfigError(self.source, key, message)


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


_PLURAL = {float: "numbers", int: "integers", bool: "booleans", str: "strings"}


def _describe(tp: Any) -> str:
    singular = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
    if tp in singular:
        return singular[tp]
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        item = _PLURAL.get(args[0], "mappings" if dataclasses.is_dataclass(args[0]) else "items")
        if typing.get_origin(args[0]) is tuple:
            item = "lists"
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {item}"
        return f"a list of {len(args)} {item}"
    return str(tp)


def _check_range(ctx: _Context, key: str, value: float, meta: Mapping[str, Any]) -> None:
    unit = meta.get("unit", "")
    unit = f" {unit}" if unit and unit != "-" else ""
    if "min" in meta and meta["min"] is not None and value < meta["min"]:
        raise ctx.error(key, f"expected a value >= {meta['min']}{unit}, got {value!r}")
    if "max" in meta and meta["max"] is not None and value > meta["max"]:
        raise ctx.error(key, f"expected a value <= {meta['max']}{unit}, got {value!r}")
    if "gt" in meta and not value > meta["gt"]:
        raise ctx.error(key, f"expected a value > {meta['gt']}{unit}, got {value!r}")
    if "lt" in meta and not value < meta["lt"]:
        raise ctx.error(key, f"expected a value < {meta['lt']}{unit}, got {value!r}")


def _convert(ctx: _Context, tp: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    """``value`` checked and converted to the type ``tp`` of the field at ``key``."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return _parse_dataclass(ctx, tp, value, key)
    if origin in (typing.Union, types.UnionType):
        return _convert_union(ctx, tp, value, key, meta)
    if origin is Literal:
        return _convert_literal(ctx, tp, value, key)
    if origin is tuple:
        return _convert_tuple(ctx, tp, value, key, meta)
    if tp is Any:
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ctx.error(key, f"expected true or false, got {value!r}")
        return value
    if tp is float:
        return _convert_float(ctx, value, key, meta)
    if tp is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ctx.error(key, f"expected an integer, got {value!r}")
        _check_range(ctx, key, value, meta)
        return value
    if tp is str:
        return _convert_str(ctx, value, key, meta)
    raise TypeError(f"config parser: unsupported type {tp!r} at {key}")


def _convert_union(ctx: _Context, tp: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    args = typing.get_args(tp)
    if value is None:
        if type(None) in args:
            return None
        raise ctx.error(key, f"expected {_describe(args[0])}, got null")
    options = [a for a in args if a is not type(None)]
    last: ConfigError | None = None
    for option in options:
        try:
            return _convert(ctx, option, value, key, meta)
        except ConfigError as exc:
            last = exc
    assert last is not None
    raise last


def _convert_literal(ctx: _Context, tp: Any, value: Any, key: str) -> Any:
    for choice in typing.get_args(tp):
        if type(value) is type(choice) and value == choice:
            return choice
        if isinstance(choice, int) and isinstance(value, float) and value == choice:
            return choice
    raise ctx.error(key, f"expected {_describe(tp)}, got {value!r}")


def _convert_tuple(ctx: _Context, tp: Any, value: Any, key: str, meta: Mapping[str, Any]) -> Any:
    args = typing.get_args(tp)
    if not isinstance(value, (list, tuple)):
        raise ctx.error(key, f"expected {_describe(tp)}, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        item_types = [args[0]] * len(value)
    else:
        item_types = list(args)
        if len(value) != len(args):
            raise ctx.error(key, f"expected {_describe(tp)}, got {len(value)}: {value!r}")
    return tuple(
        _convert(ctx, t, v, f"{key}[{i}]", meta)
        for i, (t, v) in enumerate(zip(item_types, value, strict=True))
    )


def _convert_float(ctx: _Context, value: Any, key: str, meta: Mapping[str, Any]) -> float:
    if isinstance(value, str):  # YAML 1.1 reads 1e6 as a string
        try:
            value = float(value)
        except ValueError:
            raise ctx.error(key, f"expected a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(key, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ctx.error(key, f"expected a finite number, got {value!r}")
    _check_range(ctx, key, value, meta)
    return value


def _convert_str(ctx: _Context, value: Any, key: str, meta: Mapping[str, Any]) -> str:
    if not isinstance(value, str):
        raise ctx.error(key, f"expected a string, got {value!r}")
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        close = difflib.get_close_matches(value, list(choices), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ctx.error(
            key, f"expected one of {', '.join(map(repr, choices))}, got {value!r}{hint}"
        )
    return value


def _parse_dataclass(ctx: _Context, cls: type, data: Any, key: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ctx.error(key or "(top level)", f"expected a mapping, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = _hints(cls)
    kwargs: dict[str, Any] = {}
    for raw_name, value in data.items():
        name = str(raw_name).replace("-", "_")
        if name not in fields:
            close = difflib.get_close_matches(name, list(fields), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            allowed = ", ".join(fields)
            raise ctx.error(
                _join(key, str(raw_name)), f"unknown key{hint}; expected one of: {allowed}"
            )
        meta = fields[name].metadata
        tp = _extension_type(ctx, meta["extension"], key) if "extension" in meta else hints[name]
        kwargs[name] = _convert(ctx, tp, value, _join(key, name), meta)
    try:
        obj = cls(**kwargs)
        validate = getattr(obj, "validate", None)
        if callable(validate):  # cross-field checks of sections that have them (LimitsConfig)
            validate()
        return obj
    except (ValueError, TypeError) as exc:
        raise _wrap_check_error(ctx, key, str(exc)) from None


def _extension_type(ctx: _Context, name: str, key: str) -> type:
    cls = section_class(name)
    if cls is None:
        raise ctx.error(_join(key, name), "no installed package provides this section "
                        "(is ur-surface installed with pip install -e .?)")
    return cls


_KEY_PREFIX = re.compile(r"^([A-Za-z_][\w]*(?:\.[\w\[\]]+)*):\s*(.*)$", re.DOTALL)


def _wrap_check_error(ctx: _Context, key: str, message: str) -> ConfigError:
    """A ``__post_init__`` error under ``key``; a leading ``name:`` in it is a (sub)key."""
    match = _KEY_PREFIX.match(message)
    if match is None:
        return ctx.error(key or "(top level)", message)
    token, rest = match.groups()
    root = key.split(".")[0] if key else ""
    absolute = bool(root) and (token == root or token.startswith(root + "."))
    return ctx.error(token if absolute else _join(key, token), rest, section=key)


def parse_section(cls: type, data: Any, *, source: str = "<config>", key: str = "") -> Any:
    """Validate one raw mapping into the dataclass ``cls`` (for tests and sub-configs)."""
    return _parse_dataclass(_Context(source), cls, data, key)
