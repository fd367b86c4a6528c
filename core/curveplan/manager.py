"""Building the plugin manager and the registries a run looks names up in.

curveplan registers the built-in plugins (``curveplan_builtins.PLUGINS``) with the same
``PluginManager.register`` call that loads third-party plugins from the ``curveplan`` entry-point group, then
loads those, then collects every registration hook into one :class:`Registry` per kind. Each run builds
its own manager; nothing happens at import time.

A plugin that fails (its module does not import, a hook raises or returns something that is not a list of
contributions, it implements a hook that does not exist) is skipped with one warning line on the
``curveplan`` logger naming its distribution, version and entry point; it is listed in
:attr:`Plugins.broken`, ``curveplan plugins`` shows it, and an unknown name in a config mentions it. The
rest keeps working.

Environment:

- ``CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD=1``: do not load entry-point plugins (built-ins still load).
- ``CURVEPLAN_DISABLE_PLUGINS=a,b``: block these plugin names (the module's last name for built-ins,
  ``gwo``; entry-point names for others), as ``[plugins] disable`` does in a config.
- ``CURVEPLAN_TRACE_PLUGINS=1``: print every hook call to standard error (pluggy's tracing).

A build reads the installed entry points once per process while ``sys.path`` and the folders on it are
unchanged (see :func:`_entry_points`), checks each ``Options`` class's field types once per process, and
finds a module plugin's hooks by its ``__dict__`` (:class:`_PluginManager`), so that building a manager per
run, per study cell or per test costs a few milliseconds.

What a plugin prints while it loads (on import or in a registration hook) goes to standard error, so that
standard output holds only a command's results (``curveplan plugins --json`` stays valid JSON).
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import functools
import importlib
import importlib.metadata
import logging
import os
import sys
import time
import types
import weakref
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import pluggy

from . import hookspecs
from ._version import __version__
from .hookspecs import PROJECT
from .options import check_option_types
from .registry import NAME_PATTERN, Registry
from .stamps import settled

if TYPE_CHECKING:
    from .interfaces import Checker, Command, ConstraintHandler, Optimizer, PathFamily
    from .maps import MapReader
    from .obstacles import Obstacle
    from .robots import Robot
    from .scenario import ScenarioEntry

__all__ = ["BUILTINS", "Plugins", "PluginInfo", "BrokenPlugin", "get_plugin_manager"]

#: The package of the built-in plugins; its ``PLUGINS`` lists their modules (pytest's ``default_plugins``).
BUILTINS = "curveplan_builtins"

#: Registration hook per registry attribute, with the kind's singular and plural nouns.
_KINDS = {
    "obstacle_kinds": ("curveplan_register_obstacle_kinds", "obstacle kind", None),
    "path_families": ("curveplan_register_path_families", "path family", "path families"),
    "checkers": ("curveplan_register_checkers", "checker", None),
    "optimizers": ("curveplan_register_optimizers", "optimizer", None),
    "constraints": ("curveplan_register_constraints", "constraint handler", None),
    "scenarios": ("curveplan_register_scenarios", "scenario", None),
    "map_readers": ("curveplan_register_map_readers", "map reader", None),
    "robots": ("curveplan_register_robots", "robot", None),
    "commands": ("curveplan_register_commands", "command", None),
}

_log = logging.getLogger("curveplan")


@dataclasses.dataclass(frozen=True)
class PluginInfo:
    """One registered contribution, as ``curveplan plugins`` lists it."""

    kind: str
    name: str
    description: str
    plugin: str
    distribution: str
    version: str


@dataclasses.dataclass(frozen=True)
class BrokenPlugin:
    """A plugin that failed to load and was skipped.

    :ivar plugin: its plugin name (the entry point's name; a built-in's module last name).
    :ivar entry_point: what was loaded, e.g. ``"acme_curveplan.plugin"``.
    :ivar error: the exception, one line: ``"ImportError: No module named 'nope'"``.
    """

    plugin: str
    distribution: str
    version: str
    entry_point: str
    error: str

    def __str__(self) -> str:
        return (f"plugin {self.plugin!r} ({self.distribution} {self.version}, entry point {self.entry_point}) "
                f"failed to load: {self.error}")


@dataclasses.dataclass(frozen=True)
class _Source:
    """Where a registered plugin came from: its distribution, version and entry point (or module)."""

    distribution: str
    version: str
    entry_point: str


class Plugins:
    """The plugin manager of one run and its registries, one per kind of contribution.

    :param sources: plugin name -> where it came from, for every plugin registered by name.
    :param broken: the plugins that already failed to load (registration is not undone for them).
    :param known: every plugin name installed here, registered or blocked (:attr:`known`).
    """

    obstacle_kinds: Registry[type[Obstacle]]
    path_families: Registry[type[PathFamily]]
    checkers: Registry[type[Checker]]
    optimizers: Registry[type[Optimizer]]
    constraints: Registry[type[ConstraintHandler]]
    scenarios: Registry[ScenarioEntry]
    map_readers: Registry[type[MapReader]]
    robots: Registry[type[Robot]]
    commands: Registry[Command]

    def __init__(self, pm: pluggy.PluginManager, sources: dict[str, _Source] | None = None,
                 broken: Iterable[BrokenPlugin] = (), known: Iterable[str] = ()) -> None:
        self.pm = pm
        self._sources = dict(sources or {})
        self.broken: list[BrokenPlugin] = list(broken)
        #: The plugin names installed here, registered or blocked: what ``[plugins] disable`` may name.
        self.known: frozenset[str] = frozenset(known) | {n for n, p in pm.list_name_plugin() if p is not None}
        with contextlib.redirect_stdout(sys.stderr):  # a plugin's prints must not mix with the results
            contributions = self._collect()
        notes = tuple(str(b) for b in self.broken)
        for attr, (_, kind, plural) in _KINDS.items():
            registry: Registry[Any] = Registry(kind, plural, notes=notes)
            for plugin_name, items in contributions[attr]:
                for item in items:
                    registry.add(item, plugin_name, self._label(plugin_name))
            for clash in registry.clashes():
                _log.warning("%s; configs that use it fail until then", clash)
            setattr(self, attr, registry)

    def _collect(self) -> dict[str, list[tuple[str, list[Any]]]]:
        """Call every registration hook once per plugin, through pluggy's hook caller (so tracing and hook
        wrappers apply) restricted to that plugin, so that each item's provider is known and a failing
        plugin can be dropped alone. A failed plugin is unregistered and recorded in :attr:`broken`."""
        out: dict[str, list[tuple[str, list[Any]]]] = {attr: [] for attr in _KINDS}
        failed: dict[str, str] = {}
        for attr, (hook_name, _, _) in _KINDS.items():
            impls = getattr(self.pm.hook, hook_name).get_hookimpls()
            for impl in impls:
                if impl.hookwrapper or impl.wrapper or impl.plugin_name in failed:
                    continue
                others = [i.plugin for i in impls if i is not impl and not (i.hookwrapper or i.wrapper)]
                try:
                    results = self.pm.subset_hook_caller(hook_name, others)()
                    items = [item for result in results for item in _contributions(result, attr)]
                except Exception as err:  # a plugin's bug must not take the others down
                    failed[impl.plugin_name] = f"{hook_name}: {_one_line(err)}"
                    continue
                out[attr].append((impl.plugin_name, items))
        for plugin_name, error in failed.items():
            self._fail(plugin_name, error)
        return {attr: [(p, items) for p, items in pairs if p not in failed] for attr, pairs in out.items()}

    def _fail(self, plugin_name: str, error: str) -> None:
        source = self._source(plugin_name)
        broken = BrokenPlugin(plugin_name, source.distribution, source.version, source.entry_point, error)
        _log.warning("%s; skipped", broken)
        self.broken.append(broken)
        self.pm.unregister(name=plugin_name)

    def describe(self) -> list[PluginInfo]:
        """Every contribution with its kind, name, plugin and distribution, sorted by kind and name."""
        out = []
        for attr in _KINDS:
            registry: Registry[Any] = getattr(self, attr)
            for item, plugin in registry.entries():
                source = self._source(plugin)
                out.append(PluginInfo(registry.kind, item.name, getattr(item, "description", ""), plugin,
                                      source.distribution, source.version))
        return out

    def distribution(self, plugin_name: str) -> tuple[str, str]:
        """The distribution and version that provide the plugin *plugin_name*."""
        source = self._source(plugin_name)
        return source.distribution, source.version

    def _label(self, plugin_name: str) -> str:
        """The plugin as messages name it: ``plugin 'acme' (acme-curveplan 1.0)``."""
        source = self._source(plugin_name)
        where = " ".join(filter(None, (source.distribution, source.version)))
        return f"plugin {plugin_name!r} {where if where.startswith('(') else f'({where})'}"

    def _source(self, plugin_name: str) -> _Source:
        source = self._sources.get(plugin_name)
        if source is not None:
            return source
        plugin = self.pm.get_plugin(plugin_name)
        where = getattr(plugin, "__name__", None) or getattr(plugin, "__module__", None) or plugin_name
        return _Source("(not installed)", "", where)


def _contributions(result: object, attr: str) -> list[Any]:
    """A registration hook's result as a list, or TypeError naming what is wrong with it: not a list (or
    tuple); an item that is not of the kind's type (a class deriving from the kind's base, or an instance of
    the kind's record); a name that does not match :data:`NAME_PATTERN`; an options field of a type a config
    cannot give (:func:`curveplan.options.check_option_types`). Checked when the plugin loads, so that the
    plugin is reported broken in one line instead of failing with a traceback where a config uses it."""
    if not isinstance(result, (list, tuple)):
        raise TypeError(f"expected a list of contributions, got {type(result).__name__}")
    base, is_class = _bases()[attr]
    for item in result:
        if is_class and not (isinstance(item, type) and issubclass(item, base)):
            raise TypeError(f"expected a list of classes deriving from curveplan.{base.__name__}, got {item!r}")
        if not is_class and not isinstance(item, base):
            raise TypeError(f"expected a list of curveplan.{base.__name__} records, got {item!r}")
        name = getattr(item, "name", None)
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            raise TypeError(f"{item!r} has an invalid name {name!r}: it must match {NAME_PATTERN.pattern}")
        if is_class:
            _check_options(item if attr == "obstacle_kinds" else item.Options)
    return list(result)


#: The ``Options`` classes whose field types passed :func:`check_option_types` in this process.
_checked: weakref.WeakSet[type] = weakref.WeakSet()


def _check_options(options_cls: type) -> None:
    """:func:`check_option_types` once per class and process (``typing.get_type_hints`` is most of a check,
    and every build registers the same classes); a class that fails is checked again next time."""
    if options_cls not in _checked:
        check_option_types(options_cls)
        _checked.add(options_cls)


@functools.cache
def _bases() -> dict[str, tuple[type, bool]]:
    """The type of each kind's contributions, and whether they are classes (True) or records (False)."""
    from .interfaces import Checker, Command, ConstraintHandler, Optimizer, PathFamily
    from .maps import MapReader
    from .obstacles import Obstacle
    from .robots import Robot
    from .scenario import ScenarioEntry

    return {"obstacle_kinds": (Obstacle, True), "path_families": (PathFamily, True), "checkers": (Checker, True),
            "optimizers": (Optimizer, True), "constraints": (ConstraintHandler, True),
            "scenarios": (ScenarioEntry, False), "map_readers": (MapReader, True), "robots": (Robot, True),
            "commands": (Command, False)}


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _curveplan_source(module: str) -> _Source:
    return _Source("curveplan", __version__, module)


