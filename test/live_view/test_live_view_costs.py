"""What the live view costs the node: nothing while off, its backlog for a stalled client, and
nothing fatal when its port is taken."""

import json
import signal
import socket
import time

import psutil
import pytest
from std_srvs.srv import Trigger
from rosgraph_msgs.msg import Clock

from cellworld_ros.client import NodeProcess, free_port
from cellworld_ros.ros.live_view import BACKLOG


def rss_mb(pid: int) -> float:
    return psutil.Process(pid).memory_info().rss / 2**20


def listening_ports(pid: int) -> set[int]:
    return {c.laddr.port for c in psutil.Process(pid).net_connections("tcp")
            if c.status == psutil.CONN_LISTEN}


def test_port_zero_opens_no_socket_and_a_port_opens_one():
    with NodeProcess({"scene": "empty_box", "start_paused": True}) as node:  # the default: 0
        assert listening_ports(node.proc.pid) == set()
        assert "live view" not in node.output()
    port = free_port()
    with NodeProcess({"scene": "empty_box", "start_paused": True,
                      "live_view_port": port}) as node:
        assert listening_ports(node.proc.pid) == {port}
        assert f"ws://127.0.0.1:{port}" in node.output()


def test_a_port_in_use_gives_one_error_and_the_node_runs_on(client):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with NodeProcess({"scene": "empty_box", "live_view_port": port}) as node:
            clocks = client.collect("/clock", Clock)
            assert client.call("/cellworld/list_worlds", Trigger).success
            first = client.wait_for(clocks).clock.sec
            client.wait_for(clocks, where=lambda c: c.clock.sec >= first + 1)  # still stepping
            out = node.output()
    # (Fast DDS may add its own shared-memory notes about killed processes: not counted)
    errors = [line for line in out.splitlines() if "[ERROR]" in line or str(port) in line]
    assert len(errors) == 1, out
    assert str(port) in errors[0] and "live_view_port" in errors[0]
    assert "runs on without the live view" in errors[0] and "Traceback" not in out


def test_a_client_that_stops_reading_costs_at_most_its_backlog(js):
    """Clouds of the island (5.6 MB each) at 10 Hz to a client that reads nothing: the node's
    memory must not grow by more than the client's backlog of clouds."""
    port = free_port()
    with NodeProcess({"scene": "island", "step_rate_hz": 20.0, "points_rate_hz": 10.0,
                      "markers_max_voxels": 0, "live_view_port": port}) as node:
        stall = js.start("stall.js", f"ws://127.0.0.1:{port}", "/cellworld/points")
        try:
            line = stall.stdout.readline()
            assert line, stall.stderr.read()
            cloud_mb = json.loads(line)["size"] / 2**20
            time.sleep(2.0)  # the socket buffers fill
            before = rss_mb(node.proc.pid)
            peak = before
            for _ in range(40):  # 20 s: 200 clouds, 1.1 GB if they were all queued
                time.sleep(0.5)
                peak = max(peak, rss_mb(node.proc.pid))
        finally:
            stall.stdin.close()
            stall.wait(10)
    growth = peak - before
    allowed = BACKLOG * cloud_mb + 40  # the backlog, plus the node's own cloud building
    assert growth <= allowed, f"resident memory grew {growth:.0f} MB (allowed {allowed:.0f} MB)"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_node_with_clients_connected_stops_cleanly(js, sig):
    port = free_port()
    node = NodeProcess({"scene": "island", "step_rate_hz": 200.0, "points_rate_hz": 20.0,
                        "live_view_port": port})
    clients = [js.start("bench.js", f"ws://127.0.0.1:{port}", '"*"') for _ in range(2)]
    try:
        for c in clients:
            assert json.loads(c.stdout.readline())["ready"], c.stderr.read()
        time.sleep(1.0)  # clouds streaming to both
        code = node.stop(sig)
    finally:
        for c in clients:
            c.kill()
            c.wait()
    out = node.output()
    assert code == 0, out
    assert "Traceback" not in out and "[ERROR]" not in out, out
