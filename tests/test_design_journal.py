"""sim.design.journal: Optuna's journal file, appended without a lock; a record cut short by a kill is dropped."""

from __future__ import annotations

import optuna

from sim.design.journal import open_journal


def _study(storage):
    return optuna.create_study(study_name="s", storage=storage, load_if_exists=True)


def test_trials_written_are_read_back_by_optunas_own_reader(tmp_path):
    path = tmp_path / "study.journal"
    _study(open_journal(path)).optimize(lambda t: t.suggest_float("x", 0.0, 1.0) ** 2, n_trials=5)
    theirs = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(path)))
    assert len(optuna.load_study(study_name="s", storage=theirs).get_trials()) == 5


def test_a_record_cut_short_by_a_kill_is_dropped_and_the_study_goes_on(tmp_path):
    path = tmp_path / "study.journal"
    _study(open_journal(path)).optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=3)
    whole = path.read_bytes()
    path.write_bytes(whole + b'{"op_code":4,"worker_id":"cut')  # a kill in the middle of a write
    storage = open_journal(path)
    assert path.read_bytes() == whole
    _study(storage).optimize(lambda t: t.suggest_float("x", 0.0, 1.0), n_trials=2)
    states = [t.state for t in _study(open_journal(path)).get_trials()]
    assert states == [optuna.trial.TrialState.COMPLETE] * 5