def _register(pm: pluggy.PluginManager, name: str, load: Any, source: _Source,
              sources: dict[str, _Source], broken: list[BrokenPlugin]) -> None:
    """Import a plugin with *load*, register it as *name* and check its hooks exist; on any failure record
    it as broken (one warning line) instead."""
    try:
        plugin = load()
        pm.register(plugin, name=name)
    except Exception as err:  # an import or registration failure is the plugin's, not the user's
        broken.append(BrokenPlugin(name, source.distribution, source.version, source.entry_point, _one_line(err)))
        _log.warning("%s; skipped", broken[-1])
        return
    unknown = [c.name for c in pm.get_hookcallers(plugin) or () if not c.has_spec()
               and any(not i.optionalhook for i in c.get_hookimpls() if i.plugin is plugin)]
    if unknown:
        pm.unregister(plugin)
        broken.append(BrokenPlugin(name, source.distribution, source.version, source.entry_point,
                                   f"PluginValidationError: unknown hook {unknown[0]!r}"))
        _log.warning("%s; skipped", broken[-1])
        return
    sources[name] = source


def _load_entry_points(pm: pluggy.PluginManager, entry_points: Iterable[importlib.metadata.EntryPoint],
                       sources: dict[str, _Source], broken: list[BrokenPlugin]) -> None:
    """Register every entry point of *entry_points* not blocked or registered already.

    Written out rather than ``pm.load_setuptools_entrypoints``, which stops at the first entry point that
    fails to import; here each one is tried on its own and a failure skips only that one.
    """
    for ep in entry_points:
        if pm.is_blocked(ep.name) or pm.has_plugin(ep.name):
            continue
        dist = ep.dist
        source = _Source(dist.name if dist else "(unknown)", dist.version if dist else "", ep.value)
        _register(pm, ep.name, ep.load, source, sources, broken)


