"""Talking to a running node: its services, parameters and topics, within a timeout.

Every command that needs the node takes ``--node`` (the node's full name, for a renamed or
namespaced node) and ``--timeout``. When nothing answers in time the command says so, naming the
ROS domain and discovery range it looked in, and exits 1 instead of hanging.
"""

from __future__ import annotations

import argparse
import os
import time

import rclpy
from rclpy.qos import QoSProfile

from ..client import LATCHED, Client, parameter_messages
from .errors import CliError, refused

DEFAULT_NODE = "/cellworld"
DEFAULT_TIMEOUT_S = 5.0


def node_options() -> argparse.ArgumentParser:
    """The ``--node`` and ``--timeout`` options, as a parent parser for every node command."""
    parent = argparse.ArgumentParser(add_help=False)
    group = parent.add_argument_group("node")
    group.add_argument("--node", default=DEFAULT_NODE, metavar="NAME",
                       help=f"the node's full name (default {DEFAULT_NODE})")
    group.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                       help=f"seconds to wait for the node (default {DEFAULT_TIMEOUT_S:g})")
    return parent


def full_name(node: str) -> str:
    """``cellworld`` or ``/ns/cellworld`` as an absolute name without a trailing slash."""
    name = "/" + node.strip().strip("/")
    if name == "/":
        raise CliError("--node needs a node name, such as /cellworld", code=2)
    return name


def where_looked() -> str:
    """The ROS domain and discovery range this process searches, as a user would set them."""
    domain = os.environ.get("ROS_DOMAIN_ID") or "0 (unset)"
    reach = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "SUBNET (unset)"
    return f"ROS_DOMAIN_ID={domain}, ROS_AUTOMATIC_DISCOVERY_RANGE={reach}"


class NodeClient:
    """A client node of this process, spun in the background, aimed at one cellworld node."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.node_name = full_name(args.node)
        self.timeout = float(args.timeout)
        if not self.timeout > 0:
            raise CliError(f"--timeout must be a positive number of seconds, got {args.timeout}",
                           code=2)
        self.client = Client(f"cellworld_cli_{os.getpid()}", signal_handlers=False)
        self.ros = self.client.node

    def close(self) -> None:
        self.client.close()

    def __enter__(self) -> NodeClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def name(self, relative: str) -> str:
        """A private name of the node (``spawn`` -> ``/cellworld/spawn``)."""
        return f"{self.node_name}/{relative}"

    # -- reaching the node -------------------------------------------------------------------
    def _node_seen(self) -> bool:
        names = {f"{ns.rstrip('/')}/{n}" for n, ns in self.ros.get_node_names_and_namespaces()}
        return self.node_name in names

    def unreachable(self, what: str) -> CliError:
        """The error for ``what`` (a service or topic) not answering within the timeout."""
        if self._node_seen():
            return CliError(f"node {self.node_name} is running but {what} did not answer in "
                            f"{self.timeout:g} s")
        return CliError(f"no node {self.node_name} in reach after {self.timeout:g} s "
                        f"(looked in {where_looked()}); start it in this domain, or name it "
                        f"with --node")

    def call(self, relative: str, srv_type, request=None):
        """Call one of the node's services; its response."""
        try:
            return self.client.call(self.name(relative), srv_type, request, timeout=self.timeout)
        except TimeoutError:
            raise self.unreachable(f"service {self.name(relative)}") from None

    def edit(self, relative: str, **params) -> str:
        """Call a SetParametersAtomically service; the success reason, or CliError with the
        node's reason."""
        from rcl_interfaces.srv import SetParametersAtomically
        request = SetParametersAtomically.Request(parameters=parameter_messages(params))
        result = self.call(relative, SetParametersAtomically, request).result
        if not result.successful:
            raise refused(result.reason)
        return result.reason

    def trigger(self, relative: str) -> str:
        """Call a Trigger service; its message, or CliError with the node's reason."""
        from std_srvs.srv import Trigger
        response = self.call(relative, Trigger)
        if not response.success:
            raise refused(response.message)
        return response.message

    # -- topics ------------------------------------------------------------------------------
    def subscribe(self, topic: str, msg_type, qos: QoSProfile | int = LATCHED) -> list:
        """Subscribe now; the returned list fills as messages arrive."""
        return self.client.collect(topic, msg_type, qos)

    def first(self, received: list, topic: str, timeout: float | None = None):
        """The first message of ``received`` (from :meth:`subscribe`) within the timeout."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while time.monotonic() < deadline and rclpy.ok(context=self.client.context):
            if received:
                return received[0]
            time.sleep(0.01)
        raise self.unreachable(f"topic {topic}")
