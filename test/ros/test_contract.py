"""The live node's graph, as another process sees it, is msg_conventions/contract.yaml."""

import importlib.util
import time

import yaml
from rclpy._rclpy_pybind11 import NodeNameNonExistentError
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from cellworld_ros.client import ROOT, NodeProcess

CONTRACT = yaml.safe_load((ROOT / "msg_conventions" / "contract.yaml").read_text())
RELIABILITY = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort"}
DURABILITY = {DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
              DurabilityPolicy.VOLATILE: "volatile"}
#: What the node publishes here: the contract's topics, and those of its optional ones whose
#: module can be imported in this environment.
PUBLISHES = CONTRACT["publishes"] + [
    t for t in CONTRACT["publishes_where_importable"] if importlib.util.find_spec(t["module"])]


def test_node_graph_matches_the_contract(client):
    # with one agent (scout), whose topics and services the contract names
    with NodeProcess({"scene": "sand_stream", "agents": ["scout"],
                      "agents.scout.position": [0.525, 0.525, 0.05]}):
        node = client.node
        expected_topics = {(t["name"], t["type"]) for t in
                           PUBLISHES + CONTRACT["standard_publishes"]}
        expected_services = {(s["name"], s["type"]) for s in
                             CONTRACT["services"] + CONTRACT["standard_services"]}
        deadline = time.time() + 15
        topics = services = set()
        while time.time() < deadline:
            try:
                topics = {(n, t) for n, types in node.get_publisher_names_and_types_by_node(
                    "cellworld", "/") for t in types}
                services = {(n, t) for n, types in node.get_service_names_and_types_by_node(
                    "cellworld", "/") for t in types}
            except NodeNameNonExistentError:  # not discovered yet
                pass
            if topics == expected_topics and services == expected_services:
                break
            time.sleep(0.2)
        assert topics == expected_topics
        assert services == expected_services
        subscriptions = {(n, t) for n, types in node.get_subscriber_names_and_types_by_node(
            "cellworld", "/") for t in types}
        expected_subscriptions = {(s["name"], s["type"]) for s in CONTRACT.get("subscribes", [])}
        assert expected_subscriptions <= subscriptions
        for topic in PUBLISHES:
            infos = [i for i in node.get_publishers_info_by_topic(topic["name"])
                     if i.node_name == "cellworld"]
            assert len(infos) == 1, topic["name"]
            qos = infos[0].qos_profile
            assert RELIABILITY[qos.reliability] == topic["reliability"], topic["name"]
            assert DURABILITY[qos.durability] == topic["durability"], topic["name"]


def test_every_contract_entry_is_documented():
    pages = "".join(p.read_text() for p in (ROOT / "msg_conventions").glob("*.md"))
    for entry in (CONTRACT["publishes"] + CONTRACT["publishes_where_importable"]
                  + CONTRACT["services"] + CONTRACT.get("subscribes", [])):
        short = entry["name"].replace("/cellworld/", "~/")
        assert short in pages or entry["name"] in pages, f"{entry['name']} is not documented"
