"""File names of a study's outputs, made of its scenarios' names and its cells' labels."""

from __future__ import annotations

import re

__all__ = ["slug"]


def slug(text: str, default: str = "scenario") -> str:
    """*text* as a file name: each run of characters other than letters, digits, ``.``, ``_`` and ``-`` made
    one ``-`` (``"demo/five obstacles"`` is ``"demo-five-obstacles"``); *default* when nothing is left."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-") or default
