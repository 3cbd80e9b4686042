import pytest

from cellworld_ros.client import Client


@pytest.fixture
def client():
    with Client() as c:
        yield c
