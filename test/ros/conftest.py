import pytest

from cellworld_ros.tools.harness import Client


@pytest.fixture
def client():
    with Client() as c:
        yield c
