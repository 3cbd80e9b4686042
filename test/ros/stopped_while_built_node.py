"""The node, stopped while it builds itself (tests only):
``stopped_while_built_node.py MOMENT SIGNAL --ros-args ...``. At MOMENT (a step of the node's
construction, a key of MOMENTS) the process sends itself SIGNAL, as a user's Ctrl-C or a
launcher's SIGTERM would, and goes on once rclpy's handler has shut the context down: the rest
of the construction then meets a context that is down. The node itself is unchanged: the stop
is patched in.
"""

import os
import signal
import sys
import time

import rclpy

from cellworld_ros.ros import kernel_loader, live_view, node, parameters

#: Where the stop comes: a module or class, and the name of what the node calls there.
MOMENTS = {
    "parameters": (parameters, "declare"),
    "cameras": (parameters, "declare_cameras"),
    "agents": (parameters, "declare_agents"),
    "live_view": (live_view, "serve"),
    "kernel_wait": (kernel_loader.KernelLoader, "wait"),
}

MOMENT = sys.argv.pop(1)
SIGNAL = signal.Signals[sys.argv.pop(1)]
owner, name = MOMENTS[MOMENT]
original = getattr(owner, name)


def stopped_first(*args, **kwargs):
    os.kill(os.getpid(), SIGNAL)
    deadline = time.time() + 5.0
    while rclpy.ok():
        if time.time() > deadline:  # the test's premise failed: say so, not a timeout later
            print(f"{SIGNAL.name} did not bring the context down within 5 s", file=sys.stderr)
            os._exit(3)
        time.sleep(0.01)
    return original(*args, **kwargs)


setattr(owner, name, stopped_first)
sys.exit(node.main())
