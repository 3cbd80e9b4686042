"""The step timer asks whether a request waits at one of the node's services before it steps
(so that a request is answered after the step in progress, not after the one after it)."""

import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from cellworld_ros.ros.waiting_requests import WaitingRequests


@pytest.fixture
def nodes():
    context = rclpy.Context()
    rclpy.init(context=context)
    server = rclpy.create_node("waiting_requests_server", context=context)
    caller = rclpy.create_node("waiting_requests_caller", context=context)
    yield server, caller
    server.destroy_node()
    caller.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_request_waits_until_the_executor_takes_it_and_is_not_taken_by_asking(nodes):
    server, caller = nodes
    served = []
    server.create_service(Trigger, "probe", lambda request, response: served.append(1) or response)
    waiting = WaitingRequests(server)
    assert not waiting.any()
    client = caller.create_client(Trigger, "probe")
    assert client.wait_for_service(timeout_sec=10)
    client.call_async(Trigger.Request())
    deadline = time.time() + 10
    while not waiting.any() and time.time() < deadline:
        time.sleep(0.001)
    assert waiting.any()
    assert waiting.any()  # asking twice takes nothing
    executor = SingleThreadedExecutor(context=server.context)
    executor.add_node(server)
    executor.spin_once(timeout_sec=5)
    assert served == [1]  # the executor still found the request
    assert not waiting.any()
    executor.shutdown()
