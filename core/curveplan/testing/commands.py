"""The commands' contract: :func:`check_command`."""

from __future__ import annotations

import argparse

from ..interfaces import Command
from ._common import check_name, fail


def check_command(command: Command) -> None:
    """A :class:`~curveplan.Command` with a valid name and a one-line description, whose ``add_arguments``
    declares its arguments on a fresh argparse parser without error and whose ``run`` is callable."""
    who = check_name(command, "command")
    if not isinstance(command, Command) or not callable(command.run):
        fail(who, "must be a curveplan.Command with a callable run")
    try:
        command.add_arguments(argparse.ArgumentParser(prog=f"curveplan {command.name}"))
    except (argparse.ArgumentError, TypeError, ValueError) as err:
        fail(who, f"add_arguments fails on a fresh parser: {err}")
