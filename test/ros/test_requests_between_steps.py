"""While the node steps flat out, a request that arrives during a step is answered when that
step ends, before the next one. On either executor the node offers: the single-threaded one
runs a node's ready timers before its ready services, so the step timer lives on a node of its
own, spun after the node's services; the events executor runs callbacks in the order their
events arrived, and the request arrived before the step timer fired again."""

import statistics

import pytest

from cellworld_ros.client import NodeProcess, reason_value
from cellworld_ros.ros.parameters import EXECUTORS

# a step of 5-6 ms on one thread, several times a request's round trip (1-2 ms on two busy
# cores), so that each request arrives during one (at 128^3 a step was close to it)
PARAMS = {"scene": "island", "world_size": [192, 192, 192], "threads": 1,
          "step_rate_hz": 5000.0, "points_rate_hz": 1.0}
BOX = [5.0, 5.0, 5.0, 5.35, 5.35, 5.35]


@pytest.mark.parametrize("executor", EXECUTORS)
def test_a_request_made_during_a_step_is_answered_before_the_next_step(client, executor):
    with NodeProcess({**PARAMS, "executor": executor}):
        steps = []
        for i in range(41):
            reply = client.edit("/cellworld/spawn", box=BOX, mode="replace",
                                element="sand" if i % 2 else "water")
            assert reply.successful, reply.reason
            steps.append(int(reason_value(reply.reason, "step")))
    # each request was sent as soon as the previous reply came: one step in between, the
    # one during which it arrived (it would be two if it waited for the next step too)
    between = [b - a for a, b in zip(steps, steps[1:])]
    assert statistics.median(between) == 1, between
