"""A 512³ world (134 M cells) through the node, from its scene file and from a world_size
override: it steps, serves its topics (the cloud as its surface: points_mode auto), saves and
loads a snapshot through the services, and the loaded world is the saved one."""

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import SetBool

from cellworld_ros.client import NodeProcess, reason_value

SIZE = [512, 512, 512]


@pytest.mark.parametrize("params", [{"scene": "large_island"},
                                    {"scene": "island", "world_size": SIZE}],
                         ids=["scene_file", "world_size_override"])
def test_a_512_world_steps_serves_saves_and_restores(client, tmp_path, params):
    with NodeProcess({**params, "worlds_dir": str(tmp_path)}, ready_timeout=600):
        info = yaml.safe_load(client.wait_for(client.collect("/cellworld/world_info", String),
                                              timeout=60).data)
        assert info["world_size"] == SIZE
        cloud = client.wait_for(client.collect("/cellworld/points", PointCloud2), timeout=60)
        assert 0 < cloud.width < 134_000_000  # the surface, not every voxel
        diagnostics = client.collect("/diagnostics", DiagnosticArray, qos=10)
        report = client.wait_for(diagnostics, where=lambda m: int(
            {kv.key: kv.value for kv in m.status[0].values}["step"]) > 0, timeout=60)
        values = {kv.key: kv.value for kv in report.status[0].values}
        assert values["ledger_balanced"] == "True"

        client.call("/cellworld/set_paused", SetBool, SetBool.Request(data=True))
        saved = client.edit("/cellworld/save_world", name="big")
        assert saved.successful, saved.reason
        changed = client.edit("/cellworld/spawn", box=[1.0, 1.0, 30.0, 5.0, 5.0, 34.0],
                              element="sand")
        assert changed.successful, changed.reason
        assert reason_value(changed.reason, "state_hash") != reason_value(saved.reason,
                                                                          "state_hash")
        loaded = client.edit("/cellworld/load_world", name="big")
        assert loaded.successful, loaded.reason
        assert reason_value(loaded.reason, "state_hash") == reason_value(saved.reason,
                                                                         "state_hash")
