"""The studies' tests (``studies/<name>/run.py`` and ``studies/shared/``): marked ``study``."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items):
    for item in items:
        if "tests/studies/" in item.nodeid:
            item.add_marker(pytest.mark.study)
