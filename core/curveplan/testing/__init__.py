"""Conformance checks for plugin authors: does a path family, checker, optimizer or constraint handler keep
curveplan's contracts? curveplan runs them over every registered plugin (tests/test_contracts.py); a
third-party plugin's test suite calls them on its own classes::

    from curveplan.testing import check_optimizer

    def test_my_optimizer_keeps_the_contract():
        check_optimizer(MyOptimizer)

Each function raises AssertionError with a message naming the plugin and what it broke, and returns None
when all is well. They need no test runner, only numpy and shapely (the reference for checkers).

Import them from here (this package's ``__all__`` is the kit); its modules hold one contract each:
:mod:`.families`, :mod:`.checkers`, :mod:`.optimizers` (optimizers and constraint handlers),
:mod:`.obstacle_kinds`, :mod:`.scenarios`, :mod:`.commands`, and :mod:`.cases` (every contribution of a
plugin with its check); :mod:`._common` holds what they share.
"""

from __future__ import annotations

from ._common import CONTRACT_SCENARIO
from ._common import CONTRACT_SCENARIO_3D as CONTRACT_SCENARIO_3D  # check_path_family's 3-D scene
from .cases import ContractCase, contract_cases
from .checkers import check_checker
from .commands import check_command
from .families import check_path_family
from .obstacle_kinds import check_obstacle_kind, sample_fields
from .optimizers import check_constraint, check_optimizer
from .scenarios import check_scenario

__all__ = ["CONTRACT_SCENARIO", "check_path_family", "check_checker", "check_optimizer", "check_constraint",
           "check_obstacle_kind", "sample_fields", "check_scenario", "check_command", "ContractCase", "contract_cases"]
