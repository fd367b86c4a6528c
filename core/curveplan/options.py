"""Typed options: each plugin declares its configuration keys as a frozen dataclass named ``Options``.

The configuration loader checks a TOML table against such a dataclass before anything runs: unknown keys are
errors that list the valid ones, values must have the declared type (an ``int`` where a ``float`` is declared
is accepted, a ``bool`` is never taken for a number, every float must be finite and at most
:data:`MAX_MAGNITUDE` in magnitude, every integer at most :data:`MAX_INTEGER`), ``Literal`` fields take
one of their listed values. A plugin adds its own checks in ``__post_init__`` by raising
:class:`~curveplan.errors.ConfigError` with the field's name as key; the loader nests that key under the
table's dotted path, so a user reads e.g. ``optimizer.mutation_rate: expected a number in [0, 1], got 2``.

Supported field types: ``bool``, ``int``, ``float``, ``str``, ``Literal[...]``, ``tuple[float, ...]``,
``tuple[int, ...]``, ``tuple[str, ...]`` and ``X | None`` of any of them.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
import weakref
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from .errors import ConfigError, InapplicableError

T = typing.TypeVar("T")

__all__ = ["NoOptions", "ToleranceOptions", "parse_options", "split_options", "check_value", "option_fields",
           "check_option_types", "require_range", "Range", "ranged", "check_ranges", "require_dims",
           "check_point", "check_positive", "check_interval", "axis_names", "ANY_DIMS", "MAX_MAGNITUDE", "MAX_INTEGER"]

#: The ``dims`` of a plugin that works in any dimension from 2 up (a path family whose curves live in an arm's
#: configuration space, one coordinate per joint): 2 to 64.
ANY_DIMS: tuple[int, ...] = tuple(range(2, 65))

#: The largest magnitude of a number in a config: coordinates, radii and their squares and products stay
#: finite and keep about four significant digits after the differences a route's geometry takes.
MAX_MAGNITUDE = 1e12

#: The largest magnitude of an integer in a config (an int64: seeds are drawn up to 2^63); keys that size
#: arrays have tighter limits of their own.
MAX_INTEGER = 2**63 - 1


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """The options of a plugin that has none."""


@dataclasses.dataclass(frozen=True)
class ToleranceOptions:
    """The options of a checker that polygonizes curved boundaries.

    :param tolerance: how far a polygonized boundary may stray from the true one; None: 1e-4 of the
        scenario's extent (the diagonal of its bounds).
    """

    tolerance: float | None = None

    def __post_init__(self) -> None:
        if self.tolerance is not None:
            check_positive(self.tolerance, "tolerance")

    def resolve(self, extent: float) -> float:
        """The tolerance for a scenario of this *extent*."""
        return self.tolerance if self.tolerance is not None else 1e-4 * extent

    def outline_tolerance(self, extent: float) -> float:
        """What curved boundaries are polygonized at: a quarter of :meth:`resolve` (which is also the
        continuous test's tolerance tau). A distance to such a polygon, less this, is a lower bound of the
        true distance and at most twice this below it, so the backend's slack stays within the tau / 2 that
        keeps the continuous test tight within tau."""
        return self.resolve(extent) / 4.0


#: :func:`option_fields`' resolved annotations, per class (kept while the class lives).
_HINTS: weakref.WeakKeyDictionary[type, dict[str, Any]] = weakref.WeakKeyDictionary()


def _type_hints(options_cls: type) -> dict[str, Any]:
    """``typing.get_type_hints(options_cls)``, computed once per class: resolving the annotations (strings,
    under ``from __future__ import annotations``) is most of what :func:`option_fields` costs, and a config
    load asks for some 26 classes' fields. A class whose annotations do not resolve raises each time."""
    hints = _HINTS.get(options_cls)
    if hints is None:
        hints = _HINTS[options_cls] = typing.get_type_hints(options_cls)
    return hints


def option_fields(options_cls: type) -> dict[str, tuple[Any, Any]]:
    """Map each field of an ``Options`` dataclass to ``(type, default)``; default is MISSING when required."""
    hints = _type_hints(options_cls)
    out = {}
    for f in dataclasses.fields(options_cls):
        default = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        out[f.name] = (hints[f.name], default)
    return out


def check_option_types(options_cls: type) -> None:
    """Raise TypeError naming the first field of the dataclass *options_cls* whose type a config cannot give.

    A config (TOML or a Python dict) gives booleans, integers, numbers, strings and arrays of them; a field
    may be one of those, a ``Literal`` of them, a union or ``X | None`` of them, or ``tuple[X, ...]`` of them.
    The plugin manager calls this when a plugin registers a class, so that a plugin declaring, say, a
    ``dict[str, int]`` field is reported as broken when it loads, not with a traceback when a config uses it.
    """
    if not dataclasses.is_dataclass(options_cls):
        raise TypeError(f"{options_cls.__qualname__} is not a dataclass")
    try:
        fields = option_fields(options_cls)
    except Exception as err:  # an annotation that does not resolve, say
        raise TypeError(f"the fields of {options_cls.__qualname__} cannot be read: {err}") from None
    for key, (tp, _) in fields.items():
        if not _supported(tp):
            raise TypeError(f"field {key!r} of {options_cls.__qualname__} has type {tp!r}, which a config cannot "
                            "give (supported: bool, int, float, str, Literal, unions and tuple[X, ...] of them)")


def _supported(tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return all(_supported(a) for a in typing.get_args(tp))
    if origin is Literal:
        return all(isinstance(a, (bool, int, float, str)) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        return len(args) >= 1 and all(_supported(a) for a in args if a is not Ellipsis)
    return tp in (bool, int, float, str, type(None))


def _describe(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp))
    if origin is tuple:
        item = typing.get_args(tp)[0]
        plural = {bool: "booleans", int: "integers", float: "numbers", str: "strings"}
        return f"an array of {plural.get(item) or _describe(item)}"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string",
            type(None): "nothing"}.get(tp, str(tp))


def check_value(value: Any, tp: Any, key: str) -> Any:
    """Return *value* converted to the declared type *tp*, or raise ConfigError naming *key*.

    A numpy scalar counts as the Python number (or bool, or str) it holds and a numpy array as the list of
    its items, so that a config built in Python may hold them.
    """
    if isinstance(value, np.generic):
        value = value.item()
    elif isinstance(value, np.ndarray):
        value = value.tolist()
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        for arg in (a for a in args if a is not type(None)):
            try:
                return check_value(value, arg, key)
            except ConfigError:
                pass
        raise ConfigError(key, f"expected {_describe(tp)}, got {value!r}")
    if origin is Literal:
        if value in typing.get_args(tp) and not isinstance(value, bool):
            return value
        raise ConfigError(key, f"expected {_describe(tp)}, got {value!r}")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected {_describe(tp)}, got {value!r}")
        item = typing.get_args(tp)[0]
        return tuple(check_value(v, item, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            if abs(value) > MAX_INTEGER:
                raise ConfigError(key, f"expected an integer of magnitude below 2^63, got {_short(value)}")
            return value
    elif tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if isinstance(value, float) and not math.isfinite(value):
                raise ConfigError(key, f"expected a finite number, got {value!r}")
            if abs(value) > MAX_MAGNITUDE:  # compared before converting: an int may not fit a float
                raise ConfigError(key, f"expected a number of magnitude at most {MAX_MAGNITUDE:g}, got "
                                       f"{_short(value)}")
            return float(value)
    elif tp is str:
        if isinstance(value, str):
            return value
    else:  # pragma: no cover - a plugin declared a type this module does not support
        raise TypeError(f"unsupported option type {tp!r} for {key}")
    raise ConfigError(key, f"expected {_describe(tp)}, got {value!r}")


def _short(value: Any) -> str:
    """*value* for a message, cut to 40 characters (an integer of 400 digits, say)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...{text[-8:]} ({len(text)} characters)"


def require_range(value: float | None, key: str, low: float | None = None, high: float | None = None, *,
                  low_open: bool = False, high_open: bool = False, what: str | None = None) -> None:
    """Raise ConfigError naming *key* unless *value* lies between *low* and *high* (closed ends unless
    *low_open* / *high_open*; a missing end is unbounded); None passes.

    The message names the value as *what*, by default "an integer" for an ``int`` and "a number" otherwise:
    ``expected an integer in [1, 52], got 0``, ``expected a number > 0, got 0.0``.
    """
    if value is None:
        return
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if not (too_low or too_high):
        return
    if low is not None and high is not None:
        span = f"in {'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    elif low is not None:
        span = f"{'>' if low_open else '>='} {low}"
    else:
        span = f"{'<' if high_open else '<='} {high}"
    noun = what or ("an integer" if isinstance(value, int) and not isinstance(value, bool) else "a number")
    raise ConfigError(key, f"expected {noun} {span}, got {_short(value)}")


@dataclasses.dataclass(frozen=True)
class Range:
    """The interval a numeric field must lie in, as :func:`require_range` takes it (declared by
    :func:`ranged`; ``curveplan schema`` shows it as the key's minimum and maximum)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    what: str | None = None


def ranged(default: Any, low: float | None = None, high: float | None = None, *, low_open: bool = False,
           high_open: bool = False, what: str | None = None) -> Any:
    """A dataclass field with *default* and a :class:`Range`: ``samples: int = ranged(700, 3, 100_000)``;
    ``__post_init__`` checks it with :func:`check_ranges`."""
    return dataclasses.field(default=default, metadata={"range": Range(low, high, low_open, high_open, what)})


def check_ranges(options: Any) -> None:
    """:func:`require_range` on every field of the dataclass instance *options* declared by :func:`ranged`."""
    for f in dataclasses.fields(options):
        span = f.metadata.get("range")
        if span is not None:
            require_range(getattr(options, f.name), f.name, span.low, span.high, low_open=span.low_open,
                          high_open=span.high_open, what=span.what)


def check_point(values: tuple[float, ...], key: str, dim: int = 2) -> tuple[float, ...]:
    """*values* as a point ``(x, y)`` (or ``(x, y, z)`` for *dim* 3), or ConfigError naming *key* unless it
    has *dim* coordinates."""
    if len(values) != dim:
        raise ConfigError(key, f"expected a point [{', '.join(axis_names(dim))}], got {list(values)}")
    return tuple(float(v) for v in values)


def check_positive(value: float, key: str) -> float:
    """*value* as a float, or ConfigError naming *key* unless it is > 0."""
    if not value > 0:
        raise ConfigError(key, f"expected a number > 0, got {value!r}")
    return float(value)


def check_interval(values: tuple[float, ...], key: str) -> tuple[float, float]:
    """*values* as an interval ``(low, high)``, or ConfigError naming *key* unless low < high."""
    if len(values) != 2 or not values[0] < values[1]:
        raise ConfigError(key, f"expected [low, high] with low < high, got {list(values)}")
    return float(values[0]), float(values[1])


def split_options(options_cls: type[T], table: Mapping[str, Any], prefix: str = "") -> tuple[T, dict[str, Any]]:
    """Split a config table into an instance of *options_cls* built from its fields' keys (checked as
    :func:`parse_options` checks them) and the other keys, left for the plugin the table selects.

    :raises ConfigError: for a missing required key, a wrong type or a check in ``__post_init__``.
    """
    fields = option_fields(options_cls)
    own = {k: v for k, v in table.items() if k in fields}
    return parse_options(options_cls, own, prefix), {k: v for k, v in table.items() if k not in fields}


def require_dims(what: str, name: str, dims: tuple[int, ...], dim: int) -> None:
    """Raise InapplicableError unless a plugin handling scenarios of the dimensions *dims* (a path family's
    or a checker's ``dims``) takes a *dim*-D scenario; *what* and *name* name the plugin."""
    if dim not in dims:
        contiguous = len(dims) > 2 and tuple(dims) == tuple(range(dims[0], dims[-1] + 1))
        handled = f"{dims[0]}-D to {dims[-1]}-D" if contiguous else " and ".join(f"{d}-D" for d in dims)
        raise InapplicableError(f"{what} {name!r} handles {handled} scenarios only; this one is {dim}-D")


def axis_names(dim: int) -> tuple[str, ...]:
    """The names of a *dim*-D scenario's coordinates in variable names and messages: x, y (and z) up to 3-D,
    q0 ... q(d-1) beyond (the joints of a configuration space)."""
    return tuple("xyz"[:dim]) if dim <= 3 else tuple(f"q{j}" for j in range(dim))


def parse_options(options_cls: type, table: Mapping[str, Any], prefix: str = "",
                  reserved: tuple[str, ...] = ()) -> Any:
    """Build an instance of *options_cls* from a config table, checking every key and type.

    :param options_cls: the plugin's ``Options`` dataclass.
    :param table: the keys the user wrote for this plugin (core keys removed).
    :param prefix: dotted path of the table, for error messages (e.g. ``"optimizer"``).
    :param reserved: the core keys valid in the same table, listed in an unknown-key message.
    :raises ConfigError: for an unknown key, a missing required key, a wrong type or a check in
        ``__post_init__``.
    """
    fields = option_fields(options_cls)
    values = {}
    for key, value in table.items():
        if key not in fields:
            valid = ", ".join(sorted({*fields, *reserved})) or "none"
            raise ConfigError(_join(prefix, key), f"unknown key; valid keys here: {valid}")
        values[key] = check_value(value, fields[key][0], _join(prefix, key))
    for key, (_, default) in fields.items():
        if default is dataclasses.MISSING and key not in values:
            raise ConfigError(_join(prefix, key), "missing required key")
    try:
        return options_cls(**values)
    except ConfigError as err:
        raise err.within(prefix) from None


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key
