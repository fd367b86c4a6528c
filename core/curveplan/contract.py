"""What every plugin contract shares: the class attributes of a contribution, and decision variables' shape.

:class:`Contract` is the base of :class:`~curveplan.interfaces.PathFamily`, :class:`~curveplan.interfaces.Checker`,
:class:`~curveplan.interfaces.Optimizer` and :class:`~curveplan.interfaces.ConstraintHandler`; plugin authors
subclass those, not this.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .options import NoOptions

__all__ = ["Contract", "as_population"]


def as_population(params: Any, k: int, who: str) -> np.ndarray:
    """*params* as a float array of shape (P, k); a single vector (k,) becomes (1, k).

    :raises ValueError: the trailing dimension is not *k*, naming *who* and the expected shape.
    """
    x = np.asarray(params, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != k:
        raise ValueError(f"{who}: expected decision variables of shape (P, {k}) or ({k},), got {np.shape(params)}")
    return x


class Contract:
    """A contribution: its ``name`` (lowercase, ``[a-z0-9_-]``), one-line ``description``, ``Options`` (a frozen
    dataclass of its config keys) and the distributions it runs on; built with an instance of its ``Options``
    (the defaults when None)."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    Options: ClassVar[type] = NoOptions
    #: distributions the plugin runs on beyond curveplan's own, listed in result.json's versions when used.
    dependencies: ClassVar[tuple[str, ...]] = ()

    def __init__(self, options: Any = None) -> None:
        self.options = options if options is not None else self.Options()
