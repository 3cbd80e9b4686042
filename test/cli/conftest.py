"""The module-scoped node of the ``cellworld`` tests (helpers: cli_helpers.py)."""

from __future__ import annotations

import pytest

from cli_helpers import start_node


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    worlds = tmp_path_factory.mktemp("worlds")
    with start_node(worlds) as process:
        process.worlds = worlds
        yield process
