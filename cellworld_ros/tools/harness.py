"""The node in its own process, and a client node in this one: for tests and benchmarks.

The client spins a persistent executor in a background thread (``call_async`` plus a wait, never
``spin_until_future_complete``, whose cost grows with every call).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

ROOT = Path(__file__).resolve().parents[2]  # the checkout (tests and benchmarks run there)
NODE = Path(sys.executable).parent / "cellworld_node"
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class NodeProcess:
    """``cellworld_node`` with the given parameters, in its own process."""

    def __init__(self, params: dict | None = None, params_file: Path | None = None,
                 ready_timeout: float = 120.0, command: list[str] | None = None, env=None):
        args = list(command or [str(NODE)]) + ["--ros-args"]
        if params_file:
            args += ["--params-file", str(params_file)]
        for key, value in (params or {}).items():
            args += ["-p", f"{key}:={_ros_literal(value)}"]
        self.log_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"cellworld-node-{os.getpid()}-{time.time_ns()}.log"
        self._log = open(self.log_path, "w+")  # noqa: SIM115
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env or os.environ.copy())
        try:
            self._wait_ready(ready_timeout)
        except BaseException:
            self.stop()  # a node that never got ready must not outlive its test
            raise

    def _wait_ready(self, timeout: float) -> None:
        deadline = time.time() + timeout
        while time.time() < deadline:
            if "ready in" in self.output():
                return
            if self.proc.poll() is not None:
                msg = f"node exited with {self.proc.returncode}:\n{self.output()}"
                raise RuntimeError(msg)
            time.sleep(0.05)
        msg = f"node not ready after {timeout} s:\n{self.output()}"
        raise RuntimeError(msg)

    def output(self) -> str:
        return self.log_path.read_text()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def _brief(msg) -> str:
    """A short description of a message, for timeout errors."""
    for field in ("node", "data", "header"):
        if hasattr(msg, field):
            return f"{type(msg).__name__}({field}={str(getattr(msg, field))[:40]})"
    return type(msg).__name__


def _ros_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_ros_literal(v) for v in value) + "]"
    return str(value)


class Client:
    """A client node spun in a background thread."""

    def __init__(self, name: str = "cellworld_test_client"):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self._clients: dict = {}

    def _spin(self):
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self._stop = True
        self._thread.join(5)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- topics ------------------------------------------------------------------------------
    def collect(self, topic: str, msg_type, qos=LATCHED, raw: bool = False) -> list:
        """Subscribe now; the returned list fills as messages arrive."""
        received: list = []
        self.node.create_subscription(msg_type, topic, received.append, qos, raw=raw)
        return received

    def wait_for(self, received: list, count: int = 1, timeout: float = 20.0,
                 where=lambda m: True):
        """The first ``count`` received messages satisfying ``where``."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            hits = [m for m in list(received) if where(m)]
            if len(hits) >= count:
                return hits[:count] if count > 1 else hits[0]
            time.sleep(0.02)
        got = [m for m in received if where(m)]
        msg = f"got {len(got)} of {count} messages in {timeout} s: {[_brief(m) for m in got][:20]}"
        raise TimeoutError(msg)

    # -- services ----------------------------------------------------------------------------
    def call(self, name: str, srv_type, request=None, timeout: float = 30.0):
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        # (again after a node restart: a request sent before discovery is lost)
        if not client.service_is_ready() and not client.wait_for_service(timeout_sec=timeout):
            msg = f"service {name} not available"
            raise TimeoutError(msg)
        done = threading.Event()
        future = client.call_async(request if request is not None else srv_type.Request())
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            msg = f"no reply from {name} in {timeout} s"
            raise TimeoutError(msg)
        return future.result()

    def edit(self, service: str, **params):
        """Call a SetParametersAtomically service with ``params``; the SetParametersResult."""
        def typed(v):  # rclpy refuses a list mixing ints and floats: make it all floats
            if isinstance(v, list) and any(isinstance(x, float) for x in v):
                return [float(x) for x in v]
            return v
        request = SetParametersAtomically.Request(parameters=[
            Parameter(k, value=typed(v)).to_parameter_msg() for k, v in params.items()])
        return self.call(service, SetParametersAtomically, request).result

    def edit_raw(self, service: str, parameters: list[ParameterMsg]):
        request = SetParametersAtomically.Request(parameters=parameters)
        return self.call(service, SetParametersAtomically, request).result


def reason_counts(reason: str) -> tuple[int, int, int]:
    """(changed, skipped, clipped) from a success reason."""
    head = dict(part.split("=") for part in reason.split()[:3])
    return int(head["changed"]), int(head["skipped"]), int(head["clipped"])


def reason_value(reason: str, key: str) -> str:
    for part in reason.split():
        if part.startswith(key + "="):
            return part.split("=", 1)[1]
    msg = f"{key} not in {reason!r}"
    raise KeyError(msg)
