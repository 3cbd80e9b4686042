"""``replay --live``: a running node driven through a recorded run (pause, reset or load, the
recorded requests at their steps), its replies' hashes checked as the offline replay checks.

Refused unless the node's world has the run's size, element table, seed and scene: another
world cannot reproduce the run.
"""

from __future__ import annotations

import yaml

from ..client import reason_value
from .errors import CliError
from .node_client import NodeClient
from .runs import Edit, Run

#: What must match between the node and the run (keys of ~/world_info).
MUST_MATCH = ("world_size", "voxel_size", "origin", "seed", "elements", "reactions", "scene")


def _parameter_message(p):
    """A recorded Parameter (decoded by rosbags) as an rcl_interfaces message to send again."""
    from rcl_interfaces.msg import Parameter, ParameterValue
    v = p.value
    return Parameter(name=p.name, value=ParameterValue(
        type=int(v.type), bool_value=bool(v.bool_value), integer_value=int(v.integer_value),
        double_value=float(v.double_value), string_value=str(v.string_value),
        byte_array_value=[bytes([int(b)]) for b in v.byte_array_value],
        bool_array_value=[bool(b) for b in v.bool_array_value],
        integer_array_value=[int(i) for i in v.integer_array_value],
        double_array_value=[float(d) for d in v.double_array_value],
        string_array_value=[str(s) for s in v.string_array_value]))


class LiveTarget:
    def __init__(self, node: NodeClient, run: Run) -> None:
        from std_msgs.msg import String
        self.node = node
        infos = node.subscribe(node.name("world_info"), String)
        live = yaml.safe_load(node.first(infos, node.name("world_info")).data)
        differ = [key for key in MUST_MATCH if live.get(key) != run.info.get(key)]
        if differ:
            raise CliError(f"refused: node {node.node_name} cannot reproduce {run.describe()}: "
                           f"its {', '.join(differ)} differ from the recording's")
        from rcl_interfaces.srv import GetParameters
        reply = node.call("get_parameters", GetParameters,
                          GetParameters.Request(names=["max_steps_per_call"]))
        self.limit = int(reply.values[0].integer_value) if reply.values else 1
        from std_srvs.srv import SetBool
        node.call("set_paused", SetBool, SetBool.Request(data=True))
        self.step, self.digest = 0, ""

    def _took(self, reason: str) -> str:
        self.step = int(reason_value(reason, "step"))
        self.digest = reason_value(reason, "state_hash")
        return self.digest

    def start(self, run: Run) -> str:
        snapshot = run.info.get("snapshot")
        if snapshot:
            return self._took(self.node.edit("load_world", name=snapshot["name"]))
        return self._took(self.node.trigger("reset_simulation"))

    def step_to(self, step: int) -> str:
        while self.step < step:
            self._took(self.node.edit("step_simulation", steps=min(self.limit, step - self.step)))
        return self.digest

    def apply(self, edit: Edit) -> str:
        if edit.service.endswith("/cmd_vel"):
            raise CliError(f"edit seq {edit.seq} is an agent's command ({edit.service}): a "
                           f"command acts at a step, not on request, so --live cannot re-send "
                           f"it; replay the bag offline (without --live)")
        if edit.service == "clear":
            return self._took(self.node.trigger("clear"))
        from rcl_interfaces.srv import SetParametersAtomically
        request = SetParametersAtomically.Request(
            parameters=[_parameter_message(p) for p in edit.request])
        result = self.node.call(edit.service, SetParametersAtomically, request).result
        if not result.successful:
            raise CliError(f"the node refused recorded edit seq {edit.seq} ({edit.service}): "
                           f"{result.reason}")
        return self._took(result.reason)
