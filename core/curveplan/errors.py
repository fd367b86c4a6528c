"""The exceptions curveplan raises for a user's mistake.

Every error a user can cause derives from :class:`CurveplanError`; the command line prints such an error as
one line and exits with status 2. Anything else is a bug in curveplan or in a plugin and keeps its traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = [
    "CurveplanError",
    "ConfigError",
    "UnknownPluginError",
    "DuplicatePluginError",
    "InapplicableError",
]


class CurveplanError(Exception):
    """Base class of the errors caused by input: configuration, parameters, plugin names."""


class ConfigError(CurveplanError, ValueError):
    """A configuration value is wrong.

    :param key: the dotted path of the offending key, e.g. ``optimizer.population`` or
        ``scenario.obstacles[2].radius``.
    :param message: what is wrong and, where it helps, what would be right.
    :param source: the file (or other origin) the value came from; filled in by :func:`curveplan.load_config`.
    """

    def __init__(self, key: str, message: str, source: str | None = None) -> None:
        self.key = key
        self.message = message
        self.source = source
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.source}: " if self.source else ""
        key = f"{self.key}: " if self.key else ""
        return f"{where}{key}{self.message}"

    def within(self, prefix: str = "", source: str | None = None) -> ConfigError:
        """The same error with its key nested under *prefix* and its source set (when not yet set)."""
        key = f"{prefix}.{self.key}" if prefix and self.key else (prefix or self.key)
        return ConfigError(key, self.message, self.source or source)


class UnknownPluginError(CurveplanError, LookupError):
    """No plugin of this kind has this name; the message lists the known names, then each of *notes*
    (e.g. a plugin that failed to load and may have provided the name)."""

    def __init__(self, kind: str, name: str, known: Iterable[str], plural: str | None = None,
                 notes: Iterable[str] = ()) -> None:
        known = sorted(known)
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else "."
        listed = ", ".join(repr(k) for k in known) or "none"
        self.kind, self.name, self.known = kind, name, known
        super().__init__(
            f"unknown {kind} {name!r}{hint} Known {plural or kind + 's'}: {listed} "
            "(a plugin may not be installed; run `curveplan plugins`)"
            + "".join(f"; note: {note}" for note in notes)
        )


class DuplicatePluginError(CurveplanError, LookupError):
    """Two plugins provide the same name for one kind: the name is ambiguous.

    :param first: the first provider as the message describes it, e.g. ``"plugin 'gwo' (curveplan 0.1.0)"``.
    :param second: the second one.
    :param plugins: the plugin names a user can disable to choose (default: none are suggested).
    """

    def __init__(self, kind: str, name: str, first: str, second: str, plugins: Iterable[str] = ()) -> None:
        self.kind, self.name, self.providers = kind, name, (first, second)
        names = list(plugins)
        self.plugins = tuple(names)
        choose = (" or ".join(f"[plugins] disable = [{n!r}]".replace("'", '"') for n in names)
                  if names else "[plugins] disable")
        super().__init__(
            f"{kind} {name!r} is provided by both {first} and {second}; choose one by disabling the other "
            f"with {choose} (or CURVEPLAN_DISABLE_PLUGINS)"
        )


class InapplicableError(CurveplanError):
    """A plugin cannot serve this scenario (e.g. a y(x) path between two points of equal x)."""
