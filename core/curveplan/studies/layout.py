"""The layout of a study's per-question figures (ratio.png, anytime.png, ecdf.png, routes.png): one figure for
the whole study, a row of panels per scenario, each cell in the same colour in every row and one legend for
the figure (docs/studies.md, "The output folder").

A figure grows with its rows and columns at a fixed panel size up to :data:`MAX_ROWS` rows and
:data:`MAX_COLUMNS` columns; beyond those its panels shrink, so that a study of many scenarios or cells still
gives a figure matplotlib can render (a 30-row figure at 110 dpi is about 15,000 pixels high).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["MAX_ROWS", "MAX_COLUMNS", "rows_figure", "cell_colors", "shared_legend"]

#: Rows (scenarios) drawn at full panel height; a figure of more rows is as high as this many.
MAX_ROWS = 30
#: Columns drawn at full panel width; a figure of more columns is as wide as this many.
MAX_COLUMNS = 8


def rows_figure(rows: int, columns: int, width: float, height: float, *, extra_width: float = 0.0,
                extra_height: float = 0.0, **share: Any) -> tuple[Figure, np.ndarray]:
    """A new figure of *rows* x *columns* panels, each *width* x *height* inches (smaller beyond
    :data:`MAX_ROWS` or :data:`MAX_COLUMNS`), plus *extra_width* and *extra_height* inches (a legend's, a
    title's); *share*: ``sharex``/``sharey`` as :meth:`matplotlib.figure.Figure.subplots` takes them. The
    panels as an array (rows, columns)."""
    from ..plotting import figure  # here: matplotlib costs about a second to import

    fig = figure(width * min(columns, MAX_COLUMNS) + extra_width, height * min(rows, MAX_ROWS) + extra_height)
    return fig, fig.subplots(rows, columns, squeeze=False, **share)


def cell_colors(scenarios: Mapping[str, Mapping[str, Any]]) -> dict[str, str]:
    """Each cell label of *scenarios* (scenario -> label -> its records) -> its colour, ``C0``, ``C1``, ... in
    the order the labels first appear: a cell is drawn alike in every row, and a one-scenario study's cells
    get the colours of their order."""
    labels = dict.fromkeys(label for cells in scenarios.values() for label in cells)
    return {label: f"C{k % 10}" for k, label in enumerate(labels)}


def shared_legend(fig: Figure, axes: Iterable[Axes], **options: Any) -> None:
    """One legend for *fig* of every labelled artist on *axes*, each label once (the first artist of that
    label), outside the panels on the right at the top; *options* go to :meth:`~matplotlib.figure.Figure.legend`.
    Nothing when no artist is labelled."""
    entries: dict[str, Any] = {}
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        for handle, label in zip(handles, labels):
            entries.setdefault(label, handle)
    if entries:
        fig.legend(list(entries.values()), list(entries), loc="outside right upper", **options)