class _PluginManager(pluggy.PluginManager):
    """pluggy's manager, finding a module plugin's hooks in the module's ``__dict__``.

    ``PluginManager.register`` asks :meth:`parse_hookimpl_opts` about every name in ``dir(plugin)``, and
    pluggy's answer goes through ``inspect.getattr_static`` each time: for the built-ins' modules, full of
    imported names, that was a sixth of a build. A module attribute that is not a function, a static or
    class method or a bound method is never a hook (pluggy's ``_static_hook_attr`` returns None for it), and
    a plain function's options are its ``curveplan_impl`` attribute (what pluggy's ``_get_marker_opts``
    reads), so both are answered here from the module's dictionary (``types.ModuleType``'s own attributes are
    C descriptors, none of them hookable); the rest (functions with dunder names, static and class methods,
    names not in the dictionary, classes, instances and module subclasses as plugins) is pluggy's to answer.
    """

    def parse_hookimpl_opts(self, plugin: Any, name: str) -> pluggy.HookimplOpts | None:
        if type(plugin) is types.ModuleType:  # not a subclass, which may add descriptors
            value = plugin.__dict__.get(name, _HOOKABLE)
            if type(value) is types.FunctionType and not name.startswith("__"):
                opts = getattr(value, f"{self.project_name}_impl", None)  # where pluggy reads the marker
                return opts if isinstance(opts, dict) else None  # type: ignore[return-value]
            if value is not _HOOKABLE and not isinstance(value, _HOOKABLE):
                return None
        return super().parse_hookimpl_opts(plugin, name)


