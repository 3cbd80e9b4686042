"""The node with a step kernel that takes as long as a test wants to load (tests only):
``slow_kernel_node.py RELEASE_FILE --ros-args ...``. The kernel loader waits until
RELEASE_FILE exists (or raises at once if RELEASE_FILE is ``fail``), as a first start waits
for numba to compile the kernel. The node itself is unchanged: the wait is patched in.
"""

import sys
import time
from pathlib import Path

from cellworld_ros.core import Simulation
from cellworld_ros.ros import kernel_loader, node

RELEASE = sys.argv.pop(1)
_load = kernel_loader.KernelLoader._load


def slow_load(self):
    if RELEASE == "fail":
        msg = "injected kernel load failure"
        raise RuntimeError(msg)
    while not Path(RELEASE).exists():
        time.sleep(0.02)
    _load(self)


def failing_step(self, steps=1):
    msg = "injected kernel load failure"
    raise RuntimeError(msg)


if RELEASE == "fail":
    Simulation.step = failing_step
else:
    kernel_loader.KernelLoader._load = slow_load

sys.exit(node.main())
