"""The Python client of a running node, and the node started in a process of its own.

``Client`` is how a Python program talks to the node: ``Client().edit("/cellworld/spawn",
box=[...], element="sand")`` calls a service and returns its result; ``collect`` and
``wait_for`` read topics. The ``cellworld`` command, the benchmarks and the tests all use it.
``NodeProcess`` starts ``cellworld_node`` with given parameters and waits until it is ready.

The client spins one executor in a background thread with ``spin_once(timeout_sec=0.05)``, and
a call is ``call_async`` plus a wait on its future. It never uses rclpy's
``spin_until_future_complete`` with a timeout: in rclpy 7.1.6 that gets slower with every call
on the same executor (4.0 ms a call at first, 17 ms after 300 spawn calls to a paused node,
against a steady 1.5 ms for this loop).

Nothing under ``core/``, ``render/`` or ``ros/`` imports this module: it is a client of the
node, not part of it.
"""

from __future__ import annotations

import os
import shutil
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
from rclpy.signals import SignalHandlerOptions

from .ros.middleware import node_profile_for_this_process
from .ros.paths import share_dir

ROOT = share_dir()  # the checkout (or share/cellworld_ros of an install): config/ is there


def _node_command() -> list[str]:
    """The node as a user starts it: the console script beside this Python (a venv, a prefix
    install), else the one on PATH, else the module of the cellworld_ros imported here."""
    beside = Path(sys.executable).parent / "cellworld_node"
    if beside.is_file():
        return [str(beside)]
    on_path = shutil.which("cellworld_node")
    return [on_path] if on_path else [sys.executable, "-m", "cellworld_ros.ros.start"]


NODE_COMMAND = _node_command()
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class NodeProcess:
    """``cellworld_node`` with the given parameters, in its own process.

    The live view is off (``live_view_port: 0``) unless ``params`` ask for a port (see
    :func:`free_port`): tests and benchmarks run nodes in parallel. The node is ready when it
    serves its world and, unless ``wait_for_kernel`` is false, its step kernel is in (on a
    first start with an empty numba cache, compiling it takes a couple of minutes)."""

    def __init__(self, params: dict | None = None, params_file: Path | None = None,
                 ready_timeout: float = 300.0, command: list[str] | None = None, env=None,
                 cwd: Path | None = None, wait_for_kernel: bool = True):
        self._ready_marks = ("ready in", "step kernel loaded") if wait_for_kernel else (
            "ready in",)
        args = list(command or NODE_COMMAND) + ["--ros-args"]
        if params_file:
            args += ["--params-file", str(params_file)]
        for key, value in {"live_view_port": 0, **(params or {})}.items():
            args += ["-p", f"{key}:={ros_literal(value)}"]
        self.log_path = Path(os.environ.get("TMPDIR", "/tmp")) / f"cellworld-node-{os.getpid()}-{time.time_ns()}.log"
        self._log = open(self.log_path, "w+")  # noqa: SIM115
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=env or os.environ.copy(), cwd=cwd)
        try:
            self._wait_ready(ready_timeout)
        except BaseException:
            self.stop()  # a node that never got ready must not outlive its test
            raise

    def _wait_ready(self, timeout: float) -> None:
        deadline = time.time() + timeout
        while time.time() < deadline:
            output = self.output()
            if all(mark in output for mark in self._ready_marks):
                return
            if self.proc.poll() is not None:
                msg = f"node exited with {self.proc.returncode}:\n{self.output()}"
                raise RuntimeError(msg)
            time.sleep(0.05)
        self.proc.kill()  # a node that never got ready must not outlive the test
        self.proc.wait()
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


def free_port() -> int:
    """A TCP port free on this machine now (for a node's live view)."""
    import socket
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _brief(msg) -> str:
    """A short description of a message, for timeout errors."""
    for field in ("node", "data", "header"):
        if hasattr(msg, field):
            return f"{type(msg).__name__}({field}={str(getattr(msg, field))[:40]})"
    return type(msg).__name__


