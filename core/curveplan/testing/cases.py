"""Every contribution of a plugin with the check of its kind: :func:`contract_cases` (what
tests/test_contracts.py and the ``curveplan_plugin`` pytest marker run)."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

from ..manager import Plugins, get_plugin_manager
from ..obstacles import Obstacle
from .checkers import check_checker
from .commands import check_command
from .families import check_path_family
from .obstacle_kinds import check_obstacle_kind, sample_fields
from .optimizers import check_constraint, check_optimizer
from .scenarios import check_scenario


@dataclasses.dataclass(frozen=True)
class ContractCase:
    """One contribution and the check of its kind: ``case.check()`` runs it; ``str(case)`` (e.g.
    ``"optimizer:es"``) names it, as a test id."""

    kind: str
    name: str
    check: Callable[[], object]

    def __str__(self) -> str:
        return f"{self.kind.replace(' ', '-')}:{self.name}"


def contract_cases(plugin: object | None = None) -> list[ContractCase]:
    """The contract checks of every contribution of *plugin* (a plugin module or object, registered for this
    beside the built-ins, without entry-point plugins), or of every built-in when *plugin* is None.

    Path families, checkers, optimizers and constraint handlers are checked with the defaults of their
    ``check_*`` function; an obstacle kind with the fields of each obstacle of that kind in the registered
    scenarios (with its defaults when none uses it); a scenario against the registered obstacle kinds.
    Registering *plugin* checks its hooks and its contributions (a plugin reported broken fails here with
    that report), and a name the built-ins use too fails with :class:`~curveplan.DuplicatePluginError`.
    """
    plugins = get_plugin_manager(autoload=False, extra=() if plugin is None else (plugin,))
    own = None if plugin is None else plugins.pm.get_canonical_name(plugin)
    for broken in plugins.broken:
        if broken.plugin == own:
            raise AssertionError(str(broken))
    clashes = [clash for attr in _KIND_ATTRS for clash in getattr(plugins, attr).clashes()
               if own is None or own in clash.plugins]
    if clashes:
        raise clashes[0]
    checks: dict[str, Callable[[Any], object]] = {
        "obstacle_kinds": lambda cls: _check_kind_examples(cls, plugins),
        "path_families": check_path_family,
        "checkers": check_checker,
        "optimizers": check_optimizer,
        "constraints": check_constraint,
        "scenarios": lambda entry: check_scenario(entry, plugins),
        "commands": check_command,
    }
    assert tuple(checks) == _KIND_ATTRS
    cases = []
    for attr, check in checks.items():
        registry = getattr(plugins, attr)
        for item in registry:
            if own is None or registry.provider(item.name) == own:
                cases.append(ContractCase(registry.kind, item.name, functools.partial(check, item)))
    return cases


#: The registries contract_cases checks, in its order.
_KIND_ATTRS = ("obstacle_kinds", "path_families", "checkers", "optimizers", "constraints", "scenarios", "commands")


def _check_kind_examples(cls: type[Obstacle], plugins: Plugins) -> None:
    examples = [{k: _resolved(cls, k, v, entry.base) for k, v in ob.items() if k != "kind"}
                for entry in plugins.scenarios for ob in entry.table.get("obstacles", ())
                if isinstance(ob, dict) and ob.get("kind") == cls.name]
    for fields in examples or [sample_fields(cls)]:
        check_obstacle_kind(cls, **fields)


def _resolved(cls: type[Obstacle], key: str, value: Any, base: str) -> Any:
    """A field of a scenario's obstacle table, a file name taken relative to the scenario's folder."""
    import os

    return os.path.join(base, value) if key in cls.path_fields and isinstance(value, str) and base else value
