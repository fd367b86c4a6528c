"""When a read may be kept: the "settled" rule of the caches that trust modification times (the plugin
manager's entry points, :func:`curveplan.manager.get_plugin_manager`; the built-in scenarios' parsed TOML
files).

A file system's time stamps are coarse (a few milliseconds on Linux, seconds on some), so a file or folder
changed in the same tick as a read could look unchanged afterwards (git's "racily clean" index entries). A
cache keyed by modification times therefore keeps a read only when what it read had been changed at least
:data:`SETTLED_NS` before the read started (:func:`settled`); a read of something changed since is made again
next time, and kept once it has settled.
"""

from __future__ import annotations

__all__ = ["SETTLED_NS", "settled"]

#: How long before a read everything it read must have been last changed for the read to be kept: 2 s.
SETTLED_NS = 2_000_000_000


def settled(mtime_ns: int | None, started_ns: int) -> bool:
    """Whether a read that started at *started_ns* (``time.time_ns()``) of a file or folder last changed at
    *mtime_ns* (``st_mtime_ns``) may be kept: changed at least :data:`SETTLED_NS` before the read. None (no
    time stamp: not a file or folder) is settled."""
    return mtime_ns is None or mtime_ns < started_ns - SETTLED_NS
