"""A finished study: its runs' records and what this call did."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from .spec import Study
from .stats import summary_rows

__all__ = ["StudyResult"]


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """A finished study.

    :ivar study: the checked study.
    :ivar folder: the folder it was written to.
    :ivar records: every run's record, in the study's order (cells, then seeds).
    :ivar ran: how many runs this call carried out (the others were found finished in the folder).
    :ivar discarded: records found in the folder whose config no longer belongs to the study (dropped).
    :ivar seconds: the study's wall time: loading it (:attr:`Study.seconds`, every cell's problem built),
        this call's runs and writing its tables (the report's figures not included).
    """

    study: Study
    folder: Path
    records: tuple[dict[str, Any], ...]
    ran: int
    discarded: int
    seconds: float

    @property
    def run_seconds(self) -> float:
        """The runs' own time (their ``seconds``) summed, the finished runs found in the folder included: in
        worker processes more than the wall time."""
        return float(sum(r["seconds"] for r in self.records))

    def summary(self) -> list[dict[str, Any]]:
        """summary.csv's rows."""
        return summary_rows(self.records)
