"""Name-keyed registries of plugin contributions, one per kind (path family, checker, optimizer, ...)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Generic, Protocol, TypeVar

from .errors import DuplicatePluginError, UnknownPluginError

__all__ = ["Registry", "NAME_PATTERN"]

#: What a plugin contribution's ``name`` must look like (``paper/triangle`` style for scenarios).
NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9_\-]*(/[a-z0-9][a-z0-9_\-]*)*")



class Named(Protocol):
    """What a registry holds: anything with a ``name`` (a contribution class's class attribute, or a record's
    field), so that ``Registry[type[Optimizer]]`` gives mypy the class back from :meth:`Registry.get`."""

    @property
    def name(self) -> str: ...


T = TypeVar("T", bound=Named)


class Registry(Generic[T]):
    """Contributions of one kind keyed by their ``name`` attribute.

    :param kind: singular noun for messages, e.g. ``"optimizer"``.
    :param plural: plural noun, when not *kind* + "s".
    :param notes: lines added to the error for an unknown name, e.g. which plugins failed to load (one of
        them may have provided it).
    """

    def __init__(self, kind: str, plural: str | None = None, notes: tuple[str, ...] = ()) -> None:
        self.kind = kind
        self.plural = plural or kind + "s"
        self.notes = notes
        self._items: dict[str, T] = {}
        self._providers: dict[str, str] = {}

    def add(self, item: T, provider: str) -> None:
        """Register *item* under ``item.name``; *provider* names the plugin, for messages.

        :raises DuplicatePluginError: another provider already registered that name.
        :raises ValueError: the name does not match :data:`NAME_PATTERN` (a bug in the plugin).
        """
        name = getattr(item, "name", None)
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            raise ValueError(f"{self.kind} from {provider} has an invalid name {name!r}: "
                             f"it must match {NAME_PATTERN.pattern}")
        if name in self._items:
            raise DuplicatePluginError(self.kind, name, self._providers[name], provider)
        self._items[name] = item
        self._providers[name] = provider

    def get(self, name: str) -> T:
        """The contribution called *name*.

        :raises UnknownPluginError: no such name; the message lists the known names.
        """
        try:
            return self._items[name]
        except KeyError:
            raise UnknownPluginError(self.kind, name, self._items, self.plural, self.notes) from None

    def provider(self, name: str) -> str:
        """The plugin that registered *name*."""
        self.get(name)
        return self._providers[name]

    def names(self) -> list[str]:
        """The registered names, sorted."""
        return sorted(self._items)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[T]:
        return iter(self._items[n] for n in self.names())

    def __len__(self) -> int:
        return len(self._items)