#: What may hold a hook implementation in a module (with a marker as pluggy's ``_static_hook_attr`` reads
#: it); the tuple itself also stands for a name that is not in the module's ``__dict__``.
_HOOKABLE = (types.FunctionType, staticmethod, classmethod, types.MethodType)


#: The entry points of the last read, with the state of ``sys.path`` they were read under.
_entry_point_cache: dict[str, tuple[Any, tuple[importlib.metadata.EntryPoint, ...]]] = {}

def _entry_points() -> tuple[importlib.metadata.EntryPoint, ...]:
    """The entry points of the ``curveplan`` group, read again only when something may have changed.

    ``importlib.metadata.entry_points`` reads every installed distribution's metadata (some 5 ms here, with
    a hundred of them installed). Its result is kept for this process and used again while ``sys.path``,
    the working folder, ``sys.meta_path`` and the modification times of the folders on ``sys.path`` are
    unchanged: installing or removing a distribution adds or removes a folder (its ``.dist-info``) there.
    A read made while one of those folders was changed (:func:`curveplan.stamps.settled`) is not kept, and
    ``importlib.metadata.entry_points`` replaced (a test's monkeypatch) is called every time. Not noticed:
    an installed distribution's ``entry_points.txt`` edited in place, which no installer does.
    """
    read = importlib.metadata.entry_points
    if read is not _READ_ENTRY_POINTS:
        return tuple(read(group=PROJECT))
    state = _path_state()
    last = _entry_point_cache.get("last")  # one item, replaced whole: a thread never sees half of it
    if last is not None and last[0] == state:
        return last[1]
    started = time.time_ns()
    entry_points = tuple(read(group=PROJECT))
    if all(settled(mtime, started) for _, mtime in state[2]):
        _entry_point_cache["last"] = (state, entry_points)
    else:
        _entry_point_cache.pop("last", None)
    return entry_points


_READ_ENTRY_POINTS = importlib.metadata.entry_points


