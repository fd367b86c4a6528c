"""A study's folder: runs.jsonl grows one fsynced line per finished run (so an interrupted study resumes where it
stopped); the tables are rewritten at the end (:func:`curveplan.output.write_atomic`)."""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..output import dumps
from ..run import TIME_FIELDS

__all__ = ["Store", "check_folder", "current", "design", "RUN_COLUMNS", "RECORD_FIELDS"]

#: runs.csv's columns, in order.
RUN_COLUMNS = ("scenario", "label", "family", "checker", "test", "constraint", "optimizer", "seed", "feasible",
               "verified", "length", "fitness", "lower_bound", "ratio", "clearance", "evaluations",
               "first_feasible_evaluation", *TIME_FIELDS)

#: The fields every record of runs.jsonl has (a record without them, written by an older curveplan, is
#: rerun).
RECORD_FIELDS = frozenset({"key", *RUN_COLUMNS, "evaluation_history", "iteration_history", "fun"})


def current(record: Mapping[str, Any]) -> bool:
    """Whether a finished run's record has today's layout: every field of :data:`RECORD_FIELDS` and
    ``evaluation_history`` rows of four entries (schema 3: their seconds); an older record is rerun."""
    history = record.get("evaluation_history")
    return RECORD_FIELDS <= record.keys() and isinstance(history, list) and all(
        isinstance(row, list) and len(row) == 4 for row in history)


def design(cells: Iterable[Any]) -> tuple[list[str], dict[tuple[str, str], dict[str, Any]]]:
    """The columns that say what each cell set, for runs.csv and summary.csv: ``variant`` (its
    ``[[study.variants]]`` label, when the study has variants) and one per dotted key a variant or the grid
    sets (``optimizer.population``, ``path.degree``), in the order they first appear; and each cell's values
    by (scenario, label), as given in the study file (a list or table as JSON; empty where a cell does not
    set the key)."""
    cells = list(cells)
    columns = ["variant"] if any(c.variant is not None for c in cells) else []
    columns += list(dict.fromkeys(key for c in cells for key in c.overrides))
    values = {}
    for c in cells:
        row: dict[str, Any] = {"variant": c.variant} if c.variant is not None else {}
        for key, value in c.overrides.items():
            row[key] = value if isinstance(value, (str, int, float, bool)) else json.dumps(value)
        values[(c.scenario, c.label)] = row
    return columns, values


class Store:
    """DIR/runs.jsonl, locked for one study at a time; finished runs are appended, flushed and fsynced."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.path = folder / "runs.jsonl"
        self._lock: Any = None
        self._fh: Any = None

    def open(self) -> dict[str, dict[str, Any]]:
        """Lock the folder and read the finished runs, by key (a line cut short by a crash is dropped)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.folder / ".lock", "w")  # noqa: SIM115 - held until close()
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ConfigError("--out", f"{str(self.folder)!r} is in use by another study") from None
        records: dict[str, dict[str, Any]] = {}
        if self.path.exists():
            raw = self.path.read_bytes()
            end = raw.rfind(b"\n") + 1
            if end < len(raw):  # a line cut short: drop it, so that the next line starts clean
                with open(self.path, "r+b") as fh:
                    fh.truncate(end)
            for line in raw[:end].splitlines():
                try:
                    record = json.loads(line)
                except ValueError:
                    continue
                if isinstance(record, dict) and isinstance(record.get("key"), str):
                    records[record["key"]] = record
        self._fh = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 - closed in close()
        return records

    def append(self, record: Mapping[str, Any]) -> None:
        """Add a finished run's record: one line, flushed and fsynced."""
        self._fh.write(dumps(record, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close runs.jsonl and release the lock."""
        if self._fh is not None:
            self._fh.close()
        if self._lock is not None:
            self._lock.close()


def check_folder(out: str | os.PathLike[str]) -> Path:
    """The study's folder *out*, checked: a missing or empty folder or one of a study (to resume).

    :raises ConfigError: on ``--out``, *out* is a file or holds files that are not a study's.
    """
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ConfigError("--out", f"{str(folder)!r} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / "runs.jsonl").exists() \
            and not (folder / "study.json").exists():
        raise ConfigError("--out", f"{str(folder)!r} holds files that are not a study's; choose another folder")
    return folder
