import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from harness import Client  # noqa: E402


@pytest.fixture
def client():
    with Client() as c:
        yield c
