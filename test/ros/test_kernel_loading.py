"""A first start compiles the step kernel (tens of seconds): the node serves its world and
answers services meanwhile, and steps once the kernel is in. The compile is made as slow as
the test wants by test/ros/slow_kernel_node.py."""

import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import PointCloud2

from cellworld_ros.client import NodeProcess

SLOW = Path(__file__).with_name("slow_kernel_node.py")
PARAMS = {"scene": "sand_stream", "world_size": [16, 16, 16], "step_rate_hz": 100.0}


def slow_kernel(release: str) -> NodeProcess:
    return NodeProcess(PARAMS, command=[sys.executable, str(SLOW), release],
                       wait_for_kernel=False)


def _values(msg) -> dict:
    return {kv.key: kv.value for kv in msg.status[0].values} | {"level": msg.status[0].level}


def test_the_world_is_served_before_the_kernel_is_in_and_steps_after(client, tmp_path):
    release = tmp_path / "release"
    diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
    clouds = client.collect("/cellworld/points", PointCloud2)
    with slow_kernel(str(release)) as node:
        client.wait_for(clouds, timeout=20)  # the world, while the kernel is not in
        reply = client.edit("/cellworld/spawn", element="sand", cells=[1, 1, 14])
        assert reply.successful, reply.reason
        first = _values(client.wait_for(diagnostics, count=len(diagnostics) + 2, timeout=20)[-1])
        time.sleep(1.0)
        later = _values(client.wait_for(diagnostics, count=len(diagnostics) + 1, timeout=20)[-1])
        assert first["step"] == later["step"] == "0"  # no step without the kernel
        assert "step kernel loaded" not in node.output()
        release.touch()
        deadline = time.time() + 300  # the compile itself, cold after any edit of the sources
        while "step kernel loaded" not in node.output() and time.time() < deadline:
            time.sleep(0.05)
        deadline = time.time() + 20
        while time.time() < deadline:
            stepped = _values(client.wait_for(diagnostics, count=len(diagnostics) + 1)[-1])
            if int(stepped["step"]) > 10:
                break
        assert int(stepped["step"]) > 10 and stepped["level"] == DiagnosticStatus.OK
        assert "step kernel loaded" in node.output()


def test_a_kernel_that_cannot_load_is_a_stepping_fault(client):
    diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
    with slow_kernel("fail") as node:
        msg = client.wait_for(diagnostics, timeout=20,
                              where=lambda m: "fault" in _values(m))
        values = _values(msg)
        assert values["level"] == DiagnosticStatus.ERROR and values["paused"] == "True"
        assert "injected kernel load failure" in values["fault"]
        assert node.output().count("fault in stepping") == 1