def ros_literal(value, separator: str = ",") -> str:
    """A parameter value as ROS writes it on a command line (``true``, ``[1,2]``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + separator.join(ros_literal(v, separator) for v in value) + "]"
    return str(value)


class Client:
    """A client node spun in a background thread."""

    def __init__(self, name: str = "cellworld_test_client", signal_handlers: bool = True):
        self.context = rclpy.Context()
        # without rclpy's handlers, Ctrl-C is Python's KeyboardInterrupt and SIGTERM the caller's
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.ALL
                   if signal_handlers else SignalHandlerOptions.NO)
        with node_profile_for_this_process():  # the node's transports: found at once
            self.node = rclpy.create_node(name, context=self.context,
                                          start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self._clients: dict = {}
        self._subscriptions: dict = {}

    def _spin(self):
        while not self._stop and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def stop_spinning(self):
        """No more callbacks after this returns (what they wrote can be finished)."""
        self._stop = True
        self._thread.join(5)

    def close(self):
        self.stop_spinning()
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
        subscription = self.node.create_subscription(msg_type, topic, received.append, qos,
                                                     raw=raw)
        self._subscriptions[id(received)] = subscription
        return received

    def publisher(self, topic: str, msg_type, qos=10, timeout: float = 10.0,
                  subscribers: int = 1):
        """A publisher on ``topic`` once ``subscribers`` subscriptions have matched it (a
        message published before that is lost); TimeoutError after ``timeout`` s."""
        publisher = self.node.create_publisher(msg_type, topic, qos)
        deadline = time.time() + timeout
        while publisher.get_subscription_count() < subscribers:
            if time.time() > deadline:
                msg = (f"{topic}: {publisher.get_subscription_count()} of {subscribers} "
                       f"subscribers matched in {timeout} s")
                raise TimeoutError(msg)
            time.sleep(0.02)
        return publisher

    def stop_collecting(self, received: list) -> None:
        """Unsubscribe what ``collect`` returned ``received`` for."""
        self.node.destroy_subscription(self._subscriptions.pop(id(received)))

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

    def next_message(self, received: list, timeout: float = 20.0):
        """The next message to arrive in ``received`` (a :meth:`collect` list) from now."""
        seen = len(received)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if len(received) > seen:
                return received[seen]
            time.sleep(0.005)
        msg = f"no new message in {timeout} s"
        raise TimeoutError(msg)

    def step_rate(self, diagnostics: list, window_s: float) -> float:
        """The node's steps per second over about ``window_s``: the steps that two
        ``/diagnostics`` messages (a :meth:`collect` list) report, over the time between their
        arrivals. (The node's own ``step_rate_hz`` covers its last 50 steps, a few tens of
        milliseconds.)"""
        def next_step() -> tuple[int, float]:
            msg = self.next_message(diagnostics, timeout=30)
            arrived = time.perf_counter()
            return int({kv.key: kv.value for kv in msg.status[0].values}["step"]), arrived
        first, start = next_step()
        time.sleep(max(window_s - 0.5, 0.0))  # the next message comes within a second
        last, end = next_step()
        return (last - first) / (end - start)

    # -- services ----------------------------------------------------------------------------
    def call(self, name: str, srv_type, request=None, timeout: float = 30.0):
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        # (again after a node restart: a request sent before discovery is lost)
        if not self._wait_for_service(client, timeout):
            msg = f"service {name} not available"
            raise TimeoutError(msg)
        done = threading.Event()
        future = client.call_async(request if request is not None else srv_type.Request())
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            msg = f"no reply from {name} in {timeout} s"
            raise TimeoutError(msg)
        return future.result()

    def _wait_for_service(self, client, timeout: float) -> bool:
        """Whether ``client``'s service is there within ``timeout`` s. rclpy's own
        wait_for_service looks every 0.25 s; each first call of a process waits for discovery,
        so this looks every 10 ms."""
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() >= deadline or not self.context.ok():
                return False
            time.sleep(0.01)
        return True

    def edit(self, service: str, **params):
        """Call a SetParametersAtomically service with ``params``; the SetParametersResult."""
        request = SetParametersAtomically.Request(parameters=parameter_messages(params))
        return self.call(service, SetParametersAtomically, request).result

    def edit_raw(self, service: str, parameters: list[ParameterMsg]):
        request = SetParametersAtomically.Request(parameters=parameters)
        return self.call(service, SetParametersAtomically, request).result


def parameter_messages(params: dict) -> list[ParameterMsg]:
    """``{name: value}`` as typed Parameter messages (a list mixing ints and floats becomes all
    floats: rclpy refuses mixed lists)."""
    def typed(v):
        if isinstance(v, list) and any(isinstance(x, float) for x in v):
            return [float(x) for x in v]
        return v
    return [Parameter(k, value=typed(v)).to_parameter_msg() for k, v in params.items()]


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
