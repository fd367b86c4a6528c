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
        self._labels: dict[str, str] = {}
        self._clashes: dict[str, list[tuple[T, str, str]]] = {}

    def add(self, item: T, provider: str, label: str | None = None) -> None:
        """Register *item* under ``item.name``; *provider* names the plugin, *label* describes it in messages
        (default: *provider*), e.g. ``"plugin 'acme' (acme-curveplan 1.0)"``.

        A second provider of a registered name does not fail here: the name becomes *ambiguous*, every other
        name keeps working, and only :meth:`get` of that name fails (pytest's and pluggy's managers stop at
        the first clash; a user who installed two plugins that clash could then not even list them).

        :raises ValueError: the name does not match :data:`NAME_PATTERN` (a bug in the plugin).
        """
        name = getattr(item, "name", None)
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            raise ValueError(f"{self.kind} from {provider} has an invalid name {name!r}: "
                             f"it must match {NAME_PATTERN.pattern}")
        label = label or provider
        if name in self._clashes:
            self._clashes[name].append((item, provider, label))
        elif name in self._items:
            first = self._items.pop(name)
            first_provider = self._providers.pop(name)
            self._clashes[name] = [(first, first_provider, self._labels.pop(name)), (item, provider, label)]
        else:
            self._items[name] = item
            self._providers[name] = provider
            self._labels[name] = label

    def get(self, name: str) -> T:
        """The contribution called *name*.

        :raises UnknownPluginError: no such name; the message lists the known names.
        :raises DuplicatePluginError: two or more plugins provide *name*; the message names them and how to
            choose one.
        """
        if name in self._clashes:
            raise self.clash(name)
        try:
            return self._items[name]
        except KeyError:
            raise UnknownPluginError(self.kind, name, self._items, self.plural, self.notes) from None

    def clash(self, name: str) -> DuplicatePluginError:
        """The error for the ambiguous *name*, naming every provider."""
        entries = sorted(self._clashes[name], key=lambda entry: entry[1])
        return DuplicatePluginError(self.kind, name, entries[0][2], entries[1][2],
                                    [provider for _, provider, _ in entries])

    def clashes(self) -> list[DuplicatePluginError]:
        """One error per ambiguous name, sorted by name (the manager reports each in one warning line)."""
        return [self.clash(name) for name in sorted(self._clashes)]

    def entries(self) -> Iterator[tuple[T, str]]:
        """Every contribution with its provider, ambiguous ones included (for ``curveplan plugins``), sorted
        by name."""
        everything = [(item, self._providers[name]) for name, item in self._items.items()]
        everything += [(item, provider) for entries in self._clashes.values() for item, provider, _ in entries]
        return iter(sorted(everything, key=lambda pair: (getattr(pair[0], "name", ""), pair[1])))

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
