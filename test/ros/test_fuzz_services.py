"""Hundreds of malformed or random requests: the node stays up, keeps stepping, and every
rejected request leaves the world exactly as it was."""

import math
import random

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterValue
from std_srvs.srv import SetBool, Trigger

from cellworld_ros.client import NodeProcess, reason_value

SERVICES = ["spawn", "remove", "step_simulation", "save_world", "load_world"]
NAMES = ["box", "sphere", "cells", "points", "element", "mode", "steps", "name", "", "bogus",
         "box ", "ELEMENT", "x" * 300]
STRINGS = ["sand", "water", "steam", "vacuum", "fill", "replace", "", "../up", "/abs", "a/b",
           "..", "\x00", "ünïcode", "x" * 5000, "probe", "flat", "stone"]
NUMBERS = [0.0, -1.0, 0.5, 1.0, 3.2, 6.3, 1e308, -1e308, math.nan, math.inf, -math.inf, 1e-300]


def random_value(rng: random.Random) -> ParameterValue:
    t = rng.choice(list(range(10)))
    v = ParameterValue(type=t)
    n = rng.choice([0, 1, 2, 3, 4, 5, 6, 7, 9, 30])
    v.bool_value = rng.random() < 0.5
    v.integer_value = rng.choice([0, 1, -1, 5, 1000, 2**62, -(2**62), 123456789])
    v.double_value = rng.choice(NUMBERS)
    v.string_value = rng.choice(STRINGS)
    v.byte_array_value = [bytes([rng.randrange(256)]) for _ in range(n)]
    v.bool_array_value = [rng.random() < 0.5 for _ in range(n)]
    v.integer_array_value = [rng.choice([0, 5, 31, 63, 64, -1, 2**40, -(2**62)]) for _ in range(n)]
    v.double_array_value = [rng.choice(NUMBERS) for _ in range(n)]
    v.string_array_value = [rng.choice(STRINGS) for _ in range(min(n, 3))]
    return v


def random_request(rng: random.Random) -> list[Parameter]:
    return [Parameter(name=rng.choice(NAMES), value=random_value(rng))
            for _ in range(rng.choice([0, 1, 1, 2, 2, 3, 4]))]


def probe_hash(client) -> str:
    return reason_value(client.edit("/cellworld/save_world", name="probe").reason, "state_hash")


def test_fuzzed_requests_never_corrupt_or_stall_the_world(client, tmp_path):
    rng = random.Random(2024)
    with NodeProcess({"scene": "sand_stream", "start_paused": True, "worlds_dir": str(tmp_path),
                      "max_edit_cells": 20000, "step_rate_hz": 100.0}) as node:
        client.edit("/cellworld/save_world", name="flat")
        expected = probe_hash(client)
        rejected = 0
        for i in range(600):
            service = SERVICES[i % len(SERVICES)]
            reply = client.edit_raw(f"/cellworld/{service}", random_request(rng))
            if reply.successful:
                expected = reason_value(reply.reason, "state_hash")
            else:
                rejected += 1
                assert reply.reason, "a refusal always says why"
                assert probe_hash(client) == expected, (service, reply.reason)
            if i % 100 == 0:
                assert client.call("/cellworld/list_worlds", Trigger).success
        assert rejected > 400
        # and while it steps, more of the same: it keeps stepping and stays balanced
        diag = client.collect("/diagnostics", DiagnosticArray, qos=10)
        assert client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False)).success
        first = client.wait_for(diag)
        for i in range(300):
            client.edit_raw(f"/cellworld/{SERVICES[i % len(SERVICES)]}", random_request(rng))
            if i % 50 == 0:
                client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=False))
        values = lambda d: {kv.key: kv.value for kv in d.status[0].values}  # noqa: E731
        last = client.wait_for(diag, where=lambda d: int(values(d)["step"]) > int(values(first)["step"]) + 20)
        assert values(last)["ledger_balanced"] == "True"
        assert node.proc.poll() is None, node.output()
    assert "Traceback" not in node.output()
    assert " failed: " not in node.output(), "no request reached an internal error"
