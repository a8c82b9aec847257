"""The docs' checks: every figure, table and code block of README.md and docs/*.md re-derived by running the
command that the page names beside it (CI's last step, ``python -m pytest -q -n auto docs/checks``).

They are not README's test command: they re-run the trainings, studies and scans whose tables the pages show
(about 40 minutes of CPU), which a change's tests need not wait for. tests/ holds the behaviour.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

# the files of the minute-long runs (the doc-figure scans, studies and trainings), before the others
_LONGEST_FIRST = ("test_doc_figures.py", "test_docs_examples.py")


def pytest_collection_modifyitems(config, items):
    """The slow ones first (a stable sort: each file's order kept), so that pytest-xdist starts the minute-long
    runs on every core at once instead of leaving one of them last on one core."""
    items.sort(key=lambda item: (item.get_closest_marker("slow") is None, item.path.name not in _LONGEST_FIRST))
