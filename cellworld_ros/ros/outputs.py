"""The node's publishers, by topic, with their publish counts and listeners.

Every message the node sends goes through :meth:`Outputs.publish`, so that ``/diagnostics`` can
say how many each topic has published (a recorder counts its drops against them) and a mirror
such as the live view can see each message once, without each publisher knowing of it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node

from . import serialized

#: ``listener(topic, msg_type, message)``: ``message`` is a message or a serialized one.
Listener = Callable[[str, type, object], None]
#: ``audience(topic)``: how many subscribers a mirror has for ``topic`` (outside ROS).
Audience = Callable[[str], int]
#: ``removed(topic)``: the node no longer publishes ``topic`` (an agent's, once it is removed).
Removed = Callable[[str], None]


class Outputs:
    def __init__(self, node: Node) -> None:
        self._node = node
        self._publishers: dict[str, object] = {}
        self._types: dict[str, type] = {}
        self._counts: dict[str, int] = {}
        self._listeners: list[Listener] = []
        self._audiences: list[Audience] = []
        self._removals: list[Removed] = []
        self._lock = threading.Lock()  # views publish from their own thread

    def add(self, key: str, msg_type: type, topic: str, qos, **kwargs):
        """Create the publisher ``key`` (``kwargs`` go to ``create_publisher``).

        Without QoS-event handlers, unless its QoS may be overridden (the cameras'): rclpy's
        defaults (a warning on an incompatible subscriber) are two waitables per publisher,
        which the executor adds to its wait set on every wake, before each request is served.
        A subscriber with incompatible QoS still hears of it from its own side (rclpy, rclcpp
        and RViz warn there).
        """
        if "qos_overriding_options" not in kwargs:  # a user may set its QoS: keep the warning
            kwargs.setdefault("event_callbacks",
                              PublisherEventCallbacks(use_default_callbacks=False))
        publisher = self._node.create_publisher(msg_type, topic, qos, **kwargs)
        self._publishers[key] = publisher
        self._types[key] = msg_type
        self._counts[publisher.topic_name] = 0
        return publisher

    def remove(self, key: str) -> None:
        """Destroy the publisher ``key``; the listeners' ``removed`` hear of its topic."""
        publisher = self._publishers.pop(key, None)
        if publisher is not None:
            self._types.pop(key)
            topic = publisher.topic_name
            self._node.destroy_publisher(publisher)
            for removed in self._removals:
                removed(topic)

    def publisher(self, key: str):
        return self._publishers[key]

    def add_listener(self, listener: Listener, audience: Audience | None = None,
                     removed: Removed | None = None) -> None:
        """``listener`` sees every message; ``audience`` says whom it has for a topic, so that
        what is built only while watched (camera images) is built for them too; ``removed``
        hears of every topic whose publisher is removed."""
        self._listeners.append(listener)
        if audience is not None:
            self._audiences.append(audience)
        if removed is not None:
            self._removals.append(removed)

    def publish(self, key: str, message) -> None:
        """Publish a message, or a serialized one (bytes or a uint8 buffer), on ``key``."""
        publisher = self._publishers[key]
        serialized.publish(publisher, message)
        with self._lock:
            self._counts[publisher.topic_name] += 1
        for listener in self._listeners:
            listener(publisher.topic_name, self._types[key], message)

    def counts(self) -> dict[str, int]:
        """Messages published so far, by full topic name."""
        with self._lock:
            return dict(self._counts)

    def subscribers(self, key: str) -> int:
        """ROS subscribers of ``key``, and those of the mirrors."""
        publisher = self._publishers[key]
        return publisher.get_subscription_count() + sum(
            audience(publisher.topic_name) for audience in self._audiences)
