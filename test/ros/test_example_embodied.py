"""The embodied example agent (examples/embodied_builder.py) runs from start to finish against a
real node: it spawns its body, walks to sand, digs, carries it and builds a pile, watching its
camera and odometry."""

import subprocess
import sys
import time

from cellworld_ros.client import ROOT, NodeProcess


def test_embodied_builder_piles_up_the_sand_it_dug():
    params = {"scene": "empty_box", "world_size": [32, 32, 16], "points_rate_hz": 5.0,
              "cameras": ["builder_eye"], "cameras.builder_eye.mount": "builder",
              "cameras.builder_eye.width": 64, "cameras.builder_eye.height": 48}
    with NodeProcess(params) as node:
        # a node still compiling its other kernels (a cold cache: minutes here) answers late
        deadline = time.time() + 600
        while "other kernels loaded" not in node.output() and time.time() < deadline:
            time.sleep(0.2)
        result = subprocess.run([sys.executable, str(ROOT / "examples" / "embodied_builder.py")],
                                capture_output=True, text=True, timeout=240)
        log = result.stdout + result.stderr
        assert result.returncode == 0, log
        for step in ("spawning my body: spawned 'builder'", "at the sand", "my camera sees",
                     "digging: dug=", "building: dug=0 placed=", "built a pile of"):
            assert step in log, (step, log)
        assert node.proc.poll() is None
