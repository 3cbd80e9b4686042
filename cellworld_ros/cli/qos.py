"""A subscription's QoS chosen from the publishers' offers, as rosbag2's recorder chooses it.

Reliable unless a publisher is best effort; transient local only when every publisher is (so
that latched messages published before the recorder started are captured). DDS discovery does
not report a publisher's depth, so the offered depth is the one the node's contract documents
(``msg_conventions/contract.yaml``: 1000 for ``~/edits``), else ``UNDOCUMENTED_DEPTH``. The
subscription keeps at least ``MIN_QUEUE`` messages: a depth-1 queue drops a message whenever two
arrive while the recorder writes a large one; it keeps the publisher's depth where that is more,
so that all 1000 latched edits arrive (not rosbag2's default 10).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..ros.paths import share_dir

#: Offered depth assumed for a topic the contract does not list.
UNDOCUMENTED_DEPTH = 10
#: The least depth of a recorder's subscription: a burst while a large message is written fits.
MIN_QUEUE = 100
CONTRACT_NODE = "/cellworld"


@dataclass(frozen=True)
class TopicQos:
    reliable: bool
    transient_local: bool
    depth: int  # the publisher's (offered) depth

    def profile(self) -> QoSProfile:
        """The recorder's subscription."""
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=max(self.depth, MIN_QUEUE),
            reliability=ReliabilityPolicy.RELIABLE if self.reliable else
            ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if self.transient_local else
            DurabilityPolicy.VOLATILE)


@cache
def _documented() -> dict[str, int]:
    contract = yaml.safe_load((share_dir() / "msg_conventions" / "contract.yaml").read_text())
    return {entry["name"]: int(entry["depth"]) for entry in contract.get("publishes", [])
            if "depth" in entry}


def documented_depth(topic: str, node_name: str) -> int | None:
    """The depth the contract gives ``topic`` (the node's private names under ``node_name``)."""
    if topic.startswith(node_name + "/"):
        topic = CONTRACT_NODE + topic[len(node_name):]
    return _documented().get(topic)


def from_offers(offers: list[QoSProfile], depth: int) -> TopicQos:
    """The subscription QoS for publishers offering ``offers`` (at least one)."""
    reliable = all(o.reliability != ReliabilityPolicy.BEST_EFFORT for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return TopicQos(reliable, latched, depth)
