"""curveplan's version, from the installed distribution's metadata.

Its own module so that modules below the package face (manager.py) need not import ``curveplan/__init__``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("curveplan")
except PackageNotFoundError:  # pragma: no cover - running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
