"""A design study's trial store: Optuna's journal file (``JournalStorage``), one file per family
(``study/<family>.journal`` in the output folder), appended without a lock or an fsync per record.

Optuna's SQLite storage cost 60 % of a study's search (a write per user attribute and per
constraint, a read of every trial for each suggestion: 65 s of the quarter bus's 104 s); its
journal replays the file once and keeps the trials in memory. Optuna's file backend locks and
fsyncs every record; here no two processes ever append to one file: each family's search runs in
one process (``sim.design.parallel``: this one, a local worker, or a dask worker on a copy that this
process writes back whole), a local worker ends with the study, and sim.design refuses another
command's output folder without --force. So a record is one ``write`` on a file opened for
appending, and the lock is not needed. Two ``sim.design`` commands started on the same ``--out`` at
once are not guarded against (as with the other commands' output folders). A killed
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