def _path_state() -> tuple[str, tuple[int, ...], tuple[tuple[str, int | None], ...]]:
    """What the installed distributions depend on: the working folder (when ``sys.path`` has a relative
    entry, such as ``""``), the finders of ``sys.meta_path`` and each ``sys.path`` entry with its
    modification time (None: not a folder or file)."""
    entries, relative = [], False
    for entry in sys.path:
        relative = relative or not os.path.isabs(entry)
        try:
            mtime: int | None = os.stat(entry or ".").st_mtime_ns
        except (OSError, TypeError, ValueError):
            mtime = None
        entries.append((entry, mtime))
    return os.getcwd() if relative else "", tuple(id(finder) for finder in sys.meta_path), tuple(entries)


def get_plugin_manager(*, autoload: bool | None = None, extra: Iterable[object] = (),
                       blocked: Iterable[str] = (), source: str | None = None) -> Plugins:
    """Build a plugin manager with the built-ins, entry-point plugins and *extra*, and its registries.

    A plugin that fails to load is skipped and listed in :attr:`Plugins.broken` (see the module docstring).

    :param autoload: load entry-point plugins; default: unless ``CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD`` is set.
    :param extra: plugin objects (modules, classes, instances) to register as well, e.g. in tests.
    :param blocked: plugin names not to register, added to ``CURVEPLAN_DISABLE_PLUGINS`` (a config's
        ``[plugins] disable``). A name no installed plugin has is reported in one warning line (naming
        *source*, the key, the known plugin names and the closest one), not refused: a config shared between
        machines may disable a plugin that is not installed on this one.
    :raises pluggy.PluginValidationError: a plugin of *extra* implements a hook that does not exist or with
        arguments its spec does not have.
    Two plugins that provide one name of one kind are reported in one warning line each; the name is then
    ambiguous (:meth:`Registry.get` raises :class:`DuplicatePluginError`) and everything else works.
    """
    with contextlib.redirect_stdout(sys.stderr):  # a plugin that prints on import must not mix with the results
        plugins = _build(autoload, extra, blocked := list(blocked))
    env = os.environ.get("CURVEPLAN_DISABLE_PLUGINS", "")
    for key, names in (("CURVEPLAN_DISABLE_PLUGINS", env.split(",")), ("plugins.disable", blocked)):
        for name in (n.strip() for n in names):
            if name and name not in plugins.known:
                _warn_unknown(name, key, source, plugins.known)
    return plugins


def _warn_unknown(name: str, key: str, source: str | None, known: Iterable[str]) -> None:
    """One warning line: *key* disables *name*, which no installed plugin has."""
    known = sorted(known)
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    where = f"{source}: " if source else ""
    _log.warning("%s%s: no installed plugin is named %r, so disabling it does nothing%s Known plugins: %s",
                 where, key, name, hint or ".", ", ".join(known))


def _build(autoload: bool | None, extra: Iterable[object], blocked: Iterable[str]) -> Plugins:
    pm = _PluginManager(PROJECT)
    pm.add_hookspecs(hookspecs)
    if os.environ.get("CURVEPLAN_TRACE_PLUGINS"):
        pm.trace.root.setwriter(sys.stderr.write)
        pm.enable_tracing()
    env_blocked = [n.strip() for n in os.environ.get("CURVEPLAN_DISABLE_PLUGINS", "").split(",") if n.strip()]
    for name in [*env_blocked, *blocked]:
        pm.set_blocked(name)
    sources: dict[str, _Source] = {}
    broken: list[BrokenPlugin] = []
    known: set[str] = set()
    for module in importlib.import_module(BUILTINS).PLUGINS:
        name = module.rsplit(".", 1)[-1]
        known.add(name)
        if not pm.is_blocked(name):
            _register(pm, name, lambda m=module: importlib.import_module(m), _curveplan_source(module), sources,
                      broken)
    if autoload is None:
        autoload = not os.environ.get("CURVEPLAN_DISABLE_PLUGIN_AUTOLOAD")
    if autoload:
        entry_points = _entry_points()
        known.update(ep.name for ep in entry_points)
        _load_entry_points(pm, entry_points, sources, broken)
    for plugin in extra:
        pm.register(plugin)
    pm.check_pending()
    return Plugins(pm, sources, broken, known)
