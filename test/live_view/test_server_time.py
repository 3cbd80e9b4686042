"""Server time: the simulation's time goes out to Foxglove at most 30 times a second, however
fast the node steps (not once a step)."""

import numpy as np

from cellworld_ros.client import NodeProcess, free_port
from cellworld_ros.ros.live_view import TIME_RATE_HZ

STEP_PERIOD_NS = 50_000_000  # step_period_s 0.05, the default


def test_server_time_is_sent_at_most_30_times_a_second_while_stepping_fast(js):
    port = free_port()
    with NodeProcess({"scene": "empty_box", "step_rate_hz": 400.0, "live_view_port": port}):
        seen = js.run("time_rate.js", f"ws://127.0.0.1:{port}", 3000)
    times = np.array([int(t) for t in seen["times"]])
    seconds = seen["window_ms"] / 1000
    assert times.size >= 5, f"only {times.size} server times in {seconds:.1f} s"
    # a rate limit, not a timing: the count can only fall below it on a slow machine
    assert times.size <= TIME_RATE_HZ * seconds * 1.1 + 2, (
        f"{times.size} server times in {seconds:.1f} s: more than {TIME_RATE_HZ:.0f} a second")
    steps = np.diff(times) // STEP_PERIOD_NS
    assert np.all(steps > 0), "server time went backwards or repeated"
    # the node stepped several times between two server times: they are not sent per step
    assert np.median(steps) >= 2, f"server time advanced {np.median(steps)} steps at a time"
