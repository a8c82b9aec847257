"""bench/mutations.py's table stays current: every mutation still finds the text it edits.

Nine had rotted unseen (their code moved to other modules during issue 21), so a round stopped at the
first of them; this catches the next move at once, without running the mutations' tests."""

import importlib.util
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _mutations():
    spec = importlib.util.spec_from_file_location("bench_mutations", ROOT / "bench" / "mutations.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses looks its module up there
    spec.loader.exec_module(module)
    return module


def test_every_mutation_finds_the_text_it_edits():
    assert _mutations().stale(ROOT) == []


def test_a_mutation_whose_text_moved_is_reported(tmp_path):
    mutations = _mutations()
    first = mutations.MUTATIONS[0]
    path = first.edits[0][0]
    (tmp_path / path).parent.mkdir(parents=True)
    (tmp_path / path).write_text("the text moved elsewhere\n")
    assert f"{first.id}: {path}" in mutations.stale(tmp_path)
