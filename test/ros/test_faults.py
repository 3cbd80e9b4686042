"""Faults show, and stop only their part (the fault is patched in by test/ros/faulty_node.py).

A fault in stepping pauses the node with one error and /diagnostics at ERROR with a ``fault``
value; services still answer; ``set_paused false`` resumes. A fault in a view stops that view
while the world steps on; ``reset_simulation`` resumes it. A fault in a service handler refuses
the request with its reason.
"""

import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import SetBool, Trigger

from cellworld_ros.client import NodeProcess

FAULTY = Path(__file__).with_name("faulty_node.py")
PARAMS = {"scene": "sand_stream", "world_size": [16, 16, 16], "step_rate_hz": 100.0,
          "points_rate_hz": 20.0}


def faulty(part: str, **params) -> NodeProcess:
    return NodeProcess({**PARAMS, **params}, command=[sys.executable, str(FAULTY), part])


def status(client, where=lambda s: True, timeout=10.0):
    """The next /diagnostics status satisfying ``where``, with its values as a dict."""
    diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
    msg = client.wait_for(diagnostics, timeout=timeout,
                          where=lambda m: where(_values(m) | {"level": m.status[0].level}))
    return _values(msg) | {"level": msg.status[0].level}


def _values(msg) -> dict:
    return {kv.key: kv.value for kv in msg.status[0].values}


def test_a_fault_in_stepping_pauses_reports_once_and_resumes(client):
    with faulty("step") as node:
        s = status(client, where=lambda s: "fault" in s)
        assert s["level"] == DiagnosticStatus.ERROR and s["paused"] == "True"
        assert "stepping" in s["fault"] and "injected step fault" in s["fault"]
        step = int(s["step"])
        time.sleep(1.0)  # paused: the step timer no longer steps, nor logs
        assert int(status(client)["step"]) == step
        assert client.edit("/cellworld/spawn", element="sand", cells=[1, 1, 14]).successful
        resumed = client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False))
        assert resumed.success
        s = status(client, where=lambda s: int(s["step"]) > step + 10)
        assert s["level"] == DiagnosticStatus.OK and "fault" not in s and s["paused"] == "False"
        log = node.output()
    assert log.count("fault in stepping") == 1, log


def test_a_fault_in_a_view_stops_that_view_while_the_world_steps_on(client):
    with faulty("points") as node:
        s = status(client, where=lambda s: "fault" in s)
        assert s["level"] == DiagnosticStatus.ERROR and s["fault"].startswith("points:")
        clouds = client.collect("/cellworld/points", PointCloud2)
        client.wait_for(clouds)  # the latched cloud from before the fault
        clocks = client.collect("/clock", Clock, qos=10)
        first = client.wait_for(clocks).clock.sec
        time.sleep(1.5)
        assert client.wait_for(clocks, where=lambda c: c.clock.sec > first)  # still stepping
        assert len(clouds) == 1  # no cloud since the fault
        assert client.call("/cellworld/reset_simulation", Trigger).success
        client.wait_for(clouds, count=2)  # the view is back
        s = status(client, where=lambda s: "fault" not in s)
        assert s["level"] == DiagnosticStatus.OK
        log = node.output()
    assert log.count("fault in points") == 1, log


def test_a_fault_in_a_service_handler_refuses_the_request_with_its_reason(client):
    with faulty("spawn", start_paused=True):
        reply = client.edit("/cellworld/spawn", element="sand", cells=[1, 1, 1])
        assert not reply.successful
        assert "internal error in spawn" in reply.reason and "injected spawn fault" in reply.reason
        assert client.call("/cellworld/list_worlds", Trigger).success  # the node answers on


def test_clear_refuses_a_core_error_like_the_other_services(client):
    with faulty("clear", start_paused=True):
        reply = client.call("/cellworld/clear", Trigger)
        assert not reply.success and reply.message == "injected core refusal of clear"
