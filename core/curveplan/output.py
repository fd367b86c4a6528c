"""Writing a command's results: an output folder written atomically, and strict JSON.

A command checks its folder (``--out``) with :func:`output_folder` before any work, then writes every file
into a staging folder beside it and moves that into place in one rename (:meth:`OutputFolder.write`). So a
folder always holds one complete run: a failed write (a full disk, Ctrl-C while plotting) leaves the
previous run as it was, and of two runs into one folder the second either refuses (without ``--force``) or
replaces the first whole, never mixing their files.

Single files (a study's tables, rewritten as it goes) are written with :func:`write_atomic`: a temporary file
beside the target, fsynced, then one rename. Tables go to CSV through :func:`csv_text`.

JSON is strict everywhere (:func:`dumps`): a non-finite number (an infinite clearance where there are no
obstacles, say) is written as ``null``, never as the ``NaN`` or ``Infinity`` Python's json module allows.
"""

from __future__ import annotations

import csv
import dataclasses
import errno
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import ConfigError

__all__ = ["OutputFolder", "output_folder", "write_atomic", "csv_text", "cell_text", "dumps", "finite"]


@dataclasses.dataclass(frozen=True)
class OutputFolder:
    """A checked output folder; :meth:`write` fills it in one step.

    :ivar path: the folder the results go to.
    :ivar force: whether a folder that already holds files is replaced.
    """

    path: Path
    force: bool = False

    def write(self, files: Callable[[Path], None]) -> None:
        """Let *files* write into a staging folder beside :attr:`path`, then move it into place: the old
        folder, if any, is renamed aside, the new one renamed in, the old one removed.

        :raises ConfigError: on ``--out`` when writing fails (the previous content is kept) or when another
            run filled the folder meanwhile and *force* is not set.
        """
        target = self._target()
        parent = target.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
        except OSError as err:
            raise _unwritable(self.path, err) from None
        try:
            files(staging)
            _chmod_per_umask(staging)
            self._replace(staging, target)
        except OSError as err:
            raise _unwritable(self.path, err) from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)

    def _target(self) -> Path:
        """The folder the staging folder replaces: :attr:`path`, or the folder it links to when it is a
        symbolic link (the link stays; its target gets the new content, as ``cp`` or ``tar`` would write
        through it)."""
        return Path(os.path.realpath(self.path)) if self.path.is_symlink() else self.path

    def _replace(self, staging: Path, target: Path) -> None:
        try:
            staging.rename(target)  # atomic; replaces a missing or empty folder
            return
        except OSError as err:
            if err.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
        if not self.force:
            raise ConfigError("--out", f"{str(self.path)!r} was filled by another run meanwhile; pass --force to "
                              "replace it")
        aside = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        aside.rmdir()
        target.rename(aside)
        staging.rename(target)
        shutil.rmtree(aside, ignore_errors=True)


def _chmod_per_umask(folder: Path) -> None:
    """Give *folder* the mode ``mkdir`` would (0777 less the umask): ``tempfile.mkdtemp`` makes it 0700,
    private, which a results folder is not. What is in it was made by ``open`` and ``mkdir`` and follows the
    umask already."""
    umask = os.umask(0)  # the only way to read it; set back at once
    os.umask(umask)
    folder.chmod(0o777 & ~umask)


def output_folder(path: str | os.PathLike[str], *, force: bool = False) -> OutputFolder:
    """Check, before any work is done, that results can go to the folder *path*; nothing is created yet.

    :param force: replace a folder that already holds files (without it, such a folder is refused).
    A symbolic link to a folder is followed (:meth:`OutputFolder.write` fills its target).

    :raises ConfigError: on ``--out`` when *path* is empty, is a file or a dangling link, holds files and *force* is not
        set, has a name too long for its file system, or its nearest existing parent is not a writable folder.
    """
    if not os.fspath(path):
        raise ConfigError("--out", "expected a folder name, got an empty string")
    out = Path(path)
    shown = repr(str(out)) if len(str(out)) <= 80 else repr(str(out)[:77] + "...")
    parent = out
    try:
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        limit = _name_max(parent)
        for part in out.parts:
            if len(os.fsencode(part)) + 16 > limit:  # the staging folder's name adds up to 16 bytes
                raise ConfigError("--out", f"the folder name {part[:40]!r}... is longer than this file system "
                                  f"allows ({limit} bytes, less 16 for the staging folder)")
        if out.is_symlink() and not out.exists():
            raise ConfigError("--out", f"cannot write to {shown}: it is a link to nothing")
        if out.exists() and not out.is_dir():
            raise ConfigError("--out", f"cannot write to {shown}: it exists and is not a folder")
        if _occupied(out) and not force:
            raise ConfigError("--out", f"{shown} holds files of a previous run; choose another folder or pass "
                              "--force to replace them")
        # a real probe: permissions alone do not tell (root may write anywhere, yet not into /proc)
        Path(tempfile.mkdtemp(prefix=".curveplan-probe-", dir=parent)).rmdir()
    except OSError as err:
        raise _unwritable(out, err) from None
    return OutputFolder(out, force)


def write_atomic(path: Path, text: str) -> None:
    """Write *text* to *path* through a temporary file beside it and one rename (a reader sees the old file
    or the new one, never a part)."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def csv_text(rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> str:
    """*rows* as CSV with a header of *columns* (a missing or None value is an empty cell, a bool is
    ``true``/``false``, a non-finite float is empty, other floats are written by ``repr``: every digit)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buffer.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return str(value)


def cell_text(value: Any, digits: int = 4) -> str:
    """*value* for a Markdown table: a float to *digits* significant digits, None or non-finite as ``-``."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def dumps(value: Any, **kwargs: Any) -> str:
    """*value* as strict JSON: non-finite floats become null (``json.dumps`` keywords pass through)."""
    return json.dumps(finite(value), allow_nan=False, **kwargs)


def finite(value: Any) -> Any:
    """*value* (plain data: dicts, lists, tuples, scalars) with non-finite floats replaced by None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def _occupied(path: Path) -> bool:
    return path.is_dir() and any(path.iterdir())


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):  # pragma: no cover - a platform without pathconf
        return 255


def _unwritable(path: Path, err: OSError) -> ConfigError:
    shown = repr(str(path)) if len(str(path)) <= 80 else repr(str(path)[:77] + "...")
    return ConfigError("--out", f"cannot write to {shown}: {err.strerror or err}")
