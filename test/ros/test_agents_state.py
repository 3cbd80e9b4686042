"""``~/agents/<n>/state`` is built with libyaml's emitter where PyYAML has it (it goes out
every step an agent moves or turns): its text must stay exactly what ``yaml.safe_dump`` gives,
field order as msg_conventions/agents.md lists it, for every kind of value a state holds."""

import math

import pytest
import yaml

from cellworld_ros.core import AgentState
from cellworld_ros.core.agents import ToolResult
from cellworld_ros.ros.agents import base_position, state_document

STATES = [
    AgentState(name="scout", cells=((60, 64, 40), (60, 64, 41)), size=(1, 1, 2),
               yaw=math.pi / 4, yaw_fixed=8192, front=(1, 1), carried={}, capacity=1000,
               blocked=None, moved=(0, 0, 0), command=(0.0, 0.0, 0.05, False),
               command_fixed=(0, 0, 521, False), last_tool=None, supported=True),
    AgentState(name="a_7", cells=((0, 0, 0), (1, 1, 2)), size=(2, 2, 3), yaw=-3.0e-05,
               yaw_fixed=-1, front=(0, -1), carried={"sand": 3, "water": 12}, capacity=64,
               blocked={"element": "stone", "cell": [3, 0, 0]}, moved=(-1, 0, 1),
               command=(0.125, -0.5, -1e-07, True), command_fixed=(8192, -32768, -1, True),
               last_tool=ToolResult(dug=3, carried=15, per_element={"sand": 3}),
               supported=False),
]


@pytest.mark.parametrize("state", STATES, ids=[s.name for s in STATES])
def test_the_state_text_is_safe_dumps(state):
    origin, voxel = (-1.5, 2.0, 0.0), 0.1
    text = state_document(state, origin, voxel, 123456)
    expected = yaml.safe_dump(
        {"step": 123456, **state.as_dict(),
         "base_link": [round(v, 9) for v in base_position(state, origin, voxel)]},
        sort_keys=False)
    assert text == expected
    assert list(yaml.safe_load(text))[:3] == ["step", "name", "cells"]
