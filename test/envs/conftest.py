"""The learning environments' tests step small worlds: one numba thread is faster there."""

from __future__ import annotations

import pytest

from cellworld_ros.core import set_threads
from cellworld_ros.core.jit import threads


@pytest.fixture(autouse=True)
def one_thread():
    """Waking a second thread costs more than a 32 x 32 x 16 world's whole step or ledger
    count (the envs' own steps and renders already run on one)."""
    before = threads()
    set_threads(1)
    yield
    set_threads(before)
