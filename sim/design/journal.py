"""The design study's trial store: Optuna's journal file (``JournalStorage``), appended without a lock
or an fsync per record.

Optuna's SQLite storage cost 60 % of a study's search (a write per user attribute and per
constraint, a read of every trial for each suggestion: 65 s of the quarter bus's 104 s); its
journal replays the file once and keeps the trials in memory. Optuna's file backend locks and
fsyncs every record; here one process owns the output folder (sim.design refuses another's
output without --force), so a record is one ``write`` on a file opened for appending. A killed
process leaves whole records, and at most one cut short at the end, which ``open`` cuts off; a
crash of the machine may lose the last records (as SQLite's WAL with normal sync did).
"""

from __future__ import annotations

import json
import os

from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend


class _AppendOnlyFile(JournalFileBackend):
    """Optuna's journal file reader; records appended by this process only, one ``write`` each."""

    def __init__(self, path: str) -> None:
        _cut_partial_record(path)
        super().__init__(path)
        self._path = path

    def append_logs(self, logs: list[dict]) -> None:
        text = "".join(json.dumps(log, separators=(",", ":")) + "\n" for log in logs)
        with open(self._path, "ab") as file:
            file.write(text.encode("utf-8"))


def _cut_partial_record(path: str) -> None:
    """Truncates a record a killed process left without its newline (else the next one is appended to it)."""
    if not os.path.exists(path):
        return
    with open(path, "rb+") as file:
        data = file.read()
        if data and not data.endswith(b"\n"):
            file.truncate(data.rfind(b"\n") + 1)


def open_journal(path) -> JournalStorage:
    """The storage of the study whose journal is the file ``path`` (created if missing)."""
    return JournalStorage(_AppendOnlyFile(str(path)))
