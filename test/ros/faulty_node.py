"""The node with one fault injected (tests only): ``faulty_node.py PART --ros-args ...``.

PART names the path that fails: ``step`` (the 20th step raises, once), ``points`` (the second cloud
raises, once), ``spawn`` (the spawn handler raises), ``clear`` (the core refuses a
clear with its own error). The node itself is unchanged: the fault is patched in from outside.
"""

import sys

from cellworld_ros.core import EditError, Simulation
from cellworld_ros.ros import messages, node, served_world

PART = sys.argv.pop(1)
calls = {"n": 0}


def _counting(original, fail_on):
    def patched(*args, **kwargs):
        calls["n"] += 1
        if fail_on(calls["n"]):
            msg = f"injected {PART} fault"
            raise RuntimeError(msg)
        return original(*args, **kwargs)
    return patched


if PART == "step":
    served_world.ServedWorld.step = _counting(served_world.ServedWorld.step, lambda n: n == 20)
elif PART == "points":
    messages.point_cloud = _counting(messages.point_cloud, lambda n: n == 2)
elif PART == "spawn":
    served_world.ServedWorld.spawn = _counting(served_world.ServedWorld.spawn, lambda n: True)
elif PART == "clear":
    def refuse(self):
        msg = "injected core refusal of clear"
        raise EditError(msg)
    Simulation.clear = refuse
else:
    sys.exit(f"unknown part {PART!r}")

sys.exit(node.main())
